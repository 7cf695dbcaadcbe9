"""``tetherplan bench``: the paper's Table 1 and Table 2 (and Figure 9's series) in simulation.

Every benchmark x seed x mode runs in a worker process (one work cell per process); each run
plans, re-verifies the plan from its joints, and evaluates the wrist torques.  Results go to
``results.json`` (rows and Figure 9 series), ``results.csv`` and one OMPL benchmark log per
benchmark (``ompl/benchmark_<name>.log``) that ``ompl_benchmark_statistics`` turns into a
Planner Arena database.
"""

from __future__ import annotations

import csv
import json
import multiprocessing as mp
import platform
import socket
import time
from collections import Counter
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
from tqdm import tqdm

from .errors import ConfigError
from .plan import STATUSES, SYMBOLS

BENCHMARKS = ("1", "2", "3", "4", "5", "5,2", "1,3", "4,3")
MODES = ("proposed", "unconstrained")
QUICK_SEEDS = 3
FIELDS = (
    "benchmark", "mode", "seed", "status", "planning_time_s", "max_theta_deg", "max_gamma_deg",
    "mean_torque_left_nm", "mean_torque_right_nm", "max_torque_left_nm", "max_torque_right_nm",
    "key_poses", "segments", "waypoints", "check_agrees", "collisions", "cable_collisions",
)  # fmt: skip

_cell = None


def _init_worker() -> None:
    global _cell
    from .workcell import WorkCell

    _cell = WorkCell.from_file()


def run_one(job: tuple) -> dict:
    """Plan one benchmark run in this process's work cell; verify it; measure torques."""
    from .evaluation import verify
    from .planner import plan_task
    from .tasks import task_for_goals
    from .torque import wrist_torques

    benchmark, mode, seed, time_limit = job
    task = task_for_goals([int(g) for g in benchmark.split(",")])
    plan = plan_task(task, mode, seed, time_limit, _cell)
    row = {"benchmark": benchmark, "mode": mode, "seed": seed, "status": plan.status, "planning_time_s": plan.planning_time_s}
    row.update(max_theta_deg=plan.max_theta(), max_gamma_deg=plan.max_gamma(), key_poses=max(len(plan.key_poses) - 1, 0))
    row.update(segments=len(plan.segments), waypoints=plan.waypoints())
    if plan.segments:
        v = verify(_cell, plan, (task.constraints.w_theta_deg, task.constraints.w_phi_deg))
        torque = wrist_torques(_cell, plan)
        row.update(check_agrees=v.status == plan.status, collisions=v.collisions, cable_collisions=v.cable_collisions)
        for arm in ("left", "right"):
            row[f"mean_torque_{arm}_nm"] = torque.mean_nm[arm]
            row[f"max_torque_{arm}_nm"] = torque.max_nm[arm]
        row["figure9"] = {arm: torque.per_segment[arm] for arm in ("left", "right")}
    else:
        row.update(check_agrees=True, collisions=0, cable_collisions=0)
        row.update({f"{k}_torque_{a}_nm": float("nan") for k in ("mean", "max") for a in ("left", "right")})
    return row


def parse_benchmarks(text: str | None) -> list[str]:
    if not text:
        return list(BENCHMARKS)
    names = _split_benchmarks(text)
    unknown = [b for b in names if b not in BENCHMARKS]
    if unknown:
        known = " ".join(b.replace(",", "+") for b in BENCHMARKS)
        raise ConfigError(f"--benchmarks: unknown benchmark {unknown[0].replace(',', '+')!r}; known: {known}")
    return names


def _split_benchmarks(text: str) -> list[str]:
    """'1 2 5+2' or '1,2,5+2' -> ['1', '2', '5,2'] (a pair is written with '+')."""
    return [b.replace("+", ",") for b in text.replace(",", " ").split()]


