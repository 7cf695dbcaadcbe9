"""The OMPL plugins: metadata carried along RRT edges, and cable-aware transfer motions."""

import time

import numpy as np
import pytest

from conftest import TRANSFER_ARM, TRANSFER_GOAL, TRANSFER_OPENING, TRANSFER_START, TRANSFER_TCP_T_TOOL, down_pose
from tetherplan import CableConstraints, DensePath, HeldToolEvaluator, MotionFailure, accumulation, plan_motion, plan_transfer
from tetherplan.cable.angles import MAX_STEP_DEG, max_step_deg, twist_deg
from tetherplan.motion import search
from tetherplan.motion.planners import PLANNERS
from tetherplan.motion.search import _corner_masks, corner_path, setup_problem
from tetherplan.regrasp.sequence import ALIAS_MARGIN_RAD, least_twist_target

ARM, OTHER = TRANSFER_ARM, "left"
TCP_T_TOOL, OPENING = TRANSFER_TCP_T_TOOL, TRANSFER_OPENING
Q_START, Q_GOAL = TRANSFER_START, TRANSFER_GOAL
PROPOSED = CableConstraints()
# The paper's two constraints alone: this transfer's Γ-safe paths turn the tool 150-350° about its axis
# (test_the_twist_limit_binds_on_this_transfer), so with the twist limit some seeds find none.
PAPER = CableConstraints(twist=False)
UNCONSTRAINED = PROPOSED.without_cable()


@pytest.fixture(scope="module")
def q_other(cell):
    return cell.robot.arm_q(cell.robot.q_home, OTHER)


@pytest.fixture(scope="module")
def evaluator(cell, q_other):
    return HeldToolEvaluator(cell, ARM, TCP_T_TOOL, q_other, PROPOSED, OPENING)


def test_straight_transfer_violates_accumulation(evaluator):
    edge = evaluator.edge(Q_START, Q_GOAL)
    assert edge.path.gamma_deg.max() > 90.0
    assert not edge.valid
    assert evaluator.region.hand == "flange" and evaluator.region.contains(evaluator.cable(edge.path.q)[0]).any()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_unconstrained_planner_winds_the_cable(cell, q_other, seed):
    path = plan_transfer(cell, ARM, TCP_T_TOOL, Q_START, Q_GOAL, q_other, UNCONSTRAINED, seed=seed, opening=OPENING)
    assert isinstance(path, DensePath)
    assert path.stats["search"] in ("corner", "search")  # nothing to carry: Γ is off
    recomputed, _ = HeldToolEvaluator(cell, ARM, TCP_T_TOOL, q_other, PROPOSED, OPENING).path(path.q)
    assert recomputed.gamma_deg.max() > 90.0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_constrained_path_keeps_gamma_under_threshold(cell, q_other, evaluator, seed):
    path = plan_transfer(cell, ARM, TCP_T_TOOL, Q_START, Q_GOAL, q_other, PAPER, seed=seed, time_limit=30, opening=OPENING)
    assert path.stats["search"] in ("carried", "relaxed+revalidated")
    np.testing.assert_allclose(path.q[0], Q_START)
    np.testing.assert_allclose(path.q[-1], Q_GOAL, atol=1e-9)
    assert np.abs(np.diff(path.q, axis=0)).max() <= 0.05 + 1e-12
    b, theta = evaluator.cable(path.q)
    assert max_step_deg(b) <= MAX_STEP_DEG + 1e-9
    gamma = accumulation(b, evaluator.region)
    np.testing.assert_allclose(gamma, path.gamma_deg, atol=1e-6)
    np.testing.assert_allclose(theta, path.theta_deg, atol=1e-9)
    assert gamma.max() <= 90.0 and theta.max() <= 120.0
    assert np.all(evaluator.states_valid(path.q))


