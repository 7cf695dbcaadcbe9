"""The cable's angles: the paper's two constraints (Section 3) and the tool's twist, vectorised.

Bending (Eq. 1-2): the angle between the connection point's normal z_t and the cable.
Angle accumulation (Eq. 3): how far the cable direction, seen in the tool frame, has turned
while inside the accumulation region around the hand (Figure 5).  The exact reading of
Eq. 3 implemented here is written out in ``docs/method.md``.
Twist: the tool's net turn about its own axis z_t while carried, which goes into the cable (``docs/method.md``).

Directions are unit 3-vectors; angles are degrees at this module's surface.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from .. import kernels
from ..defaults import REGION_HALF_WIDTH_DEG, REGION_POLAR_MARGIN_DEG

# Between two evaluated states the cable may turn at most this much, so azimuth unwraps.
MAX_STEP_DEG = 5.0


def bending_angle(alpha: ArrayLike, beta: ArrayLike) -> float | np.ndarray:
    """theta = arccos(alpha.beta / |alpha||beta|) in degrees (Eq. 2); batches along the last axis."""
    alpha, beta = np.asarray(alpha, dtype=float), np.asarray(beta, dtype=float)
    cos = np.sum(alpha * beta, axis=-1) / (np.linalg.norm(alpha, axis=-1) * np.linalg.norm(beta, axis=-1))
    theta = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return float(theta) if np.ndim(theta) == 0 else theta


POLE = 1e-6  # a direction whose horizontal part is at most this share of its length lies along the axis


def polar_deg(b: ArrayLike) -> np.ndarray:
    """phi(b) = arccos(b_z) in [0, 180]."""
    return np.degrees(np.arccos(np.clip(np.asarray(b)[..., 2], -1.0, 1.0)))


def azimuth_deg(b: ArrayLike) -> np.ndarray:
    """Theta(b) = atan2(b_y, b_x) in (-180, 180]."""
    b = np.asarray(b)
    return np.degrees(np.arctan2(b[..., 1], b[..., 0]))


def wrap_deg(angle: ArrayLike) -> np.ndarray:
    """Wrap to [-180, 180)."""
    return (np.asarray(angle) + 180.0) % 360.0 - 180.0


@dataclass(frozen=True)
class AccumulationRegion:
    """The region of cable directions around the hand where turning counts (Figure 5).

    A direction b is inside when |wrap(Theta(b) - Theta_H)| <= w_theta and
    phi(b) >= phi_H - w_phi.  ``hand`` names the point the region is centred on: ``flange``
    (the holding arm's ``tool0`` origin, plan format 2) or ``tcp`` (format 1 files).
    """

    theta_h_deg: float
    phi_h_deg: float
    w_theta_deg: float = REGION_HALF_WIDTH_DEG
    w_phi_deg: float = REGION_POLAR_MARGIN_DEG
    hand: str = "flange"

    @classmethod
    def from_hand(
        cls,
        hand_dir_tool_frame: ArrayLike,
        w_theta_deg: float = REGION_HALF_WIDTH_DEG,
        w_phi_deg: float = REGION_POLAR_MARGIN_DEG,
        hand: str = "flange",
    ) -> AccumulationRegion:
        """The region around the direction p_c -> hand point, in the tool frame.  A hand on the tool's
        axis has no azimuth: its region is the cap of every azimuth (w_Θ = 180)."""
        h = np.asarray(hand_dir_tool_frame, dtype=float)
        h = h / np.linalg.norm(h)
        if np.hypot(h[0], h[1]) <= POLE:  # its azimuth would be atan2 of rounding errors: record 0
            return cls(0.0, float(polar_deg(h)), 180.0, w_phi_deg, hand)
        return cls(float(azimuth_deg(h)), float(polar_deg(h)), w_theta_deg, w_phi_deg, hand)

    @classmethod
    def for_grasp(
        cls,
        tcp_T_tool: np.ndarray,
        tool0_T_tcp: np.ndarray,
        widths: tuple[float, float] = (REGION_HALF_WIDTH_DEG, REGION_POLAR_MARGIN_DEG),
        hand: str = "flange",
    ) -> AccumulationRegion:
        """The region of a grasp: h = R_tᵀ (p_hand − p_c) / |p_hand − p_c|, the hand point at the
        flange (``tool0``, where the gripper and the wrist are) or, for format 1 files, the TCP."""
        tool_T_tcp = np.linalg.inv(tcp_T_tool)
        tool_T_hand = tool_T_tcp @ np.linalg.inv(tool0_T_tcp) if hand == "flange" else tool_T_tcp
        return cls.from_hand(tool_T_hand[:3, 3], *widths, hand=hand)

    def to_json(self) -> dict:
        return {
            "theta_h_deg": self.theta_h_deg,
            "phi_h_deg": self.phi_h_deg,
            "w_theta_deg": self.w_theta_deg,
            "w_phi_deg": self.w_phi_deg,
            "hand": self.hand,
        }

    @classmethod
    def from_json(cls, data: dict) -> AccumulationRegion:
        return cls(
            float(data["theta_h_deg"]),
            float(data["phi_h_deg"]),
            float(data["w_theta_deg"]),
            float(data["w_phi_deg"]),
            data.get("hand", "flange"),
        )

    @cached_property
    def as_array(self) -> np.ndarray:
        """(Θ_H, φ_H, w_Θ, w_φ): what the compiled kernels take."""
        return np.array([self.theta_h_deg, self.phi_h_deg, self.w_theta_deg, self.w_phi_deg])

    def contains(self, b: ArrayLike) -> bool | np.ndarray:
        b = np.asarray(b, dtype=float)
        pole = np.hypot(b[..., 0], b[..., 1]) <= POLE * np.linalg.norm(b, axis=-1)  # along the axis: every azimuth
        inside = (pole | (np.abs(wrap_deg(azimuth_deg(b) - self.theta_h_deg)) <= self.w_theta_deg)) & (
            polar_deg(b) >= self.phi_h_deg - self.w_phi_deg
        )
        return bool(inside) if inside.ndim == 0 else inside


def accumulate(cable_dirs: ArrayLike, region: AccumulationRegion, start: tuple[float, float] = (0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """Signed accumulators (A_theta, A_phi) in degrees after each direction of a sequence.

    Step j counts when b_{j-1} or b_j is in the region; it adds the wrapped azimuth change to
    A_theta and the polar change to A_phi.  A direction along the tool's axis (horizontal part at most
    POLE of its length) has no azimuth: a step to or from it adds no azimuth change.  Outside the region the accumulators keep their
    values: that memory is what makes a cable that sweeps across the arm count.  Compiled:
    ``tetherplan.kernels.accumulate``.
    """
    b = np.ascontiguousarray(np.atleast_2d(cable_dirs), dtype=float)
    return kernels.accumulate(b, region.as_array, float(start[0]), float(start[1]))


def cable_directions(world_T_tool: np.ndarray, anchor: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cable directions b (N,3) in the tool frame and bending angles θ (N,) in degrees of the
    tool poses world_T_tool (N,4,4) with the cable taut to ``anchor`` (Eq. 1-2; compiled)."""
    return kernels.cable(np.ascontiguousarray(world_T_tool, dtype=float), np.asarray(anchor, dtype=float))


def gamma(a_theta: ArrayLike, a_phi: ArrayLike) -> np.ndarray:
    """Gamma = |A_theta| + |A_phi| (Eq. 3 with sign-memory functions, split at zero crossings)."""
    return np.abs(a_theta) + np.abs(a_phi)


def accumulation(cable_dirs: ArrayLike, region: AccumulationRegion, start: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """Gamma in degrees after each of the N cable directions (N,3) in the tool frame."""
    return gamma(*accumulate(cable_dirs, region, start))


def twist_deg(world_T_tool: np.ndarray, start: float = 0.0) -> np.ndarray:
    """The tool's net turn about z_t (degrees) after each pose of a sequence (N,4,4), from ``start``: the
    z component of the rotation vector between consecutive frames, summed (compiled: ``kernels.spin``)."""
    return kernels.spin(np.ascontiguousarray(np.reshape(world_T_tool, (-1, 4, 4)), dtype=float), float(start))


def max_step_deg(cable_dirs: ArrayLike) -> float:
    """The largest angle between consecutive directions of a sequence."""
    return float(kernels.max_step(np.ascontiguousarray(np.atleast_2d(cable_dirs), dtype=float)))
