"""The timed trajectory of one plan segment: controller-period samples and the cable state at each."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..motion.path import Accumulated

DIGITS = 9  # samples are rounded when made, so what is verified is what the file holds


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

    def to_json(self) -> dict:
        return {
            "start_s": self.start,
            "duration_s": self.duration,
            "stats": self.stats,
            "t": self.t.tolist(),
            "q": self.q.tolist(),
            "qd": self.qd.tolist(),
            "qdd": self.qdd.tolist(),
            "theta_deg": self.theta_deg.tolist(),
            "a_theta_deg": self.a_theta.tolist(),
            "a_phi_deg": self.a_phi.tolist(),
            "twist_deg": self.twist_deg.tolist(),
        }

    @classmethod
    def from_json(cls, data: dict) -> Trajectory:
        def rows(key: str, per_joint: bool = False) -> np.ndarray:
            a = np.asarray(data[key], dtype=float)  # read_plan has checked shapes and finiteness
            return a.reshape(len(a), -1) if per_joint else a.reshape(-1)

        return cls(
            rows("t"),
            rows("q", True),
            rows("qd", True),
            rows("qdd", True),
            rows("theta_deg"),
            rows("a_theta_deg"),
            rows("a_phi_deg"),
            rows("twist_deg") if "twist_deg" in data else np.full(len(data["t"]), np.nan),
            dict(data.get("stats", {})),
        )


def rounded(x: np.ndarray) -> np.ndarray:
    return np.round(np.asarray(x, dtype=float), DIGITS)
