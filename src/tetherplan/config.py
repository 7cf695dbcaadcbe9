"""Scene configuration: load ``config/scene.yaml``, validate it, resolve its paths.

Every problem ends in a :class:`ConfigError` whose message names the file and the key
(``scene.yaml: table.top_z_m: 'high' is not of type 'number'``).  Lengths are metres,
angles are degrees in the file and radians once loaded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import jsonschema
import numpy as np
import yaml

from .errors import ConfigError
from .geometry import pose_from_dict

PACKAGE_ROOT = Path(__file__).resolve().parent
# A wheel carries config/ and urdf/ inside the package; a source checkout has them at the top.
_CONFIG_DIRS = (PACKAGE_ROOT / "config", PACKAGE_ROOT.parents[1] / "config")
DEFAULT_CONFIG_DIR = next((d for d in _CONFIG_DIRS if d.is_dir()), _CONFIG_DIRS[0])

_NUM = {"type": "number"}
_POS = {"type": "number", "exclusiveMinimum": 0}
_VEC3 = {"type": "array", "items": _NUM, "minItems": 3, "maxItems": 3}
_VEC6 = {"type": "array", "items": _NUM, "minItems": 6, "maxItems": 6}
_RANGE = {"type": "array", "items": _NUM, "minItems": 2, "maxItems": 2}
_STR = {"type": "string", "minLength": 1}


def _obj(properties: dict, required: list[str] | None = None) -> dict:
    return {
        "type": "object",
        "properties": properties,
        "required": list(properties) if required is None else required,
        "additionalProperties": False,
    }


POSE_SCHEMA = {
    "type": "object",
    "properties": {
        "xyz": _VEC3,
        "rpy_deg": _VEC3,
        "quat_wxyz": {"type": "array", "items": _NUM, "minItems": 4, "maxItems": 4},
    },
    "required": ["xyz"],
    "additionalProperties": False,
    "not": {"required": ["rpy_deg", "quat_wxyz"]},
}


def _PER_ARM(schema: dict) -> dict:
    return _obj({"left": schema, "right": schema})


SCENE_SCHEMA = _obj(
    {
        "robot": _obj(
            {
                "urdf": _STR,
                "srdf": _STR,
                "mounts": _PER_ARM(POSE_SCHEMA),
                "joint_limits_deg": _PER_ARM(_obj({"lower": _VEC6, "upper": _VEC6})),
                "home_deg": _PER_ARM(_VEC6),
            }
        ),
        "gripper": _obj({"stroke_m": _POS}),
        "table": _obj({"top_z_m": _NUM, "x_m": _RANGE, "y_m": _RANGE, "thickness_m": _POS}),
        "tool": _obj({"mesh": _STR, "collision_parts": {"type": "array", "items": _STR, "minItems": 1}, "mass_kg": _POS}),
        "balancer": _obj({"anchor_m": _VEC3, "min_extension_m": _POS, "max_extension_m": _POS, "tension_n": _POS}),
        "cable": _obj({"radius_m": _POS, "exempt_m": _POS}),
    }
)


@dataclass(frozen=True)
class ArmLimits:
    lower: np.ndarray  # rad
    upper: np.ndarray  # rad


@dataclass(frozen=True)
class SceneConfig:
    """The validated scene: everything the work cell is built from."""

    source: Path
    urdf: Path
    srdf: Path
    world_T_base: dict[str, np.ndarray]
    limits: dict[str, ArmLimits]
    home: dict[str, np.ndarray]
    gripper_stroke: float
    table_top_z: float
    table_x: tuple[float, float]
    table_y: tuple[float, float]
    table_thickness: float
    tool_mesh: Path
    tool_parts: tuple[Path, ...]
    tool_mass: float
    anchor: np.ndarray
    min_extension: float
    max_extension: float
    tension: float
    cable_radius: float
    cable_exempt: float


def read_yaml(path: Path) -> dict:
    """Parse a YAML mapping, or raise ConfigError naming the file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: file not found")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise ConfigError(f"{path}: malformed YAML{where}: {getattr(exc, 'problem', exc)}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    return data


