"""A timed plan in the formats robots and simulators read: CSV, JointTrajectory JSON, URScript
(``tetherplan.io.ros2_bag`` writes the ROS 2 recording).

All hold one set-point per controller period, on the plan's clock from 0; the samples a
segment shares with the next (where one motion stops and the next starts) appear once.
The CSV holds both arms and names the cell's joints (a composed cell's prefixed ``left_``/``right_``,
so that the two arms' columns differ); the per-arm formats name each arm's joints as its own URDF, and
so its controller, does.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..defaults import UR_MODELS
from ..errors import ConfigError
from ..model.plan import Plan

if TYPE_CHECKING:
    from ..cell.workcell import WorkCell

FORMATS = ("csv", "trajectory-json", "urscript", "mcap", "urdf")  # the last two: tetherplan.service.pipeline.export
PER_ARM = ("trajectory-json", "urscript")  # one file per arm: each arm has its own controller
ARMS = ("left", "right")
SERVOJ_LOOKAHEAD_S = 0.1  # URScript servoj's default look-ahead and gain
SERVOJ_GAIN = 300
MOVEJ_TO_START = (0.35, 0.35)  # rad/s^2, rad/s: the slow movej that brings an arm to the first set-point


@dataclass(eq=False)
class Timeline:
    """The plan's samples as one series: time, positions, velocities, accelerations, jaw openings."""

    t: np.ndarray  # (N,)
    q: np.ndarray  # (N, 2·dof), left arm first
    qd: np.ndarray
    qdd: np.ndarray
    gripper: np.ndarray  # (N, 2) commanded jaw opening (m), left and right
    joint_names: list[str]
    period: float


def timeline(plan: Plan) -> Timeline:
    """Concatenate the segments' trajectories; raises ConfigError for a plan without one."""
    if not plan.segments:
        raise ConfigError("the plan has no segments (no_solution): nothing to export")
    if not plan.timed:
        raise ConfigError(f"the plan has no trajectory (format {plan.format_version}); plan it again with this version to time it")
    parts = [(s.trajectory, s.openings) for s in plan.segments]

    def series(attr: str) -> np.ndarray:
        return np.concatenate([getattr(tr, attr)[k > 0 :] for k, (tr, _) in enumerate(parts)])

    gripper = np.concatenate(
        [np.tile([op.get("left", 0.0), op.get("right", 0.0)], (len(tr) - (k > 0), 1)) for k, (tr, op) in enumerate(parts)]
    )
    return Timeline(
        series("t"), series("q"), series("qd"), series("qdd"), gripper, list(plan.joint_names), float(plan.limits["controller_period_s"])
    )


def arm_columns(line: Timeline, arm: str) -> slice:
    """The arm's joints among the plan's (left arm first, both arms as many)."""
    half = len(line.joint_names) // 2
    return slice(0, half) if arm == "left" else slice(half, 2 * half)


def to_csv(plan: Plan, arm: str | None = None, names: list[str] | None = None) -> str:
    """``t`` then the joint positions (rad) and the jaw openings (m), one row per period: both arms (the plan's
    joint names), or one ``arm`` (its joints named ``names``, default the plan's) and its jaws as ``gripper_m``."""
    line = timeline(plan)
    out = io.StringIO(newline="")
    writer = csv.writer(out, lineterminator="\n")
    if arm is None:
        cols, jaws, header = slice(None), [0, 1], [*line.joint_names, "gripper_left_m", "gripper_right_m"]
    else:
        cols, jaws = arm_columns(line, arm), [ARMS.index(arm)]
        header = [*(line.joint_names[arm_columns(line, arm)] if names is None else names), "gripper_m"]
    writer.writerow(["t", *header])
    for t, q, g in zip(line.t, line.q[:, cols], line.gripper[:, jaws]):
        writer.writerow([f"{t:.6f}", *(f"{x:.9f}" for x in q), *(f"{x:.6f}" for x in g)])
    return out.getvalue()


def controller_names(cell: WorkCell) -> dict[str, list[str]]:
    """Each arm's joints as its controller names them (its own URDF's names)."""
    return {arm: list(cell.config.arms[arm].own_joints) for arm in ARMS}


