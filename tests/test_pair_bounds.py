"""Which pairs reach Coal's narrow phase: the compiled pair bounds, the geometry pools shared
across gripper openings, and verdicts that do not depend on what was checked before."""

import numpy as np
import pinocchio as pin
import pytest

import reference as ref
from tetherplan import kernels
from tetherplan.cell.batches import CHUNK, chunks
from tetherplan.cell.coal_model import kinematic_tree, local_boxes
from tetherplan.cell.query import CollisionQuery


@pytest.fixture(scope="module")
def packed(cell, evaluator):
    """Random held-tool states, packed as the collision model's joint vectors (one column each)."""
    lower, upper = cell.robot.limits("left")
    q_arm = np.random.default_rng(11).uniform(lower, upper, (400, 6))
    columns, _ = evaluator.checker._batch(evaluator.full(q_arm), None)
    return q_arm, columns


def test_the_bounds_let_through_every_pair_that_collides(cell, evaluator, packed):
    """Conservative: a pair the narrow phase finds in collision is never culled, one state at a
    time or a batch at once."""
    checker, model = evaluator.checker, cell.collision.model
    geom = checker.geom
    data, gdata = model.createData(), pin.GeometryData(geom)
    _, columns = packed
    colliding = 0
    for k in range(columns.shape[1]):
        pin.computeCollisions(model, data, geom, gdata, columns[:, k], False)
        active = checker.bounds.overlapping(columns[:, k : k + 1].copy())
        for p, pair in enumerate(geom.collisionPairs):
            if gdata.collisionResults[p].isCollision():
                colliding += 1
                assert active[pair.first, pair.second], (k, geom.geometryObjects[pair.first].name, geom.geometryObjects[pair.second].name)
    assert colliding > 50, "the states must collide often enough for the test to mean anything"
    union = checker.bounds.overlapping(columns)
    single = np.any([checker.bounds.overlapping(columns[:, k : k + 1].copy()) for k in range(columns.shape[1])], axis=0)
    assert not (single & ~union).any()


def test_the_bounds_cull_most_pairs_of_a_short_motion(cell, evaluator):
    q1 = cell.robot.arm_q(cell.robot.q_home, "left")
    _, _, _, _, _, _, cable_ok, columns, lengths_ok = evaluator.kernel.motion(q1, q1 + 0.2, np.zeros(3))
    assert cable_ok and lengths_ok and columns.shape[1] > 2
    active = evaluator.checker.bounds.overlapping(columns)
    assert 0 < active.sum() < len(evaluator.checker.geom.collisionPairs) / 4


def test_a_column_range_is_bounded_as_its_slice(evaluator, packed):
    _, columns = packed
    bounds = evaluator.checker.bounds
    np.testing.assert_array_equal(bounds.overlapping(columns, 10, 5), bounds.overlapping(columns[:, 10:15].copy()))
    np.testing.assert_array_equal(bounds.overlapping(columns, 390), bounds.overlapping(columns[:, 390:].copy()))
    with pytest.raises(ValueError, match="out of range"):
        bounds.overlapping(columns, 399, 2)
    with pytest.raises(ValueError, match="fewer rows"):
        bounds.overlapping(columns[:10].copy())


def test_the_bounds_refuse_a_malformed_model(cell):
    joints, placements, axes = kinematic_tree(cell.collision.model)
    objects = local_boxes(cell.collision.geom)
    pairs = np.array([[0, 1]], np.int64)
    kernels.PairBounds(joints, placements, axes, *objects, pairs)
    bad = joints.copy()
    bad[3, 1] = 5  # a parent after its child
    with pytest.raises(ValueError, match="earlier parent"):
        kernels.PairBounds(bad, placements, axes, *objects, pairs)
    with pytest.raises(ValueError, match="one placement and axis per joint"):
        kernels.PairBounds(joints, placements[:-1].copy(), axes, *objects, pairs)
    with pytest.raises(ValueError, match="pair out of range"):
        kernels.PairBounds(joints, placements, axes, *objects, np.array([[0, 99]], np.int64))


def test_verdicts_do_not_depend_on_what_was_checked_before(evaluator, packed):
    """GJK starts from the same guess in every call, so the order of the checks changes nothing."""
    q_arm, _ = packed
    forward = [evaluator.state_valid(q) for q in q_arm]
    order = np.random.default_rng(5).permutation(len(q_arm))
    backward = [evaluator.state_valid(q_arm[k]) for k in order[::-1]]
    assert forward == [backward[len(q_arm) - 1 - i] for i in np.argsort(order)]
    assert forward == [ref.state_valid(evaluator, q) for q in q_arm]


def test_one_pool_serves_every_gripper_opening(cell):
    """Fingers are moved in the shared pool to each query's opening: the verdicts match a broad
    phase built for that opening alone, whichever opening was checked last."""
    lower, upper = cell.robot.limits("left")
    Q = np.tile(cell.robot.q_home, (300, 1))
    Q[:, :6] = np.random.default_rng(2).uniform(lower, upper, (300, 6))
    queries = [CollisionQuery(openings={"left": w, "right": 0.06}, moving=frozenset({"left"})) for w in (0.0, 0.085, 0.03)]
    checkers = [cell.prepare(q) for q in queries]
    assert len({id(c._pool) for c in checkers}) == 1 and len({c.key for c in checkers}) == 3
    for checker in checkers + checkers[::-1]:
        Qx, ok = checker._batch(Q, None)
        expected = ~np.asarray(pin.computeCollisionsInParallel(1, ref.broad_phase(checker), Qx, True, False), bool) & ok
        np.testing.assert_array_equal(checker.check(Q), expected)


def test_first_collision_finds_a_colliding_state_or_none(cell, evaluator, packed):
    q_arm, _ = packed
    Q = evaluator.full(q_arm)
    free = evaluator.checker.check(Q)
    hit = evaluator.checker.first_collision(Q)
    assert hit is not None and not free[hit]
    assert evaluator.checker.first_collision(Q[free]) is None


def test_chunks_are_runs_of_close_states():
    Q = np.zeros((70, 12))
    assert chunks(Q) == [(0, CHUNK), (CHUNK, 2 * CHUNK), (2 * CHUNK, 70)]
    Q[5:] = 1.0  # a jump: the runs break there
    assert chunks(Q)[:2] == [(0, 5), (5, 5 + CHUNK)]
    assert chunks(np.random.default_rng(0).uniform(-3, 3, (4, 12))) == [(0, 1), (1, 2), (2, 3), (3, 4)]
    assert chunks(np.zeros((0, 12))) == []
