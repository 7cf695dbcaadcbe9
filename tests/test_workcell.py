"""The dual-UR3 work cell: model, collision (arms, frame, table, tool, cable), kinematics."""

import numpy as np
import pinocchio as pin
import pytest

from conftest import down_pose
from tetherplan.cell.geometry import make_transform
from tetherplan.cell.ik import solve_ik, solve_ik_batch
from tetherplan.cell.meshes import centre_of_mass, face_normals, is_closed, load_mesh, ray_hits, sample_surface_even
from tetherplan.cell.query import CollisionQuery
from tetherplan.cell.srdf import read_disabled_pairs
from tetherplan.errors import ConfigError

# Tool hanging 5 cm below the TCP, z_t (the cable side) pointing up the approach axis.
TCP_T_TOOL = make_transform(np.diag([1.0, -1.0, -1.0]), [0.0, 0.0, 0.05])


def with_arm(cell, arm, q_arm):
    q = cell.robot.q_home.copy()
    q[cell.robot.arms[arm].q_slice] = q_arm
    return q


def first_ik(cell, arm, T):
    sols = cell.ik(arm, T)
    assert len(sols), f"no IK for {arm} at {T[:3, 3]}"
    return sols[0]


def test_model_has_twelve_joints(cell):
    assert cell.robot.model.nq == 12 and cell.robot.model.njoints == 13


def test_home_is_collision_free(cell):
    assert cell.is_free(cell.robot.q_home)


def test_both_arms_reach_table_centre_region(cell):
    """The UR3s' shared workspace: 25 cm above the table, between the arms."""
    points = [(x, y) for x in (0.3, 0.35) for y in (-0.05, 0.0, 0.05)] + [(0.4, 0.0)]
    for arm in ("left", "right"):
        for x, y in points:
            T = down_pose([x, y, cell.config.table_top_z + 0.25])
            free = [s for s in cell.ik(arm, T) if cell.is_free(with_arm(cell, arm, s))]
            assert free, f"{arm} cannot reach {(x, y)} collision-free"


def test_wrist_into_table_collides(cell):
    q = with_arm(cell, "left", first_ik(cell, "left", down_pose([0.35, 0.25, cell.config.table_top_z - 0.02])))
    assert not cell.is_free(q)


def test_arm_into_arm_collides(cell):
    T = down_pose([0.3, 0.0, cell.config.table_top_z + 0.25])
    q_left, q_right = first_ik(cell, "left", T), first_ik(cell, "right", T)
    assert cell.is_free(with_arm(cell, "left", q_left)) and cell.is_free(with_arm(cell, "right", q_right))
    assert not cell.is_free(cell.robot.full_q(q_left, q_right))


def test_cable_through_arm_collides(cell):
    """A tool resting in mid-air below the left gripper: only its cable touches the arm."""
    anchor = cell.anchor
    tcp = cell.robot.tcp_pose(cell.robot.q_home, "left")[:3, 3]
    p_c = anchor + 1.6 * (tcp - anchor)
    z = (anchor - p_c) / np.linalg.norm(anchor - p_c)
    x = np.cross([0.0, 1.0, 0.0], z)
    R = np.column_stack([x / np.linalg.norm(x), np.cross(z, x / np.linalg.norm(x)), z])
    world_T_tool = make_transform(R, p_c)
    with_cable = CollisionQuery(world_T_tool=world_T_tool)
    without = CollisionQuery(world_T_tool=world_T_tool, cable=False)
    assert cell.is_free(cell.robot.q_home, without)
    assert not cell.is_free(cell.robot.q_home, with_cable)


def test_held_tool_moves_with_tcp(cell, rng):
    query = CollisionQuery(holding="left", tcp_T_tool=TCP_T_TOOL, openings={"left": 0.03}, touching=frozenset({"left"}))
    prepared = cell.prepare(query)
    Q = np.tile(cell.robot.q_home, (20, 1))
    Q[:, :6] += rng.normal(0, 0.5, (20, 6))
    poses = prepared.tool_poses(Q)
    for q, world_T_tool in zip(Q, poses):
        np.testing.assert_allclose(world_T_tool, cell.robot.tcp_pose(q, "left") @ TCP_T_TOOL, atol=1e-9)
    # Just above the table the empty gripper is free, the held tool hits the table.
    q = with_arm(cell, "left", first_ik(cell, "left", down_pose([0.35, 0.25, cell.config.table_top_z + 0.12])))
    assert cell.is_free(q)
    assert not cell.is_free(q, query)


