"""Re-verification of a segment's timed samples: collisions, θ, Γ, twist and density, as along any path.

A trajectory strays from the densely validated polyline it was made from (corners are
rounded), so its samples are checked themselves before a plan may hold them.  The collision
query of a segment is defined here once; ``tetherplan check`` uses the same one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..cable.angles import MAX_STEP_DEG, accumulate, cable_directions, gamma, max_step_deg, twist_deg
from ..cable.constraints import CableConstraints
from ..cell.query import CollisionQuery
from ..cell.workcell import WorkCell
from ..model.plan import Segment
from ..motion.evaluators import JOINT_STEP, Accumulators

CONTACT_KINDS = ("approach", "grasp", "release", "depart")  # motions whose fingers may touch the tool


def segment_query(seg: Segment, resting: np.ndarray, cable: bool) -> CollisionQuery:
    """What stays fixed while a segment's states are collision-checked."""
    touching = {seg.holding} if seg.holding else set()
    if seg.kind in CONTACT_KINDS:
        touching.add(seg.arm)
    return CollisionQuery(
        holding=seg.holding,
        tcp_T_tool=seg.tcp_T_tool,
        world_T_tool=None if seg.holding else resting,
        openings=dict(seg.openings),
        touching=frozenset(touching),
        moving=frozenset({seg.arm}),
        cable=cable,
    )


@dataclass(eq=False)
class SampleCheck:
    """The cable state along a segment's samples and the first rule they break (None: valid)."""

    theta_deg: np.ndarray
    a_theta: np.ndarray
    a_phi: np.ndarray
    twist_deg: np.ndarray
    problem: str | None
    colliding: int | None = None  # a sample in collision, when that is the problem
    at: int | None = None  # the sample where the problem shows (a collision: ``colliding``)

    @property
    def valid(self) -> bool:
        return self.problem is None


def cable_along(cell: WorkCell, seg: Segment, Q: np.ndarray, resting: np.ndarray, start: Accumulators) -> tuple[np.ndarray, ...]:
    """Tool poses, cable directions (tool frame), θ (deg), the accumulators and the twist along states ``Q``."""
    if seg.holding is None:
        world_T_tool = np.broadcast_to(resting, (len(Q), 4, 4))
    else:
        robot = cell.robot
        world_T_tool = robot.tcp_poses_batch(seg.holding, robot.arm_q(Q, seg.holding)) @ seg.tcp_T_tool
    if seg.holding is None:  # the tool rests: one cable state for every sample
        b, theta = cable_directions(world_T_tool[:1], cell.anchor)
        b = np.broadcast_to(b, (len(Q), 3))
    else:
        b, theta = cable_directions(world_T_tool, cell.anchor)
    n = len(Q)
    if seg.holding is None or seg.region is None:
        return world_T_tool, b, np.broadcast_to(theta, n).copy(), *(np.full(n, float(a)) for a in start)
    a_theta, a_phi = accumulate(b, seg.region, start[:2])
    return world_T_tool, b, theta, a_theta, a_phi, twist_deg(world_T_tool, start[2])


def check_samples(
    cell: WorkCell, constraints: CableConstraints, seg: Segment, Q: np.ndarray, resting: np.ndarray, start: Accumulators
) -> SampleCheck:
    """Check the states ``Q`` (N,12) of one segment in order, the accumulators and twist carried from ``start``."""
    world_T_tool, b, theta, a_theta, a_phi, twist = cable_along(cell, seg, Q, resting, start)
    problem, colliding, at = None, None, None
    steps = np.abs(np.diff(Q, axis=0)).max(axis=1) if len(Q) > 1 else np.zeros(0)
    turn = max_step_deg(b) if seg.holding is not None else 0.0
    g = gamma(a_theta, a_phi)
    if (steps > JOINT_STEP).any():
        problem, at = f"joint step {steps.max():.3g} rad > {JOINT_STEP} rad", int(np.argmax(steps > JOINT_STEP)) + 1
    elif turn > MAX_STEP_DEG:
        problem, at = f"cable turns {turn:.3g} deg > {MAX_STEP_DEG:g} deg between samples", _first_turn_over(b, MAX_STEP_DEG)
    elif constraints.bending and theta.max() > constraints.bending_max_deg:
        problem = f"bending {theta.max():.1f} deg > {constraints.bending_max_deg:g} deg"
        at = int(np.argmax(theta > constraints.bending_max_deg))
    elif constraints.accumulation and g.max() > constraints.accumulation_max_deg:
        problem, at = (
            f"accumulation {g.max():.1f} deg > {constraints.accumulation_max_deg:g} deg",
            int(np.argmax(g > constraints.accumulation_max_deg)),
        )
    elif constraints.twist and np.abs(twist).max() > constraints.twist_max_deg:
        problem = f"twist {np.abs(twist).max():.1f} deg > {constraints.twist_max_deg:g} deg"
        at = int(np.argmax(np.abs(twist) > constraints.twist_max_deg))
    else:
        held = world_T_tool if seg.holding is not None else None
        colliding = at = cell.prepare(segment_query(seg, resting, constraints.cable_collision)).first_collision(Q, held)
        if colliding is not None:
            problem = f"collision at sample {colliding}"
    return SampleCheck(theta, a_theta, a_phi, twist, problem, colliding, at)


def _first_turn_over(b: np.ndarray, limit: float) -> int:
    """The first sample whose cable direction turned more than ``limit`` from the one before (the
    largest turn over b[:k+1] grows with k: a bisection over the compiled definition)."""
    lo, hi = 1, len(b) - 1  # max_step_deg(b[: hi + 1]) > limit
    while lo < hi:
        mid = (lo + hi) // 2
        if max_step_deg(b[: mid + 1]) > limit:
            hi = mid
        else:
            lo = mid + 1
    return hi
