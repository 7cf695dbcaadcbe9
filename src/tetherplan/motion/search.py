"""One arm's motion: the straight joint move if it is valid, else the shortest valid move
through one corner of the joint box between start and goal, else an OMPL search.

Every path this module returns has been evaluated densely from the start's accumulators and
is within every enforced limit, whatever the planner: a forward tree carries Γ and the twist on
its edges, anything else searches with both relaxed and its path is re-validated, falling back to
a forward RRT that carries them when that path breaks a limit (``tetherplan.motion.planners`` says which
planner is which).
"""

from __future__ import annotations

import functools
import itertools
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from ..cable.constraints import CableConstraints
from ..cell.workcell import WorkCell
from ..defaults import EDGE_BUDGET, MOTION_TIME_LIMIT_S, PLANNER
from ..errors import MotionFailure
from ..model.path import DensePath
from .evaluators import NO_ACCUMULATION, Accumulators, HeldToolEvaluator, MotionEvaluator
from .ompl_plugins import ArmSpace, CableMotionValidator, CableValidityChecker
from .planners import FALLBACK, PlannerSpec, planner_spec

ROPE_DELTA = 1.0  # rad between the rope shortcutter's anchors (OMPL's default) ...
ROPE_ANCHORS = 8  # ... or fewer anchors than this on a long path
# About this share of a held-tool motion's edge budget goes to a relaxed search (its stop is polled between the
# planner's iterations, so it may run a connect step over) ...
RELAXED_SHARE = 0.7
# ... and about this share (of the checks, or without a budget of the time) to the forward tree after a relaxed
# path that broke Γ_t or the twist limit.  With all that was left, 13-15 % of such trees succeeded, half of those
# within this share, and the failed ones spent 44 % (dual UR3) and 63 % (Baxter) of all the benchmarks' search
# checks; with this share every plan still succeeds on 0.65x and 0.52x of them (scripts/fallback_budget.py).
FALLBACK_SHARE = 0.2

# How a motion was found (``DensePath.stats["search"]``).
STRAIGHT = "straight"  # the direct joint move was valid
CORNER = "corner"  # two straight joint moves: some joints first, then the others
SEARCH = "search"  # a search with nothing to carry (no tool in hand, or Γ off)
CARRIED = "carried"  # a forward tree carrying Γ along its edges
REVALIDATED = "relaxed+revalidated"  # a search with Γ relaxed, its path re-validated from the start


def plan_transfer(
    cell: WorkCell,
    arm: str,
    tcp_T_tool: np.ndarray,
    q_start: np.ndarray,
    q_goal: np.ndarray,
    q_other: np.ndarray,
    constraints: CableConstraints | None = None,
    seed: int = 0,
    time_limit: float = MOTION_TIME_LIMIT_S,
    start_accumulators: Accumulators = NO_ACCUMULATION,
    opening: float = 0.0,
    edge_budget: int | None = EDGE_BUDGET,
    planner: str = PLANNER,
) -> DensePath:
    """Plan the held-tool motion of ``arm`` from ``q_start`` to ``q_goal``; the other arm at ``q_other``.

    ``start_accumulators`` carries (A_Θ, A_φ) in from an earlier motion with the same grasp, and the twist from
    the plan's earlier motions.
    The search ends after ``edge_budget`` motion checks (deterministic) or ``time_limit``
    seconds, whichever comes first; the straight move and the corner moves (at most 1 + 124
    edge checks) are tried before it and counted in ``stats["edges"]``, not in the budget.  Raises :class:`~tetherplan.errors.MotionFailure`.
    """
    t0 = time.perf_counter()
    evaluator = HeldToolEvaluator(cell, arm, tcp_T_tool, q_other, constraints, opening)
    return plan_motion(evaluator, q_start, q_goal, start_accumulators, seed, time_limit, edge_budget, planner, t0)


