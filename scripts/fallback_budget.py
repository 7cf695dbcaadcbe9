"""How many motion checks the forward tree gets after a relaxed path that broke Γ_t or the twist limit
(``motion.search.FALLBACK_SHARE``): what such trees spend when they succeed and when they fail, and what the share
changes in whole plans.  Counts, not seconds, so the figures do not depend on the machine's load.

    python scripts/fallback_budget.py --seeds 0-19 --shares 1.0,0.2 [--report docs/performance.md]

For each cell's benchmarks and seeds it plans the proposed plan once per share (1.0: everything the relaxed search
left, release 0.12's rule), counting every OMPL search's motion checks by wrapping the search's ``run`` (the straight
and corner moves tried before a search, at most 125 edge checks a motion, are not counted), and reports

- per cell, the forward trees after a rejected relaxed path under the first share: how many succeeded, how many of
  those within each other share, the most checks one needed, how many failed and the checks they spent, and that
  spend's share of all the plans' search checks;
- per share: the plans' search checks in all, and how many plans equal the first share's (the same key poses, the
  same waypoints to 1e-12 rad), so a share that changes no plan is seen to;
- searches the clock stopped rather than the budget (a motion's time limit, 30 s by default): counts hold only if
  there are none.
"""

from __future__ import annotations

import argparse
import datetime
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tetherplan.bench.report import update_marked
from tetherplan.bench.sweep import parse_seed_list
from tetherplan.cell.config import DEFAULT_CONFIG_DIR
from tetherplan.cell.workcell import WorkCell
from tetherplan.errors import ConfigError
from tetherplan.io.task_file import task_for_goals
from tetherplan.motion import search
from tetherplan.regrasp.planner import plan_task

CELLS = {"dual_ur3": DEFAULT_CONFIG_DIR / "cells" / "dual_ur3.yaml", "baxter": DEFAULT_CONFIG_DIR / "cells" / "baxter.yaml"}
BENCHMARKS = ([1], [2], [3], [4], [5], [5, 2], [1, 3], [4, 3])


@dataclass
class Tally:
    """The searches of the plans planned under one share, in order: (kind, a path within the limits, checks used,
    the planner found a path at all), and the searches that stopped short of their checks without a path (the clock)."""

    searches: list[tuple[str, bool, int, bool]] = field(default_factory=list)
    clocked: int = 0
    plans: list = field(default_factory=list)
    names: list[str] = field(default_factory=list)  # "benchmark/seed" of each plan

    def fallbacks(self) -> list[tuple[bool, int]]:
        """(succeeded, checks) of each forward tree that followed a relaxed search whose path broke a limit."""
        out, previous = [], None
        for kind, ok, checks, found in self.searches:
            if kind == search.CARRIED and previous and previous[0] == search.REVALIDATED and previous[3] and not previous[1]:
                out.append((ok, checks))
            previous = (kind, ok, checks, found)
        return out

    def checks(self) -> int:
        return sum(s[2] for s in self.searches)


def counting(tally: Tally):
    """``_Query.run`` wrapped to record each search's kind, result and checks into ``tally``."""
    run = search._Query.run

    def wrapped(self, spec, evaluator, edges, kind, deadline=None):
        path, used, found = run(self, spec, evaluator, edges, kind, deadline)
        tally.searches.append((kind, path is not None, int(used), bool(found)))
        tally.clocked += int(not found and used < edges)
        return path, used, found

    return run, wrapped


def plan_all(cell: WorkCell, seeds: list[int], share: float) -> Tally:
    """Every benchmark's proposed plan for ``seeds`` with FALLBACK_SHARE at ``share``, its searches counted."""
    tally = Tally()
    original, wrapped = counting(tally)
    search._Query.run, before = wrapped, search.FALLBACK_SHARE
    search.FALLBACK_SHARE = share
    try:
        for goals in BENCHMARKS:
            task = task_for_goals(goals, cell.config.source)
            for seed in seeds:
                tally.plans.append(plan_task(task, "proposed", seed=seed, cell=cell))
                tally.names.append(f"{'+'.join(map(str, goals))}/{seed}")
    finally:
        search._Query.run, search.FALLBACK_SHARE = original, before
    return tally


def same_plan(a, b) -> bool:
    """The same outcome, key poses and every waypoint (1e-12 rad)."""
    if a.status != b.status or a.key_poses != b.key_poses or len(a.segments) != len(b.segments):
        return False
    return all(sa.q.shape == sb.q.shape and np.allclose(sa.q, sb.q, rtol=0.0, atol=1e-12) for sa, sb in zip(a.segments, b.segments))


