"""The physics sections of a sweep's report: Table 2 from MuJoCo, the entanglement table, and the verdicts on the
issue's targets (``bench --physics``)."""

from __future__ import annotations

from collections import Counter

import numpy as np

from ..defaults import CABLE_PROBE_M as PROBE_M
from ..defaults import UPPER_CABLE_FROM_M
from .report import _groups, primary
from .rows import BenchRow
from .sweep import PHYSICS_CHECKED


def _physics_stats(rows: list[BenchRow]) -> dict:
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


def _closest(rows: list[BenchRow]) -> dict | None:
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


def physics_table(rows: list[BenchRow]) -> str:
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


def physics_markdown(rows: list[BenchRow], meta: dict, command: str) -> str:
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
