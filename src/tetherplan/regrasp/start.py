"""Where a task starts and ends in joint space: the arms' joints, the hand that holds the tool at the start and the
grasp its joints imply, and the joints the arms end at.

A task names its start configuration (``arms_deg``), else the cell's home; ``start.held_by`` says the tool starts in
that hand.  The grasp is then the one of the cell's grasp database that the hand's pose and the tool's pose imply,
within :data:`GRASP_TOL_M` and :data:`GRASP_TOL_DEG`: nothing else can be planned on (the regrasp graph is built from
the database).  The start tool pose is then where that grasp puts the tool, so that the plan starts exactly there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import defaults as D
from ..cell.geometry import invert
from ..cell.workcell import WorkCell
from ..errors import NoGrasp
from ..model.task import Task
from .grasps import Grasp

GRASP_TOL_M = 0.005  # how far the tool may sit in the hand from a database grasp and still be that grasp
GRASP_TOL_DEG = 5.0


@dataclass(frozen=True, eq=False)
class Ends:
    """A task's start and end in the cell: joints (rad, full configuration), the start tool pose, the held grasp."""

    q_start: np.ndarray
    world_T_tool: np.ndarray  # the tool at the start (snapped onto the held grasp)
    held_by: str | None
    grasp: int | None  # the database grasp the start hand holds
    q_end: np.ndarray | None  # None: the arms end at home (or the tool held, ``end: hold``)

    def held(self, grasps: list[Grasp]) -> tuple[str, Grasp] | None:
        return None if self.held_by is None else (self.held_by, grasps[self.grasp])


def task_ends(cell: WorkCell, task: Task, grasps: list[Grasp]) -> Ends:
    """Resolve ``arms_deg``, ``start.held_by`` and ``end: {arms_deg}`` in ``cell``; a ConfigError (NoGrasp for a hand
    that holds the tool in no grasp of the database) names the key and what is wrong."""
    where = f"{task.path}: " if task.path else ""
    robot = cell.robot
    q_start = robot.configuration(task.start_arms, f"{where}arms_deg")
    q_end = robot.configuration(task.end_arms, f"{where}end.arms_deg") if task.end == D.END_AT_ARMS else None
    world_T_tool, grasp = np.asarray(task.start, dtype=float), None
    if task.held_by is not None:
        grasp = held_grasp(cell, grasps, task.held_by, q_start, world_T_tool, f"{where}start.held_by")
        world_T_tcp = robot.tcp_poses_batch(task.held_by, robot.arm_q(q_start, task.held_by)[None])[0]
        world_T_tool = world_T_tcp @ grasps[grasp].tcp_T_tool
    return Ends(q_start, world_T_tool, task.held_by, grasp, q_end)


def held_grasp(cell: WorkCell, grasps: list[Grasp], arm: str, q: np.ndarray, world_T_tool: np.ndarray, where: str) -> int:
    """The database grasp nearest the one ``arm`` at ``q`` holds the tool at ``world_T_tool`` with."""
    robot = cell.robot
    world_T_tcp = robot.tcp_poses_batch(arm, robot.arm_q(q, arm)[None])[0]
    tcp_T_tool = invert(world_T_tcp) @ world_T_tool
    table = np.array([g.tcp_T_tool for g in grasps])
    offset = np.linalg.norm(table[:, :3, 3] - tcp_T_tool[:3, 3], axis=1)
    cos = (np.einsum("nij,ij->n", table[:, :3, :3], tcp_T_tool[:3, :3]) - 1.0) / 2.0
    angle = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    score = offset / GRASP_TOL_M + angle / GRASP_TOL_DEG
    inside = (offset <= GRASP_TOL_M) & (angle <= GRASP_TOL_DEG)
    best = int(np.argmin(np.where(inside, score, np.inf))) if inside.any() else int(np.argmin(score))
    if not inside[best]:
        raise NoGrasp(
            f"{where}: the {arm} gripper at these joints holds the tool {1000 * offset[best]:.1f} mm and {angle[best]:.1f} deg from "
            f"the nearest grasp of the cell's database (grasp {best}; at most {1000 * GRASP_TOL_M:g} mm and {GRASP_TOL_DEG:g} deg)"
        )
    return best
