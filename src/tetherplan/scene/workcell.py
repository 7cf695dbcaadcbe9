"""The work cell: robot model, collision model, tool and balancer, built from one scene file."""

from __future__ import annotations

from functools import cached_property, lru_cache
from pathlib import Path

import numpy as np

from .collision import CollisionChecker, CollisionQuery, PreparedChecker
from .config import SceneConfig, load_scene, scene_digest
from .ik import solve_ik
from .meshes import centre_of_mass, load_mesh
from .robot import RobotModel


class WorkCell:
    """Everything geometric about the cell; the planner's single entry point to the scene."""

    def __init__(self, scene: SceneConfig):
        self.scene = scene
        self.robot = RobotModel(scene)
        self.collision = CollisionChecker(self.robot)
        self.anchor = scene.anchor
        # The tool's centre of mass in the tool frame (its mesh as a solid of uniform density); read
        # now, so a broken mesh file is a configuration error rather than a crash deep in planning.
        self.tool_com = centre_of_mass(*load_mesh(scene.tool_mesh))

    @cached_property
    def digest(self) -> str:
        """A hash of everything the cell's geometry comes from (for on-disk caches)."""
        return scene_digest(self.scene)

    @classmethod
    def from_file(cls, path: Path | str | None = None) -> "WorkCell":
        return cls(load_scene(path))

    def prepare(self, query: CollisionQuery) -> PreparedChecker:
        return self.collision.prepare(query)

    def is_free(self, q: np.ndarray, query: CollisionQuery | None = None) -> bool:
        """Single-state check: the batch of one."""
        return bool(self.prepare(query or CollisionQuery()).check(np.asarray(q)[None])[0])

    def ik(self, arm: str, world_T_tcp: np.ndarray, seed: np.ndarray | None = None) -> np.ndarray:
        return solve_ik(self.robot, arm, world_T_tcp, seed)


@lru_cache(maxsize=4)
def default_workcell() -> WorkCell:
    """The repository's default cell, built once per process."""
    return WorkCell.from_file()
