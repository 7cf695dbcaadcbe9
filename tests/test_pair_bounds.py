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


def two_bars(turn: float, gap: float) -> tuple[kernels.PairBounds, np.ndarray]:
    """Two parallel 1 m x 0.1 m x 0.1 m bars on free flyers, both turned ``turn`` rad about z, the second
    ``gap`` m beside the first (side by side, across their length): the bounds and the packed state."""
    joints = np.array([[1, -1, 0], [1, -1, 7]], np.int64)
    eye = np.repeat(np.eye(4)[None], 2, axis=0)
    boxes = np.repeat(np.array([[[-0.5, -0.05, -0.05], [0.5, 0.05, 0.05]]]), 2, axis=0)
    bounds = kernels.PairBounds(joints, eye, np.zeros((2, 3)), np.array([0, 1], np.int64), eye.copy(), boxes, np.array([[0, 1]], np.int64))
    quat = [0.0, 0.0, np.sin(turn / 2), np.cos(turn / 2)]  # (x, y, z, w)
    beside = (0.1 + gap) * np.array([-np.sin(turn), np.cos(turn), 0.0])
    return bounds, np.array([0.0, 0.0, 0.0, *quat, *beside, *quat])[:, None].copy()


def test_boxes_whose_aabbs_overlap_but_which_are_apart_are_culled():
    """Two bars side by side at 45°: their world AABBs overlap, the bars do not; the separating-axis test of the
    oriented boxes drops the pair, and keeps it once they touch or come within ten times Coal's GJK tolerance."""
    bounds, apart = two_bars(np.pi / 4, 0.02)
    assert not bounds.overlapping(apart)[0, 1]
    assert bounds.overlapping(two_bars(np.pi / 4, -0.02)[1])[0, 1]
    for turn in (0.0, np.pi / 4):
        assert bounds.overlapping(two_bars(turn, 5e-6)[1])[0, 1]  # within the margin (Coal: in collision below 1e-6 m)
        assert not bounds.overlapping(two_bars(turn, 1e-4)[1])[0, 1]


def test_a_pair_coal_calls_in_collision_is_never_culled():
    """Bars a hair apart at random angles: wherever Coal's GJK (as the checker runs it) calls them colliding, the
    bounds keep the pair."""
    import coal

    rng = np.random.default_rng(8)
    bar = coal.Box(1.0, 0.1, 0.1)
    bar.computeLocalAABB()
    request = coal.CollisionRequest()
    request.gjk_initial_guess = coal.GJKInitialGuess.BoundingVolumeGuess
    colliding = 0
    for turn, gap in zip(rng.uniform(0, np.pi, 400), rng.uniform(-1e-6, 3e-6, 400)):
        bounds, state = two_bars(turn, gap)
        pose = [coal.Transform3s(pin.Quaternion(*state[[6, 3, 4, 5], 0]).matrix(), state[:3, 0]),
                coal.Transform3s(pin.Quaternion(*state[[13, 10, 11, 12], 0]).matrix(), state[7:10, 0])]  # fmt: skip
        hit = coal.collide(bar, pose[0], bar, pose[1], request, coal.CollisionResult()) > 0
        colliding += hit
        assert bounds.overlapping(state)[0, 1] or not hit, (turn, gap)
    assert colliding > 100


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
