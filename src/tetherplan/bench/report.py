"""Tables and the markdown report of a benchmark sweep, from its result rows."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..files.disk import write_atomic
from ..model.plan import STATUSES, SYMBOLS
from .paper import PAPER_TABLE1, PAPER_TABLE2
from .rows import BenchRow
from .runner import HELD_KINDS
from .targets import target_checks


def planners_of(rows: list[BenchRow]) -> list[str]:
    return list(dict.fromkeys(r.get("planner", "") for r in rows))


def primary(rows: list[BenchRow]) -> list[BenchRow]:
    """The rows of the sweep's first planner: what Tables 1 and 2 report."""
    first = planners_of(rows)[:1]
    return [r for r in rows if r.get("planner", "") in first]


def _groups(rows: list[BenchRow]) -> dict:
    out = {}
    for r in rows:
        out.setdefault((r["benchmark"], r["mode"]), []).append(r)
    return out


def table1(rows: list[BenchRow]) -> str:
    rows = primary(rows)
    head = f"{'benchmark':<10}{'mode':<19}{'':>4}{'success':>9}{'median s':>10}{'p90 s':>8}   {'×':>5}{'*':>5}{'×/*':>5}{'⊗':>5}"
    lines = [head, "-" * len(head)]
    for (bench, mode), s in _stats(rows).items():
        r = s["rates"]
        lines.append(
            f"{bench.replace(',', '+'):<10}{mode:<19}{s['symbol']:>4}{s['success']:>9.0%}{s['median']:>10.2f}{s['p90']:>8.2f}   "
            f"{r['bending']:>5.0%}{r['entanglement']:>5.0%}{r['bending+entanglement']:>5.0%}{r['no_solution']:>5.0%}"
        )
    return "\n".join(lines)


def table2(rows: list[BenchRow]) -> str:
    rows = primary(rows)
    head = f"{'benchmark':<10}{'mode':<19}{'total right':>12}{'total left':>11}{'cable right':>12}{'cable left':>11}{'max right':>10}{'max left':>9}  [N·m]"
    lines = [head, "-" * len(head)]
    for (bench, mode), rs in _groups(rows).items():
        ok = [r for r in rs if r["status"] != "no_solution"]
        if not ok:
            continue
        m = _mean_of(ok, "mean_torque_{}_nm")
        c = _mean_of(ok, "mean_cable_torque_{}_nm")
        x = _mean_of(ok, "max_torque_{}_nm")
        lines.append(
            f"{bench.replace(',', '+'):<10}{mode:<19}{m['right']:>12.2f}{m['left']:>11.2f}{c['right']:>12.2f}{c['left']:>11.2f}"
            f"{x['right']:>10.2f}{x['left']:>9.2f}"
        )
    return "\n".join(lines)


def ratio_summary(rows: list[BenchRow]) -> str:
    rows = primary(rows)
    lines = []
    groups = _groups(rows)
    for bench in dict.fromkeys(r["benchmark"] for r in rows):
        p = [r["planning_time_s"] for r in groups.get((bench, "proposed"), []) if r["status"] != "no_solution"]
        u = [r["planning_time_s"] for r in groups.get((bench, "unconstrained"), []) if r["status"] != "no_solution"]
        if p and u:
            lines.append(f"{bench.replace(',', '+'):<10}proposed/unconstrained median time {np.median(p) / np.median(u):.2f}")
    return "\n".join(lines)


def _stats(rows: list[BenchRow]) -> dict:
    out = {}
    for (bench, mode), rs in _groups(rows).items():
        counts = Counter(r["status"] for r in rs)
        solved = [r for r in rs if r["status"] != "no_solution"]
        times = [r["planning_time_s"] for r in solved] or [float("nan")]
        majority = max(STATUSES, key=lambda s: (counts[s], -STATUSES.index(s)))
        out[(bench, mode)] = {
            "symbol": SYMBOLS[majority],
            "success": counts["success"] / len(rs),
            "median": float(np.median(times)),
            "p90": float(np.percentile(times, 90)),
            "rates": {s: counts[s] / len(rs) for s in STATUSES},
            "torque": _mean_of(solved, "mean_torque_{}_nm"),
            "cable": _mean_of(solved, "mean_cable_torque_{}_nm"),
            "held": {k: sum(r.get(f"held_{k}", 0) for r in rs) for k in HELD_KINDS},
            "duration": _median(solved, "duration_s"),
            "timing_s": float(np.median([r["parameterize_s"] + r["reverify_s"] for r in solved])) if solved else float("nan"),
            "timing_share": _median(solved, "timing_share"),
            "repaired": sum(r.get("repaired_segments", 0) for r in solved),
            "stopping": sum(r.get("stopping_segments", 0) for r in solved),
            "replanned": sum(r.get("replanned_segments", 0) for r in solved),
            "samples": sum(r.get("samples", 0) for r in solved),
            "check_passed": sum(bool(r.get("check_agrees")) for r in solved),
            "solved": len(solved),
            "contact_plans": sum(r.get("cable_collisions", 0) > 0 for r in rs) / len(rs),
            "contact_waypoints": sum(r.get("cable_collisions", 0) for r in rs)
            / max(sum(r.get("waypoints", 0) + (r.get("samples", 0) or 0) for r in rs), 1),
            "n": len(rs),
        }
    return out