def report(cell_name: str, tallies: dict[float, Tally], budget: int) -> tuple[list[str], list[str], list[str]]:
    """The cell's row of the spend table (under the first share), its rows of the per-share table, and a line
    naming the plans (benchmark/seed) each other share changes."""
    first_share, *others = tallies
    first = tallies[first_share]
    won = [c for ok, c in first.fallbacks() if ok]
    lost = [c for ok, c in first.fallbacks() if not ok]
    within = ", ".join(f"{sum(c <= share * budget for c in won)} within {share * budget:.0f}" for share in others) or "—"
    lines = [
        f"| {cell_name} | {len(first.plans)} | {len(won)} ({within}) | {max(won, default=0)} | {len(lost)} | "
        f"{np.mean(lost) if lost else 0:.0f} | {100 * sum(lost) / max(first.checks(), 1):.0f} % |"
    ]
    rows = []
    for share, tally in tallies.items():
        same = sum(same_plan(a, b) for a, b in zip(first.plans, tally.plans))
        ok = sum(p.status == "success" for p in tally.plans)
        given = "all that is left" if share == 1.0 else f"{share * budget:.0f} checks"
        rows.append(f"| {cell_name} | {share:g} ({given}) | {ok}/{len(tally.plans)} | {tally.checks()} | "
                    f"{tally.checks() / max(first.checks(), 1):.2f} | {same}/{len(tally.plans)} | {tally.clocked} |")  # fmt: skip
    changed = [
        f"- {cell_name}, share {share:g}: "
        + (", ".join(n for n, a, b in zip(first.names, first.plans, tallies[share].plans) if not same_plan(a, b)) or "none")
        for share in others
    ]
    return lines, rows, changed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", default="0-19", help="e.g. 0-19 or 1,2,3")
    parser.add_argument("--shares", default="1.0,0.2", help="FALLBACK_SHARE values; the first is the reference")
    parser.add_argument("--cells", default=",".join(CELLS), help=f"of {', '.join(CELLS)}")
    parser.add_argument("--report", type=Path, help="markdown file whose fallback-budget section is rewritten")
    args = parser.parse_args()
    try:
        seeds = parse_seed_list(args.seeds, "--seeds")
    except ConfigError as exc:
        parser.error(str(exc))
    try:
        shares = [float(s) for s in args.shares.split(",")]
    except ValueError:
        parser.error(f"--shares: {args.shares!r} is not a comma-separated list of numbers")
    if any(not 0.0 < s <= 1.0 for s in shares) or len(set(shares)) < len(shares):
        parser.error(f"--shares: {args.shares!r}: each share once, each in (0, 1]")
    names = args.cells.split(",")
    unknown = [c for c in names if c not in CELLS]
    if unknown or len(set(names)) < len(names):
        parser.error(f"--cells: {args.cells!r}: each of {', '.join(CELLS)} at most once")
    spend, effect, changes, clocked = [], [], [], 0
    for name in names:
        cell = WorkCell.from_file(CELLS[name])
        tallies = {share: plan_all(cell, seeds, share) for share in shares}
        clocked += sum(t.clocked for t in tallies.values())
        a, b, c = report(name, tallies, task_for_goals([1], cell.config.source).motion_edge_budget)
        spend += a
        effect += b
        changes += c
        print("\n".join(a + b + c), flush=True)
    command = f"python scripts/fallback_budget.py --seeds {args.seeds} --shares {args.shares} --cells {args.cells}"
    text = "\n".join([
        f"Generated by `{command}` on {datetime.date.today()}: the proposed plans of all 8 benchmarks, seeds {args.seeds}, "
        f"planned once per share; the OMPL searches' motion checks counted (not timed). Forward trees after a relaxed "
        f"path that broke Γ_t or the twist limit, with the first share ({shares[0]:g}):",
        "",
        "| cell | plans | trees that succeeded | most checks one needed | trees that failed | checks each (mean) | of all search checks |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
        *spend,
        "",
        "Per share: the plans that succeeded, their search checks in all, against the first share, the plans equal to "
        "the first share's (key poses and every waypoint), and the searches the clock stopped before their checks ran out "
        f"({'none: the counts do not depend on the machine' if not clocked else 'some: those counts depend on the machine'}):",
        "",
        "| cell | share of the budget | success | search checks | ratio | same plan | stopped by the clock |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: |",
        *effect,
        "",
        "The plans (benchmark/seed) that differ from the first share's:",
        "",
        *changes,
        "",
    ])  # fmt: skip
    if args.report:
        update_marked(args.report, text, "fallback-budget")
        print(f"updated {args.report}")


if __name__ == "__main__":
    main()
