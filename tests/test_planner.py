"""End to end: plan a benchmark task, write it, read it back, re-verify it; every bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

from tetherplan.audit.verify import verify
from tetherplan.io.plan_file import PLAN_SCHEMA, plan_to_json, read_plan, write_plan
from tetherplan.io.task_file import task_for_goals
from tetherplan.model.plan import Thresholds, label
from tetherplan.regrasp.planner import plan_task


@pytest.fixture(scope="module")
def plan3(cell):
    return plan_task(task_for_goals([3]), "proposed", seed=0, cell=cell)


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "tetherplan.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_goal3_picks_left_hands_over_places_right(plan3):
    assert plan3.status == "success"
    assert plan3.key_poses[0] == "start" and plan3.key_poses[-2] == "goal3" and plan3.key_poses[-1] == "home"
    assert any(k.startswith("handover") for k in plan3.key_poses)
    kinds = [(s.kind, s.arm) for s in plan3.segments]
    assert kinds[:4] == [("transit", "left"), ("approach", "left"), ("grasp", "left"), ("depart", "left")]
    assert ("release", "left") in kinds and kinds[-1] == ("home", "right")
    last_transfer = [s for s in plan3.segments if s.kind == "transfer"][-1]
    assert last_transfer.arm == "right" and last_transfer.holding == "right"


def test_plan_is_dense_continuous_and_within_limits(cell, plan3):
    q = np.vstack([s.q for s in plan3.segments])
    assert np.abs(np.diff(q, axis=0)).max() <= 0.05 + 1e-9
    np.testing.assert_allclose(q[0], cell.robot.q_home)
    np.testing.assert_allclose(q[-1], cell.robot.q_home, atol=1e-9)
    assert plan3.max_theta() <= 120.0 and plan3.max_gamma() <= 90.0


def test_check_agrees_with_planner(cell, plan3):
    v = verify(cell, plan3)
    assert v.status == plan3.status
    assert v.collisions == 0 and v.cable_collisions == 0
    assert v.pose_error_m < 1e-9


def test_plan_file_round_trip(tmp_path, plan3):
    import jsonschema

    path = tmp_path / "plan.json"
    write_plan(plan3, path)
    assert [p.name for p in tmp_path.iterdir()] == ["plan.json"]  # no temporary left behind
    jsonschema.validate(json.loads(path.read_text()), PLAN_SCHEMA)
    back = read_plan(path)
    assert back.status == plan3.status and back.key_poses == plan3.key_poses
    assert len(back.segments) == len(plan3.segments)
    for a, b in zip(back.segments, plan3.segments):
        assert (a.kind, a.arm, a.holding) == (b.kind, b.arm, b.holding)
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.gamma_deg, b.gamma_deg)


def test_a_format_3_plan_file_still_loads_under_its_old_key_names(tmp_path, plan3):
    """Release 0.9 wrote format 3: the thresholds as ``bending_deg`` ..., the cell as ``scene``.  It reads as the plan
    it was, and is written again in today's names."""
    data = plan_to_json(plan3)
    old_names = {"bending_max_deg": "bending_deg", "accumulation_max_deg": "accumulation_deg", "twist_max_deg": "twist_deg"}
    data["thresholds"] = {old_names.get(k, k): v for k, v in data["thresholds"].items()}
    data["scene"] = data.pop("cell")
    data["format_version"] = 3
    path = tmp_path / "old.json"
    path.write_text(json.dumps(data))
    back = read_plan(path)
    assert back.thresholds == plan3.thresholds and back.cell == plan3.cell and back.format_version == 3
    again = plan_to_json(back)
    assert again["thresholds"] == plan_to_json(plan3)["thresholds"] and "scene" not in again
    assert again["thresholds"]["bending_max_deg"] == 120.0 and again["thresholds"]["twist_max_deg"] == 150.0


def test_same_seed_same_plan(cell, plan3):
    again = plan_task(task_for_goals([3]), "proposed", seed=0, cell=cell)
    a, b = plan_to_json(again), plan_to_json(plan3)
    for data in (a, b):
        data.pop("planning_time_s"), data.pop("timing")  # wall-clock seconds
    assert a == b


