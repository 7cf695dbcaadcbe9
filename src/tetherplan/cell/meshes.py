"""Triangle meshes of the tool: loading, the mass properties the wrist load needs, and the
surface sampling and ray casting the grasp database needs.

STL (binary or ASCII), the format of the shipped tool, is read here with NumPy, and the grasp
database samples and casts rays with NumPy too: importing trimesh costs half a second (it pulls
in SciPy).  Other formats go through trimesh.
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


ZERO = 1e-13  # trimesh's tol.zero: a triangle's normal is zero below it, and barycentric slack


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals (F,3) of the triangles (right-handed in their vertex order; zero for a
    degenerate one) and their areas (F,).

    Rounded as trimesh rounds them (edges v1-v0 and v2-v1, rows summed by ``np.dot`` with ones,
    scaled by the reciprocal norm), so that the grasp database built from them is bit for bit
    the one trimesh built."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    cross = np.cross(b - a, c - b)
    norm = np.sqrt(_row_dot(cross, cross))
    valid = norm > ZERO
    scale = np.zeros_like(norm)
    scale[valid] = 1.0 / norm[valid]
    return cross * scale[:, None], norm / 2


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


RAY_BLOCK = 4_000_000  # ray-triangle box tests at a time (one byte each): memory stays bounded


def ray_hits(
    vertices: np.ndarray, faces: np.ndarray, origins: np.ndarray, directions: np.ndarray, max_t: float = np.inf
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every crossing of every ray with the surface up to ``max_t`` along it: (ray, face, t) per
    hit, by ray then face, the hit at origin + t·direction.

    As trimesh's ray caster finds and rounds them: a ray nearly parallel to a triangle's plane
    (|direction·normal| ≤ 1e-5) misses it, the plane's crossing is inside the triangle with
    barycentric slack ZERO, and a hit on an edge counts for both of its triangles.  With a
    finite ``max_t`` only triangles whose bounding box meets the segment's are tested.
    """
    normal, _ = face_normals(vertices, faces)
    tri = vertices[faces]
    low, high = tri.min(axis=1), tri.max(axis=1)
    step = max(1, RAY_BLOCK // max(len(faces), 1))
    hits = []
    for k in range(0, len(origins), step):
        o, d = origins[k : k + step], directions[k : k + step]
        if np.isfinite(max_t):
            ends = o + max_t * d
            near = np.all((np.minimum(o, ends)[:, None] - 1e-9 <= high) & (np.maximum(o, ends)[:, None] + 1e-9 >= low), axis=2)
        else:
            near = np.ones((len(o), len(tri)), dtype=bool)
        ray, face = np.nonzero(near)
        inside, t = _crossings(tri[face], normal[face], o[ray], d[ray])
        keep = inside & (t <= max_t)
        hits.append((ray[keep] + k, face[keep], t[keep]))
    if not hits:
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0)
    ray, face, t = (np.concatenate(parts) for parts in zip(*hits))
    return ray, face, t


def _crossings(tri: np.ndarray, normal: np.ndarray, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per (triangle, ray) row: whether the ray crosses it at or after its origin, and where (t)."""
    facing = _row_dot(d, normal)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(np.abs(facing) > 1e-5, _row_dot(tri[:, 0] - o, normal) / facing, np.nan)
    points = d * t[:, None] + o
    e1, e2, w = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0], points - tri[:, 0]
    d00, d01, d02, d11, d12 = _row_dot(e1, e1), _row_dot(e1, e2), _row_dot(e1, w), _row_dot(e2, e2), _row_dot(e2, w)
    with np.errstate(invalid="ignore", divide="ignore"):
        inv = 1.0 / (d00 * d11 - d01 * d01)
        v = (d00 * d12 - d01 * d02) * inv
        u = (d11 * d02 - d01 * d12) * inv
    bary = np.column_stack([1 - u - v, u, v])
    inside = (bary > -ZERO).all(axis=1) & (bary < 1 + ZERO).all(axis=1) & (_row_dot(points - o, d) > -1e-6)
    return inside, t
