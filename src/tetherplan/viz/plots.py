"""PNG figures of plans and benchmarks.

Figures are matplotlib ``Figure`` objects rendered straight to PNG, without pyplot, so
nothing here touches matplotlib's global backend.  Each function writes one PNG and returns
the series it drew, {label: (x, y)}, so callers and tests can see what is on the axes.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from ..audit.wrist_torque import JOINT_SPEED, wrist_torques
from ..cell.workcell import WorkCell
from ..files.disk import write_atomic
from ..model.plan import Plan

if TYPE_CHECKING:
    from ..physics.replay import Record

ARM_ORDER = ("right", "left")


def _save(fig: Figure, path: Path) -> None:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    write_atomic(path, buffer.getvalue())


def _cable_series(cell: WorkCell, plan: Plan) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Time, θ and Γ: the trajectory samples of a timed plan, else waypoints at a constant speed."""
    t = wrist_torques(cell, plan).time_s
    source = [s.trajectory if plan.timed else s.path for s in plan.segments]
    return t, np.concatenate([x.theta_deg for x in source]), np.concatenate([x.gamma_deg for x in source])


def _time_label(plan: Plan) -> str:
    return "time [s]" if plan.timed else f"time at a constant {JOINT_SPEED:g} rad/s (an untimed plan) [s]"


def _mark_segments(axes: tuple, plan: Plan) -> None:
    """A line where each moving segment starts, labelled by its kind on the top axes."""
    if not plan.timed:
        return
    for seg in plan.segments:
        if seg.kind in ("grasp", "release") or not seg.trajectory.duration:
            continue
        for ax in axes:
            ax.axvline(seg.trajectory.start, color="0.6", lw=0.6, zorder=0)
        axes[0].text(
            seg.trajectory.start, 1.01, f"{seg.kind} {seg.arm[0]}", transform=axes[0].get_xaxis_transform(), rotation=60, fontsize=6
        )


def plot_cable(cell: WorkCell, plans: list[tuple[str, Plan]], path: Path) -> dict:
    """θ and Γ along each plan on its own clock, with their thresholds and the segments marked."""
    fig, series = cable_figure(cell, plans)
    _save(fig, path)
    return series


def cable_figure(cell: WorkCell, plans: list[tuple[str, Plan]], size: tuple[float, float] = (9, 5.5)) -> tuple[Figure, dict]:
    """The figure of :func:`plot_cable` and its series."""
    fig = Figure(figsize=size)
    ax_t, ax_g = fig.subplots(2, 1, sharex=True)
    series = {}
    for label, plan in plans:
        t, theta, gamma = _cable_series(cell, plan)
        ax_t.plot(t, theta, label=label)
        ax_g.plot(t, gamma, label=label)
        series[f"theta {label}"], series[f"gamma {label}"] = (t, theta), (t, gamma)
    first = plans[0][1]
    _mark_segments((ax_t, ax_g), first)
    th = first.thresholds
    ax_t.axhline(th.bending_max_deg, color="red", ls="--", label="θ_t")
    ax_g.axhline(th.accumulation_max_deg, color="red", ls="--", label="Γ_t")
    ax_t.set_ylabel("bending θ [deg]")
    ax_g.set_ylabel("accumulation Γ [deg]")
    ax_g.set_xlabel(_time_label(first))
    for ax in (ax_t, ax_g):
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    ax_t.set_title(f"cable state: {first.task.get('name', '')}", pad=28)
    return fig, series


def plot_torque(cell: WorkCell, plans: list[tuple[str, Plan]], path: Path) -> dict:
    """The Figure 9 analogue: wrist load (cable tension and tool weight) on each wrist over time."""
    fig, series = torque_figure(cell, plans)
    _save(fig, path)
    return series


def torque_figure(cell: WorkCell, plans: list[tuple[str, Plan]], size: tuple[float, float] = (9, 5.5)) -> tuple[Figure, dict]:
    """The figure of :func:`plot_torque` and its series."""
    fig = Figure(figsize=size)
    axes = fig.subplots(2, 1, sharex=True)
    series = {}
    for label, plan in plans:
        report = wrist_torques(cell, plan)
        for ax, arm in zip(axes, ARM_ORDER):
            ax.plot(report.time_s, report.torque_nm[arm], lw=1, label=f"{label} (mean while holding {report.mean_nm[arm]:.2f})")
            series[f"{arm} {label}"] = (report.time_s, report.torque_nm[arm])
    _mark_segments(axes, plans[0][1])
    for ax, arm in zip(axes, ARM_ORDER):
        ax.set_ylabel(f"{arm} wrist |τ| [N·m]")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel(_time_label(plans[0][1]))
    axes[0].set_title("wrist load, cable pull and clamp moment + tool weight (cf. the paper's Figure 9)", pad=28)
    return fig, series


def plot_plans(cell: WorkCell, plans: list[tuple[str, Plan]], out_dir: Path) -> dict[str, dict]:
    out_dir = Path(out_dir)
    return {
        "cable.png": plot_cable(cell, plans, out_dir / "cable.png"),
        "torque.png": plot_torque(cell, plans, out_dir / "torque.png"),
    }


