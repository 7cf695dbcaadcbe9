"""Time parameterization: every motion of a plan as controller-period samples within the joint limits.

Each moving segment is run from rest to rest (grasps and releases are stops).  Its polyline's
corners are rounded (``tetherplan.trajectory.geometry``), TOPP-RA (``tetherplan.trajectory.topp``) finds the
time-optimal speed along the result under the velocity and acceleration limits, and the
trajectory is sampled every controller period — one compiled call per piece,
``kernels.time_piece`` (the NumPy reading is ``tests/reference.py``'s); the segment's duration is stretched to a
whole number of periods and, where the finite-difference velocities or accelerations of the
samples still exceed a limit (TOPP-RA bounds them at its grid points only), slowed down
uniformly until none does.  The samples are then re-verified
(``tetherplan.trajectory.reverify``); a failure tries a closer fit — of the one corner whose arc
a colliding sample is on, or of every corner — down to the polyline itself with a stop at every
corner.  Nothing unverified is returned.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .. import kernels
from ..cable.constraints import CableConstraints
from ..cell.config import MotionLimits
from ..cell.workcell import WorkCell
from ..errors import MotionFailure
from ..model.plan import Segment
from ..model.trajectory import Trajectory
from ..motion.evaluators import NO_ACCUMULATION, Accumulators
from . import jerk
from .geometry import BlendedPath, on_polyline, pieces, vertices
from .reverify import cable_along, check_samples

# Corner deviations tried in turn (rad, in the arm's joint space); 0 is the polyline, stopping at corners.
# A sample that breaks a rule (collision, θ, Γ, a joint or cable step) moves only the corner nearest
# to it down the ladder (up to CORNER_ATTEMPTS times); no profile, or any failure after that, moves
# every corner down one rung.
DEVIATIONS = (1.0, 0.5, 0.2, 0.05, 0.01, 0.0)
CORNER_ATTEMPTS = 8
# Approach and depart are straight lines of the gripper: their corners are IK steps, kept close.
CARTESIAN_DEVIATIONS = (0.005, 0.0)
CARTESIAN_KINDS = ("approach", "depart")
# TOPP-RA's grid: even steps of GRID_STEP rad of path (MIN_GRID to MAX_GRID intervals), every
# line/arc junction, and ARC_GRID intervals inside every arc (a short arc between two grid points
# would pass unseen, and its curvature with it).
GRID_STEP = 0.05
MIN_GRID, MAX_GRID = 20, 200
ARC_GRID = 3
GRID = np.array([GRID_STEP, MIN_GRID, MAX_GRID, ARC_GRID], dtype=float)
Timed = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # t, q, qd, qdd of one arm
LIMIT_MARGIN = 1e-3
JERK_TOL = 1e-3  # Ruckig's samples are exact; rounding them to 1e-9 rad adds a little finite-difference jerk  # slow-down beyond the exact ratio, so the rounded samples stay inside
DIGITS = 9  # samples are rounded when made, so what is verified is what the file holds


def rounded(x: np.ndarray) -> np.ndarray:
    return np.round(np.asarray(x, dtype=float), DIGITS)


@dataclass(frozen=True)
class Clock:
    """Where the timed plan stands between segments: its time, the tool's grasp, Γ and the twist so far."""

    t: float = 0.0
    grip: tuple | None = None  # (holder, grasp) whose accumulation the next samples continue
    acc: Accumulators = NO_ACCUMULATION


def _finite_difference_ratio(q: np.ndarray, period: float, limits: MotionLimits, with_jerk: bool = False) -> float:
    """The time stretch that brings the samples' finite-difference rates within the limits."""
    ratio = 1.0 if len(q) < 2 else float((np.abs(np.diff(q, axis=0)).max(axis=0) / period / limits.velocity).max())
    if len(q) > 2:
        a = np.abs(np.diff(q, 2, axis=0)).max(axis=0) / period**2
        ratio = max(ratio, float(np.sqrt((a / limits.acceleration).max())))
    if with_jerk and len(q) > 3:
        j = np.abs(np.diff(q, 3, axis=0)).max(axis=0) / period**3
        ratio = max(ratio, float(np.cbrt((j / limits.jerk).max())))
    return ratio


def _jerk_limited(path: BlendedPath, timed: Timed | None, limits: MotionLimits) -> Timed | None:
    """The Ruckig pass: the straight line itself, or the TOPP-RA samples tracked; None if it fails."""
    if path.straight:
        timed = jerk.straight(path(0.0), path(path.length), limits)
    elif timed is not None:
        timed = jerk.track(*timed[1:], limits)
    if timed is None:
        return None
    t, q, qd, qdd = timed
    q = rounded(q)
    if _finite_difference_ratio(q, limits.period, limits, with_jerk=True) > 1.0 + JERK_TOL:
        return None
    return t, q, rounded(qd), rounded(qdd)


