"""tetherplan against mplib (C++ OMPL + FCL) on the same single-arm, collision-only queries.

Same URDF, SRDF and table; the left arm moves, the right stays at home, no tool.  The queries
are random start/goal pairs that both libraries find collision-free and whose straight joint
motion collides (the blocked queries, where planning is a search).  Both sides run OMPL's
RRTConnect with path simplification: tetherplan's ``plan_motion`` (dense validation, rope
shortcutting) and mplib's OMPL planner (its time parameterization is not timed).  Twice: with
the URDF's joint limits (±2π, the elbow ±π) and with the project's (``config/cells/dual_ur3.yaml``).
mplib needs numpy < 2, so it runs in its own virtual environment, which this script creates
(``pip install mplib==0.2.1 'numpy<2'``) and drives through ``scripts/mplib_worker.py``.

    python scripts/compare_mplib.py [--queries 20] [--repeats 3] [--report docs/performance.md]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from tetherplan.bench.report import update_marked
from tetherplan.cell.config import load_cell
from tetherplan.cell.query import CollisionQuery
from tetherplan.cell.workcell import WorkCell
from tetherplan.errors import MotionFailure
from tetherplan.motion.evaluators import TransitEvaluator
from tetherplan.motion.planners import RRT_RANGE
from tetherplan.motion.search import plan_motion

ARM, OTHER = "left", "right"
MPLIB = "mplib==0.2.1"
DEFAULT_VENV = Path.home() / ".cache" / "tetherplan" / "mplib-venv"
QUERY = CollisionQuery(moving=frozenset({ARM}), cable=False)


def mplib_python(venv: Path) -> Path:
    """The mplib environment's interpreter, the environment made first if it is missing."""
    python = venv / "bin" / "python"
    if python.exists() and subprocess.run([str(python), "-c", "import mplib"], capture_output=True).returncode == 0:
        return python
    print(f"creating {venv} with {MPLIB} (numpy < 2) ...", file=sys.stderr)
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    subprocess.run([str(python), "-m", "pip", "install", "-q", MPLIB, "numpy<2"], check=True)
    return python


def urdf_limits_cell() -> WorkCell:
    """The cell with the URDF file's joint limits instead of the cell file's."""
    scene = load_cell()
    arms = {arm: dataclasses.replace(config, lower=None, upper=None) for arm, config in scene.arms.items()}
    return WorkCell(dataclasses.replace(scene, arms=arms))


