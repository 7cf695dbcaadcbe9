"""What a physics replay measured, summarised per plan (the metrics JSON of ``tetherplan simulate``).

Wrist means are taken while exactly one arm holds the tool: during a handover both grippers hold
it and the load splits between them in a way neither model decides (the static model puts it all
on the giver), so those instants are left out of the physics and the static means alike.
"""

from __future__ import annotations

import math

import numpy as np

from ..audit.wrist_torque import wrist_torques
from ..cell.workcell import WorkCell
from ..defaults import CABLE_PROBE_M as PROBE_M
from ..defaults import GRAVITY_MS2
from ..model.plan import Plan
from .eyelet import eyelet_crossing
from .model import ARMS, RELIEF_END
from .replay import UPPER_FROM_M, Record
from .wrapping import WRAP_TURNS

NEAR_TOOL_M = 0.1  # along the chord: where the stiff cable still turns from the strain relief's axis
MOVING_MPS = 0.01  # the connection point faster than this: the tool is being carried


def static_on(cell: WorkCell, plan: Plan, t: np.ndarray) -> dict[str, np.ndarray]:
    """The static model's wrist load (the cable's pull and clamp moment, the tool's weight) at the record times."""
    report = wrist_torques(cell, plan)
    return {a: np.interp(t, report.time_s, report.torque_nm[a]) for a in ARMS}


def _wrists(cell: WorkCell, plan: Plan, rec: Record) -> dict:
    static = static_on(cell, plan, rec.t)
    out = {}
    for a in ARMS:
        alone = np.array([h == [a] for h in rec.holding])  # this arm, and only this arm, holds the tool
        torque = np.linalg.norm(rec.torque[a], axis=1)
        out[a] = {
            "mean_torque_nm": float(torque[alone].mean()) if alone.any() else 0.0,
            "mean_static_torque_nm": float(static[a][alone].mean()) if alone.any() else 0.0,
            "max_torque_nm": float(torque[alone].max()) if alone.any() else 0.0,
            "max_force_n": float(np.linalg.norm(rec.force[a], axis=1)[alone].max()) if alone.any() else 0.0,
        }
    return out


def _gap(x: np.ndarray, anchor: np.ndarray, droop: float, start: np.ndarray | None = None, knee: float = 0.0) -> tuple[float, float]:
    """How far the cable vertices ``x`` (from the strain relief's end on, below the eyelet) lie from the
    line the planner's obstacle follows (a taut string from ``start``, default x[0], to the anchor hanging
    ``droop``·cosα·s·(L − s) off its chord, across it and downwards) or, with ``knee`` (a length), from the
    straight piece from x[0] to the line's point that far along it, over the stiff cable's turn: the largest
    distance within NEAR_TOOL_M of the strain relief along the chord, and beyond."""
    start = x[0] if start is None else start
    chord = anchor - start
    length = float(np.linalg.norm(chord))
    u = chord / length
    down = np.array([0.0, 0.0, -1.0]) + u[2] * u  # straight down, less its share along the chord
    down = down / max(float(np.linalg.norm(down)), 1e-12)
    s = np.clip((x - start) @ u, 0.0, length)
    line = start + s[:, None] * u + (droop * np.hypot(u[0], u[1]) * s * (length - s))[:, None] * down
    gap = np.linalg.norm(x - line, axis=1)
    if knee > 0.0:
        s_k = min(knee, length)
        end = start + s_k * u + droop * np.hypot(u[0], u[1]) * s_k * (length - s_k) * down
        t = np.clip((x - x[0]) @ (end - x[0]) / max(float((end - x[0]) @ (end - x[0])), 1e-12), 0.0, 1.0)
        gap = np.minimum(gap, np.linalg.norm(x - (x[0] + t[:, None] * (end - x[0])), axis=1))
    near = s <= NEAR_TOOL_M
    return float(gap[near].max(initial=0.0)), float(gap[~near].max(initial=0.0))


def stiff_line_start(x: np.ndarray, anchor: np.ndarray, stiff: float) -> np.ndarray:
    """Where the planner's line starts for the cable ``x`` (the replay's vertices; 0..RELIEF_END in the tool,
    along z_t): the strain relief's end moved 2·stiff·sin(ψ/2) across the chord towards z_t, ψ the angle
    from z_t to the chord — the line the stiff cable runs on once it has turned (an elastica under tension)."""
    end = x[RELIEF_END]
    z_t = (end - x[0]) / np.linalg.norm(end - x[0])
    u = (anchor - end) / np.linalg.norm(anchor - end)
    across = z_t - (z_t @ u) * u
    sin_psi = float(np.linalg.norm(across))
    if sin_psi < 1e-12:
        return end
    return end + 2.0 * stiff * np.sqrt(max(0.0, (1.0 - float(z_t @ u)) / 2.0)) * across / sin_psi


