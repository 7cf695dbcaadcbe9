"""The acceptance targets a sweep's report checks, each as one line saying what was measured against what."""

from __future__ import annotations

import numpy as np

from .rows import BenchRow


def target_checks(st: dict, benches: list[str], rows: list[BenchRow] | None = None) -> list[str]:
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