def test_the_twist_limit_binds_on_this_transfer(cell, q_other, evaluator):
    """Γ alone lets seed 3 turn the tool ~200° about its axis; with the twist limit the path keeps within 150°
    (carried on a forward tree, or re-validated from the start), and the dense recomputation agrees."""
    free = plan_transfer(cell, ARM, TCP_T_TOOL, Q_START, Q_GOAL, q_other, PAPER, seed=3, opening=OPENING)
    assert np.abs(free.twist_deg).max() > 180.0
    path = plan_transfer(cell, ARM, TCP_T_TOOL, Q_START, Q_GOAL, q_other, PROPOSED, seed=1, opening=OPENING)
    assert path.stats["search"] in ("carried", "relaxed+revalidated")
    assert np.abs(path.twist_deg).max() <= PROPOSED.twist_max_deg
    recomputed, _ = evaluator.path(path.q)
    np.testing.assert_allclose(recomputed.twist_deg, path.twist_deg, atol=1e-9)
    np.testing.assert_allclose(twist_deg(path.tool_pose), path.twist_deg, atol=1e-9)


def test_same_seed_same_path(cell, q_other):
    a = plan_transfer(cell, ARM, TCP_T_TOOL, Q_START, Q_GOAL, q_other, PAPER, seed=3, opening=OPENING)
    b = plan_transfer(cell, ARM, TCP_T_TOOL, Q_START, Q_GOAL, q_other, PAPER, seed=3, opening=OPENING)
    np.testing.assert_array_equal(a.q, b.q)


def _tree_path(data, v):
    chain = [v]
    while True:
        parents = data.getIncomingEdges(chain[-1])
        if not parents:
            return chain[::-1]
        chain.append(parents[0])


@pytest.mark.parametrize("name", ["RRT", "KPIECE1"])
def test_tree_metadata_matches_dense_recomputation(evaluator, name):
    problem = setup_problem(evaluator, Q_START, Q_GOAL, (0.0, 0.0, 0.0), 5, PLANNERS[name])
    assert problem.arm_space.metadata
    problem.planner.solve(2.0)
    data = problem.tree()
    assert data.numVertices() > 20
    space = problem.arm_space
    for v in range(data.numVertices()):
        chain = _tree_path(data, v)
        states = [data.getVertex(k).getState() for k in chain]
        stored = space.meta(states[-1])
        if len(chain) == 1:
            assert stored == (0.0, 0.0, 0.0)
            continue
        dense, _ = evaluator.path(np.array([space.joints(s) for s in states]))
        assert stored == pytest.approx(dense.end_accumulators, abs=1e-6)


def test_typed_failures(cell, q_other):
    blocked = cell.ik(ARM, down_pose([0.35, -0.25, cell.config.table_top_z - 0.02]))[0]  # gripper in the table
    with pytest.raises(MotionFailure) as failure:
        plan_transfer(cell, ARM, TCP_T_TOOL, blocked, Q_GOAL, q_other, PROPOSED, opening=OPENING)
    assert failure.value.reason == "invalid_start" and failure.value.exit_code == 1
    with pytest.raises(MotionFailure) as failure:
        plan_transfer(cell, ARM, TCP_T_TOOL, Q_START, blocked, q_other, PROPOSED, opening=OPENING)
    assert failure.value.reason == "invalid_goal"
    tight = CableConstraints(accumulation_max_deg=1.0)
    try:
        path = plan_transfer(cell, ARM, TCP_T_TOOL, Q_START, Q_GOAL, q_other, tight, time_limit=0.5, opening=OPENING)
    except MotionFailure as exc:
        assert exc.reason == "no_path"
    else:
        assert path.gamma_deg.max() <= 1.0


def _blocked_queries(evaluator, n=600):
    """Pairs of valid states around the transfer's goal whose straight move is invalid (seeded: the same pairs every run)."""
    rng = np.random.default_rng(0)
    for _ in range(n):
        a, b = Q_GOAL + rng.uniform(-1.0, 1.0, 6), Q_GOAL + rng.uniform(-1.0, 1.0, 6)
        if evaluator.states_valid(np.array([a, b])).all() and not evaluator.edge(a, b).valid:
            yield a, b


