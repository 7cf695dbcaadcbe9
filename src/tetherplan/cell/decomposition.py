"""Link meshes as convex pieces where their convex hull stands too far off them for the cable's margin.

Both models collide a link as convex geometry (GJK in the planner, MuJoCo's convex collision in the
replay).  A hull is the mesh itself for a convex link (Panda's: under 0.5 mm) but stands off a bent
one by centimetres (the UR3's upper arm: 37.5 mm), which is more than the cable's 2 cm clearance:
there the hull, not the clearance, decides how close the cable may come.  Such a link (its hull
more than ``cable.hull_standoff_m`` off the mesh) meets the cable as a convex decomposition instead
(CoACD, Wei et al. 2022), in the planner and in the replay; everything else keeps its hull, and so
do a link's pairs with other links and the tool, where a hull only makes the planner cautious.

A decomposition takes CoACD seconds per mesh (9–60 s for the UR3's), so it is computed once per mesh
content and kept: the ones of the meshes the shipped cells use are in ``tetherplan/data/decompositions``
(``scripts/decompose_meshes.py`` writes them, and a test computes one again), others go to the
database cache, in a folder that outlives code changes (the key names CoACD's settings and ``METHOD``).
CoACD is seeded: the same mesh gives the same pieces.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import importlib.resources
import io
import json
from collections.abc import Callable

import numpy as np

from ..errors import ConfigError
from ..files.cache import cached_arrays
from .meshes import load_mesh, ray_hits, sample_surface_even

# CoACD's settings: a concavity of 0.05 and at most 8 pieces take the UR3's upper arm from a hull 37.5 mm off
# its mesh to pieces ~10 mm off it (scripts/decompose_meshes.py prints every link's) in 9-60 s a mesh; CoACD's
# defaults (unbounded pieces, finer remeshing) cut its shoulder into 95 pieces in two minutes.
COACD = {
    "threshold": 0.05,
    "max_convex_hull": 8,
    "preprocess_resolution": 30,
    "mcts_iterations": 60,
    "decimate": True,  # a piece's hull at most max_ch_vertex vertices (before it is grown): GJK's support search stays short
    "max_ch_vertex": 48,
    "seed": 0,
}
STANDOFF_SAMPLES = 600  # points on a hull's surface whose distance to the mesh is its standoff
ENTRY_SAMPLES = 200  # on each piece, for the standoff kept with them (the inside test costs ~1 s a piece)
METHOD = 2  # how pieces are made beyond CoACD's settings (2: grown by triangles); a change names new entries


def link_pieces(path: str, scale: np.ndarray, limit_m: float) -> tuple[np.ndarray, ...]:
    """The convex pieces (vertices in the mesh's frame, scaled) a link mesh meets the cable as: none (the
    hull will do) when its hull stands off it by at most ``limit_m``, or when the pieces do not halve that."""
    key = mesh_key(path, scale)
    hull = float(_entry("standoff", key, lambda: standoff_entry(path, scale))["hull_standoff_m"])
    if hull <= limit_m:
        return ()
    entry = _entry("pieces", key, lambda: pieces_entry(path, scale))
    return pieces_of(entry) if worth_it(hull, entry) else ()


def worth_it(hull_standoff_m: float, entry: dict[str, np.ndarray]) -> bool:
    """Pieces that stand off the mesh by less than half what the hull does (CoACD's cuts of a cup-like base may not)."""
    return float(entry["standoff_m"]) < hull_standoff_m / 2


def pieces_of(entry: dict[str, np.ndarray]) -> tuple[np.ndarray, ...]:
    return tuple(entry[f"piece_{k}"] for k in range(sum(name.startswith("piece_") for name in entry)))


def mesh_key(path: str, scale: np.ndarray) -> str:
    """Names a mesh by its content and scale (not its path), and how its standoff and pieces are made."""
    h = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            h.update(f.read())
    except OSError as exc:
        raise ConfigError(f"{path}: a mesh of the robot cannot be read: {exc.strerror or exc}") from None
    h.update(np.asarray(scale, float).round(12).tobytes())
    h.update(json.dumps({"coacd": COACD, "method": METHOD, "samples": [STANDOFF_SAMPLES, ENTRY_SAMPLES]}, sort_keys=True).encode())
    return h.hexdigest()[:24]


def _entry(kind: str, key: str, compute: Callable[[], dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """The shipped entry, else the cache's: its key names how it is made, so it outlives the rest of the code."""
    shipped = _shipped().get(f"{kind}-{key}")
    return shipped if shipped is not None else cached_arrays(f"decomposition-{kind}", key, compute, lasting=f"decompositions-{METHOD}")


@functools.cache
def _shipped() -> dict[str, dict[str, np.ndarray]]:
    """The decompositions that ship with the package (``data/decompositions/*.npz``), by kind and key."""
    out, folder = {}, importlib.resources.files("tetherplan").joinpath("data", "decompositions")
    for item in folder.iterdir() if folder.is_dir() else ():
        if item.name.endswith(".npz"):
            with np.load(io.BytesIO(item.read_bytes()), allow_pickle=False) as data:
                out[item.name.removesuffix(".npz")] = {name: data[name] for name in data.files}
    return out


def scaled_mesh(path: str, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    vertices, faces = load_mesh(path)
    return vertices * np.asarray(scale, float), faces


def standoff_entry(path: str, scale: np.ndarray) -> dict[str, np.ndarray]:
    """How far the mesh's hull stands off it; 0 for a flat mesh (its hull is a polygon: nothing to cut)."""
    from scipy.spatial import QhullError

    vertices, faces = scaled_mesh(path, scale)
    try:
        triangles = _hull_triangles(vertices)
    except QhullError:
        return {"hull_standoff_m": np.array(0.0)}
    return {"hull_standoff_m": np.array(standoff([triangles], vertices, faces))}


def pieces_entry(path: str, scale: np.ndarray) -> dict[str, np.ndarray]:
    vertices, faces = scaled_mesh(path, scale)
    pieces = decompose(vertices, faces)
    return {
        **{f"piece_{k}": p for k, p in enumerate(pieces)},
        "standoff_m": np.array(pieces_standoff(pieces, vertices, faces, ENTRY_SAMPLES) if pieces else np.inf),
        "coacd_version": np.array(importlib.metadata.version("coacd")),
    }


def decompose(vertices: np.ndarray, faces: np.ndarray) -> list[np.ndarray]:
    """CoACD's convex pieces of a mesh, each as its hull's vertices, grown to take in every triangle of the mesh.

    CoACD cuts a remeshed copy of a mesh that is not watertight (the UR3's), and that copy may lie inside the
    original by a voxel; so each triangle not inside one piece joins, with its three corners, the piece it is least
    outside of.  The pieces then hold the whole surface, as the hull did: the cable's clearance is kept from the
    link itself."""
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(np.asarray(vertices, float), np.asarray(faces, np.int64)), **COACD)
    pieces = [np.asarray(v, dtype=float) for v, _ in parts if _solid(np.asarray(v, dtype=float))]
    if not pieces:
        return []
    outside = np.stack([_plane_distance(p, vertices)[faces].max(axis=1) for p in pieces])  # (pieces, F): > 0 pokes out
    owner, stray = outside.argmin(axis=0), outside.min(axis=0) > 0.0
    grown = [np.concatenate([p, vertices[np.unique(faces[stray & (owner == k)])]]) for k, p in enumerate(pieces)]
    return [np.ascontiguousarray(g[np.unique(_hull_vertices(g))]) for g in grown]


def _solid(points: np.ndarray) -> bool:
    """Whether the points span a volume (a sliver of a piece does not: it holds nothing)."""
    from scipy.spatial import QhullError

    try:
        _hull_vertices(points)
    except QhullError:
        return False
    return True


def _plane_distance(piece: np.ndarray, points: np.ndarray) -> np.ndarray:
    """How far each point is outside a convex piece, by its worst face plane (exact inside, a lower bound outside)."""
    from scipy.spatial import ConvexHull

    planes = ConvexHull(piece).equations  # unit outward normals n and offsets c: n·x + c <= 0 inside
    return (points @ planes[:, :3].T + planes[:, 3]).max(axis=1)


def _hull_vertices(points: np.ndarray) -> np.ndarray:
    from scipy.spatial import ConvexHull

    return ConvexHull(points).vertices


def _hull_triangles(points: np.ndarray) -> np.ndarray:
    from scipy.spatial import ConvexHull

    return points[ConvexHull(points).simplices]


def standoff(hulls: "list[np.ndarray]", vertices: np.ndarray, faces: np.ndarray, samples: int = STANDOFF_SAMPLES) -> float:
    """How far the surface of the union of convex hulls (each as its (T,3,3) triangles) reaches off the mesh at most:
    points sampled on each hull, those inside the mesh (a cut between two pieces) or inside another hull left out,
    their largest distance to the mesh."""
    import coal

    from .coal_model import hull_of, mesh_bvh

    bvh, point, origin = mesh_bvh(vertices, faces), coal.Sphere(1e-9), coal.Transform3s()
    others = [hull_of(t.reshape(-1, 3)) for t in hulls]
    worst = 0.0
    for k, triangles in enumerate(hulls):
        corners = triangles.reshape(-1, 3)
        points, _ = sample_surface_even(corners, np.arange(len(corners)).reshape(-1, 3), samples, 0)
        if len(hulls) > 1:  # a lone hull encloses the mesh: none of its points is inside
            points = points[~inside(points, vertices, faces)]
        for p in points:
            at = coal.Transform3s(np.eye(3), p)
            if any(_distance(h, origin, point, at) < -1e-6 for j, h in enumerate(others) if j != k):
                continue  # inside another piece: not on the union's surface
            worst = max(worst, _distance(bvh, origin, point, at))
    return worst


RAYS = np.array([[0.0, 0.0, 1.0], [0.6, 0.8, 0.0], [-0.48, 0.36, -0.8]])  # three directions: a ray along an edge is outvoted


def inside(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Which points a closed mesh encloses: an odd number of crossings along most of three rays."""
    votes = np.zeros(len(points), int)
    for d in RAYS:
        ray, _, _ = ray_hits(vertices, faces, points, np.broadcast_to(d, points.shape))
        votes += np.bincount(ray, minlength=len(points)) % 2
    return votes >= 2


def pieces_standoff(pieces: "list[np.ndarray]", vertices: np.ndarray, faces: np.ndarray, samples: int = STANDOFF_SAMPLES) -> float:
    return standoff([_hull_triangles(p) for p in pieces], vertices, faces, samples)


def _distance(a: object, ta: object, b: object, tb: object) -> float:
    import coal

    return coal.distance(a, ta, b, tb, coal.DistanceRequest(), coal.DistanceResult())
