"""The task: where the tool starts, the goals in order, the arms, the cable constraints and the planner's settings.

``tetherplan.io.task_file`` reads it from YAML (``config/tasks/*.yaml``) or builds it from a cell's benchmark poses.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import defaults as D
from ..cable.constraints import CableConstraints
from ..deprecation import renamed_attribute


@dataclass(eq=False)
class Task:
    """A validated task; poses are world_T_tool 4x4 matrices."""

    name: str
    cell: Path | None  # the cell file it is planned in (None: the default cell)
    start: np.ndarray
    goals: list[np.ndarray]
    handovers: list[np.ndarray]
    pick_arm: str = D.PICK_ARM
    place_arm: str = D.PLACE_ARM
    end: str = D.END  # home: the placing arm releases the tool at the last goal and goes home; hold: it keeps holding it there;
    # arms: the arms end at ``end_arms``
    constraints: CableConstraints = field(default_factory=CableConstraints)
    planner: str = D.PLANNER
    objective: str | None = None  # None: low_torque in proposed mode, shortest in unconstrained
    objective_candidates: int = D.LOW_TORQUE_CANDIDATES  # low_torque: chains per leg planned in full, the least loading kept
    time_limit_s: float = D.TASK_TIME_LIMIT_S
    motion_time_limit_s: float = D.MOTION_TIME_LIMIT_S  # hard cap per motion; the edge budget normally ends it first
    motion_edge_budget: int = D.EDGE_BUDGET
    seed: int = D.SEED
    source: dict = field(default_factory=dict)  # the task as written, echoed into plan files
    path: Path | None = None  # the file it came from, for error messages
    goal_names: list[str] = field(default_factory=list)
    # Where the robot is when the task starts: per arm, its joints in rad (an arm not named starts at the cell's home);
    # the arm whose gripper holds the tool at ``start`` (None: it rests there); the cable's twist carried in [deg].
    start_arms: dict[str, np.ndarray] = field(default_factory=dict)
    held_by: str | None = None
    start_twist_deg: float = 0.0
    start_winding_deg: tuple[float, float] = (0.0, 0.0)  # a held start's signed sums (A_Θ, A_φ) of Eq. 3 so far, in that grasp
    end_arms: dict[str, np.ndarray] = field(default_factory=dict)  # with ``end: arms``: per arm, its last joints (rad)

    scene = renamed_attribute("scene", "cell", "0.10")

    def __post_init__(self) -> None:
        if not self.goal_names:
            self.goal_names = [f"goal{i}" for i in range(1, len(self.goals) + 1)]
