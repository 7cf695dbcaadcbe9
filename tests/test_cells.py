"""A cell is data: a third cell written from docs/config.md's walk-through (two example-robot-data
UR5 arms on a bench, a cell tetherplan ships no file for) plans and passes ``check``; obstacles
block the arms, the tool and the cable; the dual UR3 composed from two ``ur3_robot.urdf`` is the
model release 0.8 shipped as one URDF; and bad cell input ends in one line naming the key."""

import json
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
import yaml

import tetherplan as tp
from cells import cell_data, write_cell
from tetherplan.cell.config import load_cell
from tetherplan.errors import ConfigError, PoseCollision

UR5 = "package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
UR_JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]


def ur5_arm(y: float, pan_deg: float) -> dict:
    return {
        "urdf": UR5,
        "mount": {"xyz": [0.0, y, 0.80]},
        "joints": UR_JOINTS,
        "flange": "tool0",
        "base": "base",
        "ik": "ur5",
        "home_deg": [pan_deg, -90, 90, -90, -90, 0],
    }


def ur5_cell() -> dict:
    """Two UR5s bolted upright on a bench 70 cm apart, a table in front, the balancer above it."""
    return {
        "robot": {"arms": {"left": ur5_arm(0.35, 60), "right": ur5_arm(-0.35, -60)}},
        "gripper": {
            "stroke_m": 0.085,
            "palm": {"size_m": [0.065, 0.095, 0.10], "xyz_m": [0.0, 0.0, 0.05]},
            "finger": {"size_m": [0.022, 0.012, 0.06], "z_m": 0.13},
            "tcp_z_m": 0.15,
        },
        "table": {"top_z_m": 0.78, "x_m": [0.25, 1.0], "y_m": [-0.7, 0.7], "thickness_m": 0.05},
        "tool": {
            "mesh": "package://tetherplan/data/tool.stl",
            "collision_parts": ["package://tetherplan/data/tool_body.stl", "package://tetherplan/data/tool_handle.stl"],
            "mass_kg": 0.8,
        },
        "balancer": {"anchor_m": [0.6, 0.0, 1.9], "min_extension_m": 0.3, "max_extension_m": 1.4, "tension_n": 10.0},
        "cable": {"radius_m": 0.004, "exempt_m": 0.03},
    }


UR5_TASK = {
    "name": "ur5_pair",
    "start": {"xyz": [0.45, 0.25, 1.00], "rpy_deg": [0, 0, -90]},
    "goals": [{"xyz": [0.45, -0.25, 1.00], "rpy_deg": [0, 0, 0]}],
    "handovers": [{"xyz": [0.50, 0.0, 1.10], "rpy_deg": rpy} for rpy in ([0, 0, 0], [0, 0, 90], [0, 90, 0])],
    "pick_arm": "left",
    "place_arm": "right",
}


def cli(*args):
    return subprocess.run([sys.executable, "-m", "tetherplan.cli", *args], capture_output=True, text=True)


def one_line_error(result, *needles):
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tetherplan: error: "), result.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]
    assert "Traceback" not in result.stderr