def _median(rows: list[BenchRow], key: str) -> float:
    values = [r[key] for r in rows if key in r and np.isfinite(r[key])]
    return float(np.median(values)) if values else float("nan")


def _mean_of(rows: list[BenchRow], key: str) -> dict[str, float]:
    return {a: float(np.mean([r[key.format(a)] for r in rows])) if rows else float("nan") for a in ("right", "left")}


def markdown_report(rows: list[BenchRow], meta: dict, command: str, with_paper: bool = True) -> str:
    """The bench section; ``with_paper``: the paper's values beside (its benchmarks are the dual UR3's)."""
    every = rows
    rows = primary(rows)
    st = _stats(rows)
    benches = list(dict.fromkeys(r["benchmark"] for r in rows))
    name = lambda b: b.replace(",", "+")
    lines = [
        f"Generated by `{command}` on {meta['date']} ({meta['cpu']}; {meta['jobs'] or 'all'} worker processes; "
        f"OMPL {meta['ompl']}). Grasp and key-pose databases were built first in {meta.get('database_build_s', 0):.1f} s, "
        "not counted in planning times.",
        "",
        "### Table 1: success and planning time",
        "",
        "Symbol of the majority outcome over the seeds, success rate, median and 90th-percentile planning time; "
        "the paper's symbol and time (one run each, 2020 hardware) beside.",
        "",
        "| benchmark | proposed | success | median s | p90 s | paper | unconstrained | success | median s | p90 s | paper | time ratio |",
        "| --- | :---: | ---: | ---: | ---: | --- | :---: | ---: | ---: | ---: | --- | ---: |",
    ]
    for b in benches:
        p, u = st.get((b, "proposed")), st.get((b, "unconstrained"))
        pp, pu = PAPER_TABLE1.get(b, (("", None), ("", None))) if with_paper else (("—", None), ("—", None))
        cell = lambda s: "—" if s is None else f"{s['symbol']} | {s['success']:.0%} | {s['median']:.2f} | {s['p90']:.2f}"
        paper = lambda x: f"{x[0]} {{{x[1]:.2f}}}" if x[1] is not None else x[0]
        ratio = f"{p['median'] / u['median']:.2f}" if p and u else "—"
        lines.append(f"| {name(b)} | {cell(p)} | {paper(pp)} | {cell(u)} | {paper(pu)} | {ratio} |")
    lines += ["", "Failure kinds (share of runs): × bending, * entanglement, ×/* both, ⊗ no solution in time.", ""]
    lines += ["| benchmark | mode | × | * | ×/* | ⊗ |", "| --- | --- | ---: | ---: | ---: | ---: |"]
    rates = lambda r: f"{r['bending']:.0%} | {r['entanglement']:.0%} | {r['bending+entanglement']:.0%} | {r['no_solution']:.0%}"
    lines += mode_rows(st, benches, modes_of(rows), lambda s: rates(s["rates"]))
    lines += twist_markdown(rows, benches, modes_of(rows))
    lines += table2_markdown(st, benches, modes_of(rows), with_paper)
    lines += search_markdown(st, benches, modes_of(rows))
    lines += trajectory_markdown(st, benches, modes_of(rows))
    lines += planner_section(every)
    peak = max((r.get("peak_rss_mb", 0.0) for r in every), default=0.0)
    lines += ["", f"Peak resident memory of a bench worker over the sweep: {peak:.0f} MB (`peak_rss_mb` in results.csv)."]
    lines += ["", "### Targets", ""] + [f"- {line}" for line in target_checks(st, benches, rows)]
    return "\n".join(lines) + "\n"


def mode_rows(
    st: dict, benches: list[str], modes: list[str], cells: Callable[[dict], str], keep: Callable[[dict], object] = bool
) -> list[str]:
    """One table row per benchmark and mode that has statistics (and passes ``keep``): the two
    key columns, then ``cells`` of the statistics."""
    rows = []
    for b in benches:
        for mode in modes:
            s = st.get((b, mode))
            if s and keep(s):
                rows.append(f"| {b.replace(',', '+')} | {mode} | {cells(s)} |")
    return rows