def plan_motion(
    evaluator: MotionEvaluator,
    q_start: np.ndarray,
    q_goal: np.ndarray,
    start_accumulators: Accumulators = NO_ACCUMULATION,
    seed: int = 0,
    time_limit: float = MOTION_TIME_LIMIT_S,
    edge_budget: int | None = EDGE_BUDGET,
    planner: str = PLANNER,
    t0: float | None = None,
) -> DensePath:
    """Plan one arm's motion for any evaluator (held tool or transit)."""
    t0 = time.perf_counter() if t0 is None else t0
    spec = planner_spec(planner)
    q_start, q_goal = np.asarray(q_start, float), np.asarray(q_goal, float)
    for reason, q in (("invalid_start", q_start), ("invalid_goal", q_goal)):
        if not evaluator.states_valid(q[None])[0]:
            raise MotionFailure(reason, "in collision or over the bending threshold", time.perf_counter() - t0)
    direct = evaluator.edge(q_start, q_goal, start_accumulators)
    if direct.valid:
        return _done(direct.path, t0, planner=STRAIGHT, search=STRAIGHT, edges=1, states=len(direct.path) - 1, tree_vertices=0)
    corner, tried = corner_path(evaluator, q_start, q_goal, start_accumulators)
    if corner is not None:
        return _done(corner, t0, planner=CORNER, search=CORNER, edges=1 + tried, states=len(corner) - 1, tree_vertices=0)
    budget = float("inf") if edge_budget is None else float(edge_budget)
    query = _Query(evaluator, q_start, q_goal, start_accumulators, seed, t0 + time_limit)
    if not evaluator.carries_accumulation or spec.carries_metadata:
        path, used, _ = query.run(spec, evaluator, budget, CARRIED if evaluator.carries_accumulation else SEARCH)
    else:
        # Without an edge budget the relaxed search gets the same share of the time instead.
        share_deadline = None if edge_budget is not None else t0 + RELAXED_SHARE * time_limit
        path, used, found = query.run(spec, evaluator.relaxed(), RELAXED_SHARE * budget, REVALIDATED, share_deadline)
        if path is None and found:
            # A relaxed path that broke Γ_t or the twist limit: a forward tree carrying them gets FALLBACK_SHARE more.
            # Where the relaxed search found no path at all, a tree under more constraints with less budget seldom
            # does (after 2 of 36 such searches in the dual UR3's benchmarks, docs/method.md): the motion fails there.
            tree_deadline = None if edge_budget is not None else min(query.deadline, time.perf_counter() + FALLBACK_SHARE * time_limit)
            path, more, _ = query.run(FALLBACK, evaluator, min(budget - used, FALLBACK_SHARE * budget), CARRIED, tree_deadline)
            used += more
    if path is None:
        # Nothing the clock decides in the text (seconds, or the checks made without a budget): it goes into the plan
        # file's first_failure, which the same seed must reproduce.
        spent = f"after {used:g} of {edge_budget:g} motion checks" if edge_budget is not None else "without an edge budget"
        raise MotionFailure("no_path", f"no valid path {spent} (time limit {time_limit:.1f} s)", time.perf_counter() - t0)
    return _done(path, t0, **{**path.stats, "edges": path.stats["edges"] + 1 + tried})


@functools.cache
def _corner_masks(dof: int) -> np.ndarray:
    """Every proper, non-empty subset of the joints as a 0/1 row (lexicographic, so ties break the same way)."""
    masks = np.array([m for m in itertools.product((0.0, 1.0), repeat=dof) if 0 < sum(m) < dof])
    masks.flags.writeable = False  # cached: shared by every call
    return masks


