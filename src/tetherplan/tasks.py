"""Task files: the start pose, the goals in order, arms, constraints and planner settings.

``config/tasks/*.yaml`` hold tasks; ``task_for_goals([5, 2])`` builds one from the default
benchmark poses in ``config/goals.yaml``.  Validation errors name the file and the key.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .config import DEFAULT_CONFIG_DIR, POSE_SCHEMA, _obj, read_yaml, resolve_path, validate
from .errors import ConfigError
from .geometry import pose_from_dict
from .held_tool import CableConstraints

_LIMIT = {"type": "object", "properties": {"enabled": {"type": "boolean"}, "max_deg": {"type": "number"}}, "additionalProperties": False}
_ARM = {"enum": ["left", "right"]}
TASK_SCHEMA = {
    "type": "object",
    "properties": {
        "name": {"type": "string"},
        "scene": {"type": "string"},
        "start": POSE_SCHEMA,
        "goals": {"type": "array", "items": POSE_SCHEMA, "minItems": 1},
        "handovers": {"type": "array", "items": POSE_SCHEMA},
        "pick_arm": _ARM,
        "place_arm": _ARM,
        "constraints": {
            "type": "object",
            "properties": {
                "bending": _LIMIT,
                "accumulation": {**_LIMIT, "properties": {**_LIMIT["properties"], "region_half_width_deg": {"type": "number"}, "region_polar_margin_deg": {"type": "number"}}},
            },
            "additionalProperties": False,
        },
        "planner": {
            "type": "object",
            "properties": {
                "name": {"enum": ["RRT"]},
                "time_limit_s": {"type": "number", "exclusiveMinimum": 0},
                "motion_time_limit_s": {"type": "number", "exclusiveMinimum": 0},
                "motion_edge_budget": {"type": "integer", "minimum": 1},
                "seed": {"type": "integer", "minimum": 0},
            },
            "additionalProperties": False,
        },
    },
    "required": ["name", "start", "goals"],
    "additionalProperties": False,
}
GOALS_SCHEMA = _obj(
    {
        "start": POSE_SCHEMA,
        "goals": {"type": "array", "items": POSE_SCHEMA, "minItems": 1},
        "handovers": {"type": "array", "items": POSE_SCHEMA, "minItems": 1},
    }
)


@dataclass
class Task:
    name: str
    scene: Path | None
    start: np.ndarray
    goals: list[np.ndarray]
    handovers: list[np.ndarray]
    pick_arm: str = "left"
    place_arm: str = "right"
    constraints: CableConstraints = field(default_factory=CableConstraints)
    time_limit_s: float = 60.0
    motion_time_limit_s: float = 5.0  # hard cap per motion; the edge budget normally ends it first
    motion_edge_budget: int = 2500
    seed: int = 0
    source: dict = field(default_factory=dict)  # the task as written, echoed into plan files
    goal_names: list[str] = field(default_factory=list)

    def __post_init__(self):
        if not self.goal_names:
            self.goal_names = [f"goal{i}" for i in range(1, len(self.goals) + 1)]

    def unconstrained(self) -> CableConstraints:
        c = self.constraints
        return CableConstraints(False, c.bending_max_deg, False, c.accumulation_max_deg, c.w_theta_deg, c.w_phi_deg, False)


def _default_poses() -> dict:
    path = DEFAULT_CONFIG_DIR / "goals.yaml"
    data = read_yaml(path)
    validate(data, GOALS_SCHEMA, path)
    return data


def _constraints(data: dict, path) -> CableConstraints:
    bend, acc = data.get("bending", {}), data.get("accumulation", {})
    try:
        return CableConstraints(
            bending=bend.get("enabled", True),
            bending_max_deg=float(bend.get("max_deg", 120.0)),
            accumulation=acc.get("enabled", True),
            accumulation_max_deg=float(acc.get("max_deg", 90.0)),
            w_theta_deg=float(acc.get("region_half_width_deg", 45.0)),
            w_phi_deg=float(acc.get("region_polar_margin_deg", 45.0)),
        )
    except ConfigError as exc:
        raise ConfigError(f"{path}: constraints.{exc}") from None


def task_from_dict(data: dict, path: Path | str, base_dir: Path | None = None) -> Task:
    validate(data, TASK_SCHEMA, path)
    handovers = data.get("handovers") or _default_poses()["handovers"]
    planner = data.get("planner", {})
    scene = None
    if "scene" in data:
        scene = resolve_path(data["scene"], base_dir or Path.cwd(), "scene", path)
    return Task(
        name=data["name"],
        scene=scene,
        start=pose_from_dict(data["start"]),
        goals=[pose_from_dict(g) for g in data["goals"]],
        handovers=[pose_from_dict(h) for h in handovers],
        pick_arm=data.get("pick_arm", "left"),
        place_arm=data.get("place_arm", "right"),
        constraints=_constraints(data.get("constraints", {}), path),
        time_limit_s=float(planner.get("time_limit_s", 60.0)),
        motion_time_limit_s=float(planner.get("motion_time_limit_s", 5.0)),
        motion_edge_budget=int(planner.get("motion_edge_budget", 2500)),
        seed=int(planner.get("seed", 0)),
        source=data,
    )


def load_task(path: Path | str) -> Task:
    path = Path(path)
    return task_from_dict(read_yaml(path), path, path.resolve().parent)


def task_for_goals(goal_ids: list[int]) -> Task:
    """A benchmark task: the default start, the numbered default goals in order."""
    poses = _default_poses()
    known = {k + 1: v for k, v in enumerate(poses["goals"])}
    missing = [g for g in goal_ids if g not in known]
    if missing or not goal_ids:
        raise ConfigError(f"unknown goal {missing[0] if missing else '(none)'}: the default goals are {sorted(known)}")
    data = {
        "name": "goal" + "+".join(map(str, goal_ids)),
        "start": poses["start"],
        "goals": [known[g] for g in goal_ids],
        "handovers": poses["handovers"],
        "pick_arm": "left",
        "place_arm": "right",
    }
    task = task_from_dict(data, DEFAULT_CONFIG_DIR / "goals.yaml")
    task.goal_names = [f"goal{g}" for g in goal_ids]
    return task
