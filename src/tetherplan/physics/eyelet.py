"""Where the replayed cable meets the balancer: the eyelet found along the cable from the reel, the angle it
leaves at, and what lies inside the housing."""

from __future__ import annotations

import numpy as np

from ..cell.config import CellConfig
from .model import EYELET_RADIUS_M, EYELET_TUBE_M

EYELET_HOLE_M = EYELET_RADIUS_M - EYELET_TUBE_M  # the ring's hole, about its centre line
EXIT_ARC_M = 0.05  # the exit angle is the cable's direction over this much of it below the eyelet


def eyelet_crossing(nodes: np.ndarray, anchor: np.ndarray) -> tuple[int, float]:
    """Where the cable (vertices from the connection point to the reel) passes through the eyelet: the edge
    and the fraction along it nearest the anchor.  Searched from the reel's end down: the first run of edges
    within the ring's hole (the cable cannot come that near the anchor anywhere but through the ring), and
    in it the nearest; the nearest edge of all if none is within the hole."""
    p, q = nodes[:-1], nodes[1:]
    u = q - p
    t = np.clip(np.einsum("ij,ij->i", anchor - p, u) / np.maximum(np.einsum("ij,ij->i", u, u), 1e-18), 0.0, 1.0)
    dist = np.linalg.norm(p + t[:, None] * u - anchor, axis=1)
    near = dist <= EYELET_HOLE_M
    if not near.any():
        edge = int(np.argmin(dist))
        return edge, float(t[edge])
    last = int(np.flatnonzero(near)[-1])
    first = last - int(np.argmin(near[last::-1])) + 1 if not near[: last + 1].all() else 0  # the run's lowest edge
    edge = first + int(np.argmin(dist[first : last + 1]))
    return edge, float(t[edge])


def exit_angle_deg(lower: np.ndarray, arc: np.ndarray, reel: float) -> float:
    """The angle from straight down of the cable below the eyelet (``lower``: its vertices, the anchor last;
    ``arc``: the vertices' arc lengths), over its last EXIT_ARC_M."""
    k = int(np.searchsorted(arc, reel - EXIT_ARC_M, side="right")) - 1
    rise = lower[-1] - lower[max(min(k, len(lower) - 2), 0)]
    return float(np.degrees(np.arccos(np.clip(rise[2] / max(float(np.linalg.norm(rise)), 1e-12), -1.0, 1.0))))


def in_housing(scene: CellConfig, x: np.ndarray) -> np.ndarray:
    """Which points ``x`` (N,3) lie in the balancer's housing widened by the cable's radius, above its
    underside by more than that radius (the cable enters the eyelet from below)."""
    h, r = scene.housing, scene.cable_radius
    local = x - h.world_T_obstacle[:3, 3]
    height = h.size[2] if h.kind == "box" else h.size[1]
    above = (local[:, 2] > -height / 2 + r) & (local[:, 2] < height / 2 + r)
    if h.kind == "box":
        return above & (np.abs(local[:, 0]) < h.size[0] / 2 + r) & (np.abs(local[:, 1]) < h.size[1] / 2 + r)
    return above & (np.hypot(local[:, 0], local[:, 1]) < h.size[0] + r)
