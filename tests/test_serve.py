"""``tetherplan serve``: the tab's task, the live readout, the worker process, and the page in a real browser."""

import json
import shutil
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tetherplan.cell.config import DEFAULT_CELL
from tetherplan.cli import main
from tetherplan.errors import ConfigError
from tetherplan.io.plan_file import plan_text
from tetherplan.io.task_file import load_task, task_for_goals
from tetherplan.regrasp.keyposes import KeyPose
from tetherplan.regrasp.planner import Planner
from tetherplan.serve.draft import Draft
from tetherplan.serve.readout import LatestWins, PoseReader
from tetherplan.serve.worker import Worker

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
ROOT = Path(__file__).resolve().parents[1]
OVER_BENT = {"xyz": [0.3, -0.2, 1.1], "rpy_deg": [180.0, 0.0, 0.0]}  # the cable bends 163° there


@pytest.fixture
def draft():
    return Draft.from_task(task_for_goals([3]), DEFAULT_CELL.resolve())


# -- the tab's task -------------------------------------------------------------------------
def test_a_saved_task_reads_back_as_the_same_task(tmp_path, draft):
    draft.set_pose("goal1", (0.31, -0.2, 1.3), (90, 0, 10))
    draft.add_goal()
    draft.set_planner_setting("seed", 7)
    path = tmp_path / "task.yaml"
    path.write_text(draft.yaml())
    task = load_task(path)
    assert task.cell == DEFAULT_CELL.resolve() and task.seed == 7 and len(task.goals) == 2
    assert np.allclose(task.goals[0], draft.world_T_tool("goal1"), atol=1e-9)
    assert np.allclose(task.goals[1][:3, 3], [0.31, -0.25, 1.3])


def test_an_uploaded_task_is_validated_and_never_names_a_file(draft):
    good = draft.yaml().replace(f"cell: {DEFAULT_CELL.resolve()}", "cell: /etc/passwd").encode()
    loaded = Draft.from_upload("mine.yaml", good, DEFAULT_CELL.resolve())  # the tab's cell, whatever the file says
    assert loaded.cell == DEFAULT_CELL.resolve() and "cell" not in loaded.data
    with pytest.raises(ConfigError, match=r"^mine\.yaml: planner\.seed"):
        Draft.from_upload("mine.yaml", good.replace(b"name: goal3", b"name: goal3\nplanner: {seed: -1}"), DEFAULT_CELL)
    with pytest.raises(ConfigError, match=r"^x\.yaml: not UTF-8"):
        Draft.from_upload("../../x.yaml", b"\xff\xfe", DEFAULT_CELL)
    with pytest.raises(ConfigError, match="malformed YAML"):
        Draft.from_upload("y.yaml", b"start: [", DEFAULT_CELL)


def test_goals_can_be_added_and_removed_within_the_schema(draft):
    assert draft.add_goal() == "goal2" and draft.pose_names() == ["start", "goal1", "goal2"]
    draft.remove_goal("goal1")
    with pytest.raises(ConfigError, match="at least one goal"):
        draft.remove_goal("goal1")
    with pytest.raises(ConfigError, match="no pose 'goal9'"):
        draft.set_pose("goal9", (0, 0, 1), (0, 0, 0))
    with pytest.raises(ConfigError, match="finite"):
        draft.set_pose("goal1", (np.nan, 0, 1), (0, 0, 0))


def test_a_new_goal_is_one_the_planner_accepts(draft):
    refused = []

    def accepted(d, name):
        refused.append(d.pose(name)["xyz"])
        return len(refused) > 2  # the first two steps refused: the third is taken

    assert draft.add_goal(accepted) == "goal2"
    assert draft.pose("goal2")["xyz"] == [0.3, -0.2, 1.3]  # goal1 moved +5 cm in x, the third step
    assert draft.add_goal(lambda d, name: False) == "goal3" and draft.pose("goal3")["xyz"][1] == pytest.approx(-0.25)


