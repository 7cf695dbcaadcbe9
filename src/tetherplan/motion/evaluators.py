"""Validity of one arm's motion, behind one interface: :class:`MotionEvaluator`.

:class:`HeldToolEvaluator` checks a motion of the arm that holds the tool (collision,
bending, accumulation, twist); :class:`TransitEvaluator` one of an arm that does not (collision
only; the tool rests or is held by the other, still arm, so θ, Γ and the twist stay what they were).
Both map joint configurations of the moving arm to collision verdicts in one batched C++
call per edge, and return every edge as a :class:`~tetherplan.model.path.DensePath`.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .. import kernels
from ..cable.angles import MAX_STEP_DEG, AccumulationRegion, bending_angle, cable_directions
from ..cable.constraints import CableConstraints
from ..cell.query import CollisionQuery
from ..cell.robot import RobotModel, other_arm
from ..cell.workcell import WorkCell
from ..model.path import DensePath

JOINT_STEP = 0.05  # rad: the densest joint step between evaluated (and output) states
Accumulators = tuple[float, float, float]  # (A_Θ, A_φ, twist) in degrees, carried from state to state
NO_ACCUMULATION: Accumulators = (0.0, 0.0, 0.0)


@dataclass(eq=False)
class EdgeCheck:
    """One straight joint motion, densely evaluated, and the verdict on it."""

    path: DensePath
    valid: bool
    collision_free: bool | None  # None: not checked (the cable constraints failed first, or not asked)


@dataclass(frozen=True)
class EdgeVerdict:
    """What OMPL's motion validator needs of an edge: the verdict of :meth:`MotionEvaluator.edge` (the same
    states checked), the accumulators at its end, and how many states after its start were evaluated."""

    valid: bool
    end_accumulators: Accumulators
    states: int


class MotionEvaluator(Protocol):
    """What the OMPL plugins and the motion search need from a motion's validity model."""

    arm: str
    robot: RobotModel
    carries_accumulation: bool  # whether edges must be evaluated from their parent's (A_Θ, A_φ, twist)

    def states_valid(self, q_arm: np.ndarray) -> np.ndarray: ...

    def state_valid(self, q: np.ndarray) -> bool: ...

    def edge(self, q1: np.ndarray, q2: np.ndarray, start: Accumulators = NO_ACCUMULATION, check_collision: bool = True) -> EdgeCheck: ...

    def relaxed(self) -> MotionEvaluator: ...

    def within_limits(self, path: DensePath) -> bool: ...


def verdict_of(evaluator: MotionEvaluator) -> Callable[..., EdgeVerdict]:
    """What OMPL's motion validator calls: the evaluator's optional ``verdict(q1, q2, start)`` (both of this module's
    evaluators have one: the same edge, no dense path built), else the same read off its ``edge``."""
    if hasattr(evaluator, "verdict"):
        return evaluator.verdict

    def from_edge(q1: np.ndarray, q2: np.ndarray, start: Accumulators = NO_ACCUMULATION) -> EdgeVerdict:
        edge = evaluator.edge(q1, q2, start)
        return EdgeVerdict(edge.valid, edge.path.end_accumulators, len(edge.path) - 1)

    return from_edge


class _ArmMotion:
    """What both evaluators share: the other arm fixed, paths as chains of edges."""

    arm: str
    robot: RobotModel
    q_full: np.ndarray
    joint_step: float = JOINT_STEP  # rad between evaluated states

    def finer(self, factor: int) -> _ArmMotion:
        """The same evaluator checking ``factor`` times as many states along every edge."""
        clone = copy.copy(self)  # shares the prepared collision checker
        clone.joint_step = self.joint_step / factor
        return clone

    def full(self, q_arm: np.ndarray) -> np.ndarray:
        return self.robot.with_arm(self.q_full, self.arm, q_arm)

    def path(self, waypoints: np.ndarray, start: Accumulators = NO_ACCUMULATION, check_collision: bool = False) -> tuple[DensePath, bool]:
        """Densify a coarse path (>= 2 waypoints) from ``start``: the dense path and its verdict."""
        edges, acc, valid = [], start, True
        for q1, q2 in zip(waypoints[:-1], waypoints[1:]):
            edge = self.edge(q1, q2, acc, check_collision=check_collision)
            edges.append(edge.path)
            acc, valid = edge.path.end_accumulators, valid and edge.valid
        return DensePath.join(edges), valid


