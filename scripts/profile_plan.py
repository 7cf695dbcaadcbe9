"""Where a whole plan's time goes (issue 38's "profile first"): cProfile over one warm plan per benchmark and cell,
the cumulative time of each stage's entry point, as a Markdown table.

    python scripts/profile_plan.py --cells config/cells/dual_ur3.yaml,config/cells/baxter.yaml --goals 1,3,5+2 --seeds 1,2,3

Stages (cumulative seconds of the functions named, so a stage includes what it calls): key poses and IK
(``Planner.nodes_at``: the key-pose databases, cached on disk, and the node loads), the regrasp graph
(``RegraspGraph.search`` and the handover checks), motions (``plan_motion``, with the time spent in motions that
failed and were given up), trajectories (``SegmentTimer.time_segments``: TOPP-RA and re-verification) and writing the
plan file (``write_plan``).  Each plan is planned once first, so the caches are warm as in a long-lived process.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import statistics
import tempfile
import time
from pathlib import Path

import orjson

import tetherplan as tp
from tetherplan.io.plan_file import plan_to_json

STAGES = {
    "key poses, IK": [("regrasp/planner.py", "nodes_at"), ("regrasp/planner.py", "node_loads")],
    "regrasp graph": [("regrasp/graph.py", "search"), ("regrasp/planner.py", "_unreachable_handover"),
                      ("regrasp/planner.py", "_clashing_handover")],
    "motions": [("regrasp/sequence.py", "leg")],
    "trajectories": [("regrasp/planner.py", "_time_leg")],
    "plan file": [("io/plan_file.py", "write_plan")],
}  # fmt: skip


def stage_times(stats: pstats.Stats) -> dict[str, float]:
    """Cumulative seconds per stage (the outermost call of each function named)."""
    out = dict.fromkeys(STAGES, 0.0)
    for (path, _, name), (_, _, _, cumulative, _) in stats.stats.items():
        for stage, functions in STAGES.items():
            if any(path.endswith(f) and name == n for f, n in functions):
                out[stage] += cumulative
    return out


def profile(cell: tp.WorkCell, goals: list[int], seed: int, folder: Path) -> tuple[dict[str, float], float, int]:
    task = tp.task_for_goals(goals, cell.config.source)
    tp.plan_task(task, "proposed", seed=seed, cell=cell)  # warm
    profiler = cProfile.Profile()
    profiler.enable()
    plan = tp.plan_task(task, "proposed", seed=seed, cell=cell)
    tp.write_plan(plan, folder / "plan.json")
    profiler.disable()
    stats = pstats.Stats(profiler)
    total = sum(
        v[3] for k, v in stats.stats.items() if k[2] in ("plan_task", "write_plan") and k[0].endswith(("planner.py", "plan_file.py"))
    )
    return stage_times(stats), total, sum(plan.failures.values())


def write_times(cell: tp.WorkCell, repeats: int = 7) -> tuple[float, float]:
    """Median seconds to make a one-goal plan's file text: the standard library's json, and orjson (what
    ``write_plan`` uses)."""
    plan = tp.plan_task(tp.task_for_goals([1], cell.config.source), "proposed", seed=1, cell=cell)
    data = plan_to_json(plan)

    def timed(dump) -> float:
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            dump(data)
            times.append(time.perf_counter() - t0)
        return statistics.median(times)

    return timed(lambda d: json.dumps(d, ensure_ascii=False)), timed(orjson.dumps)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", default="config/cells/dual_ur3.yaml,config/cells/baxter.yaml")
    parser.add_argument("--goals", default="1,3,5+2", help="benchmarks, comma-separated; + joins goals of one task")
    parser.add_argument("--seeds", default="1,2,3")
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    print(f"| cell | benchmark | plan (s) | {' | '.join(STAGES)} | chains given up |")
    print("|---|---|---|" + "---|" * len(STAGES) + "---|")
    writes = []
    with tempfile.TemporaryDirectory() as tmp:
        for path in args.cells.split(","):
            cell = tp.WorkCell.from_file(path)
            for bench in args.goals.split(","):
                goals = [int(g) for g in bench.split("+")]
                runs = [profile(cell, goals, seed, Path(tmp)) for seed in seeds]
                total = statistics.median(r[1] for r in runs)
                shares = {s: statistics.median(r[0][s] / r[1] for r in runs) for s in STAGES}
                given_up = statistics.median(r[2] for r in runs)
                cells = " | ".join(f"{100 * shares[s]:.0f} %" for s in STAGES)
                print(f"| {Path(path).stem} | {bench} | {total:.2f} | {cells} | {given_up:g} |")
            stdlib, fast = write_times(cell)
            writes.append(
                f"{Path(path).stem}: a one-goal plan's file text in {1000 * stdlib:.0f} ms (json) and {1000 * fast:.1f} ms (orjson)"
            )

    print("\n" + "\n".join(writes))


if __name__ == "__main__":
    main()