def test_the_tab_types_start_joints_and_continues_from_a_plan(cell, draft):
    draft.set_start_arm("left", "-145, -146, -140, -7, -130, -123", 6)
    assert draft.task().start_arms["left"] == pytest.approx(np.radians([-145, -146, -140, -7, -130, -123]))
    with pytest.raises(ConfigError, match=r"arms_deg\.left: 'a, b' is not comma-separated numbers"):
        draft.set_start_arm("left", "a, b", 6)
    with pytest.raises(ConfigError, match=r"arms_deg\.left: 2 values for the arm's 6 joints"):
        draft.set_start_arm("left", "1, 2", 6)
    draft.set_start_arm("left", "", 6)
    assert "arms_deg" not in draft.data
    draft.data["end"] = "hold"
    plan = Planner(cell, draft.task()).plan(seed=0)
    assert plan.status == "success"
    draft.continue_from(plan)
    task = draft.task()
    assert (
        task.held_by == plan.segments[-1].holding
        and np.abs(np.concatenate([task.start_arms["left"], task.start_arms["right"]]) - plan.segments[-1].q[-1]).max() < 1e-9
    )
    last = plan.segments[-1]
    assert task.start_winding_deg == pytest.approx((last.path.a_theta[-1], last.path.a_phi[-1]))  # Γ goes on in the grasp
    draft.set_pose("start", draft.pose("start")["xyz"], draft.pose("start")["rpy_deg"])
    assert draft.task().held_by == task.held_by  # the hand stays with a start that moves
    again = Draft.from_task(draft.task(), DEFAULT_CELL.resolve())
    assert again.task().start_winding_deg == task.start_winding_deg and again.task().start_twist_deg == task.start_twist_deg


# -- the live readout -----------------------------------------------------------------------
def test_the_readout_says_what_the_planner_would(cell, draft):
    reader = PoseReader(cell)
    ok = reader.read(draft, "goal1")
    planner = Planner(cell, draft.task(), "proposed")
    goal = KeyPose("goal1", "goal", draft.world_T_tool("goal1"))
    assert not ok.refusal and ok.grasps["right"] == len(planner.nodes_at(goal, "right")) > 0
    draft.set_pose("goal1", OVER_BENT["xyz"], OVER_BENT["rpy_deg"])
    bent = reader.read(draft, "goal1")
    with pytest.raises(ConfigError) as refused:
        Planner(cell, draft.task(), "proposed").check_goals()
    assert bent.refusal == str(refused.value).removeprefix("task in the panel: ") and "bends 163.2 deg" in bent.refusal
    draft.mode = "unconstrained"
    assert reader.read(draft, "goal1").bending_max_deg is None  # the cable-blind planner would take it
    draft.mode = "proposed"
    draft.set_pose("goal1", (0.3, -0.2, 1.04), (0, 0, 0))  # the tool into the table
    sunk = reader.read(draft, "goal1")
    assert "collides with table" in sunk.refusal and sunk.bodies == ("table",) and not sunk.balancer
    draft.set_pose("goal1", (0.45, 0.0, 2.3), (180, 0, 0))  # above the balancer's eyelet, the cable side down
    assert reader.read(draft, "goal1").balancer


def test_the_view_marks_the_bodies_a_refusal_names(cell):
    import viser

    from tetherplan.viz.cellview import MARKED_COLOUR, CellView

    server = viser.ViserServer(port=0, verbose=False)
    try:
        view = CellView(server.scene, cell)
        view.mark({"table", "left_forearm_link"})
        colours = {name: tuple(h.color) for (_, h), name in zip(view.links, view._link_names)}
        assert colours["left_forearm_link"] == MARKED_COLOUR and tuple(view.table.color) == MARKED_COLOUR
        assert colours["right_forearm_link"] != MARKED_COLOUR
        view.mark(set())
        assert tuple(view.table.color) != MARKED_COLOUR
    finally:
        server.stop()


