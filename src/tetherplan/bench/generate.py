"""Random tool re-posing tasks, for fuzzing the planner and for long runs.

A task's start is drawn on the pick arm's side of the table and its goal on the place arm's: in the
dual UR3, the boxes ``START_BOX`` and ``GOAL_BOX`` (within both arms' reach over the table); in a cell
with its own benchmark poses, the span of its start and of its goals widened by ``MARGIN_M``; each with a uniformly random orientation, kept only when the cable's bending at
the pose is under θ_t and the balancer allows its cable (pay-out, exit cone) — a pose the planner may still
refuse for another reason (the tool or the cable meeting the cell, no grasp), which is what the
fuzz is for.  The same seed gives the same tasks.
"""

from __future__ import annotations

import numpy as np

from .. import defaults as D
from ..cell.balancer import balancer_refusal
from ..cell.config import DEFAULT_CONFIG_DIR
from ..cell.geometry import pose_from_dict
from ..cell.workcell import WorkCell
from ..errors import ConfigError
from ..io.task_file import benchmark_poses
from ..regrasp.keyposes import pose_bending_deg

START_BOX = ((0.20, 0.45), (0.05, 0.30), (1.15, 1.40))  # the dual UR3's: x, y, z ranges [m], world frame
GOAL_BOX = ((0.20, 0.45), (-0.30, -0.05), (1.15, 1.40))
MARGIN_M = 0.1  # another cell's boxes: its benchmark start and goals' span widened by this
MAX_DRAWS = 1000  # per pose: the bending limit leaves about half the orientations


def _rpy_deg(R: np.ndarray) -> list[float]:
    """Roll, pitch, yaw (x, then y, then z, fixed axes) of a rotation, in degrees: the task file's rpy_deg."""
    pitch = np.arcsin(-np.clip(R[2, 0], -1.0, 1.0))
    roll, yaw = np.arctan2(R[2, 1], R[2, 2]), np.arctan2(R[1, 0], R[0, 0])
    return [round(float(np.degrees(a)), 4) for a in (roll, pitch, yaw)]


def _draw_pose(cell: WorkCell, rng: np.random.Generator, box: tuple, max_theta_deg: float) -> dict:
    scene = cell.config
    for _ in range(MAX_DRAWS):
        xyz = np.array([rng.uniform(lo, hi) for lo, hi in box])
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        w, x, y, z = q
        R = np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ])  # fmt: skip
        pose = {"xyz": [round(float(v), 4) for v in xyz], "rpy_deg": _rpy_deg(R)}
        T = pose_from_dict(pose)  # the pose as the task file will give it, rounding included
        if pose_bending_deg(cell, T) <= max_theta_deg and not balancer_refusal(scene, T):
            return pose
    raise ConfigError(
        f"{scene.source}: no pose in the box {box} has the bending under {max_theta_deg:g} deg and a cable the balancer allows "
        f"(pay-out within its stops' margin, inside its exit cone) ({MAX_DRAWS} draws): this cell's balancer does not reach the generator's boxes"
    )


def boxes(cell: WorkCell) -> tuple[tuple, tuple]:
    """Where starts and goals are drawn: the dual UR3's boxes, or the span of a cell's own benchmark
    start and goals (its ``poses`` file) widened by MARGIN_M."""
    if cell.config.poses == DEFAULT_CONFIG_DIR / "goals.yaml":
        return START_BOX, GOAL_BOX
    poses = benchmark_poses(cell.config.poses)

    def span(items: list[dict]) -> tuple:
        xyz = np.array([p["xyz"] for p in items], dtype=float)
        return tuple((float(lo - MARGIN_M), float(hi + MARGIN_M)) for lo, hi in zip(xyz.min(axis=0), xyz.max(axis=0)))

    return span([poses["start"]]), span(poses["goals"])


def generate_tasks(cell: WorkCell, n: int, seed: int = 0, max_theta_deg: float = D.BENDING_MAX_DEG) -> list[dict]:
    """``n`` task-file dictionaries (one goal each), drawn with ``seed``."""
    rng = np.random.default_rng(seed)
    start_box, goal_box = boxes(cell)
    return [
        {
            "name": f"gen{seed}_{k:04d}",
            "start": _draw_pose(cell, rng, start_box, max_theta_deg),
            "goals": [_draw_pose(cell, rng, goal_box, max_theta_deg)],
            "pick_arm": D.PICK_ARM,
            "place_arm": D.PLACE_ARM,
        }
        for k in range(n)
    ]
