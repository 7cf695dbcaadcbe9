"""The ``low_torque`` objective: which of the chains with the fewest key poses loads the wrists least.

A chain's cost comes from its held-tool transfers: for each, the wrist load (cable and weight,
``tetherplan.cable.wrist_load``, total plus cable share) averaged along the straight joint
motion between the transfer's end configurations — the motion the planner tries first — and
at its two key poses, where the arm holds the tool still; plus a surcharge in the same unit when
that straight motion collides (``BLOCKED_NM``) or breaks θ_t or Γ_t (``INFEASIBLE_NM``): the
planner must then search around it, which costs planning time and makes the tool detour, but a
chain that loads the wrists much less is worth it.  A chain also pays ``REACH_NM`` for each of
its two arm motions whose ends it fixes while the tool rests — the pick arm's transit from home
and the place arm's way home — whose straight motion collides (mostly with the tool's own cable,
which the arm must then go around).  The regrasp graph costs the chains with the lowest static
load at the key poses this way (``tetherplan.regrasp.graph``).
"""

from __future__ import annotations

import numpy as np

from ..cable.constraints import CableConstraints
from ..cable.wrist_load import wrist_load
from ..cell.query import CollisionQuery
from ..cell.robot import other_arm
from ..cell.workcell import WorkCell
from ..lru import PerOwner
from ..motion.evaluators import HeldToolEvaluator, TransitEvaluator
from .grasps import Grasp
from .keyposes import Node

INFEASIBLE_NM = 2.0  # per transfer whose straight motion breaks a cable limit
BLOCKED_NM = 1.0  # per transfer whose straight motion collides
REACH_NM = 0.5  # per blocked reach: the pick arm's straight transit to the tool, the place arm's way home
# A straight transfer's verdict and load, and a reach's verdict, depend on the cell, the grasp or
# tool pose, the two configurations and the constraints only, and a process that plans the same
# task again (a bench worker over seeds, a service) asks for the same ones: they are kept per work
# cell, most recently used first: a plan asks for ~20-30 new ones, and the bound (~1 kB each)
# is what a process planning ever new tasks holds of them.
MAX_MEMO = 2000
_STRAIGHT = PerOwner(MAX_MEMO)