def test_a_cell_of_two_ur5_arms_plans_and_passes_check(tmp_path):
    cell_path = write_cell(tmp_path, ur5_cell())
    task = tmp_path / "task.yaml"
    task.write_text(yaml.safe_dump({**UR5_TASK, "cell": str(cell_path)}))
    out = tmp_path / "plan.json"
    result = cli("plan", "--task", str(task), "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert "success" in result.stdout
    plan = json.loads(out.read_text())
    assert plan["joint_names"][:2] == ["left_shoulder_pan_joint", "left_shoulder_lift_joint"] and len(plan["joint_names"]) == 12
    assert plan["cell"]["path"] == str(cell_path.resolve())
    checked = cli("check", str(out))
    assert checked.returncode == 0, checked.stdout + checked.stderr
    assert "0 waypoints" in checked.stdout and "agrees" in checked.stdout


def test_a_ur5_cell_has_the_ur5s_kinematics_and_a_sampled_srdf(tmp_path):
    cell = tp.WorkCell(load_cell(write_cell(tmp_path, ur5_cell())))
    robot = cell.robot
    ur5 = pin.buildModelFromUrdf(str(robot.config.arms["left"].urdf))
    q = np.deg2rad([10, -70, 80, -100, -80, 30])
    data = ur5.createData()
    pin.framesForwardKinematics(ur5, data, q)
    tool0 = data.oMf[ur5.getFrameId("tool0")].homogeneous
    mount = np.eye(4)
    mount[:3, 3] = [0.0, 0.35, 0.80]
    flange = robot.frame_pose(robot.with_arm(robot.q_home, "left", q)[0], robot.arms["left"].tool0_frame)
    np.testing.assert_allclose(flange, mount @ tool0, atol=1e-12)
    # No SRDF in the cell file: the pairs were sampled; an arm's neighbouring links are among them,
    # a pair across the two arms never is.
    disabled = cell.collision.disabled
    assert frozenset(("left_upper_arm_link", "left_forearm_link")) in disabled
    assert not any({name.split("_")[0] for name in pair} == {"left", "right"} for pair in disabled)


def test_the_composed_dual_ur3_is_release_08s_one_urdf_model(cell):
    """Every joint placement and collision body of the composed cell, against the numbers of the URDF
    release 0.8 generated (its mounts as the cell file gives them)."""
    robot = cell.robot
    assert robot.nq == 12 and robot.joint_names[6] == "right_shoulder_pan_joint"
    names = [o.name for o in robot.build_geometry().geometryObjects]  # release 0.8's bodies and the balancer's housing
    assert names[:4] == ["balancer_housing_0", "frame_post_0", "frame_torso_0", "left_base_link_0"] and len(names) == 25
    # The left mount: Rx(-135 deg) at (0, 0.2585, 1.6105), as release 0.8's urdf/dual_ur3.urdf wrote it.
    mount = robot.model.jointPlacements[1]
    base_to_shoulder = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.1519]))
    expected = pin.SE3(pin.rpy.rpyToMatrix(np.deg2rad(-135), 0, 0), np.array([0.0, 0.2585, 1.6105])) * base_to_shoulder
    np.testing.assert_allclose(mount.homogeneous, expected.homogeneous, atol=1e-12)


# -- obstacles ------------------------------------------------------------------------------------


def with_obstacles(*obstacles):
    data = cell_data()
    data["obstacles"] = data.get("obstacles", []) + list(obstacles)
    return data


def test_an_obstacle_blocks_the_arms_the_tool_and_the_cable(tmp_path, cell):
    # A ball where the tool rests at the start, a pillar across goal 3's cable, a post in the right arm's way home.
    ball = {"name": "ball", "type": "sphere", "radius_m": 0.03, "pose": {"xyz": [0.30, 0.15, 1.20]}}
    pillar = {"name": "pillar", "type": "cylinder", "radius_m": 0.03, "length_m": 0.2, "pose": {"xyz": [0.35, -0.10, 1.61]}}
    obstructed = tp.WorkCell(load_cell(write_cell(tmp_path, with_obstacles(ball, pillar))))
    assert {"ball", "pillar"} <= set(obstructed.collision.body.values()) and obstructed.collision.owner.get("pillar") is None
    with pytest.raises(PoseCollision, match=r"start: the tool there collides with ball"):
        tp.plan_task(tp.task_for_goals([1]), "proposed", 0, None, obstructed)
    moved = tp.WorkCell(load_cell(write_cell(tmp_path, with_obstacles(pillar), "pillar.yaml")))
    with pytest.raises(PoseCollision, match=r"goal3: the cable there collides with pillar"):
        tp.plan_task(tp.task_for_goals([3]), "proposed", 0, None, moved)
    # An arm at home inside an obstacle: the arm's link and the obstacle are named.
    post = {
        "name": "post",
        "type": "box",
        "size_m": [0.1, 0.1, 0.1],
        "pose": {"xyz": cell.robot.tcp_pose(cell.robot.q_home, "right")[:3, 3].tolist()},
    }
    blocked = tp.WorkCell(load_cell(write_cell(tmp_path, with_obstacles(post), "post.yaml")))
    assert not blocked.is_free(blocked.robot.q_home) and cell.is_free(cell.robot.q_home)


def test_obstacles_are_in_the_viewer_and_the_mujoco_model(tmp_path):
    from tetherplan.physics.model import build

    box = {"name": "crate", "type": "box", "size_m": [0.1, 0.2, 0.1], "pose": {"xyz": [0.6, -0.3, 1.08], "rpy_deg": [0, 0, 30]}}
    mesh = {"name": "fixture", "type": "mesh", "file": "package://tetherplan/data/tool_body.stl", "pose": {"xyz": [0.7, 0.3, 1.1]}}
    obstructed = tp.WorkCell(load_cell(write_cell(tmp_path, with_obstacles(box, mesh))))
    visual = obstructed.robot.build_geometry(pin.GeometryType.VISUAL)
    crate = next(o for o in visual.geometryObjects if o.name.startswith("crate"))
    np.testing.assert_allclose(crate.placement.translation, [0.6, -0.3, 1.08], atol=1e-12)
    start = np.eye(4)
    start[:3, 3] = [0.30, 0.15, 1.25]
    cm = build(obstructed, start, obstructed.robot.joint_names)
    geoms = {cm.model.body(cm.model.geom_bodyid[g]).name for g in range(cm.model.ngeom)}
    assert {"crate", "fixture"} <= geoms


