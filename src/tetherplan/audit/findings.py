"""What ``tetherplan check`` audits beyond collisions: the cable state and the plan's structure.

The cable state is recomputed here with an implementation of its own, not the planner's
(``tetherplan.cable.angles`` is vectorised numpy over the compiled URDF chains): tool poses
from Pinocchio's frame placements, θ as atan2(|α×β|, α·β), and Eq. 3 stepped one waypoint at a
time in scalar arithmetic, the twist as the z component of Pinocchio's ``log3`` between consecutive
tool frames, so a definition bug in one implementation shows as a disagreement.
Every finding names its segment and waypoint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..cable.angles import MAX_STEP_DEG
from ..cell.config import MotionLimits
from ..cell.geometry import pose_from_dict
from ..cell.robot import RobotModel
from ..cell.workcell import WorkCell
from ..defaults import (
    ACCUMULATION_MAX_DEG,
    BENDING_MAX_DEG,
    GRAVITY_MS2,
    REGION_HALF_WIDTH_DEG,
    REGION_POLAR_MARGIN_DEG,
    TWIST_MAX_DEG,
)
from ..model.plan import Plan, Segment, Thresholds
from ..motion.evaluators import JOINT_STEP

ANGLE_TOL_DEG = 1e-6
AXIS_SHARE = 1e-6  # a direction whose horizontal part is at most this share of its length lies along the tool's axis
POSE_TOL_M = 1e-6
ROTATION_TOL = 1e-6  # of a rotation matrix entry
STEP_TOL = 1e-9
TIME_TOL_S = 1e-6
RATE_TOL = 0.01  # the limits hold to 1 % by finite differences of the samples
START_TOL_RAD = 1e-6  # a plan starts at the joints its task gives (a plan's file rounds nothing)
TWIST_TOL_DEG = 1e-4  # a twist or Γ's sums carried from one plan to the next: each plan recomputed on its own
# A tool that starts in a hand sits in the database grasp nearest to where the task's joints and start pose put it:
# the task file's promise (docs/config.md, "Start and end states"), checked here on its own terms.
HELD_TOL_M, HELD_TOL_DEG = 0.005, 5.0


@dataclass(eq=False)
class CableState:
    """The recomputed state of one segment."""

    tool_pose: np.ndarray
    theta_deg: np.ndarray
    gamma_deg: np.ndarray
    twist_deg: np.ndarray
    winding_deg: tuple[float, float] = (0.0, 0.0)  # Eq. 3's signed sums after the segment's last state


def _theta_deg(R: np.ndarray, beta: np.ndarray) -> float:
    alpha = R[:, 2]
    return math.degrees(math.atan2(float(np.linalg.norm(np.cross(alpha, beta))), float(alpha @ beta)))


def _angles(b: np.ndarray) -> tuple[float | None, float]:
    """(Θ, φ) of a direction in degrees; Θ None along the axis (φ = 0 or 180), where it is undefined."""
    n = float(np.linalg.norm(b))
    azimuth = None if math.hypot(b[0], b[1]) <= AXIS_SHARE * n else math.degrees(math.atan2(b[1], b[0]))
    return azimuth, math.degrees(math.acos(max(-1.0, min(1.0, b[2] / n))))


def _wrap(x: float) -> float:
    return (x + 180.0) % 360.0 - 180.0


class _Region:
    def __init__(self, h: np.ndarray, w_theta: float, w_phi: float):
        n = float(np.linalg.norm(h))
        self.theta_h, self.phi_h = math.degrees(math.atan2(h[1], h[0])), math.degrees(math.acos(max(-1.0, min(1.0, h[2] / n))))
        # A hand on the tool's axis has no azimuth: the region is then every azimuth of the cap around it.
        self.w_theta, self.w_phi = (180.0 if math.hypot(h[0], h[1]) <= AXIS_SHARE * n else w_theta), w_phi

    def inside(self, angles: tuple[float | None, float]) -> bool:
        theta, phi = angles
        return (theta is None or abs(_wrap(theta - self.theta_h)) <= self.w_theta) and phi >= self.phi_h - self.w_phi


class _Frames:
    """World poses of the TCP and flange frames by Pinocchio's frame kinematics."""

    def __init__(self, cell: WorkCell):
        self.robot = cell.robot
        self.data = cell.robot.model.createData()

    def poses(self, q: np.ndarray, arm: str) -> tuple[np.ndarray, np.ndarray]:
        pin.framesForwardKinematics(self.robot.model, self.data, q)
        idx = self.robot.arms[arm]
        return self.data.oMf[idx.tcp_frame].homogeneous, self.data.oMf[idx.tool0_frame].homogeneous


