"""How far a long job has got: one event per stage, as the planner and the replay report it to a front end."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Progress:
    """``stage``: what runs now (``databases``, ``regrasp graph``, ``motions``, ``trajectories``, ``replay``);
    ``fraction``: how much of the whole job lies behind it, 0-1; ``message``: the line a user reads."""

    stage: str
    fraction: float
    message: str


ProgressCallback = Callable[[Progress], None]


def ignore(event: Progress) -> None:
    """The callback of a job nobody watches."""
