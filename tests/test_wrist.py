"""The accumulation region at the wrist, the wrist load with the tool's weight, the low-torque objective."""

import json
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tetherplan as tp
from tetherplan.cable.angles import azimuth_deg, polar_deg
from tetherplan.cable.wrist_load import GRAVITY, wrist_load
from tetherplan.io.plan_file import plan_to_json
from tetherplan.model.plan import FORMAT_VERSION
from tetherplan.regrasp.grasps import load_grasps


@pytest.fixture(scope="module")
def grasps(cell):
    return load_grasps(cell)


joint_vectors = st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6).map(np.array)


@settings(max_examples=40, deadline=None)
@given(q=joint_vectors, k=st.integers(0, 10_000))
def test_region_is_centred_on_the_flange_seen_from_the_connection_point(cell, grasps, q, k):
    grasp = grasps[k % len(grasps)]
    full = cell.robot.full_q(q, cell.robot.arm_q(cell.robot.q_home, "right"))
    world_T_tcp = cell.robot.tcp_pose(full, "left")
    world_T_tool = world_T_tcp @ grasp.tcp_T_tool
    p_flange = cell.robot.frame_pose(full, cell.robot.arms["left"].tool0_frame)[:3, 3]  # Pinocchio's own frame
    h = world_T_tool[:3, :3].T @ (p_flange - world_T_tool[:3, 3])
    region = tp.AccumulationRegion.for_grasp(grasp.tcp_T_tool, cell.robot.tool0_T_tcp["left"])
    assert region.hand == "flange"
    assert region.phi_h_deg == pytest.approx(float(polar_deg(h / np.linalg.norm(h))), abs=1e-7)
    assert np.cos(np.radians(region.theta_h_deg - float(azimuth_deg(h)))) == pytest.approx(1.0, abs=1e-9)


def test_body_grasps_get_regions_where_the_wrist_is(cell, grasps):
    """With the TCP as hand point, body grasps all had φ_H of 149-180 deg; at the flange they spread."""
    phis = np.array([tp.AccumulationRegion.for_grasp(g.tcp_T_tool, cell.robot.tool0_T_tcp["left"]).phi_h_deg for g in grasps])
    tcp_phis = np.array(
        [tp.AccumulationRegion.for_grasp(g.tcp_T_tool, cell.robot.tool0_T_tcp["left"], hand="tcp").phi_h_deg for g in grasps]
    )
    assert np.ptp(phis) > 90.0
    assert np.mean(tcp_phis > 140.0) > 0.5 > np.mean(phis > 140.0)


@settings(max_examples=30, deadline=None)
@given(q=joint_vectors, k=st.integers(0, 10_000))
def test_wrist_load_is_cable_pull_clamp_moment_and_weight_about_the_flange(cell, grasps, q, k):
    grasp = grasps[k % len(grasps)]
    world_T_tcp = cell.robot.tcp_poses_batch("left", q[None])[0]
    world_T_tool = world_T_tcp @ grasp.tcp_T_tool
    p_f = (world_T_tcp @ np.linalg.inv(cell.robot.tool0_T_tcp["left"]))[:3, 3]
    p_c = world_T_tool[:3, 3]
    p_s = p_c + cell.config.cable_exempt * world_T_tool[:3, 2]  # the strain relief's end, where the cable pulls
    p_m = world_T_tool[:3, :3] @ cell.tool_com + p_c
    chord = cell.anchor - p_s
    beta = chord / np.linalg.norm(chord)
    w = cell.config.cable_mass_per_m * 9.81  # the cable's weight: tension lost on the rise, half the cross load at this end
    pull = (cell.config.tension - w * chord[2]) * beta - w * np.linalg.norm(chord) / 2 * (np.array([0, 0, 1.0]) - beta[2] * beta)
    # The stiff cable's moment at the clamp: 2·sqrt(EI·T)·sin(psi/2) about z_t × pull
    z_t, tension = world_T_tool[:3, 2], np.linalg.norm(pull)
    psi = np.arccos(np.clip(z_t @ pull / tension, -1.0, 1.0))
    axis = np.cross(z_t, pull) / np.linalg.norm(np.cross(z_t, pull))
    clamp = 2 * np.sqrt(cell.config.cable_bending_stiffness * tension) * np.sin(psi / 2) * axis
    tau_cable = np.cross(p_s - p_f, pull) + clamp
    tau_weight = np.cross(p_m - p_f, cell.config.tool_mass * GRAVITY)
    load = wrist_load(cell, "left", world_T_tool, grasp.tcp_T_tool)
    assert load.cable_nm[0] == pytest.approx(np.linalg.norm(tau_cable), abs=1e-12)
    assert load.total_nm[0] == pytest.approx(np.linalg.norm(tau_cable + tau_weight), abs=1e-12)
    np.testing.assert_allclose(load.force_n[0], pull + cell.config.tool_mass * GRAVITY, atol=1e-12)


