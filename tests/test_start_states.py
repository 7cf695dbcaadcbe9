"""Plans that start where the robot is (``arms_deg``, ``start.held_by``), continue a plan (``--after``) and end at given
joints (``end: {arms_deg}``); ``check`` holds the plan to the start its task gives."""

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

import tetherplan as tp
from tetherplan.errors import ConfigError, NoGrasp, PoseCollision
from tetherplan.io.plan_file import read_plan, write_plan
from tetherplan.io.task_file import task_after, task_from_dict

START = {"xyz": [0.30, 0.15, 1.25], "rpy_deg": [0, 0, -90]}  # the benchmarks' start
GOAL3 = {"xyz": [0.25, -0.20, 1.30], "rpy_deg": [90, 0, 0]}
GOAL1 = {"xyz": [0.30, -0.15, 1.25], "rpy_deg": [0, 0, 0]}
HOME_LEFT = [-155, -146, -140, -7, -130, -123]
HOME_RIGHT = [155, -34, 140, -173, 130, -87]


def task(tmp_path, **keys):
    data = {"name": "given", "start": START, "goals": [GOAL3], **keys}
    return task_from_dict(data, tmp_path / "task.yaml")


@pytest.fixture(scope="module")
def held(cell, tmp_path_factory):
    """A plan that ends holding the tool at goal 3, written to a file."""
    folder = tmp_path_factory.mktemp("held")
    plan = tp.plan_task(task(folder, end="hold"), "proposed", seed=0, cell=cell)
    assert plan.status == "success" and plan.segments[-1].holding is not None
    return write_plan(plan, folder / "held.json")


def test_a_plan_after_a_held_one_starts_where_it_ended_and_passes_check(cell, held):
    first = read_plan(held)
    after = task_after(first, held, goal_ids=[1])
    assert after.held_by == first.segments[-1].holding
    plan = tp.plan_task(after, "proposed", seed=0, cell=cell)
    assert plan.status == "success"
    assert np.abs(plan.segments[0].q[0] - first.segments[-1].q[-1]).max() <= 1e-6
    assert np.abs(plan.segments[0].trajectory.q[0] - first.segments[-1].trajectory.q[-1]).max() <= 1e-6
    assert plan.segments[0].holding == after.held_by and plan.segments[0].kind == "transfer"  # no pick: it holds the tool
    assert plan.segments[0].twist_deg[0] == pytest.approx(first.segments[-1].twist_deg[-1], abs=1e-6)  # the cable keeps its twist
    audit = tp.verify(cell, plan)
    assert audit.passed, audit.findings


def test_the_same_state_written_as_a_task_plans(cell, held, tmp_path):
    """``start.held_by`` and ``arms_deg`` as a user types them: degrees rounded to 1e-3, the tool pose to 0.1 mm."""
    first = read_plan(held)
    last = first.segments[-1]
    half = len(last.q[-1]) // 2
    degrees = np.round(np.degrees(last.q[-1]), 3)
    data = {
        "name": "typed",
        "start": {"xyz": np.round(last.tool_pose[-1][:3, 3], 4).tolist(), "rpy_deg": [90, 0, 0], "held_by": last.holding},
        "arms_deg": {"left": degrees[:half].tolist(), "right": degrees[half:].tolist()},
        "goals": [GOAL1],
    }
    plan = tp.plan_task(task_from_dict(data, tmp_path / "typed.yaml"), "proposed", seed=0, cell=cell)
    assert plan.status == "success" and plan.segments[0].holding == last.holding
    assert np.abs(plan.segments[0].q[0] - np.radians(degrees)).max() <= 1e-9
    assert tp.verify(cell, plan).passed


def test_a_left_arm_ten_degrees_off_home_plans_from_there(cell, tmp_path):
    left = [h + 10 * (k == 0) for k, h in enumerate(HOME_LEFT)]
    plan = tp.plan_task(task(tmp_path, arms_deg={"left": left}), "proposed", seed=0, cell=cell)
    assert plan.status == "success"
    expected = np.radians(left + HOME_RIGHT)
    assert np.abs(plan.segments[0].q[0] - expected).max() <= 1e-9
    last = plan.segments[-1]
    assert last.kind == "home" and np.abs(last.q[-1] - cell.robot.q_home).max() <= 1e-9  # end: home brings both arms home
    assert tp.verify(cell, plan).passed


