"""``tetherplan plan``: plan a task, write the plan, print what it is."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from ..defaults import MAX_SEED
from ..errors import ConfigError
from ..model.plan import twist_limit_text
from .common import check_bent_fraction, load_task, output_dir, output_file, positive, render

if TYPE_CHECKING:  # the commands import what they use when they run, so --help stays fast
    from ..cell.workcell import WorkCell
    from ..model.plan import Plan


def _print_summary(plan: Plan, out: Path | None) -> None:
    chain = " → ".join(plan.key_poses) if plan.key_poses else "(none)"
    th = plan.thresholds
    print(f"task {plan.task.get('name', '?')}  mode {plan.mode}  planner {plan.planner}  seed {plan.seed}")
    print(f"key poses   {chain}")
    print(
        f"result      {plan.symbol} {plan.status}   max θ {plan.max_theta():.1f}° (θ_t {th.bending_max_deg:g}°)"
        f"   max Γ {plan.max_gamma():.1f}° (Γ_t {th.accumulation_max_deg:g}°)"
        f"   max twist {plan.max_twist():.0f}° ({twist_limit_text(th)})"
        f"   planning {plan.planning_time_s:.2f} s"
    )
    if plan.timed:
        timing = plan.timing
        print(
            f"trajectory  {plan.duration_s:.2f} s to run at speed scale {plan.limits['speed_scale']:g}, every sample re-verified"
            f"   (parameterization {timing['parameterize_s']:.2f} s, re-verification {timing['reverify_s']:.2f} s)"
        )
    if out is not None:
        print(f"plan        {len(plan.segments)} segments, {plan.waypoints()} waypoints → {out}")
    if plan.failures:
        counts = ", ".join(f"{n}× {kind}" for kind, n in plan.failures.items())
        print(f"given up    {counts}")
    if plan.first_failure and plan.status == "no_solution":
        print(f"first       {plan.first_failure}")


def _print_wrist_load(cell: WorkCell, plan: Plan) -> None:
    from ..service import pipeline

    load = pipeline.wrist_load(cell, plan)
    arms = "   ".join(f"{a} {load.mean_nm[a]:.2f} N·m (cable {load.mean_cable_nm[a]:.2f})" for a in ("left", "right"))
    print(f"wrist load  mean while holding: {arms}   objective {plan.objective}")


def check_same_cell(source: str, cell: WorkCell) -> None:
    """A plan continues one planned in the same cell, its files as they were: else its joints mean something else."""
    from ..io.plan_file import read_plan

    digest = read_plan(source).cell.get("digest")
    if digest and digest != cell.digest:
        raise ConfigError(f"--after: {source} was planned in a cell whose files differ from {cell.config.source} (digest {digest[:12]}…)")


def run(args: argparse.Namespace) -> int:
    from ..io.plan_file import write_plan
    from ..service import pipeline
    from ..service.cells import CELLS

    positive("--time-limit", args.time_limit)
    positive("--seed", args.seed, integer=True)
    if args.seed is not None and args.seed > MAX_SEED:
        raise ConfigError(f"--seed: {args.seed} is out of range (at most {MAX_SEED})")
    check_bent_fraction(args.bent_fraction)
    positive("--speed", args.speed)
    out = output_file("--out", args.out)
    output_file("--html", args.html)
    output_dir("--plots", args.plots)
    task = load_task(args)
    cell = CELLS.get(args.cell or task.cell)
    if args.after:
        check_same_cell(args.after, cell)
    mode = "unconstrained" if args.unconstrained else "proposed"
    plan = pipeline.plan(cell, task, mode, args.seed, args.time_limit, args.planner, args.objective, args.physics_check).plan
    write_plan(plan, out)
    _print_summary(plan, out)
    if plan.segments:
        _print_wrist_load(cell, plan)
    if plan.physics:
        _print_physics_check(plan.physics)
    if plan.status == "no_solution" or (plan.physics and not plan.physics["accepted"]):
        return 1
    render(cell, [(plan.mode, plan)], args.html, args.plots, args.bent_fraction, args.speed)
    return 0


def _print_physics_check(physics: dict) -> None:
    for k, c in enumerate(physics["candidates"], 1):
        verdict = "accepted" if c["accepted"] else f"rejected: {c['rejected_for']}"
        print(f"physics {k:<3} seed {c['seed']}  {' → '.join(c['key_poses'])}: {verdict} (largest wrap {c['max_wrap_turns']:.2f} turns)")
    if not physics["accepted"]:
        print(f"physics     no candidate passed the replay ({len(physics['candidates'])} tried); the plan file holds the last")
    print(f"physics     replays took {physics['check_wall_s']:.1f} s")
