"""tetherplan's motion layer against VAMP (vector-accelerated motion planning) on the same single-arm Panda queries.

A two-Panda cell from ``tetherplan cell init`` (example-robot-data's Panda, its gripper measured from the
URDF), the right arm moved 5 m away so that only the left one and the scene count, and a table and
``--boxes`` boxes (seeded, some turned about z) in front of the left arm, up to 30 cm over the table; VAMP gets the same boxes and
table in the arm's base frame, and its own sphere model of the Panda and its hand. Collision only: no
tool, no cable, none of the cable's constraints. On the same random states and edges (one RRT step,
1 rad, long) it times each library's check per call from Python (tetherplan's planner pays for its checks
so, through OMPL's callbacks; VAMP's planners never leave C++) and counts where their verdicts differ
(spheres against meshes); on the blocked queries both call blocked (both ends free, the straight motion
not) it times whole RRT-Connect plans with simplification: tetherplan's ``plan_motion`` (corner moves
first, OMPL's RRTConnect, shortcutting, the dense re-check) and VAMP's ``rrtc`` and ``simplify`` (its own
timers).

VAMP runs in its own environment (``scripts/build_vamp.sh`` makes it) through ``scripts/vamp_worker.py``.

    python scripts/compare_vamp.py [--vamp-python /tmp/vampvenv/bin/python] [--report docs/performance.md]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from call_timing import per_call_s
from compare_mplib import blocked_queries, tetherplan_times
from tetherplan.bench.report import update_marked
from tetherplan.cell.query import CollisionQuery
from tetherplan.cell.workcell import WorkCell
from tetherplan.motion.evaluators import JOINT_STEP, TransitEvaluator
from tetherplan.motion.planners import RRT_RANGE
from tetherplan.service.cell_init import Layout, init_cell

PANDA = "package://example-robot-data/robots/panda_description/urdf/panda.urdf"
ARM = "left"
QUERY = CollisionQuery(moving=frozenset({ARM}), cable=False)
FAR_Y_M = -5.0  # where the right arm goes: out of every pair's reach


def panda_cell(folder: Path, boxes: list[dict]) -> WorkCell:
    """The two-Panda cell with the right arm far away and the boxes (world frame) as obstacles."""
    path = folder / "panda.yaml"
    init_cell(PANDA, "panda_hand", path, Layout())
    data = yaml.safe_load(path.read_text())
    data["robot"]["arms"]["right"]["mount"]["xyz"][1] = FAR_Y_M
    data["obstacles"] = [
        {"name": f"box{k}", "type": "box", "pose": {"xyz": b["centre"], "rpy_deg": [0.0, 0.0, b["yaw_deg"]]}, "size_m": b["size"]}
        for k, b in enumerate(boxes)
    ]
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return WorkCell.from_file(path)


def random_boxes(count: int, base_xyz: np.ndarray, table_top_z: float, seed: int) -> list[dict]:
    """Boxes in front of the arm, 0.3–0.75 m from its base, from the table's height to 30 cm over it (some beyond its
    edge), half of them turned about z."""
    rng = np.random.default_rng(seed)
    boxes = []
    for k in range(count):
        size = rng.uniform(0.04, 0.2, 3)
        r, azimuth = rng.uniform(0.3, 0.75), rng.uniform(-np.pi / 2, np.pi / 2)
        centre = base_xyz + [r * np.cos(azimuth), r * np.sin(azimuth), 0.0]
        centre[2] = table_top_z + size[2] / 2 + rng.uniform(0.0, 0.3)
        boxes.append({"centre": centre.tolist(), "size": size.tolist(), "yaw_deg": float(rng.uniform(0, 90)) if k % 2 else 0.0})
    return boxes


def vamp_boxes(cell: WorkCell, boxes: list[dict], base_xyz: np.ndarray) -> list[dict]:
    """The boxes and the table in VAMP's frame (the arm's base; no turn between the frames: the mount has none)."""
    scene = cell.config
    (x0, x1), (y0, y1), t = scene.table_x, scene.table_y, scene.table_thickness
    table = {"centre": [(x0 + x1) / 2, (y0 + y1) / 2, scene.table_top_z - t / 2], "size": [x1 - x0, y1 - y0, t], "yaw_deg": 0.0}
    return [
        {
            "centre": (np.asarray(b["centre"]) - base_xyz).tolist(),
            "euler_xyz": [0.0, 0.0, float(np.radians(b["yaw_deg"]))],
            "half_extents": (np.asarray(b["size"]) / 2).tolist(),
        }
        for b in [*boxes, table]
    ]


def random_edges(free: np.ndarray, lower: np.ndarray, upper: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, 2, dof): one RRT step (RRT_RANGE, joint space) from a free state, as a tree extends, inside the limits."""
    a = free[rng.integers(0, len(free), count)]
    step = rng.normal(size=a.shape)
    b = np.clip(a + RRT_RANGE * step / np.linalg.norm(step, axis=1, keepdims=True), lower, upper)
    return np.stack([a, b], axis=1)


