"""Time-optimal path parameterization under joint velocity and acceleration limits (TOPP-RA).

Pham and Pham, "A New Approach to Time-Optimal Path Parameterization Based on Reachability
Analysis", IEEE T-RO 2018, for the two constraints a joint-space trajectory needs: on a grid
s_0 < … < s_N of the path q(s), with x = ṡ² and u = s̈ constant on each interval
(x_{i+1} = x_i + 2Δ_i u_i), the constraints are collocated at the grid points:

    |q'_j(s_i)| √x_i ≤ v_j            (velocity)
    |q'_j(s_i) u_i + q''_j(s_i) x_i| ≤ a_j   (acceleration)

The acceleration limits also hold at s_{i+1} for the interval's u_i (toppra's "interpolation"
discretization: |q'_j(s_{i+1}) u_i + q''_j(s_{i+1}) (x_i + 2Δ_i u_i)| <= a_j), so a
piecewise-constant u keeps them at both ends of every interval.  A backward pass computes the
controllable sets K_i = [lo_i, hi_i] (the x_i from which the end at rest is reachable); a
forward pass from rest takes the largest u_i that keeps x_{i+1} in K_{i+1}.  Each stage is a
two-variable linear programme; with box constraints every bound on u is linear in x, so its
feasible x form an interval found in closed form from the pairs of bounds (what toppra's seidel
solver computes in general).  Compiled (``tetherplan.kernels.topp``): a segment's grid of up
to 200 points costs tens of microseconds.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .. import kernels


def parameterize(
    path: Callable[[np.ndarray, int], np.ndarray], grid: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray
) -> np.ndarray | None:
    """ṡ at every grid point of the time-optimal profile from rest to rest, or None when none exists.

    ``path(s, order)`` gives q, q' or q'' at the path positions ``s`` (arc length).
    """
    grid = np.ascontiguousarray(grid, dtype=float)
    d1 = np.ascontiguousarray(path(grid, 1), dtype=float)
    d2 = np.ascontiguousarray(path(grid, 2), dtype=float)
    return kernels.topp(grid, d1, d2, np.asarray(velocity, dtype=float), np.asarray(acceleration, dtype=float))
