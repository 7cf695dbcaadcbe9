"""The jerk-limited pass (Ruckig, ``ruckig`` on PyPI), used when the scene sets ``motion.jerk_deg_s3``.

TOPP-RA bounds velocity and acceleration only.  With a jerk limit, a rounded piece's TOPP-RA
samples become the moving target of Ruckig's online generator, one controller period at a
time: the result keeps every limit, lags the target a little (and so cuts corners a little
more; the samples are re-verified like any others) and ends, at rest, on the piece's end.  A
straight piece (the polyline itself, stopping at its corners) is one phase-synchronized
Ruckig motion from rest to rest instead, which stays exactly on the line.
"""

from __future__ import annotations

import numpy as np
from ruckig import InputParameter, OutputParameter, Result, Ruckig, Synchronization, Trajectory

from ..cell.config import MotionLimits

MAX_LAG_FACTOR = 4  # the tracking may take at most this many times the target's samples
END_TOL = 1e-4  # rad: Ruckig's finish, snapped onto the exact end


def _input(limits: MotionLimits, q0: np.ndarray) -> InputParameter:
    inp = InputParameter(len(q0))
    inp.max_velocity = limits.velocity.tolist()
    inp.max_acceleration = limits.acceleration.tolist()
    inp.max_jerk = limits.jerk.tolist()
    inp.current_position = q0.tolist()
    inp.current_velocity = [0.0] * len(q0)
    inp.current_acceleration = [0.0] * len(q0)
    return inp


def track(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, limits: MotionLimits) -> tuple[np.ndarray, ...] | None:
    """Follow the samples (q, qd, qdd) with jerk-limited motion; (q, qd, qdd) per period, or None."""
    n, dofs = q.shape
    qdd = qdd.copy()
    qdd[-1] = 0.0  # the end is a stop: at rest, and staying there
    otg, out = Ruckig(dofs, limits.period), OutputParameter(dofs)
    inp = _input(limits, q[0])
    rows, vel, acc = [q[0]], [np.zeros(dofs)], [np.zeros(dofs)]
    for k in range(1, MAX_LAG_FACTOR * n):
        j = min(k, n - 1)
        inp.target_position = q[j].tolist()
        inp.target_velocity = np.clip(qd[j], -limits.velocity, limits.velocity).tolist()
        inp.target_acceleration = np.clip(qdd[j], -limits.acceleration, limits.acceleration).tolist()
        result = otg.update(inp, out)
        if result not in (Result.Working, Result.Finished):
            return None
        rows.append(np.array(out.new_position)), vel.append(np.array(out.new_velocity)), acc.append(np.array(out.new_acceleration))
        out.pass_to_input(inp)
        if j == n - 1 and result == Result.Finished:
            return _at_rest(np.array(rows), np.array(vel), np.array(acc), q[-1], limits.period)
    return None


def straight(q0: np.ndarray, q1: np.ndarray, limits: MotionLimits) -> tuple[np.ndarray, ...] | None:
    """Rest to rest along the straight line q0 -> q1 (phase synchronization keeps it straight)."""
    dofs = len(q0)
    otg, traj = Ruckig(dofs), Trajectory(dofs)
    inp = _input(limits, q0)
    inp.target_position = q1.tolist()
    inp.target_velocity = [0.0] * dofs
    inp.target_acceleration = [0.0] * dofs
    inp.synchronization = Synchronization.Phase
    if otg.calculate(inp, traj) not in (Result.Working, Result.Finished):
        return None
    # A whole number of periods: the motion is slowed down uniformly, so every limit still holds.
    n = max(1, int(np.ceil(traj.duration / limits.period - 1e-9)))
    stretch = n * limits.period / traj.duration
    samples = [traj.at_time(min(k * limits.period / stretch, traj.duration)) for k in range(n + 1)]
    q = np.array([s[0] for s in samples])
    qd = np.array([s[1] for s in samples]) / stretch
    qdd = np.array([s[2] for s in samples]) / stretch**2
    return _at_rest(q, qd, qdd, q1, limits.period)


def _at_rest(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, end: np.ndarray, period: float) -> tuple[np.ndarray, ...] | None:
    """(t, q, qd, qdd), the last sample exactly at ``end`` and at rest; None if Ruckig stopped elsewhere."""
    if np.abs(q[-1] - end).max() > END_TOL:
        return None
    q[-1], qd[-1], qdd[-1] = end, 0.0, 0.0
    return np.arange(len(q)) * period, q, qd, qdd