def validate(data: dict, schema: dict, path: Path) -> None:
    """Schema check plus finiteness; the first problem is raised with its dotted key."""
    errors = sorted(jsonschema.Draft202012Validator(schema).iter_errors(data), key=lambda e: list(e.path))
    if errors:
        err = errors[0]
        key = ".".join(str(p) for p in err.path) or "<top level>"
        message = err.message
        if err.validator == "additionalProperties":
            message = message.replace("Additional properties are not allowed", "unknown key")
        raise ConfigError(f"{path}: {key}: {message}")
    _check_finite(data, path, ())


def _check_finite(node, path: Path, keys: tuple) -> None:
    if isinstance(node, dict):
        for key, value in node.items():
            _check_finite(value, path, keys + (key,))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            _check_finite(value, path, keys + (i,))
    elif isinstance(node, float) and not math.isfinite(node):
        raise ConfigError(f"{path}: {'.'.join(map(str, keys))}: {node} is not a finite number")


def resolve_path(ref: str, base_dir: Path, key: str, source: Path) -> Path:
    """``package://tetherplan/...`` names package data; anything else is relative to the file."""
    prefix = "package://tetherplan/"
    if ref.startswith(prefix):
        path = Path(str(resources.files("tetherplan").joinpath(ref[len(prefix):])))
    else:
        path = (base_dir / ref).resolve()
    if not path.is_file():
        raise ConfigError(f"{source}: {key}: file not found: {path}")
    return path


def _check_ranges(data: dict, path: Path) -> None:
    for arm, lim in data["robot"]["joint_limits_deg"].items():
        if any(lo >= hi for lo, hi in zip(lim["lower"], lim["upper"])):
            raise ConfigError(f"{path}: robot.joint_limits_deg.{arm}: every lower limit must be below its upper limit")
        home = data["robot"]["home_deg"][arm]
        if any(not lo <= h <= hi for lo, h, hi in zip(lim["lower"], home, lim["upper"])):
            raise ConfigError(f"{path}: robot.home_deg.{arm}: outside the joint limits")
    for key in ("x_m", "y_m"):
        lo, hi = data["table"][key]
        if lo >= hi:
            raise ConfigError(f"{path}: table.{key}: the first value must be below the second")
    bal = data["balancer"]
    if bal["min_extension_m"] >= bal["max_extension_m"]:
        raise ConfigError(f"{path}: balancer.min_extension_m: must be below balancer.max_extension_m")
    if data["cable"]["exempt_m"] >= bal["min_extension_m"]:
        raise ConfigError(f"{path}: cable.exempt_m: must be below balancer.min_extension_m")


def load_scene(path: Path | str | None = None) -> SceneConfig:
    """Load and validate a scene file (default: the repository's ``config/scene.yaml``)."""
    path = Path(path) if path is not None else DEFAULT_CONFIG_DIR / "scene.yaml"
    data = read_yaml(path)
    validate(data, SCENE_SCHEMA, path)
    _check_ranges(data, path)
    base = path.resolve().parent
    robot, tool, bal, table = data["robot"], data["tool"], data["balancer"], data["table"]
    return SceneConfig(
        source=path,
        urdf=resolve_path(robot["urdf"], base, "robot.urdf", path),
        srdf=resolve_path(robot["srdf"], base, "robot.srdf", path),
        world_T_base={arm: pose_from_dict(p) for arm, p in robot["mounts"].items()},
        limits={
            arm: ArmLimits(np.deg2rad(lim["lower"]), np.deg2rad(lim["upper"]))
            for arm, lim in robot["joint_limits_deg"].items()
        },
        home={arm: np.deg2rad(q) for arm, q in robot["home_deg"].items()},
        gripper_stroke=float(data["gripper"]["stroke_m"]),
        table_top_z=float(table["top_z_m"]),
        table_x=tuple(table["x_m"]),
        table_y=tuple(table["y_m"]),
        table_thickness=float(table["thickness_m"]),
        tool_mesh=resolve_path(tool["mesh"], base, "tool.mesh", path),
        tool_parts=tuple(
            resolve_path(p, base, f"tool.collision_parts.{i}", path) for i, p in enumerate(tool["collision_parts"])
        ),
        tool_mass=float(tool["mass_kg"]),
        anchor=np.asarray(bal["anchor_m"], dtype=float),
        min_extension=float(bal["min_extension_m"]),
        max_extension=float(bal["max_extension_m"]),
        tension=float(bal["tension_n"]),
        cable_radius=float(data["cable"]["radius_m"]),
        cable_exempt=float(data["cable"]["exempt_m"]),
    )