@pytest.mark.parametrize(
    "theta,gamma,expected",
    [(100, 50, "success"), (121, 50, "bending"), (100, 91, "entanglement"), (130, 100, "bending+entanglement"), (120, 90, "success")],
)
def test_labels(theta, gamma, expected):
    assert label(theta, gamma, Thresholds(bending_max_deg=120, accumulation_max_deg=90)) == expected


def test_cli_plan_and_check(tmp_path):
    out = tmp_path / "p.json"
    result = cli("plan", "--goal", "3", "--seed", "1", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert "key poses   start →" in result.stdout and "○ success" in result.stdout
    result = cli("check", str(out))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "agrees" in result.stdout


TASK = {
    "name": "t",
    "start": {"xyz": [0.30, 0.15, 1.25], "rpy_deg": [0, 0, -90]},
    "goals": [{"xyz": [0.30, -0.15, 1.25], "rpy_deg": [0, 0, 0]}],
    "pick_arm": "left",
    "constraints": {"bending": {"enabled": True, "max_deg": 120}, "accumulation": {"enabled": True, "max_deg": 90}},
    "planner": {"name": "RRTConnect", "time_limit_s": 60, "seed": 0},
}


def write_task(tmp_path, mutate=None, text=None):
    path = tmp_path / "task.yaml"
    if text is not None:
        path.write_text(text)
    else:
        data = json.loads(json.dumps(TASK))
        if mutate:
            mutate(data)
        path.write_text(yaml.safe_dump(data))
    return path


BAD = {
    "missing file": (None, None, "file not found"),
    "bad yaml": (None, "name: [unclosed\n", "malformed YAML"),
    "unknown key": (lambda d: d.update(colour="red"), None, "unknown key"),
    "threshold out of range": (
        lambda d: d["constraints"]["bending"].update(max_deg=200),
        None,
        "constraints.bending.max_deg: 200.0 is out of range",
    ),
    "unknown planner": (lambda d: d["planner"].update(name="FastPlanner"), None, "planner.name: unknown planner 'FastPlanner'"),
    "bad objective": (lambda d: d["planner"].update(objective="fast"), None, "planner.objective: 'fast' is not one of"),
    "refused planner": (lambda d: d["planner"].update(name="PRM"), None, "planner.name: planner PRM: grows its roadmap"),
    "unreachable goal": (
        lambda d: d["goals"][0].update(xyz=[1.2, 0.0, 1.3]),
        None,
        "goal1: the right arm has no collision-free grasp there",
    ),
    "goal inside the table": (lambda d: d["goals"][0].update(xyz=[0.8, -0.45, 1.1]), None, "goal1: the tool there collides with table"),
    "goal violating bending": (lambda d: d["goals"][0].update(rpy_deg=[180, 0, 0]), None, "over the 120 deg threshold"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_task_inputs(tmp_path, case):
    mutate, text, message = BAD[case]
    path = tmp_path / "missing.yaml" if case == "missing file" else write_task(tmp_path, mutate, text)
    out = tmp_path / "out.json"
    result = cli("plan", "--task", str(path), "--out", str(out))
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tetherplan: error: ") and message in lines[0], lines
    assert not out.exists()


@pytest.mark.parametrize(
    "args,message",
    [(["--goal", "9"], "unknown goal 9"), (["--goal", "x"], "is not a goal number"), (["--time-limit", "0"], "--time-limit")],
)
def test_bad_cli_arguments(tmp_path, args, message):
    result = cli("plan", *args, "--out", str(tmp_path / "o.json"))
    assert result.returncode == 2 and message in result.stderr
    assert not (tmp_path / "o.json").exists()


def test_check_rejects_bad_plan_files(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    for path, message in ((tmp_path / "none.json", "file not found"), (bad, "not a JSON plan file")):
        result = cli("check", str(path))
        assert result.returncode == 2 and message in result.stderr and "Traceback" not in result.stderr


def test_every_shipped_task_file_loads():
    from tetherplan.cell.config import DEFAULT_CONFIG_DIR
    from tetherplan.io.task_file import load_task

    files = sorted((DEFAULT_CONFIG_DIR / "tasks").glob("*.yaml"))
    assert files
    for path in files:
        task = load_task(path)
        assert task.goals and task.cell is not None and task.cell.is_file()


def test_node_database_matches_fresh_computation(cell, tmp_path, monkeypatch):
    from tetherplan.regrasp.grasps import load_grasps
    from tetherplan.regrasp.keyposes import KeyPose, arm_nodes, cached_arm_nodes

    grasps = load_grasps(cell)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    pose = KeyPose("goal3", "goal", task_for_goals([3]).goals[0])
    fresh = arm_nodes(cell, grasps, 0, pose, "right")
    built = cached_arm_nodes(cell, grasps, pose, "right")
    (entry,) = (tmp_path / "tetherplan").glob("*/nodes/*.npz")
    loaded = cached_arm_nodes(cell, grasps, pose, "right")
    entry.write_bytes(b"garbage")
    with pytest.warns(UserWarning, match="corrupt cache entry"):
        rebuilt = cached_arm_nodes(cell, grasps, pose, "right")
    assert fresh and sorted(fresh) == sorted(built) == sorted(loaded) == sorted(rebuilt)
    for g in fresh:
        np.testing.assert_array_equal(fresh[g].q, loaded[g].q)
        np.testing.assert_array_equal(fresh[g].q_pre, rebuilt[g].q_pre)


def test_key_pose_nodes_take_each_grasps_first_free_branch(cell):
    """The node database checks branches in rounds (the next branch only of grasps still without a
    node); its nodes are those of checking every branch and taking each grasp's first free one."""
    from tetherplan.cell.query import CollisionQuery
    from tetherplan.regrasp.grasps import load_grasps
    from tetherplan.regrasp.keyposes import KeyPose, _ik_candidates, arm_nodes

    grasps = load_grasps(cell)
    pose = KeyPose("goal3", "goal", task_for_goals([3]).goals[0])
    candidates = _ik_candidates(cell.robot, "right", grasps, pose)
    expected = {}
    for gid, q, q_pre in candidates:
        if gid in expected:
            continue
        query = CollisionQuery(
            openings={"right": round(grasps[gid].opening, 4)}, touching=frozenset({"right"}), moving=frozenset({"right"}), tool_moves=True
        )
        full = np.tile(cell.robot.q_home, (2, 1))
        full[:, cell.robot.arms["right"].q_slice] = [q, q_pre]
        pre_tool = cell.robot.tcp_poses_batch("right", q_pre[None])[0] @ grasps[gid].tcp_T_tool
        if cell.prepare(query).check(full, np.array([pose.world_T_tool, pre_tool])).all():
            expected[gid] = (q, q_pre)
    nodes = arm_nodes(cell, grasps, 0, pose, "right")
    assert len({gid for gid, _, _ in candidates}) > len(nodes) > 20
    assert list(nodes) == sorted(expected)
    for gid, (q, q_pre) in expected.items():
        np.testing.assert_array_equal(nodes[gid].q, q)
        np.testing.assert_array_equal(nodes[gid].q_pre, q_pre)


def test_low_torque_keeps_the_candidate_whose_trajectories_load_the_wrists_least(cell):
    """Benchmark 4: planning the three cheapest chains in full and keeping the least loading never loads the
    wrists more, by the trajectories' own load, than keeping the first — the chain the static estimate ranks
    first, whose held transfer the planner has to search around — and on seeds 0-1 it loads them less."""
    from tetherplan.regrasp.candidates import planned_load
    from tetherplan.regrasp.planner import Planner

    task = task_for_goals([4])
    lower = 0
    for seed in (0, 1):
        loads = {}
        for candidates in (1, 3):
            plan = Planner(cell, task, candidates=candidates).plan(seed)
            assert plan.status == "success"
            loads[candidates] = planned_load(cell, plan.segments)
        assert loads[3] <= loads[1]
        lower += loads[3] < loads[1]
    assert lower >= 1


@pytest.mark.parametrize("candidates", [0, -1, 25])
def test_a_candidate_count_out_of_range_is_refused(cell, candidates):
    from tetherplan.errors import ConfigError
    from tetherplan.regrasp.planner import Planner

    with pytest.raises(ConfigError, match=rf"candidates: {candidates} is out of range \[1, 24\]"):
        Planner(cell, task_for_goals([1]), candidates=candidates)
