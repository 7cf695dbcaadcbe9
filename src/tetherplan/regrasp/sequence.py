"""The motion sequence of one leg: pick, handovers, place, as dense plan segments.

Sequential dual-arm planning as in the paper: one arm moves while the other stays still.
Held-tool motions go through :class:`HeldToolEvaluator` (bending and accumulation), all
others through :class:`TransitEvaluator`; both are planned by the same OMPL plugins.
Approach and depart are straight Cartesian moves along the gripper axis, IK-tracked in
small steps.  A failure names the graph element to remove before the next search.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from ..cable.angles import AccumulationRegion, bending_angle
from ..cable.constraints import CableConstraints
from ..cell.ik import solve_ik
from ..cell.query import CollisionQuery
from ..cell.robot import other_arm
from ..cell.workcell import WorkCell
from ..errors import MotionFailure, PlanningTimeout
from ..model.path import DensePath
from ..model.plan import Segment
from ..motion.evaluators import NO_ACCUMULATION, Accumulators, HeldToolEvaluator, MotionEvaluator, TransitEvaluator
from ..motion.search import STRAIGHT, plan_motion
from .grasps import Grasp
from .keyposes import Node

CARTESIAN_STEP = 0.005  # m between IK-tracked points of a straight move
REPLANNABLE = ("transit", "home")  # motions planned again when their timed samples collide
FINER = 5  # how much finer their edges are checked then
MAX_IK_JUMP = 0.25  # rad between consecutive IK-tracked points: more means a branch switch
ALIAS_MARGIN_RAD = 0.2  # how far inside its limits a joint turned to an alias of a transfer's target must stay


@dataclass(eq=False)
class MotionSettings:
    """How every motion of a plan is searched."""

    planner: str
    seed: int
    deadline: float  # perf_counter time at which the task's limit runs out
    motion_time_limit: float
    edge_budget: int


@dataclass(eq=False)
class CellState:
    """Where everything is between two segments: joints, grippers, the tool, its Γ and its cable's twist."""

    q: np.ndarray
    resting: np.ndarray  # world_T_tool while no arm holds it
    openings: dict
    holding: str | None = None
    grasp: Grasp | None = None
    acc: Accumulators = NO_ACCUMULATION
    segments: int = 0

    def new_grasp(self) -> None:
        """Γ starts again with a new grasp (its region is the hand's); the twist stays in the cable."""
        self.acc = (0.0, 0.0, self.acc[2])

    def copy(self) -> CellState:
        return dataclasses.replace(self, q=self.q.copy(), openings=dict(self.openings))


def start_state(
    cell: WorkCell, q: np.ndarray, world_T_tool: np.ndarray, held: tuple[str, Grasp] | None = None, acc: Accumulators = NO_ACCUMULATION
) -> CellState:
    """The cell at a task's start: the arms at ``q``, the tool at ``world_T_tool``, resting there or in the hand
    ``held`` names (arm, grasp) with its jaws closed on it; the accumulators (A_Θ, A_φ, twist) it carries already."""
    stroke = cell.config.gripper_stroke
    openings = {"left": stroke, "right": stroke}
    arm, grasp = held if held else (None, None)
    if arm is not None:
        openings[arm] = grasp.width
    return CellState(np.array(q, dtype=float), np.asarray(world_T_tool, dtype=float), openings, arm, grasp, tuple(map(float, acc)))


def least_twist_target(evaluator: HeldToolEvaluator, q_start: np.ndarray, q_target: np.ndarray, start: Accumulators) -> np.ndarray:
    """``q_target``, or where the straight joint move there from ``start``'s twist twists the cable past its limit, the
    alias of it (whole turns of revolute joints: the same tool pose) whose straight move twists it least, the shortest
    of equals; turned joints stay ALIAS_MARGIN_RAD inside their limits.

    A target a wrist turn the wrong way round is seldom reached within the limit: the dual UR3's benchmarks 3 and 4
    (seeds 1-4) gave up 4-9 transfers per plan, each after its whole edge budget, and give up none with their aliases.
    Least rather than just within the limit: the twist stays in the cable for the motions after this one (an alias
    just within it cost benchmark 3 four times the failures, docs/method.md).  The margin: an alias that left wrist 1
    0.15 rad from its limit made the motions after it longer (the way home searched to unwind it).
    """
    c = evaluator.constraints
    if not c.twist:
        return q_target

    def peak_twist(q: np.ndarray) -> float:
        return float(np.abs(evaluator.densify(q_start, q, start)[5]).max())

    own = peak_twist(q_target)
    if own <= c.twist_max_deg:
        return q_target
    aliases = evaluator.robot.aliases(evaluator.arm, q_target, ALIAS_MARGIN_RAD)  # q_target itself first
    peaks = [own, *(peak_twist(q) for q in aliases[1:])]
    return aliases[min(range(len(aliases)), key=lambda k: (peaks[k], float(np.abs(aliases[k] - q_start).sum())))]


