"""Analytic inverse kinematics of one UR3 arm for a TCP pose in the world.

``ur_analytic_ik.ur3`` solves ``base -> tool0`` in closed form (up to 8 branches); each joint
of a branch is then shifted by multiples of 2*pi to the equivalent angle nearest the seed
that lies inside the joint limits.  Batches of poses are solved together (the key-pose
databases solve thousands).
"""

from __future__ import annotations

import numpy as np
import ur_analytic_ik

from .. import kernels
from .robot import RobotModel

MAX_BRANCHES = 8


def raw_ik(robot: RobotModel, arm: str, world_T_tcp: np.ndarray) -> np.ndarray:
    """The analytic IK branches (N, 8, 6) of N TCP poses (N,4,4); missing branches are NaN."""
    base_T_tool0 = robot.base_T_tool0(arm, np.asarray(world_T_tcp, dtype=float))
    out = np.full((len(base_T_tool0), MAX_BRANCHES, 6), np.nan)
    for k, T in enumerate(base_T_tool0):
        branches = np.array(ur_analytic_ik.ur3.inverse_kinematics(np.ascontiguousarray(T))).reshape(-1, 6)
        out[k, : len(branches)] = branches
    return out


def select(raw: np.ndarray, seeds: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> list[np.ndarray]:
    """Per pose, the branches (K,6) inside the limits, nearest the seed first.

    Each joint of a branch is shifted by multiples of 2*pi to the equivalent nearest the seed
    inside its limits; a branch with a joint that has none is dropped, and branches that
    coincide (at singularities) are one solution (``kernels.ik_select``).
    """
    best, count = select_arrays(raw, seeds, lower, upper)
    return [best[n, : count[n]] for n in range(len(best))]


def select_arrays(raw: np.ndarray, seeds: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`select` as arrays: the branches (N,8,6), kept ones first in order, and their counts (N,)."""
    raw, seeds, lower, upper = (np.ascontiguousarray(a, dtype=float) for a in (raw, np.broadcast_to(seeds, (len(raw), 6)), lower, upper))
    if not np.isfinite(seeds).all():
        raise ValueError("IK seeds must be finite joint angles")  # no branch is nearest a NaN
    return kernels.ik_select(raw, seeds, lower, upper)


def solve_ik_batch(robot: RobotModel, arm: str, world_T_tcp: np.ndarray, seeds: np.ndarray) -> list[np.ndarray]:
    """All IK branches (K,6) inside the joint limits of each of N TCP poses, nearest its seed first."""
    lower, upper = robot.limits(arm)
    return select(raw_ik(robot, arm, world_T_tcp), np.asarray(seeds, dtype=float).reshape(-1, 6), lower, upper)


def solve_ik(robot: RobotModel, arm: str, world_T_tcp: np.ndarray, seed: np.ndarray | None = None) -> np.ndarray:
    """All IK branches (K,6) inside the joint limits, nearest the seed first; K may be 0."""
    seed = robot.arm_q(robot.q_home, arm) if seed is None else np.asarray(seed, dtype=float)
    return solve_ik_batch(robot, arm, np.asarray(world_T_tcp, dtype=float)[None], seed[None])[0]
