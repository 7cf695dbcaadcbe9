"""Link meshes as convex pieces where the hull stands too far off them: which links, what the pieces hold, and that
both the planner and the replay let the cable meet the pieces (not the hull) of those links."""

import importlib.metadata

import coal
import mujoco
import numpy as np
import pytest

import tetherplan as tp
from tetherplan.cell import decomposition as dec
from tetherplan.cell.coal_model import hull_of, mesh_bvh
from tetherplan.cell.query import CollisionQuery
from tetherplan.physics.model import ROBOT, build

UR3_DECOMPOSED = ("upper_arm_link", "forearm_link")  # hulls 38 and 31 mm off the mesh; the base and shoulder pieces do not halve theirs


def _mesh_of(cell, link):
    (obj,) = [o for o in cell.robot.build_geometry().geometryObjects if cell.robot.model.frames[o.parentFrame].name == link]
    return obj.meshPath, np.asarray(obj.meshScale)


def test_the_ur3_links_whose_hull_stands_off_their_mesh_are_decomposed_and_only_those(cell):
    checker = cell.collision
    decomposed = {checker.body[g] for g in checker.decomposed}
    assert decomposed == {f"{arm}_{link}" for arm in ("left", "right") for link in UR3_DECOMPOSED}
    assert {checker.body[g] for g in checker.pieces} == decomposed


def test_the_cable_meets_a_decomposed_links_pieces_and_everything_else_its_hull(cell):
    checker = cell.collision
    pairs = checker.pairs_for(CollisionQuery(holding="left", tcp_T_tool=np.eye(4), moving=frozenset({"left", "right"})))
    cable = {g for g, b in checker.body.items() if b == "cable"}
    for a, b in pairs:
        with_cable = bool({a, b} & cable)
        assert not ({a, b} & (checker.decomposed if with_cable else checker.pieces)), (checker.body[a], checker.body[b])
    for hull in checker.decomposed:  # the hull still meets the other arm and the tool
        assert any(hull in (a, b) and not ({a, b} & cable) for a, b in pairs), checker.body[hull]
    for piece in checker.pieces:
        assert any(piece in (a, b) and {a, b} & cable for a, b in pairs), checker.body[piece]


@pytest.mark.parametrize("link", ["left_upper_arm_link", "left_forearm_link"])
def test_the_pieces_hold_the_whole_mesh_and_stand_off_it_far_less_than_its_hull(cell, link):
    path, scale = _mesh_of(cell, link)
    vertices, faces = dec.scaled_mesh(path, scale)
    pieces = dec.link_pieces(path, scale, cell.config.hull_standoff)
    triangles = vertices[faces]
    surface = np.concatenate([vertices, triangles.mean(axis=1), (triangles + np.roll(triangles, 1, axis=1)).reshape(-1, 3) / 2])
    outside = np.stack([dec._plane_distance(p, surface) for p in pieces]).min(axis=0)
    assert outside.max() <= 1e-9  # corners, edge midpoints and centroids: the clearance is kept from the link itself
    hull = float(dec.standoff_entry(path, scale)["hull_standoff_m"])
    assert hull > 0.03
    assert dec.pieces_standoff(list(pieces), vertices, faces, samples=150) < hull / 2.5


def test_a_point_inside_the_hull_but_clear_of_the_mesh_is_clear_of_the_pieces(cell):
    """Where the hull stands furthest off the upper arm, a cable 2.4 cm thick (its radius and clearance) overlaps the
    hull and not the pieces: there the cell's clearance, not the hull, decides."""
    path, scale = _mesh_of(cell, "left_upper_arm_link")
    vertices, faces = dec.scaled_mesh(path, scale)
    corners = dec._hull_triangles(vertices).reshape(-1, 3)
    points, _ = dec.sample_surface_even(corners, np.arange(len(corners)).reshape(-1, 3), 400, 0)
    bvh, hull, origin = mesh_bvh(vertices, faces), hull_of(vertices), coal.Transform3s()
    far = max(points, key=lambda p: dec._distance(bvh, origin, coal.Sphere(1e-9), coal.Transform3s(np.eye(3), p)))
    thick = coal.Sphere(cell.config.cable_radius + cell.config.cable_clearance)
    at = coal.Transform3s(np.eye(3), far)
    assert dec._distance(bvh, origin, coal.Sphere(1e-9), at) > thick.radius  # the mesh is clear of it
    assert dec._distance(hull, origin, thick, at) < 0.0  # the hull is not
    pieces = [hull_of(p) for p in dec.link_pieces(path, scale, cell.config.hull_standoff)]
    assert min(dec._distance(p, origin, thick, at) for p in pieces) > 0.0


