"""``tetherplan bench``: the paper's Table 1 and Table 2 (and Figure 9's series) in simulation.

One run of a sweep (:mod:`.sweep` says which, :mod:`.cluster` where): it plans in its thread's
work cell, re-verifies the plan from its joints, and evaluates the wrist torques.  Results go to
``results.json`` (rows and Figure 9 series), ``results.csv`` and one OMPL benchmark log per
benchmark (``ompl/benchmark_<name>.log``) that ``ompl_benchmark_statistics`` turns into a
Planner Arena database.
"""

from __future__ import annotations

import csv
import io
import json
import os
import platform
import re
import resource
import socket
import threading
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING

from ..defaults import PLANNER
from ..errors import ConfigError
from ..files.disk import digest, write_atomic
from ..io.plan_file import plan_to_json
from ..model.plan import Plan
from ..options import items, unique
from .ompl_log import ompl_logs
from .rows import BenchRow
from .sweep import BENCHMARKS, PHYSICS_CHECKED, VARIANTS, Run

if TYPE_CHECKING:
    from ..cell.workcell import WorkCell

QUICK_SEEDS = 3
# results.csv's columns, in their order: the scalar fields of a BenchRow but the worker's address (its dicts are in
# results.json).
FIELDS = (
    "benchmark", "planner", "mode", "seed", "status", "planning_time_s", "max_theta_deg", "max_gamma_deg",
    "mean_torque_left_nm", "mean_torque_right_nm", "max_torque_left_nm", "max_torque_right_nm",
    "mean_cable_torque_left_nm", "mean_cable_torque_right_nm", "objective",
    "key_poses", "segments", "waypoints", "check_agrees", "collisions", "cable_collisions",
    "held_straight", "held_corner", "held_carried", "held_revalidated", "held_searched", "check_findings", "peak_rss_mb",
    "duration_s", "parameterize_s", "reverify_s", "timing_share", "samples", "repaired_segments", "stopping_segments",
    "replanned_segments", "phys_torque_left_nm", "phys_torque_right_nm", "phys_static_torque_left_nm",
    "phys_static_torque_right_nm", "phys_contact_s", "phys_upper_contact_s", "phys_tool_contact_s", "phys_wrapped",
    "phys_max_wrap_turns", "phys_wall_s", "phys_real_time_factor", "phys_max_tension_n", "phys_candidates", "phys_check_s",
    "phys_min_distance_m", "phys_closest_link", "phys_upper_min_distance_m", "phys_accident", "phys_rejected_for", "phys_stop_s",
    "phys_max_tension_ratio", "phys_housing_contact_s", "phys_max_twist_turns", "max_twist_deg", "task", "run_s", "retries", "error", "plan_digest", "key",
)  # fmt: skip

_thread = threading.local()  # the work cells of this thread, by cell file: the planner's state is not shared


def work_cell(cell_file: str | None, overrides: tuple = ()) -> WorkCell:
    """This thread's work cell of ``cell_file`` (None: the default cell) with the cell values ``overrides``
    set over its file's, built on first use.  A thread of its own because a work cell's planners are not
    shared between threads; a ``--set`` grid over the cell keeps the latest few (``service.cells.MAX_CELLS``)."""
    from ..service.cells import Cells

    return _thread.__dict__.setdefault("cells", Cells()).get(cell_file, overrides)


def prepare(runs: list[Run]) -> float:
    """Build (or load from the cache) the work cells and the grasp and key-pose databases the runs
    need, so that no run's planning time includes them; returns the seconds it took."""
    from ..regrasp.planner import Planner

    t0 = time.perf_counter()
    for run in runs:
        Planner(work_cell(run.cell_file, run.cell_overrides), run.task.build(run.overrides), VARIANTS[run.mode][0]).build_database()
    return time.perf_counter() - t0


def _head(run: Run) -> BenchRow:
    """The fields that say which run a row is, for a plan and an error alike."""
    return {
        "benchmark": run.label,
        "task": run.task.label,
        "overrides": dict(run.overrides),
        "key": run.key,
        "planner": run.planner,
        "mode": run.mode,
        "seed": run.seed,
    }


def error_row(run: Run, message: str) -> BenchRow:
    """The row of a run that raised instead of returning a plan: its error, no plan fields."""
    return {**_head(run), "status": "error", "error": message}


