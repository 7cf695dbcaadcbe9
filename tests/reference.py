"""NumPy readings of the definitions that ``tetherplan.kernels`` compiles: the test oracle.

These are the implementations the planner used before the kernels (vectorised NumPy), kept
verbatim so the compiled path is checked against an independent reading of each definition.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from tetherplan.cable.angles import MAX_STEP_DEG, AccumulationRegion, azimuth_deg, bending_angle, gamma, polar_deg, wrap_deg
from tetherplan.cell.coal_model import without_warm_start
from tetherplan.defaults import GRAVITY_MS2

# Standard UR3 Denavit-Hartenberg parameters (frame ``base`` to ``tool0``): the oracle's own
# kinematics, independent of the URDF chains the planner reads.
UR3_D = np.array([0.1519, 0.0, 0.0, 0.11235, 0.08535, 0.0819])
UR3_A = np.array([0.0, -0.24365, -0.21325, 0.0, 0.0, 0.0])
UR3_ALPHA = np.array([np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0])


def ur3_fk_batch(q: np.ndarray) -> np.ndarray:
    """base_T_tool0 (N,4,4) of the UR3 for joint vectors (N,6), by the DH product."""
    q = np.atleast_2d(q)
    ct, st = np.cos(q), np.sin(q)
    A = np.zeros(q.shape + (4, 4))
    ca, sa = np.cos(UR3_ALPHA), np.sin(UR3_ALPHA)
    A[..., 0, 0], A[..., 0, 1], A[..., 0, 2], A[..., 0, 3] = ct, -st * ca, st * sa, UR3_A * ct
    A[..., 1, 0], A[..., 1, 1], A[..., 1, 2], A[..., 1, 3] = st, ct * ca, -ct * sa, UR3_A * st
    A[..., 2, 1], A[..., 2, 2], A[..., 2, 3] = sa, ca, UR3_D
    A[..., 3, 3] = 1.0
    T = A[:, 0]
    for i in range(1, 6):
        T = T @ A[:, i]
    return T


def quat_xyzw(R: np.ndarray) -> np.ndarray:
    R = np.asarray(R, dtype=float)
    m00, m11, m22 = R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]
    a21, a12, a02, a20, a10, a01 = R[:, 2, 1], R[:, 1, 2], R[:, 0, 2], R[:, 2, 0], R[:, 1, 0], R[:, 0, 1]
    t = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22])
    cand = np.array(
        [
            [a21 - a12, a02 - a20, a10 - a01, t[0]],
            [t[1], a01 + a10, a02 + a20, a21 - a12],
            [a01 + a10, t[2], a12 + a21, a02 - a20],
            [a02 + a20, a12 + a21, t[3], a10 - a01],
        ]
    )
    k = np.argmax(t, axis=0)
    n = np.arange(len(R))
    return cand[k, :, n] * (0.5 / np.sqrt(t[k, n]))[:, None]


def cable(world_T_tool: np.ndarray, anchor: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    beta = anchor - world_T_tool[:, :3, 3]
    R = world_T_tool[:, :3, :3]
    b = np.einsum("nji,nj->ni", R, beta)
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    return b, bending_angle(R[:, :, 2], beta)


def max_step_deg(b: np.ndarray) -> float:
    b = np.atleast_2d(b)
    return 0.0 if len(b) < 2 else float(np.max(bending_angle(b[1:], b[:-1])))


def accumulate(b: np.ndarray, region: AccumulationRegion, start=(0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    b = np.atleast_2d(np.asarray(b, dtype=float))
    pole = np.hypot(b[:, 0], b[:, 1]) <= 1e-6 * np.linalg.norm(b, axis=1)  # along the axis: no azimuth
    inside = (pole | (np.abs(wrap_deg(azimuth_deg(b) - region.theta_h_deg)) <= region.w_theta_deg)) & (
        polar_deg(b) >= region.phi_h_deg - region.w_phi_deg
    )
    counts = inside[1:] | inside[:-1]
    d_theta = np.where(counts & ~pole[1:] & ~pole[:-1], wrap_deg(np.diff(azimuth_deg(b))), 0.0)
    d_phi = np.where(counts, np.diff(polar_deg(b)), 0.0)
    return start[0] + np.concatenate([[0.0], np.cumsum(d_theta)]), start[1] + np.concatenate([[0.0], np.cumsum(d_phi)])


def _z_onto(t: np.ndarray) -> np.ndarray:
    quat = np.stack([-t[..., 1], t[..., 0], np.zeros(t.shape[:-1]), 1.0 + t[..., 2]], axis=-1)
    quat[quat[..., 3] < 1e-9] = (1.0, 0.0, 0.0, 0.0)
    return quat / np.linalg.norm(quat, axis=-1, keepdims=True)


def stiff_line_start(world_T_tool: np.ndarray, anchor, exempt: float, stiff: float) -> np.ndarray:
    """Where the stiff cable's line to the anchor starts: it leaves the strain relief's end along z_t and, an
    elastica under tension (λ = stiff), runs on parallel to its far direction, offset 2λ·sin(ψ/2) across the
    chord on z_t's side (ψ = ∠(z_t, chord)); the line from there to the anchor."""
    z_t = world_T_tool[:, :3, 2]
    end = world_T_tool[:, :3, 3] + exempt * z_t
    u = (anchor - end) / np.linalg.norm(anchor - end, axis=1)[:, None]
    psi = np.radians(bending_angle(z_t, anchor - end))
    across = z_t - np.sum(z_t * u, axis=1)[:, None] * u
    norm = np.linalg.norm(across, axis=1)
    side = np.divide(across, norm[:, None], out=np.zeros_like(across), where=norm[:, None] > 1e-12)
    return end + (2.0 * stiff * np.sin(psi / 2))[:, None] * side


