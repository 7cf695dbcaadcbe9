"""The static load a held tool puts on the holding arm's wrist, where a force/torque sensor sits.

Two forces act on the tool: the cable's pull f where it leaves the rigid strain relief — at
p_s = p_c + ``cable.exempt_m``·z_t — and the tool's weight m·g at its centre of mass p_m (scene
``tool.mass_kg``; p_m from the tool mesh as a solid of uniform density).  The cable is taut
(``balancer.tension_n`` F at the eyelet) and heavy (``cable.mass_per_m_kg``): ``cable_pull``.
It is also stiff (``cable.bending_stiffness_nm2`` EI), and the strain relief clamps it along z_t
while far from the tool it runs along f: the bend between the two, ψ, is made within a few
√(EI/|f|) (2 cm here) and costs the tool a moment ``clamp_moment``.  About the flange origin
p_f (``{arm}_tool0``):

    τ = (p_s − p_f) × f + M_clamp + (p_m − p_f) × m·g,      g = (0, 0, −9.81) m/s²

which is what a wrist sensor reads once its own tare is removed (quasi-static: the tool's
inertia is ignored).  ``cable_nm`` is the cable's share alone (pull and clamp moment), the
quantity of the paper's Table 2 caption; ``total_nm`` what the paper's sensor measured.
(Release 0.8 applied F along the chord at the connection point p_c; that replay's wrist sensor
read 28 % above it.  Without the clamp moment the whole-cable replay read up to 20 % above.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..cell.workcell import WorkCell
from ..defaults import GRAVITY_MS2

GRAVITY = np.array([0.0, 0.0, -GRAVITY_MS2])  # m/s², world frame (z up)


@dataclass(eq=False)
class WristLoad:
    total_nm: np.ndarray  # (N,) |τ| of cable and weight together
    cable_nm: np.ndarray  # (N,) |τ| of the cable alone: its pull and its moment at the clamp
    force_n: np.ndarray  # (N,3) the force on the flange, world frame
    moment_nm: np.ndarray  # (N,3) τ about the flange origin, world frame


def cable_pull(cell: WorkCell, p_s: np.ndarray) -> np.ndarray:
    """The force (N,3) the taut, heavy cable puts on the strain relief's ends ``p_s`` (N,3).

    Along the chord û of length L to the anchor the tension drops from F at the eyelet by the cable's
    weight per metre w times the rise Δz (the catenary's exact property), and the end carries half the
    weight's component across the chord (a taut string's small-sag shear):

        f = (F − w·Δz)·û − (w·L / 2)·(ẑ − (ẑ·û)·û)
    """
    chord = cell.anchor - p_s
    length = np.linalg.norm(chord, axis=1, keepdims=True)
    u = chord / length
    w = cell.config.cable_mass_per_m * -GRAVITY[2]
    across = np.array([0.0, 0.0, 1.0]) - u[:, 2:3] * u
    return (cell.config.tension - w * chord[:, 2:3]) * u - (w * length / 2) * across


def clamp_moment(cell: WorkCell, z_t: np.ndarray, pull: np.ndarray) -> np.ndarray:
    """The moment (N,3) a stiff cable under the pull ``pull`` (N,3) puts on the strain relief that
    clamps it along ``z_t`` (N,3): an elastica under tension T bent by ψ at a clamped end holds
    there M = 2·√(EI·T)·sin(ψ/2), turning z_t towards the pull.  (It is T times the sideways
    offset, 2·√(EI/T)·sin(ψ/2), of the cable's far straight line from the clamp.)"""
    tension = np.linalg.norm(pull, axis=1, keepdims=True)
    u = pull / np.maximum(tension, 1e-12)
    axis = np.cross(z_t, u)
    sin_psi = np.linalg.norm(axis, axis=1, keepdims=True)
    psi = np.arctan2(sin_psi, np.sum(z_t * u, axis=1, keepdims=True))
    size = 2.0 * np.sqrt(cell.config.cable_bending_stiffness * tension) * np.sin(psi / 2)
    # Folded straight back (ψ = π) the moment is largest but its axis is any one across z_t: the
    # cable folds one way or another, so take one (across z_t and world x, or y when z_t is along x).
    across = np.cross(z_t, np.where(np.abs(z_t[:, :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]))
    axis = np.where(sin_psi > 1e-9, axis, across)
    return size * axis / np.maximum(np.linalg.norm(axis, axis=1, keepdims=True), 1e-12)


def wrist_load(cell: WorkCell, arm: str, world_T_tool: np.ndarray, tcp_T_tool: np.ndarray) -> WristLoad:
    """The load at ``arm``'s flange for tool poses held with grasps ``tcp_T_tool``.

    Either may be one 4x4 matrix or a stack (N,4,4); the other is broadcast.
    """
    world_T_tool, tcp_T_tool = np.asarray(world_T_tool, dtype=float), np.asarray(tcp_T_tool, dtype=float)
    n = max(len(world_T_tool) if world_T_tool.ndim == 3 else 1, len(tcp_T_tool) if tcp_T_tool.ndim == 3 else 1)
    world_T_tool = np.broadcast_to(world_T_tool, (n, 4, 4))
    tool_T_flange = np.linalg.inv(tcp_T_tool) @ np.linalg.inv(cell.robot.tool0_T_tcp[arm])
    p_f = (world_T_tool @ tool_T_flange)[:, :3, 3]
    p_c = world_T_tool[:, :3, 3]
    p_s = p_c + cell.config.cable_exempt * world_T_tool[:, :3, 2]
    p_m = p_c + world_T_tool[:, :3, :3] @ cell.tool_com
    tension = cable_pull(cell, p_s)
    weight = cell.config.tool_mass * GRAVITY
    tau_cable = np.cross(p_s - p_f, tension) + clamp_moment(cell, world_T_tool[:, :3, 2], tension)
    tau = tau_cable + np.cross(p_m - p_f, weight)
    return WristLoad(np.linalg.norm(tau, axis=1), np.linalg.norm(tau_cable, axis=1), tension + weight, tau)