def batch_s(evaluator: TransitEvaluator, states: np.ndarray) -> float:
    t0 = time.perf_counter()
    evaluator.states_valid(states)
    return (time.perf_counter() - t0) / len(states)


def run_vamp(python: str, job: dict, workdir: Path) -> dict:
    job_path, out_path = workdir / "job.json", workdir / "out.json"
    job_path.write_text(json.dumps(job))
    subprocess.run([python, str(Path(__file__).with_name("vamp_worker.py")), str(job_path), str(out_path)], check=True)
    return json.loads(out_path.read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--vamp-python", default="/tmp/vampvenv/bin/python", help="the Python of VAMP's environment (scripts/build_vamp.sh)"
    )
    parser.add_argument("--boxes", type=int, default=8)
    parser.add_argument("--states", type=int, default=2000)
    parser.add_argument("--edges", type=int, default=1000)
    parser.add_argument("--queries", type=int, default=40, help="random blocked start/goal pairs; those VAMP calls blocked too are planned")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--report", type=Path, default=None, help="markdown file whose vamp section is rewritten")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory(prefix="tetherplan-vamp-") as tmp:
        probe = panda_cell(Path(tmp) / "probe", [])  # where init_cell puts the arm and the table
        world_T_mount = probe.config.arms[ARM].world_T_mount
        assert np.allclose(world_T_mount[:3, :3], np.eye(3)), "VAMP's boxes are moved into the base frame, not turned"
        base_xyz = world_T_mount[:3, 3]
        boxes = random_boxes(args.boxes, base_xyz, probe.config.table_top_z, seed=0)
        cell = panda_cell(Path(tmp) / "cell", boxes)
        rng = np.random.default_rng(1)
        lower, upper = cell.robot.limits(ARM)
        evaluator = TransitEvaluator(cell, ARM, cell.robot.q_home, QUERY, np.eye(4))
        states = rng.uniform(lower, upper, (args.states, len(lower)))
        edges = random_edges(states[evaluator.states_valid(states)], lower, upper, args.edges, rng)
        queries = np.array(blocked_queries(cell, args.queries))
        job = {
            "robot": "panda",
            "boxes": vamp_boxes(cell, boxes, base_xyz),
            "states": states.tolist(),
            "edges": edges.tolist(),
            "queries": [{"start": s.tolist(), "goal": g.tolist()} for s, g in queries],
            "repeats": args.repeats,
        }
        theirs = run_vamp(args.vamp_python, job, Path(tmp))
        state_ok, state_s = per_call_s(evaluator.state_valid, list(states), args.repeats)
        edge_ok, edge_s = per_call_s(lambda e: evaluator.edge(e[0], e[1]).valid, list(edges), args.repeats)
        batched_s = statistics.median(batch_s(evaluator, states) for _ in range(args.repeats))
        both = [k for k, q in enumerate(theirs["queries"]) if q["blocked"]]
        plans = dict(zip(both, tetherplan_times(cell, [tuple(queries[k]) for k in both], args.repeats)))
        lines = report(args, theirs, states, edges, state_ok, state_s, batched_s, edge_ok, edge_s, both, plans)
    print("\n".join(lines))
    if args.report:
        update_marked(args.report, "\n".join(lines) + "\n", "vamp")