def build_databases(benchmarks, modes=MODES) -> float:
    """Grasp and node databases for every key pose, built before any run is timed."""
    from .planner import Planner
    from .tasks import task_for_goals
    from .workcell import WorkCell

    t0 = time.perf_counter()
    cell = WorkCell.from_file()
    for bench in benchmarks:
        for mode in modes:
            Planner(cell, task_for_goals([int(g) for g in bench.split(",")]), mode).build_database()
    return time.perf_counter() - t0


def run_bench(benchmarks, seeds: int, modes=MODES, jobs: int | None = None, time_limit: float = 60.0, progress: bool = True) -> list[dict]:
    if seeds < 1:
        raise ConfigError(f"--seeds: {seeds} is out of range (must be >= 1)")
    jobs = jobs or mp.cpu_count()
    if jobs < 1:
        raise ConfigError(f"--jobs: {jobs} is out of range (must be >= 1)")
    work = [(b, m, s, time_limit) for b in benchmarks for m in modes for s in range(seeds)]
    ctx = mp.get_context("spawn")
    with ctx.Pool(jobs, initializer=_init_worker) as pool:
        rows = list(tqdm(pool.imap_unordered(run_one, work), total=len(work), desc="bench", disable=not progress))
    order = {b: i for i, b in enumerate(benchmarks)}
    return sorted(rows, key=lambda r: (order[r["benchmark"]], MODES.index(r["mode"]), r["seed"]))


def _groups(rows):
    out = {}
    for r in rows:
        out.setdefault((r["benchmark"], r["mode"]), []).append(r)
    return out


def table1(rows) -> str:
    head = f"{'benchmark':<10}{'mode':<15}{'':>4}{'success':>9}{'median s':>10}{'p90 s':>8}   {'×':>5}{'*':>5}{'×/*':>5}{'⊗':>5}"
    lines = [head, "-" * len(head)]
    for (bench, mode), rs in _groups(rows).items():
        counts = Counter(r["status"] for r in rs)
        majority = max(STATUSES, key=lambda s: (counts[s], -STATUSES.index(s)))
        times = np.array([r["planning_time_s"] for r in rs if r["status"] != "no_solution"] or [np.nan])
        rate = lambda s: f"{counts[s] / len(rs):>5.0%}"  # noqa: E731
        lines.append(
            f"{bench.replace(',', '+'):<10}{mode:<15}{SYMBOLS[majority]:>4}{counts['success'] / len(rs):>9.0%}"
            f"{np.median(times):>10.2f}{np.percentile(times, 90):>8.2f}   "
            f"{rate('bending')}{rate('entanglement')}{rate('bending+entanglement')}{rate('no_solution')}"
        )
    return "\n".join(lines)


def table2(rows) -> str:
    head = f"{'benchmark':<10}{'mode':<15}{'mean τ right':>13}{'mean τ left':>12}{'max τ right':>12}{'max τ left':>11}  [N·m]"
    lines = [head, "-" * len(head)]
    for (bench, mode), rs in _groups(rows).items():
        ok = [r for r in rs if r["status"] != "no_solution"]
        if not ok:
            continue
        m = lambda k: float(np.mean([r[k] for r in ok]))  # noqa: E731
        lines.append(
            f"{bench.replace(',', '+'):<10}{mode:<15}{m('mean_torque_right_nm'):>13.2f}{m('mean_torque_left_nm'):>12.2f}"
            f"{m('max_torque_right_nm'):>12.2f}{m('max_torque_left_nm'):>11.2f}"
        )
    return "\n".join(lines)


def ratio_summary(rows) -> str:
    lines = []
    groups = _groups(rows)
    for bench in dict.fromkeys(r["benchmark"] for r in rows):
        p = [r["planning_time_s"] for r in groups.get((bench, "proposed"), []) if r["status"] != "no_solution"]
        u = [r["planning_time_s"] for r in groups.get((bench, "unconstrained"), []) if r["status"] != "no_solution"]
        if p and u:
            lines.append(f"{bench.replace(',', '+'):<10}proposed/unconstrained median time {np.median(p) / np.median(u):.2f}")
    return "\n".join(lines)


