"""Key poses of the tool and the arm configurations that realise them with each grasp.

A node is (arm, grasp, key pose) with a collision-free IK configuration at the pose and a
collision-free pre-pose ``APPROACH`` metres back along the gripper axis (where approach and
depart motions start or end).  In constrained mode a key pose whose cable bends past the
threshold has no nodes at all: bending depends only on the tool's pose.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..cable.angles import bending_angle
from ..cell.ik import raw_ik_rows, same_rad, select_arrays, solve_ik_batch
from ..cell.query import CollisionQuery
from ..cell.robot import RobotModel
from ..cell.workcell import WorkCell
from ..files.cache import cached_arrays
from ..files.disk import digest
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
        repr((pose.kind in ("start", "goal"), arm, cable, APPROACH, MAX_PRE_JUMP)),
    )

    def compute() -> dict[str, np.ndarray]:
        nodes = arm_nodes(cell, grasps, 0, pose, arm, cable)
        ids = sorted(nodes)
        dof = len(cell.robot.limits(arm)[0])
        return {
            "grasp": np.array(ids, dtype=int),
            "q": np.array([nodes[g].q for g in ids]).reshape(-1, dof),
            "q_pre": np.array([nodes[g].q_pre for g in ids]).reshape(-1, dof),
        }

    data = cached_arrays("nodes", key, compute, functools.partial(_valid_nodes, dof=len(cell.robot.limits(arm)[0])))
    return {int(g): Node(arm, int(g), 0, q, pre) for g, q, pre in zip(data["grasp"], data["q"], data["q_pre"])}


def _valid_nodes(data: dict[str, np.ndarray], dof: int) -> bool:
    g, q, pre = data.get("grasp"), data.get("q"), data.get("q_pre")
    return g is not None and q is not None and pre is not None and q.shape == pre.shape == (len(g), dof) and bool(np.all(np.isfinite(q)))


def _ik_candidates(robot: RobotModel, arm: str, grasps: list[Grasp], pose: KeyPose) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(grasp, q, q_pre) for the first four IK branches of every grasp at the pose whose pre-pose
    is reached on the same branch (the nearest pre-pose solution within MAX_PRE_JUMP)."""
    world_T_tcp = pose.world_T_tool @ np.linalg.inv(np.array([g.tcp_T_tool for g in grasps]).reshape(-1, 4, 4))
    home = robot.arm_q(robot.q_home, arm)
    branches = solve_ik_batch(robot, arm, world_T_tcp, np.broadcast_to(home, (len(grasps), len(home))))
    rows = [(gid, q) for gid, qs in enumerate(branches) for q in qs[:4]]
    if not rows:
        return []
    lower, upper = robot.limits(arm)
    q = np.array([q for _, q in rows])
    pre_raw = raw_ik_rows(robot, arm, pre_pose(world_T_tcp), np.array([gid for gid, _ in rows]), q)
    pre, count = select_arrays(pre_raw, q, lower, upper, robot.revolute(arm), same_rad(robot, arm))
    near = (count > 0) & (np.abs(pre[:, 0] - q).max(axis=1) <= MAX_PRE_JUMP)
    return [(gid, q[k], pre[k, 0]) for k, (gid, _) in enumerate(rows) if near[k]]


def arm_nodes(cell: WorkCell, grasps: list[Grasp], pose_index: int, pose: KeyPose, arm: str, cable: bool = True) -> dict[int, Node]:
    """Every grasp of ``arm`` that realises ``pose``, the other arm at home, the tool at the pose:
    per grasp, the first of its IK branches (nearest home first) free at the pose and the pre-pose."""
    candidates = _ik_candidates(cell.robot, arm, grasps, pose)
    untried: dict[int, list[int]] = {}
    for k, (gid, _, _) in enumerate(candidates):
        untried.setdefault(gid, []).append(k)
    nodes: dict[int, Node] = {}
    # Round r checks the r-th branch of the grasps still without a node: the same nodes as checking
    # every branch, from ~40 % of the states (goal 3: 9 000 instead of 22 000).
    while batch := [ks.pop(0) for gid, ks in untried.items() if ks and gid not in nodes]:
        for k in _free_candidates(cell, grasps, pose, arm, cable, [candidates[k] for k in batch]):
            gid, q, q_pre = candidates[batch[k]]
            nodes[gid] = Node(arm, gid, pose_index, q, q_pre)
    return dict(sorted(nodes.items()))


def _free_candidates(
    cell: WorkCell, grasps: list[Grasp], pose: KeyPose, arm: str, cable: bool, candidates: list[tuple[int, np.ndarray, np.ndarray]]
) -> list[int]:
    """Indices of the candidates free of collision at the pose and then at the pre-pose."""
    robot, sl = cell.robot, cell.robot.arms[arm].q_slice
    # At the start and the goal the tool travels with the gripper to and from the pre-pose
    # (lifted out of its holder, lowered into its fixture); at a handover it stays put.
    carried = pose.kind in ("start", "goal")
    by_opening: dict[float, list[int]] = {}
    for k, (gid, _, _) in enumerate(candidates):
        by_opening.setdefault(round(grasps[gid].opening, 4), []).append(k)
    free = []
    for opening, ks in by_opening.items():
        query = CollisionQuery(openings={arm: opening}, touching=frozenset({arm}), moving=frozenset({arm}), cable=cable, tool_moves=True)
        checker = cell.prepare(query)
        at_pose = robot.with_arm(robot.q_home, arm, [candidates[k][1] for k in ks])
        ks = [k for k, ok in zip(ks, checker.check(at_pose, np.broadcast_to(pose.world_T_tool, (len(ks), 4, 4)))) if ok]
        if not ks:
            continue
        at_pre = robot.with_arm(robot.q_home, arm, [candidates[k][2] for k in ks])
        poses = np.broadcast_to(pose.world_T_tool, (len(ks), 4, 4))
        if carried:
            poses = robot.tcp_poses_batch(arm, at_pre[:, sl]) @ np.array([grasps[candidates[k][0]].tcp_T_tool for k in ks])
        free += [k for k, ok in zip(ks, checker.check(at_pre, poses)) if ok]
    return sorted(free)
