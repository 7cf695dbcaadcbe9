"""The compiled kernels against the NumPy oracle (tests/reference.py): same numbers, same verdicts.

``scripts/bench_validity.py`` runs the same comparison on 100 000 states and 10 000 edges.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import reference as ref
from conftest import HELD_TCP_T_TOOL
from tetherplan import kernels
from tetherplan.cable.angles import AccumulationRegion, accumulate
from tetherplan.motion.planners import RRT_RANGE
from tetherplan.scene.robot import ur3_fk_batch


@pytest.fixture(scope="module")
def states(cell):
    lower, upper = cell.robot.limits("left")
    return np.random.default_rng(7).uniform(lower, upper, (2000, 6))


def random_edges(cell, count, seed=3):
    rng = np.random.default_rng(seed)
    lower, upper = cell.robot.limits("left")
    starts = rng.uniform(lower, upper, (count, 6))
    steps = rng.normal(size=(count, 6))
    return starts, np.clip(starts + RRT_RANGE * steps / np.linalg.norm(steps, axis=1, keepdims=True), lower, upper)


def test_forward_kinematics_and_quaternions_match_numpy(cell, states):
    np.testing.assert_allclose(ur3_fk_batch(states), ref.ur3_fk_batch(states), atol=1e-12)
    poses = cell.robot.tcp_poses_batch("left", states)
    np.testing.assert_allclose(
        poses, cell.robot.world_T_base["left"] @ ref.ur3_fk_batch(states) @ cell.robot.tool0_T_tcp["left"], atol=1e-12
    )
    np.testing.assert_allclose(kernels.quat_xyzw(poses[:, :3, :3]), ref.quat_xyzw(poses[:, :3, :3]), atol=1e-12)


def test_cable_state_matches_numpy(evaluator, states):
    poses = evaluator.tool_poses(states)
    b, theta = evaluator.cable(states, poses)
    b_ref, theta_ref = ref.cable(poses, evaluator.anchor)
    np.testing.assert_allclose(b, b_ref, atol=1e-12)
    np.testing.assert_allclose(theta, theta_ref, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)), min_size=1, max_size=40),
    st.floats(-180, 180),
    st.floats(0, 180),
    st.tuples(st.floats(-500, 500), st.floats(-500, 500)),
)
def test_accumulation_matches_numpy(dirs, theta_h, phi_h, start):
    b = np.array(dirs, dtype=float) + np.array([0.0, 0.0, 1e-3])
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    region = AccumulationRegion(theta_h, phi_h, 45.0, 30.0)
    for ours, theirs in zip(accumulate(b, region, start), ref.accumulate(b, region, start)):
        np.testing.assert_allclose(ours, theirs, atol=1e-9)


@pytest.mark.parametrize("n", [0, 1, 2, 3, 7, 16, 17, 33])
def test_bisection_order_is_a_permutation_that_starts_at_the_end(n):
    order = kernels.bisection_order(n)
    assert sorted(order.tolist()) == list(range(n))
    if n > 2:
        assert order[0] == n - 1 and order[1] == (n - 1) // 2


def test_packed_states_match_numpy(evaluator, states):
    Q = evaluator.full(states)
    poses = evaluator.tool_poses(states)
    ours, ok = evaluator.checker._batch(Q, poses)
    theirs, ok_ref = ref.pack(evaluator.checker, Q, poses)
    np.testing.assert_allclose(ours, theirs, atol=1e-12)
    np.testing.assert_array_equal(ok, ok_ref)


def test_single_states_give_the_reference_verdict(evaluator, states):
    ours = [evaluator.state_valid(q) for q in states]
    assert ours == [ref.state_valid(evaluator, q) for q in states]
    assert ours == evaluator.states_valid(states).tolist()
    assert 0.05 < np.mean(ours) < 0.95  # both verdicts occur


def test_edges_give_the_reference_states_and_verdict(cell, evaluator):
    starts, ends = random_edges(cell, 300)
    rng = np.random.default_rng(5)
    verdicts = []
    for q1, q2 in zip(starts, ends):
        start = tuple(rng.uniform(-60, 60, 2))
        edge = evaluator.edge(q1, q2, start)
        (Q, poses, theta, a_theta, a_phi), valid, free = ref.edge(evaluator, q1, q2, start)
        np.testing.assert_allclose(edge.path.q, Q, atol=1e-12)
        np.testing.assert_allclose(edge.path.tool_pose, poses, atol=1e-12)
        for ours, theirs in ((edge.path.theta_deg, theta), (edge.path.a_theta, a_theta), (edge.path.a_phi, a_phi)):
            np.testing.assert_allclose(ours, theirs, atol=1e-9)
        assert (edge.valid, edge.collision_free) == (valid, free)
        verdicts.append((valid, free))
    assert {(True, True), (False, False), (False, None)} <= set(verdicts)  # free, colliding, cable-rejected edges


def test_finer_and_relaxed_clones_rebuild_their_kernel_arguments(cell, evaluator):
    q1, q2 = random_edges(cell, 1)
    finer = evaluator.finer(5)
    assert len(finer.densify(q1[0], q2[0])[0]) > len(evaluator.densify(q1[0], q2[0])[0])
    relaxed = evaluator.relaxed()
    assert relaxed.kernel.params[3] == np.inf and evaluator.kernel.params[3] == evaluator.constraints.accumulation_max_deg


def test_transit_edges_match_the_former_numpy_edge(cell):
    """An arm moving past the tool held by the other arm: same dense states, same verdicts, at
    the default and at a 5x finer joint step."""
    from tetherplan.motion.evaluators import TransitEvaluator
    from tetherplan.scene.collision import CollisionQuery

    tool_pose = cell.robot.tcp_poses_batch("right", cell.robot.arm_q(cell.robot.q_home, "right")[None])[0] @ HELD_TCP_T_TOOL
    query = CollisionQuery(
        holding="right", tcp_T_tool=HELD_TCP_T_TOOL, openings={"right": 0.032}, touching=frozenset({"right"}), moving=frozenset({"left"})
    )
    transit = TransitEvaluator(cell, "left", cell.robot.q_home, query, tool_pose)
    verdicts = []
    for ev in (transit, transit.finer(5)):
        for q1, q2 in zip(*random_edges(cell, 150, seed=9)):
            edge = ev.edge(q1, q2)
            Q, free = ref.transit_edge(ev, q1, q2)
            np.testing.assert_array_equal(edge.path.q, Q)
            assert edge.collision_free == free
            verdicts.append(free)
    assert 0 < sum(verdicts) < len(verdicts)  # free and colliding edges both


def test_ik_branch_selection_matches_numpy(cell):
    """On IK branches of random poses, with missing branches, coinciding branches and joints that
    no 2*pi shift brings inside tightened limits: the same branches in the same order."""
    from tetherplan.scene.ik import raw_ik, select

    rng = np.random.default_rng(11)
    lower, upper = cell.robot.limits("left")
    raw = raw_ik(cell.robot, "left", cell.robot.tcp_poses_batch("left", rng.uniform(lower, upper, (300, 6))))
    raw[::7, 5:] = np.nan  # missing branches
    raw[1::5, 1] = raw[1::5, 0] + 1e-10  # a branch that coincides with the one before it
    raw[2::9, 3, 2] += 4 * np.pi  # the same branch a turn or two away
    seeds = rng.uniform(lower, upper, (300, 6))
    for lo, hi in ((lower, upper), (np.maximum(lower, -2.0), np.minimum(upper, 2.0))):
        ours, theirs = select(raw, seeds, lo, hi), ref.ik_select(raw, seeds, lo, hi)
        assert sum(map(len, ours)) > 50 and any(len(s) < 8 for s in ours)
        for a, b in zip(ours, theirs):
            np.testing.assert_array_equal(a, b)
    seeds[3, 2] = np.nan
    with pytest.raises(ValueError, match="IK seeds must be finite"):
        select(raw, seeds, lower, upper)