# -- bad cell input ------------------------------------------------------------------------------

ARM = ("robot", "arms", "left")


def at(data, keys):
    for k in keys:
        data = data[k]
    return data


BAD_CELLS = {
    "missing arm urdf": (lambda d: at(d, ARM).update(urdf="/nowhere/arm.urdf"), "robot.arms.left.urdf: file not found"),
    "missing flange frame": (lambda d: at(d, ARM).update(flange="tool9"), "robot.arms.left.flange: the robot has no link 'left_tool9'"),
    "missing joint": (
        lambda d: at(d, ARM)["joints"].__setitem__(2, "knee_joint"),
        "robot.arms.left.joints: the URDF has no joint 'left_knee_joint'",
    ),
    "missing obstacle mesh": (
        lambda d: d["obstacles"].append({"name": "m", "type": "mesh", "file": "nowhere.stl", "pose": {"xyz": [1, 1, 1]}}),
        "obstacles.2.file: file not found",
    ),
    "home of five joints": (lambda d: at(d, ARM).update(home_deg=[0, 0, 0, 0, 0]), "robot.arms.left.home_deg: 5 values for 6 joints"),
    "limits of seven joints": (
        lambda d: at(d, ARM)["joint_limits_deg"].update(lower=[-1] * 7),
        "robot.arms.left.joint_limits_deg.lower: 7 values for 6 joints",
    ),
    "closed-form ik without its frame": (
        lambda d: at(d, ARM).pop("base"),
        "robot.arms.left.base: the closed-form ur3 solver needs the frame",
    ),
    "unknown ik": (lambda d: at(d, ARM).update(ik="kdl"), "robot.arms.left.ik"),
    "obstacle of an unknown type": (
        lambda d: d["obstacles"].append({"name": "c", "type": "cone", "pose": {"xyz": [1, 1, 1]}}),
        "obstacles.2.type: 'cone' is not one of",
    ),
    "cylinder given a size": (
        lambda d: d["obstacles"].append({"name": "c", "type": "cylinder", "size_m": [1, 1, 1], "pose": {"xyz": [1, 1, 1]}}),
        "obstacles.2.size_m: a cylinder takes radius_m, length_m",
    ),
    "obstacle named like a link": (
        lambda d: d["obstacles"].append({"name": "left_tool0", "type": "sphere", "radius_m": 0.1, "pose": {"xyz": [1, 1, 1]}}),
        "obstacles.2.name: the robot has another link named 'left_tool0'",
    ),
    "two obstacles of one name": (
        lambda d: d["obstacles"].append(dict(d["obstacles"][0])),
        "obstacles.2.name: 'frame_torso' names two obstacles",
    ),
    "gripper half given": (lambda d: d["gripper"].pop("finger"), "gripper.finger: give palm, finger and tcp_z_m together"),
    "a mix of composed and one urdf": (
        lambda d: d["robot"]["arms"]["right"].pop("urdf"),
        "robot.arms.right.urdf: give a URDF for both arms",
    ),
    "seven velocities for six joints": (
        lambda d: d["motion"].update(velocity_deg_s=[100] * 7),
        "motion.velocity_deg_s: 7 values for arms of 6 joints",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_CELLS))
def test_bad_cell_input_is_one_line_naming_the_key(tmp_path, case):
    mutate, message = BAD_CELLS[case]
    data = cell_data()
    mutate(data)
    path = write_cell(tmp_path, data)
    with pytest.raises(ConfigError) as err:
        tp.WorkCell(load_cell(path))
    assert message in str(err.value) and str(path) in str(err.value)


def test_a_bad_cell_ends_the_cli_in_one_line(tmp_path):
    data = cell_data()
    at(data, ARM).update(home_deg=[0, 0, 0, 0, 0])
    path = write_cell(tmp_path, data)
    one_line_error(cli("plan", "--goal", "3", "--cell", str(path), "--out", str(tmp_path / "p.json")), "robot.arms.left.home_deg")
    assert not (tmp_path / "p.json").exists()


