"""Triangle meshes of the tool: loading, and the mass properties the wrist load needs.

STL (binary or ASCII), the format of the shipped tool, is read here with NumPy: importing
trimesh costs half a second (it pulls in SciPy), and planning needs only the vertices (for
the convex hulls Coal builds) and the centre of mass.  Other formats go through trimesh.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ConfigError

_BINARY_HEADER = 80
_BINARY_RECORD = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attribute", "<u2")])


def load_mesh(path: Path | str) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V,3) and triangles (F,3) of a mesh file, duplicate vertices merged."""
    path = Path(path)
    if path.suffix.lower() != ".stl":
        return _trimesh_mesh(path)
    try:
        corners = _stl_triangles(path.read_bytes()).reshape(-1, 3)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path}: not a readable STL mesh ({exc})") from None
    if not len(corners):
        raise ConfigError(f"{path}: the mesh has no triangles")
    vertices, faces = np.unique(corners, axis=0, return_inverse=True)
    return vertices, faces.reshape(-1, 3)


def _trimesh_mesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as exc:  # trimesh raises whatever its loaders raise
        raise ConfigError(f"{path}: not a readable mesh ({exc})") from None
    if not len(getattr(mesh, "faces", ())):
        raise ConfigError(f"{path}: the mesh has no triangles")
    return np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=np.int64)


def _stl_triangles(data: bytes) -> np.ndarray:
    """(F,3,3) corners of an STL file's triangles."""
    if len(data) >= _BINARY_HEADER + 4:
        count = int(np.frombuffer(data, "<u4", 1, _BINARY_HEADER)[0])
        if len(data) == _BINARY_HEADER + 4 + count * _BINARY_RECORD.itemsize:
            records = np.frombuffer(data, _BINARY_RECORD, count, _BINARY_HEADER + 4)
            return records["vertices"].astype(float)
    words = data.decode("ascii", errors="replace").split()
    coords = [words[i + 1 : i + 4] for i, w in enumerate(words) if w == "vertex"]
    if not coords or len(coords) % 3:
        raise ValueError("no triangles")
    return np.array(coords, dtype=float).reshape(-1, 3, 3)


def is_closed(faces: np.ndarray) -> bool:
    """Whether every edge bounds exactly two triangles, once in each direction (a watertight,
    consistently oriented surface)."""
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    unique, counts = np.unique(directed, axis=0, return_counts=True)
    if (counts != 1).any():
        return False
    reverse = {tuple(e) for e in unique[:, ::-1]}
    return all(tuple(e) in reverse for e in unique)


