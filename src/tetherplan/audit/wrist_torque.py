"""Wrist load over a plan (the paper's Table 2 and Figure 9 series).

A timed plan (format 3) is evaluated at its trajectory samples, on its own clock.  An older,
untimed plan is timed at a constant joint speed instead: each step lasts max|dq| / speed and
a gripper action ``GRIPPER_TIME``.  An arm's mean load is time-weighted over the time it
holds the tool.  Tool poses come from forward kinematics and the grasp, not from the file.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..cable.wrist_load import wrist_load
from ..cell.robot import ARMS
from ..cell.workcell import WorkCell
from ..model.plan import Plan, Segment

JOINT_SPEED = 0.5  # rad/s, for untimed plans only
GRIPPER_TIME = 0.5  # s, for untimed plans only


@dataclass(eq=False)
class TorqueReport:
    time_s: np.ndarray  # (M,) at every waypoint of the plan
    torque_nm: dict  # arm -> (M,) |τ| of cable and weight, zero while the arm does not hold the tool
    cable_nm: dict  # arm -> (M,) |τ| of the cable alone
    per_segment: dict  # arm -> mean |τ| per segment (the Figure 9 series)
    mean_nm: dict  # arm -> time-weighted mean |τ| while the arm holds the tool
    mean_cable_nm: dict  # arm -> the same for the cable's share
    max_nm: dict


def constant_speed(plan: Plan, joint_speed: float) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
    """Per segment: its waypoints, their times and the time each stands for, at a constant speed
    (the clock of untimed plans, and the baseline of ``scripts/bench_trajectory.py``)."""
    qs, times, dts, last_q, t = [], [], [], None, 0.0
    for seg in plan.segments:
        steps = np.abs(np.diff(np.vstack([seg.q[:1] if last_q is None else last_q[None], seg.q]), axis=0)).max(axis=1)
        dt = steps / joint_speed if seg.kind not in ("grasp", "release") else np.full(len(seg.q), GRIPPER_TIME)
        qs.append(seg.q), times.append(t + np.cumsum(dt)), dts.append(dt)
        t, last_q = times[-1][-1], seg.q[-1]
    return qs, times, dts


def _sampled(plan: Plan) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
    """Per segment: its trajectory samples, their times and the time each stands for."""
    qs, times, dts = [], [], []
    for seg in plan.segments:
        t = seg.trajectory.t
        dt = np.zeros(len(t))
        if len(t) > 1:  # each sample stands for half the period on either side of it
            half = np.diff(t) / 2
            dt[1:] += half
            dt[:-1] += half
        qs.append(seg.trajectory.q), times.append(t), dts.append(dt)
    return qs, times, dts


def _handover(segment: Segment) -> bool:
    """The taker's grasp at a handover: both grippers hold the tool."""
    return segment.kind == "grasp" and segment.holding is not None and segment.arm != segment.holding


def wrist_torques(cell: WorkCell, plan: Plan, joint_speed: float = JOINT_SPEED) -> TorqueReport:
    """The wrist load series of a plan (``joint_speed`` times an untimed plan only)."""
    qs, times, dts = _sampled(plan) if plan.timed else constant_speed(plan, joint_speed)
    total = {a: [] for a in ARMS}
    cable = {a: [] for a in ARMS}
    for seg, q in zip(plan.segments, qs):
        for a in ARMS:
            if seg.holding == a:
                world_T_tool = cell.robot.tcp_poses_batch(a, cell.robot.arm_q(q, a)) @ seg.tcp_T_tool
                load = wrist_load(cell, a, world_T_tool, seg.tcp_T_tool)
                total[a].append(load.total_nm)
                cable[a].append(load.cable_nm)
            else:
                total[a].append(np.zeros(len(q)))
                cable[a].append(np.zeros(len(q)))
    dt_all = np.concatenate(dts) if dts else np.zeros(0)
    per_segment = {a: [float(x.mean()) for x in total[a]] for a in ARMS}
    total = {a: np.concatenate(v) if v else np.zeros(0) for a, v in total.items()}
    cable = {a: np.concatenate(v) if v else np.zeros(0) for a, v in cable.items()}
    holding = {
        a: np.concatenate([np.full(len(q), s.holding == a and not _handover(s)) for s, q in zip(plan.segments, qs)])
        if plan.segments
        else np.zeros(0, bool)
        for a in ARMS
    }

    def mean(series: dict, a: str) -> float:
        w = dt_all[holding[a]]
        return float(np.average(series[a][holding[a]], weights=w)) if w.sum() > 0 else 0.0

    return TorqueReport(
        np.concatenate(times) if times else np.zeros(0),
        total,
        cable,
        per_segment,
        {a: mean(total, a) for a in ARMS},
        {a: mean(cable, a) for a in ARMS},
        {a: float(total[a].max()) if len(total[a]) else 0.0 for a in ARMS},
    )