def time_piece(path: BlendedPath, limits: MotionLimits) -> Timed | None:
    """One rest-to-rest piece: times from 0, positions, velocities, accelerations (None: it failed)."""
    if limits.jerk is None:
        return _topp_ra(path, limits)
    if path.length <= 1e-12:
        return None
    return _jerk_limited(path, None if path.straight else _topp_ra(path, limits), limits)


def _topp_ra(path: BlendedPath, limits: MotionLimits) -> Timed | None:
    """TOPP-RA along the piece, sampled every controller period (compiled: ``kernels.time_piece``)."""
    v, a = np.asarray(limits.velocity, dtype=float), np.asarray(limits.acceleration, dtype=float)
    return kernels.time_piece(path.corners, path.deviations, v, a, float(limits.period), GRID, LIMIT_MARGIN)


def time_polyline(
    points: np.ndarray, limits: MotionLimits, deviation: float | np.ndarray, corners: np.ndarray | None = None
) -> Timed | None:
    """The polyline ``points`` (M, 6) with corners rounded by ``deviation`` (one for all, or one per
    interior corner of its :func:`~tetherplan.trajectory.geometry.vertices`, ``corners`` if given),
    timed from rest to rest."""
    parts = [time_piece(p, limits) for p in pieces(points, deviation, corners)]
    if any(p is None for p in parts):
        return None
    if not parts:  # nothing moves
        return np.zeros(1), points[:1].copy(), np.zeros((1, points.shape[1])), np.zeros((1, points.shape[1]))
    t, q, qd, qdd = [parts[0][0]], [parts[0][1]], [parts[0][2]], [parts[0][3]]
    for part in parts[1:]:  # each piece starts, at rest, where the one before it stopped
        t.append(t[-1][-1] + part[0][1:])
        q.append(part[1][1:]), qd.append(part[2][1:]), qdd.append(part[3][1:])
    return np.concatenate(t), np.vstack(q), np.vstack(qd), np.vstack(qdd)


def _nearest_corner(corners: np.ndarray, q: np.ndarray) -> int:
    """The interior corner (index among them) nearest to q: the arc a stray sample is on."""
    return int(np.argmin(np.linalg.norm(corners[1:-1] - q, axis=1)))


def _segment_key(seg: Segment, start: Accumulators) -> bytes:
    """Everything a segment's trajectory depends on (the clock aside)."""
    grasp = b"" if seg.tcp_T_tool is None else np.asarray(seg.tcp_T_tool).tobytes()
    openings = repr(sorted(seg.openings.items())).encode()
    head = repr((seg.kind, seg.arm, seg.holding, start)).encode()
    return b"|".join((head, grasp, openings, seg.q.tobytes(), seg.tool_pose[0].tobytes()))


