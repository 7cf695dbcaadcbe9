"""The planner registry: every OMPL planner either returns a path within Γ_t or fails; never a violating path."""

import numpy as np
import pytest

import tetherplan as tp
from conftest import TRANSFER_ARM, TRANSFER_GOAL, TRANSFER_OPENING, TRANSFER_START, TRANSFER_TCP_T_TOOL
from tetherplan.cable.angles import AccumulationRegion, accumulation
from tetherplan.cell.geometry import invert
from tetherplan.motion.planners import PLANNERS, USABLE, available_in_bindings

ARM, OTHER = TRANSFER_ARM, "left"
TCP_T_TOOL, Q_START, Q_GOAL = TRANSFER_TCP_T_TOOL, TRANSFER_START, TRANSFER_GOAL  # the straight move: Γ ≈ 129 deg
GAMMA_T = 45.0
TIGHT = tp.CableConstraints(accumulation_max_deg=GAMMA_T)


def independent_gamma(cell, q_arm):
    """Γ along the path from forward kinematics alone (not the planner's stored values)."""
    world_T_tcp = cell.robot.tcp_poses_batch(ARM, q_arm)
    world_T_tool = world_T_tcp @ TCP_T_TOOL
    beta = cell.anchor - world_T_tool[:, :3, 3]
    b = np.einsum("nji,nj->ni", world_T_tool[:, :3, :3], beta)
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    flange = world_T_tcp[0] @ invert(cell.robot.tool0_T_tcp[ARM])  # the hand point: {arm}_tool0
    h = invert(world_T_tool[0]) @ flange
    region = AccumulationRegion.from_hand(h[:3, 3], 45.0, 45.0)
    return accumulation(b, region)


def test_registry_knows_every_planner_the_bindings_offer():
    assert set(available_in_bindings()) <= set(PLANNERS)


@pytest.mark.parametrize("name", USABLE)
def test_no_planner_returns_a_path_that_breaks_gamma(cell, name):
    q_left = cell.robot.arm_q(cell.robot.q_home, OTHER)
    try:
        path = tp.plan_transfer(
            cell, ARM, TCP_T_TOOL, Q_START, Q_GOAL, q_left, TIGHT, seed=1, opening=TRANSFER_OPENING, edge_budget=1500, planner=name
        )
    except tp.MotionFailure as failure:
        assert failure.reason == "no_path"
        return
    np.testing.assert_allclose(path.q[0], Q_START)
    np.testing.assert_allclose(path.q[-1], Q_GOAL, atol=1e-9)
    assert np.abs(np.diff(path.q, axis=0)).max() <= 0.05 + 1e-12
    gamma = independent_gamma(cell, path.q)
    assert gamma.max() <= GAMMA_T + 1e-9
    np.testing.assert_allclose(gamma, path.gamma_deg, atol=1e-6)
    expected = "carried" if PLANNERS[name].carries_metadata else ("relaxed+revalidated", "carried")
    assert path.stats["search"] in expected


def test_bidirectional_trees_get_a_plain_space_and_kpiece_a_projection(cell):
    q_left = cell.robot.arm_q(cell.robot.q_home, OTHER)
    evaluator = tp.HeldToolEvaluator(cell, ARM, TCP_T_TOOL, q_left, TIGHT, TRANSFER_OPENING)
    for name in ("RRTConnect", "BITstar", "KPIECE1", "BKPIECE1"):
        problem = tp.setup_problem(evaluator, Q_START, Q_GOAL, (0.0, 0.0, 0.0), 0, PLANNERS[name])
        assert problem.arm_space.metadata == (name == "KPIECE1")
        problem.planner.solve(0.2)  # runs: no "No projection evaluator specified", no unsupported space


@pytest.mark.parametrize("name", ["PRM", "PRMstar"])
def test_planners_that_hang_on_python_callbacks_are_refused(cell, name):
    q_left = cell.robot.arm_q(cell.robot.q_home, OTHER)
    with pytest.raises(tp.ConfigError, match=f"planner {name}: grows its roadmap in a second thread"):
        tp.plan_transfer(cell, ARM, TCP_T_TOOL, Q_START, Q_GOAL, q_left, TIGHT, planner=name)
    with pytest.raises(tp.ConfigError, match="unknown planner 'Nope'; available: RRT, "):
        tp.planner_spec("Nope")


def test_plan_task_with_a_forward_planner_records_it(cell):
    plan = tp.plan_task(tp.task_for_goals([3]), "proposed", seed=0, cell=cell, planner="KPIECE1")
    assert plan.planner == "KPIECE1" and plan.status == "success"
    held = [s.path.stats for s in plan.segments if s.kind == "transfer"]
    assert held and all(st["search"] in ("straight", "corner", "carried") for st in held)  # no bidirectional fallback
    assert tp.verify(cell, plan).status == "success"
