"""State-validity throughput: the naive per-state mesh loop against tetherplan's batched checks.

All rows use the same random left-arm configurations with the tool held (the right arm at
home), and check the same bodies: both arms, grippers, frame, table, tool and cable.

  naive       pin.computeCollisions on the full collision meshes, one configuration at a time
  collision   tetherplan's batch: convex hulls, SRDF-pruned pairs, broad phase, one C++ call
  full state  collision + cable length + bending (what the StateValidityChecker answers)
  edges       the MotionValidator on random RRT-sized edges (dense states, accumulation)

    python scripts/bench_validity.py [--states 10000] [--repeats 3] [--report docs/performance.md]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import trimesh

from tetherplan.analysis.report import update_marked
from tetherplan.cable.constraints import CableConstraints
from tetherplan.motion.evaluators import HeldToolEvaluator
from tetherplan.motion.planners import RRT_RANGE
from tetherplan.scene.collision import mesh_bvh
from tetherplan.scene.geometry import invert, make_transform, quat_xyzw
from tetherplan.scene.workcell import WorkCell

TCP_T_TOOL = invert(make_transform(np.diag([-1.0, 1.0, -1.0]), [-0.085, 0.0, -0.085]))


def naive_geometry(cell: WorkCell, prepared) -> pin.GeometryModel:
    """The prepared query's geometry with every hull replaced by the full mesh."""
    geom = prepared.geom.copy()
    urdf = cell.robot.build_geometry()
    meshes = {cell.robot.model.frames[o.parentFrame].name: o.geometry for o in urdf.geometryObjects}
    tool = mesh_bvh(trimesh.load(cell.scene.tool_mesh, force="mesh"))
    for gid, body in cell.collision.body.items():
        if body in meshes:
            geom.geometryObjects[gid].geometry = meshes[body]
        elif body == "tool":
            geom.geometryObjects[gid].geometry = tool
    return geom, urdf


def median_rate(fn, count: int, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return count / float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=10000)
    parser.add_argument("--edges", type=int, default=500)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--report", type=Path, action="append", default=[], help="markdown file(s) whose validity section is rewritten")
    args = parser.parse_args()

    cell = WorkCell.from_file()
    q_right = cell.robot.arm_q(cell.robot.q_home, "right")
    ev = HeldToolEvaluator(cell, "left", TCP_T_TOOL, q_right, CableConstraints(), opening=0.032)
    rng = np.random.default_rng(0)
    lower, upper = cell.robot.limits("left")
    q_arm = rng.uniform(lower, upper, (args.states, 6))
    Q = ev.full(q_arm)
    poses = ev.checker.tool_poses(Q)
    cable_q, _ = ev.checker.cable_q(poses[:, :3, 3])
    Qx = np.hstack([Q, poses[:, :3, 3], quat_xyzw(poses[:, :3, :3]), cable_q])

    naive, urdf = naive_geometry(cell, ev.checker)
    model = cell.collision.model
    data, gdata = model.createData(), pin.GeometryData(naive)

    def run_naive():
        return [pin.computeCollisions(model, data, naive, gdata, q, True) for q in Qx]

    naive_free = ~np.array(run_naive())
    batch_free = ev.checker.check(Q)
    rows = [("naive mesh loop", median_rate(run_naive, len(Q), 1))]
    rows.append(("collision batch", median_rate(lambda: ev.checker.check(Q), len(Q), args.repeats)))
    rows.append(("full state", median_rate(lambda: ev.states_valid(q_arm), len(Q), args.repeats)))

    starts = rng.uniform(lower, upper, (args.edges, 6))
    steps = rng.normal(size=(args.edges, 6))
    ends = np.clip(starts + RRT_RANGE * steps / np.linalg.norm(steps, axis=1, keepdims=True), lower, upper)
    states = sum(len(ev.densify(a, b)[0]) - 1 for a, b in zip(starts, ends))

    def run_edges():
        for a, b in zip(starts, ends):
            ev.edge(a, b)

    edge_rate = median_rate(run_edges, args.edges, args.repeats)
    base = rows[0][1]
    print(f"{args.states} random held-tool states (left arm moving), median of {args.repeats} runs, one core")
    print(f"{'check':<22}{'states/s':>12}{'us/state':>10}{'vs naive':>10}")
    for name, rate in rows:
        print(f"{name:<22}{rate:>12,.0f}{1e6 / rate:>10.1f}{rate / base:>9.1f}x")
    print(
        f"{'motion validation':<22}{edge_rate * states / args.edges:>12,.0f}{'':>10}{'':>10}  ({edge_rate:,.0f} edges/s, {states / args.edges:.1f} states/edge)"
    )
    agree = np.mean(naive_free == batch_free)
    missed = int(np.sum(batch_free & ~naive_free))
    print(
        f"free: naive {naive_free.mean():.3f}, hulls {batch_free.mean():.3f}; verdicts agree on {agree:.3f}; "
        f"{missed} states free for the hulls but colliding for the meshes"
    )
    table = [
        f"Generated by `python scripts/bench_validity.py --states {args.states} --repeats {args.repeats}` on "
        f"{time.strftime('%Y-%m-%d', time.gmtime())}, one core of a {os.cpu_count()}-core {platform.machine()} machine: "
        f"{args.states} random left-arm configurations with the tool held, right arm at home; every row checks both arms, "
        "grippers, frame, table, tool and cable.",
        "",
        "| check | states/s | µs/state | vs naive |",
        "| --- | ---: | ---: | ---: |",
    ]
    labels = {"naive mesh loop": "naive: `pin.computeCollisions` on full meshes, one state at a time",
              "collision batch": "collision batch (hulls, SRDF-pruned pairs, broad phase, one C++ call)",
              "full state": "full held-tool state (collision + cable length + bending)"}  # fmt: skip
    table += [f"| {labels[name]} | {rate:,.0f} | {1e6 / rate:.1f} | {rate / base:.1f}× |" for name, rate in rows]
    table.append(f"| motion validation (dense edges with accumulation) | {edge_rate * states / args.edges:,.0f} | — | — |")
    table += [
        "",
        f"Motion validation: {edge_rate:,.0f} edges/s at {states / args.edges:.1f} dense states per edge. "
        f"Free: naive {naive_free.mean():.1%}, hulls {batch_free.mean():.1%}; verdicts agree on {agree:.1%}; "
        f"{missed} states are free for the hulls but collide for the meshes.",
        "",
    ]
    for path in args.report:
        update_marked(path, "\n".join(table), "validity")
        print(f"updated {path}")


if __name__ == "__main__":
    main()