def write_results(rows, out_dir: Path, meta: dict) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / "results.json", out_dir / "results.csv"]
    paths[0].write_text(json.dumps({"meta": meta, "runs": rows}, indent=1, default=float))
    with paths[1].open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=FIELDS, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    for bench, text in ompl_logs(rows, meta).items():
        path = out_dir / "ompl" / f"benchmark_{bench.replace(',', '+')}.log"
        path.parent.mkdir(exist_ok=True)
        path.write_text(text)
        paths.append(path)
    return paths


_LOG_PROPS = (
    ("time", "REAL", lambda r: r["planning_time_s"]),
    ("solved", "BOOLEAN", lambda r: int(r["status"] != "no_solution")),
    ("status", "ENUM", lambda r: STATUSES.index(r["status"])),
    ("success", "BOOLEAN", lambda r: int(r["status"] == "success")),
    ("max_theta_deg", "REAL", lambda r: r["max_theta_deg"]),
    ("max_gamma_deg", "REAL", lambda r: r["max_gamma_deg"]),
    ("mean_torque_left_nm", "REAL", lambda r: r["mean_torque_left_nm"]),
    ("mean_torque_right_nm", "REAL", lambda r: r["mean_torque_right_nm"]),
    ("max_torque_left_nm", "REAL", lambda r: r["max_torque_left_nm"]),
    ("max_torque_right_nm", "REAL", lambda r: r["max_torque_right_nm"]),
    ("key_poses", "INTEGER", lambda r: r["key_poses"]),
    ("segments", "INTEGER", lambda r: r["segments"]),
)


def ompl_logs(rows, meta: dict) -> dict[str, str]:
    """One OMPL benchmark log per benchmark, in the format OMPL's Benchmark class writes."""
    out = {}
    for bench in dict.fromkeys(r["benchmark"] for r in rows):
        runs = [r for r in rows if r["benchmark"] == bench]
        modes = list(dict.fromkeys(r["mode"] for r in runs))
        lines = [
            f"OMPL version {meta['ompl']}",
            f"Experiment tetherplan_benchmark_{bench.replace(',', '+')}",
            "0 experiment properties",
            f"Running on {meta['host']}",
            f"Starting at {meta['date']}",
            "<<<|",
            f"tetherplan regrasp planning, goals {bench}, {meta['seeds']} seeds",
            "|>>>",
            "<<<|",
            meta["cpu"],
            "|>>>",
            "0 is the random seed",
            f"{meta['time_limit_s']} seconds per run",
            "0 MB per run",
            f"{meta['seeds']} runs per planner",
            f"{sum(r['planning_time_s'] for r in runs):.3f} seconds spent to collect the data",
            "1 enum type",
            "status|" + "|".join(STATUSES),
            f"{len(modes)} planners",
        ]
        for mode in modes:
            mode_runs = [r for r in runs if r["mode"] == mode]
            lines += [f"tetherplan_{mode}", "0 common properties", f"{len(_LOG_PROPS)} properties for each run"]
            lines += [f"{name} {kind}" for name, kind, _ in _LOG_PROPS]
            lines.append(f"{len(mode_runs)} runs")
            lines += ["".join(f"{_fmt(get(r))}; " for _, _, get in _LOG_PROPS) for r in mode_runs]
            lines.append(".")
        out[bench] = "\n".join(lines) + "\n"
    return out


def _fmt(value) -> str:
    value = float(value)
    return "nan" if not np.isfinite(value) else repr(value)


def bench_meta(seeds: int, time_limit: float, jobs: int) -> dict:
    try:
        from importlib.metadata import version

        ompl_version = version("ompl")
    except ImportError:
        ompl_version = "unknown"
    return {
        "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC"),
        "host": socket.gethostname(),
        "cpu": f"{platform.processor() or platform.machine()}, {mp.cpu_count()} cores",
        "ompl": ompl_version,
        "seeds": seeds,
        "time_limit_s": time_limit,
        "jobs": jobs,
        "started": time.time(),
    }