class LowTorqueObjective:
    """Node and chain costs in N·m for one leg's regrasp graph."""

    def __init__(
        self,
        cell: WorkCell,
        grasps: list[Grasp],
        constraints: CableConstraints,
        static: dict,
        nodes: dict,
        goal: int,
        start_T_tool: np.ndarray | None = None,
    ):
        """``start_T_tool``: where the tool rests when the leg starts (None: the reaches are not costed)."""
        self.cell, self.grasps, self.constraints = cell, grasps, constraints
        self.static, self.nodes, self.goal = static, nodes, goal
        self.start_T_tool = start_T_tool
        self._transfers: dict = {}

    def node(self, key: tuple) -> float:
        """The static wrist load of a node's grasp at its key pose."""
        return self.static[key]

    def chain(self, keys: list[tuple]) -> float:
        """The cost (N·m) of the chain's transfers (consecutive nodes of one arm at different poses):
        the worst plus the mean of their loads — the worst, so that neither arm's load is traded
        for the other's, the mean, so that the arm that is not the worst is lowered too — plus the
        surcharges of the transfers whose straight motion fails.
        """
        costs = [self._transfer(a, b) for a, b in zip(keys, keys[1:]) if a[0] == b[0] and a[2] != b[2]]
        if not costs:
            return 0.0
        loads = [load for _, load in costs]
        return max(loads) + float(np.mean(loads)) + sum(surcharge for surcharge, _ in costs) + self._reaches(keys[0], keys[-1])

    def _reaches(self, first: tuple, last: tuple) -> float:
        """The surcharge of the chain's two arm motions whose ends the chain fixes, the tool resting:
        the pick arm's transit from home to the first grasp's pre-pose, and the place arm's way home
        from the last one's.  Straight, each is what the planner tries first; blocked — by the
        tool's own cable, mostly, which the arm then has to go around — it needs a search."""
        if self.start_T_tool is None:
            return 0.0
        robot = self.cell.robot
        pick, place = self._node(first), self._node(last)
        blocked = self._reach(pick.arm, robot.arm_q(robot.q_home, pick.arm), pick.q_pre, self.start_T_tool)
        placed_T_tool = robot.tcp_poses_batch(place.arm, place.q[None])[0] @ self.grasps[place.grasp].tcp_T_tool
        blocked += self._reach(place.arm, place.q_pre, robot.arm_q(robot.q_home, place.arm), placed_T_tool)
        return REACH_NM * blocked

    def _reach(self, arm: str, q1: np.ndarray, q2: np.ndarray, world_T_tool: np.ndarray) -> int:
        """1 if the straight transit q1 -> q2 of ``arm`` (the other arm home, both open, the tool
        resting at ``world_T_tool``) collides, else 0 (memoized per cell)."""
        key = ("reach", arm, np.asarray(q1).tobytes(), np.asarray(q2).tobytes(), np.asarray(world_T_tool).tobytes(), self.constraints)
        return _STRAIGHT.get(self.cell, key, lambda: self._check_reach(arm, q1, q2, world_T_tool))

    def _check_reach(self, arm: str, q1: np.ndarray, q2: np.ndarray, world_T_tool: np.ndarray) -> int:
        stroke = self.cell.config.gripper_stroke
        query = CollisionQuery(
            world_T_tool=world_T_tool,
            openings={"left": stroke, "right": stroke},
            moving=frozenset({arm}),
            cable=self.constraints.cable_collision,
        )
        evaluator = TransitEvaluator(self.cell, arm, self.cell.robot.q_home, query, world_T_tool)
        return 0 if evaluator.edge(np.asarray(q1, float), np.asarray(q2, float)).valid else 1

    def _transfer(self, a: tuple, b: tuple) -> tuple[float, float]:
        if (a, b) not in self._transfers:
            self._transfers[(a, b)] = self._straight_cost(a, b)
        return self._transfers[(a, b)]

    def _straight_cost(self, a: tuple, b: tuple) -> tuple[float, float]:
        """(surcharge, load) of transfer a -> b, in N·m."""
        na, nb = self._node(a), self._node(b)
        # The sequence departs from the start's pre-pose and ends a transfer at the goal's pre-pose.
        q1 = na.q_pre if a[2] == 0 else na.q
        q2 = nb.q_pre if b[2] == self.goal else nb.q
        surcharge, moving = self._straight_motion(a[0], self.grasps[a[1]], q1, q2)
        # The arm also holds the tool still at both key poses (while the other arm comes and
        # goes at a handover), so their static loads weigh as much as the motion between them.
        return (surcharge, (moving + self.static[a] + self.static[b]) / 3.0)

    def _straight_motion(self, arm: str, grasp: Grasp, q1: np.ndarray, q2: np.ndarray) -> tuple[float, float]:
        """(surcharge, mean wrist load) of the straight held-tool motion q1 -> q2 (memoized per cell)."""
        key = (arm, grasp.tcp_T_tool.tobytes(), grasp.width, np.asarray(q1).tobytes(), np.asarray(q2).tobytes(), self.constraints)
        return _STRAIGHT.get(self.cell, key, lambda: self._check_straight(arm, grasp, q1, q2))

    def _check_straight(self, arm: str, grasp: Grasp, q1: np.ndarray, q2: np.ndarray) -> tuple[float, float]:
        q_other = self.cell.robot.arm_q(self.cell.robot.q_home, other_arm(arm))
        evaluator = HeldToolEvaluator(self.cell, arm, grasp.tcp_T_tool, q_other, self.constraints, grasp.width)
        edge = evaluator.edge(q1, q2)
        wrist = wrist_load(self.cell, arm, edge.path.tool_pose, grasp.tcp_T_tool)
        if edge.collision_free is None:  # the cable limits failed before collision was checked
            surcharge = INFEASIBLE_NM
        else:
            surcharge = 0.0 if edge.collision_free else BLOCKED_NM
        return (surcharge, float(np.mean(wrist.total_nm + wrist.cable_nm)))

    def _node(self, key: tuple) -> Node:
        arm, gid, p = key
        return self.nodes[(arm, p)][gid]