def test_the_clamp_moment_grows_with_the_bend_and_is_largest_folded_back(cell):
    from tetherplan.cable.wrist_load import clamp_moment

    z = np.array([[0.0, 0.0, 1.0]] * 4)
    pulls = 10.0 * np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [-1.0, 0.0, -1.0] / np.sqrt(2), [0.0, 0.0, -1.0]])
    m = clamp_moment(cell, z, pulls)
    top = 2 * np.sqrt(cell.config.cable_bending_stiffness * 10.0)
    np.testing.assert_allclose(np.linalg.norm(m, axis=1), top * np.sin(np.radians([0.0, 45.0, 67.5, 90.0])), atol=1e-12)
    np.testing.assert_allclose(m[1] / np.linalg.norm(m[1]), [0.0, 1.0, 0.0])  # z_t turned towards the pull: about +y
    assert abs(m[3] @ z[3]) < 1e-12  # folded back: across the strain relief


def test_tool_centre_of_mass_is_inside_the_tool(cell):
    import trimesh

    mesh = trimesh.load(cell.config.tool_mesh, force="mesh")
    assert mesh.contains(cell.tool_com[None])[0]


def test_low_torque_objective_lowers_the_wrist_load_deterministically(cell):
    task = tp.task_for_goals([1])
    loads = {}
    for objective in ("shortest", "low_torque"):
        plans = [tp.plan_task(task, "proposed", seed=s, cell=cell, objective=objective) for s in range(3)]
        assert all(p.status == "success" and p.objective == objective for p in plans)
        loads[objective] = np.mean([sum(tp.wrist_torques(cell, p).mean_nm.values()) for p in plans])
    assert loads["low_torque"] < loads["shortest"]
    again = tp.plan_task(task, "proposed", seed=0, cell=cell)
    first = tp.plan_task(task, "proposed", seed=0, cell=cell)
    assert [s.q.tolist() for s in again.segments] == [s.q.tolist() for s in first.segments]


def test_straight_transfer_costs_are_memoized_per_cell_and_change_nothing(cell):
    from tetherplan.regrasp import objective

    task = tp.task_for_goals([4])
    objective._STRAIGHT.forget(cell)
    cold = tp.plan_task(task, "proposed", seed=2, cell=cell)
    asked = objective._STRAIGHT.entries(cell)
    assert asked > 0
    warm = tp.plan_task(task, "proposed", seed=2, cell=cell)
    assert objective._STRAIGHT.entries(cell) == asked  # the second plan asked for nothing new
    assert [s.q.tolist() for s in warm.segments] == [s.q.tolist() for s in cold.segments]


def test_unconstrained_mode_stays_cable_blind(cell):
    plan = tp.plan_task(tp.task_for_goals([1]), "unconstrained", seed=0, cell=cell)
    assert plan.objective == "shortest"


def cli(*args):
    return subprocess.run([sys.executable, "-m", "tetherplan.cli", *args], capture_output=True, text=True)


def test_plan_file_records_regions_and_check_catches_a_tampered_one(tmp_path):
    out = tmp_path / "p.json"
    result = cli("plan", "--goal", "1", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert "wrist load  mean while holding: left" in result.stdout and "objective low_torque" in result.stdout
    data = json.loads(out.read_text())
    assert data["format_version"] == FORMAT_VERSION
    held = [s for s in data["segments"] if s["holding"]]
    assert held and all(s["region"]["hand"] == "flange" for s in held)
    assert all("region" not in s for s in data["segments"] if not s["holding"])
    held[0]["region"]["theta_h_deg"] += 20.0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    result = cli("check", str(bad))
    assert result.returncode == 1 and "regions     1 held segments" in result.stdout


def test_format_1_plan_files_still_read(tmp_path, cell):
    plan = tp.plan_task(tp.task_for_goals([1]), "proposed", seed=0, cell=cell)
    data = plan_to_json(plan)
    data["format_version"] = 1
    for key in ("planner", "objective"):
        data.pop(key)
    for seg in data["segments"]:
        seg.pop("region", None), seg.pop("trajectory", None)
        seg.pop("motion", None)
        for w in seg["waypoints"]:
            w.pop("a_theta_deg"), w.pop("a_phi_deg")
    path = tmp_path / "v1.json"
    path.write_text(json.dumps(data))
    old = tp.read_plan(path)
    assert old.format_version == 1 and old.segments[0].region is None
    np.testing.assert_allclose(np.concatenate([s.gamma_deg for s in old.segments]), np.concatenate([s.gamma_deg for s in plan.segments]))
    assert tp.verify(cell, old).region_mismatches == 0  # format 1 carries no regions to compare


@pytest.mark.parametrize("args,message", [(["--objective", "fast"], "invalid choice: 'fast'")])
def test_bad_objective_argument(tmp_path, args, message):
    result = cli("plan", *args, "--out", str(tmp_path / "o.json"))
    assert result.returncode == 2 and message in result.stderr


def test_the_cable_pull_loses_its_weight_on_the_rise_and_carries_half_of_it_across(cell):
    from tetherplan.cable.wrist_load import cable_pull

    w, F = cell.config.cable_mass_per_m * 9.81, cell.config.tension
    below = cell.anchor - [0.0, 0.0, 0.8]  # hanging straight down from the eyelet: the full weight off the tension
    np.testing.assert_allclose(cable_pull(cell, below[None])[0], [0.0, 0.0, F - 0.8 * w], atol=1e-12)
    beside = cell.anchor - [0.8, 0.0, 0.0]  # level with it: the full tension, half the weight hanging on this end
    np.testing.assert_allclose(cable_pull(cell, beside[None])[0], [F, 0.0, -0.4 * w], atol=1e-12)
