"""Random tool re-posing tasks, for fuzzing the planner and for long runs.

A task's start is drawn on the pick arm's side of the table and its goal on the place arm's, in the
box the benchmark poses span widened by 5 cm (``START_BOX``, ``GOAL_BOX``: within both arms' reach
over the table), each with a uniformly random orientation, kept only when the cable's bending at
the pose is under θ_t and its pay-out within the balancer's range — a pose the planner may still
refuse for another reason (the tool or the cable meeting the cell, no grasp), which is what the
fuzz is for.  The same seed gives the same tasks.
"""

from __future__ import annotations

import numpy as np

from .. import defaults as D
from ..errors import ConfigError
from ..scene.geometry import pose_from_dict
from ..scene.workcell import WorkCell
from .keyposes import pose_bending_deg

START_BOX = ((0.20, 0.45), (0.05, 0.30), (1.15, 1.40))  # x, y, z ranges [m], world frame
GOAL_BOX = ((0.20, 0.45), (-0.30, -0.05), (1.15, 1.40))
MAX_DRAWS = 1000  # per pose: the bending limit leaves about half the orientations


def _rpy_deg(R: np.ndarray) -> list[float]:
    """Roll, pitch, yaw (x, then y, then z, fixed axes) of a rotation, in degrees: the task file's rpy_deg."""
    pitch = np.arcsin(-np.clip(R[2, 0], -1.0, 1.0))
    roll, yaw = np.arctan2(R[2, 1], R[2, 2]), np.arctan2(R[1, 0], R[0, 0])
    return [round(float(np.degrees(a)), 4) for a in (roll, pitch, yaw)]


def _draw_pose(cell: WorkCell, rng: np.random.Generator, box: tuple, max_theta_deg: float) -> dict:
    scene = cell.scene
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
        reach = float(np.linalg.norm(cell.anchor - T[:3, 3]))
        if pose_bending_deg(cell, T) <= max_theta_deg and scene.min_extension <= reach <= scene.max_extension:
            return pose
    raise ConfigError(
        f"{scene.source}: no pose in the box {box} has the bending under {max_theta_deg:g} deg and the pay-out within "
        f"balancer.min_extension_m–max_extension_m ({MAX_DRAWS} draws): this cell's balancer does not reach the generator's boxes"
    )


def generate_tasks(cell: WorkCell, n: int, seed: int = 0, max_theta_deg: float = D.BENDING_MAX_DEG) -> list[dict]:
    """``n`` task-file dictionaries (one goal each), drawn with ``seed``."""
    rng = np.random.default_rng(seed)
    return [
        {
            "name": f"gen{seed}_{k:04d}",
            "start": _draw_pose(cell, rng, START_BOX, max_theta_deg),
            "goals": [_draw_pose(cell, rng, GOAL_BOX, max_theta_deg)],
            "pick_arm": D.PICK_ARM,
            "place_arm": D.PLACE_ARM,
        }
        for k in range(n)
    ]
