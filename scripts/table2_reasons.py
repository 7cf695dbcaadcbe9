"""Table 2, and why: where the proposed planner does not load a wrist less than the cable-blind one, which
constraint keeps it from the cable-blind planner's lighter grasps and paths — in numbers.

Reads a sweep (``tetherplan bench --out DIR``: its ``runs.jsonl``) and, for each benchmark and arm where the
proposed mean total wrist load is not below the cable-blind (unconstrained) one, plans the cable-blind runs of
that benchmark again (same cell, seeds and code: the same plans) and sorts out those that load the arm less
than the proposed planner's mean:

- which of them hold the tool, with that arm, in a grasp the proposed planner may not use at one of its key
  poses (no node there: in the configuration the cable-blind plan used, the cable with its clearance runs
  through the gripper or the arm — the bodies named, with how often);
- what the rest break of what the proposed planner keeps: θ_t, Γ_t, the twist limit, the cable clear of the
  robot (states where it is not, counted by the independent audit of the sweep's row).

A cable-blind plan that breaks nothing and still loads the arm less would say the objective could have done
better: the script counts them as ``feasible``.

    python scripts/table2_reasons.py --results /tmp/bench [--cell config/cells/baxter.yaml] [--report docs/results.md]
"""

from __future__ import annotations

import argparse
import datetime
from collections import Counter
from pathlib import Path

import numpy as np

import tetherplan as tp
from tetherplan.bench.report import update_marked
from tetherplan.bench.sweep import ResultsFile
from tetherplan.cell.query import CollisionQuery
from tetherplan.regrasp.grasps import load_grasps
from tetherplan.regrasp.planner import Planner

ARMS = ("right", "left")  # Table 2's order


def mean_loads(rows: list[dict]) -> dict:
    """(benchmark, mode) -> arm -> mean total wrist load over the runs that produced a plan."""
    out: dict = {}
    for r in rows:
        if r["status"] in ("no_solution", "error") or "mean_torque_left_nm" not in r:
            continue
        out.setdefault((r["benchmark"], r["mode"]), {a: [] for a in ARMS})
        for a in ARMS:
            out[(r["benchmark"], r["mode"])][a].append(r[f"mean_torque_{a}_nm"])
    return {k: {a: float(np.mean(v[a])) for a in ARMS} for k, v in out.items()}


def key_pose_at(planner: Planner, world_T_tool: np.ndarray):
    for pose in planner.key_poses():
        if np.allclose(pose.world_T_tool, world_T_tool, atol=1e-6):
            return pose
    return None


