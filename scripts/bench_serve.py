"""``tetherplan serve`` as a user feels it, in headless Chromium: the live readout's latency after a pose
change, and a plan's round trip against ``tetherplan plan`` for the same task.

It starts the server of ``tetherplan serve`` in this process (on a free port), opens the page, and

- types goal 1's x into its numeric field ``--changes`` times (values whose θ differ, so each
  readout is new), timing from the keystroke to the readout showing that pose's θ and grasps in
  the page, and on the server from the pose's arrival to its readout sent (target: median
  <= 100 ms);
- clicks Plan ``--plans`` times with seeds 0, 1, … (benchmark 3, the page's first task), timing
  from the click to the result's table in the page, on its own clock (target: median <= 1 s,
  issue 38), and on the server the longest stretch of each plan without a progress report before
  its result (target: <= 0.5 s), and runs ``tetherplan plan --goal 3 --seed S`` for the same seeds, alternating
  (target: the page's median <= 1.2x the command's).

    python scripts/bench_serve.py --changes 30 --plans 10 --report docs/serve.md --screenshot docs/img/serve.png
"""

from __future__ import annotations

import argparse
import copy
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from tetherplan.bench.report import update_marked
from tetherplan.cell.workcell import WorkCell
from tetherplan.io.task_file import task_for_goals
from tetherplan.regrasp.keyposes import pose_bending_deg

LATENCY_TARGET_S = 0.100
ROUND_TRIP_TARGET = 1.2
CLICK_TO_RESULT_S = 1.0
QUIET_S = 0.5
BROWSER_ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-background-networking"]
EXE = Path(sys.executable).with_name("tetherplan")
RENDERER_JS = """() => { const gl = document.createElement('canvas').getContext('webgl');
  const info = gl && gl.getExtension('WEBGL_debug_renderer_info');
  return info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : 'unknown renderer'; }"""


def field(page: object, label: str, index: int, k: int) -> object:
    """The k-th number box of the index-th vector field labelled ``label``."""
    first = page.locator("label", has_text=label).nth(index).get_attribute("for")
    return (
        page.locator(f"input[id='{first}']").locator("xpath=ancestor::div[contains(@class,'mantine-Flex-root')][1]").locator("input").nth(k)
    )


# In the page: type the value into the field as a user's keystroke does (React sees an input event), then
# watch the DOM for the pose's θ and for its grasp counts; milliseconds on the page's own clock.
MEASURE_JS = """async (box, [value, theta]) => {
  const shows = (m) => [...document.querySelectorAll('p')].some(p => p.innerText.startsWith(theta) && p.innerText.includes(m));
  const t0 = performance.now();
  Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, 'value').set.call(box, value);
  box.dispatchEvent(new Event('input', { bubbles: true }));
  const until = (m) => new Promise((resolve, reject) => {
    if (shows(m)) return resolve(performance.now() - t0);
    const seen = new MutationObserver(() => { if (shows(m)) { seen.disconnect(); resolve(performance.now() - t0); } });
    seen.observe(document.body, { subtree: true, childList: true, characterData: true });
    setTimeout(() => reject(new Error('no readout for ' + theta)), 20000);
  });
  return [await until('grasps'), await until('takes it here')];
}"""


def readout_latency(page: object, cell: WorkCell, changes: int) -> tuple[list[float], list[float]]:
    """Keystroke to the pose's θ on screen, and to its grasp counts on screen, per change."""
    goal = task_for_goals([3]).goals[0]
    xs = [0.20 + 0.01 * (k % 12) for k in range(changes)]
    box = field(page, "xyz (m)", 1, 0)
    theta_s, grasps_s, shown = [], [], None
    for x in xs:
        T = goal.copy()
        T[0, 3] = x
        text = f"θ {pose_bending_deg(cell, T):.1f}°"
        if text == shown:  # the same θ as showing: no change to see
            continue
        theta, grasps = box.evaluate(MEASURE_JS, [f"{x:.2f}", text])
        theta_s.append(theta / 1e3)
        grasps_s.append(grasps / 1e3)
        shown = text
    return theta_s, grasps_s