def cable_gap(cell: WorkCell, rec: Record) -> dict:
    """The simulated cable's largest distance [m] from the planner's sagging line, while the tool rests and
    while it is carried, near the tool and beyond: what the obstacle's ``cable.clearance_m`` must cover."""
    s = cell.config
    # w / 2F written out here rather than taken from the planner's collision model, which this measures.
    droop = s.cable_mass_per_m * GRAVITY_MS2 / (2.0 * s.tension)
    stiff = math.sqrt(s.cable_bending_stiffness / s.tension)
    speed = np.linalg.norm(np.gradient(rec.nodes[:, 0], rec.t, axis=0), axis=1) if len(rec.t) > 1 else np.zeros(len(rec.t))
    worst = np.zeros((2, 2))  # [resting, carried] x [near the tool, beyond]
    for k, x in enumerate(rec.nodes):
        below = x[RELIEF_END : eyelet_crossing(x, cell.anchor)[0] + 1]  # from the strain relief's end to the eyelet
        if len(below) >= 2:
            moving = int(speed[k] > MOVING_MPS)
            line_start = stiff_line_start(x, cell.anchor, stiff)
            worst[moving] = np.maximum(worst[moving], _gap(below, cell.anchor, droop, line_start, s.min_extension - s.cable_exempt))
    gaps = {kind: {"near_tool_m": round(float(v[0]), 4), "beyond_m": round(float(v[1]), 4)} for kind, v in zip(("rest", "moving"), worst)}
    return {**gaps, "clearance_m": s.cable_clearance}


def wraps(rec: Record) -> list[dict]:
    """Each episode of a cable at least WRAP_TURNS about a link: the link, its peak turns and their time,
    and when the episode began."""
    out = []
    for j, link in enumerate(rec.segments):
        over = np.abs(rec.wraps[:, j]) >= WRAP_TURNS
        starts = np.nonzero(over & ~np.r_[False, over[:-1]])[0]
        ends = np.nonzero(over & ~np.r_[over[1:], False])[0]
        for s, e in zip(starts, ends):
            k = s + int(np.argmax(np.abs(rec.wraps[s : e + 1, j])))
            out.append(
                {
                    "link": link,
                    "turns": round(float(rec.wraps[k, j]), 3),
                    "t_s": round(float(rec.t[k]), 3),
                    "from_s": round(float(rec.t[s]), 3),
                }
            )
    return sorted(out, key=lambda w: w["t_s"])


def summary(cell: WorkCell, plan: Plan, rec: Record) -> dict:
    """Per plan: the ``summary`` block (what a script reads), wrist loads, contacts, wraps, the reel, speed."""
    by_link = {link: round(float(s), 3) for link, s in zip(rec.links, rec.contact_s) if s > 0}
    upper = {link: round(float(s), 3) for link, s in zip(rec.links, rec.upper_contact_s) if s > 0}
    turns = {link: round(float(np.abs(rec.wraps[:, j]).max()), 3) for j, link in enumerate(rec.segments)} if len(rec.t) else {}
    near = lambda least: {link: round(x, 4) for x, link in sorted((float(x), link) for link, x in zip(rec.links, least) if np.isfinite(x))}
    return {
        "summary": {
            "accident": None if rec.accident is None else rec.accident.to_json(),  # the replay ended there
            "contact_s": round(rec.any_contact_s, 3),
            "upper_contact_s": round(rec.any_upper_contact_s, 3),
            "contact_by_link": by_link,
            "upper_contact_by_link": upper,
            "min_distance_by_link_m": near(rec.min_distance_m),  # closest first; links never within probe_m left out
            "upper_min_distance_by_link_m": near(rec.upper_min_distance_m),  # the same for the cable beyond upper_from_m
            "probe_m": PROBE_M,
            "tool_contact_s": round(rec.tool_contact_s, 3),
            "table_contact_s": round(rec.table_contact_s, 3),
            "max_wrap_turns": turns,
            "max_twist_turns": round(float(np.abs(rec.twist_turns).max()), 3) if len(rec.t) else 0.0,  # physics/twist.py
            "wraps": wraps(rec),
            "cable_gap_m": cable_gap(cell, rec),
            "tension_at_tool_n": {
                "min": float(rec.tension_n.min()),
                "mean": float(rec.tension_n.mean()),
                "max": float(rec.tension_n.max()),
            },
        },
        "upper_from_m": UPPER_FROM_M,
        "duration_s": float(rec.t[-1]) if len(rec.t) else 0.0,
        "wall_s": rec.wall_s,
        "real_time_factor": float(rec.t[-1] / rec.wall_s) if rec.wall_s else 0.0,
        "tracking_rad": rec.tracking_rad,
        "wrists": _wrists(cell, plan, rec),
        "bending": {"max_physics_deg": float(rec.bend_deg.max()), "max_straight_deg": plan.max_theta()},
        "reel": {"min_m": float(rec.reel_m.min()), "max_m": float(rec.reel_m.max())},
        "balancer": balancer(cell, rec),
    }


