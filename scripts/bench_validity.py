"""State-validity throughput: the naive per-state mesh loop against tetherplan's batched checks.

All rows use the same random left-arm configurations with the tool held (the right arm at
home), and check the same bodies: both arms, grippers, frame, table, tool and cable.

  naive       pin.computeCollisions on the full collision meshes, one configuration at a time
  collision   tetherplan's batch: convex hulls, SRDF-pruned pairs, compiled pair bounds and Coal's narrow phase, one C++ call
  full state  collision + cable length + bending (what the StateValidityChecker answers)
  edges       the MotionValidator on random RRT-sized edges (dense states, accumulation)

Then the compiled kernels against the former NumPy implementation (``tests/reference.py``, kept
as the test oracle): one ``isValid`` state at a time, and the held-tool edges the planner itself
checks while planning benchmarks 3 and 5+2 (recorded, then replayed through both); and their
agreement on many random states and edges (the largest θ and Γ differences; collision verdicts exact).

    python scripts/bench_validity.py [--states 10000] [--repeats 3] [--agree-states 100000]
        [--agree-edges 10000] [--report docs/performance.md]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from tetherplan import kernels
from tetherplan.bench.report import update_marked
from tetherplan.cable.constraints import CableConstraints
from tetherplan.cell.coal_model import mesh_bvh
from tetherplan.cell.geometry import invert, make_transform
from tetherplan.cell.meshes import load_mesh
from tetherplan.cell.workcell import WorkCell
from tetherplan.motion.evaluators import HeldToolEvaluator
from tetherplan.motion.planners import RRT_RANGE

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import planner_edges  # beside this script
import reference  # (the NumPy oracle lives with the tests)

TCP_T_TOOL = invert(make_transform(np.diag([-1.0, 1.0, -1.0]), [-0.085, 0.0, -0.085]))


def naive_geometry(cell: WorkCell, prepared) -> pin.GeometryModel:
    """The prepared query's geometry with every hull replaced by the full mesh."""
    geom = prepared.geom.copy()
    urdf = cell.robot.build_geometry()
    meshes = {cell.robot.model.frames[o.parentFrame].name: o.geometry for o in urdf.geometryObjects}
    tool = mesh_bvh(*load_mesh(cell.config.tool_mesh))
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


def per_call_us(fn, items, repeats: int) -> float:
    return 1e6 / median_rate(lambda: [fn(*item) for item in items], len(items), repeats)


def kernel_rows(cell: WorkCell, ev: HeldToolEvaluator, q_arm: np.ndarray, repeats: int) -> list[tuple[str, float, float]]:
    """(what, reference µs, compiled µs) per single state and per planner edge."""
    singles = [(q,) for q in q_arm[:2000]]
    rows = [("isValid (one state)", per_call_us(lambda q: reference.state_valid(ev, q), singles, repeats),
             per_call_us(ev.state_valid, singles, repeats))]  # fmt: skip
    edges = planner_edges.record(cell, [[3], [5, 2]], 1)["held"]  # the held-tool edges of benchmarks 3 and 5+2, seed 1
    rows.append((f"held-tool edge ({len(edges)} planner edges; compiled + bisection order)", per_call_us(reference.edge, edges, repeats),
                 per_call_us(lambda e, a, b, s: e.edge(a, b, s), edges, repeats)))  # fmt: skip
    return rows