def to_joint_trajectory(plan: Plan, arm: str, names: list[str] | None = None) -> str:
    """One arm's trajectory shaped like ROS 2 ``trajectory_msgs/msg/JointTrajectory`` (``names``: the arm's joints
    as its controller names them; default the plan's)."""
    line = timeline(plan)
    cols = arm_columns(line, arm)
    points = []
    for t, q, qd, qdd in zip(line.t, line.q[:, cols], line.qd[:, cols], line.qdd[:, cols]):
        sec = int(np.floor(t + 1e-9))
        points.append(
            {
                "positions": q.tolist(),
                "velocities": qd.tolist(),
                "accelerations": qdd.tolist(),
                "effort": [],
                "time_from_start": {"sec": sec, "nanosec": int(round((t - sec) * 1e9))},
            }
        )
    names = line.joint_names[cols] if names is None else list(names)
    message = {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}, "joint_names": names, "points": points}
    return json.dumps(message)


def to_urscript(plan: Plan, arm: str, source: str = "plan.json") -> str:
    """One arm's program: a movej to the first set-point, then one ``servoj`` per controller period."""
    line = timeline(plan)
    cols = arm_columns(line, arm)
    q, widths, period = line.q[:, cols], line.gripper[:, 0 if arm == "left" else 1], line.period
    name = f"tetherplan_{arm}"
    lines = [
        f"# {name}: the {arm} arm's part of {source}, {len(q)} set-points, {line.t[-1]:.3f} s.",
        f"# The {'right' if arm == 'left' else 'left'} arm's script holds one servoj per controller period ({period:g} s)",
        "# over the same clock, including the periods in which this arm is still: started together",
        "# (after both arms have reached their first set-point), the two scripts stay synchronized by time.",
        "# Gripper steps call tetherplan_gripper(width_m) at the set-point where they start; replace its body",
        "# with your gripper's command (it must not block: the arm keeps servoing while the jaws move).",
        f"def {name}():",
        "  def tetherplan_gripper(width_m):",
        '    textmsg("tetherplan gripper width (m): ", width_m)',
        "  end",
        f"  movej({_ur_list(q[0])}, a={MOVEJ_TO_START[0]}, v={MOVEJ_TO_START[1]})",
        f"  tetherplan_gripper({widths[0]:.6f})",
    ]
    servo = f", 0, 0, {period:g}, {SERVOJ_LOOKAHEAD_S:g}, {SERVOJ_GAIN})"
    for k in range(len(q)):
        if k and widths[k] != widths[k - 1]:
            lines.append(f"  tetherplan_gripper({widths[k]:.6f})")
        lines.append(f"  servoj({_ur_list(q[k])}{servo}")
    lines += ["  stopj(2.0)", "end", f"{name}()", ""]
    return "\n".join(lines)


def _ur_list(q: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:.9f}" for x in q) + "]"


def export(plan: Plan, fmt: str, arm: str | None = None, source: str = "plan.json", names: dict[str, list[str]] | None = None) -> str:
    """The text of one export: ``csv`` (both arms, or one), or ``trajectory-json``/``urscript`` of one arm (``names``:
    :func:`controller_names` of the plan's cell; default the plan's joint names)."""
    if fmt == "csv":
        return to_csv(plan, arm, None if names is None or arm is None else names[arm])
    if fmt not in PER_ARM:
        raise ConfigError(f"--format: unknown format {fmt!r}; known: {', '.join(FORMATS)}")
    if arm not in ARMS:
        raise ConfigError(f"--arm: {fmt} is written per arm; name the arm (left or right)")
    return (
        to_joint_trajectory(plan, arm, None if names is None else names[arm])
        if fmt == "trajectory-json"
        else to_urscript(plan, arm, source)
    )


def check_ur_arm(cell: WorkCell, arm: str) -> None:
    """URScript runs on a UR controller: refuse an arm the cell file names no UR model for."""
    solver = cell.config.arms[arm].ik
    if solver not in UR_MODELS:
        raise ConfigError(
            f"--format urscript: the {arm} arm is not a Universal Robots arm ({cell.config.source}: robot.arms.{arm}.ik is {solver!r}); "
            "export csv or trajectory-json for it"
        )