class SequenceBuilder:
    """Adds segments to a plan while tracking the cell's state."""

    def __init__(self, cell: WorkCell, grasps: list[Grasp], constraints: CableConstraints, settings: MotionSettings, start: CellState):
        """``start``: the cell as the task starts (:func:`start_state`)."""
        self.cell, self.grasps, self.constraints, self.settings = cell, grasps, constraints, settings
        self.state = start.copy()
        # The tool rests at its start where the world put it, beside the arms as they are: the cable's margins there.
        self._given = (
            {} if start.holding else {start.resting.round(12).tobytes(): cell.collision.cable_margins(start.resting, start.q).relief}
        )
        self.segments: list[Segment] = []
        self.elements: list[tuple] = []  # the regrasp-graph element of each segment (() for gripper actions)
        self.motions = 0

    def snapshot(self) -> CellState:
        """The cell's state, to return to when a leg fails half-way."""
        return dataclasses.replace(self.state.copy(), segments=len(self.segments))

    def restore(self, saved: CellState) -> None:
        self.state = saved.copy()
        del self.segments[saved.segments :]
        del self.elements[saved.segments :]

    def adopt(self, state: CellState, segments: list, elements: list) -> None:
        """Take on a leg planned from here and set aside (its state after it, its segments and their elements)."""
        self.state = state.copy()
        self.segments += segments
        self.elements += elements

    # -- evaluators ------------------------------------------------------------------
    def _tool_pose(self, state: CellState | None = None) -> np.ndarray:
        s = state or self.state
        if s.holding is None:
            return s.resting
        robot = self.cell.robot
        return robot.tcp_poses_batch(s.holding, robot.arm_q(s.q, s.holding)[None])[0] @ s.grasp.tcp_T_tool

    def _evaluator(self, arm: str, touching: frozenset, state: CellState | None = None) -> MotionEvaluator:
        s = state or self.state
        if s.holding == arm:
            q_other = self.cell.robot.arm_q(s.q, other_arm(arm))
            return HeldToolEvaluator(self.cell, arm, s.grasp.tcp_T_tool, q_other, self.constraints, s.openings[arm])
        query = CollisionQuery(
            holding=s.holding,
            tcp_T_tool=None if s.grasp is None else s.grasp.tcp_T_tool,
            world_T_tool=None if s.holding else s.resting,
            openings=dict(s.openings),
            touching=touching | ({s.holding} if s.holding else frozenset()),
            moving=frozenset({arm}),
            cable=self.constraints.cable_collision,
            relief=() if s.holding or not self.constraints.cable_collision else self._given.get(s.resting.round(12).tobytes(), ()),
        )
        return TransitEvaluator(self.cell, arm, s.q, query, self._tool_pose(s), s.acc)

    def _append(self, kind: str, arm: str, path: DensePath, element: tuple = ()) -> None:
        s = self.state
        Q = np.tile(s.q, (len(path), 1))
        Q[:, self.cell.robot.arms[arm].q_slice] = path.q
        tcp_T_tool, region = None, None
        if s.holding is not None:
            tcp_T_tool = s.grasp.tcp_T_tool
            region = AccumulationRegion.for_grasp(tcp_T_tool, self.cell.robot.tool0_T_tcp[s.holding], self.constraints.region_widths)
        self.segments.append(Segment(kind, arm, s.holding, tcp_T_tool, dict(s.openings), path.with_q(Q), region))
        self.elements.append(element)
        s.q = Q[-1].copy()
        if s.holding == arm:
            s.acc = path.end_accumulators

    # -- primitives ------------------------------------------------------------------
    def move(self, kind: str, arm: str, q_target: np.ndarray, element: tuple, touching: frozenset = frozenset()) -> None:
        remaining = self.settings.deadline - time.perf_counter()
        if remaining <= 0:
            raise PlanningTimeout("task time limit reached")
        self.motions += 1
        evaluator, q_start = self._evaluator(arm, touching), self.cell.robot.arm_q(self.state.q, arm)
        if isinstance(evaluator, HeldToolEvaluator):
            q_target = least_twist_target(evaluator, q_start, q_target, self.state.acc)
        try:
            path = plan_motion(
                evaluator,
                q_start,
                q_target,
                self.state.acc,
                seed=self.settings.seed * 1000 + self.motions,
                time_limit=min(self.settings.motion_time_limit, remaining),
                edge_budget=self.settings.edge_budget,
                planner=self.settings.planner,
            )
        except MotionFailure as failure:
            raise MotionFailure(
                failure.reason, f"{kind} of the {arm} arm: {failure.detail}", failure.planning_time_s, element, kind
            ) from None
        self._append(kind, arm, path, element)

    def straight(self, kind: str, arm: str, q_target: np.ndarray, element: tuple, touching: frozenset = frozenset()) -> None:
        """IK-tracked straight TCP line from the current configuration to q_target's TCP."""
        self._append(kind, arm, self._straight_path(kind, arm, q_target, element, touching, self.state), element)

    def _straight_path(self, kind: str, arm: str, q_target: np.ndarray, element: tuple, touching: frozenset, state: CellState) -> DensePath:
        robot = self.cell.robot
        q0 = robot.arm_q(state.q, arm)
        T0 = robot.tcp_poses_batch(arm, q0[None])[0]
        T1 = robot.tcp_poses_batch(arm, np.asarray(q_target)[None])[0]
        # The tolerance keeps a line of a whole number of steps (an approach of 6 cm) from gaining
        # one when the forward kinematics round its length up by an ulp.
        n = max(1, int(np.ceil(np.linalg.norm(T1[:3, 3] - T0[:3, 3]) / CARTESIAN_STEP - 1e-9)))
        qs = [q0]
        for s in np.linspace(0.0, 1.0, n + 1)[1:]:
            T = T0.copy()
            T[:3, 3] = (1 - s) * T0[:3, 3] + s * T1[:3, 3]
            sols = solve_ik(robot, arm, T, qs[-1])
            if not len(sols) or np.max(np.abs(sols[0] - qs[-1])) > MAX_IK_JUMP:
                raise MotionFailure("ik_branch", f"{kind} of the {arm} arm leaves the IK branch", element=element, kind=kind)
            qs.append(sols[0])
        path, valid = self._evaluator(arm, touching, state).path(np.array(qs), state.acc, check_collision=True)
        if not valid:
            raise MotionFailure("blocked", f"{kind} of the {arm} arm is blocked or violates the cable limits", element=element, kind=kind)
        path.stats = {"planner": STRAIGHT, "search": "cartesian"}
        return path

    def handover_failure(self, giver: Node, taker: Node, element: tuple) -> MotionFailure | None:
        """What would stop the taker of a handover before it reaches the tool, if anything: its
        pre-grasp pose in collision (its transit's goal) or its straight approach blocked, the giver
        waiting at the handover pose.  Neither depends on how the arms got there (the taker's
        motions leave the tool and its Γ as they are), so a chain need not be planned up to a
        handover that cannot happen: :meth:`leg` would fail there with the same failure."""
        robot = self.cell.robot
        grasp = self.grasps[giver.grasp]
        q = robot.full_q(**{f"q_{giver.arm}": giver.q, f"q_{taker.arm}": taker.q_pre})
        # The taker's jaws are open (it has released whatever it held before); the giver's closed on the tool.
        openings = {giver.arm: grasp.width, taker.arm: self.cell.config.gripper_stroke}
        state = CellState(q, self.state.resting, openings, giver.arm, grasp)
        if not self._evaluator(taker.arm, frozenset(), state).states_valid(taker.q_pre[None])[0]:
            detail = f"transit of the {taker.arm} arm: in collision or over the bending threshold"
            return MotionFailure("invalid_goal", detail, element=element, kind="transit")
        try:
            self._straight_path("approach", taker.arm, taker.q, element, frozenset({taker.arm}), state)
        except MotionFailure as failure:
            return failure
        return None

    def _still(self, kind: str, arm: str) -> None:
        """A gripper action: one waypoint, nothing moves."""
        s = self.state
        pose = self._tool_pose()
        theta = float(bending_angle(pose[:3, 2], self.cell.anchor - pose[:3, 3]))
        self._append(kind, arm, DensePath.still(self.cell.robot.arm_q(s.q, arm)[None], pose, theta, s.acc))

    def grip(self, arm: str, grasp: Grasp) -> None:
        s = self.state
        s.openings[arm] = grasp.width
        if s.holding is None:
            s.holding, s.grasp = arm, grasp
            s.new_grasp()
        self._still("grasp", arm)

    def release(self, arm: str, receiver: str | None = None, receiver_grasp: Grasp | None = None) -> None:
        """Open ``arm``'s jaws; the tool passes to ``receiver`` or comes to rest where it is."""
        s = self.state
        pose = self._tool_pose()
        if receiver is None:
            s.resting, s.grasp = pose, None
        else:
            s.grasp = receiver_grasp
        s.holding = receiver
        s.new_grasp()
        s.openings[arm] = self.cell.config.gripper_stroke
        self._still("release", arm)

    def replan_finer(self, seg: Segment) -> Segment | None:
        """A transit or home motion planned again with every edge checked at a finer resolution.

        Its timed samples found a collision between two waypoints that the 0.05 rad check
        stepped over (a thin one: a forearm brushing its own gripper).  Only motions of an arm
        that does not carry the tool are planned again here: nothing after them depends on
        their path.  Anything else returns None (the leg fails, as any motion).
        """
        if seg.kind not in REPLANNABLE or seg.holding == seg.arm:
            return None
        robot, arm = self.cell.robot, seg.arm
        grasp = None if seg.holding is None else Grasp(seg.tcp_T_tool, 0.0)  # the width plays no part here
        acc = (float(seg.path.a_theta[0]), float(seg.path.a_phi[0]), float(seg.path.twist_deg[0]))
        state = CellState(seg.q[0].copy(), seg.tool_pose[0], dict(seg.openings), seg.holding, grasp, acc)
        evaluator = self._evaluator(arm, frozenset(), state).finer(FINER)
        try:
            path = plan_motion(
                evaluator,
                robot.arm_q(seg.q[0], arm),
                robot.arm_q(seg.q[-1], arm),
                seed=self.settings.seed * 1000 + 999,
                time_limit=max(self.settings.deadline - time.perf_counter(), 1e-3),
                edge_budget=self.settings.edge_budget,
                planner=self.settings.planner,
            )
        except MotionFailure:
            return None
        path.stats["joint_step_rad"] = evaluator.joint_step
        Q = np.tile(seg.q[0], (len(path), 1))
        Q[:, robot.arms[arm].q_slice] = path.q
        return Segment(seg.kind, arm, seg.holding, seg.tcp_T_tool, dict(seg.openings), path.with_q(Q), seg.region)

    # -- one leg -----------------------------------------------------------------------
    def leg(self, nodes: list[Node], keys: list[tuple], goal_pose: int, hold: bool = False, end: np.ndarray | None = None) -> None:
        """Pick at the first node (unless its arm holds the tool already), hand over along the chain, place at the last
        node (``hold``: the arm brings the tool there and keeps it, as for using it; otherwise it releases it and goes
        home, or with ``end`` (the plan's last leg) both arms go to those joints)."""
        home = self.cell.robot.q_home
        first = nodes[0]
        arm = first.arm
        if self.state.holding != arm:
            self.move("transit", arm, first.q_pre, (keys[0],))
            self.straight("approach", arm, first.q, (keys[0],), frozenset({arm}))
            self.grip(arm, self.grasps[first.grasp])
            self.straight("depart", arm, first.q_pre, (keys[0],), frozenset({arm}))
        for (na, ka), (nb, kb) in zip(zip(nodes, keys), zip(nodes[1:], keys[1:])):
            if na.arm == nb.arm:  # transfer between key poses
                target = nb.q_pre if nb.pose == goal_pose else nb.q
                self.move("transfer", na.arm, target, (ka, kb))
                if nb.pose == goal_pose:
                    self._place(nb, kb, home if end is None else end, hold)
            else:  # handover: nb's arm takes the tool from na's
                giver, taker = na.arm, nb.arm
                self.move("transit", taker, nb.q_pre, (ka, kb))
                self.straight("approach", taker, nb.q, (ka, kb), frozenset({taker}))
                self.grip(taker, self.grasps[nb.grasp])
                self.release(giver, taker, self.grasps[nb.grasp])
                self.straight("depart", giver, na.q_pre, (ka, kb), frozenset({giver}))
                self.move("home", giver, self.cell.robot.arm_q(home, giver), (ka, kb))

    def _place(self, node: Node, key: tuple, home: np.ndarray, hold: bool) -> None:
        arm = node.arm
        self.straight("approach", arm, node.q, (key,))
        if hold:
            return
        self.release(arm)
        self.straight("depart", arm, node.q_pre, (key,), frozenset({arm}))
        self.move(self._kind_to(arm, home), arm, self.cell.robot.arm_q(home, arm), (key,))
        # An arm that has not moved since the start is where the robot was: the end sends it where the task ends too.
        idle = other_arm(arm)
        if not np.allclose(self.cell.robot.arm_q(self.state.q, idle), self.cell.robot.arm_q(home, idle), rtol=0.0, atol=1e-9):
            self.move(self._kind_to(idle, home), idle, self.cell.robot.arm_q(home, idle), (key,))

    def _kind_to(self, arm: str, q: np.ndarray) -> str:
        """``home`` for a motion to the cell's home, else ``transit``."""
        robot = self.cell.robot
        return "home" if np.allclose(robot.arm_q(q, arm), robot.arm_q(robot.q_home, arm), rtol=0.0, atol=1e-9) else "transit"
