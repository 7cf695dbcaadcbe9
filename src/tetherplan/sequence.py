"""The motion sequence of one leg: pick, handovers, place, as dense segments.

Sequential dual-arm planning as in the paper: one arm moves while the other stays still.
Held-tool motions go through :class:`HeldToolEvaluator` (bending and accumulation), all
others through :class:`TransitEvaluator`; both are planned by the same OMPL RRT plugins.
Approach and depart are straight Cartesian moves along the gripper axis, IK-tracked in
small steps.  A failure names the graph element to remove before the next search.
"""

from __future__ import annotations

import time

import numpy as np

from .collision import CollisionQuery
from .grasps import Grasp
from .held_tool import CableConstraints, HeldToolEvaluator
from .ik import solve_ik
from .keyposes import Node
from .plan import Segment
from .transfer import TransferFailure, plan_motion
from .transit import TransitEvaluator
from .workcell import WorkCell

CARTESIAN_STEP = 0.005  # m between IK-tracked points of a straight move
MAX_IK_JUMP = 0.25  # rad between consecutive IK-tracked points: more means a branch switch


class MotionFailure(Exception):
    def __init__(self, element: tuple, reason: str):
        super().__init__(reason)
        self.element = element  # (node_key,) or (node_key_a, node_key_b)


def other(arm: str) -> str:
    return "right" if arm == "left" else "left"