def test_cable_longer_than_balancer_is_invalid(cell):
    def resting(drop):
        world_T_tool = make_transform(np.eye(3), cell.anchor + [0.0, 0.0, -drop])
        return cell.prepare(CollisionQuery(world_T_tool=world_T_tool, cable=False))

    assert resting(cell.config.max_extension - 0.05).check(cell.robot.q_home[None])[0]
    assert not resting(cell.config.max_extension + 0.05).check(cell.robot.q_home[None])[0]
    assert not resting(cell.config.min_extension - 0.05).check(cell.robot.q_home[None])[0]


def test_batch_matches_single_state(cell, rng):
    prepared = cell.prepare(CollisionQuery())
    lo = np.concatenate([cell.robot.limits(a)[0] for a in ("left", "right")])
    hi = np.concatenate([cell.robot.limits(a)[1] for a in ("left", "right")])
    Q = rng.uniform(lo, hi, (200, 12))
    batch = prepared.check(Q)
    single = np.array([prepared.check(q[None])[0] for q in Q])
    assert 0 < batch.sum() < len(Q)
    np.testing.assert_array_equal(batch, single)


def test_batch_fk_matches_pinocchio(cell, rng):
    Q = rng.uniform(-np.pi, np.pi, (50, 12))
    for arm in ("left", "right"):
        batch = cell.robot.tcp_poses_batch(arm, cell.robot.arm_q(Q, arm))
        for q, T in zip(Q, batch):
            np.testing.assert_allclose(T, cell.robot.tcp_pose(q, arm), atol=1e-9)


def test_ik_round_trip_every_branch(cell, rng):
    checked = 0
    for arm in ("left", "right"):
        lo, hi = cell.robot.limits(arm)
        for _ in range(30):
            target = cell.robot.tcp_pose(with_arm(cell, arm, rng.uniform(lo, hi)), arm)
            sols = cell.ik(arm, target)
            assert len(sols) >= 1
            for s in sols:
                assert np.all(s >= lo) and np.all(s <= hi)
                T = cell.robot.tcp_pose(with_arm(cell, arm, s), arm)
                err = pin.log6(pin.SE3(target).actInv(pin.SE3(T))).vector
                assert np.abs(err[:3]).max() < 1e-9 and np.abs(err[3:]).max() < 1e-9
                checked += 1
            seed = cell.robot.arm_q(cell.robot.q_home, arm)
            dists = np.linalg.norm(sols - seed, axis=1)
            assert np.all(np.diff(dists) >= 0)
    assert checked > 100


@pytest.mark.parametrize("arm", ["left", "right"])
def test_the_urdf_chain_matches_ur_analytic_ik_and_pinocchio(cell, rng, arm):
    import ur_analytic_ik

    robot = cell.robot
    Q = rng.uniform(-np.pi, np.pi, (20, 6))
    poses = robot.tcp_poses_batch(arm, Q)
    for q, pose in zip(Q, poses):
        base_T_tool0 = ur_analytic_ik.ur3.forward_kinematics(*q)
        # The URDF's origins and ur-analytic-ik's DH constants differ by up to ~1.5e-11 m.
        np.testing.assert_allclose(pose, robot.world_T_base[arm] @ base_T_tool0 @ robot.tool0_T_tcp[arm], rtol=0, atol=1e-10)
        np.testing.assert_allclose(pose, robot.tcp_pose(robot.with_arm(robot.q_home, arm, q)[0], arm), rtol=0, atol=1e-12)


def test_srdf_never_disables_a_cross_arm_pair(cell):
    pairs = read_disabled_pairs(cell.config.srdf)
    assert pairs, "the SRDF disables nothing"
    for pair in pairs:
        a, b = sorted(pair)
        assert not (a.startswith("left_") and b.startswith("right_")), pair


def test_gripper_opening_moves_fingers(cell):
    closed = cell.prepare(CollisionQuery(openings={"left": 0.0}))
    opened = cell.prepare(CollisionQuery(openings={"left": 0.085}))
    gid = cell.collision.geom.getGeometryId("left_finger_a")
    dy = opened.geom.geometryObjects[gid].placement.translation - closed.geom.geometryObjects[gid].placement.translation
    assert np.linalg.norm(dy) == pytest.approx(0.085 / 2, abs=1e-9)


