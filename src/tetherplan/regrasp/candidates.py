"""The ``low_torque`` objective's candidates: the chains of a leg planned in full, and the wrist load their
trajectories carry, by which the planner keeps one (``planner.objective_candidates``)."""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..cable.wrist_load import wrist_load
from ..cell.workcell import WorkCell
from ..errors import ConfigError
from ..trajectory.parameterize import Clock
from .sequence import CellState

MAX_CANDIDATES = 24  # the regrasp graph's shortlist (``graph.SHORTLIST``): no more chains are costed in full


@dataclasses.dataclass(frozen=True, eq=False)
class Candidate:
    """One chain of a leg planned in full (motions and trajectories): what the ``low_torque`` objective weighs."""

    load: float  # N·m: the leg's planned wrist load, ``planned_load``
    order: int  # planned so many chains before this one: ties go to the first
    key_poses: int  # of its chain
    state: CellState  # the builder's state after it (``SequenceBuilder.snapshot``)
    segments: list
    elements: list
    clock: Clock
    names: list[str]


def candidate_count(candidates: int | None, task_default: int, low_torque: bool) -> int:
    """How many chains a leg plans in full: ``candidates``, else the task's ``planner.objective_candidates``, for
    ``low_torque``; one for ``shortest``, whose chain is drawn at random."""
    n = (task_default if candidates is None else candidates) if low_torque else 1
    if not 1 <= n <= MAX_CANDIDATES:
        raise ConfigError(f"candidates: {n} is out of range [1, {MAX_CANDIDATES}]")
    return n


def leg_share(deadline: float, legs_left: int) -> float:
    """Until when a leg may plan candidates after its first: its share of the time left, so that the task's later
    legs keep theirs (the first candidate may take the whole time, as a single chain does)."""
    now = time.perf_counter()
    return now + (deadline - now) / legs_left


def least_loading(candidates: list[Candidate]) -> Candidate:
    """The candidate whose trajectories load the wrists least; of equals, the one planned first."""
    return min(candidates, key=lambda c: (c.load, c.order))


def planned_load(cell: WorkCell, segments: list) -> float:
    """The leg's wrist load as its trajectories carry it (N·m): per arm the time-weighted mean over the samples
    at which it alone holds the tool of the static load (total and the cable's share, as the ``low_torque``
    objective weighs nodes), then the worst arm plus the mean of the arms that held — so that neither arm's load
    is traded for the other's, and the arm that is not the worst is lowered too."""
    loads = {}
    for seg in segments:
        alone = seg.holding is not None and not (seg.kind == "grasp" and seg.arm != seg.holding)  # a handover's grasp: both
        if not alone or seg.trajectory is None or not len(seg.trajectory.t):
            continue
        arm, q = seg.holding, seg.trajectory.q
        if len(q) < 2:
            continue  # a single sample stands for no time
        world_T_tool = cell.robot.tcp_poses_batch(arm, cell.robot.arm_q(q, arm)) @ seg.tcp_T_tool
        load = wrist_load(cell, arm, world_T_tool, seg.tcp_T_tool)
        weight = np.gradient(seg.trajectory.t)
        total, time_s = loads.get(arm, (0.0, 0.0))
        loads[arm] = (total + float(np.sum((load.total_nm + load.cable_nm) * weight)), time_s + float(np.sum(weight)))
    means = [total / time_s for total, time_s in loads.values() if time_s > 0]
    return max(means) + float(np.mean(means)) if means else 0.0
