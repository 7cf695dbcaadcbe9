"""Wrist torques over a plan (the paper's Table 2 and Figure 9 series).

The plan is timed at a constant joint speed: each step lasts max|dq| / speed; a gripper
action lasts ``GRIPPER_TIME``.  An arm's mean torque is time-weighted over the time it holds
the tool.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..cable.wrist_load import cable_torque
from ..io.plan_file import Plan
from ..scene.robot import ARMS
from ..scene.workcell import WorkCell

JOINT_SPEED = 0.5  # rad/s
GRIPPER_TIME = 0.5  # s


@dataclass(eq=False)
class TorqueReport:
    time_s: np.ndarray  # (M,) at every waypoint of the plan
    torque_nm: dict  # arm -> (M,) |τ|, zero while the arm does not hold the tool
    per_segment: dict  # arm -> list of mean |τ| per segment (the Figure 9 series)
    mean_nm: dict  # arm -> time-weighted mean while the arm holds the tool
    max_nm: dict


def wrist_torques(cell: WorkCell, plan: Plan, joint_speed: float = JOINT_SPEED, tension: float | None = None) -> TorqueReport:
    times, torques, per_segment, dts = [], {a: [] for a in ARMS}, {a: [] for a in ARMS}, []
    t, last_q = 0.0, None
    for seg in plan.segments:
        steps = np.abs(np.diff(np.vstack([seg.q[:1] if last_q is None else last_q[None], seg.q]), axis=0)).max(axis=1)
        dt = steps / joint_speed if seg.kind not in ("grasp", "release") else np.full(len(seg.q), GRIPPER_TIME)
        times.append(t + np.cumsum(dt))
        dts.append(dt)
        t, last_q = times[-1][-1], seg.q[-1]
        tau = {a: np.zeros(len(seg.q)) for a in ARMS}
        if seg.holding is not None:
            tau[seg.holding] = cable_torque(cell, seg.holding, cell.robot.arm_q(seg.q, seg.holding), seg.tcp_T_tool, tension)
        for a in ARMS:
            torques[a].append(tau[a])
            per_segment[a].append(float(tau[a].mean()))
    dt_all = np.concatenate(dts) if dts else np.zeros(0)
    torque = {a: np.concatenate(torques[a]) if torques[a] else np.zeros(0) for a in ARMS}
    mean, peak = {}, {}
    for a in ARMS:
        holding = torque[a] > 0
        weight = dt_all[holding]
        mean[a] = float(np.average(torque[a][holding], weights=weight)) if weight.sum() > 0 else 0.0
        peak[a] = float(torque[a].max()) if len(torque[a]) else 0.0
    return TorqueReport(np.concatenate(times) if times else np.zeros(0), torque, per_segment, mean, peak)
