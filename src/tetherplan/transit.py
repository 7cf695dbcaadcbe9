"""Validity of one arm's motion while it does not hold the tool (transit, approach, depart).

Same interface as :class:`~tetherplan.held_tool.HeldToolEvaluator`, so the same OMPL plugins
and RRT serve both.  The tool rests in the world or is held by the other, static arm; its
cable is still an obstacle.  The tool does not move, so bending and the accumulators stay
what they were at the start of the motion.
"""

from __future__ import annotations

import numpy as np

from .held_tool import JOINT_STEP, EdgeResult
from .collision import CollisionQuery
from .workcell import WorkCell


class TransitEvaluator:
    def __init__(self, cell: WorkCell, arm: str, q_full: np.ndarray, query: CollisionQuery, theta_deg: float = 0.0):
        self.cell, self.arm, self.robot = cell, arm, cell.robot
        self.q_full = np.asarray(q_full, dtype=float).copy()
        self.checker = cell.prepare(query)
        self.theta_deg = float(theta_deg)

    carries_accumulation = False

    @staticmethod
    def path_within_limits(path) -> bool:
        return True

    def full(self, q_arm: np.ndarray) -> np.ndarray:
        Q = np.tile(self.q_full, (len(q_arm), 1))
        Q[:, self.robot.arms[self.arm].q_slice] = q_arm
        return Q

    def states_valid(self, q_arm: np.ndarray) -> np.ndarray:
        return self.checker.check(self.full(np.atleast_2d(q_arm)))

    def edge(self, q1, q2, start=(0.0, 0.0), check_collision: bool = True) -> EdgeResult:
        q1, q2 = np.asarray(q1, float), np.asarray(q2, float)
        n = max(1, int(np.ceil(np.max(np.abs(q2 - q1)) / JOINT_STEP)))
        Q = q1 + np.linspace(0.0, 1.0, n + 1)[:, None] * (q2 - q1)
        free = self.checker.all_free(self.full(Q[1:])) if check_collision else None
        m = len(Q)
        return EdgeResult(Q, np.full(m, self.theta_deg), np.full(m, start[0]), np.full(m, start[1]), free, free is not False)
