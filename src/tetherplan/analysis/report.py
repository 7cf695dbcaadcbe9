"""Tables and the markdown report of a benchmark sweep, from its result rows."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..defaults import CABLE_PROBE_M as PROBE_M
from ..defaults import UPPER_CABLE_FROM_M
from ..io.files import write_atomic
from ..io.plan_file import STATUSES, SYMBOLS
from .paper import PAPER_TABLE1, PAPER_TABLE2
from .runner import HELD_KINDS, PHYSICS_CHECKED


def planners_of(rows: list[dict]) -> list[str]:
    return list(dict.fromkeys(r.get("planner", "") for r in rows))


def primary(rows: list[dict]) -> list[dict]:
    """The rows of the sweep's first planner: what Tables 1 and 2 report."""
    first = planners_of(rows)[:1]
    return [r for r in rows if r.get("planner", "") in first]


def _groups(rows: list[dict]) -> dict:
    out = {}
    for r in rows:
        out.setdefault((r["benchmark"], r["mode"]), []).append(r)
    return out


def table1(rows: list[dict]) -> str:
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


def table2(rows: list[dict]) -> str:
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


def ratio_summary(rows: list[dict]) -> str:
    rows = primary(rows)
    lines = []
    groups = _groups(rows)
    for bench in dict.fromkeys(r["benchmark"] for r in rows):
        p = [r["planning_time_s"] for r in groups.get((bench, "proposed"), []) if r["status"] != "no_solution"]
        u = [r["planning_time_s"] for r in groups.get((bench, "unconstrained"), []) if r["status"] != "no_solution"]
        if p and u:
            lines.append(f"{bench.replace(',', '+'):<10}proposed/unconstrained median time {np.median(p) / np.median(u):.2f}")
    return "\n".join(lines)


def _stats(rows: list[dict]) -> dict:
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


def _median(rows: list[dict], key: str) -> float:
    values = [r[key] for r in rows if key in r and np.isfinite(r[key])]
    return float(np.median(values)) if values else float("nan")


def _mean_of(rows: list[dict], key: str) -> dict[str, float]:
    return {a: float(np.mean([r[key.format(a)] for r in rows])) if rows else float("nan") for a in ("right", "left")}


def markdown_report(rows: list[dict], meta: dict, command: str, with_paper: bool = True) -> str:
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


def modes_of(rows: list[dict]) -> list[str]:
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


def target_checks(st: dict, benches: list[str], rows: list[dict] | None = None) -> list[str]:
    mark = lambda ok: "met" if ok else "**missed**"
    out = []
    succ = [st[(b, "proposed")]["success"] for b in benches if (b, "proposed") in st]
    out.append(f"proposed success ≥ 95 % on every benchmark: {mark(min(succ) >= 0.95)} (lowest {min(succ):.0%})")
    for two in (False, True):
        group = [b for b in benches if ("," in b) == two and (b, "proposed") in st]
        if group:
            worst = max(st[(b, "proposed")]["median"] for b in group)
            limit = 2.0 if two else 1.0
            out.append(
                f"median proposed time ≤ {limit:g} s per {'two' if two else 'single'}-goal benchmark: {mark(worst <= limit)} (worst {worst:.2f} s)"
            )
    ratios = [
        st[(b, "proposed")]["median"] / st[(b, "unconstrained")]["median"]
        for b in benches
        if (b, "proposed") in st and (b, "unconstrained") in st
    ]
    if ratios:
        under = sum(r <= 1.5 for r in ratios)
        need = min(6, len(ratios))
        out.append(
            f"proposed/unconstrained median time ≤ 1.5 on ≥ {need} of {len(ratios)} benchmarks: {mark(under >= need)} "
            f"({under} of {len(ratios)}; worst {max(ratios):.2f})"
        )
        viol = [1 - st[(b, "unconstrained")]["success"] for b in benches if (b, "unconstrained") in st]
        out.append(f"unconstrained violation rate: {min(viol):.0%} to {max(viol):.0%} of runs per benchmark")
        for share in ("torque", "cable"):
            both = [
                all(st[(b, "proposed")][share][a] < st[(b, "unconstrained")][share][a] for a in ("right", "left"))
                for b in benches
                if (b, "unconstrained") in st and (b, "proposed") in st
            ]
            what = "total wrist load" if share == "torque" else "cable-only wrist load"
            out.append(
                f"proposed mean {what} below unconstrained on both arms in ≥ 7 of 8 benchmarks: "
                f"{mark(sum(both) >= min(7, len(both)))} ({sum(both)} of {len(both)})"
            )
    solved = [x for x in st.values() if x["solved"]]
    if solved:
        passed, total = sum(x["check_passed"] for x in solved), sum(x["solved"] for x in solved)
        out.append(
            f"every timed sample within the limits and re-verified, 0 failures of `check`: {mark(passed == total)} ({passed} of {total} plans)"
        )
        for mode in dict.fromkeys(m for (_, m) in st):
            shares = [x["timing_share"] for (b, m), x in st.items() if m == mode and x["solved"]]
            plans = [r["timing_share"] for r in rows or [] if r["mode"] == mode and np.isfinite(r.get("timing_share", np.nan))]
            if shares and plans:
                median = float(np.median(plans))
                out.append(
                    f"parameterization + re-verification ≤ 25 % of the planning time, {mode}: {mark(median <= 0.25)} "
                    f"(median over its {len(plans)} plans {median:.0%}; per benchmark {min(shares):.0%}–{max(shares):.0%})"
                )
        every = [r["timing_share"] for r in rows or [] if np.isfinite(r.get("timing_share", np.nan))]
        if every:
            median = float(np.median(every))
            out.append(
                f"parameterization + re-verification ≤ 25 % of the planning time, every plan of the sweep: {mark(median <= 0.25)} "
                f"(median over {len(every)} plans {median:.0%})"
            )
    ablation = [
        all(st[(b, "proposed")]["torque"][a] < st[(b, "proposed-shortest")]["torque"][a] for a in ("right", "left"))
        for b in benches
        if (b, "proposed-shortest") in st and (b, "proposed") in st
    ]
    if ablation:
        out.append(f"low_torque below the shortest-chain ablation on both arms (total): {sum(ablation)} of {len(ablation)} benchmarks")
    return out


