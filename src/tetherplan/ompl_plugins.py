"""OMPL plugins that make RRT cable-aware.

The state space is the moving arm's 6 joints (weight 1) compounded with a zero-weight
2-vector of metadata, the accumulators (A_theta, A_phi) in degrees: weight zero keeps them
out of distances, nearest neighbours and the goal test.  :class:`CableMotionValidator`
integrates the accumulators along each edge from its parent state and writes the result
into ``s2``; RRT copies ``s2`` into its tree, so every tree state carries the accumulation
of the path that created it.  OMPL's Python ``MotionValidator`` never fills ``lastValid``,
so only planners that do not need it (unidirectional RRT) may use these plugins.
"""

from __future__ import annotations

import numpy as np
from ompl import base as ob

from .held_tool import HeldToolEvaluator

META_BOUND = 1e9


def make_space(lower: np.ndarray, upper: np.ndarray) -> ob.CompoundStateSpace:
    joints = ob.RealVectorStateSpace(6)
    bounds = ob.RealVectorBounds(6)
    for k in range(6):
        bounds.setLow(k, float(lower[k]))
        bounds.setHigh(k, float(upper[k]))
    joints.setBounds(bounds)
    meta = ob.RealVectorStateSpace(2)
    meta_bounds = ob.RealVectorBounds(2)
    meta_bounds.setLow(-META_BOUND)
    meta_bounds.setHigh(META_BOUND)
    meta.setBounds(meta_bounds)
    space = ob.CompoundStateSpace()
    space.addSubspace(joints, 1.0)
    space.addSubspace(meta, 0.0)
    return space


def joints_of(state) -> np.ndarray:
    return np.array(state[0][:6])


def meta_of(state) -> tuple[float, float]:
    m = state[1]
    return (m[0], m[1])


def set_state(state, q, meta=(0.0, 0.0)) -> None:
    j, m = state[0], state[1]
    for k in range(6):
        j[k] = float(q[k])
    m[0], m[1] = float(meta[0]), float(meta[1])


class CableValidityChecker(ob.StateValidityChecker):
    """One state: collision (arms, grippers, frame, table, tool, cable) and bending."""

    def __init__(self, si: ob.SpaceInformation, evaluator: HeldToolEvaluator):
        super().__init__(si)
        self.evaluator = evaluator

    def isValid(self, state) -> bool:
        return bool(self.evaluator.states_valid(joints_of(state)[None])[0])


class CableMotionValidator(ob.MotionValidator):
    """One edge: dense interpolation, one batched collision call, bending and accumulation.

    On success the accumulators at the end of the edge are written into ``s2``.
    """

    def __init__(self, si: ob.SpaceInformation, evaluator: HeldToolEvaluator):
        super().__init__(si)
        self.evaluator = evaluator
        self.edges = 0
        self.states = 0

    def checkMotion(self, s1, s2) -> bool:
        result = self.evaluator.edge(joints_of(s1), joints_of(s2), meta_of(s1))
        self.edges += 1
        self.states += len(result.q) - 1
        if result.valid:
            s2[1][0] = float(result.a_theta[-1])
            s2[1][1] = float(result.a_phi[-1])
        return result.valid