def corner_path(
    evaluator: MotionEvaluator, q_start: np.ndarray, q_goal: np.ndarray, start: Accumulators = NO_ACCUMULATION
) -> tuple[DensePath | None, int]:
    """The shortest valid path that moves some joints to their goal values first, then the rest.

    Its via point is a corner of the box spanned by start and goal; the corners are tried in
    order of path length (each edge densely evaluated from the accumulators it inherits, first
    failure ends a candidate; corners in collision are skipped after one batched check), so the
    first valid one is the shortest.  A cable or a link that blocks the straight move often
    lies across one diagonal of that box only: benchmark 4's way home past the resting tool's
    cable took RRTConnect ~800 motion checks and takes 5 edge checks here.
    Returns the path (None if no corner is valid) and the edge checks spent.
    """
    delta = q_goal - q_start
    masks = _corner_masks(len(delta))
    lengths = np.linalg.norm(masks * delta, axis=1) + np.linalg.norm((1.0 - masks) * delta, axis=1)
    vias = q_start + masks[np.argsort(lengths, kind="stable")] * delta
    # A joint that does not move makes pairs of corners coincide, and some with the start or
    # the goal (the straight move again): each distinct corner once, in order.
    _, first = np.unique(vias, axis=0, return_index=True)
    vias = vias[np.sort(first)]
    vias = vias[(vias != q_start).any(axis=1) & (vias != q_goal).any(axis=1)]
    # One batched check of the corners themselves: most are invalid (collision, cable length,
    # bending), and an edge check densifies and packs its whole edge before its first query.
    tried = 0
    for via in vias[evaluator.states_valid(vias)]:
        first = evaluator.edge(q_start, via, start)
        tried += 1
        if not first.valid:
            continue
        second = evaluator.edge(via, q_goal, first.path.end_accumulators)
        tried += 1
        if second.valid:
            return DensePath.join([first.path, second.path]), tried
    return None, tried


def _done(path: DensePath, t0: float, **stats: object) -> DensePath:
    path.stats = {**stats, "planning_time_s": time.perf_counter() - t0}
    return path


# OMPL's level while tetherplan's searches run (its INFO lines would flood the console);
# set this to ``ou.LOG_INFO`` or ``ou.LOG_DEBUG`` to see them.  The caller's level is restored.
OMPL_LOG_LEVEL = ou.LOG_WARN


@contextmanager
def ompl_log_level(level: ou.LogLevel) -> Iterator[None]:
    previous = ou.getLogLevel()
    ou.setLogLevel(level)
    try:
        yield
    finally:
        ou.setLogLevel(previous)


def seed_ompl(seed: int) -> None:
    """Re-seed OMPL's global seed generator so the same seed gives the same tree in-process.

    OMPL logs an error when re-seeding after its first sampler exists, yet re-seeding does
    restart the seed sequence (every RNG made afterwards repeats), so that one message is
    muted and the caller's log level restored.
    """
    with ompl_log_level(ou.LOG_NONE):
        ou.RNG.setSeed(int(seed) + 1)  # OMPL reserves seed 0


@dataclass(eq=False)
class Problem:
    """OMPL objects of one query, kept together so that nanobind keeps them alive."""

    arm_space: ArmSpace
    si: ob.SpaceInformation
    checker: CableValidityChecker
    validator: CableMotionValidator
    pdef: ob.ProblemDefinition
    planner: ob.Planner

    def tree(self) -> ob.PlannerData:
        """The planner's graph.  Not for BIT* in a long-lived process: its ``getPlannerData`` leaks
        the space information and with it the Python plugins and their evaluator."""
        data = ob.PlannerData(self.si)
        self.planner.getPlannerData(data)
        return data

    def tree_vertices(self) -> int | None:
        """The vertices of the planner's graph; None for BIT* (see :meth:`tree`: ~2 plugins kept
        per plan for the life of the process, which ``scripts/soak.py`` found; no other planner
        of the registry leaks)."""
        return None if isinstance(self.planner, og.BITstar) else self.tree().numVertices()

    def waypoints(self, path: og.PathGeometric) -> np.ndarray:
        return np.array([self.arm_space.joints(path.getState(k)) for k in range(path.getStateCount())])


