"""Independent verification of a plan: tool poses, θ, Γ and collisions from the joints alone.

Used by ``tetherplan check`` and the bench.  Nothing the planner stored is trusted: tool
poses come from forward kinematics and the grasps, θ and Γ are recomputed over every
waypoint (Γ continuing across consecutive segments held with the same grasp), and every
waypoint is collision-checked with and without the cable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..cable.angles import AccumulationRegion, accumulate, bending_angle, gamma
from ..defaults import REGION_HALF_WIDTH_DEG, REGION_POLAR_MARGIN_DEG
from ..io.plan_file import Plan, Segment, label
from ..scene.collision import CollisionQuery
from ..scene.workcell import WorkCell

CONTACT_KINDS = ("approach", "grasp", "release", "depart")


@dataclass(eq=False)
class CableState:
    """The recomputed state of one segment."""

    tool_pose: np.ndarray
    theta_deg: np.ndarray
    gamma_deg: np.ndarray


@dataclass(eq=False)
class Verification:
    status: str
    max_theta_deg: float
    max_gamma_deg: float
    collisions: int  # waypoints where arms, grippers, frame, table or tool collide
    cable_collisions: int  # waypoints where only the cable touches something
    pose_error_m: float  # largest gap between stored and recomputed tool positions
    waypoints: int
    region_mismatches: int = 0  # held segments whose recorded accumulation region is not the grasp's


def _tool_poses(cell: WorkCell, seg: Segment, resting: np.ndarray) -> np.ndarray:
    if seg.holding is None:
        return np.broadcast_to(resting, (len(seg.q), 4, 4)).copy()
    q_arm = cell.robot.arm_q(seg.q, seg.holding)
    return cell.robot.tcp_poses_batch(seg.holding, q_arm) @ seg.tcp_T_tool


def grasp_region(cell: WorkCell, seg: Segment, widths: tuple[float, float], hand: str) -> AccumulationRegion:
    """The accumulation region of the segment's holder and grasp, as the method defines it."""
    return AccumulationRegion.for_grasp(seg.tcp_T_tool, cell.robot.tool0_T_tcp[seg.holding], widths, hand)


def cable_states(cell: WorkCell, plan: Plan, widths: tuple[float, float]) -> list[CableState]:
    """Tool pose, θ and Γ of every waypoint, from the joints and the grasps.

    Γ accumulates over consecutive segments held with the same grasp and restarts at zero
    when the tool changes hands or is released.  The tool rests at the plan's first stored
    pose until it is first grasped.
    """
    resting = plan.segments[0].tool_pose[0]
    grip, acc, region, previous_b, out = None, (0.0, 0.0), None, None, []
    for seg in plan.segments:
        poses = _tool_poses(cell, seg, resting)
        beta = cell.anchor - poses[:, :3, 3]
        theta = bending_angle(poses[:, :3, 2], beta)
        key = None if seg.holding is None else (seg.holding, np.round(seg.tcp_T_tool, 9).tobytes())
        resting = poses[-1]
        if key is None:
            grip, acc = None, (0.0, 0.0)
            out.append(CableState(poses, theta, np.zeros(len(seg.q))))
            continue
        if key != grip:
            grip, acc, previous_b = key, (0.0, 0.0), None
            region = grasp_region(cell, seg, widths, plan_hand(plan))
        b = np.einsum("nji,nj->ni", poses[:, :3, :3], beta)
        b /= np.linalg.norm(b, axis=1, keepdims=True)
        seq = b if previous_b is None else np.vstack([previous_b, b])
        a_theta, a_phi = accumulate(seq, region, acc)
        if previous_b is not None:
            a_theta, a_phi = a_theta[1:], a_phi[1:]
        out.append(CableState(poses, theta, gamma(a_theta, a_phi)))
        acc, previous_b = (a_theta[-1], a_phi[-1]), b[-1:]
    return out


def _segment_query(seg: Segment, resting: np.ndarray, cable: bool) -> CollisionQuery:
    touching = {seg.holding} if seg.holding else set()
    if seg.kind in CONTACT_KINDS:
        touching.add(seg.arm)
    return CollisionQuery(
        holding=seg.holding,
        tcp_T_tool=seg.tcp_T_tool,
        world_T_tool=None if seg.holding else resting,
        openings=dict(seg.openings),
        touching=frozenset(touching),
        moving=frozenset({seg.arm}),
        cable=cable,
    )


def plan_hand(plan: Plan) -> str:
    """Where the plan's accumulation regions are centred: the flange (format 2), the TCP (format 1)."""
    regions = [s.region for s in plan.segments if s.region is not None]
    return regions[0].hand if regions else ("flange" if plan.format_version >= 2 else "tcp")


def region_mismatches(cell: WorkCell, plan: Plan, widths: tuple[float, float]) -> int:
    """Held segments whose recorded region is missing or differs from the grasp's own (format 2)."""
    if plan.format_version < 2:
        return 0
    bad = 0
    for seg in plan.segments:
        if seg.holding is None:
            continue
        expected = grasp_region(cell, seg, widths, "flange")
        got = seg.region
        bad += (
            got is None
            or not np.allclose(
                [got.theta_h_deg, got.phi_h_deg, got.w_theta_deg, got.w_phi_deg],
                [expected.theta_h_deg, expected.phi_h_deg, expected.w_theta_deg, expected.w_phi_deg],
                atol=1e-6,
            )
            or got.hand != expected.hand
        )
    return bad


def region_widths(plan: Plan) -> tuple[float, float]:
    th = plan.thresholds
    return (th.get("region_half_width_deg", REGION_HALF_WIDTH_DEG), th.get("region_polar_margin_deg", REGION_POLAR_MARGIN_DEG))


def verify(cell: WorkCell, plan: Plan, widths: tuple[float, float] | None = None) -> Verification:
    """Recompute everything from the joints and the grasps; compare with what the file says."""
    if not plan.segments:
        return Verification("no_solution", 0.0, 0.0, 0, 0, 0.0, 0)
    widths = widths or region_widths(plan)
    states = cable_states(cell, plan, widths)
    pose_error = max(float(np.abs(st.tool_pose[:, :3, 3] - s.tool_pose[:, :3, 3]).max()) for st, s in zip(states, plan.segments))
    collisions = cable_collisions = 0
    resting = states[0].tool_pose[0]
    for seg, st in zip(plan.segments, states):
        free_body = cell.prepare(_segment_query(seg, resting, cable=False)).check(seg.q)
        free_all = cell.prepare(_segment_query(seg, resting, cable=True)).check(seg.q)
        collisions += int(np.sum(~free_body))
        cable_collisions += int(np.sum(free_body & ~free_all))
        resting = st.tool_pose[-1]
    max_theta = max(float(st.theta_deg.max()) for st in states)
    max_gamma = max(float(st.gamma_deg.max()) for st in states)
    return Verification(
        label(max_theta, max_gamma, plan.thresholds),
        max_theta,
        max_gamma,
        collisions,
        cable_collisions,
        pose_error,
        plan.waypoints(),
        region_mismatches(cell, plan, widths),
    )