def test_latest_wins_drops_superseded_poses():
    ran, gate = [], threading.Event()
    runner = LatestWins("test")
    runner.submit("goal1", lambda: (gate.wait(5), ran.append(0)))
    time.sleep(0.1)
    for k in range(1, 6):
        runner.submit("goal1", lambda k=k: ran.append(k))
    runner.submit("start", lambda: ran.append("start"))
    gate.set()
    for _ in range(100):
        if runner.idle():
            break
        time.sleep(0.05)
    runner.close()
    assert ran == [0, 5, "start"]


# -- the worker process ---------------------------------------------------------------------
def wait(worker, kind, payload, timeout=120):
    box, done = {}, threading.Event()
    stages = []
    worker.run(
        kind,
        payload,
        lambda stage, f: stages.append((stage, f)),
        lambda r: (box.update(result=r), done.set()),
        lambda e: (box.update(error=e), done.set()),
    )
    assert done.wait(timeout), f"{kind} did not finish"
    return box, stages


def test_the_worker_plans_cancels_and_survives_failures(draft):
    worker = Worker(DEFAULT_CELL.resolve())
    try:
        payload = {"task": draft.data, "name": draft.name, "mode": "proposed"}
        box, stages = wait(worker, "plan", payload)
        assert json.loads(box["result"]["plan"])["status"] == "success"
        assert plan_text(box["result"]["model"]) == box["result"]["plan"]  # the Plan itself beside its text, the same plan
        fractions = [f for _, f in stages]
        assert stages[0][0] == "databases" and fractions == sorted(fractions) and fractions[-1] < 1
        assert {s for s, _ in stages} >= {"leg 1/1: regrasp graph", "leg 1/1: motions", "leg 1/1: trajectories"}
        checked, _ = wait(worker, "check", {"plan": box["result"]["plan"], "name": "plan.json"})
        assert checked["result"]["ok"] and checked["result"]["lines"][0].startswith("plan.json: ")
        bent = {**draft.data, "goals": [OVER_BENT]}
        box, _ = wait(worker, "plan", {**payload, "task": bent})
        assert "goal1: the cable bends 163.2 deg" in box["error"]
        called = []
        worker.run("simulate", {"plan": '{"not": "a plan"}'}, called.append, called.append, called.append)
        assert worker.busy and worker.cancel() and not worker.busy
        box, _ = wait(worker, "plan", payload)  # a fresh process takes the next job
        assert "result" in box and not called
    finally:
        worker.close()


def test_a_cancelled_or_dead_worker_is_replaced(draft):
    worker = Worker(DEFAULT_CELL.resolve())
    try:
        payload = {"task": {**draft.data, "planner": {"time_limit_s": 30}}, "name": draft.name, "mode": "proposed"}
        called, started, release = [], threading.Event(), threading.Event()
        # The first progress report holds the reader until the job is cancelled: whatever the job says next is dropped.
        worker.run("plan", payload, lambda *a: (started.set(), release.wait(10)), called.append, called.append)
        assert started.wait(60)  # the plan is running in the child
        old = worker._process
        assert worker.cancel() and old.wait(10) is not None
        release.set()
        time.sleep(0.5)
        assert not called
        box, _ = wait(worker, "plan", payload)
        assert "result" in box
        worker._process.kill()  # a crash between jobs: the next job gets a new process
        worker._process.wait(10)
        time.sleep(0.2)
        box, _ = wait(worker, "plan", payload)
        assert "result" in box
        done = threading.Event()
        worker.run("plan", payload, lambda *a: worker._process.kill(), called.append, lambda e: (called.append(e), done.set()))
        assert done.wait(60) and "ended unexpectedly" in called[-1]  # a crash during a job: its error
    finally:
        worker.close()


def test_stage_fractions_rise_through_the_legs(cell):
    """The planner's progress events: databases first, then each leg's stages, the fraction never falling."""
    from tetherplan.io.task_file import task_for_goals
    from tetherplan.regrasp.planner import Planner

    events = []
    Planner(cell, task_for_goals([5, 2]), progress=events.append).plan(0)
    fractions = [e.fraction for e in events]
    assert events[0].stage == "databases" and fractions[0] == 0 and fractions == sorted(fractions) and fractions[-1] < 1
    assert {e.message for e in events} >= {"leg 1/2: regrasp graph", "leg 2/2: trajectories"}


