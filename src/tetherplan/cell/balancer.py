"""The balancer in the cell: the hanging cable's pay-out and exit angle at a tool pose, the stiff length and
the sag it is drawn with, and why a pose the balancer cannot hold is refused (docs/method.md, "The balancer")."""

from __future__ import annotations

import numpy as np

from .. import kernels
from ..defaults import GRAVITY_MS2
from .config import CellConfig


def cable_stiffness_length(scene: CellConfig) -> float:
    """sqrt(EI / F) [m]: the length over which the tensioned stiff cable turns from the strain relief's
    direction (or the eyelet's) onto its line; its bends add 2·sqrt(EI/F)·(1 − cos(angle/2)) to the pay-out."""
    return float(np.sqrt(scene.cable_bending_stiffness / scene.tension))


def payout_range(scene: CellConfig) -> tuple[float, float]:
    """The hanging cable's pay-out the planner allows: the reel's stops less ``balancer.stop_margin_m``."""
    return scene.min_extension + scene.stop_margin, scene.max_extension - scene.stop_margin


def hanging(scene: CellConfig, world_T_tool: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The pay-out (N,) [m] and the exit angle from straight down at the eyelet (N,) [deg] of the cable
    hanging from tool poses (N,4,4), as the planner's validity kernels compute them."""
    poses = np.ascontiguousarray(np.reshape(world_T_tool, (-1, 4, 4)), dtype=float)
    return kernels.hang(poses, scene.anchor, scene.cable_exempt, cable_sag(scene), cable_stiffness_length(scene))


def balancer_refusal(scene: CellConfig, world_T_tool: np.ndarray) -> str:
    """Why the balancer cannot hold the tool at this pose ("" if it can): the connection point at or above
    the eyelet, the cable leaving the eyelet outside its exit cone, or the hanging pay-out past a stop's margin."""
    rise = float(world_T_tool[2, 3] - scene.anchor[2])
    if rise >= 0.0:
        return f"the connection point would be {rise * 100:.1f} cm above the balancer's eyelet (the cable leaves it downwards)"
    paid, exit_deg = (float(v[0]) for v in hanging(scene, world_T_tool))
    limit = np.degrees(scene.max_exit_angle)
    if exit_deg > limit:
        return f"the cable would leave the balancer's eyelet {exit_deg:.1f} deg from straight down (balancer.max_exit_angle_deg: {limit:g})"
    lo, hi = payout_range(scene)
    if not lo <= paid <= hi:
        straight = float(np.linalg.norm(scene.anchor - world_T_tool[:3, 3]))
        return (
            f"the hanging cable would pay out {paid:.3f} m there ({straight:.3f} m straight); the balancer allows {lo:.3g}–{hi:.3g} m "
            f"(its stops at {scene.min_extension:g} and {scene.max_extension:g} m, balancer.stop_margin_m {scene.stop_margin:g} m inside)"
        )
    return ""


def cable_sag(scene: CellConfig) -> float:
    """w / 2F [1/m]: a taut cable of weight w per metre under tension F hangs sag·cosα·s·(L − s) below
    its chord of length L at s along it (cosα the chord's horizontal share); the obstacle follows it."""
    return scene.cable_mass_per_m * GRAVITY_MS2 / (2.0 * scene.tension)