def one_urdf_cell(tmp_path, mutate_urdf=None) -> dict:
    """The dual UR3 as one URDF file (scripts/gen_urdf.py's output) and the arms named in it."""
    from tetherplan.cell.compose import cell_urdf

    text = cell_urdf(load_cell())
    if mutate_urdf:
        text = mutate_urdf(text)
    urdf = tmp_path / "dual.urdf"
    urdf.write_text(text)
    data = cell_data()
    data["robot"]["urdf"] = str(urdf)
    data.pop("obstacles")  # they are in the URDF already
    data["robot"]["remove_links"] = ["balancer_housing"]  # so is the housing, which the cell adds again
    for arm, config in data["robot"]["arms"].items():
        config.pop("urdf")
        config.pop("mount")
        config["joints"] = [f"{arm}_{j}" for j in config["joints"]]
        config["flange"], config["base"] = f"{arm}_tool0", f"{arm}_base"
    data["gripper"] = {k: data["gripper"][k] for k in ("stroke_m", "close_s", "open_s")}  # the URDF has the boxes
    return data


def test_a_one_urdf_cell_is_the_composed_cell(tmp_path, cell):
    one = tp.WorkCell(load_cell(write_cell(tmp_path, one_urdf_cell(tmp_path))))
    assert one.robot.joint_names == cell.robot.joint_names
    for a, b in zip(one.robot.model.jointPlacements, cell.robot.model.jointPlacements):
        np.testing.assert_allclose(a.homogeneous, b.homogeneous, atol=1e-15)


def test_two_arms_with_the_same_joint_names_are_refused(tmp_path):
    data = one_urdf_cell(tmp_path)
    data["robot"]["arms"]["right"]["joints"] = data["robot"]["arms"]["left"]["joints"]
    with pytest.raises(ConfigError, match=r"robot\.arms\.right\.joints: 'left_shoulder_pan_joint' is also a joint of the left arm"):
        load_cell(write_cell(tmp_path, data))


def test_a_head_joint_in_no_arm_is_locked(tmp_path):
    """A moving joint the arms do not own (a head pan) is held at robot.fixed_joints."""

    def add_head(text):
        head = (
            '<link name="head"><collision><geometry><sphere radius="0.1"/></geometry></collision></link>'
            '<joint name="head_pan" type="revolute"><origin xyz="0 0 1.9"/><parent link="world"/><child link="head"/>'
            '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
        )
        return text.replace("</robot>", head)

    data = one_urdf_cell(tmp_path, add_head)
    data["robot"]["fixed_joints"] = {"head_pan": 30}
    robot = tp.WorkCell(load_cell(write_cell(tmp_path, data))).robot
    assert robot.nq == 12 and "head_pan" not in robot.joint_names
    data["robot"]["fixed_joints"] = {"head_tilt": 30}
    with pytest.raises(ConfigError, match=r"robot\.fixed_joints\.head_tilt: the URDF has no such moving joint"):
        tp.WorkCell(load_cell(write_cell(tmp_path, data)))


# -- grasps from a file -----------------------------------------------------------------------------


