"""A long-lived process under load: many plans in one interpreter, and what it holds after each.

``soak()`` plans a schedule of tasks (the benchmarks and generated ones) × modes × planners
through the Python API, one after another, and samples the process after every plan: resident
memory, open file descriptors, threads, live OMPL plugin objects and the plan's wall time.
``scripts/soak.py`` runs it at length and writes ``docs/performance.md``'s soak figures; a test
runs a short version.  The probes read ``/proc/self`` (Linux).
"""

from __future__ import annotations

import gc
import itertools
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..audit.verify import verify
from ..cell.workcell import WorkCell
from ..errors import ConfigError
from ..io.task_file import task_for_goals, task_from_dict
from ..model.plan import Plan
from ..model.task import Task
from ..motion.ompl_plugins import CableMotionValidator, CableValidityChecker
from ..regrasp.planner import plan_task
from .generate import generate_tasks
from .sweep import BENCHMARKS

PLANNERS = ("RRTConnect", "RRT", "BITstar", "AORRTC")
MODES = ("proposed", "unconstrained")
REFUSED = "refused"  # a task the planner refuses before searching (exit 2 at the CLI)
# The closed list of refusals (docs/config.md, "Poses no plan can use"), by a phrase of each line.
REFUSALS = {
    "bending at the pose": "the cable bends",
    "pay-out out of range": "the hanging cable would pay out",
    "outside the exit cone": "the cable would leave the balancer's eyelet",
    "above the eyelet": "above the balancer's eyelet",
    "tool collides": "the tool there collides with",
    "cable collides": "the cable there collides with",
    "cable too near a body that stays": "the cable there is within",
    "no grasp": "has no collision-free grasp there",
}
UNLISTED = "unlisted refusal"
# What a plan's outcome must be: written and passing the independent check (exit 0), not found
# with its failures listed (exit 1), or refused for a listed reason (exit 2).
CHECKED, FAILURES_LISTED = "written, check passes", "no plan, failures listed"
CHECK_FAILS, FAILURES_MISSING = "written, CHECK FAILS", "no plan, NO FAILURES LISTED"


@dataclass(frozen=True)
class Job:
    task: Task
    mode: str
    planner: str
    seed: int
    generated: bool


def schedule(
    cell: WorkCell, n: int, generated: int, seed: int = 0, planners: Sequence[str] = PLANNERS, modes: Sequence[str] = MODES
) -> list[Job]:
    """``n`` jobs cycling through the benchmarks and ``generated`` generated tasks, each with the
    next (mode, planner) pair; every task appears in every pair before any pair repeats for it."""
    tasks = [(task_for_goals([int(g) for g in b.split(",")]), False) for b in BENCHMARKS]
    tasks += [(task_from_dict(d, "<generated>"), True) for d in generate_tasks(cell, generated, seed)]
    pairs = list(itertools.product(modes, planners))
    jobs = []
    for k in range(n):
        task, is_generated = tasks[k % len(tasks)]
        mode, planner = pairs[(k % len(tasks) + k // len(tasks)) % len(pairs)]  # task i's visit m: pair i + m
        jobs.append(Job(task, mode, planner, seed + k // len(tasks), is_generated))
    return jobs


def _status_field(name: str) -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(name + ":"):
                return int(line.split()[1])
    raise RuntimeError(f"/proc/self/status has no {name}")


def probe() -> dict:
    """The process now: resident memory (MB), Python's allocated blocks, open descriptors, threads,
    live OMPL plugin objects.

    The plugins are counted after a collection: what a cycle holds but the collector would free is
    not a leak, so the count is of what survives one."""
    gc.collect()
    plugins = sum(isinstance(o, (CableValidityChecker, CableMotionValidator)) for o in gc.get_objects())
    return {
        "rss_mb": _status_field("VmRSS") / 1024.0,
        "python_blocks": sys.getallocatedblocks(),  # Python's own objects: flat while RSS grows = native memory
        "fds": len(os.listdir("/proc/self/fd")),
        "threads": _status_field("Threads"),
        "ompl_plugins": plugins,
    }


def refusal(message: str) -> str:
    return next((kind for kind, phrase in REFUSALS.items() if phrase in message), UNLISTED)


def outcome(cell: WorkCell, plan: Plan) -> str:
    if plan.status == "no_solution":
        return FAILURES_LISTED if plan.failures else FAILURES_MISSING
    return CHECKED if verify(cell, plan).passed else CHECK_FAILS


def run_job(cell: WorkCell, job: Job, check: bool) -> dict:
    """Plan one job; with ``check``, what the plan's outcome is (the independent check's verdict,
    listed failures, or the refusal's kind), its time not counted in the plan's."""
    t0 = time.perf_counter()
    try:
        plan = plan_task(job.task, mode=job.mode, seed=job.seed, cell=cell, planner=job.planner)
    except ConfigError as exc:
        row = {"status": REFUSED, "time_s": time.perf_counter() - t0}
        return {**row, "outcome": f"{REFUSED}: {refusal(str(exc))}"} if check else row
    row = {"status": plan.status, "time_s": time.perf_counter() - t0}
    return {**row, "outcome": outcome(cell, plan)} if check else row


def soak(
    cell: WorkCell,
    n: int,
    generated: int = 200,
    seed: int = 0,
    planners: Sequence[str] = PLANNERS,
    modes: Sequence[str] = MODES,
    progress: Callable[[dict], None] | None = None,
) -> list[dict]:
    """Plan ``n`` jobs of ``schedule()`` in this process; a row per plan with the probe after it.

    A generated task's first plan is checked (``outcome``): the fuzz of the generator at scale."""
    rows, checked = [], set()
    for k, job in enumerate(schedule(cell, n, generated, seed, planners, modes)):
        first = job.generated and id(job.task) not in checked
        checked.add(id(job.task))
        row = {"k": k, "task": job.task.name, "mode": job.mode, "planner": job.planner, "generated": job.generated}
        row.update(run_job(cell, job, check=first))
        row.update(probe())
        rows.append(row)
        if progress is not None:
            progress(row)
    return rows


WINDOW = 50  # plans whose median RSS stands for the process after the warm-up, and at the end


def growth(rows: list[dict], warmup: int) -> dict:
    """What grew after the first ``warmup`` plans.

    RSS: the median over the first WINDOW plans after the warm-up against the median over the last
    WINDOW (each at most a quarter of the plans after the warm-up) — one plan's sample swings by a
    few MB with what that plan allocated and gave back — and the peak against the first median;
    descriptors, threads and plugin objects: the most after the warm-up minus the count at its end.
    """
    if not 0 < warmup < len(rows):
        raise ConfigError(f"warmup: {warmup} must be between 1 and the {len(rows) - 1} plans after the first")
    base, after = rows[warmup - 1], rows[warmup:]
    rss = np.array([r["rss_mb"] for r in after])
    window = max(1, min(WINDOW, len(after) // 4))
    first, last = float(np.median(rss[:window])), float(np.median(rss[-window:]))
    out = {
        "plans_after_warmup": len(after),
        "rss_window": window,
        "rss_first_mb": first,
        "rss_last_mb": last,
        "rss_peak_mb": float(rss.max()),
        "rss_growth_pct": 100.0 * (last / first - 1.0),
        "rss_peak_growth_pct": 100.0 * (rss.max() / first - 1.0),
    }
    for key in ("fds", "threads", "ompl_plugins"):
        out[f"{key}_growth"] = max(r[key] for r in after) - base[key]
    return out
