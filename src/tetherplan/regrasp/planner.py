"""The regrasp manipulation planner: task -> key poses -> regrasp graph -> motions -> plan.

For each goal in turn: compute the nodes (IK-feasible, collision-free grasps) at the current
pose, the handover poses and the goal; search the regrasp graph for the fewest key poses;
plan the motion sequence; when a motion fails, remove the graph element it names and search
again, until the task's time limit.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections import Counter, defaultdict

import numpy as np

from ..cable.constraints import CableConstraints
from ..cable.wrist_load import wrist_load
from ..cell.balancer import balancer_refusal
from ..cell.query import CollisionQuery
from ..cell.robot import ARMS, other_arm
from ..cell.workcell import WorkCell
from ..defaults import LOW_TORQUE, MAX_SEED, MODES, OBJECTIVES, SHORTEST
from ..errors import BalancerLimit, ConfigError, MotionFailure, NoGrasp, NoSequence, PlanningTimeout, PoseCollision
from ..lru import PerOwner
from ..memory import release_free_heap
from ..model.plan import Plan, Thresholds, label
from ..model.progress import Progress, ProgressCallback, ignore
from ..model.task import Task
from ..motion.planners import planner_spec
from ..trajectory.parameterize import Clock, SegmentTimer
from .candidates import Candidate, candidate_count, least_loading, leg_share, planned_load
from .graph import RegraspGraph
from .grasps import load_grasps
from .keyposes import KeyPose, Node, cached_arm_nodes, pose_bending_deg
from .objective import LowTorqueObjective
from .sequence import MotionSettings, SequenceBuilder, start_state
from .start import Ends, task_ends

# The static wrist load of a pose's nodes depends on the cell, the arm, the pose and the grasps only;
# every plan of a process asks for the same ones again.  A plan asks for ~20 (its start and goals,
# the handovers, both arms), each a few hundred nodes' loads (~30 kB): a bench worker planning one
# task over seeds needs them all, a process planning ever new tasks holds this many.
_LOADS = PerOwner(64)
PLAN_STAGES = ("regrasp graph", "motions", "trajectories")  # per leg, after "databases"


def _robot_collides(what: str, hits: list[tuple[str, str]]) -> PoseCollision:
    """The refusal of a configuration the task gives whose bodies meet: each pair named, the bodies for a viewer."""
    pairs = ", ".join(f"{a} with {b}" for a, b in hits)
    return PoseCollision(f"{what} collides: {pairs}", tuple(sorted({b for pair in hits for b in pair})))


class Planner:
    """Plans one task in one mode (``proposed``: cable constraints on; ``unconstrained``: off)."""

    def __init__(
        self,
        cell: WorkCell,
        task: Task,
        mode: str = "proposed",
        planner: str | None = None,
        objective: str | None = None,
        progress: ProgressCallback | None = None,
        candidates: int | None = None,
    ):
        """``candidates``: chains per leg ``low_torque`` plans in full, keeping the least loading (default: the task's)."""
        if mode not in MODES:
            raise ConfigError(f"unknown mode {mode!r}: use one of {', '.join(MODES)}")
        self.cell, self.task, self.mode = cell, task, mode
        # The unconstrained planner is the paper's original, cable-blind one: shortest chains only.
        self.objective = objective or task.objective or (LOW_TORQUE if mode == "proposed" else SHORTEST)
        if self.objective not in OBJECTIVES:
            raise ConfigError(f"unknown objective {self.objective!r}: use one of {', '.join(OBJECTIVES)}")
        self._candidates = candidate_count(candidates, task.objective_candidates, self.objective == LOW_TORQUE)
        try:
            self.planner = planner_spec(planner or task.planner).name
        except ConfigError as exc:
            where = f"{task.path}: planner.name: " if planner is None and task.path else ""
            raise ConfigError(f"{where}{exc}") from None
        self.constraints: CableConstraints = task.constraints if mode == "proposed" else task.constraints.without_cable()
        self.grasps = load_grasps(cell)
        self.ends: Ends = task_ends(cell, task, self.grasps)
        self._nodes: dict = {}
        self._loads: dict = {}
        self.failures: Counter = Counter()  # why chains were given up, "kind: reason" -> count
        # Graph elements given up on by a check after planning (tetherplan.physics.check), per leg; and
        # the (leg, element) of each segment of the last plan, for that check to name what it rejects.
        self.banned: dict[int, set[tuple]] = defaultdict(set)
        self.segment_elements: list[tuple[int, tuple]] = []
        self.first_failure = ""
        self.timer = SegmentTimer(cell, self.constraints)
        self.clock = Clock()
        # Told each stage as it starts (databases; per leg: regrasp graph, motions, trajectories), for a
        # front end's progress bar.  A chain given up at its trajectories sends the planner back to the next
        # chain's motions: the fraction reported never goes back.
        self._progress, self._done = progress or ignore, 0.0

    def _stage(self, stage: str, leg: int, index: int | None = None) -> None:
        """Report a stage as it starts: ``databases`` first, then per leg its PLAN_STAGES, each an equal share."""
        legs = len(self.task.goals)
        k = PLAN_STAGES.index(stage) if index is None else index
        fraction = 0.0 if stage == "databases" else (1 + len(PLAN_STAGES) * (leg - 1) + k) / (1 + len(PLAN_STAGES) * legs)
        self._done = max(self._done, fraction)
        self._progress(Progress(stage, self._done, stage if stage == "databases" else f"leg {leg}/{legs}: {stage}"))

    # -- key poses ---------------------------------------------------------------------
    def _pose_ok(self, pose: KeyPose) -> bool:
        c = self.constraints
        return not c.bending or pose_bending_deg(self.cell, pose.world_T_tool) <= c.bending_max_deg

    def nodes_at(self, pose: KeyPose, arm: str) -> dict:
        key = (pose.name, arm)
        if key not in self._nodes and pose.kind == "start" and self.ends.held_by is not None:
            self._nodes[key] = self._held_nodes(arm)
        if key not in self._nodes:
            ok = self._pose_ok(pose)
            self._nodes[key] = cached_arm_nodes(self.cell, self.grasps, pose, arm, self.constraints.cable_collision) if ok else {}
        return self._nodes[key]

    def key_poses(self) -> list[KeyPose]:
        return [
            KeyPose("start", "start", self.ends.world_T_tool),
            *(KeyPose(n, "goal", T) for n, T in zip(self.task.goal_names, self.task.goals)),
            *(KeyPose(f"handover{k}", "handover", T) for k, T in enumerate(self.task.handovers, 1)),
        ]

    def _held_nodes(self, arm: str) -> dict:
        """The start's nodes when a hand holds the tool there: that hand's one grasp, where its joints are (it departs
        from there, so its pre-pose is the same); the other hand cannot pick a tool held."""
        if arm != self.ends.held_by:
            return {}
        q = self.cell.robot.arm_q(self.ends.q_start, arm).copy()
        return {self.ends.grasp: Node(arm, self.ends.grasp, 0, q, q)}

    def build_database(self) -> int:
        """Compute (or load) the nodes of every key pose for both arms; returns their count."""
        return sum(len(self.nodes_at(pose, arm)) for pose in self.key_poses() for arm in ARMS)

    def check_goals(self) -> None:
        """Reject a start or goal that no plan can use: the cable over the bending threshold at the
        pose itself, the tool or cable in the cell, or no collision-free grasp of the arm that must take it."""
        self.check_start()
        self._check_end()
        poses = [(KeyPose(n, "goal", T), self.task.place_arm) for n, T in zip(self.task.goal_names, self.task.goals)]
        for k, (pose, arm) in enumerate(poses):
            held = k == len(poses) - 1 and self.task.end == "hold"
            self.check_pose(pose, arm, self.task.place_arm if held else None)

    def _start_accumulators(self) -> tuple[float, float, float]:
        """(A_Θ, A_φ, twist) at the start [deg]: a held start's winding in its grasp, and the cable's twist."""
        a_theta, a_phi = self.task.start_winding_deg if self.ends.held_by is not None else (0.0, 0.0)
        return (float(a_theta), float(a_phi), float(self.task.start_twist_deg))

    def check_start(self) -> None:
        """The start the world gives: the arms at their start joints touching nothing (the tool held by the hand that
        holds it), and the tool and cable there as :meth:`check_pose` checks them, beside the arms as they are."""
        ends, where = self.ends, f"{self.task.path}: " if self.task.path else ""
        pose = KeyPose("start", "start", ends.world_T_tool)
        held = ends.held(self.grasps)
        stroke = self.cell.config.gripper_stroke
        query = CollisionQuery(
            holding=ends.held_by, tcp_T_tool=None if held is None else held[1].tcp_T_tool,
            openings={a: (held[1].width if held and a == ends.held_by else stroke) for a in ARMS},
            touching=frozenset({ends.held_by}) if held else frozenset(), cable=False,
        )  # fmt: skip
        hits = [pair for pair in self.cell.prepare(query).touching(ends.q_start) if "tool" not in pair]
        if hits:
            what = "arms_deg" if self.task.start_arms else "home"
            raise _robot_collides(f"{where}start: the robot at its {what} joints", hits)
        if held is None:
            self.check_pose(pose, self.task.pick_arm, q=ends.q_start)
        else:
            self.check_clearance(pose, ends.held_by, q=ends.q_start)
        c, (a_theta, a_phi, twist) = self.constraints, self._start_accumulators()
        if c.twist and abs(twist) > c.twist_max_deg:
            raise ConfigError(f"{where}start.twist_deg: {twist:g} deg is past the twist limit {c.twist_max_deg:g} deg already")
        if c.accumulation and abs(a_theta) + abs(a_phi) > c.accumulation_max_deg:
            raise ConfigError(
                f"{where}start.winding_deg: Γ {abs(a_theta) + abs(a_phi):g} deg is past the threshold {c.accumulation_max_deg:g} deg already"
            )

    def _check_end(self) -> None:
        """``end: {arms_deg}``: the robot there, the tool released at the last goal, touching nothing (its cable too,
        where the cable is an obstacle: the arm's way there keeps the cable's clearance, so must the end)."""
        if self.ends.q_end is None:
            return
        where = f"{self.task.path}: " if self.task.path else ""
        query = CollisionQuery(world_T_tool=self.task.goals[-1], moving=frozenset(ARMS), cable=self.constraints.cable_collision)
        hits = self.cell.prepare(query).touching(self.ends.q_end, self.task.goals[-1])
        if hits:
            raise _robot_collides(f"{where}end.arms_deg: the robot there", hits)

    def check_pose(self, pose: KeyPose, arm: str, holder: str | None = None, q: np.ndarray | None = None) -> None:
        """One start or goal: :meth:`check_clearance`, and a collision-free grasp of ``arm`` there."""
        self.check_clearance(pose, holder, arm, q)
        if not self.nodes_at(pose, arm):
            where = f"{self.task.path}: " if self.task.path else ""
            raise NoGrasp(f"{where}{pose.name}: the {arm} arm has no collision-free grasp there")

    def check_clearance(self, pose: KeyPose, holder: str | None = None, mover: str | None = None, q: np.ndarray | None = None) -> None:
        """A start or goal's bending, the balancer's reach and the tool and cable clear of the cell
        (``holder``: the arm that holds the tool there; ``q``: the arms, default home); else the one-line refusal."""
        where = f"{self.task.path}: " if self.task.path else ""
        theta = pose_bending_deg(self.cell, pose.world_T_tool)
        if self.constraints.bending and theta > self.constraints.bending_max_deg:
            raise ConfigError(
                f"{where}{pose.name}: the cable bends {theta:.1f} deg at the pose itself, over the {self.constraints.bending_max_deg:g} deg threshold"
            )
        self._check_reach(pose, where, holder, mover, q)

    # -- one leg -------------------------------------------------------------------------
    def _check_reach(
        self, pose: KeyPose, where: str, holder: str | None = None, mover: str | None = None, q: np.ndarray | None = None
    ) -> None:
        """The balancer's cable reaching the pose, and the tool and the cable there clear of the cell
        (the arms at home; but ``holder``, which ends the plan holding the tool there): else a
        refusal naming the extension needed or the bodies that meet."""
        refusal = balancer_refusal(self.cell.config, pose.world_T_tool)
        if refusal:
            raise BalancerLimit(f"{where}{pose.name}: {refusal}")
        # The world gives this state: only real contact refuses it, not a body inside the cable's clearance.
        at = self.cell.robot.q_home if q is None else q
        margins = self.cell.collision.cable_margins(pose.world_T_tool, at)
        query = CollisionQuery(
            world_T_tool=pose.world_T_tool, moving=frozenset(), tool_moves=True, cable=self.constraints.cable_collision,
            relief=margins.relief,
        )  # fmt: skip
        hits = self.cell.prepare(query).touching(at, pose.world_T_tool)
        owner = self.cell.collision.owner
        hits = [pair for pair in hits if holder is None or all(owner.get(b) != holder for b in pair)]
        at_home = "the arms at home" if holder is None else f"the {other_arm(holder)} arm at home"  # the state the world gives
        if q is not None and not np.array_equal(q, self.cell.robot.q_home):
            at_home = "the arms at their start joints"
        for thing in ("tool", "cable"):
            bodies = tuple(sorted({b for pair in hits if thing in pair for b in pair if b != thing}))
            named = [f"{b} ({-1000 * margins.contact[b]:.0f} mm deep)" if thing == "cable" and b in margins.contact else b for b in bodies]
            if bodies:
                raise PoseCollision(f"{where}{pose.name}: the {thing} there collides with {', '.join(named)}, {at_home}", bodies)
        # Inside the clearance, only the links of the arm that moves there (``mover``: picks or places) are let be:
        # they move off the cable with the margin relieved; a fixed body or the other arm stays where it is.
        stuck = {b: d for b, d in margins.near.items() if owner.get(b) is None or owner.get(b) not in (mover, holder)}
        if self.constraints.cable_collision and mover is not None and stuck:
            near = ", ".join(f"{100 * d:.1f} cm of {b}" for b, d in sorted(stuck.items(), key=lambda kv: kv[1]))
            raise PoseCollision(
                f"{where}{pose.name}: the cable there is within {near} (clearance {100 * self.cell.config.cable_clearance:g} cm), {at_home}",
                tuple(sorted(stuck)),
            )

    def _leg_graph(
        self, start: KeyPose, goal: KeyPose, pick_arm: str | None, seed: int, deadline: float = math.inf
    ) -> tuple[RegraspGraph, list[KeyPose]]:
        handovers = [p for p in self.key_poses() if p.kind == "handover"]
        poses = [start, *handovers, goal]
        nodes = {}
        for p, pose in enumerate(poses):
            for arm in ARMS:
                if time.perf_counter() > deadline:  # many handover poses take a while to compute (~0.1 s an arm, cold)
                    raise PlanningTimeout("task time limit reached while computing key-pose nodes")
                found = self.nodes_at(pose, arm)
                nodes[(arm, p)] = {g: dataclasses.replace(n, pose=p) for g, n in found.items()}
        picks = [pick_arm] if pick_arm else list(ARMS)
        cost = None
        if self.objective == LOW_TORQUE:
            static = {(arm, g, p): load for p, pose in enumerate(poses) for arm in ARMS for g, load in self.node_loads(pose, arm).items()}
            cost = LowTorqueObjective(self.cell, self.grasps, self.constraints, static, nodes, len(poses) - 1, start.world_T_tool)
        graph = RegraspGraph(poses, nodes, self.grasps, picks, self.task.place_arm, seed, cost)
        return graph, poses

    def node_loads(self, pose: KeyPose, arm: str) -> dict[int, float]:
        """The static wrist load (N·m, cable and weight) of every node's grasp at ``pose``."""
        key = (pose.name, arm)
        if key not in self._loads:
            gids = sorted(self.nodes_at(pose, arm))
            grasps = np.array([self.grasps[g].tcp_T_tool for g in gids]).reshape(-1, 4, 4)
            memo_key = (arm, np.asarray(pose.world_T_tool, dtype=float).tobytes(), tuple(gids), grasps.tobytes())
            self._loads[key] = dict(_LOADS.get(self.cell, memo_key, lambda: self._loads_of(arm, pose, gids, grasps)))
        return self._loads[key]

    def _loads_of(self, arm: str, pose: KeyPose, gids: list[int], grasps: np.ndarray) -> dict[int, float]:
        load = wrist_load(self.cell, arm, pose.world_T_tool, grasps)
        return {g: float(x) for g, x in zip(gids, load.total_nm + load.cable_nm)}

    def _plan_leg(
        self,
        builder: SequenceBuilder,
        start: KeyPose,
        goal: KeyPose,
        pick_arm: str | None,
        seed: int,
        leg: int,
        hold: bool = False,
        end: np.ndarray | None = None,
    ) -> list[str]:
        """The key poses of the leg's chain, its motions appended to ``builder`` (``hold``: ending held at the goal;
        ``end``: the arms' last joints, the task's last leg)."""
        self._stage("regrasp graph", leg)
        extra_until = leg_share(builder.settings.deadline, len(self.task.goals) - leg + 1)  # for candidates after the first
        graph, poses = self._leg_graph(start, goal, pick_arm, seed, builder.settings.deadline)
        for element in sorted(self.banned[leg]):
            graph.remove(*element)
        handovers: dict[tuple, MotionFailure | None] = {}  # the taker's reach at each handover tried
        candidates: list[Candidate] = []
        while len(candidates) < self._candidates:
            if time.perf_counter() > (extra_until if candidates else builder.settings.deadline):
                if candidates:
                    break
                raise PlanningTimeout("task time limit reached")
            try:
                keys = graph.search()
            except NoSequence:
                if candidates:
                    break
                raise
            # A search that cannot set chains aside (two handovers or more), or the chains of fewest key poses spent:
            if tuple(keys) in graph.planned or (candidates and RegraspGraph.key_pose_count(keys) > candidates[0].key_poses):
                break
            clash = self._clashing_handover(graph, keys)
            if clash:
                graph.remove(*clash)
                self.failures["handover: arms collide"] += 1
                continue
            blocked = self._unreachable_handover(builder, graph, keys, handovers)
            if blocked:
                graph.remove(*blocked.element)
                self.failures[f"{blocked.kind}: {blocked.reason}"] += 1
                self.first_failure = self.first_failure or str(blocked)
                continue
            saved, clock = builder.snapshot(), self.clock
            try:
                self._stage("motions", leg)
                builder.leg([graph.node(k) for k in keys], keys, len(poses) - 1, hold, end)
                self._stage("trajectories", leg)
                self._time_leg(builder, saved.segments)
            except MotionFailure as failure:
                builder.restore(saved)
                graph.remove(*failure.element)
                self.failures[f"{failure.kind}: {failure.reason}"] += 1
                self.first_failure = self.first_failure or str(failure)
                continue
            except PlanningTimeout:
                if not candidates:
                    raise
                builder.restore(saved)  # (the clock moves on only once a leg's trajectories are all made)
                break  # the task's time is up: the candidates planned so far
            names = [poses[k[2]].name for i, k in enumerate(keys) if i == 0 or k[2] != keys[i - 1][2]]
            segments = builder.segments[saved.segments :]
            load = planned_load(self.cell, segments) if self._candidates > 1 else 0.0
            candidates.append(Candidate(load, len(candidates), len(names), builder.snapshot(), segments,
                                        builder.elements[saved.segments :], self.clock, names))  # fmt: skip
            builder.restore(saved)
            self.clock = clock
            graph.set_aside(keys)
        best = least_loading(candidates)
        builder.adopt(best.state, best.segments, best.elements)
        self.clock = best.clock
        return best.names

    def _time_leg(self, builder: SequenceBuilder, first: int) -> None:
        """Give the leg's segments their re-verified trajectories; the plan's clock moves on."""
        segments, trajectories, clock = self.timer.time_segments(
            builder.segments[first:], self.clock, builder.elements[first:], builder.replan_finer
        )
        for seg, trajectory in zip(segments, trajectories):
            seg.trajectory = trajectory
        builder.segments[first:] = segments
        self.clock = clock

    @staticmethod
    def _unreachable_handover(builder: SequenceBuilder, graph: RegraspGraph, keys: list[tuple], tried: dict) -> MotionFailure | None:
        """The first handover of the chain whose taker cannot reach the tool (its pre-grasp pose
        or its approach blocked), checked before any of the chain's motions is planned."""
        for ka, kb in zip(keys, keys[1:]):
            if ka[0] != kb[0]:
                if (ka, kb) not in tried:
                    tried[(ka, kb)] = builder.handover_failure(graph.node(ka), graph.node(kb), (ka, kb))
                if tried[(ka, kb)] is not None:
                    return tried[(ka, kb)]
        return None

    def _clashing_handover(self, graph: RegraspGraph, keys: list[tuple]) -> tuple | None:
        """The first handover of the chain whose two arms collide at the pose or the taker's pre-pose."""
        robot, stroke = self.cell.robot, self.cell.config.gripper_stroke
        for ka, kb in zip(keys, keys[1:]):
            if ka[0] == kb[0]:
                continue
            na, nb = graph.node(ka), graph.node(kb)
            grasp_a, grasp_b = self.grasps[na.grasp], self.grasps[nb.grasp]
            query = CollisionQuery(
                holding=na.arm,
                tcp_T_tool=grasp_a.tcp_T_tool,
                openings={na.arm: grasp_a.width, nb.arm: min(grasp_b.opening, stroke)},
                touching=frozenset({na.arm, nb.arm}),
                cable=self.constraints.cable_collision,
            )
            Q = np.array([robot.full_q(**{f"q_{na.arm}": na.q, f"q_{nb.arm}": q_b}) for q_b in (nb.q, nb.q_pre)])
            if not self.cell.prepare(query).check(Q).all():
                return (ka, kb)
        return None

    # -- the task ------------------------------------------------------------------------
    def plan(self, seed: int | None = None, time_limit: float | None = None) -> Plan:
        try:
            return self._plan(seed, time_limit)
        finally:
            release_free_heap()  # what the searches took and freed goes back to the system, for a long-lived process

    def _plan(self, seed: int | None, time_limit: float | None) -> Plan:
        seed = self.task.seed if seed is None else seed
        if not 0 <= seed <= MAX_SEED:
            raise ConfigError(f"seed: {seed} is out of range [0, {MAX_SEED}]")
        time_limit = self.task.time_limit_s if time_limit is None else time_limit
        t0 = time.perf_counter()
        held = self.ends.held(self.grasps)
        # The timed samples go on from the start's accumulators: Γ in the hand that holds the tool, the twist in any case.
        grip = None if held is None else (held[0], np.round(held[1].tcp_T_tool, 9).tobytes())
        self.clock = Clock(grip=grip, acc=self._start_accumulators())
        self.timer.stats = dict.fromkeys(self.timer.stats, 0.0)
        self._done = 0.0
        self._stage("databases", 0, 0)
        self.check_goals()
        settings = MotionSettings(self.planner, seed, t0 + time_limit, self.task.motion_time_limit_s, self.task.motion_edge_budget)
        ends = self.ends
        start = start_state(self.cell, ends.q_start, ends.world_T_tool, ends.held(self.grasps), self._start_accumulators())
        builder = SequenceBuilder(self.cell, self.grasps, self.constraints, settings, start)
        chain: list[str] = []
        legs: list[int] = []
        current, pick_arm = KeyPose("start", "start", ends.world_T_tool), self.task.pick_arm
        try:
            for i, (name, T) in enumerate(zip(self.task.goal_names, self.task.goals), 1):
                goal = KeyPose(name, "goal", T)
                last = i == len(self.task.goals)
                hold = self.task.end == "hold" and last
                names = self._plan_leg(builder, current, goal, pick_arm, seed + 7919 * i, i, hold, ends.q_end if last else None)
                legs += [i] * (len(builder.elements) - len(legs))
                chain += names if not chain else names[1:]
                current, pick_arm = goal, None
            chain.append({"hold": "held", "home": "home"}.get(self.task.end, "end"))
        except (NoSequence, PlanningTimeout) as exc:
            self.failures[f"search: {exc}"] += 1
            return self._plan_file([], "no_solution", time.perf_counter() - t0, seed, chain)
        self.segment_elements = list(zip(legs, builder.elements))
        plan = self._plan_file(builder.segments, "success", time.perf_counter() - t0, seed, chain)
        plan.status = label(plan.max_theta(), plan.max_gamma(), plan.thresholds)
        return plan

    def thresholds(self) -> Thresholds:
        """The task's thresholds (a plan is labelled against these in either mode)."""
        c = self.task.constraints
        return Thresholds(
            bending_max_deg=c.bending_max_deg,
            accumulation_max_deg=c.accumulation_max_deg,
            twist_max_deg=c.twist_max_deg if self.constraints.twist else None,
            region_half_width_deg=c.w_theta_deg,
            region_polar_margin_deg=c.w_phi_deg,
        )

    def _plan_file(self, segments: list, status: str, elapsed: float, seed: int, chain: list[str]) -> Plan:
        return Plan(
            task=self.task.source,
            mode=self.mode,
            planner=self.planner,
            objective=self.objective,
            cell={"path": str(self.cell.config.source.resolve()), "digest": self.cell.digest},
            failures=dict(sorted(self.failures.items())),
            first_failure=self.first_failure,
            seed=int(seed),
            status=status,
            planning_time_s=elapsed,
            anchor=np.asarray(self.cell.anchor),
            thresholds=self.thresholds(),
            segments=segments,
            key_poses=chain,
            joint_names=self.cell.robot.joint_names,
            limits=self.timer.limits.to_json(),
            timing={k: round(v, 6) for k, v in self.timer.stats.items()},
        )


def plan_task(
    task: Task,
    mode: str = "proposed",
    seed: int | None = None,
    time_limit: float | None = None,
    cell: WorkCell | None = None,
    planner: str | None = None,
    objective: str | None = None,
) -> Plan:
    """Plan a task end to end and return the plan (its status says whether it succeeded).

    ``planner`` names an OMPL planner of the registry (``tetherplan.motion.planners``);
    default: the task's ``planner.name``.  ``objective``: ``shortest`` (a random chain among
    those with the fewest key poses) or ``low_torque`` (among those, the lowest static wrist
    load); default: the task's, else ``low_torque`` in proposed mode and ``shortest`` in
    unconstrained mode.
    """
    if cell is None:
        cell = WorkCell.from_file(task.cell)
    return Planner(cell, task, mode, planner, objective).plan(seed, time_limit)