def balancer(cell: WorkCell, rec: Record) -> dict:
    """What the replay's balancer went through: time on each stop, the tension against the set one, the exit
    angle, what touched the housing and how close each body came to it."""
    s = cell.config
    return {
        "stop_s": {k: round(v, 3) for k, v in rec.stop_s.items()},
        "max_tension_ratio": round(float(rec.tension_n.max()) / s.tension, 3),
        "allowed_tension_ratio": s.max_tension_ratio,
        "max_exit_deg": round(float(rec.exit_deg.max()), 2),
        "allowed_exit_deg": round(float(np.degrees(s.max_exit_angle)), 6),
        "housing_contact_s": round(rec.housing_contact_s, 3),
        "housing_touched": rec.housing_touched,
        "housing_min_distance_m": {k: round(v, 4) for k, v in sorted(rec.housing_min_distance_m.items(), key=lambda kv: kv[1])},
        "stops_m": [s.min_extension, s.max_extension],
    }


def report_lines(m: dict) -> list[str]:
    """``tetherplan simulate``'s short report of a replay's metrics, a line each."""
    s, w = m["summary"], m["wrists"]
    lines = [f"replayed    {m['duration_s']:.1f} s of plan in {m['wall_s']:.1f} s ({m['real_time_factor']:.1f}× real time)"]
    if s["accident"]:
        a = s["accident"]
        lines.append(f"ACCIDENT    {a['kind']} at {a['t_s']:.2f} s ({a['link']}): the replay ends there, and so do the means below")
    for arm in ARMS:
        x = w[arm]
        lines.append(
            f"{arm:<11} mean |τ| {x['mean_torque_nm']:.2f} N·m (static model {x['mean_static_torque_nm']:.2f}), max |F| {x['max_force_n']:.1f} N"
        )
    links = ", ".join(f"{k} {v:.1f} s" for k, v in s["contact_by_link"].items()) or "none"
    lines.append(
        f"contacts    cable on the robot {s['contact_s']:.1f} s ({links}); on the tool {s['tool_contact_s']:.1f} s, the table {s['table_contact_s']:.1f} s"
    )
    near, upper = list(s["min_distance_by_link_m"].items()), list(s["upper_min_distance_by_link_m"].items())
    reach = f"{100 * s['probe_m']:.0f} cm"
    closest = ", ".join(f"{k} {100 * v:.1f} cm" for k, v in near[:3]) or f"none within {reach}"
    more = f" (+{len(near) - 3} more within {reach})" if len(near) > 3 else ""
    beyond = f"{upper[0][0]} {100 * upper[0][1]:.1f} cm" if upper else f"none within {reach}"
    lines.append(f"closest     the cable to the robot: {closest}{more}; beyond its first {m['upper_from_m']:g} m: {beyond}")
    worst = max(s["max_wrap_turns"].items(), key=lambda kv: kv[1], default=("none", 0.0))
    found = ", ".join(f"{x['link']} {x['turns']:+.2f} at {x['t_s']:.1f} s" for x in s["wraps"]) or "none"
    lines.append(f"wraps       ≥ ½ turn: {found}; the most about one link {worst[1]:.2f} turns ({worst[0]})")
    lines.append(f"twist       the tool turned at most {s['max_twist_turns']:.2f} turns about its own axis (the cable's twist)")
    gap = s["cable_gap_m"]
    lines.append(
        f"off line    the cable from the planner's sagging line: at rest {100 * gap['rest']['near_tool_m']:.1f} cm near the tool, "
        f"{100 * gap['rest']['beyond_m']:.1f} cm beyond; carried {100 * gap['moving']['near_tool_m']:.1f} / "
        f"{100 * gap['moving']['beyond_m']:.1f} cm (clearance {100 * gap['clearance_m']:.1f} cm)"
    )
    tension, b = s["tension_at_tool_n"], m["balancer"]
    lines.append(
        f"cable       tension at the tool {tension['min']:.1f}–{tension['max']:.1f} N (mean {tension['mean']:.1f}, "
        f"{b['max_tension_ratio']:.2f}× the balancer's), {m['reel']['min_m']:.3f}–{m['reel']['max_m']:.3f} m paid out"
    )
    touched = ", ".join(b["housing_touched"]) or "nothing"
    nearest = next(iter(b["housing_min_distance_m"].items()), None)
    near = f"; nearest {nearest[0]} {100 * nearest[1]:.1f} cm" if nearest else ""
    lines.append(
        f"balancer    on the stops {b['stop_s']['min']:.2f} s (shortest) / {b['stop_s']['max']:.2f} s (longest); leaves the eyelet "
        f"at most {b['max_exit_deg']:.1f}° from straight down; housing touched by {touched} ({b['housing_contact_s']:.2f} s){near}"
    )
    return lines