class HeldToolEvaluator(_ArmMotion):
    """Everything fixed for one held-tool motion: arm, grasp, the other arm, thresholds."""

    def __init__(
        self,
        cell: WorkCell,
        arm: str,
        tcp_T_tool: np.ndarray,
        q_other: np.ndarray,
        constraints: CableConstraints | None = None,
        opening: float = 0.0,
    ):
        self.cell, self.arm, self.robot = cell, arm, cell.robot
        self.constraints = constraints or CableConstraints()
        self.tcp_T_tool = np.asarray(tcp_T_tool, dtype=float)
        self.q_full = cell.robot.q_home.copy()
        self.q_full[self.robot.arms[other_arm(arm)].q_slice] = q_other
        self.checker = cell.prepare(
            CollisionQuery(
                holding=arm,
                tcp_T_tool=self.tcp_T_tool,
                openings={arm: opening},
                touching=frozenset({arm}),
                moving=frozenset({arm}),
                cable=self.constraints.cable_collision,
            )
        )
        self.region = AccumulationRegion.for_grasp(self.tcp_T_tool, self.robot.tool0_T_tcp[arm], self.constraints.region_widths)
        self.anchor = np.asarray(cell.anchor, dtype=float)
        self.chain = self.robot.chains[arm].with_tip(np.ascontiguousarray(self.robot.wrist_T_tcp[arm] @ self.tcp_T_tool))
        self._kernel = None

    @property
    def carries_accumulation(self) -> bool:
        return self.constraints.path_dependent

    def relaxed(self) -> HeldToolEvaluator:
        """The same evaluator without the path-dependent constraints, Γ and twist (for trees that grow from the goal)."""
        clone = copy.copy(self)  # shares the prepared collision checker
        clone.constraints = self.constraints.without_accumulation()
        return clone

    def within_limits(self, path: DensePath) -> bool:
        c = self.constraints
        return (
            (not c.bending or path.theta_deg.max() <= c.bending_max_deg)
            and (not c.accumulation or path.gamma_deg.max() <= c.accumulation_max_deg)
            and (not c.twist or np.abs(path.twist_deg).max() <= c.twist_max_deg)
        )

    def tool_poses(self, q_arm: np.ndarray) -> np.ndarray:
        return self.chain.fk(np.ascontiguousarray(np.atleast_2d(q_arm), dtype=float))

    def cable(self, q_arm: np.ndarray, world_T_tool: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Cable directions b in the tool frame (N,3) and bending angles θ (N,) in degrees."""
        return cable_directions(self.tool_poses(q_arm) if world_T_tool is None else world_T_tool, self.anchor)

    @property
    def kernel(self) -> kernels.HeldTool:
        """The compiled edge and state checks (:class:`tetherplan.kernels.HeldTool`) for this
        grasp and arm: built again whenever the joint step or the constraints differ from those
        it was built for (the clones of :meth:`finer` and :meth:`relaxed` change them)."""
        made_for, kernel = self._kernel or (None, None)
        if made_for is None or made_for[0] != self.joint_step or made_for[1] is not self.constraints:
            c = self.constraints
            limits = kernels.EdgeLimits(
                joint_step=self.joint_step,
                max_turn_deg=MAX_STEP_DEG,
                bending_max_deg=c.bending_max_deg if c.bending else np.inf,
                accumulation_max_deg=c.accumulation_max_deg if c.accumulation else np.inf,
                twist_max_deg=c.twist_max_deg if c.twist else np.inf,
            )
            offset = self.robot.arms[self.arm].q_slice.start
            kernel = kernels.HeldTool(
                self.q_full,
                offset,
                self.chain,
                self.anchor,
                self.region.as_array,
                limits,
                self.checker.cable_layout,
                self.checker.bounds,
                self.checker.narrow,
            )
            self._kernel = ((self.joint_step, c), kernel)
        return kernel

    def states_valid(self, q_arm: np.ndarray) -> np.ndarray:
        """Collision-free (tool, cable, its length) and, if enabled, within the bending threshold."""
        q_arm = np.atleast_2d(q_arm)
        world_T_tool = self.tool_poses(q_arm)
        ok = self.checker.check(self.full(q_arm), world_T_tool)
        if self.constraints.bending:
            ok &= self.cable(q_arm, world_T_tool)[1] <= self.constraints.bending_max_deg
        return ok

    def state_valid(self, q: np.ndarray) -> bool:
        """One state, as :meth:`states_valid`: one compiled call, then collision only if the cable passes."""
        return self.kernel.state(np.asarray(q, dtype=float))

    def densify(self, q1: np.ndarray, q2: np.ndarray, start: Accumulators = NO_ACCUMULATION) -> tuple[np.ndarray, ...]:
        """States from q1 to q2 with joint steps <= ``joint_step`` and cable turns <= MAX_STEP_DEG.

        Returns the states (M,6), their tool poses, bending angles, accumulators and twist from ``start``.
        """
        return self._motion(q1, q2, start, with_columns=False)[:6]

    def _motion(self, q1: np.ndarray, q2: np.ndarray, start: Accumulators, with_columns: bool = True) -> tuple:
        q1, q2, start = np.asarray(q1, dtype=float), np.asarray(q2, dtype=float), np.asarray(start, dtype=float)
        return self.kernel.motion(q1, q2, start, with_columns)

    def edge(self, q1: np.ndarray, q2: np.ndarray, start: Accumulators = NO_ACCUMULATION, check_collision: bool = True) -> EdgeCheck:
        """Evaluate the straight joint motion q1 -> q2 with accumulators and twist carried in from q1.

        One compiled call densifies the edge, evaluates bending, accumulation and twist and packs the
        states; the collision batch (bisection order, first collision ends it) runs only for
        edges whose cable passes.
        """
        Q, world_T_tool, theta, a_theta, a_phi, twist, cable_ok, columns, lengths_ok = self._motion(q1, q2, start, check_collision)
        free = (lengths_ok and self.checker.columns_free(columns)) if check_collision and cable_ok else None
        return EdgeCheck(DensePath(Q, world_T_tool, theta, a_theta, a_phi, twist), cable_ok and free is not False, free)

    def verdict(self, q1: np.ndarray, q2: np.ndarray, start: Accumulators = NO_ACCUMULATION) -> EdgeVerdict:
        """:meth:`edge`'s verdict from one compiled call that builds no dense path and checks the collisions too (OMPL's
        motion validator)."""
        return EdgeVerdict(*self.kernel.check(np.asarray(q1, float), np.asarray(q2, float), np.asarray(start, float)))


class TransitEvaluator(_ArmMotion):
    """A motion of an arm that does not hold the tool; the tool and its cable are obstacles.

    ``tool_pose``, ``theta_deg`` and ``accumulators`` are the tool's still state, carried
    unchanged into every waypoint.
    """

    carries_accumulation = False

    def __init__(
        self,
        cell: WorkCell,
        arm: str,
        q_full: np.ndarray,
        query: CollisionQuery,
        tool_pose: np.ndarray,
        accumulators: Accumulators = NO_ACCUMULATION,
    ):
        self.cell, self.arm, self.robot = cell, arm, cell.robot
        self.q_full = np.asarray(q_full, dtype=float).copy()
        self.checker = cell.prepare(query)
        self.tool_pose = np.asarray(tool_pose, dtype=float)
        self.theta_deg = float(bending_angle(self.tool_pose[:3, 2], cell.anchor - self.tool_pose[:3, 3]))
        self.accumulators = accumulators
        self._kernel = None

    def relaxed(self) -> TransitEvaluator:
        return self

    @staticmethod
    def within_limits(path: DensePath) -> bool:
        return True

    def states_valid(self, q_arm: np.ndarray) -> np.ndarray:
        return self.checker.check(self.full(np.atleast_2d(q_arm)))

    def state_valid(self, q: np.ndarray) -> bool:
        return bool(self.states_valid(q)[0])

    @property
    def kernel(self) -> kernels.Transit:
        """The compiled edge (:class:`tetherplan.kernels.Transit`), built again for another joint step."""
        made_for, kernel = self._kernel or (None, None)
        if made_for != self.joint_step:
            offset = self.robot.arms[self.arm].q_slice.start
            # The collision tool pose exactly as the checker computes it (the other arm is still).
            world_T_tool = np.ascontiguousarray(self.checker.tool_poses(self.q_full[None])[0], dtype=float)
            dof = self.robot.chains[self.arm].dof
            kernel = kernels.Transit(
                self.q_full,
                offset,
                dof,
                world_T_tool,
                self.cell.anchor,
                self.joint_step,
                self.checker.cable_layout,
                self.checker.query.has_tool,
                self.checker.bounds,
                self.checker.narrow,
            )
            self._kernel = (self.joint_step, kernel)
        return kernel

    def edge(self, q1: np.ndarray, q2: np.ndarray, start: Accumulators = NO_ACCUMULATION, check_collision: bool = True) -> EdgeCheck:
        """The straight joint motion q1 -> q2: one compiled call densifies and packs it, then the
        collision batch (bisection order, first collision ends it)."""
        Q, columns, lengths_ok = self.kernel.motion(np.asarray(q1, float), np.asarray(q2, float))
        free = (lengths_ok and self.checker.columns_free(columns)) if check_collision else None
        return EdgeCheck(DensePath.still(Q, self.tool_pose, self.theta_deg, self.accumulators), free is not False, free)

    def verdict(self, q1: np.ndarray, q2: np.ndarray, start: Accumulators = NO_ACCUMULATION) -> EdgeVerdict:
        """:meth:`edge`'s verdict from one compiled call that builds no dense path and checks the collisions too (OMPL's
        motion validator)."""
        valid, states = self.kernel.check(np.asarray(q1, float), np.asarray(q2, float))
        return EdgeVerdict(valid, self.accumulators, states)
