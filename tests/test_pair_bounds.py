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
    """One pool (its narrow phase) serves every opening, each opening's fingers placed by its own pair bounds: the
    verdicts match a broad phase built for that opening alone, whichever opening was checked last."""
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


def test_the_auditors_check_agrees_with_the_planners_state_for_state(cell, evaluator, packed):
    """``tetherplan check`` places the model with Pinocchio and lets Coal's broad phase pick the pairs
    (``audit.collisions``); the planner places it with the compiled bounds and asks Coal's narrow phase itself. Both
    give the same verdicts: on held-tool states, and on a resting tool whose cable's margins are relieved."""
    from tetherplan.audit import collisions
    from tetherplan.cell.geometry import pose_from_dict

    q_arm, _ = packed
    Q = evaluator.full(q_arm)
    query = evaluator.checker.query
    planner = evaluator.checker.check(Q)
    assert 0 < planner.sum() < len(Q)
    np.testing.assert_array_equal(collisions.free(cell, query, Q), planner)
    T = pose_from_dict({"xyz": [0.25, 0.25, 1.25], "rpy_deg": [0, 0, -90]})  # the cable 5 mm from a finger at home
    resting = CollisionQuery(world_T_tool=T, moving=frozenset({"left"}), touching=frozenset({"left"}))
    assert cell.prepare(resting).query.relief
    lower, upper = cell.robot.limits("left")
    Q = np.tile(cell.robot.q_home, (200, 1))
    Q[:, :6] = cell.robot.arm_q(cell.robot.q_home, "left") + np.random.default_rng(8).uniform(-0.3, 0.3, (200, 6))
    Q[:, :6] = np.clip(Q[:, :6], lower, upper)
    Q[0] = cell.robot.q_home  # the finger inside the cable's clearance: free only with the relieved margin
    relieved = cell.prepare(resting).check(Q)
    assert relieved[0] and 0 < relieved.sum() < len(Q)
    np.testing.assert_array_equal(collisions.free(cell, resting, Q), relieved)


def test_the_compiled_collision_check_is_pinocchios_state_for_state(evaluator, packed):
    """``PairBounds.collide`` (the bounds' own placement, Coal's narrow phase per state) against Pinocchio's placement
    and Coal's broad phase, one verdict per column: over the whole batch, over a column range, with the stop at the
    first collision, and ``all_free`` over batches that end on either side of its growing steps (2, 8, 32 states)."""
    _, columns = packed
    checker = evaluator.checker
    bounds, narrow = checker.bounds, checker.narrow
    oracle = np.asarray(pin.computeCollisionsInParallel(1, ref.broad_phase(checker), columns, True, False), bool)
    assert 20 < oracle.sum() < len(oracle) - 20
    np.testing.assert_array_equal(bounds.collide(columns, narrow, False), oracle)
    np.testing.assert_array_equal(bounds.collide(columns, narrow, False, 37, 50), oracle[37:87])
    first = int(np.flatnonzero(oracle)[0])
    stopped = bounds.collide(columns, narrow, True)
    assert stopped[first] and not stopped[:first].any() and not stopped[first + 1 :].any()
    free = np.flatnonzero(~oracle)
    for n in (1, 2, 3, 10, 11, 42, 43):
        assert bounds.all_free(columns[:, free[:n]].copy(), narrow)
        mixed = np.concatenate([free[: n - 1], np.flatnonzero(oracle)[:1]])  # the collision in the last place
        assert not bounds.all_free(columns[:, mixed].copy(), narrow)
    assert bounds.all_free(columns[:, :0].copy(), narrow)


def test_the_narrow_phase_refuses_what_its_bounds_could_cull(evaluator):
    """A positive security margin (a pair colliding beyond its boxes' 10 µm) and anything but a Coal geometry."""
    import coal

    pool = evaluator.checker._pool
    geometries = [o.geometry for o in pool.geom.geometryObjects]
    request = coal.CollisionRequest()
    request.security_margin = 0.002
    with pytest.raises(ValueError, match="security margin must not be positive"):
        kernels.NarrowPhase(geometries, [request] * len(pool.pairs), pool.pairs)
    with pytest.raises(TypeError, match="Coal collision geometries"):
        kernels.NarrowPhase([None] * len(geometries), [coal.CollisionRequest()] * len(pool.pairs), pool.pairs)


def test_a_pool_refuses_a_paired_object_whose_collisions_are_disabled(evaluator):
    """Pinocchio skips such pairs; the compiled bounds know nothing of the flag, so the model must leave them out."""
    from tetherplan.cell.batches import Pool

    geom = evaluator.checker.geom  # a copy, its pairs listed
    first = geom.collisionPairs[0].first
    geom.geometryObjects[first].disableCollision = True
    with pytest.raises(ValueError, match=f"{geom.geometryObjects[first].name}.*disableCollision"):
        Pool.of(geom, pin.GeometryData(geom))
