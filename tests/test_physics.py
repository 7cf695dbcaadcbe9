"""The MuJoCo replay: winding, the balancer, a plan replayed against the static model, bad input."""

import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tetherplan as tp
from tetherplan.physics.metrics import summary
from tetherplan.physics.model import build
from tetherplan.physics.replay import simulate
from tetherplan.physics.winding import winding_turns


def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


@settings(max_examples=40, deadline=None)
@given(
    turns=st.integers(-3, 3),
    spin=st.floats(0.0, 2 * np.pi),
    tilt=st.floats(0.0, np.pi),
    radius=st.floats(0.03, 0.1),
)
def test_a_cable_wound_n_times_around_a_turning_cylinder_measures_n(turns, spin, tilt, radius):
    """A helix of N turns on a cylinder, the cylinder turned and tilted anywhere: W = N ± 0.1."""
    s = np.linspace(0.0, 1.0, 40 * max(abs(turns), 1) + 2)
    local = np.stack([radius * np.cos(2 * np.pi * turns * s + spin), radius * np.sin(2 * np.pi * turns * s + spin), 0.3 * s], axis=1)
    R = rotation([1.0, 0.3, 0.0], tilt)
    centre = np.array([0.4, -0.1, 1.2])
    points = local @ R.T + centre
    assert winding_turns(points, centre, R[:, 2]) == pytest.approx(turns, abs=0.1)


def test_a_straight_cable_past_an_axis_winds_less_than_half_a_turn():
    line = np.linspace([-1.0, 0.05, -0.5], [1.0, 0.05, 0.5], 50)
    assert abs(winding_turns(line, np.zeros(3), [0.0, 0.0, 1.0])) < 0.5
    hanging = np.linspace([0.0, 0.0, 0.0], [0.1, 0.2, 1.0], 20)  # from the axis outwards
    assert abs(winding_turns(hanging, np.zeros(3), [0.0, 0.0, 1.0])) < 0.05


def test_the_balancer_holds_its_tension_within_its_range(cell):
    """The tool in its holder, the cable hanging from it for 1 s: the reel's end at the anchor, its
    extension within range, and the pull on the tool's connection point ≈ F plus the cable's weight."""
    start = tp.task_for_goals([1]).start
    cm = build(cell, start, cell.robot.joint_names)
    m, d = cm.model, cm.data
    mujoco.mj_forward(m, d)
    for _ in range(1000):
        mujoco.mj_step(m, d)
    reel = float(d.sensor("reel_length").data[0])
    clamp = d.site_xpos[m.site("clamp").id]
    assert reel == pytest.approx(np.linalg.norm(cell.anchor - clamp), abs=1e-6)  # the tendon ends at the anchor
    paid_out = reel + cm.flexible_m
    assert cell.scene.min_extension <= paid_out <= cell.scene.max_extension
    pin = m.equality("cable_pin").id
    rows = [k for k in range(d.nefc) if d.efc_type[k] == mujoco.mjtConstraint.mjCNSTR_EQUALITY and d.efc_id[k] == pin]
    pull = np.linalg.norm(d.efc_force[rows])
    cable_weight = cell.scene.cable_mass_per_m * cm.flexible_m * 9.81
    assert pull == pytest.approx(cell.scene.tension, abs=cable_weight + 0.3)


@pytest.fixture(scope="module")
def replay(cell):
    plan = tp.plan_task(tp.task_for_goals([1]), "proposed", seed=0, cell=cell)
    record = simulate(cell, plan)
    return plan, record, summary(cell, plan, record)


def test_a_replay_follows_the_plan_and_matches_the_static_model(replay):
    plan, record, m = replay
    assert record.tracking_rad < 1e-4  # the arms are where the trajectory says
    assert len(record.t) == pytest.approx(plan.duration_s / plan.limits["controller_period_s"], abs=2)
    assert m["real_time_factor"] > 1.0  # faster than real time
    for arm in ("left", "right"):
        w = m["wrists"][arm]
        assert w["mean_static_torque_nm"] > 0
        assert w["mean_torque_nm"] == pytest.approx(w["mean_static_torque_nm"], rel=0.3)
    reel = m["reel"]
    assert plan.task["name"] and 0.3 <= reel["min_m"] <= reel["max_m"] <= 1.3
    assert m["cable_robot_contact"]["time_s"] == 0.0  # a proposed plan keeps the cable off the arms


def test_cli_simulate_writes_metrics_and_refuses_bad_plans(replay, tmp_path):
    plan, _, _ = replay
    path = tp.write_plan(plan, tmp_path / "p.json")
    run = lambda *a: subprocess.run([sys.executable, "-m", "tetherplan.cli", "simulate", *a], capture_output=True, text=True)
    result = run(str(path), "--out", str(tmp_path / "m.json"), "--plots", str(tmp_path / "plots"))
    assert result.returncode == 0, result.stderr
    metrics = json.loads((tmp_path / "m.json").read_text())
    assert set(metrics["wrists"]) == {"left", "right"} and (tmp_path / "plots" / "physics.png").is_file()
    result = run(str(tmp_path / "none.json"))
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1 and "file not found" in result.stderr
    data = json.loads(path.read_text())
    data["scene"]["digest"] = "0" * 16
    other = tmp_path / "other.json"
    other.write_text(json.dumps(data))
    result = run(str(other), "--out", str(tmp_path / "x.json"))
    assert result.returncode == 2 and "digest" in result.stderr and not (tmp_path / "x.json").exists()