def setup_problem(
    evaluator: MotionEvaluator, q_start: np.ndarray, q_goal: np.ndarray, start_acc: Accumulators, seed: int, spec: PlannerSpec
) -> Problem:
    """An OMPL planner over the arm's joints with the cable plugins installed, ready to solve."""
    seed_ompl(seed)
    arm_space = ArmSpace(*evaluator.robot.limits(evaluator.arm), metadata=spec.carries_metadata)
    si = ob.SpaceInformation(arm_space.space)
    checker = CableValidityChecker(si, arm_space, evaluator)
    validator = CableMotionValidator(si, arm_space, evaluator)
    si.setStateValidityChecker(checker)
    si.setMotionValidator(validator)
    si.setup()
    start, goal = si.allocState(), si.allocState()
    arm_space.set(start, q_start, start_acc)
    arm_space.set(goal, q_goal)
    pdef = ob.ProblemDefinition(si)
    pdef.setStartAndGoalStates(start, goal, 1e-6)
    objective = spec.objective(si)
    if objective is not None:
        pdef.setOptimizationObjective(objective)
    planner = spec.build(si)
    planner.setProblemDefinition(pdef)
    planner.setup()
    return Problem(arm_space, si, checker, validator, pdef, planner)


@dataclass(eq=False)
class _Query:
    evaluator: MotionEvaluator  # the full constraints: what every returned path must satisfy
    q_start: np.ndarray
    q_goal: np.ndarray
    start_acc: Accumulators
    seed: int
    deadline: float

    def run(
        self, spec: PlannerSpec, search_evaluator: MotionEvaluator, edges: float, search: str, deadline: float | None = None
    ) -> tuple[DensePath | None, int, bool]:
        """One search of at most ``edges`` motion checks, shortcut (vertex reduction, then rope), then
        dense re-validation of the shortest of (rope, reduced, raw) that keeps every limit.

        Returns the path (None when there is none within the limits), the edges used, and whether the planner reported
        a solution at all (a path that may break the limits its evaluator did not check).
        """
        deadline = self.deadline if deadline is None else deadline
        with ompl_log_level(OMPL_LOG_LEVEL):
            problem = setup_problem(search_evaluator, self.q_start, self.q_goal, self.start_acc, self.seed, spec)
            v = problem.validator
            stop = ob.PlannerTerminationCondition(lambda: v.edges >= edges or time.perf_counter() > deadline)
            problem.planner.solve(stop)
        if not problem.pdef.hasExactSolution():
            return None, v.edges, False
        solution = problem.pdef.getSolutionPath()
        raw = problem.waypoints(solution)
        simplifier = og.PathSimplifier(problem.si)
        simplifier.reduceVertices(solution)
        reduced = problem.waypoints(solution)
        # Rope shortcutting (OMPL 2) straightens what vertex reduction leaves; its sweep is
        # quadratic in the anchors, so long paths get coarser anchors.
        length = float(np.linalg.norm(np.diff(reduced, axis=0), axis=1).sum())
        simplifier.ropeShortcutPath(solution, max(ROPE_DELTA, length / ROPE_ANCHORS))
        stats = {
            "planner": spec.name,
            "search": search,
            "edges": v.edges,
            "states": v.states,
            "tree_vertices": problem.tree_vertices(),
        }
        # The reduced and raw paths' edges all went through the motion validator (collision,
        # bending); the rope's need not have (a rope path was seen crossing a collision the
        # validator catches), so its path is collision-checked densely here.  Γ is recomputed
        # from the start because only a forward tree's metadata means it.
        for waypoints, unchecked in ((problem.waypoints(solution), True), (reduced, False), (raw, False)):
            if not self._joins_start_and_goal(waypoints):
                continue  # e.g. AORRTC's "zero-length path" from the goal to itself
            path, free = self.evaluator.path(waypoints, self.start_acc, check_collision=unchecked)
            if free and self.evaluator.within_limits(path):
                path.stats = stats
                return path, v.edges, True
        return None, v.edges, True

    def _joins_start_and_goal(self, waypoints: np.ndarray) -> bool:
        return (
            len(waypoints) >= 2
            and np.allclose(waypoints[0], self.q_start, rtol=0.0, atol=1e-6)
            and np.allclose(waypoints[-1], self.q_goal, rtol=0.0, atol=1e-6)
        )