def run_one(run: Run) -> BenchRow:
    """Plan one run in this thread's work cell; verify it; measure torques."""
    from ..service import pipeline

    task = run.task.build(run.overrides)
    cell = work_cell(run.cell_file, run.cell_overrides)
    planner_mode, objective = VARIANTS[run.mode]
    planned = pipeline.plan(cell, task, planner_mode, run.seed, run.time_limit, run.planner, objective, run.mode == PHYSICS_CHECKED)
    plan, replayed = planned.plan, planned.replay
    row = {**_head(run), "objective": plan.objective, "status": plan.status, "planning_time_s": plan.planning_time_s}
    row["plan_digest"] = plan_digest(plan)
    row.update(max_theta_deg=plan.max_theta(), max_gamma_deg=plan.max_gamma(), max_twist_deg=plan.max_twist())
    row.update(key_poses=max(len(plan.key_poses) - 1, 0))
    row.update(segments=len(plan.segments), waypoints=plan.waypoints(), **held_searches(plan))
    row["failures"] = plan.failures
    row.update(trajectory_stats(plan))
    if plan.segments:
        v = pipeline.audit(cell, plan, task.constraints.region_widths)
        torque = pipeline.wrist_load(cell, plan)
        row.update(check_agrees=v.status == plan.status and v.passed, collisions=v.collisions, cable_collisions=v.cable_collisions)
        row["check_findings"] = len(v.findings)
        for arm in ("left", "right"):
            row[f"mean_torque_{arm}_nm"] = torque.mean_nm[arm]
            row[f"max_torque_{arm}_nm"] = torque.max_nm[arm]
            row[f"mean_cable_torque_{arm}_nm"] = torque.mean_cable_nm[arm]
        row["figure9"] = {arm: torque.per_segment[arm] for arm in ("left", "right")}
        if run.physics or replayed:
            row.update(physics_row(cell, plan, replayed))
        if plan.physics:
            row.update(phys_candidates=len(plan.physics["candidates"]), phys_check_s=plan.physics["check_wall_s"])
    else:
        row.update(check_agrees=True, collisions=0, cable_collisions=0, check_findings=0)
        row.update({f"{k}_torque_{a}_nm": float("nan") for k in ("mean", "max", "mean_cable") for a in ("left", "right")})
    row["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # this worker so far
    return row


def plan_digest(plan: Plan) -> str:
    """What the plan is, without the clock: equal digests, equal plans (``tetherplan plan`` writes the
    same file but for its times).  The task is left out, the run's key names it."""
    data = plan_to_json(plan)
    for key in ("planning_time_s", "timing", "task"):
        data.pop(key)
    if "physics" in data:  # the check's replays are clocked: left out like the planning time
        data["physics"] = {k: v for k, v in data["physics"].items() if k != "check_wall_s"}
    data["cell"] = data["cell"].get("digest")
    return digest(json.dumps(data, sort_keys=True))


def physics_row(cell: WorkCell, plan: Plan, metrics: dict | None = None) -> dict:
    """The MuJoCo replay of the plan (``bench --physics``; ``metrics``: one already made), flattened into
    bench-row fields."""
    from ..physics.check import verdict
    from ..service import pipeline

    m = metrics or pipeline.replay(cell, plan)[1]
    s, b = m["summary"], m["balancer"]
    row = {
        "phys_accident": s["accident"]["kind"] if s["accident"] else None,
        "phys_rejected_for": verdict(m)[1],  # what the physics check would say ("": nothing)
        "phys_stop_s": sum(b["stop_s"].values()),
        "phys_max_tension_ratio": b["max_tension_ratio"],
        "phys_housing_contact_s": b["housing_contact_s"],
        "phys_contact_s": s["contact_s"],
        "phys_upper_contact_s": s["upper_contact_s"],
        "phys_tool_contact_s": s["tool_contact_s"],
        "phys_wrapped": bool(s["wraps"]),
        "phys_max_wrap_turns": max(s["max_wrap_turns"].values(), default=0.0),
        "phys_max_twist_turns": s["max_twist_turns"],
        "phys_wall_s": m["wall_s"],
        "phys_real_time_factor": m["real_time_factor"],
        "phys_max_tension_n": s["tension_at_tool_n"]["max"],
        "phys_contact_links": s["contact_by_link"],
        "phys_upper_contact_links": s["upper_contact_by_link"],
        # The closest any link came (None: none within the probe's reach).
        "phys_min_distance_m": next(iter(s["min_distance_by_link_m"].values()), None),
        "phys_closest_link": next(iter(s["min_distance_by_link_m"]), None),
        "phys_upper_min_distance_m": next(iter(s["upper_min_distance_by_link_m"].values()), None),
    }
    for arm, w in m["wrists"].items():
        row[f"phys_torque_{arm}_nm"] = w["mean_torque_nm"]
        row[f"phys_static_torque_{arm}_nm"] = w["mean_static_torque_nm"]
    return row


def trajectory_stats(plan: Plan) -> dict:
    """Executed duration and what timing the plan cost: parameterization and re-verification, and
    their share of the plan's planning time (which includes them); segments that needed a closer
    fit than the first tried, and those that run the polyline itself with a stop at every corner."""
    if not plan.timed:
        return {"duration_s": float("nan"), "parameterize_s": float("nan"), "reverify_s": float("nan"), "timing_share": float("nan")}
    timing = plan.timing["parameterize_s"] + plan.timing["reverify_s"]
    stats = [s.trajectory.stats for s in plan.segments if "deviation_rad" in s.trajectory.stats]  # the moving ones
    return {
        "duration_s": plan.duration_s,
        "parameterize_s": plan.timing["parameterize_s"],
        "reverify_s": plan.timing["reverify_s"],
        "timing_share": timing / max(plan.planning_time_s, 1e-9),
        "samples": sum(len(s.trajectory) for s in plan.segments),
        "repaired_segments": sum(st["attempts"] > 1 for st in stats),
        "stopping_segments": sum(st["deviation_rad"] == 0 for st in stats),
        "replanned_segments": sum("joint_step_rad" in s.path.stats for s in plan.segments),
    }


# How a held-tool transfer was found, as a run row names it (``held_<kind>``).
HELD_KINDS = ("straight", "corner", "carried", "revalidated", "searched")


def held_searches(plan: Plan) -> dict[str, int]:
    """How the plan's held-tool transfers were found: straight, through one corner, carrying Γ,
    relaxed + re-validated, or searched with nothing to carry (the unconstrained planner)."""
    from ..motion.search import CARRIED, CORNER, REVALIDATED, SEARCH, STRAIGHT

    searches = [s.path.stats.get("search") for s in plan.segments if s.kind == "transfer"]
    kinds = dict(zip(HELD_KINDS, (STRAIGHT, CORNER, CARRIED, REVALIDATED, SEARCH), strict=True))
    return {f"held_{name}": searches.count(kind) for name, kind in kinds.items()}


def parse_planners(text: str | None) -> list[str]:
    """'RRTConnect,KPIECE1' -> the registry names, each checked (refused ones with their reason)."""
    from ..motion.planners import planner_spec

    names = items("--planners", text) if text is not None else [PLANNER]
    try:
        return unique("--planners", [planner_spec(name).name for name in names])
    except ConfigError as exc:
        raise ConfigError(exc if str(exc).startswith("--planners") else f"--planners: {exc}") from None


def parse_benchmarks(text: str | None) -> list[str]:
    if not text:
        return list(BENCHMARKS)
    names = unique("--benchmarks", _split_benchmarks(text))
    unknown = [b for b in names if b not in BENCHMARKS]
    if unknown:
        known = " ".join(b.replace(",", "+") for b in BENCHMARKS)
        raise ConfigError(f"--benchmarks: unknown benchmark {unknown[0].replace(',', '+')!r}; known: {known}")
    return names


def _split_benchmarks(text: str) -> list[str]:
    """'1 2 5+2' or '1,2,5+2' -> ['1', '2', '5,2'] (a pair is written with '+')."""
    return [b.replace("+", ",") for b in text.replace(",", " ").split()]


def write_results(rows: list[BenchRow], out_dir: Path, meta: dict) -> list[Path]:
    """results.json (rows and Figure 9 series), results.csv, one OMPL log per benchmark."""
    csv_text = io.StringIO(newline="")
    writer = csv.DictWriter(csv_text, fieldnames=FIELDS, extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    paths = [
        write_atomic(out_dir / "results.json", json.dumps({"meta": meta, "runs": rows}, indent=1, default=float)),
        write_atomic(out_dir / "results.csv", csv_text.getvalue()),
    ]
    planned = [r for r in rows if r["status"] != "error"]  # an error has no planning time for a planner database
    for bench, text in ompl_logs(planned, meta).items():
        name = re.sub(r"[^\w+.=-]", "_", bench.replace(",", "+"))  # a task's name or a --set value may hold anything
        paths.append(write_atomic(out_dir / "ompl" / f"benchmark_{name}.log", text))
    return paths


def bench_meta(seeds: int, time_limit: float, jobs: int) -> dict:
    """What the sweep ran on and with (written into results.json, the OMPL logs and the report)."""
    try:
        from importlib.metadata import version

        ompl_version = version("ompl")
    except ImportError:
        ompl_version = "unknown"
    return {
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M:%S UTC"),
        "host": socket.gethostname(),
        "cpu": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "ompl": ompl_version,
        "seeds": seeds,
        "time_limit_s": time_limit,
        "jobs": jobs,
        "started": time.time(),
    }
