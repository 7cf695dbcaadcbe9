"""What the sagging cable obstacle costs the hot paths: state checks and held-tool edges with the
obstacle along the sag (the planner's) against the straight one (sag 0: release 0.8's code path in
``kernels.pack_column``), on the same random states and edges, in the same run.

    python scripts/bench_sag.py [--states 10000] [--edges 500] [--repeats 5]

prints the median time per state and per edge of each, and their ratio.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from tetherplan.cable.constraints import CableConstraints
from tetherplan.cell.geometry import invert, make_transform
from tetherplan.cell.workcell import WorkCell
from tetherplan.motion.evaluators import HeldToolEvaluator
from tetherplan.motion.planners import RRT_RANGE

TCP_T_TOOL = invert(make_transform(np.diag([-1.0, 1.0, -1.0]), [-0.085, 0.0, -0.085]))  # the tool held by its body


def evaluator(cell: WorkCell) -> HeldToolEvaluator:
    return HeldToolEvaluator(cell, "left", TCP_T_TOOL, cell.robot.arm_q(cell.robot.q_home, "right"), CableConstraints(), opening=0.032)


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=10_000)
    parser.add_argument("--edges", type=int, default=500)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    sagging = WorkCell.from_file()
    straight = WorkCell(dataclasses.replace(sagging.config, cable_mass_per_m=0.0))  # w = 0: no sag
    rng = np.random.default_rng(0)
    lo, hi = sagging.robot.limits("left")
    states = rng.uniform(lo, hi, size=(args.states, 6))
    starts = rng.uniform(lo, hi, size=(args.edges, 6))
    steps = rng.normal(size=(args.edges, 6))
    ends = np.clip(starts + RRT_RANGE * steps / np.linalg.norm(steps, axis=1, keepdims=True), lo, hi)
    rows = {}
    for name, cell in (("straight", straight), ("sagging", sagging)):
        ev = evaluator(cell)
        ev.states_valid(states[:10])  # build the kernels first
        per_state = median_time(lambda ev=ev: ev.states_valid(states), args.repeats) / args.states
        per_edge = median_time(lambda ev=ev: [ev.edge(a, b) for a, b in zip(starts, ends)], args.repeats) / args.edges
        rows[name] = (per_state, per_edge)
        print(f"{name:<9} state {per_state * 1e6:7.2f} µs   edge {per_edge * 1e6:8.1f} µs")
    (s0, e0), (s1, e1) = rows["straight"], rows["sagging"]
    print(f"sagging / straight: state {s1 / s0:.3f}, edge {e1 / e0:.3f}")


if __name__ == "__main__":
    main()
