"""The work cell: robot model, collision model, tool and balancer, built from one cell file."""

from __future__ import annotations

from functools import cached_property, lru_cache
from pathlib import Path

import numpy as np

from ..deprecation import renamed_attribute
from .collision import CollisionChecker, PreparedChecker
from .config import CellConfig, cell_digest, load_cell
from .ik import solve_ik
from .meshes import centre_of_mass, load_mesh
from .query import CollisionQuery
from .robot import RobotModel


class WorkCell:
    """Everything geometric about the cell; the planner's single entry point to it."""

    scene = renamed_attribute("scene", "config", "0.10")

    def __init__(self, config: CellConfig):
        self.config = config
        self.robot = RobotModel(config)
        self.collision = CollisionChecker(self.robot)
        self.anchor = config.anchor
        # The tool's centre of mass in the tool frame (its mesh as a solid of uniform density); read
        # now, so a broken mesh file is a configuration error rather than a crash deep in planning.
        self.tool_com = centre_of_mass(*load_mesh(config.tool_mesh))

    @cached_property
    def digest(self) -> str:
        """A hash of everything the cell's geometry comes from (for on-disk caches)."""
        return cell_digest(self.config)

    @classmethod
    def from_file(cls, path: Path | str | None = None) -> "WorkCell":
        return cls(load_cell(path))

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
