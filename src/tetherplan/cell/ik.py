"""Inverse kinematics of one arm for TCP poses in the world, behind one interface.

The scene picks the solver per arm (``robot.ik``):

- a Universal Robots model (``ur3``, ``ur5e``, …): ``ur_analytic_ik`` solves ``base -> tool0`` in
  closed form (up to 8 branches);
- ``numeric``, for an arm without one: damped least squares on the arm's URDF chain
  (``kernels.Chain.ik``, any number of revolute or prismatic joints) from the seed and from
  ``IK_RESTARTS`` fixed starts spread over the joint box (drawn once per arm with a fixed seed, so
  every run finds the same solutions); on a 7-dof chain the starts reach different points of the
  redundancy (``tests/test_ik.py`` on the Franka Panda's).  The cell around it is still two 6-joint
  arms (``RobotModel``).

A closed-form branch is kept only where the URDF chain puts the TCP on the pose (a ``robot.ik``
model that is not the URDF's arm finds nothing rather than wrong configurations).  Either way each
revolute joint of a solution is then shifted by multiples of 2*pi to the equivalent nearest the
seed that lies inside the joint limits, and coinciding solutions are one (``kernels.ik_select``).  Batches of poses are solved together (the key-pose databases solve
thousands).
"""

from __future__ import annotations

import functools
import os

import numpy as np
import ur_analytic_ik

from .. import kernels
from ..defaults import IK_RESTARTS, NUMERIC_IK
from .robot import RobotModel

MAX_BRANCHES = 8  # of the closed-form solvers
ON_POSE_M = 1e-6  # a closed-form branch's TCP off the pose by more (position or rotation entries): not the URDF's arm
# Numeric starts that met on one solution stop within ~1e-8 rad of each other (the closed form's
# coinciding branches: within 1e-9).
SAME_NUMERIC_RAD = 1e-6
# Steps of one numeric start: a start that converges does so in ~20 on the UR3 (95 % of those that
# converge in 400 do in 50), and most of the time goes to the starts that do not.
IK_ITERATIONS = 60
RESTART_SEED = 20201218  # the numeric starts' generator: fixed, so the starts are the same in every run


def solver(robot: RobotModel, arm: str) -> str:
    return robot.config.arms[arm].ik


@functools.lru_cache(maxsize=8)
def _restarts(lower: bytes, upper: bytes) -> np.ndarray:
    lo, hi = np.frombuffer(lower), np.frombuffer(upper)
    return np.random.default_rng(RESTART_SEED).uniform(lo, hi, (IK_RESTARTS, len(lo)))


def raw_ik(robot: RobotModel, arm: str, world_T_tcp: np.ndarray, seeds: np.ndarray | None = None, restarts: bool = True) -> np.ndarray:
    """Solutions (N, B, dof) of N TCP poses (N,4,4), NaN rows where there are fewer.

    Closed form: the B = 8 branches, whatever the seeds.  Numeric: one solution per start, the
    seed (N,dof; default home) first, then (``restarts``) the IK_RESTARTS fixed starts."""
    world_T_tcp = np.ascontiguousarray(world_T_tcp, dtype=float).reshape(-1, 4, 4)
    name = solver(robot, arm)
    if name == NUMERIC_IK:
        return _numeric(robot, arm, world_T_tcp, seeds, restarts)
    base_T_tool0 = robot.base_T_tool0(arm, world_T_tcp)
    solve = getattr(ur_analytic_ik, name).inverse_kinematics
    out = np.full((len(base_T_tool0), MAX_BRANCHES, 6), np.nan)
    for k, T in enumerate(base_T_tool0):
        branches = np.array(solve(np.ascontiguousarray(T))).reshape(-1, 6)
        out[k, : len(branches)] = branches
    return _on_pose(robot, arm, out, world_T_tcp)


def _on_pose(robot: RobotModel, arm: str, raw: np.ndarray, world_T_tcp: np.ndarray) -> np.ndarray:
    """``raw`` with the branches whose TCP (by the URDF chain) is off its pose blanked."""
    found = ~np.isnan(raw[..., 0])
    reached = robot.chains[arm].fk(np.ascontiguousarray(raw[found]))
    off = np.abs(reached - world_T_tcp[np.nonzero(found)[0]]).max(axis=(1, 2)) > ON_POSE_M
    rows = np.argwhere(found)[off]
    raw[rows[:, 0], rows[:, 1]] = np.nan
    return raw


