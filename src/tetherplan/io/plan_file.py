"""The plan file: a :class:`~tetherplan.model.plan.Plan` written to and read from JSON (``docs/plan-format.md``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import orjson

from ..cable.angles import AccumulationRegion, twist_deg
from ..defaults import MAX_JOINTS
from ..errors import ConfigError
from ..files.disk import write_atomic
from ..files.schema import read_text, validate
from ..model.path import DensePath
from ..model.plan import FORMAT_VERSION, KINDS, STATUSES, Plan, Segment, Thresholds
from ..model.trajectory import Trajectory

MAX_PLAN_BYTES = 500_000_000
READABLE_VERSIONS = (1, 2, 3, 4)
# Format 4 names the limits as the task does (Thresholds' fields) and the cell ``cell``; formats 1-3 named them so.
OLD_THRESHOLD_NAMES = {"bending_deg": "bending_max_deg", "accumulation_deg": "accumulation_max_deg", "twist_deg": "twist_max_deg"}
_LIMIT_NAMES = [*OLD_THRESHOLD_NAMES.values(), "region_half_width_deg", "region_polar_margin_deg"]
_NUMBER = {"type": "number"}
_MAT4 = {"type": "array", "items": {"type": "array", "items": _NUMBER, "minItems": 4, "maxItems": 4}, "minItems": 4, "maxItems": 4}
_ARM_Q = {"type": "array", "items": _NUMBER, "minItems": 1, "maxItems": MAX_JOINTS}
# The sample arrays (up to 10^6 numbers) are checked with numpy by shape and finiteness, not
# item by item here; their schema says what they hold.
_NUMBERS = {"type": "array", "items": _NUMBER, "minItems": 1}
_ROWS = {"type": "array", "items": {"type": "array", "items": _NUMBER, "minItems": 2, "maxItems": 2 * MAX_JOINTS}, "minItems": 1}
# Per sample: one number, or one per joint (JOINTS: as many as the plan's joint_names; 12 in files before them).
JOINTS = 0
SAMPLE_ARRAYS = {"t": 1, "q": JOINTS, "qd": JOINTS, "qdd": JOINTS, "theta_deg": 1, "a_theta_deg": 1, "a_phi_deg": 1}
OPTIONAL_SAMPLE_ARRAYS = {"twist_deg": 1}  # not in files written before the twist was planned
JOINTS_BEFORE_NAMES = 12  # files written before plans named their joints were all of the dual UR3's 12
_NONNEG = {"type": "number", "minimum": 0}
_POSITIVE_PER_JOINT = {"type": "array", "items": {"type": "number", "exclusiveMinimum": 0}, "minItems": 1, "maxItems": MAX_JOINTS}
TRAJECTORY_SCHEMA = {
    "type": "object",
    "required": ["start_s", "duration_s", "t", "q", "qd", "qdd", "theta_deg", "a_theta_deg", "a_phi_deg"],
    "properties": {
        "start_s": _NONNEG,
        "duration_s": _NONNEG,
        "stats": {"type": "object"},
        "t": _NUMBERS,
        "q": _ROWS,
        "qd": _ROWS,
        "qdd": _ROWS,
        "theta_deg": _NUMBERS,
        "a_theta_deg": _NUMBERS,
        "a_phi_deg": _NUMBERS,
        "twist_deg": _NUMBERS,
    },
    "additionalProperties": False,
}
LIMITS_SCHEMA = {
    "type": "object",
    "required": [
        "velocity_rad_s",
        "acceleration_rad_s2",
        "jerk_rad_s3",
        "speed_scale",
        "controller_period_s",
        "gripper_close_s",
        "gripper_open_s",
    ],
    "properties": {
        "velocity_rad_s": _POSITIVE_PER_JOINT,
        "acceleration_rad_s2": _POSITIVE_PER_JOINT,
        "jerk_rad_s3": {"oneOf": [_POSITIVE_PER_JOINT, {"type": "null"}]},
        "speed_scale": {"type": "number", "exclusiveMinimum": 0, "maximum": 1},
        "controller_period_s": {"type": "number", "exclusiveMinimum": 0},
        "gripper_close_s": _NONNEG,
        "gripper_open_s": _NONNEG,
    },
    "additionalProperties": False,
}
_ARM_OR_NULL = {"enum": ["left", "right", None]}
_CELL = {"type": "object", "properties": {"path": {"type": "string"}, "digest": {"type": "string"}}, "additionalProperties": False}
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
        "cell": _CELL,
        "scene": _CELL,  # formats 1-3
        "seed": {"type": "integer"},
        "status": {"enum": list(STATUSES)},
        "planning_time_s": {"type": "number", "minimum": 0},
        "anchor": {"type": "array", "items": _NUMBER, "minItems": 3, "maxItems": 3},
        "thresholds": {
            "type": "object",
            "anyOf": [{"required": ["bending_max_deg", "accumulation_max_deg"]}, {"required": ["bending_deg", "accumulation_deg"]}],
            "properties": {name: _NUMBER for name in [*_LIMIT_NAMES, *OLD_THRESHOLD_NAMES]},
            "additionalProperties": False,
        },
        "key_poses": {"type": "array", "items": {"type": "string"}},
        "joint_names": {"type": "array", "items": {"type": "string"}, "minItems": 2, "maxItems": 2 * MAX_JOINTS},
        "limits": {"anyOf": [LIMITS_SCHEMA, {"type": "object", "maxProperties": 0}]},
        "timing": {"type": "object", "additionalProperties": _NONNEG},
        "physics": {
            "type": "object",
            "required": ["accepted", "candidates", "check_wall_s"],
            "properties": {
                "accepted": {"type": "boolean"},
                "candidates": {"type": "array", "items": {"type": "object", "required": ["seed", "key_poses", "accepted", "rejected_for"]}},
                "check_wall_s": _NONNEG,
            },
        },
        "duration_s": _NONNEG,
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
                        "properties": {
                            "planner": {"type": "string"},
                            "search": {"type": "string"},
                            "edges": {"type": "integer"},
                            "joint_step_rad": {"type": "number", "exclusiveMinimum": 0},
                        },
                    },
                    "trajectory": TRAJECTORY_SCHEMA,
                    "waypoints": {
                        "type": "array",
                        "minItems": 1,
                        "items": {
                            "type": "object",
                            "required": ["q_left", "q_right", "tool_pose", "theta_deg", "gamma_deg"],
                            "properties": {
                                "q_left": _ARM_Q,
                                "q_right": _ARM_Q,
                                "tool_pose": _MAT4,
                                "theta_deg": _NUMBER,
                                "gamma_deg": _NUMBER,
                                "a_theta_deg": _NUMBER,
                                "a_phi_deg": _NUMBER,
                                "twist_deg": _NUMBER,
                            },
                        },
                    },
                },
            },
        },
    },
}


def trajectory_to_json(traj: Trajectory) -> dict:
    return {
        "start_s": traj.start,
        "duration_s": traj.duration,
        "stats": traj.stats,
        "t": traj.t.tolist(),
        "q": traj.q.tolist(),
        "qd": traj.qd.tolist(),
        "qdd": traj.qdd.tolist(),
        "theta_deg": traj.theta_deg.tolist(),
        "a_theta_deg": traj.a_theta.tolist(),
        "a_phi_deg": traj.a_phi.tolist(),
        # A plan read from a file written before the twist was planned has none at its samples: left out again.
        **({} if np.isnan(traj.twist_deg).any() else {"twist_deg": traj.twist_deg.tolist()}),
    }


def trajectory_from_json(data: dict) -> Trajectory:
    def rows(key: str, per_joint: bool = False) -> np.ndarray:
        a = np.asarray(data[key], dtype=float)  # read_plan has checked shapes and finiteness
        return a.reshape(len(a), -1) if per_joint else a.reshape(-1)

    return Trajectory(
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


def segment_to_json(seg: Segment) -> dict:
    p = seg.path
    return {
        "kind": seg.kind,
        "arm": seg.arm,
        "holding": seg.holding,
        "tcp_T_tool": None if seg.tcp_T_tool is None else np.asarray(seg.tcp_T_tool).tolist(),
        "openings": {k: float(v) for k, v in sorted(seg.openings.items())},
        **({"region": seg.region.to_json()} if seg.region is not None else {}),
        "motion": {k: v for k, v in p.stats.items() if k in ("planner", "search", "edges", "joint_step_rad")},
        **({"trajectory": trajectory_to_json(seg.trajectory)} if seg.trajectory is not None else {}),
        "waypoints": [
            {
                "q_left": q[: len(q) // 2].tolist(),
                "q_right": q[len(q) // 2 :].tolist(),
                "tool_pose": T.tolist(),
                "theta_deg": float(th),
                "gamma_deg": float(g),
                "a_theta_deg": float(at),
                "a_phi_deg": float(ap),
                "twist_deg": float(tw),
            }
            for q, T, th, g, at, ap, tw in zip(p.q, p.tool_pose, p.theta_deg, p.gamma_deg, p.a_theta, p.a_phi, p.twist_deg)
        ],
    }


def segment_from_json(data: dict) -> Segment:
    wps = data["waypoints"]
    gamma = np.array([w["gamma_deg"] for w in wps])
    # Format 1 stored Γ only: as (A_Θ, A_φ) = (Γ, 0) it reads back as the same Γ.
    a_theta = np.array([w.get("a_theta_deg", w["gamma_deg"]) for w in wps])
    a_phi = np.array([w.get("a_phi_deg", 0.0) for w in wps])
    lengths = {(len(w["q_left"]), len(w["q_right"])) for w in wps}
    if len(lengths) != 1 or len(set(lengths.pop())) != 1:
        raise ConfigError(f"segment {data['kind']} ({data['arm']}): the waypoints' q_left and q_right differ in length")
    path = DensePath(
        q=np.array([w["q_left"] + w["q_right"] for w in wps], dtype=float),
        tool_pose=np.array([w["tool_pose"] for w in wps]).reshape(-1, 4, 4),
        theta_deg=np.array([w["theta_deg"] for w in wps]),
        a_theta=a_theta,
        a_phi=a_phi,
        # Files before the twist was planned: NaN here, filled from the tool poses by plan_from_json.
        twist_deg=np.array([w.get("twist_deg", np.nan) for w in wps], dtype=float),
        stats=dict(data.get("motion", {})),
    )
    if not np.allclose(path.gamma_deg, gamma, atol=1e-9):
        raise ConfigError(f"segment {data['kind']} ({data['arm']}): gamma_deg disagrees with a_theta_deg and a_phi_deg")
    tcp_T_tool = None if data["tcp_T_tool"] is None else np.array(data["tcp_T_tool"])
    region = AccumulationRegion.from_json(data["region"]) if "region" in data else None
    trajectory = trajectory_from_json(data["trajectory"]) if "trajectory" in data else None
    return Segment(data["kind"], data["arm"], data["holding"], tcp_T_tool, dict(data.get("openings", {})), path, region, trajectory)


def plan_to_json(plan: Plan) -> dict:
    return {
        "format_version": FORMAT_VERSION,
        "task": plan.task,
        "mode": plan.mode,
        "planner": plan.planner,
        "objective": plan.objective,
        "cell": plan.cell,
        "failures": plan.failures,
        "first_failure": plan.first_failure,
        "seed": plan.seed,
        "status": plan.status,
        "planning_time_s": round(float(plan.planning_time_s), 6),
        "anchor": np.asarray(plan.anchor).tolist(),
        "thresholds": dict(plan.thresholds.items()),
        "key_poses": plan.key_poses,
        "joint_names": plan.joint_names,
        "limits": plan.limits,
        "timing": plan.timing,
        **({"physics": dict(plan.physics)} if plan.physics else {}),
        "duration_s": plan.duration_s,
        "segments": [segment_to_json(s) for s in plan.segments],
    }


def thresholds_from_json(data: dict, version: int) -> Thresholds:
    """A plan's thresholds; a format 1-3 file's under their old names (``bending_deg`` ...)."""
    names = {OLD_THRESHOLD_NAMES.get(k, k) if version < 4 else k: float(v) for k, v in data.items()}
    unknown = sorted(set(names) - set(_LIMIT_NAMES))
    if unknown or len(names) < len(data) or not {"bending_max_deg", "accumulation_max_deg"} <= set(names):
        raise ConfigError(f"thresholds: a format {version} plan names its limits {', '.join(sorted(data))}")
    return Thresholds(**names)


def plan_from_json(data: dict) -> Plan:
    version = int(data["format_version"])
    if version >= 3:
        untimed = [k for k, s in enumerate(data["segments"]) if "trajectory" not in s]
        if untimed:
            raise ConfigError(f"segments.{untimed[0]}: a format {version} plan holds a trajectory in every segment")
        for key in ("joint_names", "limits", "duration_s"):
            if key not in data:
                raise ConfigError(f"{key}: a format {version} plan must have it")
    plan = Plan(
        task=data["task"],
        mode=data["mode"],
        seed=data["seed"],
        status=data["status"],
        planning_time_s=data["planning_time_s"],
        anchor=np.array(data["anchor"]),
        thresholds=thresholds_from_json(data["thresholds"], int(data["format_version"])),
        segments=[segment_from_json(s) for s in data["segments"]],
        key_poses=list(data.get("key_poses", [])),
        planner=data.get("planner", ""),
        objective=data.get("objective", ""),
        cell=dict(data.get("cell", data.get("scene", {}))),
        failures=dict(data.get("failures", {})),
        first_failure=data.get("first_failure", ""),
        joint_names=list(data.get("joint_names", [])),
        limits=dict(data.get("limits", {})),
        timing=dict(data.get("timing", {})),
        physics=dict(data.get("physics", {})),
        format_version=int(data["format_version"]),
    )
    _fill_twist(plan)
    return plan


def _fill_twist(plan: Plan) -> None:
    """A file written before the twist was planned: its waypoints' twist from their tool poses, in order
    from the plan's start (what the planner would have carried)."""
    paths = [s.path for s in plan.segments if len(s.q)]
    if not paths or not any(np.isnan(p.twist_deg).any() for p in paths):
        return
    twist = twist_deg(np.concatenate([p.tool_pose for p in paths]))
    k = 0
    for p in paths:
        p.twist_deg = twist[k : k + len(p)]
        k += len(p)


