"""The auditor's own collision check: Pinocchio places the collision model (its forward kinematics and geometry
placements) and Coal's broad phase (a dynamic AABB tree) picks the pairs Coal's narrow phase sees.  The compiled pair
bounds and narrow-phase calls the planner checks its motions with (``kernels.PairBounds.collide``) take no part, so a
fault in that placement or culling cannot pass ``tetherplan check`` unseen.  What both share is the cell's: the
shapes, the pairs a query checks and their margins (``cell.prepare``), and the states packed as the model's joint
vectors (``kernels.pack``: the tool's pose and the cable's pieces, which ``tests/test_balancer.py`` holds to the
replayed cable)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..cell.batches import with_relief
from ..cell.coal_model import without_warm_start
from ..cell.collision import PreparedChecker
from ..cell.query import CollisionQuery
from ..cell.workcell import WorkCell
from ..lru import PerOwner

_POOLS = PerOwner(32)  # per cell: one broad phase per query's pairs and gripper openings (~ms to build)


def free(cell: WorkCell, query: CollisionQuery, Q: np.ndarray) -> np.ndarray:
    """Per configuration of Q (N, the robot's q), whether it is free of collision and the balancer allows it (the
    tool's pose follows from the query and Q), as ``cell.prepare(query).check(Q)`` says with the planner's code."""
    checker = cell.prepare(query)
    columns, allowed = checker.packed(Q)
    pool = _POOLS.get(cell, checker.key, lambda: _broad_phase(checker))
    hit = np.asarray(pin.computeCollisionsInParallel(1, pool, columns, True, False), dtype=bool)
    return ~hit & allowed


def _broad_phase(checker: PreparedChecker) -> pin.BroadPhaseManagerPool_DynamicAABBTreeCollisionManager:
    geom = checker.geom  # a copy: the fingers at the query's openings, its pairs listed
    pool = pin.BroadPhaseManagerPool_DynamicAABBTreeCollisionManager(checker.parent.model, geom, 1)
    with_relief(without_warm_start(pool.getGeometryData(0)), geom, checker.query.relief)  # the managers read these in place
    return pool
