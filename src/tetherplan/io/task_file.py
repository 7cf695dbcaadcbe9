"""Task files: the start pose, the goals in order, arms, constraints and planner settings.

``config/tasks/*.yaml`` hold tasks; ``task_for_goals([5, 2])`` builds one from the default
benchmark poses in ``config/goals.yaml``.  Validation errors name the file and the key.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import defaults as D
from ..cable.constraints import CableConstraints
from ..cell.config import DEFAULT_CONFIG_DIR, load_cell
from ..cell.geometry import matrix_to_quat_wxyz, pose_from_dict
from ..errors import ConfigError
from ..files.schema import POSE_SCHEMA, read_yaml, resolve_path, strict_object, validate
from ..model.plan import Plan
from ..model.task import Task

_LIMIT = {"type": "object", "properties": {"enabled": {"type": "boolean"}, "max_deg": {"type": "number"}}, "additionalProperties": False}
_REGION = {"region_half_width_deg": {"type": "number"}, "region_polar_margin_deg": {"type": "number"}}
_ARM = {"enum": ["left", "right"]}
_JOINTS = {"type": "array", "items": {"type": "number"}, "minItems": 1}
ARMS_DEG_SCHEMA = {"type": "object", "properties": {"left": _JOINTS, "right": _JOINTS}, "additionalProperties": False, "minProperties": 1}
# The start: a pose, and (optionally) the hand that holds the tool there, the twist its cable already carries and, held,
# the signed sums (A_Θ, A_φ) of Eq. 3 it has gathered in that grasp.
START_STATE_KEYS = ("held_by", "twist_deg", "winding_deg")
START_SCHEMA = {
    **POSE_SCHEMA,
    "properties": {
        **POSE_SCHEMA["properties"],
        "held_by": _ARM,
        "twist_deg": {"type": "number"},
        "winding_deg": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2},
    },
}
TASK_SCHEMA = {
    "type": "object",
    "properties": {
        "name": {"type": "string"},
        "cell": {"type": "string"},
        "scene": {"type": "string"},  # the name of "cell" before release 0.10
        "start": START_SCHEMA,
        "arms_deg": ARMS_DEG_SCHEMA,
        "goals": {"type": "array", "items": POSE_SCHEMA, "minItems": 1, "maxItems": 32},
        "handovers": {"type": "array", "items": POSE_SCHEMA, "maxItems": 64},
        "pick_arm": _ARM,
        "place_arm": _ARM,
        "end": {  # a word, or the joints to end at: if/else, so that an error names what the value came nearest to
            "if": {"type": "object"},
            "then": {"properties": {"arms_deg": ARMS_DEG_SCHEMA}, "required": ["arms_deg"], "additionalProperties": False},
            "else": {"enum": list(D.ENDS)},
        },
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
                "objective_candidates": {"type": "integer", "minimum": 1, "maximum": 24},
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
    """A task from its parsed YAML; ``path`` names it in errors, ``base_dir`` resolves ``cell``;
    ``cell`` (a command line's ``--cell``) replaces the task's cell file."""
    validate(data, TASK_SCHEMA, path)
    if "cell" in data and "scene" in data:
        raise ConfigError(f"{path}: scene: the older name of cell; give one of them")
    planner = data.get("planner", {})
    key = "scene" if "scene" in data else "cell"
    if cell is not None:
        cell = Path(cell).resolve()
    elif key in data:
        cell = resolve_path(data[key], base_dir or Path.cwd(), key, path)
    handovers = data.get("handovers") or benchmark_poses(load_cell(cell).poses if cell else None)["handovers"]
    start, end = data["start"], data.get("end", D.END)
    held_by = start.get("held_by")
    if "winding_deg" in start and held_by is None:
        raise ConfigError(f"{path}: start.winding_deg: only a tool that starts in a hand carries winding (give start.held_by)")
    if held_by is not None and data.get("pick_arm", held_by) != held_by:
        raise ConfigError(f"{path}: pick_arm: the tool starts held by the {held_by} arm (start.held_by), so that arm carries it first")
    return Task(
        name=data["name"],
        cell=cell,
        start=pose_from_dict({k: v for k, v in start.items() if k not in START_STATE_KEYS}),
        goals=[pose_from_dict(g) for g in data["goals"]],
        handovers=[pose_from_dict(h) for h in handovers],
        pick_arm=held_by or data.get("pick_arm", D.PICK_ARM),
        place_arm=data.get("place_arm", D.PLACE_ARM),
        end=D.END_AT_ARMS if isinstance(end, dict) else end,
        constraints=_constraints(data.get("constraints", {}), path),
        planner=planner.get("name", D.PLANNER),
        objective=planner.get("objective"),
        objective_candidates=int(planner.get("objective_candidates", D.LOW_TORQUE_CANDIDATES)),
        time_limit_s=float(planner.get("time_limit_s", D.TASK_TIME_LIMIT_S)),
        motion_time_limit_s=float(planner.get("motion_time_limit_s", D.MOTION_TIME_LIMIT_S)),
        motion_edge_budget=int(planner.get("motion_edge_budget", D.EDGE_BUDGET)),
        seed=int(planner.get("seed", D.SEED)),
        source=data,
        path=Path(path),
        start_arms=_radians(data.get("arms_deg", {})),
        held_by=held_by,
        start_twist_deg=float(start.get("twist_deg", 0.0)),
        start_winding_deg=tuple(float(v) for v in start.get("winding_deg", (0.0, 0.0))),
        end_arms=_radians(end["arms_deg"]) if isinstance(end, dict) else {},
    )


def _radians(arms_deg: dict) -> dict:
    """Joint values per arm as the planner takes them (rad); the cell checks their count and limits."""
    return {arm: np.radians(np.asarray(values, dtype=float)) for arm, values in arms_deg.items()}


def load_task(path: Path | str, cell: Path | str | None = None) -> Task:
    """Read and validate a task file (``cell``: plan it in this cell file instead of its own)."""
    path = Path(path)
    return task_from_dict(read_yaml(path), path, path.resolve().parent, cell)


def task_for_goals(goal_ids: list[int], cell: Path | str | None = None) -> Task:
    """A benchmark task of a cell (default: the dual UR3): its start, its numbered goals in order."""
    source = load_cell(cell).poses if cell else DEFAULT_CONFIG_DIR / "goals.yaml"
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
        **({"cell": str(Path(cell).resolve())} if cell else {}),
    }
    task = task_from_dict(data, source)
    task.goal_names = [f"goal{g}" for g in goal_ids]
    return task


def task_after(
    plan: Plan, source: Path | str, goal_ids: list[int] | None = None, task_path: Path | str | None = None, cell: Path | str | None = None
) -> Task:
    """The task that starts where ``plan`` (read from ``source``) ended: its last joints, its tool where it left it (in
    the hand that holds it, if it ended ``hold``) and the twist its cable carries; to the cell's benchmark goals
    ``goal_ids`` or to the goals of the task file ``task_path`` (its settings too; else the plan's task's)."""
    if plan.status != "success" or not plan.segments:
        raise ConfigError(f"--after: {source} is not a plan that succeeded ({plan.status}): it has no end to start from")
    cell = Path(cell).resolve() if cell is not None else Path(plan.cell["path"]) if plan.cell.get("path") else None
    last = plan.segments[-1]
    start, arms_deg = plan_end(plan)
    if task_path is not None:
        data = dict(read_yaml(task_path))
        base = Path(task_path).resolve().parent
    else:
        previous = plan.task if isinstance(plan.task, dict) else {}
        data = {k: previous[k] for k in ("constraints", "planner", "place_arm") if k in previous}
        data.update(task_for_goals(goal_ids or [3], cell).source)
        base = None
    if last.holding is not None:
        data.pop("pick_arm", None)  # the arm that holds the tool carries it first
    data.update(name=f"{data.get('name', 'task')} after {Path(source).name}", start=start, arms_deg=arms_deg)
    task = task_from_dict(data, source if task_path is None else task_path, base, cell)
    if task_path is None:
        task.goal_names = [f"goal{g}" for g in goal_ids or [3]]
    return task


def plan_end(plan: Plan) -> tuple[dict, dict]:
    """Where a plan ended, as a task's ``start`` and ``arms_deg``: the tool's pose (in the hand that holds it, with the
    winding Γ has gathered in that grasp), the twist its cable carries, and the arms' last joints (deg)."""
    last = plan.segments[-1]
    world_T_tool, q = last.tool_pose[-1], last.q[-1]
    half = len(q) // 2
    start = {"xyz": world_T_tool[:3, 3].tolist(), "quat_wxyz": list(matrix_to_quat_wxyz(world_T_tool[:3, :3]))}
    if last.holding is not None:
        start["held_by"] = last.holding
        start["winding_deg"] = [float(last.path.a_theta[-1]), float(last.path.a_phi[-1])]  # the grasp goes on: so does Γ
    twist = float(last.twist_deg[-1])
    if np.isfinite(twist) and twist:
        start["twist_deg"] = twist
    return start, {"left": np.degrees(q[:half]).tolist(), "right": np.degrees(q[half:]).tolist()}