def centre_of_mass(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The centre of mass of the solid a closed mesh bounds (uniform density), by signed tetrahedra
    from the origin; of the surface (area-weighted triangle centroids) when it is not closed."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    if is_closed(faces):
        volume = np.einsum("ij,ij->i", a, np.cross(b, c))
        return (volume[:, None] * (a + b + c)).sum(axis=0) / (4.0 * volume.sum())
    area = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    return (area[:, None] * (a + b + c) / 3.0).sum(axis=0) / area.sum()


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals (F,3) of the triangles (right-handed in their vertex order) and their areas (F,).

    Rounded as trimesh rounds them (edges v1-v0 and v2-v1, rows summed by ``np.dot`` with ones,
    scaled by the reciprocal norm), so that the grasp database built from them is bit for bit
    the one trimesh built."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    cross = np.cross(b - a, c - b)
    norm = np.sqrt(_row_dot(cross, cross))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.nan_to_num(cross * (1.0 / norm)[:, None]), norm / 2


def _row_dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.dot(a * b, [1.0] * a.shape[-1])


def sample_surface_even(vertices: np.ndarray, faces: np.ndarray, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Up to ``count`` surface points (and their faces), roughly evenly spread.

    trimesh's ``sample.sample_surface_even`` exactly (the tests compare the two): 3·count
    area-weighted samples from ``default_rng(seed)``, then, of every pair closer than
    sqrt(area / 3·count), the point in more close pairs is dropped.
    """
    _, area = face_normals(vertices, faces)
    rng = np.random.default_rng(seed)
    n = 3 * count
    weight_cum = np.cumsum(area)
    face = np.searchsorted(weight_cum, rng.random(n) * weight_cum[-1])
    origin = vertices[faces[face, 0]]
    edges = vertices[faces[face, 1:]] - origin[:, None, :]
    lengths = rng.random((n, 2, 1))
    lengths[lengths.sum(axis=1).reshape(-1) > 1.0] -= 1.0
    points = origin + (np.abs(lengths) * edges).sum(axis=1)
    keep = _far_apart(points, np.sqrt(area.sum() / n))
    return points[keep][:count], face[keep][:count]


def _far_apart(points: np.ndarray, radius: float) -> np.ndarray:
    """Mask of the points left when, for every pair at most ``radius`` apart, the one in more
    such pairs (the first, on a tie) is dropped."""
    blocks = []
    for a in range(0, len(points), 256):  # 256 rows at a time: memory stays small for any count
        d2 = ((points[a : a + 256, None, :] - points[None, :, :]) ** 2).sum(axis=2)
        i, j = np.nonzero(d2 <= radius * radius)
        blocks.append(np.column_stack([i + a, j])[j > i + a])
    pairs = np.concatenate(blocks) if blocks else np.zeros((0, 2), int)
    degree = np.bincount(pairs.ravel(), minlength=len(points))
    drop = pairs[np.arange(len(pairs)), degree[pairs].argmax(axis=1)]
    keep = np.ones(len(points), dtype=bool)
    keep[drop] = False
    return keep


RAY_BLOCK = 200_000  # ray-triangle tests at a time: memory stays ~100 MB for any mesh


def ray_hits(
    vertices: np.ndarray, faces: np.ndarray, origins: np.ndarray, directions: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every crossing of every ray with the surface: (ray, face, distance) per hit, by ray then
    face, the distance along the (unit) ray.  Rays within 1e-5 of a triangle's plane miss it;
    a hit on an edge counts for both of its triangles."""
    normal, _ = face_normals(vertices, faces)
    tri = vertices[faces]
    step = max(1, RAY_BLOCK // max(len(faces), 1))
    hits = [_block_hits(tri, normal, origins[k : k + step], directions[k : k + step], k) for k in range(0, len(origins), step)]
    ray, face, t = (np.concatenate(parts) for parts in zip(*hits)) if hits else (np.zeros(0, int), np.zeros(0, int), np.zeros(0))
    return ray, face, t


def _block_hits(
    tri: np.ndarray, normal: np.ndarray, origins: np.ndarray, directions: np.ndarray, first: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The hits of a block of rays, every ray against every triangle (as trimesh rounds them: the
    ray meets the triangle's plane, then barycentric coordinates decide)."""
    n_rays, n_faces = len(origins), len(tri)
    o, d = np.repeat(origins, n_faces, axis=0), np.repeat(directions, n_faces, axis=0)
    corners, normals = np.tile(tri, (n_rays, 1, 1)), np.tile(normal, (n_rays, 1))
    facing = _row_dot(d, normals)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(np.abs(facing) > 1e-5, _row_dot(corners[:, 0] - o, normals) / facing, np.nan)
    points = d * t[:, None] + o
    e1, e2, w = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0], points - corners[:, 0]
    d00, d01, d02, d11, d12 = _row_dot(e1, e1), _row_dot(e1, e2), _row_dot(e1, w), _row_dot(e2, e2), _row_dot(e2, w)
    with np.errstate(invalid="ignore", divide="ignore"):
        inv = 1.0 / (d00 * d11 - d01 * d01)
    v = (d00 * d12 - d01 * d02) * inv
    u = (d11 * d02 - d01 * d12) * inv
    bary = np.column_stack([1 - u - v, u, v])
    tol = 1e-12
    inside = (bary > -tol).all(axis=1) & (bary < 1 + tol).all(axis=1) & (_row_dot(points - o, d) > -1e-6)
    k = np.flatnonzero(inside)
    return k // n_faces + first, k % n_faces, t[k]