# -- the command line -----------------------------------------------------------------------
@pytest.mark.parametrize(
    "argv,message",
    [
        (["--port", "70000"], "--port: 70000 is out of range"),
        (["--cell", "nowhere.yaml"], "nowhere.yaml: file not found"),
        (["--task", "nowhere.yaml"], "nowhere.yaml: file not found"),
        (["--host", "192.0.2.1"], "--host: cannot listen on 192.0.2.1"),
    ],
)
def test_serve_refuses_bad_arguments_in_one_line(capsys, argv, message):
    assert main(["serve", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


# -- the page in a real browser -------------------------------------------------------------
BROWSER_ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--no-first-run"]  # fmt: skip
browser_test = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (.ci/run installs it)")


@pytest.fixture(scope="module")
def app():
    from tetherplan.serve.app import App

    server = App(port=0)
    yield server
    server.close()


@pytest.fixture(scope="module")
def browser():
    playwright = pytest.importorskip("playwright.sync_api")
    with playwright.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=BROWSER_ARGS)
        yield b
        b.close()


def open_page(browser, app):
    page = browser.new_page(viewport={"width": 960, "height": 640}, accept_downloads=True)
    page.goto(app.url)
    page.wait_for_selector("text=grasps:", timeout=60000)
    return page


def vector_box(page, label, index, k):
    """The k-th number box of the index-th vector field labelled ``label`` (start 0, goal1 1)."""
    first = page.locator("label", has_text=label).nth(index).get_attribute("for")
    row = page.locator(f"input[id='{first}']").locator("xpath=ancestor::div[contains(@class,'mantine-Flex-root')][1]")
    return row.locator("input").nth(k)


def session_of(app, before):
    for _ in range(100):
        new = set(app.sessions) - before
        if new:
            return app.sessions[new.pop()]
        time.sleep(0.05)
    raise AssertionError("no session for the page")


def pixels(page, path):
    page.screenshot(path=str(path))
    return np.asarray(Image.open(path).convert("RGB"), dtype=int)


def text_shows(page, text, timeout=30000):
    page.wait_for_function("t => document.body.innerText.includes(t)", arg=text, polling=50, timeout=timeout)


@browser_test
def test_the_page_draws_the_cell_and_edits_a_goal(tmp_path, app, browser):
    from test_viz import has_the_cell, scene_content

    before = set(app.sessions)
    page = open_page(browser, app)
    session = session_of(app, before)
    # A software renderer under load draws the meshes over a few seconds: look up to ten times, a second apart.
    contents = []
    for k in range(10):
        page.wait_for_timeout(1000)
        contents.append(scene_content(pixels(page, tmp_path / f"page{k}.png")[:, :640]))
        if has_the_cell(contents[-1]):
            break
    assert has_the_cell(contents[-1]), contents
    x = vector_box(page, "xyz (m)", 1, 0)
    x.fill("0.33")
    x.press("Enter")
    first = f"θ {app.reader.read(app.initial, 'goal1').theta_deg:.1f}°"
    for _ in range(100):
        if np.isclose(session.poses["goal1"]["gizmo"].position[0], 0.33):
            break
        time.sleep(0.05)
    assert np.isclose(session.poses["goal1"]["gizmo"].position[0], 0.33)  # the gizmo followed the field
    reading = app.reader.read(session.draft, "goal1")
    text_shows(page, f"θ {reading.theta_deg:.1f}°")
    assert first not in page.inner_text("body")
    # An over-bent goal: the planner's refusal, in the panel.
    for k, v in enumerate(OVER_BENT["xyz"]):
        vector_box(page, "xyz (m)", 1, k).fill(str(v))
    vector_box(page, "rpy (deg)", 1, 0).fill("180")
    vector_box(page, "rpy (deg)", 1, 0).press("Enter")
    text_shows(page, "refused: goal1: the cable bends 163.2 deg at the pose itself, over the 120 deg threshold")
    # A second tab has its own task; closing it ends its worker process.
    before = set(app.sessions)
    second = open_page(browser, app)
    other = session_of(app, before)
    assert vector_box(second, "xyz (m)", 1, 0).input_value() == "0.25"
    assert "refused" not in second.inner_text("body")
    assert vector_box(page, "xyz (m)", 1, 0).input_value() == "0.3"
    second.close()
    other.worker._process.wait(timeout=20)
    assert other.closed and other not in app.sessions.values()
    page.close()


@browser_test
def test_plan_play_download_and_check(tmp_path, app, browser):
    before = set(app.sessions)
    page = open_page(browser, app)
    session = session_of(app, before)
    page.get_by_role("tab", name="Plan").click()
    page.get_by_role("button", name="Plan", exact=True).click()
    text_shows(page, "○ success", timeout=120000)
    text_shows(page, "start → ")
    assert len(session.quiet_s) == 1 and 0 < session.quiet_s[0][0] < 120  # the plan's longest stretch without progress ...
    assert (
        session.quiet_s[0][1] in {"start", "databases", "showing the result", "writing the plan", "the wrist loads"}
        or ": " in session.quiet_s[0][1]
    )  # ... after a stage
    for _ in range(200):  # the plots follow the result table
        if session.plots is not None and session.cable_plot.visible:
            break
        time.sleep(0.05)
    assert session.plots is not None and session.cable_plot.visible
    assert session.cable_plot.image.shape == session.plots[0].pixels.shape  # the drawn plot, not the 8x8 placeholder
    page.wait_for_timeout(500)
    a = pixels(page, tmp_path / "a.png")[:, :560]
    page.wait_for_timeout(1500)
    b = pixels(page, tmp_path / "b.png")[:, :560]
    assert (np.abs(a - b).sum(axis=2) > 30).sum() > 200  # the arms moved between two instants
    page.get_by_role("tab", name="Outputs").click()
    with page.expect_download() as download:
        page.get_by_role("button", name="Plan file").click()
    path = tmp_path / "plan.json"
    download.value.save_as(path)
    assert main(["check", str(path)]) == 0
    page.close()


def plan_with_time_limit(page, seconds, shows):
    page.get_by_role("tab", name="Task").click()
    box = page.locator(f"input[id='{page.locator('label', has_text='time limit (s)').get_attribute('for')}']")
    box.fill(str(seconds))
    box.press("Enter")
    page.wait_for_timeout(300)
    page.get_by_role("tab", name="Plan").click()
    page.get_by_role("button", name="Plan", exact=True).click()
    text_shows(page, shows, timeout=120000)


@browser_test
def test_a_bad_number_is_refused_by_the_server_and_the_field_restored(app, browser):
    page = open_page(browser, app)
    box = page.locator(f"input[id='{page.locator('label', has_text='time limit (s)').get_attribute('for')}']")
    box.fill("-5")
    box.press("Enter")
    text_shows(page, "time limit (s): -5 is out of range (0, ∞]; kept the last value")
    page.wait_for_function(f"() => document.getElementById('{box.get_attribute('id')}').value === '60'", timeout=20000)
    # viser's text fields carry ids of their own, not their labels': the left arm's is the one showing its home.
    joints = page.locator("input").nth(
        page.evaluate("() => [...document.querySelectorAll('input')].findIndex(e => e.value.startsWith('-155, -146'))")
    )
    joints.fill("1, 2")
    joints.press("Enter")
    text_shows(page, "arms_deg.left: 2 values for the arm's 6 joints")
    x = vector_box(page, "xyz (m)", 1, 0)
    x.fill("1000")
    x.press("Enter")
    text_shows(page, "goal1.xyz: 1000 m is outside the cell (at most 100 m from its origin)")
    page.wait_for_function(f"() => document.getElementById('{x.get_attribute('id')}').value === '0.25'", timeout=20000)
    page.close()


@browser_test
def test_a_failed_plan_is_a_message_and_the_server_lives_on(app, browser):
    page = open_page(browser, app)
    plan_with_time_limit(page, 0.1, "⊗ no_solution")
    text_shows(page, "no plan:")
    plan_with_time_limit(page, 60, "○ success")
    page.close()


@browser_test
def test_ctrl_c_stops_the_server_and_its_workers(tmp_path, browser):
    import os
    import signal
    import subprocess
    import sys

    import psutil

    exe = Path(sys.executable).with_name("tetherplan")
    task = tmp_path / "short.yaml"  # a time limit under any widget's old minimum: the panel still opens
    task.write_text((ROOT / "config/tasks/goal3.yaml").read_text().replace("time_limit_s: 60", "time_limit_s: 0.05"))
    argv = [str(exe), "serve", "--port", "0", "--cell", str(DEFAULT_CELL), "--task", str(task)]
    from test_dask import default_sigint

    proc = subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=default_sigint
    )
    try:
        line = proc.stdout.readline()
        assert line.startswith("tetherplan serve: http://127.0.0.1:"), line
        page = browser.new_page()
        page.goto(line.split()[2])
        page.wait_for_selector("text=grasps:", timeout=60000)
        children = psutil.Process(proc.pid).children(recursive=True)
        assert children  # the tab's worker process
        os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: to the whole foreground group
        out, err = proc.communicate(timeout=30)
        page.close()
    finally:
        proc.kill()
    assert proc.returncode == 0 and "stopping" in out and "Traceback" not in err, err
    gone, alive = psutil.wait_procs(children, timeout=10)
    assert not alive


