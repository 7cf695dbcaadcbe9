"""How many turns a cable makes about a link: the Gauss linking integral of the cable with the link's segment.

For two curves C and S the Gauss integral

    Lk(C, S) = (1 / 4π) ∮_C ∮_S (r_C − r_S) · (dr_C × dr_S) / |r_C − r_S|³

counts how often C winds about S: for closed curves it is their (integer) linking number, for open
ones a real number that tends to it as the curves' ends move apart.  Here C is the simulated cable
from the connection point to the balancer's eyelet, and S the link's own segment — the line from
its joint to the next joint (the gripper's: the flange to the TCP) — so only cable that passes
within the link's axial extent counts: a cable helix of N turns about the link reads ≈ N, a
straight cable crossing the link's segment less than ½ (½ only in the limit of an infinitely
long link touching the cable), and one crossing the axis's extension beyond the link's end ≈ 0.

Both curves are polylines; each pair of straight pieces contributes Ω/4π, with Ω the signed solid
angle of the quadrilateral they span (Klenin & Langowski, Biopolymers 54, 2000, Eq. 15).
"""

from __future__ import annotations

import numpy as np

WRAP_TURNS = 0.5  # a cable at least half a turn about a link counts as a wrap
_TINY = 1e-12


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, _TINY), n[..., 0] > _TINY


def linking_turns(curve: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Lk of the polyline ``curve`` (N,3) with each segment ``segments`` (S,2,3): (S,) turns."""
    curve, segments = np.asarray(curve, float), np.asarray(segments, float)
    if len(curve) < 2 or len(segments) == 0:
        return np.zeros(len(segments))
    p1, p2 = curve[:-1][None, :, :], curve[1:][None, :, :]  # (1, N-1, 3)
    p3, p4 = segments[:, None, 0, :], segments[:, None, 1, :]  # (S, 1, 3)
    r13, r14, r23, r24 = p3 - p1, p4 - p1, p3 - p2, p4 - p2
    n1, ok1 = _unit(np.cross(r13, r14))
    n2, ok2 = _unit(np.cross(r14, r24))
    n3, ok3 = _unit(np.cross(r24, r23))
    n4, ok4 = _unit(np.cross(r23, r13))

    def asin(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.arcsin(np.clip(np.sum(a * b, axis=-1), -1.0, 1.0))

    omega = asin(n1, n2) + asin(n2, n3) + asin(n3, n4) + asin(n4, n1)
    sign = np.sign(np.sum(np.cross(p4 - p3, p2 - p1) * r13, axis=-1))
    omega = np.where(ok1 & ok2 & ok3 & ok4, omega * sign, 0.0)  # coplanar pieces span no solid angle
    return omega.sum(axis=1) / (4 * np.pi)
