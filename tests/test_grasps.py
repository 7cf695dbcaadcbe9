"""The grasp database: antipodal, within the stroke, clear of the tool, cached."""

import coal
import numpy as np
import pytest
import trimesh

from tetherplan.cell.coal_model import mesh_bvh
from tetherplan.cell.geometry import invert
from tetherplan.regrasp import grasps as G


@pytest.fixture(scope="module")
def database(cell):
    return G.load_grasps(cell)


@pytest.fixture(scope="module")
def mesh(cell):
    return trimesh.load(cell.config.tool_mesh, force="mesh")


def test_at_least_100_distinct_grasps(database):
    assert len(database) >= 100
    keys = {tuple(np.round(g.tcp_T_tool, 6).ravel()) for g in database}
    assert len(keys) == len(database)


def test_contact_pairs_are_those_trimesh_found(cell, mesh):
    """Built without trimesh since release 0.8, the database holds the pairs trimesh found, in its
    order and to the bit: which pair stands for a cell decides the grasps, and the plans."""
    import reference

    stroke = cell.config.gripper_stroke
    ours = G._antipodal_pairs(mesh.vertices, mesh.faces, 400, G.gripper_shape(cell), 0)
    theirs = reference.antipodal_pairs(mesh, 400, stroke, 0)
    assert len(ours) == len(theirs) > 40
    for (p1, p2, w), (q1, q2, v) in zip(ours, theirs):
        np.testing.assert_array_equal(np.concatenate([p1, p2, [w]]), np.concatenate([q1, q2, [v]]))  # bit for bit


def test_grasps_are_antipodal_and_fit_the_stroke(cell, database, mesh):
    cos_cone = np.cos(np.arctan(G.FRICTION))
    for grasp in database[:: max(1, len(database) // 60)]:
        tool_T_tcp = invert(grasp.tcp_T_tool)
        centre, axis = tool_T_tcp[:3, 3], tool_T_tcp[:3, 1]
        assert G.MIN_WIDTH <= grasp.width <= cell.config.gripper_stroke
        contacts = []
        for direction in (axis, -axis):
            hits, _, tris = mesh.ray.intersects_location([centre], [direction])
            nearest = np.argmin(np.linalg.norm(hits - centre, axis=1))
            contacts.append((hits[nearest], mesh.face_normals[tris[nearest]], direction))
        width = np.linalg.norm(contacts[0][0] - contacts[1][0])
        assert width == pytest.approx(grasp.width, abs=1e-6)
        for _, normal, direction in contacts:
            assert normal @ direction >= cos_cone - 1e-9  # outward normal within the cone about the jaw axis


def test_gripper_clear_of_tool_and_closing_geometry(cell, database, mesh):
    shape = G.gripper_shape(cell)
    bvh = mesh_bvh(mesh.vertices, mesh.faces)
    for grasp in database[:: max(1, len(database) // 40)]:
        assert not G._collides(bvh, coal.Transform3s(), invert(grasp.tcp_T_tool), shape, grasp.opening)
        # Closed to the contact width minus a centimetre, the fingers would be inside the tool.
        assert G._collides(bvh, coal.Transform3s(), invert(grasp.tcp_T_tool), shape, max(grasp.width - 0.01, 0.0))


def test_cache_entries_are_read_only_by_the_code_that_wrote_them(tmp_path, monkeypatch):
    """A cache key names a database's inputs; the code computing it is added to every key."""
    from tetherplan.files import cache

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    cache.cached_arrays("nodes", "k", lambda: {"x": np.arange(3)})
    monkeypatch.setattr(cache, "code_digest", lambda: "another build")
    again = cache.cached_arrays("nodes", "k", lambda: {"x": np.arange(4)})
    assert len(again["x"]) == 4 and len(list((tmp_path / "tetherplan").glob("*/nodes/*.npz"))) == 2


def test_cache_is_used_and_rebuilt_when_unreadable(cell, tmp_path, monkeypatch, database):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    first = G.load_grasps(cell)
    files = list((tmp_path / "tetherplan").glob("*/grasps/*.npz"))
    assert len(files) == 1 and len(first) == len(database)
    files[0].write_bytes(b"not a numpy archive")
    with pytest.warns(UserWarning, match="corrupt cache entry"):
        rebuilt = G.load_grasps(cell)
    assert len(rebuilt) == len(first)
    assert np.allclose(rebuilt[0].tcp_T_tool, first[0].tcp_T_tool)
    assert np.load(files[0])["width"].shape == (len(first),)