def grasp_file(tmp_path, grasps, name="grasps.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump({"grasps": [{"tcp_T_tool": g.tcp_T_tool.tolist(), "width_m": float(g.width)} for g in grasps]}))
    return path


def test_a_cell_plans_with_the_grasps_of_its_grasp_file(tmp_path, cell):
    from tetherplan.regrasp.grasps import load_grasps

    sampled = load_grasps(cell)
    data = cell_data()
    data["grasps"] = str(grasp_file(tmp_path, sampled[::2]))
    own = tp.WorkCell(load_cell(write_cell(tmp_path, data)))
    read = load_grasps(own)
    assert len(read) == len(sampled[::2])
    np.testing.assert_allclose(read[3].tcp_T_tool, sampled[6].tcp_T_tool, atol=1e-15)
    plan = tp.plan_task(tp.task_for_goals([1]), "proposed", 0, None, own)
    assert plan.status == "success"
    used = {tuple(np.round(s.tcp_T_tool, 9).ravel()) for s in plan.segments if s.tcp_T_tool is not None}
    assert used <= {tuple(np.round(g.tcp_T_tool, 9).ravel()) for g in read}


@pytest.mark.parametrize(
    "bad,message",
    [
        (lambda T: T.__setitem__((0, 0), 2.0), "grasps.0.tcp_T_tool: not a rigid transform"),
        (lambda T: T.__setitem__((3, 2), 1.0), "grasps.0.tcp_T_tool: not a rigid transform"),
        (lambda T: T.__setitem__(slice(None, 3), np.diag([-1.0, 1.0, 1.0, 1.0])[:3]), "grasps.0.tcp_T_tool: not a rigid transform"),
    ],
)
def test_a_grasp_file_with_a_non_rigid_transform_is_refused(tmp_path, cell, bad, message):
    from tetherplan.regrasp.grasps import Grasp, load_grasps

    T = np.eye(4)
    bad(T)
    data = cell_data()
    data["grasps"] = str(grasp_file(tmp_path, [Grasp(T, 0.03)]))
    path = write_cell(tmp_path, data)
    with pytest.raises(ConfigError, match=message):
        load_grasps(tp.WorkCell(load_cell(path)))
    one_line_error(cli("plan", "--goal", "1", "--cell", str(path), "--out", str(tmp_path / "p.json")), "grasps.yaml: grasps.0.tcp_T_tool")


def test_a_grasp_wider_than_the_stroke_is_refused(tmp_path, cell):
    from tetherplan.regrasp.grasps import Grasp, load_grasps

    data = cell_data()
    data["grasps"] = str(grasp_file(tmp_path, [Grasp(np.eye(4), 0.08)]))
    with pytest.raises(
        ConfigError, match=r"grasps\.0\.width_m: 0\.08 m needs the jaws to close to it and open to 0\.09 m; the gripper spans 0–0\.085 m"
    ):
        load_grasps(tp.WorkCell(load_cell(write_cell(tmp_path, data))))


def test_a_one_urdf_cell_without_gripper_boxes_must_have_them_in_its_urdf(tmp_path):
    from tetherplan.cell.compose import cell_urdf

    data = one_urdf_cell(tmp_path, lambda t: t)
    text = (
        cell_urdf(load_cell())
        .replace('name="left_finger_b"', 'name="left_claw_b"')
        .replace('child link="left_finger_b"', 'child link="left_claw_b"')
    )
    (tmp_path / "dual.urdf").write_text(text)
    with pytest.raises(ConfigError, match=r"gripper: the robot has no box link 'left_finger_b'"):
        tp.WorkCell(load_cell(write_cell(tmp_path, data)))


def test_a_plan_is_refused_in_a_cell_of_other_joints(tmp_path):
    plan = tmp_path / "ur5.json"
    cell_path = write_cell(tmp_path, ur5_cell(), "ur5.yaml")
    task = tmp_path / "task.yaml"
    task.write_text(yaml.safe_dump({**UR5_TASK, "cell": str(cell_path)}))
    assert cli("plan", "--task", str(task), "--out", str(plan)).returncode == 0
    baxter = str(load_cell().source.parent / "baxter.yaml")
    one_line_error(cli("check", str(plan), "--cell", baxter), "made for 12 joints (left_shoulder_pan_joint …)", "has 14 (left_s0 …)")


def test_baxter_plans_checks_and_exports(tmp_path):
    """The shipped Baxter cell: its 7-joint arms on the numeric IK, one URDF with the head held and
    the stock fingers replaced by boxes; benchmark 3 of its own poses plans and passes check; URScript
    is refused for its arms."""
    baxter = str(load_cell().source.parent / "baxter.yaml")
    out = tmp_path / "baxter.json"
    result = cli("plan", "--cell", baxter, "--goal", "3", "--out", str(out))
    assert result.returncode == 0 and "success" in result.stdout, result.stdout + result.stderr
    plan = json.loads(out.read_text())
    assert len(plan["joint_names"]) == 14 and plan["joint_names"][7] == "right_s0"
    assert len(plan["segments"][0]["waypoints"][0]["q_left"]) == 7
    checked = cli("check", str(out))
    assert checked.returncode == 0 and "0 findings" in checked.stdout, checked.stdout + checked.stderr
    assert cli("export", str(out), "--format", "csv", "--out", str(tmp_path / "b.csv")).returncode == 0
    header = (tmp_path / "b.csv").read_text().splitlines()[0].split(",")
    assert header[1] == "left_s0" and len(header) == 1 + 14 + 2
    one_line_error(cli("export", str(out), "--format", "urscript", "--out", str(tmp_path / "b.script")), "not a Universal Robots arm")
    assert not list(tmp_path.glob("b*.script"))


STOCK = load_cell().source.parent / "baxter_stock_grippers.yaml"


def test_baxters_stock_fingers_slide_with_the_opening_and_plan(tmp_path):
    """The URDF's own fingers (gripper.finger_joints): at every opening the paddle tips stand that far apart
    across the flange's y, both fingers and tips may touch the tool they hold, the replay weighs none of the
    gripper, and benchmark 1 plans and passes check."""
    from tetherplan.cell.query import CollisionQuery
    from tetherplan.physics.model import build

    cell = tp.WorkCell(load_cell(STOCK))
    body = cell.collision.body
    for arm, p in (("left", "l"), ("right", "r")):
        assert cell.collision.finger_bodies[arm] == {f"{p}_gripper_{s}_finger{tip}" for s in "lr" for tip in ("", "_tip")}
        flange = pin.SE3(cell.robot.model.frames[cell.robot.arms[arm].tool0_frame].placement)
        at_stroke = cell.prepare(CollisionQuery(openings={arm: 0.048})).geom
        for opening in (0.016, 0.03, 0.048):
            geom = cell.prepare(CollisionQuery(openings={arm: opening})).geom
            for g in (g for g in range(geom.ngeoms) if body.get(g) in cell.collision.finger_bodies[arm]):
                moved = (flange.inverse() * geom.geometryObjects[g].placement).translation
                opened = (flange.inverse() * at_stroke.geometryObjects[g].placement).translation
                assert np.abs(moved - opened) == pytest.approx([0.0, (0.048 - opening) / 2, 0.0], abs=1e-12)  # each half the change
                if body[g].endswith("_tip"):  # paddle tips (boxes) on the left, half-round ones (cylinders along z) on the right
                    shape = geom.geometryObjects[g].geometry
                    half = shape.halfSide[1] if arm == "left" else shape.radius
                    assert abs(moved[1]) - half == pytest.approx(opening / 2, abs=1e-9)
    cm = build(cell, tp.task_for_goals([1], STOCK).start, cell.robot.joint_names)
    assert all(cm.model.body(f"l_gripper_{s}_finger").mass[0] < 1e-6 for s in "lr")
    out = tmp_path / "stock.json"
    result = cli("plan", "--cell", str(STOCK), "--goal", "1", "--out", str(out))
    assert result.returncode == 0 and "success" in result.stdout, result.stdout + result.stderr
    checked = cli("check", str(out))
    assert checked.returncode == 0 and "0 findings" in checked.stdout, checked.stdout + checked.stderr


FINGERS = ("gripper", "finger_joints", "left")
BAD_FINGERS = {
    "a finger joint the urdf lacks": (
        lambda d: at(d, FINGERS).update(l_gripper_x_joint=1),
        "gripper.finger_joints.left.l_gripper_x_joint: the URDF has no prismatic joint of that name",
    ),
    "a revolute finger joint": (
        lambda d: at(d, FINGERS).update(left_w2=1),
        "gripper.finger_joints.left.left_w2: the URDF has no prismatic joint",
    ),
    "the other arm's finger": (
        lambda d: at(d, FINGERS).update(r_gripper_l_finger_joint=1),
        "gripper.finger_joints.left.r_gripper_l_finger_joint: the joint does not hang from the left arm's flange 'left_hand_link'",
    ),
    "a stroke beyond the finger's travel": (
        lambda d: d["gripper"].update(stroke_m=0.07),
        "gripper.finger_joints.left.l_gripper_l_finger_joint: the gripper's range (gripper.min_opening_m to gripper.stroke_m) "
        "puts the joint at 0.027 m, outside its limits 0–0.020833 m",
    ),
    "a zero opening that is a word": (
        lambda d: d["gripper"].update(zero_opening_m="wide"),
        "gripper.zero_opening_m: 'wide' is not of type",
    ),
    "a zero opening for one arm": (lambda d: d["gripper"].update(zero_opening_m={"left": 0.016}), "'right' is a required property"),
    "a mimic gain against the urdf's multiplier": (
        lambda d: at(d, FINGERS).update(l_gripper_r_finger_joint=-2),
        "gripper.finger_joints.left.l_gripper_r_finger_joint: the URDF makes it follow 'l_gripper_l_finger_joint' × -1",
    ),
    "a mimic follower without its leader": (
        lambda d: (at(d, FINGERS).pop("l_gripper_l_finger_joint"), at(d, FINGERS).update(l_gripper_r_finger_joint=-2)),
        "gripper.finger_joints.left.l_gripper_r_finger_joint: the URDF makes it follow 'l_gripper_l_finger_joint'; list that joint too",
    ),
    "a mimic finger left out": (
        lambda d: (at(d, FINGERS).pop("l_gripper_r_finger_joint"), at(d, FINGERS).update(l_gripper_l_finger_joint=2)),
        "gripper.finger_joints.left: 'l_gripper_r_finger_joint' mimics finger joint 'l_gripper_l_finger_joint'; list it too",
    ),
    "a gain of zero": (lambda d: at(d, FINGERS).update(l_gripper_l_finger_joint=0), "l_gripper_l_finger_joint: 0 does not move the jaws"),
    "finger joints without their zero": (lambda d: d["gripper"].pop("zero_opening_m"), "gripper.zero_opening_m: give the jaws' gap"),
    "a zero without finger joints": (
        lambda d: d["gripper"].pop("finger_joints"),
        "gripper.zero_opening_m: only with gripper.finger_joints",
    ),
    "finger joints without the grasps' boxes": (
        lambda d: [d["gripper"].pop(k) for k in ("palm", "finger", "tcp_z_m")],
        "gripper.palm: give palm, finger and tcp_z_m with gripper.finger_joints",
    ),
}


def test_a_finger_gain_that_closes_as_it_opens_is_refused(tmp_path):
    """Baxter's fingers with symmetric travel (their limits then let a swapped sign through): the collision
    model's own check names the finger that would close as the gripper opens."""
    from tetherplan.cell.parts import package_share_dir

    urdf = package_share_dir() / "example-robot-data/robots/baxter_description/urdf/baxter.urdf"
    symmetric = urdf.read_text().replace('lower="0.0" upper="0.020833"', 'lower="-0.020833" upper="0.020833"')
    symmetric = symmetric.replace('lower="-0.020833" upper="0.0"', 'lower="-0.020833" upper="0.020833"')
    (tmp_path / "baxter.urdf").write_text(symmetric)
    data = cell_data(STOCK)
    data["robot"]["urdf"] = str(tmp_path / "baxter.urdf")
    at(data, FINGERS).update(l_gripper_l_finger_joint=-1, l_gripper_r_finger_joint=1)
    with pytest.raises(ConfigError) as err:
        tp.WorkCell(load_cell(write_cell(tmp_path, data)))
    assert "gripper.finger_joints.left.l_gripper_l_finger_joint: a gain of -1 moves this finger towards the jaw's centre" in str(err.value)


@pytest.mark.parametrize("case", sorted(BAD_FINGERS))
def test_bad_finger_joints_are_one_line_naming_the_key(tmp_path, case):
    mutate, message = BAD_FINGERS[case]
    data = cell_data(STOCK)
    mutate(data)
    path = write_cell(tmp_path, data)
    with pytest.raises(ConfigError) as err:
        tp.WorkCell(load_cell(path))
    assert message in str(err.value) and str(path) in str(err.value)


# -- how a plan ends ---------------------------------------------------------------------------------

NEXT_TO_THE_RIGHT_HOME = {"xyz": [0.198, -0.374, 1.279], "rpy_deg": [0, 0, 0]}  # its cable runs up through the right gripper at home


def end_task(tmp_path, end):
    task = tmp_path / f"{end}.yaml"
    task.write_text(
        yaml.safe_dump(
            {"name": end, "start": {"xyz": [0.30, 0.15, 1.25], "rpy_deg": [0, 0, -90]}, "goals": [NEXT_TO_THE_RIGHT_HOME], "end": end}
        )
    )
    return task


def test_a_goal_whose_cable_crosses_the_placing_arms_home_is_held_there(tmp_path):
    """end: home refuses the goal and names the cable and the gripper at home; end: hold plans it,
    the right arm keeping the tool at the goal (its last segment the approach, holding), and check passes."""
    one_line_error(
        cli("plan", "--task", str(end_task(tmp_path, "home")), "--out", str(tmp_path / "home.json")),
        # In contact only with the palm; the finger and wrist 3 are inside the cable's clearance, which the world may give.
        "goal1: the cable there collides with right_gripper_palm (59 mm deep), the arms at home",
    )
    out = tmp_path / "hold.json"
    result = cli("plan", "--task", str(end_task(tmp_path, "hold")), "--out", str(out))
    assert result.returncode == 0 and "success" in result.stdout, result.stdout + result.stderr
    plan = json.loads(out.read_text())
    assert plan["key_poses"][-2:] == ["goal1", "held"]
    last = plan["segments"][-1]
    assert (last["kind"], last["arm"], last["holding"]) == ("approach", "right", "right")
    pose = np.array(last["waypoints"][-1]["tool_pose"])
    np.testing.assert_allclose(pose[:3, 3], NEXT_TO_THE_RIGHT_HOME["xyz"], atol=1e-9)
    checked = cli("check", str(out))
    assert checked.returncode == 0 and "0 findings" in checked.stdout, checked.stdout + checked.stderr


def test_a_task_planned_in_another_cell_takes_that_cells_handovers(tmp_path):
    from tetherplan.cell.geometry import pose_from_dict
    from tetherplan.io.task_file import benchmark_poses, load_task

    baxter = load_cell().source.parent / "baxter.yaml"
    task_path = tmp_path / "t.yaml"
    task_path.write_text(yaml.safe_dump({"name": "t", "start": {"xyz": [0.70, 0.25, 0.04]}, "goals": [{"xyz": [0.70, -0.25, 0.04]}]}))
    own = benchmark_poses(load_cell(baxter).poses)["handovers"]
    task = load_task(task_path, baxter)
    assert task.cell == baxter and len(task.handovers) == len(own)
    np.testing.assert_allclose(task.handovers[0], pose_from_dict(own[0]))


def test_generated_tasks_of_another_cell_lie_in_its_benchmark_span(tmp_path):
    from tetherplan.bench.generate import MARGIN_M, generate_tasks

    cell = tp.WorkCell.from_file(load_cell().source.parent / "baxter.yaml")
    tasks = generate_tasks(cell, 6, seed=1)
    zs = [t["start"]["xyz"][2] for t in tasks] + [t["goals"][0]["xyz"][2] for t in tasks]
    assert all(0.04 - MARGIN_M <= z <= 0.09 + MARGIN_M for z in zs)  # Baxter's poses: z 0.04-0.09 m, far below the UR3's 1.15-1.40


def test_an_arm_urdf_of_your_own_package_finds_its_meshes(tmp_path):
    """An arm URDF in a ROS package layout (``package://my_arm/meshes/...``) and one with relative
    mesh paths load with every collision mesh: the cell resolves them against the file's folders."""
    import shutil

    from tetherplan.cell.parts import package_share_dir

    source = package_share_dir() / "example-robot-data" / "robots" / "ur_description"
    package = tmp_path / "my_arm"
    shutil.copytree(source / "meshes" / "ur5", package / "meshes" / "ur5")
    text = (source / "urdf" / "ur5_robot.urdf").read_text()
    (package / "urdf").mkdir()
    (package / "urdf" / "ur5.urdf").write_text(text.replace("package://example-robot-data/robots/ur_description/", "package://my_arm/"))
    (package / "urdf" / "ur5_relative.urdf").write_text(text.replace("package://example-robot-data/robots/ur_description/", "../"))
    reference = tp.WorkCell(load_cell(write_cell(tmp_path, ur5_cell(), "stock.yaml")))
    for name in ("ur5.urdf", "ur5_relative.urdf"):
        data = ur5_cell()
        for arm in data["robot"]["arms"].values():
            arm["urdf"] = str(package / "urdf" / name)
        cell = tp.WorkCell(load_cell(write_cell(tmp_path, data, f"{name}.yaml")))
        meshes = [o.meshPath for o in cell.robot.build_geometry().geometryObjects if o.meshPath.endswith((".stl", ".dae"))]
        assert meshes and all(str(package) in m for m in meshes)
        assert len(cell.collision.geom.geometryObjects) == len(reference.collision.geom.geometryObjects)


def test_an_arm_urdf_with_a_missing_mesh_is_one_line_naming_it(tmp_path):
    from tetherplan.cell.parts import package_share_dir

    source = package_share_dir() / "example-robot-data" / "robots" / "ur_description" / "urdf" / "ur3_robot.urdf"
    broken = tmp_path / "ur3_broken.urdf"
    broken.write_text(source.read_text().replace("collision/shoulder.stl", "collision/no_such_shoulder.stl", 1))
    data = cell_data()
    at(data, ARM)["urdf"] = str(broken)
    path = write_cell(tmp_path, data)
    one_line_error(cli("cell", "check", "--cell", str(path)), "a mesh of the robot cannot be read", "no_such_shoulder.stl")


def test_check_finds_a_plan_that_does_not_end_as_its_task_says(tmp_path):
    """check recomputes where the tool ends and how: at the last goal, released with the placing arm
    home (end: home) or still held (end: hold); a file whose task says otherwise has findings."""
    out = tmp_path / "p.json"
    assert cli("plan", "--goal", "1", "--out", str(out)).returncode == 0
    data = json.loads(out.read_text())
    held = {**data, "task": {**data["task"], "end": "hold"}}
    moved = {**data, "task": {**data["task"], "goals": [{"xyz": [0.30, -0.10, 1.25], "rpy_deg": [0, 0, 0]}]}}
    for name, text, needle in (
        ("held.json", held, "end: the task says hold, but the last segment (home, right) holds no tool"),
        ("moved.json", moved, "end: the tool ends [0.3, -0.15, 1.25] m, not at the last goal [0.3, -0.1, 1.25]"),
    ):
        (tmp_path / name).write_text(json.dumps(text))
        result = cli("check", str(tmp_path / name))
        assert result.returncode != 0 and needle in result.stdout, result.stdout + result.stderr
