"""The hot paths against an installed earlier release, in the same run: one held-tool state check
(OMPL's ``isValid``) and one held-tool edge (the motion validator), on the same random states and
RRT-sized edges, the same grasp, in this installation and in another interpreter's.

    python scripts/bench_release.py --baseline /path/to/release-0.8/venv/bin/python
        [--states 5000] [--edges 500] [--rounds 5] [--plan-seeds 5] [--label "release 0.8.0"] [--report docs/performance.md]

Each round runs a worker process in each interpreter in turn (alternating, so that a load change
hits both); the figure of each is the median over the rounds of the per-call time.  It prints
both, their ratio, and whether the two agree on every verdict (the same states valid, the same
edges valid).  Release 0.8's hot path computed the arm's forward kinematics from the UR3's DH
table; this one from the chain read from the URDF (``tetherplan.kernels.Chain``).
"""

from __future__ import annotations

import argparse
import datetime
import json
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

BENCHMARKS = ([1], [3], [4, 3], [5, 2])  # planned once in each install (seed 0): do the plans stay the same?


def worker(states: int, edges: int, plans: bool, plan_seeds: int) -> dict:
    """Time the state check and the edge in this interpreter's tetherplan (its API since 0.8); with
    ``plans``, also plan the BENCHMARKS and return their key poses and waypoint joints; with
    ``plan_seeds``, the median planning time of each benchmark over that many seeds (proposed mode,
    its databases built first)."""
    from tetherplan.cable.constraints import CableConstraints

    try:
        from tetherplan.cell.geometry import invert, make_transform
        from tetherplan.cell.workcell import WorkCell
    except ImportError:  # releases before 0.10 named the package tetherplan.scene
        from tetherplan.scene.geometry import invert, make_transform
        from tetherplan.scene.workcell import WorkCell
    from tetherplan.motion.evaluators import HeldToolEvaluator
    from tetherplan.motion.planners import RRT_RANGE

    tcp_T_tool = invert(make_transform(np.diag([-1.0, 1.0, -1.0]), [-0.085, 0.0, -0.085]))  # the tool held by its body

    cell = WorkCell.from_file()
    q_right = cell.robot.arm_q(cell.robot.q_home, "right")
    ev = HeldToolEvaluator(cell, "left", tcp_T_tool, q_right, CableConstraints(), opening=0.032)
    rng = np.random.default_rng(0)
    lower, upper = cell.robot.limits("left")
    dof = len(lower)
    q_arm = rng.uniform(lower, upper, (states, dof))
    starts = rng.uniform(lower, upper, (edges, dof))
    steps = rng.normal(size=(edges, dof))
    ends = np.clip(starts + RRT_RANGE * steps / np.linalg.norm(steps, axis=1, keepdims=True), lower, upper)
    ev.state_valid(q_arm[0])  # build the kernel and the checker's pools outside the clock
    t0 = time.perf_counter()
    valid = [bool(ev.state_valid(q)) for q in q_arm]
    t1 = time.perf_counter()
    edge_valid = [bool(ev.edge(a, b).valid) for a, b in zip(starts, ends)]
    t2 = time.perf_counter()
    out = {"state_us": 1e6 * (t1 - t0) / states, "edge_us": 1e6 * (t2 - t1) / edges, "valid": valid, "edge_valid": edge_valid}
    out |= {"plans": [plan_outline(cell, goals) for goals in BENCHMARKS]} if plans else {}
    return out | ({"plan_s": [planning_median(cell, goals, plan_seeds) for goals in BENCHMARKS]} if plan_seeds else {})


def planning_median(cell, goals: list[int], seeds: int) -> float:
    from tetherplan.io.task_file import task_for_goals
    from tetherplan.regrasp.planner import plan_task

    task = task_for_goals(goals)
    plan_task(task, "proposed", 0, None, cell)  # the databases, outside the clock
    return float(np.median([plan_task(task, "proposed", seed, None, cell).planning_time_s for seed in range(seeds)]))


def plan_outline(cell, goals: list[int]) -> dict:
    from tetherplan.io.task_file import task_for_goals
    from tetherplan.regrasp.planner import plan_task

    plan = plan_task(task_for_goals(goals), "proposed", 0, None, cell)
    return {"key_poses": plan.key_poses, "q": [np.asarray(s.q).tolist() for s in plan.segments]}


def plans_agree(a: list[dict], b: list[dict]) -> str:
    """How the two installs' benchmark plans compare: the same key poses and waypoint counts, and the largest joint difference."""
    same = all(x["key_poses"] == y["key_poses"] and [len(q) for q in x["q"]] == [len(q) for q in y["q"]] for x, y in zip(a, b))
    if not same:
        return "differ (key poses or waypoint counts)"
    gap = max(float(np.abs(np.array(qx) - np.array(qy)).max()) for x, y in zip(a, b) for qx, qy in zip(x["q"], y["q"]))
    return f"have the same key poses and waypoint counts, joints within {gap:.1e} rad"


