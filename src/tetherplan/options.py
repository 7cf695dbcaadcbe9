"""Comma-separated command-line values (``--goal 5,2``, ``--planners RRT,KPIECE1``, ...): split once,
the same way for every option, refusing what cannot mean anything."""

from __future__ import annotations

from .errors import ConfigError


def items(option: str, text: str) -> list[str]:
    """``text`` split at commas and stripped; an empty value, an empty item or a repeated item is refused."""
    if not text.strip():
        raise ConfigError(f"{option}: empty value; give one or more items separated by commas")
    parts = [part.strip() for part in text.split(",")]
    if "" in parts:
        raise ConfigError(f"{option}: {text!r} has an empty item")
    unique(option, parts)
    return parts


def unique(option: str, values: list) -> list:
    """``values`` unchanged, or a one-line refusal naming the first one given twice."""
    seen: set = set()
    for value in values:
        if value in seen:
            raise ConfigError(f"{option}: {value!r} is given twice")
        seen.add(value)
    return values
