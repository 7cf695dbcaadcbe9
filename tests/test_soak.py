"""A short soak: 60 plans in this process (benchmarks and generated tasks, both modes, four planners
including BIT* and AORRTC) keep memory within the bound and descriptors, threads and OMPL plugin
objects flat after a warm-up, and every generated task ends in an allowed outcome.  Growth slower
than this catches is what ``scripts/soak.py`` (1 050 plans) measures."""

import subprocess
import sys

import pytest

from tetherplan.bench.soak import CHECKED, FAILURES_LISTED, REFUSALS, REFUSED, growth, schedule, soak


@pytest.mark.parametrize("generated", [1, 4, 7])  # 9, 12 and 15 tasks against 8 (mode, planner) pairs
def test_the_schedule_gives_every_task_each_pair_in_turn(cell, generated):
    tasks = 8 + generated
    jobs = schedule(cell, 8 * tasks, generated=generated)
    assert len({j.task.name for j in jobs}) == tasks
    for name in {j.task.name for j in jobs}:
        visits = [(j.mode, j.planner) for j in jobs if j.task.name == name]
        assert len(set(visits)) == len(visits) == 8  # every pair once in 8 visits


def test_sixty_plans_leak_nothing(cell):
    rows = soak(cell, 60, generated=4)
    g = growth(rows, warmup=20)
    assert g["rss_growth_pct"] <= 5.0 and g["rss_peak_growth_pct"] <= 10.0, g
    assert g["fds_growth"] <= 0 and g["threads_growth"] <= 0, g
    assert g["ompl_plugins_growth"] <= 0, g  # BIT*'s planner data once kept ~2 per plan
    allowed = {CHECKED, FAILURES_LISTED} | {f"{REFUSED}: {kind}" for kind in REFUSALS}
    assert {r["outcome"] for r in rows if "outcome" in r} <= allowed
    assert {r["planner"] for r in rows} >= {"BITstar", "AORRTC"}


def test_no_ompl_object_outlives_a_process_that_planned_with_bit_star_and_aorrtc():
    code = (
        "import tetherplan as tp\n"
        "cell = tp.WorkCell.from_file()\n"
        "for planner in ('BITstar', 'AORRTC'):\n"
        "    tp.plan_task(tp.task_for_goals([3]), cell=cell, planner=planner)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "leaked" not in done.stderr, done.stderr  # nanobind lists the instances still alive at exit