def _shortest_valid_corner(evaluator, a, b):
    """Every corner path evaluated in full; the shortest valid one (first in the masks' order on a tie)."""
    best = None
    for m in _corner_masks(6):
        via = a + m * (b - a)
        first = evaluator.edge(a, via)
        second = evaluator.edge(via, b, first.path.end_accumulators)
        length = np.linalg.norm(via - a) + np.linalg.norm(b - via)
        if first.valid and second.valid and (best is None or length < best[0]):
            best = (length, via)
    return None if best is None else best[1]


@pytest.mark.parametrize("constraints", [PROPOSED, UNCONSTRAINED], ids=["proposed", "unconstrained"])
def test_a_blocked_straight_move_takes_the_shortest_valid_corner(cell, q_other, constraints):
    evaluator = HeldToolEvaluator(cell, ARM, TCP_T_TOOL, q_other, constraints, OPENING)
    outcomes = set()
    for a, b in _blocked_queries(evaluator):
        via = _shortest_valid_corner(evaluator, a, b)
        path, tried = corner_path(evaluator, a, b)
        outcomes.add(via is not None)
        if via is None:
            # Every corner was tried: one edge from each collision-free corner, two where it passed.
            free = int(evaluator.states_valid(a + _corner_masks(6) * (b - a)).sum())
            assert path is None and free <= tried <= 2 * free
            continue
        # The path is the two densely evaluated edges through that corner, Γ carried across it.
        expected, valid = evaluator.path(np.array([a, via, b]), check_collision=True)
        assert valid and tried < 2 * len(_corner_masks(6))
        np.testing.assert_array_equal(path.q, expected.q)
        np.testing.assert_array_equal(path.gamma_deg, expected.gamma_deg)
        assert np.all(evaluator.states_valid(path.q)) and evaluator.within_limits(path)
        planned = plan_motion(evaluator, a, b)
        assert planned.stats["search"] == "corner" and planned.stats["edges"] == 1 + tried
        np.testing.assert_array_equal(planned.q, path.q)
    assert outcomes == {True, False}  # both kinds of query were met


def test_a_search_counts_the_corner_checks_it_made_first(cell, q_other, evaluator, monkeypatch):
    from tetherplan.motion import search

    none_valid, tried = corner_path(evaluator, Q_START, Q_GOAL)
    assert none_valid is None and tried > 0
    path = plan_transfer(cell, ARM, TCP_T_TOOL, Q_START, Q_GOAL, q_other, PAPER, seed=0, opening=OPENING)
    assert path.stats["search"] in ("carried", "relaxed+revalidated")
    # The same search (same seed), with the corner step reporting 1000 checks instead.
    monkeypatch.setattr(search, "corner_path", lambda *args: (None, 1000))
    again = plan_transfer(cell, ARM, TCP_T_TOOL, Q_START, Q_GOAL, q_other, PAPER, seed=0, opening=OPENING)
    np.testing.assert_array_equal(again.q, path.q)
    assert again.stats["edges"] - path.stats["edges"] == 1000 - tried


def test_corners_that_coincide_are_tried_once(cell, q_other):
    evaluator = HeldToolEvaluator(cell, ARM, TCP_T_TOOL, q_other, UNCONSTRAINED, OPENING)
    for a, b in _blocked_queries(evaluator):
        b = b.copy()
        b[1:4] = a[1:4]  # three joints still: 6 distinct corners of 62, none the start or the goal
        if evaluator.states_valid(b[None])[0] and not evaluator.edge(a, b).valid:
            break
    firsts = []
    edge = evaluator.edge
    evaluator.edge = lambda q1, q2, *rest: (firsts.append(q2) if np.array_equal(q1, a) else None) or edge(q1, q2, *rest)
    corner_path(evaluator, a, b)
    vias = np.array(firsts)
    assert 0 < len(vias) <= 6 and len(np.unique(vias, axis=0)) == len(vias)
    assert not any(np.array_equal(v, a) or np.array_equal(v, b) for v in vias)


