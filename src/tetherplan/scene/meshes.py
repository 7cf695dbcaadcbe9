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
