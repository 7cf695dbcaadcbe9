"""Inverse kinematics behind one interface: the closed form for the UR family, the numeric solver
for any serial chain (checked against the closed form on the UR3, and against its own forward
kinematics on the Franka Panda's 7 joints), and a cell whose arms use the numeric one planning a
benchmark that passes the independent check."""

import numpy as np
import pinocchio as pin
import pytest
import ur_analytic_ik

import tetherplan as tp
from test_config import scene_with
from tetherplan.cell.config import load_cell
from tetherplan.cell.ik import solve_ik_batch
from tetherplan.cell.parts import package_share_dir
from tetherplan.cell.robot import serial_chain
from tetherplan.defaults import UR_MODELS
from tetherplan.errors import ConfigError


def set_ik(data, left, right):
    data["robot"]["arms"]["left"]["ik"], data["robot"]["arms"]["right"]["ik"] = left, right


def numeric_scene(tmp_path):
    return scene_with(tmp_path, lambda d: set_ik(d, "numeric", "numeric"))


@pytest.fixture(scope="module")
def numeric_cell(tmp_path_factory):
    return tp.WorkCell.from_file(numeric_scene(tmp_path_factory.mktemp("numeric")))


def wrapped_gap(a, b):
    return np.abs(np.angle(np.exp(1j * (a - b)))).max()


def test_the_ur_models_are_the_closed_form_solvers_installed():
    assert set(UR_MODELS) == {n for n in dir(ur_analytic_ik) if n.startswith("ur")}


def test_numeric_ik_finds_the_closed_form_branches_of_the_ur3(cell, numeric_cell, rng):
    robot, numeric = cell.robot, numeric_cell.robot
    lower, upper = robot.limits("left")
    Q = rng.uniform(lower, upper, (300, 6))
    targets = robot.tcp_poses_batch("left", Q)
    home = np.broadcast_to(robot.arm_q(robot.q_home, "left"), (300, 6))
    found, analytic = solve_ik_batch(numeric, "left", targets, home), solve_ik_batch(robot, "left", targets, home)
    recalled = 0
    for target, numeric_solutions, branches in zip(targets, found, analytic):
        for s in numeric_solutions:
            np.testing.assert_allclose(robot.tcp_poses_batch("left", s)[0], target, rtol=0, atol=1e-9)
            assert np.all((lower <= s) & (s <= upper))
            assert min(wrapped_gap(s, b) for b in branches) < 1e-6  # a branch of the closed form
        assert all(wrapped_gap(a, b) > 1e-6 for i, a in enumerate(numeric_solutions) for b in numeric_solutions[:i])  # distinct
        recalled += sum(any(wrapped_gap(b, s) < 1e-6 for s in numeric_solutions) for b in branches)
    # Measured: 97 % of the poses get a solution, and 50 % of the closed form's branches are found.
    assert np.mean([len(f) > 0 for f in found]) >= 0.95
    assert recalled / sum(len(b) for b in analytic) >= 0.45


def test_numeric_ik_gives_the_same_solutions_whatever_the_threads(numeric_cell, rng):
    chain = numeric_cell.robot.chains["left"]
    lower, upper = numeric_cell.robot.limits("left")
    targets = chain.fk(rng.uniform(lower, upper, (64, 6)))
    starts = np.ascontiguousarray(np.broadcast_to(rng.uniform(lower, upper, (9, 6)), (64, 9, 6)))
    one, four = (chain.ik(targets, starts, lower, upper, threads=t) for t in (1, 4))
    np.testing.assert_array_equal(one, four)
    assert np.isfinite(one).any()


def panda_chain():
    """example-robot-data's Franka Panda arm (7 revolute joints) up to its hand."""
    model = pin.buildModelFromUrdf(str(package_share_dir() / "example-robot-data/robots/panda_description/urdf/panda.urdf"))
    hand = model.frames[model.getFrameId("panda_hand")]
    ids = [model.getJointId(f"panda_joint{k}") for k in range(1, 8)]
    return serial_chain(model, ids, hand.placement.homogeneous), model.lowerPositionLimit[:7], model.upperPositionLimit[:7]


def test_numeric_ik_spreads_over_a_seven_dof_arms_redundancy(rng):
    chain, lower, upper = panda_chain()
    Q = rng.uniform(lower, upper, (20, 7))
    starts = np.concatenate(
        [np.broadcast_to((lower + upper) / 2, (20, 1, 7)), np.broadcast_to(rng.uniform(lower, upper, (12, 7)), (20, 12, 7))], axis=1
    )
    solutions = chain.ik(chain.fk(Q), np.ascontiguousarray(starts), lower, upper)
    spread = []
    for target, per_start in zip(chain.fk(Q), solutions):
        found = per_start[~np.isnan(per_start[:, 0])]
        np.testing.assert_allclose(chain.fk(found), np.broadcast_to(target, (len(found), 4, 4)), atol=1e-9)
        assert np.all((lower <= found) & (found <= upper))
        spread.append(np.ptp(found, axis=0).max() if len(found) > 1 else 0.0)
    assert np.mean(np.array(spread) > 0.1) >= 0.8  # most poses: solutions at different points of the self-motion


def test_a_cell_with_numeric_ik_plans_and_passes_the_check(numeric_cell):
    plan = tp.plan_task(tp.task_for_goals([3]), cell=numeric_cell)
    assert plan.status == "success"
    assert tp.verify(numeric_cell, plan).passed


def test_an_unknown_ik_solver_is_named(tmp_path):
    path = scene_with(tmp_path, lambda d: set_ik(d, "ur4", "numeric"))
    with pytest.raises(ConfigError, match=r"robot\.arms\.left\.ik"):
        load_cell(path)


def test_a_closed_form_for_another_arm_finds_nothing_rather_than_wrong_joints(cell, tmp_path, rng):
    wrong = tp.WorkCell.from_file(scene_with(tmp_path, lambda d: set_ik(d, "ur5", "ur3")))
    lower, upper = cell.robot.limits("left")
    targets = cell.robot.tcp_poses_batch("left", rng.uniform(lower, upper, (20, 6)))
    home = np.broadcast_to(cell.robot.arm_q(cell.robot.q_home, "left"), (20, 6))
    assert all(len(s) for s in solve_ik_batch(cell.robot, "left", targets, home))
    assert not any(len(s) for s in solve_ik_batch(wrong.robot, "left", targets, home))