def cable_q(
    world_T_tool: np.ndarray, anchor, exempt: float, piece: float, pieces: int, sag: float, stiff: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """The cable pieces' free-flyer coordinates: piece 0 from the strain relief's end towards the stiff cable's line
    (the knee), the others from that line's start (``stiff_line_start``) to the anchor, each between its ends on the
    sagging curve sag·cosα·s·(span − s) below that line."""
    p_c = world_T_tool[:, :3, 3]
    length = np.linalg.norm(anchor - p_c, axis=1)
    end = stiff_line_start(world_T_tool, anchor, exempt, stiff)
    beta = anchor - end
    span = np.linalg.norm(beta, axis=1)
    b = beta / np.maximum(span, 1e-12)[:, None]
    down = b[:, 2:3] * b - [0.0, 0.0, 1.0]
    cos_a = np.linalg.norm(down, axis=1)
    down /= np.maximum(cos_a, 1e-12)[:, None]
    usable = np.maximum(span, piece)
    line = pieces - 1  # piece 0 is the knee
    along = np.outer(usable - piece, np.arange(line) / max(line - 1, 1)) + piece / 2
    curve = lambda s: np.maximum(0.0, sag * cos_a[:, None] * s * (span[:, None] - s))
    g0, g1 = curve(along - piece / 2), curve(along + piece / 2)
    out = np.empty((len(p_c), pieces, 7))
    out[:, 1:, :3] = end[:, None, :] + b[:, None, :] * along[:, :, None] + down[:, None, :] * ((g0 + g1) / 2)[:, :, None]
    tangent = b[:, None, :] * piece + down[:, None, :] * (g1 - g0)[:, :, None]
    out[:, 1:, 3:] = _z_onto(tangent / np.linalg.norm(tangent, axis=2, keepdims=True))
    # The knee: a piece from the strain relief's end towards the line's point one piece along it, sag included.
    relief = p_c + exempt * world_T_tool[:, :3, 2]
    target = end + b * piece + down * curve(np.full((len(p_c), 1), piece))
    u = (target - relief) / np.linalg.norm(target - relief, axis=1)[:, None]
    out[:, 0, :3] = relief + u * piece / 2
    out[:, 0, 3:] = _z_onto(u)
    return out.reshape(len(p_c), 7 * pieces), length


def twist(world_T_tool: np.ndarray, start: float = 0.0) -> np.ndarray:
    """The tool's net turn about z_t after each pose [deg]: the z component of Pinocchio's log3 between
    consecutive frames, summed."""
    R = np.asarray(world_T_tool)[:, :3, :3]
    steps = [np.degrees(pin.log3(a.T @ b)[2]) for a, b in zip(R[:-1], R[1:])]
    return start + np.concatenate([[0.0], np.cumsum(steps)])


def held_edge(q1, q2, joint_step, world_T_base, tool0_T_tool, anchor, region, start=(0.0, 0.0, 0.0)):
    """Dense states, poses, θ, A_Θ, A_φ, twist of a held-tool edge (the evaluator's former NumPy path)."""
    n = max(1, int(np.ceil(np.max(np.abs(q2 - q1)) / joint_step)))
    for _ in range(6):
        Q = q1 + np.linspace(0.0, 1.0, n + 1)[:, None] * (q2 - q1)
        poses = world_T_base @ ur3_fk_batch(Q) @ tool0_T_tool
        b, theta = cable(poses, anchor)
        step = max_step_deg(b)
        if step <= MAX_STEP_DEG:
            break
        n = int(np.ceil(n * step / MAX_STEP_DEG * 1.1))
    return (Q, poses, theta, *accumulate(b, region, start[:2]), twist(poses, start[2]))


def hanging_payout(world_T_tool: np.ndarray, scene) -> tuple[np.ndarray, np.ndarray]:
    """The pay-out along the hanging cable and its exit angle from straight down (deg), per pose: the strain
    relief, the chord from its end, each of the stiff cable's two bends adding 2·λ·(1 − cos(angle/2)) with
    λ = sqrt(EI/F), and the sag's arc length."""
    lam = np.sqrt(scene.cable_bending_stiffness / scene.tension)
    k = scene.cable_mass_per_m * GRAVITY_MS2 / (2.0 * scene.tension)
    end = world_T_tool[:, :3, 3] + scene.cable_exempt * world_T_tool[:, :3, 2]
    chord = scene.anchor - end
    span = np.linalg.norm(chord, axis=1)
    psi = bending_angle(world_T_tool[:, :3, 2], chord)
    chi = bending_angle(np.broadcast_to([0.0, 0.0, 1.0], chord.shape), chord)
    horizontal = np.hypot(chord[:, 0], chord[:, 1]) / span
    bends = 2.0 * lam * ((1.0 - np.cos(np.radians(psi) / 2)) + (1.0 - np.cos(np.radians(chi) / 2)))
    return scene.cable_exempt + span + bends + (k * horizontal) ** 2 * span**3 / 6.0, chi


def pack(checker, Q: np.ndarray, world_T_tool: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The collision model's joint vectors (columns, states in order) and the balancer's verdicts."""
    scene = checker.robot.config
    p = checker.parent
    lam = np.sqrt(scene.cable_bending_stiffness / scene.tension)
    cq, _ = cable_q(world_T_tool, scene.anchor, scene.cable_exempt, p.piece_length, p.n_pieces, checker.cable_layout.sag, lam)
    tool = np.hstack([world_T_tool[:, :3, 3], quat_xyzw(world_T_tool[:, :3, :3])])
    paid, chi = hanging_payout(world_T_tool, scene)
    hangs = (paid >= scene.min_extension + scene.stop_margin) & (paid <= scene.max_extension - scene.stop_margin)
    hangs &= (chi <= np.degrees(scene.max_exit_angle)) & (world_T_tool[:, 2, 3] < scene.anchor[2])
    ok = hangs if checker.query.has_tool else np.ones(len(Q), bool)
    return np.ascontiguousarray(np.hstack([Q, tool, cq]).T), ok


_BROAD_PHASE: dict = {}


def broad_phase(checker) -> pin.BroadPhaseManagerPool_DynamicAABBTreeCollisionManager:
    """Coal's dynamic AABB tree over the checker's geometry (fingers placed, pairs listed): how the
    collision batch was culled before the kernels bounded each batch themselves.  GJK starts
    from the same guess in every call, as in the checker (``without_warm_start``)."""
    key = checker.key
    if key not in _BROAD_PHASE:
        geom = checker.geom
        pool = pin.BroadPhaseManagerPool_DynamicAABBTreeCollisionManager(checker.parent.model, geom, 1)
        without_warm_start(pool.getGeometryData(0))
        _BROAD_PHASE[key] = (geom, pool)
    return _BROAD_PHASE[key][1]


def frames(ev) -> tuple[np.ndarray, np.ndarray]:
    """world_T_base and tool0_T_tool of a held-tool evaluator: where the DH product sits."""
    return ev.robot.world_T_base[ev.arm], ev.robot.tool0_T_tcp[ev.arm] @ ev.tcp_T_tool


def state_valid(ev, q_arm: np.ndarray) -> bool:
    """One held-tool state: collision (tool, cable, its length) and bending, the former NumPy way."""
    q_arm = np.atleast_2d(q_arm)
    world_T_base, tool0_T_tool = frames(ev)
    poses = world_T_base @ ur3_fk_batch(q_arm) @ tool0_T_tool
    Qx, ok = pack(ev.checker, ev.full(q_arm), poses)
    free = ~np.asarray(pin.computeCollisionsInParallel(1, broad_phase(ev.checker), Qx, True, False), bool) & ok
    return bool(free[0] and (not ev.constraints.bending or cable(poses, ev.anchor)[1][0] <= ev.constraints.bending_max_deg))


def edge(ev, q1: np.ndarray, q2: np.ndarray, start=(0.0, 0.0, 0.0)):
    """A held-tool edge as the evaluator checked it before the kernels: NumPy densification and
    accumulation, states packed in NumPy and checked for collision in order (stopping at the first)."""
    Q, poses, theta, a_theta, a_phi, tw = held_edge(q1, q2, ev.joint_step, *frames(ev), ev.anchor, ev.region, start)
    c = ev.constraints
    valid = (
        (not c.bending or theta.max() <= c.bending_max_deg)
        and (not c.accumulation or gamma(a_theta, a_phi).max() <= c.accumulation_max_deg)
        and (not c.twist or np.abs(tw).max() <= c.twist_max_deg)
    )
    free = None
    if valid:
        Qx, ok = pack(ev.checker, ev.full(Q[1:]), poses[1:])
        free = bool(ok.all()) and not np.any(pin.computeCollisionsInParallel(1, broad_phase(ev.checker), Qx, True, True))
    return (Q, poses, theta, a_theta, a_phi, tw), bool(valid) and free is not False, free


def solve_ik(robot, arm: str, world_T_tcp: np.ndarray, seed: np.ndarray) -> np.ndarray:
    """One pose's IK branches inside the limits, nearest the seed first (the former per-pose code)."""
    import ur_analytic_ik

    lower, upper = robot.limits(arm)
    base_T_tool0 = np.ascontiguousarray(robot.base_T_tool0(arm, np.asarray(world_T_tcp, dtype=float)))
    raw = np.array(ur_analytic_ik.ur3.inverse_kinematics(base_T_tool0)).reshape(-1, 6)
    q = raw[np.all(np.isfinite(raw), axis=1)]
    candidates = q[:, None, :] + 2.0 * np.pi * np.arange(-2, 3)[None, :, None]
    inside = (candidates >= lower) & (candidates <= upper)
    cost = np.where(inside, np.abs(candidates - seed), np.inf)
    best = np.take_along_axis(candidates, np.argmin(cost, axis=1)[:, None, :], axis=1)[:, 0, :]
    solutions = best[inside.any(axis=1).all(axis=1)]
    same = np.abs(solutions[:, None, :] - solutions[None, :, :]).max(axis=2) < 1e-9
    solutions = solutions[~np.triu(same, 1).any(axis=0)]
    return solutions[np.argsort(np.linalg.norm(solutions - seed, axis=1), kind="stable")]


def ik_select(raw: np.ndarray, seeds: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> list[np.ndarray]:
    """Batch branch selection as NumPy read it (the planner's code before ``kernels.ik_select``)."""
    candidates = raw[:, :, None, :] + 2.0 * np.pi * np.arange(-2, 3)[:, None]  # (N,8,5,6)
    inside = (candidates >= lower) & (candidates <= upper)
    cost = np.where(inside, np.abs(candidates - seeds[:, None, None, :]), np.inf)
    best = np.take_along_axis(candidates, np.argmin(cost, axis=2)[:, :, None, :], axis=2)[:, :, 0, :]
    valid = np.isfinite(raw).all(axis=2) & inside.any(axis=2).all(axis=2)
    same = np.abs(best[:, :, None, :] - best[:, None, :, :]).max(axis=3) < 1e-9
    same &= valid[:, :, None] & valid[:, None, :]
    keep = valid & ~np.triu(same, 1).any(axis=1)
    distance = np.where(keep, np.linalg.norm(best - seeds[:, None, :], axis=2), np.inf)
    order = np.argsort(distance, axis=1, kind="stable")
    return [best[n, order[n, : keep[n].sum()]] for n in range(len(raw))]


def antipodal_pairs(mesh, samples: int, stroke: float, seed: int) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """The grasp database's contact pairs as trimesh found them (the code of release 0.7)."""
    import trimesh.sample

    from tetherplan.regrasp.grasps import FRICTION, JAW_CLEARANCE, MIN_WIDTH, PAIR_SPACING

    points, faces = trimesh.sample.sample_surface_even(mesh, samples, seed=seed)
    normals = mesh.face_normals[faces]
    hits, rays, _ = mesh.ray.intersects_location(points - 1e-5 * normals, -normals, multiple_hits=True)
    cos_cone = np.cos(np.arctan(FRICTION))
    pairs = {}
    for hit, ray in zip(hits, rays):
        width = np.linalg.norm(hit - points[ray])
        if not MIN_WIDTH <= width <= stroke - 2 * JAW_CLEARANCE or ray in pairs and pairs[ray][1] < width:
            continue
        pairs[ray] = (hit, width)
    out, cells = [], set()
    _, _, hit_faces = mesh.nearest.on_surface(np.array([hit for hit, _ in pairs.values()]))
    for (ray, (hit, width)), face in zip(pairs.items(), hit_faces):
        axis = (hit - points[ray]) / width
        n_hit = mesh.face_normals[face]
        cell = tuple(np.round((hit + points[ray]) / 2 / PAIR_SPACING).astype(int)) + tuple(np.round(np.abs(axis) * 2).astype(int))
        if -normals[ray] @ axis >= cos_cone and n_hit @ axis >= cos_cone and cell not in cells:
            cells.add(cell)
            out.append((points[ray], hit, width))
    return out


__all__ = [
    "accumulate",
    "antipodal_pairs",
    "cable",
    "cable_q",
    "edge",
    "held_edge",
    "ik_select",
    "max_step_deg",
    "pack",
    "quat_xyzw",
    "solve_ik",
    "state_valid",
    "ur3_fk_batch",
]


def transit_edge(ev, q1: np.ndarray, q2: np.ndarray) -> tuple[np.ndarray, bool]:
    """A transit edge (the arm without the tool) as the evaluator checked it before the kernel:
    NumPy interpolation, the checker's own packing and motion check."""
    n = max(1, int(np.ceil(np.max(np.abs(q2 - q1)) / ev.joint_step)))
    Q = q1 + np.linspace(0.0, 1.0, n + 1)[:, None] * (q2 - q1)
    return Q, ev.checker.all_free(ev.full(Q[1:]))


# -- time parameterization: the NumPy reading of kernels.time_piece -----------------------------
def topp_grid(path) -> np.ndarray:
    """TOPP-RA's grid along a BlendedPath: even steps, every line/arc junction, points inside arcs."""
    from tetherplan.trajectory.parameterize import ARC_GRID, GRID_STEP, MAX_GRID, MIN_GRID

    n = int(np.clip(np.ceil(path.length / GRID_STEP), MIN_GRID, MAX_GRID))
    arcs = [np.linspace(a, b, ARC_GRID + 1) for a, b in path.arc_spans()]
    grid = np.unique(np.concatenate([np.linspace(0.0, path.length, n + 1), path.breakpoints, *arcs]))
    return grid[np.concatenate([[True], np.diff(grid) > 1e-9])]


class SpeedProfile:
    """The TOPP-RA path speed ṡ at its grid points, with constant path acceleration in between."""

    def __init__(self, grid: np.ndarray, sd: np.ndarray):
        self.s, self.sd = np.asarray(grid, float), sd
        self.u = (sd[1:] ** 2 - sd[:-1] ** 2) / (2 * np.diff(self.s))  # s̈ on each interval
        self.t = np.concatenate([[0.0], np.cumsum(2 * np.diff(self.s) / np.maximum(sd[1:] + sd[:-1], 1e-12))])

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.u) - 1)
        tau = t - self.t[i]
        s = np.minimum(self.s[i] + self.sd[i] * tau + 0.5 * self.u[i] * tau**2, self.s[-1])
        return s, np.maximum(self.sd[i] + self.u[i] * tau, 0.0), self.u[i]


def time_piece(path, limits):
    """One rest-to-rest piece timed as ``kernels.time_piece`` times it: (t, q, qd, qdd) or None."""
    from tetherplan.trajectory import topp
    from tetherplan.trajectory.parameterize import LIMIT_MARGIN, _finite_difference_ratio, rounded

    if path.length <= 1e-12:
        return None
    grid = topp_grid(path)
    if len(grid) < 2:  # shorter than the grid's resolution
        return None
    sd = topp.parameterize(path, grid, limits.velocity, limits.acceleration)
    if sd is None:
        return None
    speed = SpeedProfile(grid, sd)
    duration, period = speed.duration, limits.period
    stretch = 1.0
    for _ in range(8):
        n = max(1, int(np.ceil(duration * stretch / period - 1e-9)))
        stretch = n * period / duration
        s, sd, sdd = speed(np.minimum(np.arange(n + 1) * period / stretch, duration))
        q = rounded(path(s))
        ratio = _finite_difference_ratio(q, period, limits)
        if ratio <= 1.0:
            dq = path(s, 1)
            qd = dq * (sd / stretch)[:, None]
            qdd = path(s, 2) * (sd / stretch)[:, None] ** 2 + dq * (sdd / stretch**2)[:, None]
            qd[[0, -1]] = 0.0
            return np.arange(n + 1) * period, q, rounded(qd), rounded(qdd)
        stretch *= ratio * (1 + LIMIT_MARGIN)
    return None


def conforms(value, hint) -> bool:
    """Whether ``value`` is of the type ``hint`` names: unions, None, bool apart from int, dict[K, V] and list[X] item
    by item.  An int passes for a float (a sum over nothing is 0, not 0.0); numpy's bool and integers do not pass."""
    import types
    import typing

    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        return any(conforms(value, a) for a in args)
    if hint is type(None) or hint is None:
        return value is None
    if hint is object:
        return True
    if hint is bool:
        return type(value) is bool
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is float:
        return isinstance(value, float) or (isinstance(value, int) and not isinstance(value, bool))
    if origin is dict or hint is dict:
        key, item = args or (object, object)
        return isinstance(value, dict) and all(conforms(k, key) and conforms(v, item) for k, v in value.items())
    if origin is list or hint is list:
        (item,) = args or (object,)
        return isinstance(value, list) and all(conforms(v, item) for v in value)
    return isinstance(value, hint)


def assert_bench_rows(rows) -> None:
    """Every bench row holds the fields ``tetherplan.bench.rows.BenchRow`` requires, and only fields it declares,
    each of the type it declares."""
    import typing

    from tetherplan.bench.rows import BenchRow

    hints = typing.get_type_hints(BenchRow)
    for row in rows:
        missing = sorted(BenchRow.__required_keys__ - set(row))
        assert not missing, f"required fields missing: {missing}"
        unknown = sorted(set(row) - set(hints))
        assert not unknown, f"fields a BenchRow does not declare: {unknown}"
        wrong = {k: f"{type(v).__module__}.{type(v).__name__}" for k, v in row.items() if not conforms(v, hints[k])}
        assert not wrong, f"fields of another type than declared: {wrong}"
