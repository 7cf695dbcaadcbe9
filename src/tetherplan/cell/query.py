"""What stays fixed while one motion's states are checked for collision: who holds the tool, with which grasp, the
gripper openings, which arms move (``CollisionChecker.prepare`` turns it into a prepared checker)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .robot import ARMS


@dataclass(frozen=True, eq=False)
class CollisionQuery:
    """What stays fixed while checking a batch.

    ``holding``: the arm holding the tool, or None when it rests at ``world_T_tool``
    (None there too: no tool in the cell).  ``tcp_T_tool``: the grasp.  ``openings``: jaw
    opening per arm in metres.  ``touching``: arms whose fingers may touch the tool (the
    holder, and an arm closing on it in a handover).  ``moving``: arms whose links can move;
    pairs of bodies that are both static are not checked.  ``relief``: (geometry, geometry, margin)
    of cable pairs a state the world gives already has inside the cable's clearance
    (:meth:`~tetherplan.cell.collision.CollisionChecker.cable_margins`): each is in collision only below that margin.
    """

    holding: str | None = None
    tcp_T_tool: np.ndarray | None = None
    world_T_tool: np.ndarray | None = None
    openings: dict = field(default_factory=dict)
    touching: frozenset = frozenset()
    moving: frozenset = frozenset(ARMS)
    cable: bool = True
    tool_moves: bool | None = None  # None: it moves when its holder does; True: poses come per state
    relief: tuple = ()

    @property
    def has_tool(self) -> bool:
        return self.holding is not None or self.world_T_tool is not None or bool(self.tool_moves)

    @property
    def tool_moving(self) -> bool:
        if self.tool_moves is not None:
            return self.tool_moves
        return self.holding is not None and self.holding in self.moving

    def pair_key(self) -> tuple:
        """What the pair list depends on (not where the tool is, nor the gripper openings)."""
        return (self.has_tool, self.tool_moving, self.touching, self.moving, self.cable, self.relief)

    def opening_key(self) -> tuple:
        return tuple(sorted((k, round(float(v), 6)) for k, v in self.openings.items()))