def test_a_batch_of_ik_poses_gives_each_poses_own_solutions(cell, rng):
    """Against the former one-pose-at-a-time code (tests/reference.py), bit for bit."""
    import reference

    lower, upper = cell.robot.limits("left")
    targets = cell.robot.tcp_poses_batch("left", rng.uniform(lower, upper, (40, 6)))
    seeds = rng.uniform(lower, upper, (40, 6))
    batch = solve_ik_batch(cell.robot, "left", targets, seeds)
    for T, seed, sols in zip(targets, seeds, batch):
        np.testing.assert_array_equal(sols, reference.solve_ik(cell.robot, "left", T, seed))
        np.testing.assert_array_equal(sols, solve_ik(cell.robot, "left", T, seed))
        assert len(sols) and np.all(np.linalg.norm(sols - seed, axis=1)[:-1] <= np.linalg.norm(sols - seed, axis=1)[1:])


def test_stl_meshes_read_without_trimesh_match_trimesh(cell, tmp_path):
    import trimesh

    for path in (cell.config.tool_mesh, *cell.config.tool_parts):
        vertices, faces = load_mesh(path)
        mesh = trimesh.load(path, force="mesh")
        assert len(faces) == len(mesh.faces) and len(vertices) == len(mesh.vertices)
        np.testing.assert_allclose(np.sort(vertices, axis=0), np.sort(mesh.vertices, axis=0), atol=1e-6)
        assert is_closed(faces) == mesh.is_watertight
        expected = mesh.center_mass if mesh.is_watertight else mesh.centroid
        np.testing.assert_allclose(centre_of_mass(vertices, faces), expected, atol=1e-9)
    ascii_path = tmp_path / "tool.stl"
    trimesh.load(cell.config.tool_mesh, force="mesh").export(ascii_path, file_type="stl_ascii")
    np.testing.assert_allclose(centre_of_mass(*load_mesh(ascii_path)), cell.tool_com, atol=1e-6)
    (tmp_path / "bad.stl").write_text("solid nothing here")
    with pytest.raises(ConfigError, match="bad.stl: not a readable STL mesh"):
        load_mesh(tmp_path / "bad.stl")


def test_an_open_surface_takes_its_area_centroid():
    vertices = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    faces = np.array([[0, 1, 2], [1, 3, 2]])
    assert not is_closed(faces)
    np.testing.assert_allclose(centre_of_mass(vertices, faces), [0.5, 0.5, 0.0])


def test_surface_sampling_is_trimeshs_without_trimesh(cell):
    """The grasp database samples the tool without importing trimesh (half a second), by trimesh's
    own algorithm: the same points and faces for the same seed."""
    import trimesh

    mesh = trimesh.load(cell.config.tool_mesh, force="mesh")
    vertices, faces = load_mesh(cell.config.tool_mesh)
    for count, seed in ((400, 0), (150, 7)):
        points, face = sample_surface_even(vertices, faces, count, seed)
        expected_points, expected_face = trimesh.sample.sample_surface_even(mesh, count, seed=seed)
        np.testing.assert_allclose(points, expected_points, atol=1e-12)
        np.testing.assert_array_equal(face, expected_face)
    normals, area = face_normals(vertices, faces)
    np.testing.assert_allclose(normals, mesh.face_normals, atol=1e-12)
    assert area.sum() == pytest.approx(mesh.area, rel=1e-12)


def test_ray_hits_are_trimeshs_crossings(cell, rng):
    """Every crossing of rays through the tool, against trimesh's ray caster."""
    import trimesh

    mesh = trimesh.load(cell.config.tool_mesh, force="mesh")
    vertices, faces = load_mesh(cell.config.tool_mesh)
    # From around the tool towards points inside its bounds: most rays cross it two or more times.
    low, high = mesh.bounds
    origins = low - 0.05 + rng.uniform(0, 1, (100, 3)) * (high - low + 0.1)
    directions = low + rng.uniform(0.3, 0.7, (100, 3)) * (high - low) - origins
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    ray, face, t = ray_hits(vertices, faces, origins, directions)
    points = origins[ray] + t[:, None] * directions[ray]
    ours = {(r, *np.round(p, 9)) for r, p in zip(ray, points)}
    locations, rays, _ = mesh.ray.intersects_location(origins, directions, multiple_hits=True)
    theirs = {(r, *np.round(p, 9)) for r, p in zip(rays, locations)}
    assert len(theirs) > 100 and ours == theirs
    # Bounded rays test only the triangles whose boxes meet them: the same hits, those within reach.
    near = ray_hits(vertices, faces, origins, directions, max_t=0.05)
    within = t <= 0.05
    assert 0 < within.sum() < len(t)
    for got, expected in zip(near, (ray[within], face[within], t[within])):
        np.testing.assert_array_equal(got, expected)
