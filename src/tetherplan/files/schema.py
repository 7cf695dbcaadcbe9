"""YAML reading and JSON-Schema validation shared by scene, task and goal files.

Every problem ends in a :class:`~tetherplan.errors.ConfigError` whose message names the
file and the dotted key (``scene.yaml: table.top_z_m: 'high' is not of type 'number'``).
"""

from __future__ import annotations

import difflib
import math
import re
from importlib import resources
from pathlib import Path

import jsonschema
import yaml

from ..errors import ConfigError

MAX_FILE_BYTES = 1_000_000  # a scene, task or goals file is a few kB; refuse before parsing
MAX_MESSAGE_CHARS = 160  # of a value quoted in an error message

NUM = {"type": "number"}
COORD = {"type": "number", "minimum": -100.0, "maximum": 100.0}  # metres: a cell, not a continent
ANGLE = {"type": "number", "minimum": -360.0, "maximum": 360.0}  # degrees
POSITIVE = {"type": "number", "exclusiveMinimum": 0}
VEC3 = {"type": "array", "items": NUM, "minItems": 3, "maxItems": 3}
VEC6 = {"type": "array", "items": NUM, "minItems": 6, "maxItems": 6}
RANGE = {"type": "array", "items": NUM, "minItems": 2, "maxItems": 2}
STRING = {"type": "string", "minLength": 1}
POSE_SCHEMA = {
    "type": "object",
    "properties": {
        "xyz": {"type": "array", "items": COORD, "minItems": 3, "maxItems": 3},
        "rpy_deg": {"type": "array", "items": ANGLE, "minItems": 3, "maxItems": 3},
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


class _Loader(yaml.SafeLoader):
    """Safe YAML with YAML 1.2 floats (``1e308`` is a number) and without aliases (no alias bombs)."""

    def compose_node(self, parent: yaml.Node | None, index: object) -> yaml.Node | None:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(None, None, "YAML aliases (*name) are not supported here", event.start_mark)
        return super().compose_node(parent, index)


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?$|^[-+]?\.(?:inf|Inf|INF)$|^\.(?:nan|NaN|NAN)$"),
    list("-+0123456789."),
)


def read_text(path: Path | str, what: str = "file", limit: int = MAX_FILE_BYTES) -> str:
    """A UTF-8 text file of at most ``limit`` bytes, or ConfigError naming the file and what is wrong."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{path}: is a directory, not a {what}")
    if not path.is_file():
        raise ConfigError(f"{path}: file not found")
    try:
        if path.stat().st_size > limit:
            raise ConfigError(f"{path}: {path.stat().st_size} bytes, larger than a {what} can be ({limit} bytes)")
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror or exc}") from None


def read_yaml(path: Path | str) -> dict:
    """Parse a YAML mapping, or raise ConfigError naming the file."""
    path = Path(path)
    return parse_yaml(read_text(path, "YAML file"), path)


def parse_yaml(text: str, path: Path | str) -> dict:
    """Parse YAML text as a mapping (``path`` names it in errors), or raise ConfigError."""
    try:
        data = yaml.load(text, Loader=_Loader)
    except RecursionError:
        raise ConfigError(f"{path}: nested too deeply to be a YAML file of this project") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise ConfigError(f"{path}: malformed YAML{where}: {getattr(exc, 'problem', exc)}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    return data


def validate(data: dict, schema: dict, path: Path | str) -> None:
    """Schema check plus finiteness; the first problem is raised with its dotted key.  An unknown key comes
    before the required key it may be a misspelling of, and names the nearest known key."""
    errors = [_deepest(e) for e in jsonschema.Draft202012Validator(schema).iter_errors(data)]
    errors.sort(key=lambda e: (list(e.absolute_path), e.validator != "additionalProperties"))
    if errors:
        err = errors[0]
        key = ".".join(str(p) for p in err.absolute_path) or "<top level>"
        message = _unknown_keys(err) if err.validator == "additionalProperties" else err.message
        if len(message) > MAX_MESSAGE_CHARS:
            message = message[: MAX_MESSAGE_CHARS - 1] + "…"
        raise ConfigError(f"{path}: {key}: {message}")
    _check_finite(data, path, ())


def _deepest(err: jsonschema.ValidationError) -> jsonschema.ValidationError:
    """Of a value that fits none of an ``anyOf``/``oneOf``'s shapes, the problem with the shape of its own type, where
    one is (so a pose's misspelt key is named), else the best match jsonschema finds."""
    if not err.context:
        return err
    typed = [e for e in err.context if e.validator != "type" and "type" in e.schema]
    return jsonschema.exceptions.best_match(typed or err.context)


def _unknown_keys(err: jsonschema.ValidationError) -> str:
    known = sorted(err.schema.get("properties", {}))
    extra = sorted(set(err.instance) - set(known))
    parts = []
    for name in extra:
        near = difflib.get_close_matches(str(name), known, n=1, cutoff=0.6)
        parts.append(f"{name!r}" + (f" (did you mean {near[0]!r}?)" if near else ""))
    return f"unknown key {', '.join(parts)}; known: {', '.join(known)}"


def _check_finite(node: object, path: Path | str, keys: tuple) -> None:
    if isinstance(node, dict):
        quat = node.get("quat_wxyz")
        if isinstance(quat, list) and all(isinstance(v, int | float) for v in quat) and math.fsum(v * v for v in quat) < 1e-12:
            raise ConfigError(f"{path}: {'.'.join(map(str, (*keys, 'quat_wxyz')))}: an all-zero quaternion is no rotation")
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
