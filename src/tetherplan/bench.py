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

    benchmark, mode, seed, time_limit, joint_speed = job
    task = task_for_goals([int(g) for g in benchmark.split(",")])
    plan = plan_task(task, mode, seed, time_limit, _cell)
    row = {"benchmark": benchmark, "mode": mode, "seed": seed, "status": plan.status, "planning_time_s": plan.planning_time_s}
    row.update(max_theta_deg=plan.max_theta(), max_gamma_deg=plan.max_gamma(), key_poses=max(len(plan.key_poses) - 1, 0))
    row.update(segments=len(plan.segments), waypoints=plan.waypoints())
    if plan.segments:
        v = verify(_cell, plan, (task.constraints.w_theta_deg, task.constraints.w_phi_deg))
        torque = wrist_torques(_cell, plan, joint_speed)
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


def run_bench(benchmarks, seeds: int, modes=MODES, jobs: int | None = None, time_limit: float = 60.0, progress: bool = True, joint_speed: float = 0.5) -> list[dict]:
    if seeds < 1:
        raise ConfigError(f"--seeds: {seeds} is out of range (must be >= 1)")
    jobs = jobs or mp.cpu_count()
    if jobs < 1:
        raise ConfigError(f"--jobs: {jobs} is out of range (must be >= 1)")
    work = [(b, m, s, time_limit, joint_speed) for b in benchmarks for m in modes for s in range(seeds)]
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
    for (bench, mode), s in _stats(rows).items():
        r = s["rates"]
        lines.append(
            f"{bench.replace(',', '+'):<10}{mode:<15}{s['symbol']:>4}{s['success']:>9.0%}{s['median']:>10.2f}{s['p90']:>8.2f}   "
            f"{r['bending']:>5.0%}{r['entanglement']:>5.0%}{r['bending+entanglement']:>5.0%}{r['no_solution']:>5.0%}"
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


# The paper's figures (Sanchez, Wan, Harada 2020): Table 1 symbol and planning time in s,
# Table 2 mean cable torque [right, left] in N m from the real robot.
PAPER_TABLE1 = {
    "1": (("○", 82.65), ("×", 57.68)),
    "2": (("○", 87.57), ("×/*", 63.66)),
    "3": (("○", 80.19), ("*", 59.38)),
    "4": (("○", 85.40), ("○", 64.24)),
    "5": (("○", 80.80), ("×/*", 69.24)),
    "5,2": (("⊗", None), ("×/*", 67.63)),
    "1,3": (("○", 196.66), ("×", 76.91)),
    "4,3": (("○", 180.11), ("×/*", 84.52)),
}
PAPER_TABLE2 = {
    "1,3": ((0.25, 0.87), (0.84, 1.25)),
    "2": ((0.63, 0.75), (1.27, 1.57)),
    "3": ((0.69, 1.01), (1.66, 1.03)),
    "4,3": ((0.95, 0.68), (2.28, 2.43)),
    "5": ((0.83, 1.09), (1.41, 1.56)),
}


def _stats(rows):
    out = {}
    for (bench, mode), rs in _groups(rows).items():
        counts = Counter(r["status"] for r in rs)
        solved = [r for r in rs if r["status"] != "no_solution"]
        times = [r["planning_time_s"] for r in solved] or [float("nan")]
        majority = max(STATUSES, key=lambda s: (counts[s], -STATUSES.index(s)))
        out[(bench, mode)] = {
            "symbol": SYMBOLS[majority],
            "success": counts["success"] / len(rs),
            "median": float(np.median(times)),
            "p90": float(np.percentile(times, 90)),
            "rates": {s: counts[s] / len(rs) for s in STATUSES},
            "torque": {a: float(np.mean([r[f"mean_torque_{a}_nm"] for r in solved])) if solved else float("nan") for a in ("right", "left")},
            "n": len(rs),
        }
    return out


def markdown_report(rows, meta: dict, command: str) -> str:
    st = _stats(rows)
    benches = list(dict.fromkeys(r["benchmark"] for r in rows))
    name = lambda b: b.replace(",", "+")  # noqa: E731
    lines = [
        f"Generated by `{command}` on {meta['date']} ({meta['cpu']}; {meta['jobs'] or 'all'} worker processes; "
        f"OMPL {meta['ompl']}). Grasp and key-pose databases were built first in {meta.get('database_build_s', 0):.1f} s, "
        "not counted in planning times.",
        "",
        "### Table 1: success and planning time",
        "",
        "Symbol of the majority outcome over the seeds, success rate, median and 90th-percentile planning time; "
        "the paper's symbol and time (one run each, 2020 hardware) beside.",
        "",
        "| benchmark | proposed | success | median s | p90 s | paper | unconstrained | success | median s | p90 s | paper | time ratio |",
        "| --- | :---: | ---: | ---: | ---: | --- | :---: | ---: | ---: | ---: | --- | ---: |",
    ]
    for b in benches:
        p, u = st.get((b, "proposed")), st.get((b, "unconstrained"))
        pp, pu = PAPER_TABLE1.get(b, (("", None), ("", None)))
        cell = lambda s: "—" if s is None else f"{s['symbol']} | {s['success']:.0%} | {s['median']:.2f} | {s['p90']:.2f}"  # noqa: E731
        paper = lambda x: f"{x[0]} {{{x[1]:.2f}}}" if x[1] is not None else x[0]  # noqa: E731
        ratio = f"{p['median'] / u['median']:.2f}" if p and u else "—"
        lines.append(f"| {name(b)} | {cell(p)} | {paper(pp)} | {cell(u)} | {paper(pu)} | {ratio} |")
    lines += ["", "Failure kinds (share of runs): × bending, * entanglement, ×/* both, ⊗ no solution in time.", ""]
    lines += ["| benchmark | mode | × | * | ×/* | ⊗ |", "| --- | --- | ---: | ---: | ---: | ---: |"]
    for b in benches:
        for mode in MODES:
            s = st.get((b, mode))
            if s:
                r = s["rates"]
                lines.append(f"| {name(b)} | {mode} | {r['bending']:.0%} | {r['entanglement']:.0%} | {r['bending+entanglement']:.0%} | {r['no_solution']:.0%} |")
    lines += [
        "",
        "### Table 2: mean cable torque at the wrists [right, left] in N·m",
        "",
        "Simulated: τ = r × F·β̂ at the holding arm's flange, F = 10 N, time-weighted over the time the arm holds the tool. "
        "The paper's values are force/torque-sensor measurements on the real robot.",
        "",
        "| benchmark | proposed | unconstrained | paper proposed | paper unconstrained |",
        "| --- | --- | --- | --- | --- |",
    ]
    for b in benches:
        p, u = st.get((b, "proposed")), st.get((b, "unconstrained"))
        fmt = lambda s: "—" if s is None else f"[{s['torque']['right']:.2f}, {s['torque']['left']:.2f}]"  # noqa: E731
        paper = PAPER_TABLE2.get(b)
        pp = f"[{paper[0][0]:.2f}, {paper[0][1]:.2f}]" if paper else "—"
        pu = f"[{paper[1][0]:.2f}, {paper[1][1]:.2f}]" if paper else "—"
        lines.append(f"| {name(b)} | {fmt(p)} | {fmt(u)} | {pp} | {pu} |")
    lines += ["", "### Targets", ""] + [f"- {line}" for line in target_checks(st, benches)]
    return "\n".join(lines) + "\n"


def target_checks(st, benches) -> list[str]:
    mark = lambda ok: "met" if ok else "**missed**"  # noqa: E731
    out = []
    succ = [st[(b, "proposed")]["success"] for b in benches if (b, "proposed") in st]
    out.append(f"proposed success ≥ 95 % on every benchmark: {mark(min(succ) >= 0.95)} (lowest {min(succ):.0%})")
    for two in (False, True):
        group = [b for b in benches if ("," in b) == two and (b, "proposed") in st]
        if group:
            worst = max(st[(b, "proposed")]["median"] for b in group)
            limit = 2.0 if two else 1.0
            out.append(f"median proposed time ≤ {limit:g} s per {'two' if two else 'single'}-goal benchmark: {mark(worst <= limit)} (worst {worst:.2f} s)")
    ratios = [st[(b, "proposed")]["median"] / st[(b, "unconstrained")]["median"] for b in benches if (b, "proposed") in st and (b, "unconstrained") in st]
    if ratios:
        out.append(f"proposed/unconstrained median time ≤ 1.5: {mark(max(ratios) <= 1.5)} (worst {max(ratios):.2f})")
        viol = [1 - st[(b, "unconstrained")]["success"] for b in benches if (b, "unconstrained") in st]
        out.append(f"unconstrained violation rate: {min(viol):.0%} to {max(viol):.0%} of runs per benchmark")
        for arm in ("right", "left"):
            below = [st[(b, "proposed")]["torque"][arm] < st[(b, "unconstrained")]["torque"][arm] for b in benches if (b, "unconstrained") in st]
            out.append(f"proposed mean {arm} torque below unconstrained: {mark(all(below))} ({sum(below)} of {len(below)} benchmarks)")
    return out


def update_marked(path: Path, text: str, tag: str) -> None:
    """Replace the text between ``<!-- tag:begin -->`` and ``<!-- tag:end -->`` (appended if absent)."""
    begin, end = f"<!-- {tag}:begin -->", f"<!-- {tag}:end -->"
    block = f"{begin}\n{text}{end}"
    old = path.read_text() if path.exists() else ""
    if begin in old and end in old:
        new = old[: old.index(begin)] + block + old[old.index(end) + len(end) :]
    else:
        new = old + ("\n" if old and not old.endswith("\n") else "") + block + "\n"
    path.write_text(new)
