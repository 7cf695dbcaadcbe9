"""The plan: segments of dense waypoints, written to and read from JSON (``docs/plan-format.md``)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..cable.angles import AccumulationRegion
from ..errors import ConfigError
from ..motion.path import DensePath
from .files import write_atomic
from .schema import read_text, validate

FORMAT_VERSION = 2
MAX_PLAN_BYTES = 500_000_000
READABLE_VERSIONS = (1, 2)
STATUSES = ("success", "bending", "entanglement", "bending+entanglement", "no_solution")
SYMBOLS = {"success": "○", "bending": "×", "entanglement": "*", "bending+entanglement": "×/*", "no_solution": "⊗"}
KINDS = ("transit", "approach", "grasp", "depart", "transfer", "release", "home")


def label(max_theta: float, max_gamma: float, thresholds: dict) -> str:
    """The paper's Table 1 outcome of a plan from its worst θ and Γ."""
    bent = max_theta > thresholds["bending_deg"] + 1e-9
    tangled = max_gamma > thresholds["accumulation_deg"] + 1e-9
    return {(False, False): "success", (True, False): "bending", (False, True): "entanglement"}.get((bent, tangled), "bending+entanglement")


@dataclass(eq=False)
class Segment:
    """One motion of one arm (the other still), with the tool's state along it.

    ``holding``: the arm whose grasp carries the tool (and its accumulation) during the
    segment, None while it rests.  ``path.q`` is (M,12), left then right.
    """

    kind: str
    arm: str
    holding: str | None
    tcp_T_tool: np.ndarray | None
    openings: dict
    path: DensePath
    region: AccumulationRegion | None = None  # the accumulation region of the holder's grasp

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

    def to_json(self) -> dict:
        p = self.path
        return {
            "kind": self.kind,
            "arm": self.arm,
            "holding": self.holding,
            "tcp_T_tool": None if self.tcp_T_tool is None else np.asarray(self.tcp_T_tool).tolist(),
            "openings": {k: float(v) for k, v in sorted(self.openings.items())},
            **({"region": self.region.to_json()} if self.region is not None else {}),
            "motion": {k: v for k, v in p.stats.items() if k in ("planner", "search", "edges")},
            "waypoints": [
                {
                    "q_left": q[:6].tolist(),
                    "q_right": q[6:].tolist(),
                    "tool_pose": T.tolist(),
                    "theta_deg": float(th),
                    "gamma_deg": float(g),
                    "a_theta_deg": float(at),
                    "a_phi_deg": float(ap),
                }
                for q, T, th, g, at, ap in zip(p.q, p.tool_pose, p.theta_deg, p.gamma_deg, p.a_theta, p.a_phi)
            ],
        }

    @classmethod
    def from_json(cls, data: dict) -> Segment:
        wps = data["waypoints"]
        gamma = np.array([w["gamma_deg"] for w in wps])
        # Format 1 stored Γ only: as (A_Θ, A_φ) = (Γ, 0) it reads back as the same Γ.
        a_theta = np.array([w.get("a_theta_deg", w["gamma_deg"]) for w in wps])
        a_phi = np.array([w.get("a_phi_deg", 0.0) for w in wps])
        path = DensePath(
            q=np.array([w["q_left"] + w["q_right"] for w in wps]).reshape(-1, 12),
            tool_pose=np.array([w["tool_pose"] for w in wps]).reshape(-1, 4, 4),
            theta_deg=np.array([w["theta_deg"] for w in wps]),
            a_theta=a_theta,
            a_phi=a_phi,
            stats=dict(data.get("motion", {})),
        )
        if not np.allclose(path.gamma_deg, gamma, atol=1e-9):
            raise ConfigError(f"segment {data['kind']} ({data['arm']}): gamma_deg disagrees with a_theta_deg and a_phi_deg")
        tcp_T_tool = None if data["tcp_T_tool"] is None else np.array(data["tcp_T_tool"])
        region = AccumulationRegion.from_json(data["region"]) if "region" in data else None
        return cls(data["kind"], data["arm"], data["holding"], tcp_T_tool, dict(data.get("openings", {})), path, region)


@dataclass(eq=False)
class Plan:
    task: dict
    mode: str
    seed: int
    status: str
    planning_time_s: float
    anchor: np.ndarray
    thresholds: dict
    segments: list[Segment] = field(default_factory=list)
    key_poses: list[str] = field(default_factory=list)
    planner: str = ""
    objective: str = ""
    scene: dict = field(default_factory=dict)  # {"path", "digest"} of the cell the plan was made in
    failures: dict = field(default_factory=dict)  # why chains were given up on the way, "kind: reason" -> count
    first_failure: str = ""  # the first motion that failed, with arm and segment kind
    format_version: int = FORMAT_VERSION  # the version read; files are always written in the newest

    @property
    def symbol(self) -> str:
        return SYMBOLS[self.status]

    def waypoints(self) -> int:
        return sum(len(s.q) for s in self.segments)

    def max_theta(self) -> float:
        return max((float(s.theta_deg.max()) for s in self.segments if len(s.q)), default=0.0)

    def max_gamma(self) -> float:
        return max((float(s.gamma_deg.max()) for s in self.segments if len(s.q)), default=0.0)

    def to_json(self) -> dict:
        return {
            "format_version": FORMAT_VERSION,
            "task": self.task,
            "mode": self.mode,
            "planner": self.planner,
            "objective": self.objective,
            "scene": self.scene,
            "failures": self.failures,
            "first_failure": self.first_failure,
            "seed": self.seed,
            "status": self.status,
            "planning_time_s": round(float(self.planning_time_s), 6),
            "anchor": np.asarray(self.anchor).tolist(),
            "thresholds": self.thresholds,
            "key_poses": self.key_poses,
            "segments": [s.to_json() for s in self.segments],
        }

    @classmethod
    def from_json(cls, data: dict) -> Plan:
        return cls(
            task=data["task"],
            mode=data["mode"],
            seed=data["seed"],
            status=data["status"],
            planning_time_s=data["planning_time_s"],
            anchor=np.array(data["anchor"]),
            thresholds=data["thresholds"],
            segments=[Segment.from_json(s) for s in data["segments"]],
            key_poses=list(data.get("key_poses", [])),
            planner=data.get("planner", ""),
            objective=data.get("objective", ""),
            scene=dict(data.get("scene", {})),
            failures=dict(data.get("failures", {})),
            first_failure=data.get("first_failure", ""),
            format_version=int(data["format_version"]),
        )


