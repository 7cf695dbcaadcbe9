"""What a physics replay measured, summarised per plan (the metrics JSON of ``tetherplan simulate``)."""

from __future__ import annotations

import numpy as np

from ..analysis.wrist_torque import wrist_torques
from ..io.plan_file import Plan
from ..scene.workcell import WorkCell
from .model import ARMS
from .replay import Record

WOUND_TURNS = 0.5  # a cable wound at least half a turn about a wrist counts as wound


def static_on(cell: WorkCell, plan: Plan, t: np.ndarray) -> dict[str, np.ndarray]:
    """The static model's wrist load (cable tension + tool weight) at the record times."""
    report = wrist_torques(cell, plan)
    return {a: np.interp(t, report.time_s, report.torque_nm[a]) for a in ARMS}


def summary(cell: WorkCell, plan: Plan, rec: Record) -> dict:
    """Per plan: wrist loads (physics and static), cable contacts, bending, winding, the reel, speed."""
    period = float(np.median(np.diff(rec.t))) if len(rec.t) > 1 else 0.0
    holding = {a: np.array([a in h for h in rec.holding]) for a in ARMS}
    static = static_on(cell, plan, rec.t)
    wrists = {}
    for a in ARMS:
        held = holding[a]
        torque = np.linalg.norm(rec.torque[a], axis=1)
        wrists[a] = {
            "mean_torque_nm": float(torque[held].mean()) if held.any() else 0.0,
            "mean_static_torque_nm": float(static[a][held].mean()) if held.any() else 0.0,
            "max_torque_nm": float(torque[held].max()) if held.any() else 0.0,
            "max_force_n": float(np.linalg.norm(rec.force[a], axis=1)[held].max()) if held.any() else 0.0,
            "max_winding_turns": float(np.abs(rec.winding[a][held]).max()) if held.any() else 0.0,
        }
    touching = np.array([bool(c) for c in rec.contacts])
    links: dict[str, float] = {}
    for c in rec.contacts:
        for link in c:
            links[link] = links.get(link, 0.0) + period
    return {
        "duration_s": float(rec.t[-1]) if len(rec.t) else 0.0,
        "wall_s": rec.wall_s,
        "real_time_factor": float(rec.t[-1] / rec.wall_s) if rec.wall_s else 0.0,
        "tracking_rad": rec.tracking_rad,
        "wrists": wrists,
        "cable_robot_contact": {
            "time_s": float(touching.sum() * period),
            "events": int(np.sum(touching[1:] & ~touching[:-1]) + (touching[0] if len(touching) else 0)),
            "links_s": dict(sorted(links.items())),
        },
        "cable_table_contact_s": float(rec.table_contact.sum() * period),
        "wound": any(w["max_winding_turns"] >= WOUND_TURNS for w in wrists.values()),
        "bending": {"max_physics_deg": float(rec.bend_deg.max()), "max_straight_deg": plan.max_theta()},
        "reel": {
            "min_m": float(rec.reel_m.min()),
            "max_m": float(rec.reel_m.max()),
            "mean_tension_n": float(rec.tension_n.mean()),
            "max_tension_n": float(rec.tension_n.max()),
        },
    }