def planner_table(rows: list[dict]) -> str:
    """Per benchmark and planner (proposed mode): success, median time, how held motions were found."""
    head = f"{'benchmark':<10}{'planner':<17}{'success':>9}{'median s':>10}{'straight':>10}{'corner':>8}{'carried':>9}{'relaxed+reval':>15}"
    lines = [head, "-" * len(head)]
    for row in _planner_rows(rows):
        lines.append(
            f"{row['bench']:<10}{row['planner']:<17}{row['success']:>9.0%}{row['median']:>10.2f}"
            f"{row['straight']:>10.0%}{row['corner']:>8.0%}{row['carried']:>9.0%}{row['revalidated']:>15.0%}"
        )
    return "\n".join(lines)


def _planner_rows(rows: list[dict]) -> list[dict]:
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


def planner_markdown(rows: list[dict], meta: dict, command: str) -> str:
    """The report of a sweep over several planners: its planner comparison alone."""
    head = (
        f"Generated by `{command}` on {meta['date']} ({meta['cpu']}; OMPL {meta['ompl']}), {meta['seeds']} seeds per benchmark and planner."
    )
    return "\n".join([head, *planner_section(rows)]) + "\n"


def planner_section(rows: list[dict]) -> list[str]:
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


def _physics_stats(rows: list[dict]) -> dict:
    out = {}
    for (bench, mode), rs in _groups(rows).items():
        rs = [r for r in rs if "phys_wrapped" in r]
        if not rs:
            continue
        mean = lambda key, rs=rs: float(np.mean([r[key] for r in rs]))
        share = lambda test, rs=rs: sum(bool(test(r)) for r in rs) / len(rs)
        links: dict[str, float] = {}
        for r in rs:
            for link, t in r.get("phys_contact_links", {}).items():
                links[link] = links.get(link, 0.0) + t / len(rs)
        out[(bench, mode)] = {
            "n": len(rs),
            "torque": {a: mean(f"phys_torque_{a}_nm") for a in ("right", "left")},
            "static": {a: mean(f"phys_static_torque_{a}_nm") for a in ("right", "left")},
            "contact_share": share(lambda r: r["phys_contact_s"] > 0),
            "upper_share": share(lambda r: r["phys_upper_contact_s"] > 0),
            "tool_share": share(lambda r: r["phys_tool_contact_s"] > 0),
            "contact_s": mean("phys_contact_s"),
            "wrap_share": share(lambda r: r["phys_wrapped"]),
            # Clean: what the physics check accepts (rows from before it judged the balancer: no contact and no wrap).
            "clean_share": share(
                lambda r: not r["phys_rejected_for"] if "phys_rejected_for" in r else r["phys_contact_s"] == 0 and not r["phys_wrapped"]
            ),
            "accident_share": share(lambda r: r.get("phys_accident")),
            "balancer_share": share(lambda r: r.get("phys_stop_s", 0) > 0 or r.get("phys_housing_contact_s", 0) > 0),
            "wrap": max(r["phys_max_wrap_turns"] for r in rs),
            "twist": max((r["phys_max_twist_turns"] for r in rs if "phys_max_twist_turns" in r), default=np.nan),
            "links": dict(sorted(links.items(), key=lambda kv: -kv[1])),
            "rtf": float(np.median([r["phys_real_time_factor"] for r in rs])),
            "planning": float(np.median([r["planning_time_s"] for r in rs])),
            "candidates": [r["phys_candidates"] for r in rs if "phys_candidates" in r],
            "check_s": float(np.median([r.get("phys_check_s", 0.0) for r in rs])),
            "closest": _closest(rs),
        }
    return out