_NUMBER = {"type": "number"}
_MAT4 = {"type": "array", "items": {"type": "array", "items": _NUMBER, "minItems": 4, "maxItems": 4}, "minItems": 4, "maxItems": 4}
_VEC6 = {"type": "array", "items": _NUMBER, "minItems": 6, "maxItems": 6}
_ARM_OR_NULL = {"enum": ["left", "right", None]}
PLAN_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "tetherplan plan",
    "type": "object",
    "required": ["format_version", "task", "mode", "seed", "status", "planning_time_s", "anchor", "thresholds", "segments"],
    "properties": {
        "format_version": {"enum": list(READABLE_VERSIONS)},
        "task": {"type": "object"},
        "mode": {"enum": ["proposed", "unconstrained"]},
        "planner": {"type": "string"},
        "objective": {"enum": ["", "shortest", "low_torque"]},
        "failures": {"type": "object", "additionalProperties": {"type": "integer", "minimum": 0}},
        "first_failure": {"type": "string"},
        "scene": {
            "type": "object",
            "properties": {"path": {"type": "string"}, "digest": {"type": "string"}},
            "additionalProperties": False,
        },
        "seed": {"type": "integer"},
        "status": {"enum": list(STATUSES)},
        "planning_time_s": {"type": "number", "minimum": 0},
        "anchor": {"type": "array", "items": _NUMBER, "minItems": 3, "maxItems": 3},
        "thresholds": {
            "type": "object",
            "required": ["bending_deg", "accumulation_deg"],
            "properties": {"bending_deg": _NUMBER, "accumulation_deg": _NUMBER},
        },
        "key_poses": {"type": "array", "items": {"type": "string"}},
        "segments": {
            "type": "array",
            "items": {
                "type": "object",
                "required": ["kind", "arm", "holding", "tcp_T_tool", "waypoints"],
                "if": {"properties": {"holding": {"enum": ["left", "right"]}}},
                "then": {"properties": {"tcp_T_tool": _MAT4}},
                "properties": {
                    "kind": {"enum": list(KINDS)},
                    "arm": {"enum": ["left", "right"]},
                    "holding": _ARM_OR_NULL,
                    "tcp_T_tool": {"oneOf": [_MAT4, {"type": "null"}]},
                    "openings": {"type": "object", "additionalProperties": _NUMBER},
                    "region": {
                        "type": "object",
                        "required": ["theta_h_deg", "phi_h_deg", "w_theta_deg", "w_phi_deg", "hand"],
                        "properties": {
                            "theta_h_deg": _NUMBER,
                            "phi_h_deg": _NUMBER,
                            "w_theta_deg": _NUMBER,
                            "w_phi_deg": _NUMBER,
                            "hand": {"enum": ["flange", "tcp"]},
                        },
                        "additionalProperties": False,
                    },
                    "motion": {
                        "type": "object",
                        "properties": {"planner": {"type": "string"}, "search": {"type": "string"}, "edges": {"type": "integer"}},
                    },
                    "waypoints": {
                        "type": "array",
                        "minItems": 1,
                        "items": {
                            "type": "object",
                            "required": ["q_left", "q_right", "tool_pose", "theta_deg", "gamma_deg"],
                            "properties": {
                                "q_left": _VEC6,
                                "q_right": _VEC6,
                                "tool_pose": _MAT4,
                                "theta_deg": _NUMBER,
                                "gamma_deg": _NUMBER,
                                "a_theta_deg": _NUMBER,
                                "a_phi_deg": _NUMBER,
                            },
                        },
                    },
                },
            },
        },
    },
}


def write_plan(plan: Plan, path: Path | str) -> Path:
    """Write the plan file atomically (a temporary file beside it, then a rename)."""
    return write_atomic(path, json.dumps(plan.to_json(), ensure_ascii=False))


def read_plan(path: Path | str) -> Plan:
    """Read and validate a plan file (format 1 or 2)."""
    path = Path(path)
    text = read_text(path, "plan file", MAX_PLAN_BYTES)
    try:
        data = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise ConfigError(f"{path}: not a JSON plan file: {getattr(exc, 'msg', exc)}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: not a JSON plan file: expected an object")
    validate(data, PLAN_SCHEMA, path)
    try:
        return Plan.from_json(data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
