"""The geometric path a trajectory follows: the validated polyline with its corners rounded.

A planner's path is a polyline in joint space; following it exactly means stopping at every
corner.  As in Kunz and Stilman's time-optimal trajectory generation (RSS 2012), each corner
is replaced by a circular arc tangent to both edges that stays within ``deviation`` (rad,
Euclidean in the arm's joint space) of the corner and uses at most half of either edge.  A
corner that reverses the direction, or a corner whose ``deviation`` is 0, is a stop: the
path is split there and each piece is run from rest to rest.  Each piece gives its position and first two derivatives in the arc length (the interface
of toppra's geometric paths, which ``tetherplan.trajectory.topp`` uses).
"""

from __future__ import annotations

import math

import numpy as np

COLLINEAR_RAD = 1e-6  # a turn below this is no corner (it moves the path < 1e-6 of an edge)
REVERSAL_RAD = np.pi - 1e-3  # a turn above this cannot be rounded within any deviation
MIN_EDGE = 1e-12


def vertices(points: np.ndarray) -> np.ndarray:
    """The polyline's corners: the points where its direction changes (ends included)."""
    points = np.asarray(points, dtype=float)
    steps = np.diff(points, axis=0)
    keep = np.linalg.norm(steps, axis=1) > MIN_EDGE
    points = np.vstack([points[:1], points[1:][keep]])
    if len(points) < 3:
        return points
    d = np.diff(points, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    turn = np.arccos(np.clip(np.sum(d[1:] * d[:-1], axis=1), -1.0, 1.0))
    return np.vstack([points[:1], points[1:-1][turn > COLLINEAR_RAD], points[-1:]])


# The C library's trigonometry, as the compiled timing kernel uses it: NumPy's vectorized sin and
# cos (SVML on AVX-512 machines) differ by ulps, which a tight corner arc amplifies to ~1e-7 rad.
_cos = np.vectorize(math.cos, otypes=[float])
_sin = np.vectorize(math.sin, otypes=[float])


def _norm(x: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis, summed in order (as the compiled path sums it; a BLAS
    dot product may fuse and reorder, which moves a sample that falls on a switch of the speed
    profile to the other side of it)."""
    return np.sqrt(np.sum(x * x, axis=-1))


class BlendedPath:
    """Lines and corner arcs through ``corners`` (no stop inside), parameterized by arc length.

    ``deviation``: one for every corner, or one per interior corner (``len(corners) - 2``).
    """

    def __init__(self, corners: np.ndarray, deviation: float | np.ndarray):
        self.corners = np.ascontiguousarray(corners, dtype=float)
        self.deviations = np.ascontiguousarray(np.broadcast_to(np.asarray(deviation, dtype=float), (max(len(self.corners) - 2, 0),)))
        self._dof = self.corners.shape[1]
        self._built = False  # the timing kernel builds its own; the arrays are for evaluating here

    def _build(self) -> None:
        if self._built:
            return
        corners, deviations = self.corners, self.deviations
        edges = np.diff(corners, axis=0)
        lengths = _norm(edges)
        units = edges / lengths[:, None]
        # Per piece: start arc length, kind (0 line, 1 arc), origin, first and second axis, radius.
        self._s0, kinds, origins, axes_x, axes_y, radii = [], [], [], [], [], []
        s, start = 0.0, corners[0]
        for i in range(1, len(corners) - 1):
            u_in, u_out = units[i - 1], units[i]
            turn = math.acos(min(max(float(np.sum(u_in * u_out)), -1.0), 1.0))
            half = turn / 2
            reach = min(lengths[i - 1] / 2, lengths[i] / 2, deviations[i - 1] * math.sin(half) / (1 - math.cos(half)))
            radius = reach / math.tan(half)
            arc_start = corners[i] - reach * u_in
            line = float(_norm(arc_start - start))
            self._s0.append(s)
            kinds.append(0), origins.append(start), axes_x.append(u_in), axes_y.append(u_in), radii.append(1.0)
            s += line
            bisector = (u_out - u_in) / _norm(u_out - u_in)
            centre = corners[i] + bisector * radius / math.cos(half)
            self._s0.append(s)
            kinds.append(1), origins.append(centre), axes_x.append((arc_start - centre) / radius), axes_y.append(u_in)
            radii.append(radius)
            s += radius * turn
            start = corners[i] + reach * u_out
        last = float(_norm(corners[-1] - start))
        self._s0.append(s)
        u_last = units[-1] if len(units) else np.zeros(self._dof)
        kinds.append(0), origins.append(start), axes_x.append(u_last), axes_y.append(u_last), radii.append(1.0)
        self._length = s + last
        self._s0 = np.asarray(self._s0)
        self._kind = np.asarray(kinds)
        self._origin, self._x, self._y = np.asarray(origins), np.asarray(axes_x), np.asarray(axes_y)
        self._radius = np.asarray(radii)
        self._end = corners[-1]
        self._built = True

    @property
    def dof(self) -> int:
        return self._dof

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([0.0, self.length])

    @property
    def length(self) -> float:
        self._build()
        return self._length

    @property
    def breakpoints(self) -> np.ndarray:
        """Arc lengths where a line meets an arc (the path's curvature jumps there)."""
        self._build()
        return np.append(self._s0, self._length)

    @property
    def straight(self) -> bool:
        """Whether the path is one straight line (no corner inside: every interior corner is an arc)."""
        return len(self.corners) <= 2

    def arc_spans(self) -> list[tuple[float, float]]:
        """(start, end) arc lengths of the corner arcs, where the speed limit changes fastest."""
        self._build()
        ends = np.append(self._s0[1:], self._length)
        return [(float(a), float(b)) for a, b, k in zip(self._s0, ends, self._kind) if k == 1 and b > a]

    def __call__(self, path_positions: float | np.ndarray, order: int = 0) -> np.ndarray:
        self._build()
        s = np.atleast_1d(np.asarray(path_positions, dtype=float))
        k = np.clip(np.searchsorted(self._s0, s, side="right") - 1, 0, len(self._s0) - 1)
        ds = (s - self._s0[k])[:, None]
        r = self._radius[k][:, None]
        arc = (self._kind[k] == 1)[:, None]
        angle = ds / r
        x, y, o = self._x[k], self._y[k], self._origin[k]
        cos, sin = _cos(angle), _sin(angle)
        if order == 0:
            out = np.where(arc, o + r * (x * cos + y * sin), o + x * ds)
            out[s >= self._length] = self._end
        elif order == 1:
            out = np.where(arc, -x * sin + y * cos, x)
        elif order == 2:
            out = np.where(arc, -(x * cos + y * sin) / r, 0.0)
        else:
            raise ValueError(f"order {order}: only positions and the first two derivatives")
        return out[0] if np.ndim(path_positions) == 0 else out


def pieces(points: np.ndarray, deviation: float | np.ndarray, corners: np.ndarray | None = None) -> list[BlendedPath]:
    """The polyline as paths to run from rest to rest: split at the corners that must be stops
    (a reversal, or a corner whose deviation is 0).  ``deviation``: one for all corners, or one
    per interior corner of :func:`vertices`; ``corners``: ``vertices(points)``, if the caller has it."""
    corners = vertices(points) if corners is None else corners
    if len(corners) < 2:
        return []
    d = np.diff(corners, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    turn = np.arccos(np.clip(np.sum(d[1:] * d[:-1], axis=1), -1.0, 1.0))
    deviations = np.broadcast_to(np.asarray(deviation, dtype=float), turn.shape)
    stops = [0, *(i + 1 for i, a in enumerate(turn) if deviations[i] <= 0 or a >= REVERSAL_RAD), len(corners) - 1]
    return [BlendedPath(corners[a : b + 1], deviations[a : b - 1]) for a, b in zip(stops[:-1], stops[1:])]


def on_polyline(point: np.ndarray, points: np.ndarray, tol: float = 1e-6) -> bool:
    """Whether ``point`` lies on the polyline through ``points`` (within ``tol``, Euclidean)."""
    a, b = points[:-1], points[1:]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", point - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), MIN_EDGE), 0.0, 1.0)
    return bool(np.min(np.linalg.norm(a + t[:, None] * ab - point, axis=1)) <= tol) if len(ab) else False
