"""`tetherplan check` is the plan's independent auditor: tampered plans fail, with segment and waypoint."""

import json
import subprocess
import sys

import numpy as np
import pytest

import tetherplan as tp


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory, cell):
    path = tmp_path_factory.mktemp("check") / "plan.json"
    tp.write_plan(tp.plan_task(tp.task_for_goals([1]), "proposed", seed=0, cell=cell), path)
    return path


def check(path, *args):
    return subprocess.run([sys.executable, "-m", "tetherplan.cli", "check", str(path), *args], capture_output=True, text=True)


def first(data, kind):
    return next(s for s in data["segments"] if s["kind"] == kind and len(s["waypoints"]) > 6)


def thin(data):
    seg = first(data, "transfer")
    seg["waypoints"] = seg["waypoints"][::6] + seg["waypoints"][-1:]


def teleport(data):
    seg = first(data, "transit")
    w = seg["waypoints"][len(seg["waypoints"]) // 2]
    key = f"q_{seg['arm']}"
    w[key] = [v + 0.4 for v in w[key]]


def wrap_joint(data):
    seg = first(data, "transfer")
    for w in seg["waypoints"][3:]:
        w[f"q_{seg['arm']}"][5] += 2 * np.pi


def other_arm_moves(data):
    seg = first(data, "transit")
    other = "q_right" if seg["arm"] == "left" else "q_left"
    seg["waypoints"][-1][other][0] += 0.01


def raise_thresholds(data):
    data["thresholds"]["bending_max_deg"] = 170.0


def stored_theta(data):
    first(data, "transfer")["waypoints"][2]["theta_deg"] = 500.0


def stored_gamma(data):
    w = first(data, "transfer")["waypoints"][2]
    w["gamma_deg"], w["a_theta_deg"] = 500.0, 500.0


def move_anchor(data):
    data["anchor"][2] += 0.5


def swap_grasp(data):
    held = [s for s in data["segments"] if s["holding"] and s["kind"] == "transfer"]
    other = next(s for s in data["segments"] if s["holding"] and not np.allclose(s["tcp_T_tool"], held[0]["tcp_T_tool"]))
    held[0]["tcp_T_tool"] = other["tcp_T_tool"]


TAMPERED = {
    "held transfer thinned to big steps": (thin, "joint step"),
    "transit teleports": (teleport, "joint step"),
    "a joint shifted by 2π": (wrap_joint, "joint step"),
    "the still arm moves": (other_arm_moves, "arm moves, but only the"),
    "thresholds raised": (raise_thresholds, "thresholds: bending_max_deg is 170"),
    "stored θ of 500": (stored_theta, "stored theta_deg 500"),
    "stored Γ of 500": (stored_gamma, "stored gamma_deg 500"),
    "grasp swapped while held": (swap_grasp, "stored tool pose"),
    "anchor moved": (move_anchor, "anchor: the file says"),
}


@pytest.mark.parametrize("case", sorted(TAMPERED))
def test_tampered_plan_fails_check_with_its_place(tmp_path, plan_file, case):
    mutate, message = TAMPERED[case]
    data = json.loads(plan_file.read_text())
    mutate(data)
    path = tmp_path / "tampered.json"
    path.write_text(json.dumps(data))
    result = check(path)
    assert result.returncode == 1, result.stdout + result.stderr
    assert message in result.stdout and "Traceback" not in result.stderr
    assert "segment" in result.stdout or "thresholds" in result.stdout or "anchor" in result.stdout


def test_untampered_plan_passes(plan_file):
    result = check(plan_file)
    assert result.returncode == 0, result.stdout
    assert "audit       0 findings" in result.stdout


def test_plan_checked_against_another_scene_is_refused(tmp_path, plan_file):
    from cells import cell_data, write_cell

    data = cell_data()
    data["balancer"]["tension_n"] = 12.0
    scene = write_cell(tmp_path, data, "scene.yaml")
    result = check(plan_file, "--cell", str(scene))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "made in the cell with digest" in lines[0]


def test_held_segment_without_a_grasp_is_bad_input(tmp_path, plan_file):
    data = json.loads(plan_file.read_text())
    first(data, "transfer")["tcp_T_tool"] = None
    path = tmp_path / "nograsp.json"
    path.write_text(json.dumps(data))
    result = check(path)
    assert result.returncode == 2 and "tcp_T_tool" in result.stderr and "Traceback" not in result.stderr


def test_auditor_recomputes_eq3_independently(cell):
    """The auditor's scalar Eq. 3 agrees with the planner's vectorised one on a plan that winds the cable."""
    from tetherplan.audit.findings import cable_states

    plan = tp.plan_task(tp.task_for_goals([3]), "unconstrained", seed=0, cell=cell)
    assert plan.max_gamma() > 90.0
    states = cable_states(cell, plan, (45.0, 45.0))
    for seg, st in zip(plan.segments, states):
        np.testing.assert_allclose(st.gamma_deg, seg.gamma_deg, atol=1e-6)
        np.testing.assert_allclose(st.theta_deg, seg.theta_deg, atol=1e-6)


def test_a_plan_file_from_before_the_twist_reads_checks_and_writes_back(tmp_path, cell):
    """A proposed plan made without the twist limit (it turns the tool past 150°), its file stripped to release 0.8's
    form (no twist anywhere): it reads with the waypoints' twist filled from their tool poses, passes check (its
    task set no twist limit), and is written back without the samples' unknown twist."""
    import dataclasses

    task = tp.task_for_goals([2])
    task.constraints = dataclasses.replace(task.constraints, twist=False)
    plan = next(p for s in range(6) if (p := tp.plan_task(task, "proposed", seed=s, cell=cell)).max_twist() > 150)
    from tetherplan.io.plan_file import plan_to_json

    data = plan_to_json(plan)
    data["thresholds"].pop("twist_max_deg", None)
    for seg in data["segments"]:
        seg["trajectory"].pop("twist_deg")
        for w in seg["waypoints"]:
            w.pop("twist_deg")
    old = tmp_path / "old.json"
    old.write_text(json.dumps(data))
    read = tp.read_plan(old)
    np.testing.assert_allclose(
        np.concatenate([s.twist_deg for s in read.segments]), np.concatenate([s.twist_deg for s in plan.segments]), atol=1e-9
    )
    assert check(old).returncode == 0
    again = tp.write_plan(read, tmp_path / "again.json")
    assert "twist_deg" not in json.loads(again.read_text())["segments"][0]["trajectory"]
    assert tp.read_plan(again).max_twist() == pytest.approx(plan.max_twist())


def test_a_plan_past_its_twist_limit_fails_check(tmp_path, cell):
    """A proposed plan made with the twist limit off (it turns the tool past 150°), its file saying it was limited to
    150°: check finds the state where the tool has turned past the limit."""
    import dataclasses

    from tetherplan.io.plan_file import plan_to_json

    task = tp.task_for_goals([2])
    task.constraints = dataclasses.replace(task.constraints, twist=False)
    plan = next(p for s in range(6) if (p := tp.plan_task(task, "proposed", seed=s, cell=cell)).max_twist() > 150)
    data = plan_to_json(plan)
    data["thresholds"]["twist_max_deg"] = 150.0
    path = tmp_path / "limited.json"
    path.write_text(json.dumps(data))
    result = check(path)
    assert result.returncode == 1 and "about its axis (twist limit 150)" in result.stdout