def report(args, theirs, states, edges, state_ok, state_s, batched_s, edge_ok, edge_s, both, plans) -> list[str]:
    states_differ = sum(a != b for a, b in zip(state_ok, theirs["state_ok"]))
    edges_differ = sum(a != b for a, b in zip(edge_ok, theirs["edge_ok"]))
    steps = edges[:, 1] - edges[:, 0]
    ours_n = np.ceil(np.abs(steps).max(axis=1) / JOINT_STEP).mean()  # the kernel's states: the largest joint's steps
    vamp_n = (8 * np.ceil(np.linalg.norm(steps, axis=1) * theirs["resolution"] / 8)).mean()  # 8 lanes, `resolution` a rad
    solved = [k for k in both if plans[k] is not None and theirs["queries"][k]["solved"]]
    ms = lambda xs: statistics.median(xs) * 1e3 if solved else float("nan")
    ours_ms, vamp_ms = ms(plans[k] for k in solved), ms(theirs["queries"][k]["plan_s"] for k in solved)
    ratio = statistics.median(plans[k] / theirs["queries"][k]["plan_s"] for k in solved) if solved else float("nan")
    return [
        f"Generated by `python scripts/compare_vamp.py --boxes {args.boxes} --states {args.states} --edges {args.edges} "
        f"--queries {args.queries} --repeats {args.repeats}` on {time.strftime('%Y-%m-%d', time.gmtime())} (VAMP "
        f"{theirs['vamp']} built by `scripts/build_vamp.sh`, its own environment; a Panda, collision only, {args.boxes} boxes "
        "and the table; each figure the median over the repeats). Both sides are called from Python, a state or an edge "
        "at a time: tetherplan's planner pays for its checks so (OMPL's callbacks), VAMP's never does (its binding also "
        "converts the environment at each call, which its planners do once):",
        "",
        "| check | tetherplan µs | VAMP µs | tetherplan / VAMP | verdicts that differ |",
        "| --- | ---: | ---: | ---: | ---: |",
        f"| one state a call ({len(states)} random states) | {state_s * 1e6:.1f} | {theirs['state_s'] * 1e6:.2f} | "
        f"{state_s / theirs['state_s']:.0f}× | {states_differ} of {len(states)} |",
        f"| one state, all in one batch | {batched_s * 1e6:.1f} | — | — | — |",
        f"| one edge a call ({len(edges)} edges of {RRT_RANGE:g} rad from free states: tetherplan {ours_n:.1f} states on "
        f"average, ≤ {JOINT_STEP:g} rad a joint; VAMP {vamp_n:.1f}, its planners' {theirs['resolution']} a rad) | "
        f"{edge_s * 1e6:.1f} | {theirs['edge_s'] * 1e6:.2f} | {edge_s / theirs['edge_s']:.0f}× | {edges_differ} of {len(edges)} |",
        "",
        f"Whole plans: {len(both)} of {args.queries} random queries that tetherplan calls blocked (both ends free, the "
        f"straight motion not) VAMP calls blocked too; solved by tetherplan {sum(plans[k] is not None for k in both)}, by "
        f"VAMP {sum(theirs['queries'][k]['solved'] for k in both)}; on the {len(solved)} both solved, the median plan with "
        f"its simplification takes {ours_ms:.1f} ms in tetherplan (`plan_motion`: corner moves, RRTConnect, shortcuts, the "
        f"dense re-check) and {vamp_ms:.3f} ms in VAMP (`rrtc` and `simplify`, its own timers), the median of the "
        f"per-query ratios {ratio:.0f}×.",
    ]


if __name__ == "__main__":
    main()