def blocked_queries(cell: WorkCell, count: int, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Start/goal pairs inside both limit sets, each end free, the straight motion between them not."""
    rng = np.random.default_rng(seed)
    lower, upper = cell.robot.limits(ARM)
    evaluator = TransitEvaluator(cell, ARM, cell.robot.q_home, QUERY, np.eye(4))
    queries = []
    while len(queries) < count:
        start, goal = rng.uniform(lower, upper, (2, len(lower)))
        if evaluator.states_valid(np.array([start, goal])).all() and not evaluator.edge(start, goal).valid:
            queries.append((start, goal))
    return queries


def tetherplan_times(cell: WorkCell, queries: list, repeats: int) -> list[float | None]:
    """Median planning time per query (None: not solved)."""
    times = []
    for k, (start, goal) in enumerate(queries):
        q_full = cell.robot.q_home.copy()
        q_full[cell.robot.arms[ARM].q_slice] = start
        runs = []
        for _ in range(repeats):
            evaluator = TransitEvaluator(cell, ARM, q_full, QUERY, np.eye(4))
            t0 = time.perf_counter()
            try:
                plan_motion(evaluator, start, goal, seed=k)
            except MotionFailure:  # an unsolved query is a result, not an error
                runs = None
                break
            runs.append(time.perf_counter() - t0)
        times.append(None if runs is None else float(np.median(runs)))
    return times


def single_state_us(cell: WorkCell, states: np.ndarray) -> tuple[float, float]:
    """tetherplan's collision check per state: one state per call, and one batched call."""
    evaluator = TransitEvaluator(cell, ARM, cell.robot.q_home, QUERY, np.eye(4))
    t0 = time.perf_counter()
    for q in states:
        evaluator.state_valid(q)
    single = (time.perf_counter() - t0) / len(states) * 1e6
    t0 = time.perf_counter()
    evaluator.states_valid(states)
    return single, (time.perf_counter() - t0) / len(states) * 1e6


def mplib_job(cell: WorkCell, queries: list, states: np.ndarray, repeats: int, ranges: list[float], workdir: Path) -> dict:
    scene, robot = cell.config, cell.robot
    urdf = mplib_urdf(cell, workdir)
    (x0, x1), (y0, y1), t = scene.table_x, scene.table_y, scene.table_thickness
    other = robot.arms[OTHER].q_slice
    return {
        "urdf": str(urdf),
        "srdf": str(scene.srdf),
        "move_group": f"{ARM}_tool0",
        "table": {"size": [x1 - x0, y1 - y0, t], "centre": [(x0 + x1) / 2, (y0 + y1) / 2, scene.table_top_z - t / 2]},
        "fixed_joints": dict(zip(robot.joint_names[other], robot.q_home[other].tolist())),
        "queries": [{"start": s.tolist(), "goal": g.tolist()} for s, g in queries],
        "states": states.tolist(),
        "ranges": ranges,
        "repeats": repeats,
        "time_limit_s": 5.0,
    }


def mplib_urdf(cell: WorkCell, workdir: Path) -> Path:
    """The cell's URDF for mplib: meshes copied beside it (mplib reads mesh paths relative to the
    URDF), each with the ``<mesh>.convex.stl`` hull mplib loads with ``use_convex``; no visuals."""
    import trimesh

    robot = cell.robot
    root = ET.fromstring(robot.urdf_xml)
    meshes = workdir / "meshes"
    meshes.mkdir(exist_ok=True)
    for link in root.iter("link"):
        for visual in link.findall("visual"):  # only collisions matter (and visuals are COLLADA)
            link.remove(visual)
        if link.get("name").endswith("ee_link"):  # a 1 cm box inside wrist 3, skipped by tetherplan too
            for collision in link.findall("collision"):
                link.remove(collision)
    for k, mesh in enumerate(root.iter("mesh")):
        source = Path(mesh.get("filename").replace("package://", robot.package_dirs[0].rstrip("/") + "/"))
        target = meshes / f"{k}_{source.name}"
        target.write_bytes(source.read_bytes())
        trimesh.load(source, force="mesh").convex_hull.export(target.with_name(target.name + ".convex.stl"))
        mesh.set("filename", f"meshes/{target.name}")
    urdf = workdir / "dual_ur3.urdf"
    urdf.write_bytes(ET.tostring(root))
    return urdf


def run_mplib(python: Path, job: dict, workdir: Path) -> dict:
    job_path, out_path = workdir / "job.json", workdir / "out.json"
    job_path.write_text(json.dumps(job))
    worker = Path(__file__).with_name("mplib_worker.py")
    subprocess.run([str(python), str(worker), str(job_path), str(out_path)], check=True, stdout=subprocess.DEVNULL)
    return json.loads(out_path.read_text())


def summarise(times: list[float | None], valid: list[bool]) -> tuple[int, float]:
    """(solved, median ms) over the queries both sides accept."""
    used = [t for t, v in zip(times, valid) if v]
    solved = [t for t in used if t is not None]
    return len(solved), float(np.median(solved)) * 1e3 if solved else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--queries", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--venv", type=Path, default=DEFAULT_VENV, help="mplib's virtual environment (made when missing)")
    parser.add_argument("--report", type=Path, action="append", default=[], help="markdown file(s) whose mplib section is rewritten")
    args = parser.parse_args()

    python = mplib_python(args.venv)
    project = WorkCell.from_file()
    queries = blocked_queries(project, args.queries)
    states = np.random.default_rng(1).uniform(*project.robot.limits(ARM), (2000, 6))
    ranges = [RRT_RANGE, 0.1]  # tetherplan's range, and mplib's plan_qpos default
    rows, state_rows, mplib_version = [], [], ""
    with tempfile.TemporaryDirectory() as tmp:
        for label, cell in (("URDF limits (±2π, elbow ±π)", urdf_limits_cell()), ("project limits (config/cells/dual_ur3.yaml)", project)):
            result = run_mplib(python, mplib_job(cell, queries, states, args.repeats, ranges, Path(tmp)), Path(tmp))
            mplib_version = result["mplib"]
            valid = [q["valid"] for q in result["queries"]]
            ours = summarise(tetherplan_times(cell, queries, args.repeats), valid)
            theirs = {
                r: summarise([q[str(r)]["time_s"] if q.get(str(r), {}).get("solved") else None for q in result["queries"]], valid)
                for r in ranges
            }
            rows.append((label, sum(valid), ours, theirs))
            state_rows.append((label, *single_state_us(cell, states), result["state_check_us"]))
    lines = [
        f"Generated by `python scripts/compare_mplib.py --queries {args.queries} --repeats {args.repeats}` on "
        f"{time.strftime('%Y-%m-%d', time.gmtime())} (mplib {mplib_version} in its own environment, numpy < 2): the left arm, "
        f"collision only, {args.queries} random blocked queries (both ends free for both libraries, the straight motion "
        "colliding), median over the queries of each query's median planning time; OMPL RRTConnect with simplification on both sides.",
        "",
        f"| limits | queries | tetherplan solved | tetherplan ms | mplib (range {ranges[0]:g}) solved | ms | mplib (range {ranges[1]:g}, its default) solved | ms | tetherplan / mplib ({ranges[0]:g}) |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for label, n, ours, theirs in rows:
        a, b = theirs[ranges[0]], theirs[ranges[1]]
        lines.append(f"| {label} | {n} | {ours[0]} | {ours[1]:.1f} | {a[0]} | {a[1]:.1f} | {b[0]} | {b[1]:.1f} | {ours[1] / a[1]:.2f} |")
    lines += [
        "",
        "| limits | tetherplan µs/state (one per call) | tetherplan µs/state (batched) | mplib µs/state (one per call) |",
        "| --- | ---: | ---: | ---: |",
    ]
    lines += [f"| {label} | {one:.1f} | {batch:.1f} | {theirs:.1f} |" for label, one, batch, theirs in state_rows]
    text = "\n".join(lines) + "\n"
    print(text)
    for path in args.report:
        update_marked(path, text, "mplib")
        print(f"updated {path}")


if __name__ == "__main__":
    main()