def test_a_target_a_wrist_turn_the_wrong_way_round_is_swapped_for_its_least_twisting_alias(cell, q_other, evaluator):
    """The transfer's goal turned by whole turns of wrists 1 and 2: the same tool pose, but the straight move there
    twists the cable 221° (past the 150° limit); the alias chosen twists it least of all 8, and keeps the pose."""
    robot = cell.robot
    aliases = robot.aliases(ARM, Q_GOAL)
    assert len(aliases) == 8 and np.array_equal(aliases[0], Q_GOAL)
    lower, upper = robot.limits(ARM)
    assert np.all((aliases >= lower) & (aliases <= upper))
    poses = robot.tcp_poses_batch(ARM, aliases)
    np.testing.assert_allclose(poses, np.broadcast_to(poses[0], poses.shape), atol=1e-9)

    def peak(q):
        return np.abs(evaluator.densify(Q_START, q)[5]).max()

    wound = Q_GOAL + np.array([0.0, 0.0, 0.0, 2 * np.pi, -2 * np.pi, 0.0])
    assert peak(wound) > PROPOSED.twist_max_deg
    chosen = least_twist_target(evaluator, Q_START, wound, (0.0, 0.0, 0.0))
    inside = robot.aliases(ARM, wound, ALIAS_MARGIN_RAD)
    assert peak(chosen) == min(peak(q) for q in inside) == min(peak(q) for q in aliases) < 40.0
    turned = ~np.isclose(chosen, wound)
    assert np.all((chosen[turned] >= lower[turned] + ALIAS_MARGIN_RAD) & (chosen[turned] <= upper[turned] - ALIAS_MARGIN_RAD))
    np.testing.assert_allclose(robot.tcp_poses_batch(ARM, chosen[None])[0], poses[0], atol=1e-9)
    # A target within the limit, or a task without one, is kept as it is.
    assert least_twist_target(evaluator, Q_START, Q_GOAL, (0.0, 0.0, 0.0)) is Q_GOAL
    untwisted = HeldToolEvaluator(cell, ARM, TCP_T_TOOL, q_other, PAPER, OPENING)
    assert least_twist_target(untwisted, Q_START, wound, (0.0, 0.0, 0.0)) is wound


def test_aliases_take_the_whole_turns_inside_the_limits_and_never_slide_a_prismatic_joint():
    from tetherplan.cell.robot import TURN

    class Arm:  # what aliases reads of a RobotModel: one revolute joint with a 5-turn range, one prismatic
        def limits(self, arm):
            return np.array([-5 * np.pi, -1.0]), np.array([5 * np.pi, 1.0])

        def revolute(self, arm):
            return np.array([True, False])

    from tetherplan.cell.robot import RobotModel

    q = np.array([0.5, 0.3])
    got = RobotModel.aliases(Arm(), "left", q, turns=3)
    np.testing.assert_allclose(got[0], q)
    np.testing.assert_allclose(sorted(got[:, 0]), [0.5 + k * TURN for k in (-2, -1, 0, 1, 2)])
    assert np.all(got[:, 1] == 0.3)
    # A margin keeps a turned joint that far inside: 0.5 + 2 turns lies 2.64 rad below the upper limit.
    assert len(RobotModel.aliases(Arm(), "left", q, margin=2.7, turns=3)) == 4
    # One turn either way by default, however wide the limits.
    np.testing.assert_allclose(sorted(RobotModel.aliases(Arm(), "left", q)[:, 0]), [0.5 - TURN, 0.5, 0.5 + TURN])


