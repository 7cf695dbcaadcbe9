"""The compiled hot paths of state and motion validation and of time parameterization (C++).

One implementation of each definition, used by the planner, ``tetherplan check`` (which judges collisions with
Pinocchio's own placement and Coal's broad phase instead: ``tetherplan.audit.collisions``) and the tests
(``src/tetherplan/_kernels.cpp`` over its parts in ``kernels_src/``, built with nanobind when the package is installed;
``_kernels.pyi`` types it).  NumPy
readings of the same definitions live in ``tests/reference.py`` as the oracle the kernels are
tested against.  Why compiled: a held-tool edge has ~30 dense states, and in NumPy each of the
~200 array operations per edge costs more in dispatch and allocation than its arithmetic.

Angles are degrees at this module's surface, lengths metres, poses 4x4 row-major matrices.

``Chain(placements, axes, kinds, world_T_root, last_T_x)``
    One arm's serial chain as a URDF gives it (``RobotModel.chains`` reads it from Pinocchio): per
    joint its placement in the previous joint's frame (the first's in the root's), unit axis and
    kind (revolute 0, prismatic 1), any number of joints.  ``fk(q)``: world_T_x (N,4,4) =
    world_T_root · Π_j placement_j · motion_j(q_j) · last_T_x for configurations (N, dof);
    ``with_tip(last_T_x)`` the same chain ending at another frame of its last joint; ``dof``;
    ``revolute`` (dof,) booleans.  ``ik(targets, seeds, lower, upper, iterations=200,
    tolerance=1e-10, damping=1e-2, max_step=0.5, threads=1)``: numeric IK (the targets split over
    ``threads``, the GIL released; the same result for any number), damped least squares on the pose
    error (position, and the axis-angle of target·currentᵀ) from each seed (N,S,dof), every step
    clamped to the limits and to ``max_step`` rad per joint: (N,S,dof), NaN rows for the seeds that
    did not converge to ``tolerance`` (m and rad) within ``iterations`` or stalled (10 steps
    gaining less than 10 %).
``cable(world_T_tool, anchor)``
    Cable directions b (N,3) in the tool frame, b = R_tᵀ β / |R_tᵀ β| with β = anchor − p_c, and
    bending angles θ = ∠(z_t, β) (N,) (Eq. 1-2).
``hang(world_T_tool, anchor, exempt, sag, stiff)``
    The hanging cable at each tool pose: its pay-out from the connection point to the eyelet (N,) —
    the strain relief ``exempt``, the chord from its end to the anchor, 2·stiff·(1 − cos(ψ/2)) and
    2·stiff·(1 − cos(χ/2)) for the stiff cable's bends at the strain relief (ψ from z_t onto the chord)
    and at the eyelet (χ from straight down), and (sag·cosα)²·span³/6 for the sag — and χ (N,) in
    degrees (docs/method.md, "The balancer").
``max_step(b)``
    The largest angle between consecutive directions of a sequence.
``accumulate(b, region, start_theta, start_phi)``
    Signed accumulators (A_Θ, A_φ) after each direction (Eq. 3 as docs/method.md reads it);
    ``region`` = (Θ_H, φ_H, w_Θ, w_φ).  Step j counts when b_{j-1} or b_j is inside; outside, the
    accumulators keep their values (the sign memory).
``spin(world_T_tool, start=0.0)``
    The tool's net turn about its own axis z_t after each pose (N,) in degrees, from ``start``: per step the
    z component of the rotation vector of R_prevᵀ·R_now — the twist the tool puts into its cable.
``quat_xyzw(R)``
    Unit quaternions (N,4) of rotation matrices (N,3,3), by the formula dividing by the largest
    component (exact and stable for every rotation).
``ik_select(raw, seeds, lower, upper, periodic=None, same=1e-9)``
    Per pose, its IK solutions (N,B,dof; NaN rows missing) with each periodic joint (default: all)
    shifted by 2πk (k = −2..2) to the equivalent inside [lower, upper] nearest the seed (N,dof); a
    solution is kept when every joint has one and no earlier valid one lies within ``same`` rad of
    it.  Returns the kept solutions first, nearest the seed first (N,B,dof, NaN after them), and
    their counts (N,).
``bisection_order(n)``
    0..n-1, the last index first, then midpoints of ever finer halvings: a motion check stops at
    its first collision, and the midpoints (and RRT's new end state) find one sooner than a walk.
``pack(Q, poses, order, anchor, cable, has_tool)``
    The collision model's joint vectors (nq + 7 + 7·pieces, n) of states ``order`` of Q (·,nq)
    with tool poses (one per state, or one for all), for the ``CableLayout`` ``cable``: the tool as
    a free flyer, the cable on the stiff cable's line to the anchor — from the end of the strain relief
    (``exempt`` along z_t from the connection point) moved 2·stiff·sin(ψ/2) across the chord towards
    z_t —, sagging by sag·cosα·s·(span − s) below it, covered by ``pieces`` − 1 overlapping capsules of
    length ``piece``, and piece 0 from the strain relief's end over the turn onto it; and whether the balancer allows each pose:
    the hanging pay-out (``hang``) within [min_len, max_len], the exit angle's cosine at least
    ``cos_exit``, the connection point below the eyelet.
``PairBounds(joints, placements, axes, object_joint, object_placements, boxes, pairs)``
    A collision model's kinematic tree (per joint: revolute 0 or free flyer 1, parent, row of q;
    parent_T_joint; revolute axis), its objects (joint, placement, local AABB) and the pairs to
    check.  ``overlapping(columns)`` gives the (objects, objects) booleans of the pairs whose
    boxes (each object's local AABB placed, grown by 10 µm) overlap in at least one of the packed
    states — their world AABBs first, then the separating-axis test of the two oriented boxes.
    ``collide(columns, narrow, stop, first=0, count=None)``: per packed state, whether it collides — Coal's narrow
    phase (``narrow``) on the pairs whose boxes overlap in that state, the objects placed where the bounds place them;
    with ``stop`` the first collision ends the batch (later states reported free).  ``all_free(columns, narrow)``:
    whether none collides, the states taken in batches of 2, 8, 32, ... (in bisection order the first are a
    motion's end and midpoint, where most colliding motions collide).
``NarrowPhase(geometries, requests, pairs)``
    Coal's narrow phase on a pair list: each object's Coal geometry (``GeometryObject.geometry``) and each pair's
    ``coal.CollisionRequest``, read from Pinocchio's Python objects (the same C++ objects: no shape is rebuilt),
    asked as Pinocchio's ``computeCollision`` asks them (the request's ``distance_upper_bound`` its security margin
    + 1e-6 m), one collision functor per pair.
``CableLayout(exempt, piece, pieces, min_len, max_len, sag, stiff, cos_exit)``
    The cable as a packed state lays it out and the balancer's limits on it, by name: the strain relief's
    straight length, the collision pieces' length and count, the pay-out's range, sag: w / 2F, stiff:
    sqrt(EI / F), cos of the widest exit angle.  ``pack``, ``HeldTool`` and ``Transit`` take it.
``EdgeLimits(joint_step, max_turn_deg, bending_max_deg, accumulation_max_deg, twist_max_deg)``
    How finely a held-tool edge is checked (the largest joint step, the largest turn of the cable's
    direction between dense states) and the cable's limits along it: θ_t, Γ_t and the twist's, each
    infinite when its constraint is off.
``HeldTool(q_full, offset, chain, anchor, region, limits, cable, bounds=None, narrow=None)``
    The tool held by one arm — its joints ``offset``… of the robot's configuration ``q_full``, its
    ``chain`` ending at the tool —, with what stays fixed while its motions are checked (``limits``,
    an ``EdgeLimits``; ``cable``, a ``CableLayout``).
    ``motion(q1, q2, start, with_columns=True)``: a held-tool edge in one call — dense states
    (joint steps <= ``limits.joint_step``, refined until consecutive cable directions turn <= ``limits.max_turn_deg``),
    tool poses, θ, A_Θ, A_φ and the twist (``spin``) from ``start`` = (A_Θ, A_φ, twist), the cable verdict, and when it passes the states
    after q1 packed in bisection order and whether the balancer allows them (``pack``).
    With the query's ``bounds`` and ``narrow`` phase (both or neither, on one pair list), the whole verdicts:
    ``check(q1, q2, start)``, for OMPL's motion validator — (valid: the cable passes, the balancer allows
    every state and none collides ``bounds.all_free``; the accumulators at q2; the number of states after q1) —,
    the same edge as ``motion``, without building its arrays; ``state(q)``: whether one state is valid (its cable's
    length and θ, then its collisions).
``Transit(q_full, offset, dof, world_T_tool, anchor, joint_step, cable, has_tool, bounds=None, narrow=None)``
    An arm (joints ``offset``… ``offset + dof``) moving without the tool, which stays at ``world_T_tool``: ``motion(q1, q2)`` gives the
    edge's states at joint steps <= ``joint_step``, the states after q1 packed in bisection order,
    and whether the cable length is in range; ``check(q1, q2)`` (with ``bounds`` and ``narrow``) the edge's
    verdict and its number of states.
``topp(grid, d1, d2, v, a)``
    TOPP-RA under joint velocity and acceleration limits (``tetherplan.trajectory.topp``).
``time_piece(corners, deviations, v, a, period, grid, margin)``
    One rest-to-rest piece of a trajectory: the corners rounded (``tetherplan.trajectory.geometry``),
    TOPP-RA on the grid that ``grid`` = (step, min, max, per-arc intervals) describes, samples every
    ``period`` stretched until their finite differences keep the limits
    (``tetherplan.trajectory.parameterize``): (t, q, qd, qdd), or None.
"""

