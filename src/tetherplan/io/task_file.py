"""Task files: the start pose, the goals in order, arms, constraints and planner settings.

``config/tasks/*.yaml`` hold tasks; ``task_for_goals([5, 2])`` builds one from the default
benchmark poses in ``config/goals.yaml``.  Validation errors name the file and the key.
"""

from __future__ import annotations

from pathlib import Path

from .. import defaults as D
from ..cable.constraints import CableConstraints
from ..errors import ConfigError
from ..files.schema import POSE_SCHEMA, read_yaml, resolve_path, strict_object, validate
from ..model.task import Task
from ..scene.config import DEFAULT_CONFIG_DIR, load_scene
from ..scene.geometry import pose_from_dict

_LIMIT = {"type": "object", "properties": {"enabled": {"type": "boolean"}, "max_deg": {"type": "number"}}, "additionalProperties": False}
_REGION = {"region_half_width_deg": {"type": "number"}, "region_polar_margin_deg": {"type": "number"}}
_ARM = {"enum": ["left", "right"]}
TASK_SCHEMA = {
    "type": "object",
    "properties": {
        "name": {"type": "string"},
        "scene": {"type": "string"},
        "start": POSE_SCHEMA,
        "goals": {"type": "array", "items": POSE_SCHEMA, "minItems": 1, "maxItems": 32},
        "handovers": {"type": "array", "items": POSE_SCHEMA, "maxItems": 64},
        "pick_arm": _ARM,
        "place_arm": _ARM,
        "end": {"enum": list(D.ENDS)},
        "constraints": {
            "type": "object",
            "properties": {
                "bending": _LIMIT,
                "accumulation": {**_LIMIT, "properties": {**_LIMIT["properties"], **_REGION}},
                "twist": _LIMIT,
            },
            "additionalProperties": False,
        },
        "planner": {
            "type": "object",
            "properties": {
                "name": {"type": "string", "minLength": 1},
                "objective": {"enum": list(D.OBJECTIVES)},
                "time_limit_s": {"type": "number", "exclusiveMinimum": 0},
                "motion_time_limit_s": {"type": "number", "exclusiveMinimum": 0},
                "motion_edge_budget": {"type": "integer", "minimum": 1},
                "seed": {"type": "integer", "minimum": 0, "maximum": D.MAX_SEED},
            },
            "additionalProperties": False,
        },
    },
    "required": ["name", "start", "goals"],
    "additionalProperties": False,
}
GOALS_SCHEMA = strict_object(
    {
        "start": POSE_SCHEMA,
        "goals": {"type": "array", "items": POSE_SCHEMA, "minItems": 1},
        "handovers": {"type": "array", "items": POSE_SCHEMA, "minItems": 1},
    }
)


def benchmark_poses(path: Path | None = None) -> dict:
    """A cell's benchmark poses file (default: the dual UR3's ``config/goals.yaml``), validated."""
    path = path or DEFAULT_CONFIG_DIR / "goals.yaml"
    data = read_yaml(path)
    validate(data, GOALS_SCHEMA, path)
    return data


def _constraints(data: dict, path: Path | str) -> CableConstraints:
    bend, acc, twist = data.get("bending", {}), data.get("accumulation", {}), data.get("twist", {})
    try:
        return CableConstraints(
            bending=bend.get("enabled", True),
            bending_max_deg=float(bend.get("max_deg", D.BENDING_MAX_DEG)),
            accumulation=acc.get("enabled", True),
            accumulation_max_deg=float(acc.get("max_deg", D.ACCUMULATION_MAX_DEG)),
            w_theta_deg=float(acc.get("region_half_width_deg", D.REGION_HALF_WIDTH_DEG)),
            w_phi_deg=float(acc.get("region_polar_margin_deg", D.REGION_POLAR_MARGIN_DEG)),
            twist=twist.get("enabled", True),
            twist_max_deg=float(twist.get("max_deg", D.TWIST_MAX_DEG)),
        )
    except ConfigError as exc:
        raise ConfigError(f"{path}: constraints.{exc}") from None


def task_from_dict(data: dict, path: Path | str, base_dir: Path | None = None, cell: Path | str | None = None) -> Task:
    """A task from its parsed YAML; ``path`` names it in errors, ``base_dir`` resolves ``scene``;
    ``cell`` (a command line's ``--cell``) replaces the task's cell file."""
    validate(data, TASK_SCHEMA, path)
    planner = data.get("planner", {})
    scene = Path(cell).resolve() if cell is not None else None
    if scene is None and "scene" in data:
        scene = resolve_path(data["scene"], base_dir or Path.cwd(), "scene", path)
    handovers = data.get("handovers") or benchmark_poses(load_scene(scene).poses if scene else None)["handovers"]
    return Task(
        name=data["name"],
        scene=scene,
        start=pose_from_dict(data["start"]),
        goals=[pose_from_dict(g) for g in data["goals"]],
        handovers=[pose_from_dict(h) for h in handovers],
        pick_arm=data.get("pick_arm", D.PICK_ARM),
        place_arm=data.get("place_arm", D.PLACE_ARM),
        end=data.get("end", D.END),
        constraints=_constraints(data.get("constraints", {}), path),
        planner=planner.get("name", D.PLANNER),
        objective=planner.get("objective"),
        time_limit_s=float(planner.get("time_limit_s", D.TASK_TIME_LIMIT_S)),
        motion_time_limit_s=float(planner.get("motion_time_limit_s", D.MOTION_TIME_LIMIT_S)),
        motion_edge_budget=int(planner.get("motion_edge_budget", D.EDGE_BUDGET)),
        seed=int(planner.get("seed", D.SEED)),
        source=data,
        path=Path(path),
    )


def load_task(path: Path | str, cell: Path | str | None = None) -> Task:
    """Read and validate a task file (``cell``: plan it in this cell file instead of its own)."""
    path = Path(path)
    return task_from_dict(read_yaml(path), path, path.resolve().parent, cell)


def task_for_goals(goal_ids: list[int], scene: Path | str | None = None) -> Task:
    """A benchmark task of a cell (default: the dual UR3): its start, its numbered goals in order."""
    source = load_scene(scene).poses if scene else DEFAULT_CONFIG_DIR / "goals.yaml"
    poses = benchmark_poses(source)
    known = {k + 1: v for k, v in enumerate(poses["goals"])}
    missing = [g for g in goal_ids if g not in known]
    if missing or not goal_ids:
        raise ConfigError(f"unknown goal {missing[0] if missing else '(none)'}: {source} has goals {sorted(known)}")
    data = {
        "name": "goal" + "+".join(map(str, goal_ids)),
        "start": poses["start"],
        "goals": [known[g] for g in goal_ids],
        "handovers": poses["handovers"],
        "pick_arm": D.PICK_ARM,
        "place_arm": D.PLACE_ARM,
        **({"scene": str(Path(scene).resolve())} if scene else {}),
    }
    task = task_from_dict(data, source)
    task.goal_names = [f"goal{g}" for g in goal_ids]
    return task
