"""What a ``tetherplan bench`` sweep runs, and the results file that lets it resume.

A sweep is every task × planner × mode × threshold combination × seed.  Each run carries its
whole task (the parsed YAML, not a path), so a worker on another machine needs no copy of the
task files (a task's own ``cell:`` is a path, which must exist on the workers), and a stable
key: a digest of the task's content, of the cell's files and of the cell values a ``--set`` grid
puts over them, of the tetherplan version and of everything else the plan depends on.  Finished runs are appended to ``runs.jsonl``, one JSON line each, so a sweep that
is interrupted resumes (``--resume``) with the runs whose keys are not in the file yet.
"""

from __future__ import annotations

import copy
import functools
import glob
import itertools
import json
import os
import warnings
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path

import yaml

from ..cell.config import CELL_SETTABLE_SECTIONS, cell_digest, load_cell, settable_cell_keys
from ..defaults import MAX_SEED, SHORTEST
from ..errors import ConfigError
from ..files.cache import code_digest
from ..files.disk import digest
from ..io.task_file import TASK_SCHEMA, load_task, task_for_goals, task_from_dict
from ..model.task import Task
from ..options import items, unique
from .rows import BenchRow

BENCHMARKS = ("1", "2", "3", "4", "5", "5,2", "1,3", "4,3")
# What a bench row's ``mode`` names: the planner's mode and objective (None: the mode's default).
# ``proposed-shortest`` is the ablation: the cable constraints without the low-torque objective.
VARIANTS = {"proposed": ("proposed", None), "proposed-shortest": ("proposed", SHORTEST), "unconstrained": ("unconstrained", None)}
MODES = tuple(VARIANTS)
# Opt-in: the proposed planner with the physics replay in the loop (tetherplan plan --physics-check).
PHYSICS_CHECKED = "proposed+physics"
VARIANTS[PHYSICS_CHECKED] = ("proposed", None)

RESULTS = "runs.jsonl"
# Keys the sweep sets itself (--planners, --seeds, --time-limit) or that name the task; a --set of
# one of them would be silently overruled, so it is refused.
_NOT_SETTABLE = {
    "name": "the task's name",
    "cell": "the task's cell",
    "scene": "the task's cell",
    "planner.name": "use --planners",
    "planner.seed": "use --seeds or --seed-list",
    "planner.time_limit_s": "use --time-limit",
}


@dataclass(frozen=True, eq=False)
class SweepTask:
    """A task as the sweep ships it: its label in the tables, its YAML content, where it came from."""

    label: str
    data: dict
    source: str
    goal_names: tuple[str, ...]

    @classmethod
    def of(cls, label: str, task: Task) -> SweepTask:
        data = copy.deepcopy(task.source)
        data.pop("scene", None)  # the older name of "cell"
        if task.cell is not None:  # absolute, so the content alone finds it wherever it is rebuilt
            data["cell"] = str(task.cell)
        return cls(label, data, str(task.path), tuple(task.goal_names))

    def build(self, overrides: tuple = ()) -> Task:
        """The task with the task file's keys of ``overrides`` set (the cell's are the cell's: :func:`cell_part`)."""
        data = copy.deepcopy(self.data)
        for key, value in overrides:
            if not is_cell_key(key):
                _set_dotted(data, key, value)
        task = task_from_dict(data, self.source)
        task.goal_names = list(self.goal_names)
        return task


@dataclass(frozen=True, eq=False)
class Run:
    """One run of a sweep: what ``runner.run_one`` plans."""

    task: SweepTask
    planner: str
    mode: str
    seed: int
    overrides: tuple[tuple[str, object], ...] = ()
    time_limit: float = 60.0
    physics: bool = False
    cell_digest: str = ""  # the digest of the cell's files: an edited cell file or mesh is another run

    @property
    def label(self) -> str:
        """The row's ``benchmark``: the task, and the thresholds when a --set grid varies them."""
        return " ".join([self.task.label, *(f"{k}={v}" for k, v in self.overrides)])

    @property
    def key(self) -> str:
        """Stable across machines, processes and sweep order: the content, not the file name or position."""
        what = {
            "task": self.task.data,
            "goal_names": list(self.task.goal_names),
            "planner": self.planner,
            "mode": self.mode,
            "seed": self.seed,
            "overrides": [list(o) for o in self.overrides],
            "time_limit": self.time_limit,
            "physics": self.physics,
            "cell": self.cell_digest,
            "version": _release(),  # another release may plan another plan,
            "code": code_digest(),  # and so may another commit of the same release
        }
        return digest(json.dumps(what, sort_keys=True))

    @property
    def cell_file(self) -> str | None:
        return self.task.data.get("cell")

    @property
    def cell_overrides(self) -> tuple[tuple[str, object], ...]:
        """The --set values that belong to the cell file (its cable, balancer and tool), not the task."""
        return cell_part(self.overrides)


