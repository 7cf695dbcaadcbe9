"""The HTML animation and the plots: produced headless, self-contained, and they render."""

import re
import shutil

import numpy as np
import pytest
from PIL import Image

from tetherplan.io.task_file import task_for_goals
from tetherplan.model.plan import Thresholds
from tetherplan.regrasp.planner import plan_task
from tetherplan.viz.animation import animate, frame_indices, timed_frames
from tetherplan.viz.cellview import BLUE, RED, YELLOW, cable_colour
from tetherplan.viz.plots import plot_plans, plot_table1, plot_table2

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def plans(cell):
    task = task_for_goals([1])
    return [
        ("proposed", plan_task(task, "proposed", seed=0, cell=cell)),
        ("unconstrained", plan_task(task, "unconstrained", seed=0, cell=cell)),
    ]


@pytest.fixture(scope="module")
def animation(cell, plans):
    return animate(cell, plans[0][1], max_frames=150)


def test_frames_cover_every_waypoint_or_a_documented_subsample(plans):
    plan = plans[0][1]
    every = frame_indices(plan, max_frames=10**6)
    assert len(every) == plan.waypoints()
    sub = frame_indices(plan, max_frames=100)
    k = int(np.ceil(plan.waypoints() / 100))
    last_of_segments = {(s, len(seg.q) - 1) for s, seg in enumerate(plan.segments)}
    assert last_of_segments <= set(sub)
    assert len(sub) <= plan.waypoints() // k + len(plan.segments) + 1


def test_a_timed_plan_plays_on_its_own_clock(cell, plans):
    plan = plans[0][1]
    frames, step = timed_frames(cell, plan, max_frames=150)
    times = np.array([f.t for f in frames])
    assert len(frames) <= 150 and np.allclose(np.diff(times), step)  # evenly spaced in plan time
    assert times[-1] > plan.duration_s - step
    fast = animate(cell, plan, max_frames=20, speed=4.0)
    assert fast.duration_s == pytest.approx(fast.frames * timed_frames(cell, plan, 20)[1] / 4.0)


def test_html_is_self_contained(animation, cell, plans):
    assert animation.frames == len(timed_frames(cell, plans[0][1], 150)[0])
    html = animation.html
    assert html.lstrip().lower().startswith("<!doctype html")
    urls = set(re.findall(r"""(?:src|href)\s*=\s*["']((?:https?:)?//[^"']+)""", html))
    assert not urls, urls
    assert "__VISER_EMBED_DATA__" in html


def test_cable_colours_follow_the_thresholds():
    th = Thresholds(bending_max_deg=120.0, accumulation_max_deg=90.0)
    assert cable_colour(30, 0, th) == BLUE
    assert cable_colour(100, 0, th) == YELLOW
    assert cable_colour(125, 0, th) == RED and cable_colour(30, 95, th) == RED


def screenshot(html: str, tmp_path, name: str, shots: int = 1):
    """Render a page in headless Chromium: ``shots`` screenshots a second apart from 3 s on (the
    animation plays meanwhile), console errors and remote requests."""
    playwright = pytest.importorskip("playwright.sync_api")
    path = tmp_path / f"{name}.html"
    path.write_text(html)
    args = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", "--no-first-run"]  # fmt: skip
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=args)
        page = browser.new_page(viewport={"width": 960, "height": 640})
        errors, remote = [], []
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("request", lambda r: remote.append(r.url) if r.url.startswith(("http:", "https:", "ws:", "wss:")) else None)
        page.goto(path.as_uri())
        page.wait_for_selector("canvas", timeout=30000)
        page.wait_for_timeout(3000)
        frames = []
        for k in range(shots):
            shot = tmp_path / f"{name}{k}.png"
            page.screenshot(path=str(shot))
            frames.append(np.asarray(Image.open(shot).convert("RGB"), dtype=int))
            page.wait_for_timeout(1000)
        browser.close()
    return frames, errors, remote


