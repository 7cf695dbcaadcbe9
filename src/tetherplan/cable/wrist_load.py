"""The load a held tool puts on the holding arm's wrist (where a force/torque sensor sits).

The balancer pulls with a constant tension F along the cable at the connection point p_c, so
the torque about the flange origin is τ = r × (F·β̂), r from the flange to p_c.
"""

from __future__ import annotations

import numpy as np

from ..scene.geometry import invert
from ..scene.workcell import WorkCell


def cable_torque(cell: WorkCell, arm: str, q_arm: np.ndarray, tcp_T_tool: np.ndarray, tension: float | None = None) -> np.ndarray:
    """|τ| (N,) in N·m at ``arm``'s flange for arm configurations (N,6) holding the tool with ``tcp_T_tool``."""
    tension = cell.scene.tension if tension is None else tension
    world_T_tcp = cell.robot.tcp_poses_batch(arm, np.atleast_2d(q_arm))
    flange = (world_T_tcp @ invert(cell.robot.tool0_T_tcp[arm]))[:, :3, 3]
    p_c = (world_T_tcp @ tcp_T_tool)[:, :3, 3]
    beta = cell.anchor - p_c
    force = tension * beta / np.linalg.norm(beta, axis=1, keepdims=True)
    return np.linalg.norm(np.cross(p_c - flange, force), axis=1)