def cable_states(cell: WorkCell, plan: Plan, widths: tuple[float, float], samples: bool = False) -> list[CableState]:
    """Tool pose, θ and Γ of every waypoint (``samples``: every trajectory sample), from the
    joints and the grasps alone.

    Γ accumulates over consecutive segments held with the same grasp and restarts at zero when
    the tool changes hands or is released; the twist accumulates over the whole plan (the cable keeps
    it).  The tool rests at the plan's first stored pose until it is first grasped.  The region is
    centred on the flange (format 2) or the TCP (format 1).
    """
    frames = _Frames(cell)
    hand_at_flange = plan.format_version >= 2
    resting = plan.segments[0].tool_pose[0]
    grip, region, acc, last = None, None, [0.0, 0.0], None
    start = plan.task.get("start", {}) if isinstance(plan.task, dict) else {}
    twist, frame = float(start.get("twist_deg", 0.0)), resting[:3, :3]  # the cable's twist as the task says it starts
    first = plan.segments[0]
    if first.holding is not None and first.holding == start.get("held_by"):
        # A start held: Eq. 3 goes on in that grasp from the sums the task gives.
        grip, acc = (first.holding, np.round(first.tcp_T_tool, 9).tobytes()), [float(v) for v in start.get("winding_deg", (0.0, 0.0))]
    out = []
    for seg in plan.segments:
        poses, thetas, gammas, twists = [], [], [], []
        key = None if seg.holding is None else (seg.holding, np.round(seg.tcp_T_tool, 9).tobytes())
        if key != grip:
            grip, acc, last, region = key, [0.0, 0.0], None, None
        for q in seg.trajectory.q if samples else seg.q:
            if seg.holding is None:
                world_T_tool = resting
            else:
                world_T_tcp, world_T_flange = frames.poses(q, seg.holding)
                world_T_tool = world_T_tcp @ seg.tcp_T_tool
                if region is None:
                    hand = world_T_flange if hand_at_flange else world_T_tcp
                    region = _Region(world_T_tool[:3, :3].T @ (hand[:3, 3] - world_T_tool[:3, 3]), *widths)
            beta = cell.anchor - world_T_tool[:3, 3]
            thetas.append(_theta_deg(world_T_tool[:3, :3], beta))
            if region is not None:
                now = _angles(world_T_tool[:3, :3].T @ beta)
                if last is not None and (region.inside(last) or region.inside(now)):
                    acc[0] += 0.0 if now[0] is None or last[0] is None else _wrap(now[0] - last[0])
                    acc[1] += now[1] - last[1]
                last = now
            gammas.append(abs(acc[0]) + abs(acc[1]))
            twist += math.degrees(float(pin.log3(frame.T @ world_T_tool[:3, :3])[2]))
            frame = world_T_tool[:3, :3]
            twists.append(twist)
            poses.append(world_T_tool)
        resting = poses[-1]
        out.append(CableState(np.array(poses), np.array(thetas), np.array(gammas), np.array(twists), (acc[0], acc[1])))
    return out