# A θ_t edit: every pose's readout text changes ("θ_t 121°") and nothing in the 3-D view does (the
# cables keep their colour): the page's own cost of a readout, without a redraw.
STILL_JS = """async (box, [value, marker]) => {
  const shows = () => [...document.querySelectorAll('p')].filter(p => p.innerText.includes(marker)).length >= 2;
  const t0 = performance.now();
  Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, 'value').set.call(box, value);
  box.dispatchEvent(new Event('input', { bubbles: true }));
  return await new Promise((resolve, reject) => {
    const seen = new MutationObserver(() => { if (shows()) { seen.disconnect(); resolve(performance.now() - t0); } });
    seen.observe(document.body, { subtree: true, childList: true, characterData: true });
    setTimeout(() => reject(new Error('no readout for ' + marker)), 20000);
  });
}"""


def still_latency(page: object, changes: int) -> list[float]:
    """Keystroke to both poses' θ_t shown anew, per edit of θ_t (115–119°, 121–125°: no cable changes colour)."""
    box = page.locator(f"input[id='{page.locator('label', has_text='θ_t (deg)').get_attribute('for')}']")
    values = [v for v in (115, 116, 117, 118, 119, 121, 122, 123, 124, 125)]
    times = [box.evaluate(STILL_JS, [str(values[k % len(values)]), f"θ_t {values[k % len(values)]}°"]) / 1e3 for k in range(changes)]
    box.fill("120")
    box.press("Enter")
    page.wait_for_timeout(500)
    return times


# In the page: click Plan and watch the DOM for the result table of this seed; seconds on the page's own clock.
# Playwright's own click() first waits for the button to hold still over animation frames, which the playing
# scene, software-rendered, spreads over a second or more: that wait is the robot's, not the user's.
PLAN_JS = """async (seed) => {
  const shown = () => document.body.innerText.includes(`proposed · ${seed}\n`);
  const button = [...document.querySelectorAll('button')].find(b => b.innerText.trim() === 'Plan');
  const t0 = performance.now();
  return await new Promise((resolve, reject) => {
    setTimeout(() => reject(new Error(`no result for seed ${seed} in 120 s`)), 120000);
    const seen = new MutationObserver(() => { if (shown()) { seen.disconnect(); resolve((performance.now() - t0) / 1000); } });
    seen.observe(document.body, { subtree: true, childList: true, characterData: true });
    button.click();
  });
}"""


def page_plan(page: object, seed: int) -> float:
    seed_box = page.locator("label", has_text="seed").first.get_attribute("for")
    page.get_by_role("tab", name="Task").click()
    page.locator(f"input[id='{seed_box}']").fill(str(seed))
    page.locator(f"input[id='{seed_box}']").press("Enter")
    page.wait_for_timeout(300)
    page.get_by_role("tab", name="Plan").click()
    return page.evaluate(PLAN_JS, seed)