def test_no_fallback_tree_after_a_relaxed_search_that_found_no_path(cell, q_other, monkeypatch):
    """A relaxed search that found no path at all ends the motion: a forward tree under more constraints with less of
    the budget would not find one either (the fallback runs only after a relaxed path that broke Γ or the twist)."""
    searches = []
    original = search._Query.run

    def run(self, spec, evaluator, edges, kind, deadline=None):
        searches.append(kind)
        return original(self, spec, evaluator, edges, kind, deadline)

    monkeypatch.setattr(search._Query, "run", run)
    with pytest.raises(MotionFailure) as failure:
        plan_transfer(cell, ARM, TCP_T_TOOL, Q_START, Q_GOAL, q_other, PROPOSED, seed=3, opening=OPENING, edge_budget=4)
    assert failure.value.reason == "no_path"
    assert searches == [search.REVALIDATED]
    # With the whole budget seed 3's relaxed path breaks a limit: the tree runs (and finds none either).
    searches.clear()
    with pytest.raises(MotionFailure):
        plan_transfer(cell, ARM, TCP_T_TOOL, Q_START, Q_GOAL, q_other, PROPOSED, seed=3, opening=OPENING)
    assert searches == [search.REVALIDATED, search.CARRIED]


def test_the_fallback_tree_gets_a_share_of_the_budget(cell, q_other, monkeypatch):
    """After a relaxed path that broke a limit the forward tree gets FALLBACK_SHARE of the budget, not all that is left
    (such trees succeed soon or not at all: scripts/fallback_budget.py), and the failure says what was spent."""
    given = []
    original = search._Query.run

    def run(self, spec, evaluator, edges, kind, deadline=None):
        path, used, found = original(self, spec, evaluator, edges, kind, deadline)
        given.append((kind, edges, used))
        return path, used, found

    monkeypatch.setattr(search._Query, "run", run)
    with pytest.raises(MotionFailure) as failure:
        plan_transfer(cell, ARM, TCP_T_TOOL, Q_START, Q_GOAL, q_other, PROPOSED, seed=3, opening=OPENING, edge_budget=2500)
    (relaxed, r_edges, r_used), (tree, t_edges, t_used) = given
    assert (relaxed, tree) == (search.REVALIDATED, search.CARRIED)
    assert r_edges == search.RELAXED_SHARE * 2500 and t_edges == search.FALLBACK_SHARE * 2500 < 2500 - r_used
    assert f"no valid path after {r_used + t_used:g} of 2500 motion checks" in str(failure.value)


def test_without_a_budget_the_fallback_tree_gets_a_share_of_the_time(cell, q_other, monkeypatch):
    """With no edge budget the shares are of the motion's time limit: the tree's deadline is FALLBACK_SHARE of it away.
    (The tree itself is not run: what it would find in its seconds depends on the machine.)"""
    given = []
    original = search._Query.run

    def run(self, spec, evaluator, edges, kind, deadline=None):
        given.append((kind, edges, deadline, time.perf_counter()))
        return original(self, spec, evaluator, edges, kind, deadline) if kind == search.REVALIDATED else (None, 0, False)

    monkeypatch.setattr(search._Query, "run", run)
    with pytest.raises(MotionFailure) as failure:
        plan_transfer(cell, ARM, TCP_T_TOOL, Q_START, Q_GOAL, q_other, PROPOSED, seed=3, opening=OPENING, edge_budget=None, time_limit=20.0)
    assert [g[0] for g in given] == [search.REVALIDATED, search.CARRIED]
    (_, edges, deadline, started) = given[1]
    assert edges == float("inf") and 0.0 < deadline - started <= search.FALLBACK_SHARE * 20.0
    assert failure.value.reason == "no_path" and "without an edge budget (time limit 20.0 s)" in str(failure.value)
    assert "motion checks" not in str(failure.value)  # without a budget their count is the clock's
