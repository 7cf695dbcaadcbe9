"""The plan: segments of dense waypoints, written to and read from JSON (``docs/plan-format.md``)."""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .config import validate
from .errors import ConfigError

FORMAT_VERSION = 1
STATUSES = ("success", "bending", "entanglement", "bending+entanglement", "no_solution")
SYMBOLS = {"success": "○", "bending": "×", "entanglement": "*", "bending+entanglement": "×/*", "no_solution": "⊗"}
KINDS = ("transit", "approach", "grasp", "depart", "transfer", "release", "home")


@dataclass
class Segment:
    """One motion of one arm (the other still), with the tool's state along it.

    ``holding``: the arm whose grasp carries the tool (and its accumulation) during the
    segment, None while it rests.  ``q`` is (M,12) left then right; ``tool_pose`` (M,4,4).
    """

    kind: str
    arm: str
    holding: str | None
    tcp_T_tool: np.ndarray | None
    openings: dict
    q: np.ndarray
    tool_pose: np.ndarray
    theta_deg: np.ndarray
    gamma_deg: np.ndarray

    def to_json(self) -> dict:
        return {
            "kind": self.kind,
            "arm": self.arm,
            "holding": self.holding,
            "tcp_T_tool": None if self.tcp_T_tool is None else np.asarray(self.tcp_T_tool).tolist(),
            "openings": {k: float(v) for k, v in self.openings.items()},
            "waypoints": [
                {
                    "q_left": q[:6].tolist(),
                    "q_right": q[6:].tolist(),
                    "tool_pose": T.tolist(),
                    "theta_deg": float(th),
                    "gamma_deg": float(g),
                }
                for q, T, th, g in zip(self.q, self.tool_pose, self.theta_deg, self.gamma_deg)
            ],
        }

    @classmethod
    def from_json(cls, data: dict) -> "Segment":
        wps = data["waypoints"]
        return cls(
            kind=data["kind"],
            arm=data["arm"],
            holding=data["holding"],
            tcp_T_tool=None if data["tcp_T_tool"] is None else np.array(data["tcp_T_tool"]),
            openings=dict(data.get("openings", {})),
            q=np.array([w["q_left"] + w["q_right"] for w in wps]).reshape(-1, 12),
            tool_pose=np.array([w["tool_pose"] for w in wps]).reshape(-1, 4, 4),
            theta_deg=np.array([w["theta_deg"] for w in wps]),
            gamma_deg=np.array([w["gamma_deg"] for w in wps]),
        )


@dataclass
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
            "seed": self.seed,
            "status": self.status,
            "planning_time_s": round(float(self.planning_time_s), 6),
            "anchor": np.asarray(self.anchor).tolist(),
            "thresholds": self.thresholds,
            "key_poses": self.key_poses,
            "segments": [s.to_json() for s in self.segments],
        }

    @classmethod
    def from_json(cls, data: dict) -> "Plan":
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
        )


_MAT4 = {"type": "array", "items": {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4}, "minItems": 4, "maxItems": 4}
_VEC6 = {"type": "array", "items": {"type": "number"}, "minItems": 6, "maxItems": 6}
_ARM_OR_NULL = {"enum": ["left", "right", None]}
PLAN_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "tetherplan plan",
    "type": "object",
    "required": ["format_version", "task", "mode", "seed", "status", "planning_time_s", "anchor", "thresholds", "segments"],
    "properties": {
        "format_version": {"const": FORMAT_VERSION},
        "task": {"type": "object"},
        "mode": {"enum": ["proposed", "unconstrained"]},
        "seed": {"type": "integer"},
        "status": {"enum": list(STATUSES)},
        "planning_time_s": {"type": "number", "minimum": 0},
        "anchor": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
        "thresholds": {
            "type": "object",
            "required": ["bending_deg", "accumulation_deg"],
            "properties": {"bending_deg": {"type": "number"}, "accumulation_deg": {"type": "number"}},
        },
        "key_poses": {"type": "array", "items": {"type": "string"}},
        "segments": {
            "type": "array",
            "items": {
                "type": "object",
                "required": ["kind", "arm", "holding", "tcp_T_tool", "waypoints"],
                "properties": {
                    "kind": {"enum": list(KINDS)},
                    "arm": {"enum": ["left", "right"]},
                    "holding": _ARM_OR_NULL,
                    "tcp_T_tool": {"oneOf": [_MAT4, {"type": "null"}]},
                    "openings": {"type": "object", "additionalProperties": {"type": "number"}},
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
                                "theta_deg": {"type": "number"},
                                "gamma_deg": {"type": "number"},
                            },
                        },
                    },
                },
            },
        },
    },
}


def write_plan(plan: Plan, path: Path | str) -> None:
    """Write atomically: a temporary file in the same directory, then a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(plan.to_json(), f, ensure_ascii=False)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a plan file is an ordinary file
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def read_plan(path: Path | str) -> Plan:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: file not found")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}: not a JSON plan file: {exc.msg} (line {exc.lineno})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: not a JSON plan file: expected an object")
    validate(data, PLAN_SCHEMA, path)
    return Plan.from_json(data)