def plan_text(plan: Plan) -> str:
    """The plan file's text.  orjson writes the same JSON values as the standard library ~11× sooner (a plan holds
    ~10⁵ floats, each in its shortest round-trip form: 6 ms for a one-goal plan, not 71 ms); what it cannot write (an
    integer past 64 bits that a task file gave) the standard library writes."""
    data = plan_to_json(plan)
    try:
        return orjson.dumps(data).decode()
    except orjson.JSONEncodeError:
        return json.dumps(data, ensure_ascii=False)


def write_plan(plan: Plan, path: Path | str) -> Path:
    """Write the plan file atomically (a temporary file beside it, then a rename)."""
    return write_atomic(path, plan_text(plan))


def _parse(text: str) -> object:
    """JSON text as Python values: orjson (strict JSON, 2× sooner), else the standard library, which also reads the
    NaN and Infinity another writer may have put there, for the schema's finiteness check to name."""
    try:
        return orjson.loads(text)
    except orjson.JSONDecodeError:
        return json.loads(text)


def read_plan(path: Path | str) -> Plan:
    """Read and validate a plan file (format 1, 2, 3 or 4)."""
    path = Path(path)
    text = read_text(path, "plan file", MAX_PLAN_BYTES)
    try:
        data = _parse(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise ConfigError(f"{path}: not a JSON plan file: {getattr(exc, 'msg', exc)}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: not a JSON plan file: expected an object")
    arrays = _take_sample_arrays(data, path)
    validate(data, PLAN_SCHEMA, path)
    for k, taken in arrays.items():
        data["segments"][k]["trajectory"].update(taken)
    try:
        plan = plan_from_json(data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    _check_widths(plan, path)
    return plan


def _check_widths(plan: Plan, path: Path) -> None:
    """One joint count in every waypoint and sample, as many as ``joint_names``, both arms alike."""
    widths = {seg.q.shape[1] for seg in plan.segments} | {seg.trajectory.q.shape[1] for seg in plan.segments if seg.trajectory is not None}
    if plan.joint_names:
        widths.add(len(plan.joint_names))
    if len(widths) > 1:
        raise ConfigError(
            f"{path}: the segments, samples and joint_names hold {', '.join(map(str, sorted(widths)))} joints; a plan has one count"
        )
    if widths and next(iter(widths)) % 2:
        raise ConfigError(f"{path}: {next(iter(widths))} joints: two arms of one count make an even number")


def _take_sample_arrays(data: dict, path: Path) -> dict[int, dict]:
    """Move each trajectory's sample arrays out of ``data`` (leaving a one-item stand-in that the
    schema accepts) and check them with numpy: numbers, finite, one row per sample."""
    taken = {}
    names = data.get("joint_names")
    joints = len(names) if isinstance(names, list) and names else JOINTS_BEFORE_NAMES
    segments = data.get("segments")
    for k, seg in enumerate(segments if isinstance(segments, list) else []):
        traj = seg.get("trajectory") if isinstance(seg, dict) else None
        if not isinstance(traj, dict) or not all(key in traj for key in SAMPLE_ARRAYS):
            continue  # the schema reports what is missing
        arrays = {}
        present = {**SAMPLE_ARRAYS, **{key: w for key, w in OPTIONAL_SAMPLE_ARRAYS.items() if key in traj}}
        for key, width in present.items():
            width = width or joints
            where = f"{path}: segments.{k}.trajectory.{key}"
            try:
                a = np.asarray(traj[key], dtype=float)
            except (TypeError, ValueError):
                raise ConfigError(f"{where}: not an array of numbers with {width} per sample") from None
            if a.ndim != (1 if width == 1 else 2) or (width > 1 and a.shape[1] != width) or not len(a):
                raise ConfigError(f"{where}: expected {'N' if width == 1 else f'N x {width}'} numbers, got shape {a.shape}")
            if not np.isfinite(a).all():
                raise ConfigError(f"{where}: holds a number that is not finite")
            arrays[key] = a
        if len({len(a) for a in arrays.values()}) != 1:
            raise ConfigError(f"{path}: segments.{k}.trajectory: the sample arrays differ in length")
        traj.update({key: [[0.0] * (w or joints)] if w != 1 else [0.0] for key, w in present.items()})
        taken[k] = arrays
    return taken