def _numeric(robot: RobotModel, arm: str, world_T_tcp: np.ndarray, seeds: np.ndarray | None, restarts: bool) -> np.ndarray:
    lower, upper = robot.limits(arm)
    dof = len(lower)
    seeds = robot.arm_q(robot.q_home, arm) if seeds is None else seeds
    starts = np.broadcast_to(np.asarray(seeds, dtype=float).reshape(-1, 1, dof), (len(world_T_tcp), 1, dof))
    if restarts:
        fixed = _restarts(np.asarray(lower, float).tobytes(), np.asarray(upper, float).tobytes())
        starts = np.concatenate([starts, np.broadcast_to(fixed, (len(starts), *fixed.shape))], axis=1)
    return robot.chains[arm].ik(world_T_tcp, np.ascontiguousarray(starts), lower, upper, iterations=IK_ITERATIONS, threads=_cores())


def _cores() -> int:
    """The cores this process may run on (a bench worker pinned to one gets one thread)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def raw_ik_rows(robot: RobotModel, arm: str, world_T_tcp: np.ndarray, rows: np.ndarray, seeds: np.ndarray) -> np.ndarray:
    """The solutions of the poses ``world_T_tcp[rows]`` nearest each row's seed (a nearby pose's
    solution, for the same branch): the closed form solves each distinct pose once; the numeric
    solver starts each row at its seed only."""
    if solver(robot, arm) == NUMERIC_IK:
        return raw_ik(robot, arm, np.asarray(world_T_tcp)[rows], seeds, restarts=False)
    return raw_ik(robot, arm, world_T_tcp)[rows]


def select(
    raw: np.ndarray, seeds: np.ndarray, lower: np.ndarray, upper: np.ndarray, periodic: np.ndarray | None = None, same: float = 1e-9
) -> list[np.ndarray]:
    """Per pose, the solutions (K,dof) inside the limits, nearest the seed first.

    Each periodic (revolute) joint of a solution is shifted by multiples of 2*pi to the
    equivalent nearest the seed inside its limits; a solution with a joint that has none is
    dropped, and a solution within ``same`` rad of an earlier one (at singularities, or two
    starts that met) is that one (``kernels.ik_select``).
    """
    best, count = select_arrays(raw, seeds, lower, upper, periodic, same)
    return [best[n, : count[n]] for n in range(len(best))]


def select_arrays(
    raw: np.ndarray, seeds: np.ndarray, lower: np.ndarray, upper: np.ndarray, periodic: np.ndarray | None = None, same: float = 1e-9
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`select` as arrays: the solutions (N,B,dof), kept ones first in order, and their counts (N,)."""
    dof = raw.shape[-1]
    seeds = np.broadcast_to(np.asarray(seeds, dtype=float).reshape(-1, dof), (len(raw), dof))
    raw, seeds, lower, upper = (np.ascontiguousarray(a, dtype=float) for a in (raw, seeds, lower, upper))
    if not np.isfinite(seeds).all():
        raise ValueError("IK seeds must be finite joint angles")  # no branch is nearest a NaN
    flags = None if periodic is None else np.ascontiguousarray(periodic, dtype=bool)
    return kernels.ik_select(raw, seeds, lower, upper, flags, same)


def same_rad(robot: RobotModel, arm: str) -> float:
    """How close two of the arm's solver's solutions must be to count as one."""
    return SAME_NUMERIC_RAD if solver(robot, arm) == NUMERIC_IK else 1e-9


def solve_ik_batch(robot: RobotModel, arm: str, world_T_tcp: np.ndarray, seeds: np.ndarray) -> list[np.ndarray]:
    """All IK solutions (K,dof) inside the joint limits of each of N TCP poses, nearest its seed first."""
    lower, upper = robot.limits(arm)
    seeds = np.asarray(seeds, dtype=float).reshape(-1, len(lower))
    return select(raw_ik(robot, arm, world_T_tcp, seeds), seeds, lower, upper, robot.revolute(arm), same_rad(robot, arm))


def solve_ik(robot: RobotModel, arm: str, world_T_tcp: np.ndarray, seed: np.ndarray | None = None) -> np.ndarray:
    """All IK solutions (K,dof) inside the joint limits, nearest the seed first; K may be 0."""
    seed = robot.arm_q(robot.q_home, arm) if seed is None else np.asarray(seed, dtype=float)
    return solve_ik_batch(robot, arm, np.asarray(world_T_tcp, dtype=float)[None], seed[None])[0]