class SegmentTimer:
    """Times and re-verifies segments in plan order, carrying the plan's clock and Γ."""

    def __init__(self, cell: WorkCell, constraints: CableConstraints, limits: MotionLimits | None = None):
        self.cell, self.constraints = cell, constraints
        self.limits = limits or cell.config.motion
        self.stats = {"parameterize_s": 0.0, "reverify_s": 0.0}  # all the work, failed attempts included
        self._done: dict[bytes, Trajectory] = {}  # a leg that failed later is planned again: its segments come back

    def time_segments(
        self,
        segments: list[Segment],
        clock: Clock,
        elements: list[tuple] | None = None,
        replan: Callable[[Segment], Segment | None] | None = None,
    ) -> tuple[list[Segment], list[Trajectory], Clock]:
        """The segments (some perhaps planned again), their trajectories from ``clock`` (left
        unchanged) and the clock after them.

        A segment without a valid trajectory is handed to ``replan`` (if given), which may
        return the same motion planned again (e.g. at a finer validity resolution); otherwise
        :class:`~tetherplan.errors.MotionFailure` (reason ``trajectory``) is raised, its
        element ``elements[k]`` of the segment that failed (its regrasp-graph element).
        """
        out, segments = [], list(segments)
        for k, seg in enumerate(segments):
            key = None if seg.holding is None else (seg.holding, np.round(seg.tcp_T_tool, 9).tobytes())
            start = clock.acc if key == clock.grip else (0.0, 0.0, clock.acc[2])  # the twist stays in the cable
            try:
                traj = self._cached(seg, clock.t, start)
            except MotionFailure as failure:
                again = replan(seg) if replan is not None else None
                try:
                    if again is None:
                        raise failure
                    traj, segments[k] = self._cached(again, clock.t, start), again
                except MotionFailure as final:
                    element = elements[k] if elements is not None else ()
                    raise MotionFailure(final.reason, final.detail, element=element, kind=seg.kind) from None
            clock = Clock(float(traj.t[-1]), key, traj.end_accumulators)
            out.append(traj)
        return segments, out, clock

    def _cached(self, seg: Segment, t_start: float, start: Accumulators) -> Trajectory:
        """``time_segment``, reusing the samples of an identical segment timed before (shifted in time)."""
        key = _segment_key(seg, start)
        if key not in self._done:
            traj = self.time_segment(seg, 0.0, start)
            self._done[key] = traj
        done = self._done[key]
        return dataclasses.replace(done, t=rounded(done.t + t_start), stats=dict(done.stats))

    def time_segment(self, seg: Segment, t_start: float, start: Accumulators) -> Trajectory:
        """One segment's trajectory from time ``t_start``, Γ and the twist carried in from ``start``."""
        limits = self.limits
        if seg.kind in ("grasp", "release"):
            hold = limits.close_s if seg.kind == "grasp" else limits.open_s
            n = int(np.ceil(hold / limits.period - 1e-9))
            return self._still(seg, t_start + np.arange(n + 1) * limits.period, start)
        points = seg.q[:, self.cell.robot.arms[seg.arm].q_slice]
        ladder = np.array(CARTESIAN_DEVIATIONS if seg.kind in CARTESIAN_KINDS else DEVIATIONS)
        corners = vertices(points)
        levels = np.zeros(max(len(corners) - 2, 0), dtype=int)  # each interior corner's rung of the ladder
        last = len(ladder) - 1
        problem = "TOPP-RA found no parameterization"
        for attempt in range(1, CORNER_ATTEMPTS + len(ladder) + 1):
            deviation = ladder[levels]
            widest = float(ladder[levels.min()]) if len(levels) else float(ladder[0])
            t0 = time.perf_counter()
            timed = time_polyline(points, limits, deviation, corners)
            t1 = time.perf_counter()
            self.stats["parameterize_s"] += t1 - t0
            if timed is not None:
                t, q6, qd6, qdd6 = timed
                Q, Qd, Qdd = (np.tile(seg.q[0], (len(t), 1)) for _ in range(3))
                Qd[:], Qdd[:] = 0.0, 0.0
                sl = self.cell.robot.arms[seg.arm].q_slice
                Q[:, sl], Qd[:, sl], Qdd[:, sl] = q6, qd6, qdd6
                check = check_samples(self.cell, self.constraints, seg, Q, seg.tool_pose[0], start)
                self.stats["reverify_s"] += time.perf_counter() - t1
                if check.valid:
                    stats = {
                        "method": self.method(widest),
                        "deviation_rad": widest,
                        "corner_deviations_rad": deviation.tolist(),
                        "attempts": attempt,
                    }
                    return Trajectory(rounded(t_start + t), Q, Qd, Qdd, check.theta_deg, check.a_theta, check.a_phi, check.twist_deg, stats)
                problem = check.problem
                if check.colliding is not None and on_polyline(q6[check.colliding], points):
                    break  # the polyline itself collides there: no closer fit can pass
                if check.at is not None and len(levels) and attempt <= CORNER_ATTEMPTS:
                    corner = _nearest_corner(corners, q6[check.at])
                    if levels[corner] < last:
                        levels[corner] += 1  # the samples go wrong at one rounded corner: round that one closer
                        continue
            if len(levels) == 0 or (levels == last).all():
                break
            levels = np.minimum(levels + 1, last)  # no profile, or many corners tried: all closer
        raise MotionFailure("trajectory", f"{seg.kind} of the {seg.arm} arm: no timed trajectory passes re-verification ({problem})")

    def method(self, deviation: float) -> str:
        """What made a moving segment's samples: TOPP-RA, tracked by Ruckig with a jerk limit
        (the polyline with stops, Ruckig alone)."""
        if self.limits.jerk is None:
            return "topp-ra"
        return "ruckig" if deviation == 0 else "topp-ra+ruckig"

    def _still(self, seg: Segment, t: np.ndarray, start: Accumulators) -> Trajectory:
        n = len(t)
        Q = np.tile(seg.q[0], (n, 1))
        zeros = np.zeros_like(Q)
        theta = cable_along(self.cell, seg, Q[:1], seg.tool_pose[0], start)[2]
        a_theta, a_phi, twist = (np.full(n, float(a)) for a in start)
        return Trajectory(rounded(t), Q, zeros, zeros.copy(), np.full(n, float(theta[0])), a_theta, a_phi, twist, {"method": "gripper"})