from importlib import metadata

import coal  # noqa: F401  (loads libcoal and Boost.Python, which the extension links and reads Coal's objects through)

REBUILD = (
    "rebuild tetherplan against the Coal installed: pip install --force-reinstall --no-deps --no-build-isolation "
    "<tetherplan's source> (with scikit-build-core, nanobind and cmeel-eigen installed)"
)
try:
    from ._kernels import _COAL_VERSION as BUILT_AGAINST_COAL  # the Coal whose classes the extension uses in place
    from ._kernels import (
        CableLayout,
        Chain,
        EdgeLimits,
        HeldTool,
        NarrowPhase,
        PairBounds,
        Transit,
        accumulate,
        bisection_order,
        cable,
        hang,
        ik_select,
        max_step,
        pack,
        quat_xyzw,
        spin,
        time_piece,
        topp,
    )
    from ._kernels import __file__ as EXTENSION_FILE  # the compiled module itself (the code digest hashes it)
except ImportError as error:  # a Coal or Boost library other than the one it was linked against
    raise ImportError(f"tetherplan's compiled kernels do not load ({error}): {REBUILD}") from error


def _check_coal() -> None:
    """The extension uses Coal's classes in place: it must run on the Coal release it was compiled against (a
    repackaging's fourth number aside)."""
    try:
        installed = metadata.version("libcoal")
    except metadata.PackageNotFoundError:  # Coal from elsewhere than its wheel: nothing to compare with
        return
    if installed.split(".")[:3] != BUILT_AGAINST_COAL.split(".")[:3]:
        raise ImportError(
            f"tetherplan's compiled kernels were built against Coal {BUILT_AGAINST_COAL} and libcoal {installed} is installed: {REBUILD}"
        )


_check_coal()

__all__ = [
    "BUILT_AGAINST_COAL",
    "EXTENSION_FILE",
    "CableLayout",
    "Chain",
    "EdgeLimits",
    "HeldTool",
    "NarrowPhase",
    "PairBounds",
    "Transit",
    "accumulate",
    "bisection_order",
    "cable",
    "hang",
    "ik_select",
    "max_step",
    "pack",
    "quat_xyzw",
    "spin",
    "time_piece",
    "topp",
]