def continuation_findings(cell: WorkCell, previous: Plan, plan: Plan, widths: tuple[float, float]) -> list[str]:
    """``check --after PREVIOUS``: the plan starts where ``previous`` ends, both recomputed here from their joints — the
    arms' joints, the hand that holds the tool, the tool's pose, the cable's twist and (held) Γ's signed sums."""
    if not previous.segments or not plan.segments:
        return ["after: one of the two plans has no segments"]
    before, now = cable_states(cell, previous, widths)[-1], cable_states(cell, plan, widths)[0]
    last, first, out = previous.segments[-1], plan.segments[0], []
    gap = float(np.abs(first.q[0] - last.q[-1]).max())
    if gap > START_TOL_RAD:
        out.append(f"after: the plan starts {gap:.3g} rad from the joints the previous plan ends at")
    if first.holding != last.holding:
        out.append(
            f"after: the previous plan ends with the tool in {last.holding or 'no'} hand, this one starts with it in {first.holding or 'no'} hand"
        )
    gap_m, gap_deg = _pose_gap(now.tool_pose[0], before.tool_pose[-1])
    if gap_m > POSE_TOL_M or gap_deg > math.degrees(ROTATION_TOL):
        out.append(f"after: the tool starts {1000 * gap_m:.3g} mm and {gap_deg:.3g} deg from where the previous plan leaves it")
    if abs(now.twist_deg[0] - before.twist_deg[-1]) > TWIST_TOL_DEG:
        out.append(f"after: the cable starts with {now.twist_deg[0]:.4g} deg of twist, the previous plan leaves {before.twist_deg[-1]:.4g}")
    if last.holding is not None and first.holding == last.holding:
        start = plan.task.get("start", {}) if isinstance(plan.task, dict) else {}
        told = [float(v) for v in start.get("winding_deg", (0.0, 0.0))]
        if max(abs(a - b) for a, b in zip(told, before.winding_deg)) > TWIST_TOL_DEG:
            out.append(
                f"after: Γ's sums start at {np.round(told, 4).tolist()} deg, the previous plan leaves {np.round(before.winding_deg, 4).tolist()}"
            )
    return out