def held_nodes(grasps, plan, arm: str) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(grasp id, the robot's joints, the tool pose) at both ends of each stretch of segments in which ``arm``
    holds the tool: the key poses where it takes and leaves it."""
    out, run = [], []
    for seg in [*plan.segments, None]:
        if seg is not None and seg.holding == arm:
            run.append(seg)
            continue
        if run:
            gid = next(g for g, grasp in enumerate(grasps) if np.allclose(grasp.tcp_T_tool, run[0].tcp_T_tool, atol=1e-9))
            out += [(gid, run[0].q[0], run[0].tool_pose[0]), (gid, run[-1].q[-1], run[-1].tool_pose[-1])]
        run = []
    return out


def refusal(cell, grasp, arm: str, q: np.ndarray, world_T_tool: np.ndarray) -> set[str]:
    """What the cable (with its clearance) meets with the arm there, the gripper at the grasp's opening (empty:
    it is clear there, and the node fails at its pre-pose or on the IK branch the proposed planner takes)."""
    query = CollisionQuery(openings={arm: grasp.opening}, touching=frozenset({arm}), moving=frozenset({arm}), tool_moves=True)
    robot = cell.robot  # as the node database checks it: the other arm at home
    hits = cell.prepare(query).touching(robot.with_arm(robot.q_home, arm, robot.arm_q(q, arm)[None])[0], world_T_tool)
    return {b for pair in hits if "cable" in pair for b in pair if b != "cable"}


def reasons(cell_file: str | None, rows: list[dict], benchmark: str, arm: str, proposed_mean: float, results: Path) -> dict:
    task = tp.task_for_goals([int(g) for g in benchmark.split(",")], cell_file)
    cell = tp.WorkCell.from_file(cell_file)
    grasps = load_grasps(cell)
    proposed = Planner(cell, task, "proposed")
    limits = task.constraints
    out = {"plans": 0, "lighter": 0, "refused_grasp": 0, "bodies": Counter(), "broke": Counter(), "feasible": 0, "replanned_differently": 0}
    for r in sorted((r for r in rows if r["benchmark"] == benchmark and r["mode"] == "unconstrained"), key=lambda r: r["seed"]):
        if r["status"] in ("no_solution", "error"):
            continue
        out["plans"] += 1
        if not r[f"mean_torque_{arm}_nm"] < proposed_mean:
            continue
        out["lighter"] += 1
        plan = Planner(cell, task, "unconstrained", r.get("planner")).plan(r["seed"])
        same = abs(tp.wrist_torques(cell, plan).mean_nm[arm] - r[f"mean_torque_{arm}_nm"]) < 1e-9
        out["replanned_differently"] += not same  # another code or cell than the sweep's: the row and the plan disagree
        refused = []
        for gid, q, T in held_nodes(grasps, plan, arm):
            pose = key_pose_at(proposed, T)
            if pose is None:
                raise SystemExit(f"{results}: benchmark {benchmark}: a held stretch of seed {r['seed']} starts or ends off its key poses")
            if not proposed.nodes_at(pose, arm):
                refused.append({f"(θ over θ_t at {pose.name})"})
            elif gid not in proposed.nodes_at(pose, arm):
                refused.append(refusal(cell, grasps[gid], arm, q, T) or {"(its pre-pose or IK branch)"})
        if refused:
            out["refused_grasp"] += 1
            out["bodies"].update(set().union(*refused))
            continue
        broke = [
            name
            for name, bad in (
                ("θ_t", limits.bending and r["max_theta_deg"] > limits.bending_max_deg),
                ("Γ_t", limits.accumulation and r["max_gamma_deg"] > limits.accumulation_max_deg),
                ("twist", limits.twist and r["max_twist_deg"] > limits.twist_max_deg),
                ("cable through the robot", r["cable_collisions"] > 0),
            )
            if bad
        ]
        out["broke"].update(broke)
        out["feasible"] += not broke
    return out


def report(results: Path, cell_file: str | None) -> list[str]:
    rows = list(ResultsFile(results / "runs.jsonl").read()[0].values())  # a run's last line (a resumed sweep writes some twice)
    means = mean_loads(rows)
    lines = [
        "| benchmark | arm | proposed N·m | cable-blind N·m | cable-blind plans lighter on it | in a grasp the constraints refuse | "
        "what its cable meets there (plans) | the rest break (plans) | lighter and feasible |",
        "| --- | --- | ---: | ---: | ---: | ---: | --- | --- | ---: |",
    ]
    for benchmark in dict.fromkeys(r["benchmark"] for r in rows):
        p, u = means.get((benchmark, "proposed")), means.get((benchmark, "unconstrained"))
        if p is None or u is None:
            continue
        for arm in ARMS:
            if p[arm] < u[arm]:
                continue
            x = reasons(cell_file, rows, benchmark, arm, p[arm], results)
            bodies = ", ".join(f"{b} {n}" for b, n in sorted(x["bodies"].items(), key=lambda kv: (-kv[1], kv[0]))) or "—"
            broke = ", ".join(f"{b} {n}" for b, n in sorted(x["broke"].items(), key=lambda kv: (-kv[1], kv[0]))) or "—"
            if x["replanned_differently"]:
                raise SystemExit(
                    f"{results}: benchmark {benchmark}: {x['replanned_differently']} cable-blind plans differ from the sweep's"
                )
            lines.append(
                f"| {benchmark.replace(',', '+')} | {arm} | {p[arm]:.2f} | {u[arm]:.2f} | {x['lighter']} of {x['plans']} | "
                f"{x['refused_grasp']} | {bodies} | {broke} | {x['feasible']} |"
            )
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, required=True, help="a sweep's --out directory (its runs.jsonl)")
    ap.add_argument("--cell", default=None, help="the sweep's cell file (default: the dual UR3)")
    ap.add_argument("--report", type=Path, help="also write the table into this markdown file (between table2-reasons markers)")
    args = ap.parse_args()
    lines = report(args.results, args.cell)
    print("\n".join(lines))
    if args.report:
        command = "python scripts/table2_reasons.py --results " + str(args.results) + (f" --cell {args.cell}" if args.cell else "")
        head = f"Generated by `{command}` on {datetime.date.today()} from the sweep's runs.\n\n"
        stem = Path(args.cell).stem if args.cell else "dual_ur3"
        update_marked(args.report, head + "\n".join(lines) + "\n", "table2-reasons" + ("" if stem == "dual_ur3" else f"-{stem}"))


if __name__ == "__main__":
    main()