def test_a_plan_ends_at_the_joints_its_task_gives(cell, tmp_path):
    right = [h + 15 * (k == 0) for k, h in enumerate(HOME_RIGHT)]  # (15 deg the other way, its palm meets the goal's cable)
    plan = tp.plan_task(task(tmp_path, end={"arms_deg": {"right": right}}), "proposed", seed=0, cell=cell)
    assert plan.status == "success" and plan.key_poses[-1] == "end"
    assert np.abs(plan.segments[-1].q[-1] - np.radians(HOME_LEFT + right)).max() <= 1e-9
    assert plan.segments[-1].holding is None
    assert tp.verify(cell, plan).passed


def test_check_holds_a_plan_to_its_tasks_start(cell, held):
    """The file's task says the left arm starts 10 degrees off: a plan that starts elsewhere fails check."""
    plan = read_plan(held)
    moved = dict(plan.task, arms_deg={"left": [h + 10 * (k == 0) for k, h in enumerate(HOME_LEFT)]})
    findings = tp.verify(cell, dataclasses.replace(plan, task=moved)).findings
    assert any("start: the first waypoint is 0.175 rad from the task's arms_deg joints" in f for f in findings), findings
    held_by = dict(plan.task, start=dict(plan.task["start"], held_by="right"))
    findings = tp.verify(cell, dataclasses.replace(plan, task=held_by)).findings
    assert any("start: the task's tool starts in the right hand" in f for f in findings), findings


@pytest.mark.parametrize(
    "keys, error, message",
    [
        ({"arms_deg": {"left": [0, 0, 0]}}, ConfigError, "arms_deg.left: 3 values for the left arm's 6 joints"),
        (
            {"arms_deg": {"left": [-155, -146, -140, -7, -130, 400]}},
            ConfigError,
            "arms_deg.left: left_wrist_3_joint at 400 deg is past its upper limit 360 deg",
        ),
        (
            {"arms_deg": {"right": [155, -34, 140, -173, 130, -87]}, "start": {**START, "held_by": "left"}},
            NoGrasp,
            "start.held_by: the left gripper",
        ),
        (
            {"arms_deg": {"left": [-65, -146, -140, -7, -130, -123]}},
            PoseCollision,
            "start: the robot at its arms_deg joints collides: frame_torso with left_gripper_palm",
        ),
        ({"end": {"arms_deg": {"lefty": [0]}}}, ConfigError, "unknown key 'lefty' (did you mean 'left'?)"),
    ],
    ids=["count", "limit", "no grasp", "collides", "misspelt"],
)
def test_a_bad_start_or_end_names_what_is_wrong(cell, tmp_path, keys, error, message):
    with pytest.raises(error) as caught:
        tp.Planner(cell, task(tmp_path, **keys)).plan(seed=0)
    assert message in str(caught.value)


