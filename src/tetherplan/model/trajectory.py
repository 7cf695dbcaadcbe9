"""The timed trajectory of one plan segment: controller-period samples and the cable state at each."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .path import Accumulated


@dataclass(eq=False)
class Trajectory(Accumulated):
    """Samples of one segment on the plan's clock, both ends included, one controller period apart.

    ``q``, ``qd``, ``qdd`` are (N, 2·dof), left arm then right; ``t`` (N,) seconds from the start
    of the plan.  ``theta_deg``, ``a_theta``, ``a_phi`` are the cable's bending and the signed
    accumulators at each sample, ``twist_deg`` the tool's net turn about z_t, carried across samples
    (and segments) as along any path.  A file written before the twist was planned has none: NaN.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    theta_deg: np.ndarray
    a_theta: np.ndarray
    a_phi: np.ndarray
    twist_deg: np.ndarray
    stats: dict = field(default_factory=dict)  # how it was made: method, deviation_rad, attempts, time_scale

    def __len__(self) -> int:
        return len(self.t)

    @property
    def start(self) -> float:
        return float(self.t[0])

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])