def is_cell_key(key: str) -> bool:
    return key.split(".")[0] in CELL_SETTABLE_SECTIONS


def cell_part(overrides: tuple) -> tuple:
    return tuple((k, v) for k, v in overrides if is_cell_key(k))


@functools.cache
def _release() -> str:
    return version("tetherplan")


def builtin_tasks(benchmarks: list[str], cell: str | None = None) -> list[SweepTask]:
    """The numbered benchmarks of a cell (default: the dual UR3), from its benchmark poses."""
    return [SweepTask.of(b, task_for_goals([int(g) for g in b.split(",")], cell)) for b in benchmarks]


def file_tasks(pattern: str, cell: str | None = None) -> list[SweepTask]:
    """The task files a glob matches, each validated (``cell``: planned in that cell file instead of
    their own); labelled by the task's name."""
    paths = sorted(glob.glob(os.path.expanduser(pattern), recursive=True))
    if not paths:
        raise ConfigError(f"--tasks: {pattern!r} matches no file")
    return [SweepTask.of(task.name, task) for task in (load_task(path, cell) for path in paths)]


def check_labels(tasks: list[SweepTask]) -> None:
    seen: dict[str, str] = {}
    for t in tasks:
        if t.label in seen:
            raise ConfigError(f"--tasks: two tasks are named {t.label!r} ({seen[t.label]} and {t.source}); names label the tables")
        seen[t.label] = t.source


def parse_seed_list(text: str, option: str = "--seed-list") -> list[int]:
    """'0,3,7' or '0-9' or '0-4,10' -> the seeds, in the order written; a seed given twice is refused (the error
    names ``option``)."""
    seeds: list[int] = []
    for part in items(option, text):
        lo, sep, hi = part.partition("-")
        try:
            span = range(int(lo), int(hi) + 1) if sep else [int(part)]
        except ValueError:
            raise ConfigError(f"{option}: {part!r} is not a seed or a range a-b of seeds") from None
        if not span or not all(0 <= s <= MAX_SEED for s in (span[0], span[-1])):
            raise ConfigError(f"{option}: {part!r} is out of range (seeds are 0 to {MAX_SEED}, ranges ascending)")
        seeds += span
    return unique(option, seeds)


def parse_grid(settings: list[str]) -> list[tuple[tuple[str, object], ...]]:
    """['constraints.bending.max_deg=100,120', ...] -> every combination of the values, in order."""
    axes = []
    for text in settings:
        key, sep, values = text.partition("=")
        key = key.strip()
        if not sep or not values.strip():
            raise ConfigError(f"--set: {text!r} is not KEY=VALUE[,VALUE...]")
        _check_key(key)
        parsed = unique(f"--set {key}", [_value(key, v) for v in items(f"--set {key}", values)])
        axes.append([(key, v) for v in parsed])
    if len({key for key, _ in (axis[0] for axis in axes)}) < len(axes):
        raise ConfigError("--set: a key is set twice")
    return list(itertools.product(*axes))


def _value(key: str, text: str) -> object:
    try:
        value = yaml.safe_load(text.strip())
    except yaml.YAMLError:
        value = None
    if not isinstance(value, bool | int | float | str):  # the settable keys are all scalars
        raise ConfigError(f"--set {key}: {text.strip()!r} is not a value (a number, true/false or a word)")
    return value


def _check_key(key: str) -> None:
    if key in _NOT_SETTABLE:
        raise ConfigError(f"--set {key}: not set per sweep ({_NOT_SETTABLE[key]})")
    if is_cell_key(key):
        if key not in settable_cell_keys():
            raise ConfigError(f"--set: unknown key {key!r}; settable in the cell: {', '.join(settable_cell_keys())}")
    elif key not in settable_keys():
        sections = "/".join(f"{s}." for s in CELL_SETTABLE_SECTIONS)
        raise ConfigError(f"--set: unknown key {key!r}; settable: {', '.join(settable_keys())}, and the cell's {sections} numbers")


def settable_keys(schema: dict = TASK_SCHEMA, prefix: str = "") -> list[str]:
    """The task file's scalar keys (dotted), less those the sweep sets itself."""
    keys = []
    for name, sub in schema.get("properties", {}).items():
        dotted = prefix + name
        if sub.get("type") == "object":
            keys += settable_keys(sub, dotted + ".")
        elif (sub.get("type") in ("number", "integer", "boolean", "string") or "enum" in sub) and dotted not in _NOT_SETTABLE:
            keys.append(dotted)
    return keys


def _set_dotted(data: dict, key: str, value: object) -> None:
    *parents, leaf = key.split(".")
    for part in parents:
        data = data.setdefault(part, {})
    data[leaf] = value


