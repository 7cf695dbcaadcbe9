"""The plan: segments of one arm's motion each, with the tool's and the cable's state along them.

What the planner produces and every later stage reads; ``tetherplan.io.plan_file`` writes and reads it as
JSON (``docs/plan-format.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from ..cable.angles import AccumulationRegion
from ..deprecation import renamed_attribute
from .path import DensePath
from .trajectory import Trajectory

FORMAT_VERSION = 4  # the plan file's newest format: what a plan made here is written as
STATUSES = ("success", "bending", "entanglement", "bending+entanglement", "no_solution")
SYMBOLS = {"success": "○", "bending": "×", "entanglement": "*", "bending+entanglement": "×/*", "no_solution": "⊗"}
KINDS = ("transit", "approach", "grasp", "depart", "transfer", "release", "home")


@dataclass(frozen=True)
class Thresholds:
    """The cable limits a plan was made and labelled against [deg]: θ_t, Γ_t, the twist's (None: the twist was not
    limited) and the accumulation region's widths (None: a format 1 file, which did not record them).  The names are
    the task's ``constraints`` keys: ``bending.max_deg`` is ``bending_max_deg``."""

    bending_max_deg: float
    accumulation_max_deg: float
    twist_max_deg: float | None = None
    region_half_width_deg: float | None = None
    region_polar_margin_deg: float | None = None

    def items(self) -> list[tuple[str, float]]:
        """(name, value) of every limit recorded, in field order."""
        return [(f.name, getattr(self, f.name)) for f in fields(self) if getattr(self, f.name) is not None]


def label(max_theta: float, max_gamma: float, thresholds: Thresholds) -> str:
    """The paper's Table 1 outcome of a plan from its worst θ and Γ."""
    bent = max_theta > thresholds.bending_max_deg + 1e-9
    tangled = max_gamma > thresholds.accumulation_max_deg + 1e-9
    return {(False, False): "success", (True, False): "bending", (False, True): "entanglement"}.get((bent, tangled), "bending+entanglement")


def twist_limit_text(thresholds: Thresholds) -> str:
    """How a plan's twist was limited, for a summary line: "limit 150°", or "not limited"."""
    return "not limited" if thresholds.twist_max_deg is None else f"limit {thresholds.twist_max_deg:g}°"


@dataclass(eq=False)
class Segment:
    """One motion of one arm (the other still), with the tool's state along it.

    ``holding``: the arm whose grasp carries the tool (and its accumulation) during the
    segment, None while it rests.  ``path.q`` is (M, 2·dof), left arm then right.
    """

    kind: str
    arm: str
    holding: str | None
    tcp_T_tool: np.ndarray | None
    openings: dict
    path: DensePath
    region: AccumulationRegion | None = None  # the accumulation region of the holder's grasp
    trajectory: Trajectory | None = None  # the timed samples the robot runs (format 3)

    @property
    def q(self) -> np.ndarray:
        return self.path.q

    @property
    def tool_pose(self) -> np.ndarray:
        return self.path.tool_pose

    @property
    def theta_deg(self) -> np.ndarray:
        return self.path.theta_deg

    @property
    def gamma_deg(self) -> np.ndarray:
        return self.path.gamma_deg

    @property
    def twist_deg(self) -> np.ndarray:
        return self.path.twist_deg


@dataclass(eq=False)
class Plan:
    task: dict
    mode: str
    seed: int
    status: str
    planning_time_s: float
    anchor: np.ndarray
    thresholds: Thresholds
    segments: list[Segment] = field(default_factory=list)
    key_poses: list[str] = field(default_factory=list)
    planner: str = ""
    objective: str = ""
    cell: dict = field(default_factory=dict)  # {"path", "digest"} of the cell the plan was made in
    failures: dict = field(default_factory=dict)  # why chains were given up on the way, "kind: reason" -> count
    first_failure: str = ""  # the first motion that failed, with arm and segment kind
    joint_names: list[str] = field(default_factory=list)  # the columns of every q, left arm first
    limits: dict = field(default_factory=dict)  # the joint limits the trajectory keeps (MotionLimits.to_json)
    timing: dict = field(default_factory=dict)  # seconds spent on parameterization and re-verification
    physics: dict = field(default_factory=dict)  # the physics check's candidates (plan --physics-check), else empty
    format_version: int = FORMAT_VERSION  # the version read; files are always written in the newest

    scene = renamed_attribute("scene", "cell", "0.10")

    @property
    def symbol(self) -> str:
        return SYMBOLS[self.status]

    def waypoints(self) -> int:
        return sum(len(s.q) for s in self.segments)

    @property
    def timed(self) -> bool:
        """Whether every segment has its trajectory (format 3 plans with segments)."""
        return bool(self.segments) and all(s.trajectory is not None for s in self.segments)

    @property
    def duration_s(self) -> float:
        """How long the robot takes to run the plan (0 for an untimed plan)."""
        return float(self.segments[-1].trajectory.t[-1]) if self.timed else 0.0

    def max_theta(self) -> float:
        """The worst bending over the waypoints and, where timed, the trajectory samples."""
        return max((float(a.max()) for s in self.segments for a in _both(s, "theta_deg")), default=0.0)

    def max_gamma(self) -> float:
        return max((float(a.max()) for s in self.segments for a in _both(s, "gamma_deg")), default=0.0)

    def max_twist(self) -> float:
        """The tool's largest net turn about z_t [deg] over the waypoints and the samples that record it."""
        return max((float(np.nanmax(np.abs(a), initial=0.0)) for s in self.segments for a in _both(s, "twist_deg")), default=0.0)


def _both(seg: Segment, attr: str) -> list[np.ndarray]:
    arrays = [getattr(seg.path, attr)] if len(seg.q) else []
    if seg.trajectory is not None and len(seg.trajectory):
        arrays.append(getattr(seg.trajectory, attr))
    return arrays