def test_the_shipped_pieces_are_what_coacd_computes():
    """The package's pieces of the UR3's forearm are CoACD's for its settings (seeded): computed again, the same."""
    cell = tp.WorkCell.from_file()
    path, scale = _mesh_of(cell, "left_forearm_link")
    shipped = dec._shipped()[f"pieces-{dec.mesh_key(path, scale)}"]
    if str(shipped["coacd_version"]) != importlib.metadata.version("coacd"):
        pytest.skip(f"the shipped pieces come from CoACD {shipped['coacd_version']}")
    computed = dec.pieces_entry(path, scale)
    assert computed.keys() == shipped.keys()
    for name in computed:
        np.testing.assert_array_equal(computed[name], shipped[name])


def test_the_replay_meets_a_decomposed_links_pieces_and_not_its_mesh(cell):
    cm = build(cell, tp.task_for_goals([1]).start, cell.robot.joint_names)
    m = cm.model
    body = m.body("left_upper_arm_link").id
    geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == body]
    pieces = dec.link_pieces(*_mesh_of(cell, "left_upper_arm_link"), cell.config.hull_standoff)
    assert [m.geom_contype[g] for g in geoms] == [ROBOT] * len(pieces)  # its own mesh is gone
    assert sorted(m.mesh_vertnum[m.geom_dataid[g]] for g in geoms) == sorted(len(p) for p in pieces)
    (obj,) = [
        o for o in cell.robot.build_geometry().geometryObjects if cell.robot.model.frames[o.parentFrame].name == "left_upper_arm_link"
    ]
    for g in geoms:  # each piece where the planner has it, in the link's frame
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, m.geom_quat[g])
        a, n = m.mesh_vertadr[m.geom_dataid[g]], m.mesh_vertnum[m.geom_dataid[g]]
        mine = m.mesh_vert[a : a + n] @ R.reshape(3, 3).T + m.geom_pos[g]
        placed = [p @ obj.placement.rotation.T + obj.placement.translation for p in pieces if len(p) == n]
        near = min(np.abs(p[:, None] - mine[None]).max(axis=2).min(axis=1).max() for p in placed)
        assert near < 1e-5
    wrist = [g for g in range(m.ngeom) if m.geom_bodyid[g] == m.body("left_wrist_1_link").id]
    assert [m.geom_contype[g] for g in wrist] == [ROBOT]  # a hull near its mesh stays


def test_a_new_meshs_pieces_are_computed_once_and_kept_across_code_changes(tmp_path, monkeypatch):
    """An L-shaped link (its hull 3.5 cm off the inner corner) outside the shipped set: CoACD cuts it at the first
    build, the pieces hold its surface, and the entry sits in a folder no code change makes stale."""
    import trimesh

    from tetherplan.files import cache

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    arm = trimesh.transformations.translation_matrix([0.075, 0.075, 0])
    ell = trimesh.util.concatenate([trimesh.creation.box([0.2, 0.05, 0.05]), trimesh.creation.box([0.05, 0.2, 0.05], arm)])
    path = tmp_path / "ell.stl"
    ell.export(path)
    pieces = dec.link_pieces(str(path), np.ones(3), 0.01)
    assert 2 <= len(pieces) <= dec.COACD["max_convex_hull"]
    vertices, faces = dec.scaled_mesh(str(path), np.ones(3))
    centroids = vertices[faces].mean(axis=1)
    assert np.stack([dec._plane_distance(p, centroids) for p in pieces]).min(axis=0).max() <= 1e-9
    found = cache.entries()
    assert {e.path.parent.name for e in found} == {"decomposition-standoff", "decomposition-pieces"}
    assert all(e.code == f"{cache.LASTING}decompositions-{dec.METHOD}" and not e.stale for e in found)
    assert dec.link_pieces(str(path), np.ones(3), 0.01)[0].tobytes() == pieces[0].tobytes()  # read back, the same


def test_a_sampled_srdf_reads_the_hulls_not_the_pieces(cell):
    """Links meet each other as hulls, so the pairs a cell without an SRDF disables are the hulls' alone: a piece pair
    that never meets says nothing of the hulls'."""
    import dataclasses

    from tetherplan.cell.srdf import sample_disabled_pairs

    hulls_only = tp.WorkCell(dataclasses.replace(cell.config, hull_standoff=1e9))
    assert not hulls_only.collision.pieces
    assert sample_disabled_pairs(cell.collision, samples=300) == sample_disabled_pairs(hulls_only.collision, samples=300)