def test_a_task_the_panel_cannot_offer_is_refused_at_startup(tmp_path, capsys):
    task = tmp_path / "prm.yaml"
    task.write_text(
        (ROOT / "config/tasks/goal3.yaml")
        .read_text()
        .replace("name: RRTConnect", "name: PRM")
        .replace("cell: ../", f"cell: {ROOT}/config/")
    )
    assert main(["serve", "--task", str(task), "--port", "0"]) == 2
    assert "planner.name: 'PRM' is not one the panel offers" in capsys.readouterr().err


def test_a_task_file_serves_in_its_own_cell():
    from tetherplan.serve.app import _cell_and_task

    cell, task = _cell_and_task(None, str(ROOT / "config/cells/baxter/tasks/goal3.yaml"))
    assert cell.config.source.name == "baxter.yaml" and task.cell == cell.config.source.resolve()


@browser_test
def test_task_files_pin_and_cancel_in_the_panel(tmp_path, app, browser):
    page = open_page(browser, app)
    with page.expect_download() as download:
        page.get_by_role("button", name="Save task YAML").click()
    saved = tmp_path / "task.yaml"
    download.value.save_as(saved)
    assert load_task(saved).name == "goal3"  # what the page saves, --task reads
    saved.write_text(saved.read_text().replace("xyz: [0.25, -0.2, 1.3]", "xyz: [0.27, -0.2, 1.3]"))
    page.set_input_files("input[type=file]", str(saved))
    text_shows(page, "loaded task.yaml")
    page.wait_for_function("() => [...document.querySelectorAll('input')].some(i => i.value === '0.27')", timeout=20000)
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nstart: {xyz: [0, 0, 1]}\ngoals: []\n")
    page.set_input_files("input[type=file]", str(bad))
    text_shows(page, "bad.yaml: goals: [] should be non-empty")
    page.get_by_role("tab", name="Plan").click()
    page.get_by_role("button", name="Plan", exact=True).click()
    text_shows(page, "○ success", timeout=120000)
    # A replay takes tens of seconds (a plan of this task a fraction of one): the job to cancel.
    page.get_by_role("tab", name="Outputs").click()
    page.get_by_role("button", name="Simulate (MuJoCo)").click()
    page.get_by_role("button", name="Cancel").click()
    text_shows(page, "cancelled")
    page.get_by_role("tab", name="Plan").click()
    page.get_by_role("button", name="Pin for comparison").click()
    text_shows(page, "pinned: the next plan")
    page.get_by_role("button", name="Plan", exact=True).click()
    text_shows(page, "pinned\n", timeout=120000)  # the result table's second column
    page.close()
