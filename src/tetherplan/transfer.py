"""Transfer motions: one arm carries the tool from one configuration to another with OMPL's RRT."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from .cable import gamma
from .held_tool import CableConstraints, HeldToolEvaluator
from .ompl_plugins import CableMotionValidator, CableValidityChecker, joints_of, make_space, set_state
from .workcell import WorkCell

ou.setLogLevel(ou.LOG_WARN)
RRT_RANGE = 1.0  # rad: joint-space step of one RRT extension
GOAL_BIAS = 0.2
CONNECT_SHARE = 0.7  # of a held-tool motion's budget given to the bidirectional attempt
EDGE_BUDGET = 2500  # motion-validator calls per motion: the budget that keeps planning deterministic


@dataclass
class TransferPath:
    """A dense joint path of the moving arm with the cable state at every waypoint."""

    q: np.ndarray  # (M,6), consecutive joint steps <= 0.05 rad
    theta_deg: np.ndarray
    gamma_deg: np.ndarray
    a_theta: np.ndarray
    a_phi: np.ndarray
    planning_time_s: float
    stats: dict = field(default_factory=dict)

    @property
    def end_accumulators(self) -> tuple[float, float]:
        return float(self.a_theta[-1]), float(self.a_phi[-1])


@dataclass
class TransferFailure:
    """Why no path was returned: ``timeout``, ``invalid_start`` or ``invalid_goal``."""

    reason: str
    planning_time_s: float
    detail: str = ""


def evaluate_path(evaluator: HeldToolEvaluator, waypoints: np.ndarray, start=(0.0, 0.0)) -> TransferPath:
    """Densify a coarse path (>= 2 waypoints) and recompute theta and the accumulators along it."""
    edges, a = [], start
    for q1, q2 in zip(waypoints[:-1], waypoints[1:]):
        edges.append(evaluator.edge(q1, q2, a, check_collision=False))
        a = (edges[-1].a_theta[-1], edges[-1].a_phi[-1])

    def joined(attr: str) -> np.ndarray:
        # Each edge starts where the previous one ended: keep that shared state once.
        return np.concatenate([getattr(e, attr)[k > 0 :] for k, e in enumerate(edges)])

    a_theta, a_phi = joined("a_theta"), joined("a_phi")
    return TransferPath(joined("q"), joined("theta_deg"), gamma(a_theta, a_phi), a_theta, a_phi, 0.0)


def plan_transfer(
    cell: WorkCell,
    arm: str,
    tcp_T_tool: np.ndarray,
    q_start: np.ndarray,
    q_goal: np.ndarray,
    q_other: np.ndarray,
    constraints: CableConstraints = CableConstraints(),
    seed: int = 0,
    time_limit: float = 10.0,
    start_accumulators=(0.0, 0.0),
    opening: float = 0.0,
    edge_budget: int | None = None,
) -> TransferPath | TransferFailure:
    """Plan the held-tool motion of ``arm`` from ``q_start`` to ``q_goal`` with RRT.

    The other arm stays at ``q_other``.  ``start_accumulators`` carries (A_theta, A_phi) in
    from an earlier transfer with the same grasp.  With ``edge_budget`` the search ends after
    that many motion checks (deterministic); without, only ``time_limit`` ends it.
    """
    t0 = time.perf_counter()
    evaluator = HeldToolEvaluator(cell, arm, tcp_T_tool, q_other, constraints, opening)
    return plan_motion(evaluator, q_start, q_goal, start_accumulators, seed, time_limit, t0, edge_budget)


def plan_motion(evaluator, q_start, q_goal, start_accumulators=(0.0, 0.0), seed=0, time_limit=10.0, t0=None, edge_budget: int | None = EDGE_BUDGET):
    """Plan one arm's motion for any evaluator (held tool or transit): straight if valid, else search.

    The search stops after ``edge_budget`` motion checks, so that the same seed gives the same
    path whatever the machine's speed; ``time_limit`` is a hard cap on top.
    """
    t0 = time.perf_counter() if t0 is None else t0
    q_start, q_goal = np.asarray(q_start, float), np.asarray(q_goal, float)
    for name, q in (("invalid_start", q_start), ("invalid_goal", q_goal)):
        if not evaluator.states_valid(q[None])[0]:
            return TransferFailure(name, time.perf_counter() - t0, "in collision or over the bending threshold")
    direct = evaluator.edge(q_start, q_goal, start_accumulators)
    if direct.valid:
        path = evaluate_path(evaluator, np.array([q_start, q_goal]), start_accumulators)
        path.planning_time_s = time.perf_counter() - t0
        path.stats = {"planner": "straight", "edges": 1, "states": len(direct.q) - 1, "tree_vertices": 0}
        return path
    deadline = t0 + time_limit
    carries = getattr(evaluator, "carries_accumulation", False)
    # Bidirectional search cannot carry Gamma from the start, so with the accumulation
    # constraint on it searches without it and its whole path is then re-validated; only
    # when that fails does the unidirectional RRT, which carries Gamma, take over.
    share = CONNECT_SHARE if carries else 1.0
    relaxed = evaluator.relaxed() if carries else evaluator
    budget = float("inf") if edge_budget is None else edge_budget
    connect_deadline = deadline if edge_budget is not None else t0 + share * time_limit
    path = _search(relaxed, evaluator, q_start, q_goal, start_accumulators, seed, connect_deadline, "RRTConnect", share * budget)
    if path is None and carries:
        path = _search(evaluator, evaluator, q_start, q_goal, start_accumulators, seed, deadline, "RRT", (1 - share) * budget)
    if path is None:
        return TransferFailure("timeout", time.perf_counter() - t0, f"no path within {budget:g} motion checks or {time_limit:.1f} s")
    path.planning_time_s = time.perf_counter() - t0
    return path


def _seed_ompl(seed: int) -> None:
    """Re-seed OMPL's global seed generator so the same seed gives the same tree in-process.

    OMPL logs an error when re-seeding after its first sampler exists, yet re-seeding does
    restart the seed sequence (every RNG made afterwards repeats), so the log is muted.
    """
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed) + 1)  # OMPL reserves seed 0
    ou.setLogLevel(ou.LOG_WARN)


@dataclass
class RRTProblem:
    """OMPL objects of one transfer query; kept together so nanobind keeps them alive."""

    space: ob.CompoundStateSpace
    si: ob.SpaceInformation
    checker: CableValidityChecker
    validator: CableMotionValidator
    pdef: ob.ProblemDefinition
    planner: og.RRT | og.RRTConnect

    def tree(self) -> ob.PlannerData:
        data = ob.PlannerData(self.si)
        self.planner.getPlannerData(data)
        return data


def setup_rrt(evaluator, q_start, q_goal, start_acc=(0.0, 0.0), seed: int = 0, planner_name: str = "RRT") -> RRTProblem:
    """An OMPL planner over the arm's joints with the cable plugins installed.

    ``RRT`` (unidirectional) carries the accumulators from the start along every edge;
    ``RRTConnect`` grows a tree from the goal too, so its metadata means nothing there.
    """
    _seed_ompl(seed)
    space = make_space(*evaluator.robot.limits(evaluator.arm))
    si = ob.SpaceInformation(space)
    checker = CableValidityChecker(si, evaluator)
    validator = CableMotionValidator(si, evaluator)
    si.setStateValidityChecker(checker)
    si.setMotionValidator(validator)
    si.setup()
    start, goal = si.allocState(), si.allocState()
    set_state(start, q_start, start_acc)
    set_state(goal, q_goal)
    pdef = ob.ProblemDefinition(si)
    pdef.setStartAndGoalStates(start, goal, 1e-6)
    planner = og.RRT(si) if planner_name == "RRT" else og.RRTConnect(si)
    planner.setRange(RRT_RANGE)
    if planner_name == "RRT":
        planner.setGoalBias(GOAL_BIAS)
    planner.setProblemDefinition(pdef)
    planner.setup()
    return RRTProblem(space, si, checker, validator, pdef, planner)


def _search(search_evaluator, evaluator, q_start, q_goal, start_acc, seed, deadline, planner_name, edges):
    """One OMPL search of at most ``edges`` motion checks, shortcut, then dense re-validation."""
    problem = setup_rrt(search_evaluator, q_start, q_goal, start_acc, seed, planner_name)
    v = problem.validator
    stop = ob.PlannerTerminationCondition(lambda: v.edges >= edges or time.perf_counter() > deadline)
    problem.planner.solve(stop)
    if not problem.pdef.hasExactSolution():
        return None
    solution = problem.pdef.getSolutionPath()
    raw = _waypoints(solution)
    og.PathSimplifier(problem.si).reduceVertices(solution)
    stats = {"planner": planner_name, "edges": v.edges, "states": v.states, "tree_vertices": problem.tree().numVertices()}
    for waypoints in (_waypoints(solution), raw):
        path = evaluate_path(evaluator, waypoints, start_acc)
        if evaluator.path_within_limits(path):
            path.stats = stats
            return path
    return None


def _waypoints(path: og.PathGeometric) -> np.ndarray:
    return np.array([joints_of(path.getState(k)) for k in range(path.getStateCount())])
