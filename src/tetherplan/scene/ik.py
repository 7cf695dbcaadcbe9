"""Analytic inverse kinematics of one UR3 arm for a TCP pose in the world.

``ur_analytic_ik.ur3`` solves ``base -> tool0`` in closed form (up to 8 branches); each joint
of a branch is then shifted by multiples of 2*pi to the equivalent angle nearest the seed
that lies inside the joint limits.
"""

from __future__ import annotations

import numpy as np
import ur_analytic_ik

from .robot import RobotModel

TWO_PI = 2.0 * np.pi


_SHIFTS = TWO_PI * np.arange(-2, 3)[None, :, None]


def _nearest_in_limits(q: np.ndarray, seed: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Per branch (K,6) and joint, the 2*pi-equivalent nearest the seed within the limits.

    Branches with a joint that has no equivalent inside its limits are dropped.
    """
    candidates = q[:, None, :] + _SHIFTS  # (K,5,6)
    inside = (candidates >= lower) & (candidates <= upper)
    cost = np.where(inside, np.abs(candidates - seed), np.inf)
    best = np.take_along_axis(candidates, np.argmin(cost, axis=1)[:, None, :], axis=1)[:, 0, :]
    return best[inside.any(axis=1).all(axis=1)]


def solve_ik(robot: RobotModel, arm: str, world_T_tcp: np.ndarray, seed: np.ndarray | None = None) -> np.ndarray:
    """All IK branches (K,6) inside the joint limits, nearest the seed first; K may be 0."""
    lower, upper = robot.limits(arm)
    seed = robot.arm_q(robot.q_home, arm) if seed is None else np.asarray(seed, dtype=float)
    base_T_tool0 = np.ascontiguousarray(robot.base_T_tool0(arm, np.asarray(world_T_tcp, dtype=float)))
    raw = np.array(ur_analytic_ik.ur3.inverse_kinematics(base_T_tool0)).reshape(-1, 6)
    solutions = _nearest_in_limits(raw[np.all(np.isfinite(raw), axis=1)], seed, lower, upper)
    # Branches that coincide (at singularities) are one solution.
    same = np.abs(solutions[:, None, :] - solutions[None, :, :]).max(axis=2) < 1e-9
    solutions = solutions[~np.triu(same, 1).any(axis=0)]
    return solutions[np.argsort(np.linalg.norm(solutions - seed, axis=1), kind="stable")]
