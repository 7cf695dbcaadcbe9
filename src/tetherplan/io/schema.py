"""YAML reading and JSON-Schema validation shared by scene, task and goal files.

Every problem ends in a :class:`~tetherplan.errors.ConfigError` whose message names the
file and the dotted key (``scene.yaml: table.top_z_m: 'high' is not of type 'number'``).
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import jsonschema
import yaml

from ..errors import ConfigError

NUM = {"type": "number"}
POSITIVE = {"type": "number", "exclusiveMinimum": 0}
VEC3 = {"type": "array", "items": NUM, "minItems": 3, "maxItems": 3}
VEC6 = {"type": "array", "items": NUM, "minItems": 6, "maxItems": 6}
RANGE = {"type": "array", "items": NUM, "minItems": 2, "maxItems": 2}
STRING = {"type": "string", "minLength": 1}
POSE_SCHEMA = {
    "type": "object",
    "properties": {
        "xyz": VEC3,
        "rpy_deg": VEC3,
        "quat_wxyz": {"type": "array", "items": NUM, "minItems": 4, "maxItems": 4},
    },
    "required": ["xyz"],
    "additionalProperties": False,
    "not": {"required": ["rpy_deg", "quat_wxyz"]},
}


def strict_object(properties: dict, required: list[str] | None = None) -> dict:
    """An object schema with exactly these keys (all required unless ``required`` says)."""
    return {
        "type": "object",
        "properties": properties,
        "required": list(properties) if required is None else required,
        "additionalProperties": False,
    }


def per_arm(schema: dict) -> dict:
    return strict_object({"left": schema, "right": schema})


def read_yaml(path: Path | str) -> dict:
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


def validate(data: dict, schema: dict, path: Path | str) -> None:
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


def _check_finite(node: object, path: Path | str, keys: tuple) -> None:
    if isinstance(node, dict):
        for key, value in node.items():
            _check_finite(value, path, (*keys, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            _check_finite(value, path, (*keys, i))
    elif isinstance(node, float) and not math.isfinite(node):
        raise ConfigError(f"{path}: {'.'.join(map(str, keys))}: {node} is not a finite number")


def resolve_path(ref: str, base_dir: Path, key: str, source: Path | str) -> Path:
    """``package://tetherplan/...`` names package data; anything else is relative to the file."""
    prefix = "package://tetherplan/"
    if ref.startswith(prefix):
        path = Path(str(resources.files("tetherplan").joinpath(ref[len(prefix) :])))
    else:
        path = (base_dir / ref).resolve()
    if not path.is_file():
        raise ConfigError(f"{source}: {key}: file not found: {path}")
    return path