def run(python: str, states: int, edges: int, plans: bool, plan_seeds: int) -> dict:
    command = [python, __file__, "--worker", "--states", str(states), "--edges", str(edges), "--plan-seeds", str(plan_seeds)]
    command += ["--plans"] if plans else []
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode:
        last = (done.stderr.strip().splitlines() or ["(no output)"])[-1]
        sys.exit(f"bench_release: error: {python} exited {done.returncode}: {last}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def planning_table(results: dict, seeds: int, label: str) -> list[str]:
    """Per benchmark, the median over the rounds of each install's median planning time over the seeds."""
    if not seeds:
        return []
    rows = [f"Planning time (proposed, RRTConnect, seeds 0–{seeds - 1}, databases built first; median of the rounds' medians):", ""]
    rows += [f"| benchmark | this one s | {label} s | ratio |", "| --- | ---: | ---: | ---: |"]
    for k, goals in enumerate(BENCHMARKS):
        this, base = (float(np.median([r["plan_s"][k] for r in results[key]])) for key in ("this", "baseline"))
        rows.append(f"| {'+'.join(map(str, goals))} | {this:.3f} | {base:.3f} | {this / base:.2f}× |")
    return [*rows, ""]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--baseline", help="the Python interpreter of the earlier release's installation")
    parser.add_argument("--states", type=int, default=5000)
    parser.add_argument("--edges", type=int, default=500)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--label", default="baseline", help="the baseline's name in the report, e.g. 'release 0.8.0'")
    parser.add_argument("--report", type=Path, help="markdown file whose release section is rewritten")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--plans", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--plan-seeds", type=int, default=5, help="seeds each benchmark is planned with per round, timed (0: none)")
    args = parser.parse_args()
    for name in ("states", "edges", "rounds"):
        if getattr(args, name) < 1:
            parser.error(f"--{name}: must be at least 1")
    if args.plan_seeds < 0:
        parser.error("--plan-seeds: must be at least 0")
    if args.worker:
        print(json.dumps(worker(args.states, args.edges, args.plans, args.plan_seeds)))
        return
    if not args.baseline:
        parser.error("--baseline: give the Python interpreter of the release to compare against")
    results = {"this": [], "baseline": []}
    for k in range(args.rounds):  # alternating which goes first, so that neither always meets a warmer machine
        order = [("this", sys.executable), ("baseline", args.baseline)]
        for key, python in order if k % 2 == 0 else order[::-1]:
            results[key].append(run(python, args.states, args.edges, k == 0, args.plan_seeds))
    med = {k: {m: float(np.median([r[m] for r in v])) for m in ("state_us", "edge_us")} for k, v in results.items()}
    a, b = results["this"][0], results["baseline"][0]
    same_states = sum(x == y for x, y in zip(a["valid"], b["valid"]))
    same_edges = sum(x == y for x, y in zip(a["edge_valid"], b["edge_valid"]))
    text = "\n".join([
        f"Generated by `python scripts/bench_release.py --baseline PYTHON --states {args.states} --edges {args.edges} --rounds {args.rounds} --plan-seeds {args.plan_seeds}"
        f" --label '{args.label}'` on {datetime.date.today()}: {args.states} held-tool states (one `isValid` each) and {args.edges}"
        f" RRT-sized edges (one motion check each), the same in both installs, median of {args.rounds} alternating rounds, one core each.",
        "",
        "| install | µs per state | µs per edge |",
        "| --- | ---: | ---: |",
        f"| this one | {med['this']['state_us']:.1f} | {med['this']['edge_us']:.1f} |",
        f"| {args.label} | {med['baseline']['state_us']:.1f} | {med['baseline']['edge_us']:.1f} |",
        f"| ratio | {med['this']['state_us'] / med['baseline']['state_us']:.2f}× | {med['this']['edge_us'] / med['baseline']['edge_us']:.2f}× |",
        "",
        f"Verdicts: {same_states} of {args.states} states and {same_edges} of {args.edges} edges the same ({sum(a['valid'])} states valid here)."
        f" The proposed plans of benchmarks {', '.join('+'.join(map(str, g)) for g in BENCHMARKS)} (seed 0)"
        f" {plans_agree(a['plans'], b['plans'])}.",
        "",
        *planning_table(results, args.plan_seeds, args.label),
    ])  # fmt: skip
    print(text)
    if args.report:
        from tetherplan.bench.report import update_marked  # here: the baseline's worker may be a release without it

        update_marked(args.report, text, "release-" + re.sub(r"[^a-z0-9]+", "-", args.label.lower()).strip("-"))


if __name__ == "__main__":
    main()