def command_plan(seed: int, out: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([str(EXE), "plan", "--goal", "3", "--seed", str(seed), "--out", str(out)], check=True, capture_output=True)
    return time.perf_counter() - t0


def compute_alone(app: object, changes: int) -> list[float]:
    """The readout's own computation for the same poses, no browser running: ``PoseReader.read``."""
    draft = copy.deepcopy(app.initial)
    T = draft.world_T_tool("goal1")
    times = []
    for k in range(changes):
        draft.set_pose("goal1", (0.20 + 0.01 * (k % 12), *T[1:3, 3]), draft.pose("goal1")["rpy_deg"])
        t0 = time.perf_counter()
        app.reader.read(draft, "goal1")
        times.append(time.perf_counter() - t0)
    return times


def _latency(what: str, times: list[float]) -> str:
    median = statistics.median(times)
    verdict = "met" if median <= LATENCY_TARGET_S else "MISSED"
    return f"{what} median {median * 1e3:.0f} ms (range {min(times) * 1e3:.0f}–{max(times) * 1e3:.0f}; ≤ {LATENCY_TARGET_S * 1e3:.0f} ms {verdict})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--changes", type=int, default=30)
    parser.add_argument("--plans", type=int, default=10)
    parser.add_argument("--report", default=None, help="markdown file whose serve section is rewritten")
    parser.add_argument("--screenshot", default=None, help="a PNG of the page after the last plan (docs/img/serve.png)")
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    from tetherplan.serve.app import App

    cell = WorkCell.from_file(None)
    app = App(port=0)
    alone = compute_alone(app, args.changes)
    try:
        with sync_playwright() as p, tempfile.TemporaryDirectory() as tmp:
            browser = p.chromium.launch(executable_path=chromium, args=BROWSER_ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(app.url)
            page.wait_for_selector("text=grasps:", timeout=60000)
            renderer = page.evaluate(RENDERER_JS)
            (session,) = app.sessions.values()
            page_theta, page_grasps = readout_latency(page, cell, args.changes)
            n = len(page_theta)
            server_theta, server_grasps = list(session.theta_s)[-n:], list(session.readout_s)[-n:]
            page_still = still_latency(page, min(args.changes, 10))
            served, command = [], []
            for seed in range(args.plans):
                served.append(page_plan(page, seed))
                command.append(command_plan(seed, Path(tmp) / f"plan{seed}.json"))
            quiet = list(session.quiet_s)[-args.plans :]
            if args.screenshot:
                for close in page.locator(".mantine-Notification-closeButton").all():  # viser's software-WebGL notice
                    close.click()
                page.wait_for_timeout(4000)  # the plan plays a few seconds
                page.screenshot(path=args.screenshot)
            browser.close()
    finally:
        app.close()
    ps, pc = statistics.median(served), statistics.median(command)
    longest = max(quiet)  # (seconds, the stage the silence followed)
    lines = [
        f"the readout's computation alone, before any browser (θ, clearance and both arms' grasp counts, {len(alone)} poses): "
        + _latency("PoseReader.read", alone),
        f"live readout after a pose change ({n} changes of goal 1's x), the server from the pose's arrival to its readout sent: "
        + _latency("θ and clearance", server_theta)
        + "; "
        + _latency("with both arms' grasp counts", server_grasps),
        f"the same in the page, keystroke to readout on screen (this browser renders with {renderer}): "
        + _latency("θ", page_theta)
        + "; "
        + _latency("grasp counts", page_grasps)
        + "; a readout that moves nothing in the 3-D view (a θ_t edit): "
        + _latency("text on screen", page_still),
        f"plan round trip, benchmark 3, seeds 0–{args.plans - 1}: page median {ps:.2f} s (range {min(served):.2f}–{max(served):.2f}; "
        f"≤ {CLICK_TO_RESULT_S:g} s {'met' if ps <= CLICK_TO_RESULT_S else 'MISSED'}), `tetherplan plan` median {pc:.2f} s, "
        f"ratio {ps / pc:.2f}, target ≤ {ROUND_TRIP_TARGET:g}: {'met' if ps / pc <= ROUND_TRIP_TARGET else 'MISSED'}",
        f"the longest stretch of a plan without a progress report, the server from the click to the result shown: median "
        f"{statistics.median(q for q, _ in quiet):.2f} s, at most {longest[0]:.2f} s, after “{longest[1]}” "
        f"(≤ {QUIET_S:g} s {'met' if longest[0] <= QUIET_S else 'MISSED'})",
    ]
    print("\n".join(lines))
    if args.report:
        head = "Measured by `python scripts/bench_serve.py` (headless Chromium driving `tetherplan serve`):"
        update_marked(Path(args.report), "\n".join([head, "", *(f"- {line}" for line in lines), ""]), "serve")


if __name__ == "__main__":
    main()
