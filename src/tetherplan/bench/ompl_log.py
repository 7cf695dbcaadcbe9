"""OMPL benchmark logs (the format OMPL's Benchmark class writes) from bench results.

``ompl_benchmark_statistics results/ompl/*.log`` turns them into a Planner Arena database.
"""

from __future__ import annotations

import numpy as np

from ..model.plan import STATUSES
from .rows import BenchRow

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


def ompl_logs(rows: list[BenchRow], meta: dict) -> dict[str, str]:
    """One OMPL benchmark log per benchmark, in the format OMPL's Benchmark class writes."""
    out = {}
    for bench in dict.fromkeys(r["benchmark"] for r in rows):
        runs = [r for r in rows if r["benchmark"] == bench]
        entries = list(dict.fromkeys((r.get("planner", ""), r["mode"]) for r in runs))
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
            f"{len(entries)} planners",
        ]
        single = len({p for p, _ in entries}) == 1
        for planner, mode in entries:
            mode_runs = [r for r in runs if r["mode"] == mode and r.get("planner", "") == planner]
            name = f"tetherplan_{mode}" if single else f"tetherplan_{mode}_{planner}"
            lines += [name, "0 common properties", f"{len(_LOG_PROPS)} properties for each run"]
            lines += [f"{name} {kind}" for name, kind, _ in _LOG_PROPS]
            lines.append(f"{len(mode_runs)} runs")
            lines += ["".join(f"{_fmt(get(r))}; " for _, _, get in _LOG_PROPS) for r in mode_runs]
            lines.append(".")
        out[bench] = "\n".join(lines) + "\n"
    return out


def _fmt(value: float) -> str:
    value = float(value)
    return "nan" if not np.isfinite(value) else repr(value)
