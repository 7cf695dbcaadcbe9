"""The task a browser tab edits: poses and settings as the task file writes them, validated on the
way in (an uploaded YAML) and on the way out (a plan, a saved file) by the task file's own schema.

Poses are kept as the user sees them, ``xyz`` in metres and ``rpy_deg`` in degrees; a task file's
``quat_wxyz`` pose is turned into roll-pitch-yaw on load.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml

from .. import defaults as D
from ..cell.geometry import pose_from_dict
from ..errors import ConfigError
from ..files.schema import MAX_FILE_BYTES, parse_yaml
from ..io.task_file import START_STATE_KEYS, plan_end, task_from_dict
from ..model.plan import Plan
from ..model.task import Task
from ..motion.planners import USABLE

MAX_GOALS = 32  # the task schema's
MAX_COORD_M = 100.0  # the task schema's bound on a coordinate
# A new goal: the last one moved by the first of these the planner accepts (-y first, so it is seen beside it).
GOAL_STEPS = ((0.0, -0.05, 0.0), (0.0, 0.05, 0.0), (0.05, 0.0, 0.0), (-0.05, 0.0, 0.0), (0.0, -0.1, 0.0), (0.0, 0.0, 0.05),
              (0.0, 0.1, 0.0), (0.0, 0.0, -0.05))  # fmt: skip


def rpy_pose(T: np.ndarray) -> dict:
    """A 4x4 pose as the task file writes it: xyz (m), rpy_deg (URDF roll-pitch-yaw)."""
    rpy = np.rad2deg(pin.rpy.matrixToRpy(np.asarray(T[:3, :3])))
    return {"xyz": [round(float(v), 6) + 0.0 for v in T[:3, 3]], "rpy_deg": [round(float(v), 4) + 0.0 for v in rpy]}  # + 0.0: no -0.0


@dataclass
class Draft:
    """One tab's task: the task file's mapping, plus the planning mode (a command-line choice)."""

    data: dict
    cell: Path
    mode: str = "proposed"
    name: str = field(default="task in the panel")  # how errors name it

    @classmethod
    def from_task(cls, task: Task, cell: Path) -> Draft:
        """The task as a tab edits it; a planner the panel cannot offer is refused in one line."""
        if task.planner not in USABLE:
            where = f"{task.path}: " if task.path else ""
            raise ConfigError(f"{where}planner.name: {task.planner!r} is not one the panel offers ({', '.join(USABLE)})")
        data = copy.deepcopy(task.source)
        data.pop("scene", None), data.pop("cell", None)  # the served cell is the tab's cell
        kept = {k: v for k, v in data["start"].items() if k in START_STATE_KEYS}
        data["start"] = {**rpy_pose(task.start), **kept}
        data["goals"] = [rpy_pose(T) for T in task.goals]
        data["handovers"] = [rpy_pose(T) for T in task.handovers]
        return cls(data, cell)

    @classmethod
    def from_upload(cls, filename: str, content: bytes, cell: Path) -> Draft:
        """A task YAML sent by the browser, validated as ``--task`` would; nothing touches the disk."""
        name = Path(filename).name or "uploaded task"
        if len(content) > MAX_FILE_BYTES:
            raise ConfigError(f"{name}: {len(content)} bytes, larger than a task file can be ({MAX_FILE_BYTES} bytes)")
        try:
            text = content.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ConfigError(f"{name}: not UTF-8 text (byte {exc.start})") from None
        data = parse_yaml(text, name)
        data.pop("scene", None), data.pop("cell", None)  # a path from the client never reaches the file system
        return cls.from_task(task_from_dict(data, name, cell=cell), cell)

    # -- poses ---------------------------------------------------------------------------
    def pose_names(self) -> list[str]:
        return ["start"] + [f"goal{i}" for i in range(1, len(self.data["goals"]) + 1)]

    def pose(self, name: str) -> dict:
        return self.data["start"] if name == "start" else self.data["goals"][self._goal_index(name)]

    def world_T_tool(self, name: str) -> np.ndarray:
        return pose_from_dict(self.pose(name))

    def set_pose(self, name: str, xyz: tuple[float, ...], rpy_deg: tuple[float, ...]) -> None:
        pose = {"xyz": [float(v) for v in xyz], "rpy_deg": [float(v) for v in rpy_deg]}
        if not all(np.isfinite(pose["xyz"] + pose["rpy_deg"])):
            raise ConfigError(f"{self.name}: {name}: a pose needs finite numbers")
        far = [v for v in pose["xyz"] if abs(v) > MAX_COORD_M]
        if far:
            raise ConfigError(f"{self.name}: {name}.xyz: {far[0]:g} m is outside the cell (at most {MAX_COORD_M:g} m from its origin)")
        turned = [v for v in pose["rpy_deg"] if abs(v) > 360.0]
        if turned:
            raise ConfigError(f"{self.name}: {name}.rpy_deg: {turned[0]:g} deg is past a full turn")
        if name == "start":
            # The hand, twist and winding of a start stay with it as it moves: planning snaps a held tool onto the
            # database grasp its hand's joints imply, and refuses a start moved more than 5 mm or 5 deg off it.
            keep = {k: v for k, v in self.data["start"].items() if k in START_STATE_KEYS}
            self.data["start"] = {**pose, **keep}
        else:
            self.data["goals"][self._goal_index(name)] = pose

    def add_goal(self, accepted: Callable[[Draft, str], bool] | None = None) -> str:
        """A goal beside the last one: the first of :data:`GOAL_STEPS` from it that ``accepted`` (the planner's pose
        checks) takes, else the first step (the readout then says why it is refused)."""
        goals = self.data["goals"]
        if len(goals) >= MAX_GOALS:
            raise ConfigError(f"{self.name}: goals: at most {MAX_GOALS}")
        last, name = goals[-1], f"goal{len(goals) + 1}"
        candidates = [{**copy.deepcopy(last), "xyz": [round(a + b, 6) + 0.0 for a, b in zip(last["xyz"], step)]} for step in GOAL_STEPS]
        for goal in candidates:
            goals.append(goal)
            if accepted is None or accepted(self, name):
                return name
            goals.pop()
        goals.append(candidates[0])
        return name

    def append_goal(self, goal: dict) -> str:
        """Add ``goal`` (a pose as the task file writes it) after the last."""
        if len(self.data["goals"]) >= MAX_GOALS:
            raise ConfigError(f"{self.name}: goals: at most {MAX_GOALS}")
        self.data["goals"].append(copy.deepcopy(goal))
        return f"goal{len(self.data['goals'])}"

    # -- where the robot starts ----------------------------------------------------------
    def start_arms(self) -> dict[str, list[float]]:
        """The task's ``arms_deg`` (an arm not in it starts at home)."""
        return {arm: list(v) for arm, v in self.data.get("arms_deg", {}).items()}

    def set_start_arm(self, arm: str, text: str, dof: int) -> None:
        """An arm's start joints typed as comma-separated degrees; empty: home."""
        arms = self.data.setdefault("arms_deg", {})
        if not text.strip():
            arms.pop(arm, None)
        else:
            try:
                values = [float(v) for v in text.replace(";", ",").split(",")]
            except ValueError:
                raise ConfigError(f"{self.name}: arms_deg.{arm}: {text!r} is not comma-separated numbers (degrees)") from None
            if len(values) != dof:
                raise ConfigError(f"{self.name}: arms_deg.{arm}: {len(values)} values for the arm's {dof} joints")
            if not np.all(np.isfinite(values)):
                raise ConfigError(f"{self.name}: arms_deg.{arm}: {text!r} holds a value that is not a finite number")
            arms[arm] = values
        if not arms:
            self.data.pop("arms_deg")

    def continue_from(self, plan: Plan) -> None:
        """Start where ``plan`` ended: its last joints, the tool where it left it (in the hand that holds it), its twist."""
        start, arms_deg = plan_end(plan)
        self.data["start"] = {**rpy_pose(pose_from_dict(start)), **{k: v for k, v in start.items() if k in START_STATE_KEYS}}
        self.data["arms_deg"] = arms_deg
        if "held_by" in start:
            self.data.pop("pick_arm", None)  # the hand that holds the tool carries it first

    def remove_goal(self, name: str) -> None:
        if len(self.data["goals"]) == 1:
            raise ConfigError(f"{self.name}: goals: a task needs at least one goal")
        del self.data["goals"][self._goal_index(name)]

    def _goal_index(self, name: str) -> int:
        k = int(name.removeprefix("goal")) - 1
        if not name.startswith("goal") or not 0 <= k < len(self.data["goals"]):
            raise ConfigError(f"{self.name}: no pose {name!r}")
        return k

    def reading_key(self, name: str) -> str:
        """What a pose's readout depends on: the pose, whether it is the last, the settings, the mode."""
        settings = {k: v for k, v in self.data.items() if k not in ("start", "goals")}
        return json.dumps([self.mode, self.pose(name), name == self.pose_names()[-1], settings], sort_keys=True)

    # -- settings ------------------------------------------------------------------------
    def constraint(self, which: str, key: str, default: object) -> object:
        return self.data.get("constraints", {}).get(which, {}).get(key, default)

    def set_constraint(self, which: str, key: str, value: object) -> None:
        self.data.setdefault("constraints", {}).setdefault(which, {})[key] = value

    def planner_setting(self, key: str, default: object) -> object:
        return self.data.get("planner", {}).get(key, default)

    def set_planner_setting(self, key: str, value: object) -> None:
        self.data.setdefault("planner", {})[key] = value

    @property
    def end(self) -> str | dict:
        """``home``, ``hold``, or a task file's ``{arms_deg: …}``."""
        return self.data.get("end", D.END)

    # -- out -----------------------------------------------------------------------------
    def task(self) -> Task:
        """The validated task (ConfigError naming the key otherwise)."""
        return task_from_dict(copy.deepcopy(self.data), self.name, cell=self.cell)

    def yaml(self) -> str:
        """The task file, validated first: what ``tetherplan plan --task`` reads back."""
        self.task()
        data = {"name": self.data["name"], "cell": str(self.cell), **{k: v for k, v in self.data.items() if k != "name"}}
        header = "# saved by tetherplan serve; plan it with: tetherplan plan --task FILE\n"
        return header + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, allow_unicode=True)