def scene_content(pixels: np.ndarray) -> dict[str, int]:
    """Pixels of the cell's own colours in the 3-D view (away from viser's notice and timeline)."""
    R, G, B = (pixels[160:590, 320:, k] for k in range(3))
    return {
        "table": int(((R > 170) & (R - B > 30) & (R - B < 90) & (G > B) & (R > G)).sum()),
        "tool": int(((R > 200) & (G > 80) & (G < 160) & (B < 80)).sum()),
        "robot": int(((np.abs(R - G) < 12) & (np.abs(G - B) < 14) & (R > 120) & (R < 225)).sum()),
    }


def has_the_cell(content: dict[str, int]) -> bool:
    return content["table"] > 1000 and content["robot"] > 500 and content["tool"] > 50


@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (.ci/run installs it)")
def test_renders_in_headless_chromium(tmp_path, animation):
    # Three instants: how far a software-rendered playback has got by then depends on the load,
    # and at some instants an arm hides the tool.
    frames, errors, remote = screenshot(animation.html, tmp_path, "plan", shots=3)
    assert not errors, errors
    assert not remote, remote
    contents = [scene_content(pixels) for pixels in frames]
    assert any(has_the_cell(content) for content in contents), contents


@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (.ci/run installs it)")
def test_content_check_fails_on_an_empty_scene(tmp_path):
    import contextlib
    import io

    import viser

    from tetherplan.viz.animation import _free_port

    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=_free_port())
    serializer = server.get_scene_serializer()
    serializer.insert_sleep(0.1)
    html = serializer.as_html()
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()
    (pixels,), _, _ = screenshot(html, tmp_path, "empty")
    assert pixels.std() > 10  # viser's own notice and timeline: what the old "not blank" check accepted
    assert not has_the_cell(scene_content(pixels))


def test_plan_plots_have_both_plans(cell, plans, tmp_path):
    series = plot_plans(cell, plans, tmp_path)
    assert (tmp_path / "cable.png").is_file() and (tmp_path / "torque.png").is_file()
    assert set(series["cable.png"]) == {"theta proposed", "gamma proposed", "theta unconstrained", "gamma unconstrained"}
    assert set(series["torque.png"]) == {"right proposed", "left proposed", "right unconstrained", "left unconstrained"}
    x, y = series["torque.png"]["left proposed"]
    plan = plans[0][1]
    assert len(x) == sum(len(s.trajectory) for s in plan.segments) and max(y) > 0
    assert np.all(np.diff(x) >= 0) and abs(x[-1] - plan.duration_s) < 1e-9  # the trajectory's own clock, in seconds


def test_bench_plots(tmp_path):
    rows = [
        {"benchmark": b, "mode": m, "status": s, "planning_time_s": t, "mean_torque_left_nm": 1.0, "mean_torque_right_nm": 2.0}
        for b in ("1", "5,2")
        for m, s, t in (("proposed", "success", 0.5), ("unconstrained", "bending", 0.2))
    ]
    s1 = plot_table1(rows, tmp_path / "t1.png")
    s2 = plot_table2(rows, tmp_path / "t2.png")
    assert s1["success proposed"][1] == [100.0, 100.0] and s1["success unconstrained"][1] == [0.0, 0.0]
    assert s2["right proposed"][1] == [2.0, 2.0]
    assert (tmp_path / "t1.png").stat().st_size > 1000 and (tmp_path / "t2.png").stat().st_size > 1000


def test_cli_show(tmp_path, plans):
    import subprocess
    import sys

    from tetherplan.io.plan_file import write_plan

    a, b = tmp_path / "a.json", tmp_path / "b.json"
    write_plan(plans[0][1], a)
    write_plan(plans[1][1], b)
    result = subprocess.run(
        [sys.executable, "-m", "tetherplan.cli", "show", str(a), str(b), "--plots", str(tmp_path / "plots")], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "plots" / "cable.png").is_file()
    result = subprocess.run([sys.executable, "-m", "tetherplan.cli", "show", str(a)], capture_output=True, text=True)
    assert result.returncode == 2 and "nothing to do" in result.stderr
