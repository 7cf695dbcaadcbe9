"""The one dense-path type: joint waypoints with the tool and cable state at each of them."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..cable.angles import gamma


class Accumulated:
    """What follows from the path-dependent readings of a sequence of states: the signed accumulators
    ``a_theta``/``a_phi`` and the tool's net turn about its axis, ``twist_deg``."""

    a_theta: np.ndarray
    a_phi: np.ndarray
    twist_deg: np.ndarray

    @property
    def gamma_deg(self) -> np.ndarray:
        return gamma(self.a_theta, self.a_phi)

    @property
    def end_accumulators(self) -> tuple[float, float, float]:
        """(A_Θ, A_φ, twist) after the last state: what the next edge or motion starts from."""
        return float(self.a_theta[-1]), float(self.a_phi[-1]), float(self.twist_deg[-1])


@dataclass(eq=False)
class DensePath(Accumulated):
    """Waypoints of one motion, consecutive joint steps <= 0.05 rad and cable turns <= 5 deg.

    ``q`` is (M, n): the moving arm's 6 joints inside the motion layer, both arms' 12 in a
    plan segment.  ``tool_pose`` (M,4,4) is world_T_tool; ``theta_deg`` the bending;
    ``a_theta``/``a_phi`` the signed accumulators after each waypoint and ``twist_deg`` the tool's
    net turn about z_t since the plan's start (degrees).
    """

    q: np.ndarray
    tool_pose: np.ndarray
    theta_deg: np.ndarray
    a_theta: np.ndarray
    a_phi: np.ndarray
    twist_deg: np.ndarray
    stats: dict = field(default_factory=dict)  # how the motion was found (search, edges, time)

    def __len__(self) -> int:
        return len(self.q)

    def with_q(self, q: np.ndarray) -> DensePath:
        """The same cable states along other joint vectors (e.g. the arm's 6 joints as 12)."""
        return DensePath(q, self.tool_pose, self.theta_deg, self.a_theta, self.a_phi, self.twist_deg, dict(self.stats))

    @classmethod
    def join(cls, paths: list[DensePath]) -> DensePath:
        """Concatenate paths of which each starts where the previous ended (kept once)."""

        def joined(attr: str) -> np.ndarray:
            return np.concatenate([getattr(p, attr)[k > 0 :] for k, p in enumerate(paths)])

        return cls(*(joined(a) for a in ("q", "tool_pose", "theta_deg", "a_theta", "a_phi", "twist_deg")))

    @classmethod
    def still(cls, q: np.ndarray, tool_pose: np.ndarray, theta_deg: float, accumulators: tuple[float, float, float]) -> DensePath:
        """Waypoints ``q`` along which the tool does not move."""
        m = len(q)
        return cls(
            q,
            np.broadcast_to(tool_pose, (m, 4, 4)).copy(),
            np.full(m, float(theta_deg)),
            *(np.full(m, float(a)) for a in accumulators),
        )
