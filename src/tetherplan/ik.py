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


_SHIFTS = TWO_PI * np.arange(-2, 3)[:, None]


def _nearest_in_limits(q: np.ndarray, seed: np.ndarray, lower: np.ndarray, upper: np.ndarray):
    """Per joint, the 2*pi-equivalent of q nearest the seed within [lower, upper], or None."""
    candidates = q + _SHIFTS
    inside = (candidates >= lower) & (candidates <= upper)
    if not np.all(inside.any(axis=0)):
        return None
    cost = np.where(inside, np.abs(candidates - seed), np.inf)
    return candidates[np.argmin(cost, axis=0), np.arange(q.size)]


def solve_ik(robot: RobotModel, arm: str, world_T_tcp: np.ndarray, seed: np.ndarray | None = None) -> np.ndarray:
    """All IK branches (K,6) inside the joint limits, nearest the seed first; K may be 0."""
    lower, upper = robot.limits(arm)
    seed = robot.arm_q(robot.q_home, arm) if seed is None else np.asarray(seed, dtype=float)
    base_T_tool0 = np.ascontiguousarray(robot.base_T_tool0(arm, np.asarray(world_T_tcp, dtype=float)))
    solutions = []
    for q in ur_analytic_ik.ur3.inverse_kinematics(base_T_tool0):
        if not np.all(np.isfinite(q)):
            continue
        q = _nearest_in_limits(np.asarray(q), seed, lower, upper)
        if q is not None and not any(np.allclose(q, s, atol=1e-9) for s in solutions):
            solutions.append(q)
    if not solutions:
        return np.zeros((0, 6))
    solutions = np.array(solutions)
    return solutions[np.argsort(np.linalg.norm(solutions - seed, axis=1), kind="stable")]