def twist_markdown(rows: list[BenchRow], benches: list[str], modes: list[str]) -> list[str]:
    """The tool's largest net turn about its own axis over each plan (the twist it leaves in the cable), in turns:
    median and largest over the plans of a benchmark and mode (rows from before the twist was measured: none)."""
    turns: dict = {}
    for r in rows:
        if r.get("max_twist_deg") is not None and r["status"] != "no_solution":
            turns.setdefault((r["benchmark"], r["mode"]), []).append(r["max_twist_deg"] / 360.0)
    if not turns:
        return []
    lines = [
        "",
        "The tool's twist: its largest net turn about its own axis over a plan (the twist it leaves in the cable; "
        "the proposed planner keeps it within `constraints.twist.max_deg`, 150° = 0.42 turns), in turns.",
        "",
    ]
    lines += ["| benchmark | mode | median | largest |", "| --- | --- | ---: | ---: |"]
    st = {k: {"median": float(np.median(v)), "largest": max(v)} for k, v in turns.items()}
    return lines + mode_rows(st, benches, modes, lambda x: f"{x['median']:.2f} | {x['largest']:.2f}")


def modes_of(rows: list[BenchRow]) -> list[str]:
    return list(dict.fromkeys(r["mode"] for r in rows))


def table2_markdown(st: dict, benches: list[str], modes: list[str], with_paper: bool = True) -> list[str]:
    """Table 2: mean wrist load per arm, total (what a wrist sensor reads) and the cable's share."""
    lines = [
        "",
        "### Table 2: mean wrist load [right, left] in N·m",
        "",
        "Simulated static load at the holding arm's flange (`docs/method.md`): *total* = the taut, heavy cable's pull "
        "(10 N at the balancer) where it leaves the strain relief, the stiff cable's moment where the strain relief clamps "
        "it, and the tool's weight at its centre of mass, what the paper's wrist force/torque sensor reads; *cable* = the "
        "cable's share alone. Time-weighted over the time one arm alone holds the tool, mean over the "
        "solved seeds. `proposed` chooses grasps by the `low_torque` objective; `proposed-shortest` is the ablation with "
        "the constraints but random shortest chains, as the paper. The paper's values (real robot) beside.",
        "",
        "| benchmark | " + " | ".join(f"{m} total | {m} cable" for m in modes) + " | paper proposed | paper unconstrained |",
        "| --- | " + " | ".join("---: | ---:" for _ in modes) + " | --- | --- |",
    ]
    pair = lambda d: f"[{d['right']:.2f}, {d['left']:.2f}]"
    for b in benches:
        cells = []
        for m in modes:
            s = st.get((b, m))
            cells.append("— | —" if s is None else f"{pair(s['torque'])} | {pair(s['cable'])}")
        values = PAPER_TABLE2.get(b) if with_paper else None
        pp = f"[{values[0][0]:.2f}, {values[0][1]:.2f}]" if values else "—"
        pu = f"[{values[1][0]:.2f}, {values[1][1]:.2f}]" if values else "—"
        lines.append(f"| {b.replace(',', '+')} | " + " | ".join(cells) + f" | {pp} | {pu} |")
    return lines


