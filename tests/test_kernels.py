"""The compiled kernels against the NumPy oracle (tests/reference.py): same numbers, same verdicts.

``scripts/bench_validity.py`` runs the same comparison on 100 000 states and 10 000 edges.
"""

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import reference as ref
from conftest import HELD_TCP_T_TOOL
from tetherplan import kernels
from tetherplan.cable.angles import AccumulationRegion, accumulate
from tetherplan.cell.query import CollisionQuery
from tetherplan.cell.robot import serial_chain
from tetherplan.motion.planners import RRT_RANGE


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
    poses = cell.robot.tcp_poses_batch("left", states)
    # The URDF's origins (rpy to 9 digits) and the DH table differ by up to ~1.5e-11.
    np.testing.assert_allclose(
        poses, cell.robot.world_T_base["left"] @ ref.ur3_fk_batch(states) @ cell.robot.tool0_T_tcp["left"], rtol=0, atol=1e-10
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
    twisted = 0
    for q1, q2 in zip(starts, ends):
        # Γ anywhere in ±60°; the twist near its limit, so that some edges cross it
        start = (*rng.uniform(-60, 60, 2), rng.uniform(-1, 1) * evaluator.constraints.twist_max_deg)
        edge = evaluator.edge(q1, q2, start)
        (Q, poses, theta, a_theta, a_phi, twist), valid, free = ref.edge(evaluator, q1, q2, start)
        np.testing.assert_allclose(edge.path.q, Q, atol=1e-12)
        np.testing.assert_allclose(edge.path.tool_pose, poses, atol=1e-12)
        readings = ((edge.path.theta_deg, theta), (edge.path.a_theta, a_theta), (edge.path.a_phi, a_phi), (edge.path.twist_deg, twist))
        for ours, theirs in readings:
            np.testing.assert_allclose(ours, theirs, atol=1e-9)
        assert (edge.valid, edge.collision_free) == (valid, free)
        verdict = evaluator.verdict(q1, q2, start)  # the motion validator's call: the same verdict, end and count
        assert (verdict.valid, verdict.end_accumulators, verdict.states) == (valid, edge.path.end_accumulators, len(Q) - 1)
        verdicts.append((valid, free))
        twisted += bool(np.abs(twist).max() > evaluator.constraints.twist_max_deg)
    assert {(True, True), (False, False), (False, None)} <= set(verdicts)  # free, colliding, cable-rejected edges
    assert twisted > 0  # edges refused for their twist alone occur too


def test_an_edges_check_judges_what_its_motion_packs(cell, evaluator):
    """``HeldTool.check`` (the validator's call) gives ``motion``'s verdict, end accumulators and count without its
    dense arrays: its collision verdict is Pinocchio's on the states ``motion`` packs (the reference's broad phase)."""
    checker = evaluator.checker
    collided = passing = 0
    for q1, q2 in zip(*random_edges(cell, 60, seed=4)):
        start = np.array([5.0, -3.0, 20.0])
        Q, _, _, a_theta, a_phi, twist, cable_ok, columns, lengths_ok = evaluator.kernel.motion(q1, q2, start)
        valid, end, states = evaluator.kernel.check(q1, q2, start)
        assert (end, states) == ((a_theta[-1], a_phi[-1], twist[-1]), len(Q) - 1)
        free = (
            cable_ok
            and lengths_ok
            and not np.asarray(pin.computeCollisionsInParallel(1, ref.broad_phase(checker), columns, True, False)).any()
        )
        collided += cable_ok and lengths_ok and not free
        passing += cable_ok and lengths_ok
        assert valid == free
    assert 0 < collided < passing


def test_an_evaluator_without_verdict_is_judged_by_its_edges(cell, evaluator):
    """A MotionEvaluator written before 0.14 (``edge``, no ``verdict``): the motion validator reads its edges."""
    from tetherplan.motion.evaluators import verdict_of

    class Before:
        edge = staticmethod(evaluator.edge)

    for q1, q2 in zip(*random_edges(cell, 20, seed=6)):
        assert verdict_of(Before())(q1, q2, (1.0, 2.0, 3.0)) == evaluator.verdict(q1, q2, (1.0, 2.0, 3.0))


def test_finer_and_relaxed_clones_rebuild_their_kernel_arguments(cell, evaluator):
    q1, q2 = random_edges(cell, 1)
    finer = evaluator.finer(5)
    assert len(finer.densify(q1[0], q2[0])[0]) > len(evaluator.densify(q1[0], q2[0])[0])
    relaxed = evaluator.relaxed()
    assert relaxed.kernel.limits.accumulation_max_deg == np.inf
    assert evaluator.kernel.limits.accumulation_max_deg == evaluator.constraints.accumulation_max_deg
    assert not relaxed.constraints.twist and evaluator.constraints.twist  # the twist is path-dependent as Γ is


def test_transit_edges_match_the_former_numpy_edge(cell):
    """An arm moving past the tool held by the other arm: same dense states, same verdicts, at
    the default and at a 5x finer joint step."""
    from tetherplan.motion.evaluators import TransitEvaluator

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
            verdict = ev.verdict(q1, q2)
            assert (verdict.valid, verdict.end_accumulators, verdict.states) == (free, edge.path.end_accumulators, len(Q) - 1)
            verdicts.append(free)
    assert 0 < sum(verdicts) < len(verdicts)  # free and colliding edges both


def test_ik_branch_selection_matches_numpy(cell):
    """On IK branches of random poses, with missing branches, coinciding branches and joints that
    no 2*pi shift brings inside tightened limits: the same branches in the same order."""
    from tetherplan.cell.ik import raw_ik, select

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


SEVEN_DOF_URDF = """<robot name="seven">
  <link name="base"/>
  {links}
</robot>"""
# (type, axis, origin xyz, origin rpy) per joint: aligned and unaligned revolute and prismatic axes.
SEVEN_JOINTS = [
    ("revolute", "0 0 1", "0 0 0.3", "0 0 0.2"),
    ("revolute", "0 1 0", "0.05 0 0.1", "0.3 0 0"),
    ("prismatic", "0 0 1", "0 0.02 0.2", "0 0.1 0"),
    ("revolute", "0.6 0 0.8", "0 0 0.25", "0 0 -0.4"),
    ("revolute", "1 0 0", "0.1 0 0", "0.2 0.1 0"),
    ("prismatic", "0.48 0.6 0.64", "0 0.1 0", "0 0 0"),
    ("revolute", "0 0 1", "0 0 0.08", "-0.5 0 0.3"),
]


def seven_dof_model():
    parts = []
    for k, (kind, axis, xyz, rpy) in enumerate(SEVEN_JOINTS):
        limit = '<limit lower="-3" upper="3" effort="1" velocity="1"/>'
        parent = "base" if k == 0 else f"l{k - 1}"
        parts.append(
            f'<link name="l{k}"/><joint name="j{k}" type="{kind}"><parent link="{parent}"/><child link="l{k}"/>'
            f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>{limit}</joint>'
        )
    return pin.buildModelFromXML(SEVEN_DOF_URDF.format(links="".join(parts)))


def test_a_chain_of_any_dof_with_prismatic_and_unaligned_joints_matches_pinocchio(rng):

    model = seven_dof_model()
    data = model.createData()
    tip = pin.SE3(pin.rpy.rpyToMatrix(0.1, -0.2, 0.3), np.array([0.01, 0.02, 0.15]))
    chain = serial_chain(model, list(range(1, 8)), tip.homogeneous)
    Q = rng.uniform(-1.0, 1.0, (50, 7))
    poses = chain.fk(Q)
    assert chain.dof == 7 and poses.shape == (50, 4, 4)
    for q, pose in zip(Q, poses):
        pin.forwardKinematics(model, data, q)
        np.testing.assert_allclose(pose, (data.oMi[7] * tip).homogeneous, atol=1e-12)


def test_a_chain_refuses_what_is_not_one(rng):

    model = seven_dof_model()
    with pytest.raises(ValueError, match="'j2' does not hang from joint 'j0'"):
        serial_chain(model, [1, 3], np.eye(4))
    chain = serial_chain(model, list(range(1, 8)), np.eye(4))
    with pytest.raises(ValueError, match="one column per joint"):
        chain.fk(np.zeros((3, 6)))
    with pytest.raises(ValueError, match="unit vector"):
        kernels.Chain(np.eye(4)[None].copy(), np.array([[0.0, 0.0, 2.0]]), np.array([0]), np.eye(4), np.eye(4))


def test_a_seven_dof_arm_is_densified_and_packed_in_its_robot(rng):

    chain = serial_chain(seven_dof_model(), list(range(1, 8)), np.eye(4))
    q_full = rng.uniform(-1.0, 1.0, 16)  # another arm's 7 joints first, then two fingers... any layout
    limits = kernels.EdgeLimits(
        joint_step=0.05, max_turn_deg=2.0, bending_max_deg=np.inf, accumulation_max_deg=np.inf, twist_max_deg=np.inf
    )
    layout = kernels.CableLayout(
        exempt=0.03, piece=0.1, pieces=4, min_len=0.0, max_len=10.0, sag=0.0, stiff=0.0, cos_exit=-1.0
    )  # any pay-out
    held = kernels.HeldTool(q_full, 7, chain, np.array([0.0, 0.0, 3.0]), np.array([0.0, 0.0, 30.0, 30.0]), limits, layout)
    q1, q2 = np.zeros(7), np.full(7, 0.4)
    Q, poses, theta, a_theta, a_phi, twist, cable_ok, columns, lengths_ok = held.motion(q1, q2, np.zeros(3), True)
    assert Q.shape[1] == 7 and cable_ok and lengths_ok
    np.testing.assert_allclose(poses, chain.fk(Q), atol=0)
    assert columns.shape == (16 + 7 + 7 * 4, len(Q) - 1)
    order = kernels.bisection_order(len(Q) - 1) + 1
    np.testing.assert_array_equal(columns[7:14], Q[order].T)  # the arm's joints in their place
    np.testing.assert_array_equal(columns[:7], np.repeat(q_full[:7, None], len(Q) - 1, axis=1))
    np.testing.assert_array_equal(columns[14:16], np.repeat(q_full[14:16, None], len(Q) - 1, axis=1))
    np.testing.assert_allclose(columns[16:19], poses[order, :3, 3].T, atol=0)
    with pytest.raises(ValueError, match="one entry per joint"):
        held.state(np.zeros(6))
    with pytest.raises(ValueError, match="inside q_full"):
        kernels.HeldTool(q_full[:10], 7, chain, np.zeros(3), np.zeros(4), limits, layout)
    with pytest.raises(ValueError, match="must be positive"):
        kernels.HeldTool(q_full, 7, chain, np.zeros(3), np.zeros(4), kernels.EdgeLimits(0.0, 2.0, 1.0, 1.0, 1.0), layout)
    transit = kernels.Transit(q_full, 0, 7, np.eye(4), np.array([0.0, 0.0, 3.0]), 0.05, layout, False)
    Q, columns, _ = transit.motion(q1, q2)
    assert Q.shape[1] == 7 and columns.shape[0] == 16 + 7 + 7 * 4
    with pytest.raises(ValueError, match="without the bounds and the narrow phase"):
        held.check(q1, q2, np.zeros(3))  # a verdict needs the collision model
    with pytest.raises(ValueError, match="without the bounds and the narrow phase"):
        transit.check(q1, q2)


def test_a_verdict_needs_the_bounds_and_narrow_phase_of_one_pair_list(cell, evaluator):
    checker, kernel = evaluator.checker, evaluator.kernel
    other = cell.prepare(CollisionQuery(moving=frozenset({"left"})))  # no tool: another pair list
    assert len(other._pool.pairs) != len(checker._pool.pairs)
    args = (evaluator.q_full, 0, evaluator.chain, evaluator.anchor, evaluator.region.as_array, kernel.limits, checker.cable_layout)
    with pytest.raises(ValueError, match="both the bounds and the narrow phase"):
        kernels.HeldTool(*args, checker.bounds)
    with pytest.raises(ValueError, match="another pair list"):
        kernels.HeldTool(*args, checker.bounds, other.narrow)
    with pytest.raises(ValueError, match="another pair list"):
        checker.bounds.all_free(np.zeros((checker.bounds.rows, 1)), other.narrow)


def test_the_stub_names_what_the_extension_holds():
    """src/tetherplan/_kernels.pyi (for editors and type checkers) lists every class and function of the compiled
    module, each class's methods and properties included, and nothing else."""
    import ast
    from pathlib import Path

    from tetherplan import _kernels

    stub = ast.parse((Path(kernels.__file__).parent / "_kernels.pyi").read_text())
    stubbed = {n.name: n for n in stub.body if isinstance(n, ast.ClassDef | ast.FunctionDef)}
    public = {name for name in dir(_kernels) if not name.startswith("_")}
    assert set(stubbed) == public
    for name, node in stubbed.items():
        if isinstance(node, ast.ClassDef):
            members = {m.name for m in node.body if isinstance(m, ast.FunctionDef)} - {"__init__"}
            assert members == {m for m in vars(getattr(_kernels, name)) if not m.startswith("_")}, name


def test_the_kernels_refuse_another_coal_than_they_were_built_against(monkeypatch):
    try:
        installed = kernels.metadata.version("libcoal")
    except kernels.metadata.PackageNotFoundError:
        pytest.skip("Coal is not installed from its wheel here")
    assert kernels.BUILT_AGAINST_COAL.split(".")[:3] == installed.split(".")[:3]
    monkeypatch.setattr(kernels.metadata, "version", lambda name: f"{kernels.BUILT_AGAINST_COAL}.1")
    kernels._check_coal()  # a repackaging of the same release loads
    monkeypatch.setattr(kernels.metadata, "version", lambda name: "0.0.1")
    with pytest.raises(ImportError, match=r"built against Coal .* libcoal 0.0.1 is installed: rebuild tetherplan"):
        kernels._check_coal()
