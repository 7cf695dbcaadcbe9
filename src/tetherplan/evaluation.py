"""Independent verification of a plan: tool poses, theta, Gamma and collisions from the joints alone.

Used by ``tetherplan check`` and by the planner to fill in the cable state it writes, so the
file and its check can never disagree about definitions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cable import AccumulationRegion, accumulate, bending_angle, gamma
from .collision import CollisionQuery
from .geometry import invert
from .plan import Plan, Segment
from .workcell import WorkCell

CONTACT_KINDS = ("approach", "grasp", "release", "depart")


@dataclass
class Verification:
    status: str
    max_theta_deg: float
    max_gamma_deg: float
    collisions: int  # waypoints where arms, grippers, frame, table or tool collide
    cable_collisions: int  # waypoints where only the cable touches something
    pose_error_m: float  # largest gap between stored and recomputed tool positions
    waypoints: int


def label(max_theta: float, max_gamma: float, thresholds: dict) -> str:
    bent = max_theta > thresholds["bending_deg"] + 1e-9
    tangled = max_gamma > thresholds["accumulation_deg"] + 1e-9
    return {(False, False): "success", (True, False): "bending", (False, True): "entanglement"}.get(
        (bent, tangled), "bending+entanglement"
    )


def _tool_poses(cell: WorkCell, seg: Segment, resting: np.ndarray) -> np.ndarray:
    if seg.holding is None:
        return np.broadcast_to(resting, (len(seg.q), 4, 4)).copy()
    q_arm = cell.robot.arm_q(seg.q, seg.holding)
    return cell.robot.tcp_poses_batch(seg.holding, q_arm) @ seg.tcp_T_tool


def fill_cable_state(cell: WorkCell, segments: list[Segment], start_pose: np.ndarray, widths=(45.0, 45.0)) -> None:
    """Recompute tool_pose, theta and Gamma of every waypoint in place.

    Gamma accumulates over consecutive segments held with the same grasp and restarts at
    zero when the tool changes hands or is released.
    """
    resting, grip, acc, region = start_pose, None, (0.0, 0.0), None
    for seg in segments:
        poses = _tool_poses(cell, seg, resting)
        beta = cell.anchor - poses[:, :3, 3]
        seg.tool_pose = poses
        seg.theta_deg = bending_angle(poses[:, :3, 2], beta)
        key = None if seg.holding is None else (seg.holding, np.round(seg.tcp_T_tool, 9).tobytes())
        if key is None:
            seg.gamma_deg = np.zeros(len(seg.q))
            grip, acc = None, (0.0, 0.0)
            resting = poses[-1]
            continue
        if key != grip:
            grip, acc = key, (0.0, 0.0)
            region = AccumulationRegion.from_hand(invert(seg.tcp_T_tool)[:3, 3], *widths)
            previous_b = None
        b = np.einsum("nji,nj->ni", poses[:, :3, :3], beta)
        b /= np.linalg.norm(b, axis=1, keepdims=True)
        seq = b if previous_b is None else np.vstack([previous_b, b])
        a_theta, a_phi = accumulate(seq, region, acc)
        if previous_b is not None:
            a_theta, a_phi = a_theta[1:], a_phi[1:]
        seg.gamma_deg = gamma(a_theta, a_phi)
        acc, previous_b, resting = (a_theta[-1], a_phi[-1]), b[-1:], poses[-1]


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


def verify(cell: WorkCell, plan: Plan, widths=(45.0, 45.0)) -> Verification:
    """Recompute everything from the joints and the grasps; compare with what the file says."""
    if not plan.segments:
        return Verification("no_solution", 0.0, 0.0, 0, 0, 0.0, 0)
    stored = [s.tool_pose.copy() for s in plan.segments]
    segments = [Segment(**{**s.__dict__}) for s in plan.segments]
    fill_cable_state(cell, segments, stored[0][0], widths)
    pose_error = max(float(np.abs(s.tool_pose[:, :3, 3] - p[:, :3, 3]).max()) for s, p in zip(segments, stored))
    collisions = cable_collisions = 0
    resting = stored[0][0]
    for seg in segments:
        free_body = cell.prepare(_segment_query(seg, resting, cable=False)).check(seg.q)
        free_all = cell.prepare(_segment_query(seg, resting, cable=True)).check(seg.q)
        collisions += int(np.sum(~free_body))
        cable_collisions += int(np.sum(free_body & ~free_all))
        resting = seg.tool_pose[-1]
    max_theta = max(float(s.theta_deg.max()) for s in segments)
    max_gamma = max(float(s.gamma_deg.max()) for s in segments)
    return Verification(
        label(max_theta, max_gamma, plan.thresholds),
        max_theta,
        max_gamma,
        collisions,
        cable_collisions,
        pose_error,
        sum(len(s.q) for s in segments),
    )