def expand(
    tasks: list[SweepTask],
    planners: list[str],
    modes: list[str],
    seeds: list[int],
    grid: list[tuple] | None = None,
    time_limit: float = 60.0,
    physics: bool = False,
) -> list[Run]:
    """Every run of the sweep, in the order the tables list them; each combination's task is
    built once here, so a bad --set value is refused before anything runs."""
    combos = grid or [()]
    for task, overrides in itertools.product(tasks, combos):
        try:
            task.build(overrides)
        except ConfigError as exc:
            raise ConfigError(f"--set {' '.join(f'{k}={v}' for k, v in overrides)} in task {task.label}: {exc}") from None
    replayed = physics or PHYSICS_CHECKED in modes
    cells = {}
    for path, over in sorted({(t.data.get("cell") or "", cell_part(o)) for t in tasks for o in combos}, key=repr):
        try:
            scene = load_cell(path or None, over)
            if replayed:  # a cable the replay cannot simulate is refused now, not after each run's planning
                from ..physics.model import cable_arc

                cable_arc(scene)
        except ConfigError as exc:
            raise ConfigError(f"--set {' '.join(f'{k}={v}' for k, v in over)}: {exc}" if over else str(exc)) from None
        cells[path, over] = cell_digest(scene)
    return [
        Run(task, planner, mode, seed, overrides, time_limit, physics, cells[task.data.get("cell") or "", cell_part(overrides)])
        for task in tasks
        for overrides in combos
        for planner in planners
        for mode in modes
        for seed in seeds
    ]


def sort_rows(rows: list[BenchRow], planners: list[str] | None = None) -> list[BenchRow]:
    """A deterministic order for rows read back in any order: benchmarks first in their own order,
    then task files by name; planners as listed; modes as in MODES; overrides; seed."""
    planners = planners or sorted({r.get("planner", "") for r in rows})

    def key(r: dict) -> tuple:
        task = r.get("task", r["benchmark"])
        where = (0, BENCHMARKS.index(task), "") if task in BENCHMARKS else (1, 0, task)
        planner = planners.index(r["planner"]) if r.get("planner") in planners else len(planners)
        mode = MODES.index(r["mode"]) if r["mode"] in MODES else len(MODES)
        overrides = tuple((k, (0, v, "") if isinstance(v, int | float) else (1, 0, str(v))) for k, v in r.get("overrides", {}).items())
        return (*where, planner, mode, overrides, r["seed"])

    return sorted(rows, key=key)


class ResultsFile:
    """``runs.jsonl``: a ``{"meta": ...}`` line when a sweep starts or resumes, then one row per run.

    Every line is written whole (one write of the line, flushed and fsynced), so a crash can cost
    at most the last line, which the reader drops and reports.
    """

    def __init__(self, path: Path):
        self.path = path

    def start(self, meta: dict, resume: bool) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if not resume:
            self.path.unlink(missing_ok=True)
        self.append({"meta": meta})

    def append(self, record: dict) -> None:
        line = json.dumps(record, default=float, allow_nan=True) + "\n"
        with open(self.path, "a", encoding="utf-8") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())

    def read(self, repair: bool = False) -> tuple[dict[str, BenchRow], dict]:
        """The rows by key (the last line of a key wins) and the last meta.  A line cut short by
        a crash is dropped with a warning, and with ``repair`` cut off the file, so the next
        append starts on a line of its own."""
        from ..files.schema import read_text

        text = read_text(self.path, "results file", 2_000_000_000)
        rows: dict[str, BenchRow] = {}
        meta: dict = {}
        commands: list[str] = []  # every sweep that wrote here, resumed ones included, in order
        complete = text.rfind("\n") + 1
        for number, line in enumerate(text[:complete].splitlines(), 1):
            record = self._parse(line, number)
            if record is None:
                continue
            if "meta" in record:
                meta = record["meta"]
                if meta.get("command") and meta["command"] != (commands[-1] if commands else None):
                    commands.append(meta["command"])
            else:
                rows[record["key"]] = record
        if len(commands) > 1:
            meta = {**meta, "commands": commands}
        if text[complete:].strip():
            warnings.warn(f"{self.path}: its last line was cut short (a crash while writing it); that run is not counted", stacklevel=2)
            if repair:
                os.truncate(self.path, len(text[:complete].encode()))
        return rows, meta

    def _parse(self, line: str, number: int) -> dict | None:
        if not line.strip():
            return None
        try:
            record = json.loads(line)
            if "meta" in record or ("key" in record and "benchmark" in record):
                return record
        except (json.JSONDecodeError, TypeError):
            pass
        raise ConfigError(f"{self.path}: line {number} is not a tetherplan run or sweep record")