class SequenceBuilder:
    """Holds the cell's state (joints, grippers, where the tool is) while segments are added."""

    def __init__(self, cell: WorkCell, grasps: list[Grasp], constraints: CableConstraints, world_T_tool, seed: int, deadline: float, motion_time_limit: float, edge_budget: int):
        self.cell, self.grasps, self.constraints = cell, grasps, constraints
        self.q = cell.robot.q_home.copy()
        self.resting = np.asarray(world_T_tool, dtype=float)
        self.holding: str | None = None
        self.grasp: Grasp | None = None
        self.acc = (0.0, 0.0)
        stroke = cell.scene.gripper_stroke
        self.openings = {"left": stroke, "right": stroke}
        self.segments: list[Segment] = []
        self.seed, self.deadline, self.motion_time_limit, self.edge_budget = seed, deadline, motion_time_limit, edge_budget
        self.motions = 0

    def snapshot(self) -> tuple:
        """The cell's state, to return to when a leg fails half-way."""
        return (self.q.copy(), self.resting.copy(), self.holding, self.grasp, self.acc, dict(self.openings), len(self.segments))

    def restore(self, state: tuple) -> None:
        self.q, self.resting, self.holding, self.grasp, self.acc, self.openings, n = state
        del self.segments[n:]

    # -- evaluators ------------------------------------------------------------------
    def _evaluator(self, arm: str, touching: set):
        if self.holding == arm:
            q_other = self.cell.robot.arm_q(self.q, other(arm))
            return HeldToolEvaluator(self.cell, arm, self.grasp.tcp_T_tool, q_other, self.constraints, self.openings[arm])
        query = CollisionQuery(
            holding=self.holding,
            tcp_T_tool=None if self.grasp is None else self.grasp.tcp_T_tool,
            world_T_tool=None if self.holding else self.resting,
            openings=dict(self.openings),
            touching=frozenset(touching | ({self.holding} if self.holding else set())),
            moving=frozenset({arm}),
            cable=self.constraints.cable_collision,
        )
        return TransitEvaluator(self.cell, arm, self.q, query)

    def _append(self, kind: str, arm: str, q_arm: np.ndarray) -> None:
        Q = np.tile(self.q, (len(q_arm), 1))
        Q[:, self.cell.robot.arms[arm].q_slice] = q_arm
        tcp_T_tool = None if self.holding is None else self.grasp.tcp_T_tool
        empty = np.zeros(len(Q))
        self.segments.append(Segment(kind, arm, self.holding, tcp_T_tool, dict(self.openings), Q, np.zeros((len(Q), 4, 4)), empty, empty.copy()))
        self.q = Q[-1].copy()

    # -- primitives ------------------------------------------------------------------
    def move(self, kind: str, arm: str, q_target: np.ndarray, element: tuple, touching: set = frozenset()) -> None:
        remaining = self.deadline - time.perf_counter()
        if remaining <= 0:
            raise TimeoutError("task time limit reached")
        evaluator = self._evaluator(arm, set(touching))
        self.motions += 1
        result = plan_motion(
            evaluator,
            self.cell.robot.arm_q(self.q, arm),
            q_target,
            self.acc,
            seed=self.seed * 1000 + self.motions,
            time_limit=min(self.motion_time_limit, remaining),
            edge_budget=self.edge_budget,
        )
        if isinstance(result, TransferFailure):
            raise MotionFailure(element, f"{kind} of the {arm} arm: {result.reason}")
        if self.holding == arm:
            self.acc = result.end_accumulators
        self._append(kind, arm, result.q)

    def straight(self, kind: str, arm: str, q_target: np.ndarray, element: tuple, touching: set = frozenset()) -> None:
        """IK-tracked straight TCP line from the current configuration to q_target's TCP."""
        robot = self.cell.robot
        q0 = robot.arm_q(self.q, arm)
        T0 = robot.tcp_poses_batch(arm, q0[None])[0]
        T1 = robot.tcp_poses_batch(arm, np.asarray(q_target)[None])[0]
        n = max(1, int(np.ceil(np.linalg.norm(T1[:3, 3] - T0[:3, 3]) / CARTESIAN_STEP)))
        qs = [q0]
        for s in np.linspace(0.0, 1.0, n + 1)[1:]:
            T = T0.copy()
            T[:3, 3] = (1 - s) * T0[:3, 3] + s * T1[:3, 3]
            sols = solve_ik(robot, arm, T, qs[-1])
            if not len(sols) or np.max(np.abs(sols[0] - qs[-1])) > MAX_IK_JUMP:
                raise MotionFailure(element, f"{kind} of the {arm} arm leaves the IK branch")
            qs.append(sols[0])
        evaluator = self._evaluator(arm, set(touching))
        dense, acc = [qs[0][None]], self.acc
        for a, b in zip(qs[:-1], qs[1:]):
            edge = evaluator.edge(a, b, acc)
            if not edge.valid:
                raise MotionFailure(element, f"{kind} of the {arm} arm is blocked or violates the cable limits")
            dense.append(edge.q[1:])
            acc = (edge.a_theta[-1], edge.a_phi[-1])
        if self.holding == arm:
            self.acc = acc
        self._append(kind, arm, np.vstack(dense))

    def grip(self, arm: str, grasp: Grasp) -> None:
        self.openings[arm] = grasp.width
        if self.holding is None:
            self.holding, self.grasp, self.acc = arm, grasp, (0.0, 0.0)
        self._append("grasp", arm, self.cell.robot.arm_q(self.q, arm)[None])

    def release(self, arm: str, receiver: str | None = None, receiver_grasp: Grasp | None = None) -> None:
        """Open ``arm``'s jaws; the tool passes to ``receiver`` or comes to rest where it is."""
        if receiver is None:
            world_T_tcp = self.cell.robot.tcp_poses_batch(arm, self.cell.robot.arm_q(self.q, arm)[None])[0]
            self.resting = world_T_tcp @ self.grasp.tcp_T_tool
            self.grasp = None
        else:
            self.grasp = receiver_grasp
        self.holding, self.acc = receiver, (0.0, 0.0)
        self.openings[arm] = self.cell.scene.gripper_stroke
        self._append("release", arm, self.cell.robot.arm_q(self.q, arm)[None])

    # -- one leg -----------------------------------------------------------------------
    def leg(self, nodes: list[Node], keys: list[tuple], goal_pose: int) -> None:
        """Pick at the first node, hand over along the chain, place at the last node."""
        home = self.cell.robot.q_home
        first = nodes[0]
        arm = first.arm
        self.move("transit", arm, first.q_pre, (keys[0],))
        self.straight("approach", arm, first.q, (keys[0],), {arm})
        self.grip(arm, self.grasps[first.grasp])
        self.straight("depart", arm, first.q_pre, (keys[0],), {arm})
        for (na, ka), (nb, kb) in zip(zip(nodes, keys), zip(nodes[1:], keys[1:])):
            if na.arm == nb.arm:  # transfer between key poses
                target = nb.q_pre if nb.pose == goal_pose else nb.q
                self.move("transfer", na.arm, target, (ka, kb))
                if nb.pose == goal_pose:
                    self._place(nb, kb, home)
            else:  # handover: nb's arm takes the tool from na's
                giver, taker = na.arm, nb.arm
                self.move("transit", taker, nb.q_pre, (ka, kb))
                self.straight("approach", taker, nb.q, (ka, kb), {taker})
                self.grip(taker, self.grasps[nb.grasp])
                self.release(giver, taker, self.grasps[nb.grasp])
                self.straight("depart", giver, na.q_pre, (ka, kb), {giver})
                self.move("home", giver, self.cell.robot.arm_q(home, giver), (ka, kb))

    def _place(self, node: Node, key: tuple, home: np.ndarray) -> None:
        arm = node.arm
        self.straight("approach", arm, node.q, (key,))
        self.release(arm)
        self.straight("depart", arm, node.q_pre, (key,), {arm})
        self.move("home", arm, self.cell.robot.arm_q(home, arm), (key,))