def _closest(rows: list[dict]) -> dict | None:
    """The cable's closest approach to the robot per plan (inf: no link within the replay's probe), all of it and
    beyond its first 0.3 m: median and least over the plans, and the link closest most often; None for rows of
    a replay that did not measure it (nan beyond 0.3 m for rows from before that was measured)."""
    if not all("phys_min_distance_m" in r for r in rows):
        return None
    d, upper = ([_gap(r, key) for r in rows] for key in ("phys_min_distance_m", "phys_upper_min_distance_m"))
    links = Counter(r["phys_closest_link"] for r in rows if r["phys_closest_link"])
    return {
        "median": float(np.median(d)),
        "least": min(d),
        "link": links.most_common(1)[0][0] if links else None,
        "upper_median": float(np.median(upper)),
        "upper_least": float(np.min(upper)),
    }


def _gap(row: dict, key: str) -> float:
    if key not in row:
        return np.nan  # a row from before the replay measured it
    return np.inf if row[key] is None else row[key]  # None: no link within the probe's reach


def _cm(x: float) -> str:
    if np.isnan(x):
        return "—"
    if not np.isfinite(x):
        return f"> {100 * PROBE_M:.0f}"
    text = f"{100 * x:.1f}"
    return "0.0" if text == "-0.0" else text  # a touch, not "-0.0"


def physics_table(rows: list[dict]) -> str:
    st = _physics_stats(primary(rows))
    lines = [
        f"{'benchmark':<9} {'mode':<18} {'phys R':>7} {'static R':>8} {'phys L':>7} {'static L':>8} {'contact':>8} {'wrap':>6} {'clean':>6} {'×rt':>5}"
    ]
    for (b, mode), x in st.items():
        lines.append(
            f"{b.replace(',', '+'):<9} {mode:<18} {x['torque']['right']:7.2f} {x['static']['right']:8.2f} {x['torque']['left']:7.2f} "
            f"{x['static']['left']:8.2f} {x['contact_share']:8.0%} {x['wrap_share']:6.0%} {x['clean_share']:6.0%} {x['rtf']:5.1f}"
        )
    return "\n".join(lines)


def _physics_verdicts(st: dict) -> list[str]:
    benches = list(dict.fromkeys(b for b, _ in st))
    pairs = [(b, a) for b in benches if (b, "proposed") in st for a in ("right", "left") if st[(b, "proposed")]["static"][a] > 0]
    close = [abs(st[(b, "proposed")]["torque"][a] / st[(b, "proposed")]["static"][a] - 1) <= 0.15 for b, a in pairs]
    compared = [b for b in benches if (b, "proposed") in st and (b, "unconstrained") in st]
    lower = [
        b for b in compared if all(st[(b, "proposed")]["torque"][a] < st[(b, "unconstrained")]["torque"][a] for a in ("right", "left"))
    ]
    clean = [b for b in benches if (b, "proposed") in st and st[(b, "proposed")]["clean_share"] >= 0.95]
    checked = [b for b in benches if (b, PHYSICS_CHECKED) in st]
    loop = []
    if checked:
        xs = [st[(b, PHYSICS_CHECKED)] for b in checked]
        extra = [x["planning"] + x["check_s"] - st[(b, "proposed")]["planning"] for b, x in zip(checked, xs) if (b, "proposed") in st]
        counts = [c for x in xs for c in x["candidates"]]
        loop = [
            f"- {PHYSICS_CHECKED} plans clean in 100 % of plans: {sum(x['clean_share'] == 1.0 for x in xs)} of {len(xs)} benchmarks; "
            f"candidates replayed per plan: median {np.median(counts):.0f}, most {max(counts)}; extra time per plan over proposed "
            f"(re-planning and replays, median per benchmark): {min(extra, default=0):.1f}–{max(extra, default=0):.1f} s"
        ]
    return loop + [
        f"- proposed plans clean (what the physics check accepts: no contact, no wrap ≥ ½ turn, no stop, tension, housing or "
        f"accident) in ≥ 95 % of plans: {len(clean)} of {sum((b, 'proposed') in st for b in benches)} benchmarks",
        f"- proposed plans with an accident or on a stop or the housing: {_shares(st, 'proposed', 'accident_share')} accidents, "
        f"{_shares(st, 'proposed', 'balancer_share')} stop or housing",
        f"- the largest twist of a proposed plan's cable (the tool's net turns about its axis, target < ½): "
        f"{max((x['twist'] for (_, m), x in st.items() if m == 'proposed'), default=np.nan):.2f} turns",
        f"- unconstrained plans ending in an accident: {_shares(st, 'unconstrained', 'accident_share')}",
        f"- physics wrist torque within 15 % of the static model's on proposed plans: {sum(close)} of {len(close)} benchmark-arm pairs",
        f"- proposed below unconstrained on both wrists (physics): {len(lower)} of {len(compared)} benchmarks",
    ]