def test_plan_after_on_the_command_line(held, tmp_path):
    out = tmp_path / "next.json"
    run = subprocess.run(
        [sys.executable, "-m", "tetherplan.cli", "plan", "--after", str(held), "--goal", "1", "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    assert "after held.json" in run.stdout and json.loads(out.read_text())["task"]["start"]["held_by"] in ("left", "right")
    bad = subprocess.run(
        [sys.executable, "-m", "tetherplan.cli", "plan", "--after", str(tmp_path / "none.json")], capture_output=True, text=True
    )
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "none.json" in bad.stderr


def test_a_written_task_reads_back_with_its_start_state(tmp_path):
    path = tmp_path / "t.yaml"
    path.write_text(yaml.safe_dump({"name": "t", "start": {**START, "held_by": "left", "twist_deg": 30}, "goals": [GOAL3]}))
    t = tp.load_task(path)
    assert t.held_by == "left" and t.pick_arm == "left" and t.start_twist_deg == 30.0
    with pytest.raises(ConfigError, match="pick_arm: the tool starts held by the left arm"):
        task_from_dict({"name": "t", "start": {**START, "held_by": "left"}, "goals": [GOAL3], "pick_arm": "right"}, path)


def test_a_held_start_goes_on_with_its_winding_and_check_recomputes_it(cell, held, tmp_path):
    """Γ in the grasp that goes on: the task's start.winding_deg is where Eq. 3 resumes, for the planner and the auditor."""
    first = read_plan(held)
    after = task_after(first, held, goal_ids=[1])
    after.source["start"]["winding_deg"] = [20.0, -10.0]
    after.start_winding_deg = (20.0, -10.0)
    plan = tp.plan_task(after, "proposed", seed=0, cell=cell)
    assert plan.status == "success" and plan.segments[0].gamma_deg[0] == pytest.approx(30.0)
    assert plan.segments[0].trajectory.gamma_deg[0] == pytest.approx(30.0)
    assert tp.verify(cell, plan).passed
    told = dict(plan.task, start=dict(plan.task["start"], winding_deg=[0.0, 0.0]))
    findings = tp.verify(cell, dataclasses.replace(plan, task=told)).findings
    assert any("stored gamma_deg 30" in f for f in findings), findings
    with pytest.raises(ConfigError, match="start.winding_deg: only a tool that starts in a hand"):
        task(tmp_path, start={**START, "winding_deg": [1, 2]})


def test_an_end_home_check_needs_both_arms_home(cell, tmp_path):
    """The left arm starts 10 degrees off home: the plan ends with both arms home, and one whose last waypoint leaves
    the left arm where it started fails check."""
    left = [h + 10 * (k == 0) for k, h in enumerate(HOME_LEFT)]
    plan = tp.plan_task(task(tmp_path, arms_deg={"left": left}), "proposed", seed=0, cell=cell)
    assert plan.status == "success" and np.abs(plan.segments[-1].q[-1] - cell.robot.q_home).max() < 1e-9
    last = plan.segments[-1]
    q = last.q.copy()
    q[-1, 0] = np.radians(left[0])
    cut = dataclasses.replace(plan, segments=[*plan.segments[:-1], dataclasses.replace(last, path=last.path.with_q(q))])
    assert any("end: the task says home, but the arms end 0.175 rad from it" in f for f in tp.verify(cell, cut).findings)


@pytest.mark.parametrize(
    "keys, message",
    [
        ({"end": {"arms_deg": {"left": [-65, -146, -140, -7, -130, -123]}}}, "end.arms_deg: the robot there collides: frame_torso with"),
        ({"start": {**START, "twist_deg": 400}}, "start.twist_deg: 400 deg is past the twist limit 150 deg already"),
    ],
    ids=["end collides", "twist past the limit"],
)
def test_an_end_or_start_no_plan_can_keep_is_refused_before_planning(cell, tmp_path, keys, message):
    with pytest.raises(ConfigError) as caught:
        tp.Planner(cell, task(tmp_path, **keys)).check_goals()
    assert message in str(caught.value)


def test_after_a_plan_that_left_the_tool_resting_keeps_the_task_files_pick_arm(cell, held, tmp_path):
    rested = tp.plan_task(task(tmp_path), "proposed", seed=0, cell=cell)
    path = write_plan(rested, tmp_path / "rested.json")
    other = tmp_path / "other.yaml"
    back = {"name": "back", "start": START, "goals": [GOAL1], "pick_arm": "right", "place_arm": "left"}
    other.write_text(yaml.safe_dump(json.loads(json.dumps(back))))
    assert task_after(read_plan(path), path, task_path=other).pick_arm == "right"
    assert task_after(read_plan(held), held, task_path=other).pick_arm == read_plan(held).segments[-1].holding


def test_the_docs_example_of_a_start_held_plans(cell, tmp_path):
    """docs/config.md's "Start and end states" example, as written there."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs/config.md").read_text()
    block = text.split("### Start and end states", 1)[1].split("```yaml", 1)[1].split("```", 1)[0]
    path = tmp_path / "example.yaml"
    path.write_text("name: example\n" + block)
    plan = tp.plan_task(tp.load_task(path), "proposed", seed=0, cell=cell)
    assert plan.status == "success" and plan.segments[0].holding == "right" and tp.verify(cell, plan).passed


def test_the_replay_starts_a_held_tool_in_its_hand(held):
    """A plan that starts with the tool in a hand has no grasp segment: the replay grasps it before it settles."""
    from tetherplan.physics.replay import _events

    plan = tp.plan_task(task_after(read_plan(held), held, goal_ids=[1]), "proposed", seed=0)
    events = _events(plan)
    assert events[0] == (-np.inf, "grasp", plan.segments[0].holding) and events[1][1] == "release"
    assert _events(read_plan(held))[0][0] >= 0.0  # a tool that starts resting is grasped where the plan grasps it


def test_a_held_start_past_its_threshold_or_an_end_in_the_cable_is_refused(cell, held, tmp_path):
    from tetherplan.io.task_file import plan_end

    start, arms_deg = plan_end(read_plan(held))
    wound = task(tmp_path, start={**start, "winding_deg": [100, 0]}, arms_deg=arms_deg)
    with pytest.raises(ConfigError, match="start.winding_deg: Γ 100 deg is past the threshold 90 deg already"):
        tp.Planner(cell, wound).check_goals()
    # The right TCP on the cable's straight line from goal 3 to the anchor, a fifth of the way up (IK, found once):
    # the cable is an obstacle there in proposed mode, and not for the cable-blind planner.
    on_cable = {"arms_deg": {"right": [150.289, 2.327, 101.271, -167.234, 127.89, -51.096]}}
    with pytest.raises(PoseCollision, match=r"end\.arms_deg: the robot there collides: .*cable"):
        tp.Planner(cell, task(tmp_path, end=on_cable)).check_goals()
    tp.Planner(cell, task(tmp_path, end=on_cable), "unconstrained").check_goals()


def test_a_plan_file_takes_an_integer_orjson_cannot_write(cell, tmp_path):
    plan = tp.plan_task(task(tmp_path, planner={"time_limit_s": 10**23}), "proposed", seed=0, cell=cell)
    path = write_plan(plan, tmp_path / "big.json")
    assert read_plan(path).task["planner"]["time_limit_s"] == 1e23


def test_check_after_holds_a_plan_to_the_end_of_the_one_it_continues(cell, held, tmp_path):
    """``check --after``: both plans recomputed from their joints; a continued plan whose task lies about the winding
    it starts with, and stores Γ to match, passes ``check`` alone but not ``check --after``."""
    after = tp.plan_task(task_after(read_plan(held), held, goal_ids=[1]), "proposed", seed=0, cell=cell)
    path = write_plan(after, tmp_path / "after.json")
    run = lambda *a: subprocess.run([sys.executable, "-m", "tetherplan.cli", "check", *map(str, a)], capture_output=True, text=True)
    ok = run(path, "--after", held)
    assert ok.returncode == 0 and "after       " in ok.stdout and "starts where it ends" in ok.stdout, ok.stdout
    other = write_plan(tp.plan_task(task(tmp_path), "proposed", seed=0, cell=cell), tmp_path / "other.json")
    bad = run(path, "--after", other)
    assert bad.returncode == 1 and "DOES NOT start where it ends" in bad.stdout
    assert "after: the previous plan ends with the tool in no hand" in bad.stdout
    data = json.loads(path.read_text())
    data["task"]["start"]["winding_deg"] = [5.0, 0.0]  # the previous plan left Γ's sums at 0 in this grasp
    lied = tmp_path / "lied.json"
    lied.write_text(json.dumps(data))
    assert "Γ's sums start at [5.0, 0.0] deg, the previous plan leaves [0.0, 0.0]" in run(lied, "--after", held).stdout
