"""The thresholds of the cable constraints, validated, and the unconstrained switch.

Bending (θ_t) and angle accumulation (Γ_t) are the paper's.  Twist is the balancer's: the drum holds the
cable's far end, so every turn of the tool about its own axis z_t while it is carried goes into the cable, and a
cable twisted half a turn or more throws a loop (``docs/method.md``, "Twist").
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from ..defaults import ACCUMULATION_MAX_DEG, BENDING_MAX_DEG, REGION_HALF_WIDTH_DEG, REGION_POLAR_MARGIN_DEG, TWIST_MAX_DEG
from ..errors import ConfigError

# (field, the key a task file writes it under, exclusive low, inclusive high)
_RANGES = (
    ("bending_max_deg", "bending.max_deg", 0.0, 180.0),
    ("accumulation_max_deg", "accumulation.max_deg", 0.0, math.inf),
    ("w_theta_deg", "accumulation.region_half_width_deg", 0.0, 180.0),
    ("w_phi_deg", "accumulation.region_polar_margin_deg", 0.0, 180.0),
    ("twist_max_deg", "twist.max_deg", 0.0, math.inf),
)


@dataclass(frozen=True)
class CableConstraints:
    """Thresholds in degrees; either constraint can be switched off (the unconstrained planner)."""

    bending: bool = True
    bending_max_deg: float = BENDING_MAX_DEG
    accumulation: bool = True
    accumulation_max_deg: float = ACCUMULATION_MAX_DEG
    w_theta_deg: float = REGION_HALF_WIDTH_DEG
    w_phi_deg: float = REGION_POLAR_MARGIN_DEG
    twist: bool = True
    twist_max_deg: float = TWIST_MAX_DEG
    cable_collision: bool = True

    def __post_init__(self) -> None:
        for name, key, low, high in _RANGES:
            value = getattr(self, name)
            if not low < value <= high:  # NaN fails every comparison
                raise ConfigError(f"{key}: {value} is out of range ({low:g}, {high:g}]")

    def without_cable(self) -> CableConstraints:
        """The same thresholds with every constraint and the cable obstacle off."""
        return dataclasses.replace(self, bending=False, accumulation=False, twist=False, cable_collision=False)

    def without_accumulation(self) -> CableConstraints:
        """The same thresholds without the two path-dependent constraints, Γ and twist (for trees that grow
        from the goal, whose paths are re-evaluated from the start)."""
        return dataclasses.replace(self, accumulation=False, twist=False)

    @property
    def path_dependent(self) -> bool:
        """Whether an edge must be evaluated from its parent's accumulators (Γ's or the twist's)."""
        return self.accumulation or self.twist

    @property
    def region_widths(self) -> tuple[float, float]:
        return (self.w_theta_deg, self.w_phi_deg)
