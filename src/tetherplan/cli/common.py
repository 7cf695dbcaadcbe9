"""What the commands share: the task a command line names, checked numbers and output paths, the viewer."""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import ConfigError

if TYPE_CHECKING:  # the commands import what they use when they run, so --help stays fast
    from ..cell.workcell import WorkCell
    from ..model.task import Task


def goal_ids(text: str) -> list[int]:
    from ..options import items, unique

    try:
        ids = [int(part) for part in items("--goal", text)]
    except ValueError:
        raise ConfigError(f"--goal: {text!r} is not a goal number or a comma-separated list of them") from None
    return unique("--goal", ids)


def load_task(args: argparse.Namespace) -> Task:
    from ..io.task_file import load_task, task_after, task_for_goals

    if getattr(args, "after", None):
        from ..io.plan_file import read_plan

        goals = None if args.task else goal_ids(args.goal if args.goal is not None else "3")
        return task_after(read_plan(args.after), args.after, goals, args.task, args.cell)
    if args.task:
        return load_task(args.task, args.cell)
    return task_for_goals(goal_ids(args.goal if args.goal is not None else "3"), args.cell)


def positive(name: str, value: float | None, integer: bool = False) -> float | None:
    if value is not None and (value < 0 if integer else not value > 0):
        raise ConfigError(f"{name}: {value} is out of range (must be {'>= 0' if integer else '> 0'})")
    return value


def check_bent_fraction(value: float) -> None:
    if not 0.0 < value <= 1.0:
        raise ConfigError(f"--bent-fraction: {value} is out of range (0, 1]")


def render(cell: WorkCell, plans: list, html: str | None, plots: str | None, bent_fraction: float = 0.75, speed: float = 1.0) -> None:
    """The animation of the first plan and the plots of all of them, each written atomically."""
    if html:
        from ..files.disk import write_atomic
        from ..viz.animation import animate

        animation = animate(cell, plans[0][1], bent_fraction=bent_fraction, speed=speed)
        write_atomic(Path(html), animation.html)
        print(f"animation   {animation.frames} frames, {animation.duration_s:.1f} s of playback → {html}")
    if plots:
        from ..viz.plots import plot_plans

        for name in plot_plans(cell, plans, Path(plots)):
            print(f"plot        {Path(plots) / name}")


def output_path(name: str, value: str | None) -> Path | None:
    if value is None:
        return None
    if not value.strip():
        raise ConfigError(f"{name}: an empty path")
    return Path(value)


def output_file(name: str, value: str | None) -> Path | None:
    """An output file argument, refused before any work when it cannot be written."""
    path = output_path(name, value)
    if path is None:
        return None
    if path.is_dir():
        raise ConfigError(f"{name}: {path} is a directory, not a file")
    parent = next((p for p in (path.parent, *path.parent.parents) if p.exists()), Path("."))
    try:
        if not parent.is_dir():
            raise OSError(f"{parent} is not a directory")
        with tempfile.TemporaryFile(dir=parent):  # the probe: can a file be made there at all?
            pass
    except OSError as exc:
        raise ConfigError(f"{name}: cannot write in {parent} ({getattr(exc, 'strerror', None) or exc})") from None
    return path


def output_dir(name: str, value: str | None) -> Path | None:
    path = output_path(name, value)
    if path is not None and path.exists() and not path.is_dir():
        raise ConfigError(f"{name}: {path} is a file, not a directory")
    return path