def hanging_payout(cell: WorkCell, world_T_tool: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The auditor's reading of the balancer (docs/method.md, "The balancer"), for poses (N,4,4): the pay-out
    along the hanging cable and its angle from straight down at the eyelet [deg]."""
    s = cell.config
    lam = math.sqrt(s.cable_bending_stiffness / s.tension)
    k = s.cable_mass_per_m * GRAVITY_MS2 / (2.0 * s.tension)
    z = world_T_tool[:, :3, 2]
    chord = cell.anchor - (world_T_tool[:, :3, 3] + s.cable_exempt * z)
    span = np.linalg.norm(chord, axis=1)
    psi = np.arctan2(np.linalg.norm(np.cross(z, chord), axis=1), np.einsum("ij,ij->i", z, chord))
    across = np.hypot(chord[:, 0], chord[:, 1])
    chi = np.arctan2(across, chord[:, 2])
    bends = 2.0 * lam * (2.0 - np.cos(psi / 2.0) - np.cos(chi / 2.0))
    return s.cable_exempt + span + bends + (k * across / span) ** 2 * span**3 / 6.0, np.degrees(chi)


def balancer_findings(cell: WorkCell, plan: Plan, states: list[CableState], unit: str = "waypoint") -> list[str]:
    """Where the balancer could not hold the tool: the connection point at or above the eyelet, the cable outside
    the exit cone, or its hanging pay-out past the stops' margin — the first of each segment."""
    s, out = cell.config, []
    lo, hi, cone = s.min_extension + s.stop_margin, s.max_extension - s.stop_margin, math.degrees(s.max_exit_angle)
    for k, (seg, st) in enumerate(zip(plan.segments, states)):
        paid, exit_deg = hanging_payout(cell, st.tool_pose)
        rise = st.tool_pose[:, 2, 3] - cell.anchor[2]
        for bad, value, text in (
            (rise >= 0.0, 100 * rise, "the connection point {:.1f} cm above the balancer's eyelet"),
            (exit_deg > cone + ANGLE_TOL_DEG, exit_deg, f"the cable leaves the eyelet {{:.1f}} deg from straight down (at most {cone:g})"),
            ((paid < lo - STEP_TOL) | (paid > hi + STEP_TOL), paid, f"the hanging cable pays out {{:.3f}} m (the balancer allows {lo:.3g}–{hi:.3g} m)"),
        ):  # fmt: skip
            if bad.any():
                i = _first(bad)
                out.append(f"segment {k} ({seg.kind}, {seg.arm}) {unit} {i}: {text.format(value[i])}")
    return out


def expected_thresholds(plan: Plan) -> Thresholds:
    """The thresholds the plan's own task asks for (its constraints section, else the defaults)."""
    c = plan.task.get("constraints", {}) if isinstance(plan.task, dict) else {}
    bend, acc, twist = c.get("bending", {}), c.get("accumulation", {}), c.get("twist", {})
    return Thresholds(
        bending_max_deg=float(bend.get("max_deg", BENDING_MAX_DEG)),
        accumulation_max_deg=float(acc.get("max_deg", ACCUMULATION_MAX_DEG)),
        twist_max_deg=float(twist.get("max_deg", TWIST_MAX_DEG)) if twist.get("enabled", True) else None,
        region_half_width_deg=float(acc.get("region_half_width_deg", REGION_HALF_WIDTH_DEG)),
        region_polar_margin_deg=float(acc.get("region_polar_margin_deg", REGION_POLAR_MARGIN_DEG)),
    )


def findings(cell: WorkCell, plan: Plan, states: list[CableState]) -> list[str]:
    """Every way the plan disagrees with its recomputation or with the rules a plan must keep."""
    out = _threshold_findings(plan)
    if np.abs(np.asarray(plan.anchor, dtype=float) - cell.anchor).max() > POSE_TOL_M:
        out.append(
            f"anchor: the file says {np.round(plan.anchor, 4).tolist()}, the scene's balancer is at {np.round(cell.anchor, 4).tolist()}"
        )
    previous: Segment | None = None
    for k, (seg, st) in enumerate(zip(plan.segments, states)):
        where = f"segment {k} ({seg.kind}, {seg.arm})"
        out += _cable_findings(where, seg, st)
        out += _motion_findings(cell, where, seg, st, previous)
        previous = seg
    return out + twist_findings(plan, states) + _start_findings(cell, plan, states) + _end_findings(cell, plan, states)


def twist_findings(plan: Plan, states: list[CableState], unit: str = "waypoint") -> list[str]:
    """A proposed plan made with a twist limit: the first state where the tool has turned further about its own axis
    than the limit.  The limit is the file's, else — for a file that records the twist of its samples — the task's: only
    a file from before the twist was planned (no twist recorded) has none."""
    if plan.mode != "proposed":
        return []
    limit = plan.thresholds.twist_max_deg
    recorded = any(s.trajectory is not None and not np.isnan(s.trajectory.twist_deg).any() for s in plan.segments)
    if limit is None and recorded:
        limit = expected_thresholds(plan).twist_max_deg
    if limit is None:
        return []
    limit = float(limit)
    for k, (seg, st) in enumerate(zip(plan.segments, states)):
        over = np.abs(st.twist_deg) > limit + ANGLE_TOL_DEG
        if over.any():
            i = _first(over)
            return [
                f"segment {k} ({seg.kind}, {seg.arm}) {unit} {i}: the tool has turned {st.twist_deg[i]:.1f} deg about its axis (twist limit {limit:g})"
            ]
    return []


def _task_q(robot: RobotModel, arms_deg: dict) -> np.ndarray:
    """The configuration a task's ``arms_deg`` names (an arm it does not name at the cell's home), in rad."""
    q = robot.q_home.copy()
    for arm, values in arms_deg.items():
        q[robot.arms[arm].q_slice] = np.radians(np.asarray(values, dtype=float))
    return q


def _start_findings(cell: WorkCell, plan: Plan, states: list[CableState]) -> list[str]:
    """The plan starts where its task says the robot is: the first waypoint and the first timed sample at the task's
    ``arms_deg`` (else home), the tool in the hand ``start.held_by`` names (else in none) at the start pose."""
    if not plan.segments or not isinstance(plan.task, dict) or "start" not in plan.task:
        return []
    task, first, out = plan.task, plan.segments[0], []
    expected = _task_q(cell.robot, task.get("arms_deg", {}))
    given = "arms_deg" if "arms_deg" in task else "home"
    for what, q in (("waypoint", first.q[0]), ("sample", None if first.trajectory is None else first.trajectory.q[0])):
        if q is not None and np.abs(q - expected).max() > START_TOL_RAD:
            out.append(f"start: the first {what} is {np.abs(q - expected).max():.3g} rad from the task's {given} joints")
    held_by = task["start"].get("held_by")
    if first.holding != held_by:
        out.append(f"start: the task's tool starts {f'in the {held_by} hand' if held_by else 'at rest'}, the plan's first segment "
                   f"{f'has it in the {first.holding} hand' if first.holding else 'holds no tool'}")  # fmt: skip
    tolerance = (HELD_TOL_M, HELD_TOL_DEG) if held_by else (POSE_TOL_M, math.degrees(ROTATION_TOL))
    given = pose_from_dict({k: v for k, v in task["start"].items() if k in ("xyz", "rpy_deg", "quat_wxyz")})
    gap_m, gap_deg = _pose_gap(states[0].tool_pose[0], given)
    if gap_m > tolerance[0] or gap_deg > tolerance[1]:
        out.append(f"start: the tool starts {1000 * gap_m:.2f} mm and {gap_deg:.2f} deg from the task's start pose")
    return out


def _pose_gap(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Distance [m] and rotation angle [deg] between two poses."""
    return float(np.linalg.norm(a[:3, 3] - b[:3, 3])), math.degrees(float(np.linalg.norm(pin.log3(a[:3, :3].T @ b[:3, :3]))))


def _end_findings(cell: WorkCell, plan: Plan, states: list[CableState]) -> list[str]:
    """The plan ends as its task says: the tool (recomputed from the joints) at the last goal, and
    released there with the placing arm gone home (``end: home``), still held there (``hold``), or released
    with the arms at the joints the task gives (``end: {arms_deg}``)."""
    goals = plan.task.get("goals") if isinstance(plan.task, dict) else None
    if not plan.segments or not goals:
        return []
    goal = pose_from_dict(goals[-1])
    final = states[-1].tool_pose[-1]
    out = []
    if np.abs(final[:3, 3] - goal[:3, 3]).max() > POSE_TOL_M or np.abs(final[:3, :3] - goal[:3, :3]).max() > ROTATION_TOL:
        out.append(f"end: the tool ends {np.round(final[:3, 3], 4).tolist()} m, not at the last goal {np.round(goal[:3, 3], 4).tolist()}")
    last, end = plan.segments[-1], plan.task.get("end", "home")
    if isinstance(end, dict):
        gap = float(np.abs(last.q[-1] - _task_q(cell.robot, end["arms_deg"])).max())
        if last.holding is not None or gap > START_TOL_RAD:
            out.append(f"end: the task's arms_deg, but the plan ends {gap:.3g} rad from them{' holding the tool' if last.holding else ''}")
    elif end == "hold":
        if last.holding is None:
            out.append(f"end: the task says hold, but the last segment ({last.kind}, {last.arm}) holds no tool")
    elif last.holding is not None or last.kind != "home":
        out.append(
            f"end: the task says home, but the plan ends with a {last.kind} of the {last.arm} arm{' holding the tool' if last.holding else ''}"
        )
    elif np.abs(last.q[-1] - cell.robot.q_home).max() > START_TOL_RAD:
        out.append(f"end: the task says home, but the arms end {np.abs(last.q[-1] - cell.robot.q_home).max():.3g} rad from it")
    return out


def timing_findings(cell: WorkCell, plan: Plan, states: list[CableState]) -> list[str]:
    """Every way the trajectory breaks the rules a robot needs: a clock that runs forward one
    controller period at a time, the limits recorded in the plan (by finite differences of the
    positions, 1 % tolerance), stops at the segments' ends, samples as dense as the cable checks
    need, the recomputed θ and Γ of every sample, and the path's own ends."""
    if plan.format_version < 3 or not plan.segments:
        return []
    limits = MotionLimits.from_json(plan.limits)
    out, t_end, robot = [], 0.0, cell.robot
    for k, (seg, st) in enumerate(zip(plan.segments, states)):
        where, traj = f"segment {k} ({seg.kind}, {seg.arm}) trajectory", seg.trajectory
        if abs(traj.t[0] - t_end) > TIME_TOL_S:
            out.append(f"{where}: starts at {traj.t[0]:.6g} s, the segment before it ended at {t_end:.6g} s")
        dt = np.diff(traj.t)
        if (dt <= 0).any():
            out.append(f"{where} sample {_first(dt <= 0) + 1}: time does not increase")
        elif (np.abs(dt - limits.period) > TIME_TOL_S).any():
            out.append(
                f"{where} sample {_first(np.abs(dt - limits.period) > TIME_TOL_S) + 1}: {dt.max():.6g} s since the last sample, not one controller period ({limits.period:g} s)"
            )
        t_end = float(traj.t[-1])
        for name, index in (("first", 0), ("last", -1)):
            if np.abs(traj.q[index] - seg.q[index]).max() > STEP_TOL * 1e3:
                out.append(f"{where}: the {name} sample is not the segment's {name} waypoint")
            if np.abs(traj.qd[index]).max() > 0:
                out.append(f"{where}: the {name} sample is not at rest")
        out += _cable_findings(f"segment {k} ({seg.kind}, {seg.arm})", _SampleView(seg), st, "sample")
        still = robot.arm_q(traj.q, "right" if seg.arm == "left" else "left")
        if np.abs(still - still[0]).max() > STEP_TOL:
            out.append(f"{where}: the arm that should be still moves")
        out += _sample_density(cell, where, seg, st)
    q = np.vstack([plan.segments[0].trajectory.q[:1], *(s.trajectory.q[1:] for s in plan.segments)])
    qd = np.vstack([plan.segments[0].trajectory.qd[:1], *(s.trajectory.qd[1:] for s in plan.segments)])
    out += _rate_findings(q, qd, limits, robot)
    return out


class _SampleView:
    """A segment's samples in the shape ``_cable_findings`` compares (stored θ, Γ, twist, tool poses)."""

    def __init__(self, seg: Segment):
        self.theta_deg, self.gamma_deg, self.twist_deg = seg.trajectory.theta_deg, seg.trajectory.gamma_deg, seg.trajectory.twist_deg
        self.tool_pose = None


def _sample_density(cell: WorkCell, where: str, seg: Segment, st: CableState) -> list[str]:
    out, q = [], seg.trajectory.q
    steps = np.abs(np.diff(q, axis=0)).max(axis=1) if len(q) > 1 else np.zeros(0)
    if (steps > JOINT_STEP + STEP_TOL).any():
        out.append(f"{where} sample {_first(steps > JOINT_STEP + STEP_TOL) + 1}: joint step {steps.max():.3g} rad > {JOINT_STEP} rad")
    lower, upper = (
        np.concatenate([cell.robot.limits(a)[0] for a in ("left", "right")]),
        np.concatenate([cell.robot.limits(a)[1] for a in ("left", "right")]),
    )
    outside = ((q < lower - STEP_TOL) | (q > upper + STEP_TOL)).any(axis=1)
    if outside.any():
        out.append(f"{where} sample {_first(outside)}: outside the joint limits")
    if seg.holding is not None and len(q) > 1:
        turn = _cable_turns(cell, st)
        if (turn > MAX_STEP_DEG + 1e-6).any():
            out.append(
                f"{where} sample {_first(turn > MAX_STEP_DEG + 1e-6) + 1}: the cable turns {turn.max():.3g} deg > {MAX_STEP_DEG:g} deg"
            )
    return out


def _rate_findings(q: np.ndarray, qd: np.ndarray, limits: MotionLimits, robot: RobotModel) -> list[str]:
    """Finite-difference velocities and accelerations of the whole trajectory against the limits."""
    out, period = [], limits.period
    v_max = np.tile(limits.velocity, 2) * (1 + RATE_TOL)
    a_max = np.tile(limits.acceleration, 2) * (1 + RATE_TOL)
    rates = [("velocity", np.diff(q, axis=0) / period, v_max), ("acceleration", np.diff(q, 2, axis=0) / period**2, a_max)]
    if limits.jerk is not None:
        rates.append(("jerk", np.diff(q, 3, axis=0) / period**3, np.tile(limits.jerk, 2) * (1 + RATE_TOL)))
    names = robot.joint_names
    for label, rate, limit in rates:
        over = np.abs(rate) > limit
        if over.any():
            i, j = np.argwhere(over)[0]
            out.append(
                f"trajectory sample {i + 1}: {names[j]} {label} {abs(rate[i, j]):.4g} over its limit {limit[j] / (1 + RATE_TOL):.4g} (+1 %)"
            )
    # The stored velocities must be the positions' own: within one period's worth of acceleration.
    central = (q[2:] - q[:-2]) / (2 * period)
    gap = np.abs(qd[1:-1] - central) - (np.tile(limits.acceleration, 2) * period * (1 + RATE_TOL) + 1e-6)
    if (gap > 0).any():
        i, j = np.argwhere(gap > 0)[0]
        out.append(
            f"trajectory sample {i + 1}: stored {names[j]} velocity {qd[i + 1, j]:.4g} disagrees with its positions ({central[i, j]:.4g})"
        )
    return out


def _threshold_findings(plan: Plan) -> list[str]:
    out = []
    for name, value in expected_thresholds(plan).items():
        stored = getattr(plan.thresholds, name)
        if stored is None:  # a format 1 file's region widths, an unconstrained plan's twist: not recorded
            continue
        if abs(float(stored) - value) > 1e-9:
            out.append(f"thresholds: {name} is {stored:g} in the file, but the plan's task asks for {value:g}")
    return out


def _first(mask: np.ndarray) -> int:
    return int(np.flatnonzero(mask)[0])


def _cable_findings(where: str, seg: Segment, st: CableState, unit: str = "waypoint") -> list[str]:
    out = []
    readings = (
        ("theta_deg", seg.theta_deg, st.theta_deg),
        ("gamma_deg", seg.gamma_deg, st.gamma_deg),
        ("twist_deg", seg.twist_deg, st.twist_deg),
    )
    for name, stored, recomputed in readings:
        bad = np.abs(stored - recomputed) > ANGLE_TOL_DEG  # a file without the twist (NaN) has nothing to compare
        if bad.any():
            w = _first(bad)
            out.append(f"{where} {unit} {w}: stored {name} {stored[w]:.6g}, recomputed {recomputed[w]:.6g} ({int(bad.sum())} {unit}s)")
    if seg.tool_pose is None:  # trajectory samples store no tool poses
        return out
    gap = np.abs(seg.tool_pose[:, :3, 3] - st.tool_pose[:, :3, 3]).max(axis=1)
    if (gap > POSE_TOL_M).any():
        w = _first(gap > POSE_TOL_M)
        out.append(f"{where} waypoint {w}: stored tool pose is {gap[w] * 1e3:.3g} mm from the recomputed one")
    return out


def _cable_turns(cell: WorkCell, st: CableState) -> np.ndarray:
    """Degrees the cable direction (tool frame) turns between consecutive states."""
    R, p = st.tool_pose[:, :3, :3], st.tool_pose[:, :3, 3]
    b = np.einsum("nji,nj->ni", R, cell.anchor - p)
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    return np.degrees(np.arccos(np.clip(np.sum(b[1:] * b[:-1], axis=1), -1.0, 1.0)))


def _motion_findings(cell: WorkCell, where: str, seg: Segment, st: CableState, previous: Segment | None) -> list[str]:
    robot, out = cell.robot, []
    q = seg.q if previous is None else np.vstack([previous.q[-1:], seg.q])
    offset = 0 if previous is None else 1
    if previous is not None and np.abs(seg.q[0] - previous.q[-1]).max() > STEP_TOL:
        out.append(f"{where} waypoint 0: does not start where segment before it ended ({np.abs(seg.q[0] - previous.q[-1]).max():.3g} rad)")
    steps = np.abs(np.diff(q, axis=0)).max(axis=1) if len(q) > 1 else np.zeros(0)
    if (steps > JOINT_STEP + STEP_TOL).any():
        w = _first(steps > JOINT_STEP + STEP_TOL)
        out.append(f"{where} waypoint {w + 1 - offset}: joint step {steps[w]:.3g} rad > {JOINT_STEP} rad")
    still = robot.arm_q(seg.q, "right" if seg.arm == "left" else "left")
    if np.abs(still - still[0]).max() > STEP_TOL:
        out.append(f"{where}: the {'right' if seg.arm == 'left' else 'left'} arm moves, but only the {seg.arm} arm may")
    for arm in ("left", "right"):
        lower, upper = robot.limits(arm)
        qa = robot.arm_q(seg.q, arm)
        outside = ((qa < lower - STEP_TOL) | (qa > upper + STEP_TOL)).any(axis=1)
        if outside.any():
            out.append(f"{where} waypoint {_first(outside)}: the {arm} arm is outside its joint limits")
    if seg.holding is not None and len(seg.q) > 1:
        turn = _cable_turns(cell, st)
        if (turn > MAX_STEP_DEG + 1e-6).any():
            w = _first(turn > MAX_STEP_DEG + 1e-6)
            out.append(f"{where} waypoint {w + 1}: the cable turns {turn[w]:.3g} deg > {MAX_STEP_DEG:g} deg in one step")
    if previous is not None and previous.holding is not None and previous.holding == seg.holding and previous.kind != "release":
        if not np.allclose(previous.tcp_T_tool, seg.tcp_T_tool, atol=1e-9):
            out.append(f"{where}: the {seg.holding} arm's grasp changed while it held the tool")
    return out
