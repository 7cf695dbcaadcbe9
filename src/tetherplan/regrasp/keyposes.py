"""Key poses of the tool and the arm configurations that realise them with each grasp.

A node is (arm, grasp, key pose) with a collision-free IK configuration at the pose and a
collision-free pre-pose ``APPROACH`` metres back along the gripper axis (where approach and
depart motions start or end).  In constrained mode a key pose whose cable bends past the
threshold has no nodes at all: bending depends only on the tool's pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..cable.angles import bending_angle
from ..io.files import cached_arrays, digest
from ..scene.collision import CollisionQuery
from ..scene.ik import raw_ik, select, solve_ik_batch
from ..scene.robot import RobotModel
from ..scene.workcell import WorkCell
from .grasps import Grasp

APPROACH = 0.06  # m along the gripper axis: approach and depart lengths (>= 5 cm)
MAX_PRE_JUMP = 0.8  # rad: a pre-pose further than this in joint space is another IK branch


@dataclass(frozen=True, eq=False)
class KeyPose:
    name: str
    kind: str  # start | handover | goal
    world_T_tool: np.ndarray


@dataclass(frozen=True, eq=False)
class Node:
    arm: str
    grasp: int
    pose: int
    q: np.ndarray  # the arm at the key pose
    q_pre: np.ndarray  # the arm APPROACH back along its gripper axis


def pose_bending_deg(cell: WorkCell, world_T_tool: np.ndarray) -> float:
    """theta of the cable at a tool pose (Eq. 2)."""
    return bending_angle(world_T_tool[:3, 2], cell.anchor - world_T_tool[:3, 3])


def pre_pose(world_T_tcp: np.ndarray, distance: float = APPROACH) -> np.ndarray:
    """The pose(s) ``distance`` back along the gripper axis (one 4x4 or a batch)."""
    out = world_T_tcp.copy()
    out[..., :3, 3] -= distance * world_T_tcp[..., :3, 2]
    return out


NODE_CACHE_VERSION = 1


def cached_arm_nodes(cell: WorkCell, grasps: list[Grasp], pose: KeyPose, arm: str, cable: bool = True) -> dict[int, Node]:
    """:func:`arm_nodes`, read from the on-disk node database when it holds this pose.

    The key covers the cell's files, the grasps, the pose (and whether the tool travels with
    the gripper there), the arm and whether the cable is an obstacle, so a stale entry is
    never read.
    """
    key = digest(
        cell.digest,
        np.array([g.tcp_T_tool for g in grasps]).tobytes(),
        np.round(pose.world_T_tool, 12).tobytes(),
        repr((pose.kind in ("start", "goal"), arm, cable, APPROACH, MAX_PRE_JUMP, NODE_CACHE_VERSION)),
    )

    def compute() -> dict[str, np.ndarray]:
        nodes = arm_nodes(cell, grasps, 0, pose, arm, cable)
        ids = sorted(nodes)
        return {
            "grasp": np.array(ids, dtype=int),
            "q": np.array([nodes[g].q for g in ids]).reshape(-1, 6),
            "q_pre": np.array([nodes[g].q_pre for g in ids]).reshape(-1, 6),
        }

    data = cached_arrays("nodes", key, compute, _valid_nodes)
    return {int(g): Node(arm, int(g), 0, q, pre) for g, q, pre in zip(data["grasp"], data["q"], data["q_pre"])}


def _valid_nodes(data: dict[str, np.ndarray]) -> bool:
    g, q, pre = data.get("grasp"), data.get("q"), data.get("q_pre")
    return g is not None and q is not None and pre is not None and q.shape == pre.shape == (len(g), 6) and bool(np.all(np.isfinite(q)))


def _ik_candidates(robot: RobotModel, arm: str, grasps: list[Grasp], pose: KeyPose) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(grasp, q, q_pre) for the first four IK branches of every grasp at the pose whose pre-pose
    is reached on the same branch (the nearest pre-pose solution within MAX_PRE_JUMP)."""
    world_T_tcp = pose.world_T_tool @ np.linalg.inv(np.array([g.tcp_T_tool for g in grasps]).reshape(-1, 4, 4))
    home = robot.arm_q(robot.q_home, arm)
    branches = solve_ik_batch(robot, arm, world_T_tcp, np.broadcast_to(home, (len(grasps), 6)))
    rows = [(gid, q) for gid, qs in enumerate(branches) for q in qs[:4]]
    if not rows:
        return []
    pre_raw = raw_ik(robot, arm, pre_pose(world_T_tcp))  # once per grasp, selected per branch below
    lower, upper = robot.limits(arm)
    pres = select(pre_raw[[gid for gid, _ in rows]], np.array([q for _, q in rows]), lower, upper)
    return [(gid, q, pre[0]) for (gid, q), pre in zip(rows, pres) if len(pre) and np.max(np.abs(pre[0] - q)) <= MAX_PRE_JUMP]


def arm_nodes(cell: WorkCell, grasps: list[Grasp], pose_index: int, pose: KeyPose, arm: str, cable: bool = True) -> dict[int, Node]:
    """Every grasp of ``arm`` that realises ``pose``, the other arm at home, the tool at the pose."""
    robot = cell.robot
    candidates = _ik_candidates(robot, arm, grasps, pose)
    if not candidates:
        return {}
    # At the start and the goal the tool travels with the gripper to and from the pre-pose
    # (lifted out of its holder, lowered into its fixture); at a handover it stays put.
    carried = pose.kind in ("start", "goal")
    nodes: dict[int, Node] = {}
    by_opening: dict[float, list[int]] = {}
    for k, (gid, _, _) in enumerate(candidates):
        by_opening.setdefault(round(grasps[gid].opening, 4), []).append(k)
    sl = robot.arms[arm].q_slice
    for opening, ks in by_opening.items():
        query = CollisionQuery(openings={arm: opening}, touching=frozenset({arm}), moving=frozenset({arm}), cable=cable, tool_moves=True)
        full = np.tile(robot.q_home, (2 * len(ks), 1))
        full[: len(ks), sl] = [candidates[k][1] for k in ks]
        full[len(ks) :, sl] = [candidates[k][2] for k in ks]
        poses = np.repeat(pose.world_T_tool[None], 2 * len(ks), axis=0)
        if carried:
            pre_tcp = robot.tcp_poses_batch(arm, full[len(ks) :, sl])
            poses[len(ks) :] = pre_tcp @ np.array([grasps[candidates[k][0]].tcp_T_tool for k in ks])
        ok = cell.prepare(query).check(full, poses)
        for i, k in enumerate(ks):
            gid, q, q_pre = candidates[k]
            if ok[i] and ok[len(ks) + i] and gid not in nodes:
                nodes[gid] = Node(arm, gid, pose_index, q, q_pre)
    return nodes