def _shares(st: dict, mode: str, key: str) -> str:
    """A share over a mode's benchmarks, as 'lowest–highest per benchmark'."""
    xs = [x[key] for (_, m), x in st.items() if m == mode]
    return f"{min(xs):.0%}–{max(xs):.0%} per benchmark" if xs else "—"


def physics_markdown(rows: list[dict], meta: dict, command: str) -> str:
    """The physics section of docs/results.md: Table 2 from MuJoCo and the entanglement table."""
    st = _physics_stats(primary(rows))
    name = lambda b: b.replace(",", "+")
    lines = [
        f"Generated by `{command}` on {meta['date']} ({meta['cpu']}); every plan replayed in MuJoCo "
        "(`tetherplan simulate`, `docs/method.md`: the whole cable a colliding rod through the balancer's eyelet).",
        "",
        "#### Table 2 from physics: mean wrist torque while one arm holds the tool [N·m]",
        "",
        "The force/torque sensor at each flange in MuJoCo (the tool's weight and the real cable's pull) beside the "
        "static model's value on the same samples (the heavy cable's pull at the strain relief's end and the stiff cable's moment "
        "where the strain relief clamps it); ratio physics / static. "
        "Handovers, while both grippers hold the tool, are left out of both. ⊘: the share of replays that ended in an "
        "accident (a squeeze or a protective stop, the cable pulled onto the reel's stop, the housing hit: `docs/method.md`); "
        "their means cover the run up to it.",
        "",
        "| benchmark | mode | ⊘ accident | right: physics | static | ratio | left: physics | static | ratio |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    ratio = lambda p, s: f"{p / s:.2f}" if s > 0 else "—"
    for (b, mode), x in st.items():
        t, s = x["torque"], x["static"]
        lines.append(
            f"| {name(b)} | {mode} | {x['accident_share']:.0%} | {t['right']:.2f} | {s['right']:.2f} | {ratio(t['right'], s['right'])} "
            f"| {t['left']:.2f} | {s['left']:.2f} | {ratio(t['left'], s['left'])} |"
        )
    lines += [
        "",
        "#### Entanglement from physics",
        "",
        "Share of plans in which the cable (beyond its strain relief) touches a robot link — anywhere, and beyond its "
        f"first {UPPER_CABLE_FROM_M:g} m (where release 0.8's replay had a straight tendon) —, touches the tool, wraps a link "
        "at least ½ turn (Gauss linking integral with the link's segment), and is clean (what the physics check accepts); "
        "mean contact time, the largest wrap and twist (the tool's net turns about its own axis), the links touched most (mean seconds a plan) and the replay's median "
        "speed (simulated seconds per wall-clock second, one core). Closest: the cable's least distance to any robot "
        "link over a plan (negative: pressed into it), median and least over the plans, and the link that is closest "
        f"most often; the same for the cable beyond its first {UPPER_CABLE_FROM_M:g} m; the replay measures it out to "
        f"{100 * PROBE_M:.0f} cm.",
        "",
        f"| benchmark | mode | plans | contact | beyond {UPPER_CABLE_FROM_M:g} m | tool | wrap ≥ ½ | clean | contact s | max wrap "
        f"| max twist | most touched | closest cm: median | least | link | closest beyond {UPPER_CABLE_FROM_M:g} m: median | least | × real time |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: | --- | ---: | ---: | ---: |",
    ]
    for (b, mode), x in st.items():
        top = ", ".join(f"{k} {v:.1f}" for k, v in list(x["links"].items())[:3]) or "—"
        c = x["closest"]
        closest = (
            f"{_cm(c['median'])} | {_cm(c['least'])} | {c['link'] or '—'} | {_cm(c['upper_median'])} | {_cm(c['upper_least'])}"
            if c
            else "— | — | — | — | —"
        )
        lines.append(
            f"| {name(b)} | {mode} | {x['n']} | {x['contact_share']:.0%} | {x['upper_share']:.0%} | {x['tool_share']:.0%} "
            f"| {x['wrap_share']:.0%} | {x['clean_share']:.0%} | {x['contact_s']:.1f} | {x['wrap']:.2f} | {x['twist']:.2f} | {top} | {closest} | {x['rtf']:.1f} |"
        )
    lines += ["", *_physics_verdicts(st)]
    return "\n".join(lines) + "\n"