def agreement(cell: WorkCell, ev: HeldToolEvaluator, n_states: int, n_edges: int) -> dict:
    """Compiled vs reference: state verdicts, edge verdicts, and the largest θ/Γ differences."""
    rng = np.random.default_rng(1)
    lower, upper = cell.robot.limits("left")
    q_arm = rng.uniform(lower, upper, (n_states, 6))
    states_same = sum(ev.state_valid(q) == reference.state_valid(ev, q) for q in q_arm)
    starts = rng.uniform(lower, upper, (n_edges, 6))
    steps = rng.normal(size=(n_edges, 6))
    ends = np.clip(starts + RRT_RANGE * steps / np.linalg.norm(steps, axis=1, keepdims=True), lower, upper)
    edges_same, d_theta, d_gamma = 0, 0.0, 0.0
    for q1, q2, start in zip(starts, ends, rng.uniform(-60, 60, (n_edges, 3))):
        ours = ev.edge(q1, q2, tuple(start))
        (_, _, theta, a_theta, a_phi, _), valid, free = reference.edge(ev, q1, q2, tuple(start))
        same_states = len(theta) == len(ours.path)
        edges_same += same_states and (ours.valid, ours.collision_free) == (valid, free)
        if same_states:
            d_theta = max(d_theta, float(np.max(np.abs(ours.path.theta_deg - theta))))
            d_gamma = max(d_gamma, float(np.max(np.abs(ours.path.gamma_deg - reference.gamma(a_theta, a_phi)))))
    return {"states": n_states, "states_same": int(states_same), "edges": n_edges, "edges_same": int(edges_same),
            "d_theta": d_theta, "d_gamma": d_gamma}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=10000)
    parser.add_argument("--edges", type=int, default=500)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--agree-states", type=int, default=100000)
    parser.add_argument("--agree-edges", type=int, default=10000)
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
    Qx = np.hstack([Q, poses[:, :3, 3], kernels.quat_xyzw(poses[:, :3, :3]), reference.pack(ev.checker, Q, poses)[0][19:].T])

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
    compiled = kernel_rows(cell, ev, q_arm, args.repeats)
    agree = agreement(cell, ev, args.agree_states, args.agree_edges)
    base = rows[0][1]
    print(f"{args.states} random held-tool states (left arm moving), median of {args.repeats} runs, one core")
    print(f"{'check':<22}{'states/s':>12}{'us/state':>10}{'vs naive':>10}")
    for name, rate in rows:
        print(f"{name:<22}{rate:>12,.0f}{1e6 / rate:>10.1f}{rate / base:>9.1f}x")
    print(
        f"{'motion validation':<22}{edge_rate * states / args.edges:>12,.0f}{'':>10}{'':>10}  ({edge_rate:,.0f} edges/s, {states / args.edges:.1f} states/edge)"
    )
    print(f"\n{'compiled vs NumPy reference':<40}{'reference us':>14}{'compiled us':>13}{'ratio':>8}")
    for name, old, new in compiled:
        print(f"{name:<40}{old:>14.1f}{new:>13.1f}{old / new:>7.2f}x")
    print(
        f"agreement: {agree['states_same']}/{agree['states']} states, {agree['edges_same']}/{agree['edges']} edges; "
        f"max |dθ| {agree['d_theta']:.2e} deg, max |dΓ| {agree['d_gamma']:.2e} deg"
    )
    free_agree = np.mean(naive_free == batch_free)
    missed = int(np.sum(batch_free & ~naive_free))
    print(
        f"free: naive {naive_free.mean():.3f}, hulls {batch_free.mean():.3f}; verdicts agree on {free_agree:.3f}; "
        f"{missed} states free for the hulls but colliding for the meshes"
    )
    table = [
        f"Generated by `python scripts/bench_validity.py --states {args.states} --repeats {args.repeats} --agree-states "
        f"{args.agree_states} --agree-edges {args.agree_edges}` on {time.strftime('%Y-%m-%d', time.gmtime())}, one core of a "
        f"{os.cpu_count()}-core {platform.machine()} machine: {args.states} random left-arm configurations with the tool held, "
        "right arm at home; every row checks both arms, grippers, frame, table, tool and cable.",
        "",
        "| check | states/s | µs/state | vs naive |",
        "| --- | ---: | ---: | ---: |",
    ]
    labels = {"naive mesh loop": "naive: `pin.computeCollisions` on full meshes, one state at a time",
              "collision batch": "collision batch (hulls, SRDF-pruned pairs, compiled pair bounds and narrow phase, one C++ call)",
              "full state": "full held-tool state (collision + cable length + bending)"}  # fmt: skip
    table += [f"| {labels[name]} | {rate:,.0f} | {1e6 / rate:.1f} | {rate / base:.1f}× |" for name, rate in rows]
    table.append(f"| motion validation (dense edges with accumulation) | {edge_rate * states / args.edges:,.0f} | — | — |")
    table += [
        "",
        f"Motion validation: {edge_rate:,.0f} edges/s at {states / args.edges:.1f} dense states per edge. "
        f"Free: naive {naive_free.mean():.1%}, hulls {batch_free.mean():.1%}; verdicts agree on {free_agree:.1%}; "
        f"{missed} states are free for the hulls but collide for the meshes.",
        "",
        "Compiled kernels (`tetherplan.kernels`) against the former NumPy implementation (`tests/reference.py`), median of the same calls:",
        "",
        "| call | NumPy reference µs | compiled µs | speed-up |",
        "| --- | ---: | ---: | ---: |",
    ]
    table += [f"| {name} | {old:.1f} | {new:.1f} | {old / new:.2f}× |" for name, old, new in compiled]
    table += [
        "",
        f"Same verdicts on {agree['states_same']:,} of {agree['states']:,} random states and {agree['edges_same']:,} of "
        f"{agree['edges']:,} random edges (same dense states, same validity and collision verdicts); largest differences "
        f"|Δθ| {agree['d_theta']:.1e}°, |ΔΓ| {agree['d_gamma']:.1e}°.",
        "",
    ]
    for path in args.report:
        update_marked(path, "\n".join(table), "validity")
        print(f"updated {path}")


if __name__ == "__main__":
    main()