def search_markdown(st: dict, benches: list[str], modes: list[str]) -> list[str]:
    """How the held-tool transfers were found, per benchmark and mode."""
    lines = [
        "",
        "### How the held-tool transfers were found, and where the cable touches",
        "",
        "Share of the transfers (tool in hand, between key poses): the straight joint move; two straight moves through "
        "one corner of the joint box (some joints first, then the rest); a forward RRT carrying Γ on its edges; the bidirectional search with Γ relaxed, re-validated from the start; a search with nothing to carry "
        "(the unconstrained planner). *Cable contact*: the share of plans, and of all states (waypoints and trajectory samples), where the straight cable "
        "passes through the robot, the tool or the table (`tetherplan check` counts them; a real cable would drape there).",
        "",
        "| benchmark | mode | transfers | straight | corner | carried | relaxed+revalidated | searched | cable contact: plans | states |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]

    def row(s: dict) -> str:
        held = s["held"]
        n = max(sum(held.values()), 1)
        shares = " | ".join(f"{held[k] / n:.0%}" for k in HELD_KINDS)
        return f"{sum(held.values())} | {shares} | {s['contact_plans']:.0%} | {s['contact_waypoints']:.0%}"

    return lines + mode_rows(st, benches, modes, row)


def trajectory_markdown(st: dict, benches: list[str], modes: list[str]) -> list[str]:
    """Executed durations and what timing them cost, per benchmark and mode (solved plans)."""
    lines = [
        "",
        "### Trajectories",
        "",
        "Median planning time and executed duration (the time-parameterized trajectory, joint limits at the "
        "scene's speed scale); median time spent on parameterization plus re-verification of the samples, and "
        "its median share of each plan's planning time (which includes it); segments that needed a closer fit than the first tried, and "
        "those run along the polyline with a stop at every corner; transit and home motions planned again with "
        "edges checked 5x finer because their samples found a collision between two waypoints; samples "
        "re-verified; plans `check` passes.",
        "",
        "| benchmark | mode | planning s | executed s | timing s | timing share | closer fit | stops | re-planned | samples | check |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    row = lambda x: (
        f"{x['median']:.2f} | {x['duration']:.1f} | {x['timing_s']:.3f} | {x['timing_share']:.0%} "
        f"| {x['repaired']} | {x['stopping']} | {x['replanned']} | {x['samples']} | {x['check_passed']}/{x['solved']}"
    )
    return lines + mode_rows(st, benches, modes, row, keep=lambda x: x["solved"])


def planner_table(rows: list[BenchRow]) -> str:
    """Per benchmark and planner (proposed mode): success, median time, how held motions were found."""
    head = f"{'benchmark':<10}{'planner':<17}{'success':>9}{'median s':>10}{'straight':>10}{'corner':>8}{'carried':>9}{'relaxed+reval':>15}"
    lines = [head, "-" * len(head)]
    for row in _planner_rows(rows):
        lines.append(
            f"{row['bench']:<10}{row['planner']:<17}{row['success']:>9.0%}{row['median']:>10.2f}"
            f"{row['straight']:>10.0%}{row['corner']:>8.0%}{row['carried']:>9.0%}{row['revalidated']:>15.0%}"
        )
    return "\n".join(lines)


def _planner_rows(rows: list[BenchRow]) -> list[dict]:
    out = []
    benches = list(dict.fromkeys(r["benchmark"] for r in rows))
    for bench in benches:
        for planner in planners_of(rows):
            rs = [r for r in rows if r["benchmark"] == bench and r.get("planner", "") == planner and r["mode"] == "proposed"]
            if not rs:
                continue
            solved = [r["planning_time_s"] for r in rs if r["status"] != "no_solution"]
            held = {k: sum(r.get(f"held_{k}", 0) for r in rs) for k in HELD_KINDS if k != "searched"}  # proposed mode: Γ is on
            total = max(sum(held.values()), 1)
            out.append(
                {
                    "bench": bench.replace(",", "+"),
                    "planner": planner,
                    "success": sum(r["status"] == "success" for r in rs) / len(rs),
                    "median": float(np.median(solved)) if solved else float("nan"),
                    **{k: v / total for k, v in held.items()},
                }
            )
    return out


def planner_markdown(rows: list[BenchRow], meta: dict, command: str) -> str:
    """The report of a sweep over several planners: its planner comparison alone."""
    head = (
        f"Generated by `{command}` on {meta['date']} ({meta['cpu']}; OMPL {meta['ompl']}), {meta['seeds']} seeds per benchmark and planner."
    )
    return "\n".join([head, *planner_section(rows)]) + "\n"


def planner_section(rows: list[BenchRow]) -> list[str]:
    """The markdown planner comparison, when the sweep ran more than one planner."""
    if len(planners_of(rows)) < 2:
        return []
    lines = [
        "",
        "### Planner comparison (proposed mode)",
        "",
        "Every motion search of the task with the planner named; held-tool transfers found by the straight move, "
        "through one corner of the joint box, by a forward tree carrying Γ, or by a relaxed search whose path was "
        "re-validated from the start (share of transfers).",
        "",
        "| benchmark | planner | success | median s | straight | corner | carried | relaxed+revalidated |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in _planner_rows(rows):
        lines.append(
            f"| {r['bench']} | {r['planner']} | {r['success']:.0%} | {r['median']:.2f} | {r['straight']:.0%} | {r['corner']:.0%} | {r['carried']:.0%} | {r['revalidated']:.0%} |"
        )
    return lines


def update_marked(path: Path, text: str, tag: str) -> None:
    """Replace the text between ``<!-- tag:begin -->`` and ``<!-- tag:end -->`` (appended if absent)."""
    begin, end = f"<!-- {tag}:begin -->", f"<!-- {tag}:end -->"
    block = f"{begin}\n{text}{end}"
    old = path.read_text() if path.exists() else ""
    if begin in old and end in old:
        new = old[: old.index(begin)] + block + old[old.index(end) + len(end) :]
    else:
        new = old + ("\n" if old and not old.endswith("\n") else "") + block + "\n"
    write_atomic(path, new)
