"""Executed duration of benchmark plans: the time-parameterized trajectory against the constant
0.5 rad/s timing the project used before it had trajectories, on the same paths.

Two baselines, both along each plan's own geometric path:
- ``0.5 rad/s, no accel``: every waypoint step lasts max|dq| / 0.5 s (the old wrist-torque and
  plot clock; it jumps to speed instantly, so no robot can run it);
- ``0.5 rad/s capped``: the same TOPP-RA parameterization and corner rounding as the plan, with
  every joint's velocity limit lowered to 0.5 rad/s and the same acceleration limits.
Gripper actions take the scene's durations in all three.

    python scripts/bench_trajectory.py --benchmark 3 --seeds 20 --report docs/results.md

prints one row per seed, the medians, and whether the trajectory is at least 30 % shorter;
``--report`` rewrites the file's ``duration`` section with the same table; ``--speed-scale 1``
runs both at the UR3's full datasheet limits instead of the scene's.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

from tetherplan.audit.wrist_torque import constant_speed
from tetherplan.bench.report import update_marked
from tetherplan.cell.workcell import WorkCell
from tetherplan.io.task_file import task_for_goals
from tetherplan.regrasp.planner import plan_task
from tetherplan.trajectory.parameterize import time_polyline

BASELINE_SPEED = 0.5  # rad/s


def capped_duration(cell: WorkCell, plan, speed: float) -> float:
    limits = cell.config.motion
    capped = dataclasses.replace(limits, velocity=np.minimum(limits.velocity, speed))
    total = 0.0
    for seg in plan.segments:
        stats = seg.trajectory.stats
        if "deviation_rad" not in stats:  # a gripper action
            total += seg.trajectory.duration
            continue
        deviation = np.asarray(stats.get("corner_deviations_rad", stats["deviation_rad"]))  # the plan's own corners
        timed = time_polyline(seg.q[:, cell.robot.arms[seg.arm].q_slice], capped, deviation)
        total += float(timed[0][-1])
    return total


def constant_speed_duration(cell: WorkCell, plan, speed: float) -> float:
    _, times, _ = constant_speed(plan, speed)
    gripper = sum(s.kind in ("grasp", "release") for s in plan.segments)
    limits = cell.config.motion
    # The old clock gave each gripper action 0.5 s; use the scene's durations as the plan does.
    moving = float(times[-1][-1]) - 0.5 * gripper
    return moving + sum(limits.close_s if s.kind == "grasp" else limits.open_s for s in plan.segments if s.kind in ("grasp", "release"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--benchmark", default="3", help="goal numbers, e.g. 3 or 5,2")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--report", default=None, help="markdown file whose duration section is rewritten")
    parser.add_argument("--speed-scale", type=float, default=None, help="the scene's speed scale replaced (0, 1]: both plans and baselines")
    args = parser.parse_args()
    cell = WorkCell.from_file()
    if args.speed_scale is not None:
        if not 0.0 < args.speed_scale <= 1.0:
            sys.exit(f"bench_trajectory: error: --speed-scale {args.speed_scale:g} is outside (0, 1]")
        m = cell.config.motion
        k = args.speed_scale / m.speed_scale
        motion = dataclasses.replace(m, velocity=m.velocity * k, acceleration=m.acceleration * k, speed_scale=args.speed_scale)
        cell.config = dataclasses.replace(cell.config, motion=motion)
    task = task_for_goals([int(g) for g in args.benchmark.split(",")])
    print(f"benchmark {args.benchmark}: executed duration [s] (proposed mode, speed scale {cell.config.motion.speed_scale:g})")
    table = [
        "| seed | trajectory | 0.5 rad/s, no acceleration limit | 0.5 rad/s capped, same limits | shorter than no-accel | shorter than capped |",
        "| ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    rows = []
    for seed in range(args.seeds):
        plan = plan_task(task, "proposed", seed, cell=cell)
        if not plan.timed:
            print(f"| {seed} | no plan |")
            continue
        ours, old, capped = (
            plan.duration_s,
            constant_speed_duration(cell, plan, BASELINE_SPEED),
            capped_duration(cell, plan, BASELINE_SPEED),
        )
        rows.append((ours, old, capped))
        table.append(f"| {seed} | {ours:.2f} | {old:.2f} | {capped:.2f} | {1 - ours / old:.1%} | {1 - ours / capped:.1%} |")
        print(table[-1])
    ours, old, capped = np.median(np.array(rows), axis=0)
    table.append(f"| median | {ours:.2f} | {old:.2f} | {capped:.2f} | {1 - ours / old:.1%} | {1 - ours / capped:.1%} |")
    print(table[-1])
    shorter = 1 - ours / capped
    verdict = "met" if shorter >= 0.30 else "**missed**"
    target = (
        f"Target: the trajectory ≥ 30 % shorter than the same paths capped at 0.5 rad/s with the same limits: {verdict} ({shorter:.1%})."
    )
    print(target)
    if args.report:
        command = "python scripts/bench_trajectory.py " + " ".join(sys.argv[1:])
        head = f"Generated by `{command}`: benchmark {args.benchmark}, proposed mode, seeds 0–{args.seeds - 1}; executed duration [s]."
        update_marked(Path(args.report), "\n".join([head, "", *table, "", target, ""]), "duration")


if __name__ == "__main__":
    main()
