"""Cable torque on each wrist (the paper's Table 2 and Figure 9), evaluated over a plan.

The balancer pulls with a constant tension F along the cable at the connection point, so the
torque about the holding arm's flange (where a wrist force/torque sensor sits) is
tau = r x (F * beta_hat), r from the flange to the connection point.  The plan is timed at a
constant joint speed: each step lasts max|dq| / speed; a gripper action lasts GRIPPER_TIME.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import invert
from .plan import Plan
from .robot import ARMS
from .workcell import WorkCell

JOINT_SPEED = 0.5  # rad/s
GRIPPER_TIME = 0.5  # s


@dataclass
class TorqueReport:
    time_s: np.ndarray  # (M,) at every waypoint of the plan
    torque_nm: dict  # arm -> (M,) |tau|, zero while the arm does not hold the tool
    per_segment: dict  # arm -> list of mean |tau| per segment (the Figure 9 series)
    mean_nm: dict  # arm -> time-weighted mean while the arm holds the tool
    max_nm: dict


def wrist_torques(cell: WorkCell, plan: Plan, joint_speed: float = JOINT_SPEED, tension: float | None = None) -> TorqueReport:
    tension = cell.scene.tension if tension is None else tension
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
            arm = seg.holding
            tcp = cell.robot.tcp_poses_batch(arm, cell.robot.arm_q(seg.q, arm))
            flange = (tcp @ invert(cell.robot.tool0_T_tcp[arm]))[:, :3, 3]
            p_c = seg.tool_pose[:, :3, 3]
            beta = cell.anchor - p_c
            force = tension * beta / np.linalg.norm(beta, axis=1, keepdims=True)
            tau[arm] = np.linalg.norm(np.cross(p_c - flange, force), axis=1)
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
