"""OMPL plugins that make any OMPL geometric planner cable-aware.

:class:`ArmSpace` is the moving arm's joints (weight 1), optionally compounded with a
zero-weight 3-vector of metadata, the accumulators (A_Θ, A_φ) and the tool's twist in degrees:
weight zero keeps them out of distances, nearest neighbours and the goal test.
:class:`CableMotionValidator` integrates them along each edge from its parent state and writes
the result into ``s2``; forward-tree planners copy ``s2`` into their tree, so every tree state
carries the accumulation and twist of the path that created it.  Planners whose trees also grow from the goal, and
informed samplers (which need a plain real vector space), get the space without metadata;
what they return is re-validated densely from the start (``tetherplan.motion.search``).
OMPL's Python ``MotionValidator`` never fills ``lastValid``; none of the registry's planners
needs it.
"""

from __future__ import annotations

import numpy as np
from ompl import base as ob

from .evaluators import NO_ACCUMULATION, Accumulators, MotionEvaluator, verdict_of

META_BOUND = 1e9


class ArmSpace:
    """The state space of one arm's motion, and how its states are read and written."""

    def __init__(self, lower: np.ndarray, upper: np.ndarray, metadata: bool):
        self.metadata, self.dof = metadata, len(lower)
        joints = ob.RealVectorStateSpace(self.dof)
        bounds = ob.RealVectorBounds(self.dof)
        for k in range(self.dof):
            bounds.setLow(k, float(lower[k]))
            bounds.setHigh(k, float(upper[k]))
        joints.setBounds(bounds)
        self.joints_space = joints
        if not metadata:
            self.space = joints
            return
        meta = ob.RealVectorStateSpace(len(NO_ACCUMULATION))
        meta_bounds = ob.RealVectorBounds(len(NO_ACCUMULATION))
        meta_bounds.setLow(-META_BOUND)
        meta_bounds.setHigh(META_BOUND)
        meta.setBounds(meta_bounds)
        self.meta_space = meta
        space = ob.CompoundStateSpace()
        space.addSubspace(joints, 1.0)
        space.addSubspace(meta, 0.0)
        # KPIECE-family planners project states; project the joints, never the metadata.
        space.registerDefaultProjection(ob.SubspaceProjectionEvaluator(space, 0))
        self.space = space

    def joints(self, state: ob.State) -> np.ndarray:
        return np.array((state[0] if self.metadata else state)[: self.dof])

    def meta(self, state: ob.State) -> Accumulators:
        if not self.metadata:
            return NO_ACCUMULATION
        m = state[1]
        return (m[0], m[1], m[2])

    def set(self, state: ob.State, q: np.ndarray, meta: Accumulators = NO_ACCUMULATION) -> None:
        j = state[0] if self.metadata else state
        for k in range(self.dof):
            j[k] = float(q[k])
        self.set_meta(state, meta)

    def set_meta(self, state: ob.State, meta: Accumulators) -> None:
        if self.metadata:
            m = state[1]
            m[0], m[1], m[2] = (float(a) for a in meta)


class CableValidityChecker(ob.StateValidityChecker):
    """One state: collision (arms, grippers, obstacles, table, tool, cable) and bending."""

    def __init__(self, si: ob.SpaceInformation, arm_space: ArmSpace, evaluator: MotionEvaluator):
        super().__init__(si)
        self.arm_space, self.evaluator = arm_space, evaluator

    def isValid(self, state: ob.State) -> bool:
        return self.evaluator.state_valid(self.arm_space.joints(state))


class CableMotionValidator(ob.MotionValidator):
    """One edge: dense interpolation, one batched collision call, bending, accumulation and twist.

    On success the accumulators and twist at the end of the edge are written into ``s2`` (when the
    space carries them).  ``edges`` counts the calls: the search's deterministic budget.
    """

    def __init__(self, si: ob.SpaceInformation, arm_space: ArmSpace, evaluator: MotionEvaluator):
        super().__init__(si)
        self.arm_space, self.evaluator = arm_space, evaluator
        self.verdict = verdict_of(evaluator)
        self.edges = 0
        self.states = 0

    def checkMotion(self, s1: ob.State, s2: ob.State) -> bool:
        space = self.arm_space
        result = self.verdict(space.joints(s1), space.joints(s2), space.meta(s1))
        self.edges += 1
        self.states += result.states
        if result.valid:
            space.set_meta(s2, result.end_accumulators)
        return result.valid
