"""How many times a cable winds around an axis: the sum of its azimuth changes about the axis.

For a polyline x_0 … x_n (the flexible cable from the tool's connection point up) and an axis
through p along the unit vector a, each point's azimuth φ_k about the axis is the angle of its
projection onto the plane normal to a; the points closer to the axis than ``min_radius`` are
left out (their azimuth means nothing: the connection point of a held tool lies near its
wrist's axis), and of the rest

    W = (1 / 2π) Σ_k wrap(φ_{k+1} − φ_k),   wrap into (−π, π],

signed by the right-hand rule about a.  A cable that hangs away from the wrist measures about
0; one that passes the axis on a straight line less than ½; every loop around it adds one.
"""

from __future__ import annotations

import numpy as np

MIN_RADIUS_M = 0.02  # half a UR3 wrist's radius


def winding_turns(points: np.ndarray, axis_point: np.ndarray, axis_dir: np.ndarray, min_radius: float = MIN_RADIUS_M) -> float:
    """W of the polyline ``points`` (N,3) about the axis through ``axis_point`` along ``axis_dir``."""
    a = np.asarray(axis_dir, float)
    a = a / np.linalg.norm(a)
    rel = np.asarray(points, float) - np.asarray(axis_point, float)
    radial = rel - np.outer(rel @ a, a)
    keep = np.linalg.norm(radial, axis=1) > min_radius
    radial = radial[keep]
    if len(radial) < 2:
        return 0.0
    e1 = radial[0] / np.linalg.norm(radial[0])
    e2 = np.cross(a, e1)
    phi = np.arctan2(radial @ e2, radial @ e1)
    steps = (np.diff(phi) + np.pi) % (2 * np.pi) - np.pi
    return float(steps.sum() / (2 * np.pi))
