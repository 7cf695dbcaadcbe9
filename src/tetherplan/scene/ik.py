"""Analytic inverse kinematics of one UR3 arm for a TCP pose in the world.

``ur_analytic_ik.ur3`` solves ``base -> tool0`` in closed form (up to 8 branches); each joint
of a branch is then shifted by multiples of 2*pi to the equivalent angle nearest the seed
that lies inside the joint limits.  Batches of poses are solved together (the key-pose
databases solve thousands).
"""

from __future__ import annotations

import numpy as np
import ur_analytic_ik

from .robot import RobotModel

TWO_PI = 2.0 * np.pi


_SHIFTS = TWO_PI * np.arange(-2, 3)[:, None]  # (5, 1): the 2*pi-equivalents tried per joint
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
    coincide (at singularities) are one solution.
    """
    candidates = raw[:, :, None, :] + _SHIFTS  # (N,8,5,6)
    inside = (candidates >= lower) & (candidates <= upper)
    cost = np.where(inside, np.abs(candidates - seeds[:, None, None, :]), np.inf)
    best = np.take_along_axis(candidates, np.argmin(cost, axis=2)[:, :, None, :], axis=2)[:, :, 0, :]
    valid = np.isfinite(raw).all(axis=2) & inside.any(axis=2).all(axis=2)
    same = np.abs(best[:, :, None, :] - best[:, None, :, :]).max(axis=3) < 1e-9
    same &= valid[:, :, None] & valid[:, None, :]
    keep = valid & ~np.triu(same, 1).any(axis=1)
    distance = np.where(keep, np.linalg.norm(best - seeds[:, None, :], axis=2), np.inf)
    order = np.argsort(distance, axis=1, kind="stable")
    return [best[n, order[n, : keep[n].sum()]] for n in range(len(raw))]


def solve_ik_batch(robot: RobotModel, arm: str, world_T_tcp: np.ndarray, seeds: np.ndarray) -> list[np.ndarray]:
    """All IK branches (K,6) inside the joint limits of each of N TCP poses, nearest its seed first."""
    lower, upper = robot.limits(arm)
    return select(raw_ik(robot, arm, world_T_tcp), np.asarray(seeds, dtype=float).reshape(-1, 6), lower, upper)


def solve_ik(robot: RobotModel, arm: str, world_T_tcp: np.ndarray, seed: np.ndarray | None = None) -> np.ndarray:
    """All IK branches (K,6) inside the joint limits, nearest the seed first; K may be 0."""
    seed = robot.arm_q(robot.q_home, arm) if seed is None else np.asarray(seed, dtype=float)
    return solve_ik_batch(robot, arm, np.asarray(world_T_tcp, dtype=float)[None], seed[None])[0]
