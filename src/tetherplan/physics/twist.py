"""The twist the tool puts into its cable: its net turns about its own axis, z_t, along which the strain relief
clamps the cable.

MuJoCo's rod has no torsion, so it cannot say what torsion a real cable would store: a torsion-free rod turned
at one end just spins, or coils (its loops show as wraps, ``physics.wrapping``).  A real cable's other end is held
by the drum, so every turn of the tool about z_t goes into the cable, as twist or, past a few turns, as a loop
it throws.  The replay therefore counts those turns from the simulated tool's motion: between two records, the
rotation R_prevᵀ·R_now of the tool's frame, its rotation vector's component along z_t; summed from the start.
"""

from __future__ import annotations

import numpy as np


def spin_about_z(R_prev: np.ndarray, R_now: np.ndarray) -> float:
    """The rotation between two frames about the second's z axis [rad]: the z component of the rotation vector of
    R_prevᵀ·R_now (in the moving frame), exact for any step under half a turn."""
    D = R_prev.T @ R_now
    axis = np.array([D[2, 1] - D[1, 2], D[0, 2] - D[2, 0], D[1, 0] - D[0, 1]])
    s = float(np.linalg.norm(axis))  # 2 sin(angle): atan2 keeps the small steps of a 1 ms record exact
    angle = np.arctan2(0.5 * s, 0.5 * (np.trace(D) - 1.0))
    return float((angle / s if s > 0.0 else 0.5) * axis[2])


class TwistMeter:
    """The tool's turns about z_t since the first record (one call per record), from ``start`` rad."""

    def __init__(self, start: float = 0.0) -> None:
        self.R: np.ndarray | None = None
        self.total = float(start)

    def take(self, R_tool: np.ndarray) -> float:
        if self.R is not None:
            self.total += spin_about_z(self.R, R_tool)
        self.R = np.array(R_tool, dtype=float)
        return self.total / (2 * np.pi)