def _by_bench(rows: list[dict], key: "object") -> tuple[list, list, dict]:
    benches = list(dict.fromkeys(r["benchmark"] for r in rows))
    modes = list(dict.fromkeys(r["mode"] for r in rows))
    return benches, modes, {(b, m): [key(r) for r in rows if r["benchmark"] == b and r["mode"] == m] for b in benches for m in modes}


def plot_table1(rows: list[dict], path: Path) -> dict:
    """Success rate and median planning time per benchmark and mode."""
    benches, modes, groups = _by_bench(rows, lambda r: r)
    fig = Figure(figsize=(11, 4))
    ax_s, ax_t = fig.subplots(1, 2)
    x, width, series = np.arange(len(benches)), 0.8 / max(len(modes), 1), {}
    for k, mode in enumerate(modes):
        rate = [np.mean([r["status"] == "success" for r in groups[(b, mode)]]) * 100 for b in benches]
        med = [np.median([r["planning_time_s"] for r in groups[(b, mode)] if r["status"] != "no_solution"] or [np.nan]) for b in benches]
        ax_s.bar(x + k * width, rate, width, label=mode)
        ax_t.bar(x + k * width, med, width, label=mode)
        series[f"success {mode}"], series[f"median time {mode}"] = (benches, rate), (benches, med)
    for ax, label in ((ax_s, "success [% of runs]"), (ax_t, "median planning time [s]")):
        ax.set_xticks(x + width * (len(modes) - 1) / 2, [b.replace(",", "+") for b in benches])
        ax.set_ylabel(label)
        ax.set_xlabel("benchmark")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3, axis="y")
    _save(fig, path)
    return series


def plot_table2(rows: list[dict], path: Path) -> dict:
    """Mean wrist load (cable tension and tool weight) on each wrist per benchmark and mode."""
    benches, modes, groups = _by_bench(rows, lambda r: r)
    fig = Figure(figsize=(11, 4))
    axes = fig.subplots(1, 2, sharey=True)
    x, width, series = np.arange(len(benches)), 0.8 / max(len(modes), 1), {}
    for ax, arm in zip(axes, ARM_ORDER):
        for k, mode in enumerate(modes):
            y = [np.nanmean([r[f"mean_torque_{arm}_nm"] for r in groups[(b, mode)]]) for b in benches]
            ax.bar(x + k * width, y, width, label=mode)
            series[f"{arm} {mode}"] = (benches, y)
        ax.set_xticks(x + width * (len(modes) - 1) / 2, [b.replace(",", "+") for b in benches])
        ax.set_title(f"{arm} wrist")
        ax.set_xlabel("benchmark")
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("mean wrist load [N·m]")
    _save(fig, path)
    return series


def plot_physics(record: "Record", static: dict, path: Path) -> dict:
    """The physics replay over time: wrist load per arm (physics and the static model), the links
    the cable touches, and its turns about each link it comes round (the Gauss linking integral)."""
    fig = Figure(figsize=(9, 8))
    ax_r, ax_l, ax_c, ax_w = fig.subplots(4, 1, sharex=True)
    series = {}
    for ax, arm in ((ax_r, "right"), (ax_l, "left")):
        held = np.array([arm in h for h in record.holding])
        torque = np.where(held, np.linalg.norm(record.torque[arm], axis=1), np.nan)
        ax.plot(record.t, torque, lw=1, label="MuJoCo (sensor at the flange)")
        ax.plot(record.t, np.where(held, static[arm], np.nan), lw=1, ls="--", label="static model")
        ax.set_ylabel(f"{arm} |τ| [N·m]")
        ax.legend(loc="upper right", fontsize=8)
        series[f"torque {arm}"] = (record.t, torque)
    links = sorted({link for c in record.contacts for link in c})
    for row, link in enumerate(links):
        t = record.t[[link in c for c in record.contacts]]
        ax_c.plot(t, np.full(len(t), row), "|", ms=6)
        series[f"contact {link}"] = (t, np.full(len(t), row))
    ax_c.set_yticks(range(len(links)), links, fontsize=7)
    if not links:
        ax_c.text(0.5, 0.5, "the cable touches no robot link", transform=ax_c.transAxes, ha="center", va="center")
    ax_c.set_ylabel("cable touches")
    for j, link in enumerate(record.segments):
        if np.abs(record.wraps[:, j]).max() >= 0.1:  # the links the cable comes round at all
            ax_w.plot(record.t, record.wraps[:, j], lw=1, label=link)
            series[f"wrap {link}"] = (record.t, record.wraps[:, j])
    ax_w.axhline(0.5, color="red", ls="--", lw=0.8)
    ax_w.axhline(-0.5, color="red", ls="--", lw=0.8)
    ax_w.set_ylabel("wrap [turns]")
    ax_w.set_xlabel("time [s]")
    if ax_w.lines[2:]:
        ax_w.legend(loc="upper right", fontsize=8)
    for ax in (ax_r, ax_l, ax_c, ax_w):
        ax.grid(alpha=0.3)
    ax_r.set_title("physics replay (MuJoCo): wrist load, cable contacts, wraps")
    _save(fig, path)
    return series
