"""The machinery of a batched check: one pair list's geometry and Coal's narrow phase on it, the fingers placed for
a set of openings (and the pair bounds they imply), runs of close states bounded together, and the relief of a
resting cable's clearance (per-pair security margins)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .. import kernels

CHUNK = 32  # states bounded together when a batch's per-state verdicts are wanted ...
CHUNK_JUMP = 0.05  # rad: ... unless a joint moves more than this between two of them (unrelated states)


@dataclass(frozen=True, eq=False)
class CableMargins:
    """A resting cable's bodies within its clearance, the arms at home: ``relief`` (geometry pairs and the margin
    below which each is in collision: where it is now, less RELIEF_TOL_M), ``near`` (body -> the cable's true
    distance, 0 < d < clearance) and ``contact`` (body -> its depth into the cable, <= 0)."""

    relief: tuple
    near: dict
    contact: dict


def with_relief(gdata: pin.GeometryData, geom: pin.GeometryModel, relief: tuple) -> pin.GeometryData:
    """Each relieved pair collides only below its margin (Coal's security margin, negative: the clearance less what
    the state the world gives already lacks of it)."""
    index = {(p.first, p.second): k for k, p in enumerate(geom.collisionPairs)}
    for a, b, margin in relief:
        if (a, b) in index:  # a pair of two bodies the query holds still is not checked at all
            gdata.collisionRequests[index[(a, b)]].security_margin = margin
    return gdata


@dataclass(frozen=True, eq=False)
class Slide:
    """A finger geometry: it moves along ``axis`` of ``frame`` (its joint's frame in the parent joint) by
    ``per_opening`` metres per metre of opening, from ``open`` (its placement at the open stroke)."""

    gid: int
    frame: pin.SE3
    axis: np.ndarray
    per_opening: float
    open: pin.SE3


def chunks(Q: np.ndarray) -> list[tuple[int, int]]:
    """Runs of at most CHUNK consecutive states, broken where a joint jumps by more than
    CHUNK_JUMP: a run's bound is the union of its states' boxes, tight only if they are close."""
    n = len(Q)
    jumps = np.flatnonzero(np.abs(np.diff(Q, axis=0)).max(axis=1, initial=0.0) > CHUNK_JUMP) + 1 if n > 1 else np.zeros(0, int)
    bounds = [0, *jumps.tolist(), n]
    return [(k, min(k + CHUNK, b)) for a, b in zip(bounds[:-1], bounds[1:]) for k in range(a, b, CHUNK)]


@dataclass(frozen=True, eq=False)
class Fingers:
    """The finger placements of one set of gripper openings, and the pair bounds they imply."""

    key: tuple
    placements: dict
    bounds: kernels.PairBounds


@dataclass(frozen=True, eq=False)
class Pool:
    """One pair list's geometry (its pairs listed) and Coal's narrow phase on it (``kernels.NarrowPhase``: the
    geometry's own shapes, and each pair's request as :meth:`of`'s ``data`` holds it — GJK's settings, the relieved
    margins —, asked from the compiled bounds)."""

    geom: pin.GeometryModel
    pairs: np.ndarray  # (P,2) geometry indices, first < second
    narrow: kernels.NarrowPhase

    @classmethod
    def of(cls, geom: pin.GeometryModel, data: pin.GeometryData) -> Pool:
        paired = {k for p in geom.collisionPairs for k in (p.first, p.second)}
        disabled = [geom.geometryObjects[k].name for k in sorted(paired) if geom.geometryObjects[k].disableCollision]
        if disabled:  # Pinocchio would skip their pairs; the compiled bounds know nothing of the flag
            raise ValueError(f"collision model: objects {disabled} have disableCollision set; leave them out of the pairs instead")
        pairs = np.array([(p.first, p.second) for p in geom.collisionPairs], np.int64).reshape(-1, 2)
        return cls(geom, pairs, kernels.NarrowPhase([o.geometry for o in geom.geometryObjects], list(data.collisionRequests), pairs))
