"""Exports a ROS 2 user opens as they are: the recording (MCAP, ROS 2 encoding) read back with the mcap reader and its
ROS 2 decoder, the per-arm trajectories in the controller's own joint names, the composed URDF."""

import json
import subprocess
import sys
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import tetherplan as tp
from tetherplan.io.export import timeline
from tetherplan.io.plan_file import write_plan
from tetherplan.service import pipeline


@pytest.fixture(scope="module")
def timed(cell, tmp_path_factory):
    plan = tp.plan_task(tp.task_for_goals([1]), "proposed", seed=0, cell=cell)
    return plan, write_plan(plan, tmp_path_factory.mktemp("ros2") / "plan.json")


@pytest.fixture(scope="module")
def recording_path(cell, timed, tmp_path_factory):
    (_, content), = pipeline.export(cell, timed[0], "mcap", None, "plan.json")  # fmt: skip
    path = tmp_path_factory.mktemp("mcap") / "plan.mcap"
    path.write_bytes(content)
    return path


@pytest.fixture(scope="module")
def recording(recording_path):
    by_topic = {}
    with recording_path.open("rb") as stream:
        for schema, channel, message, decoded in make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            by_topic.setdefault(channel.topic, []).append(Read(schema, message.log_time, decoded))
    return by_topic


@dataclass
class Read:
    schema: object
    log_time_ns: int
    ros_msg: object


def test_the_recording_holds_a_joint_state_per_controller_period(timed, recording):
    plan, _ = timed
    line = timeline(plan)
    states = recording["/joint_states"]
    assert len(states) >= 0.9 * len(line.t) and len(states) == len(line.t)
    assert states[0].schema.name == "sensor_msgs/msg/JointState" and list(states[0].ros_msg.name) == plan.joint_names
    positions = np.array([m.ros_msg.position for m in states])
    stamps = np.array([m.ros_msg.header.stamp.sec + 1e-9 * m.ros_msg.header.stamp.nanosec for m in states])
    assert np.allclose(positions, line.q, atol=1e-12) and np.allclose(stamps, line.t, atol=1e-9)
    assert [m.log_time_ns for m in states] == sorted(m.log_time_ns for m in states)


def test_the_recording_puts_the_tool_where_the_joints_do(cell, timed, recording):
    """The tool frame on /tf against the plan's own waypoint poses, recomputed: at the first and the last sample."""
    plan, _ = timed
    tf = recording["/tf"]
    assert tf[0].schema.name == "tf2_msgs/msg/TFMessage" and len(tf) == len(recording["/joint_states"])
    for message, T in ((tf[0], plan.segments[0].tool_pose[0]), (tf[-1], plan.segments[-1].tool_pose[-1])):
        tool = next(t for t in message.ros_msg.transforms if t.child_frame_id == "tool")
        p, r = tool.transform.translation, tool.transform.rotation
        assert np.allclose([p.x, p.y, p.z], T[:3, 3], atol=1e-9)
        R = pin.Quaternion(r.w, r.x, r.y, r.z).toRotationMatrix()
        assert np.allclose(R, T[:3, :3], atol=1e-9)
    assert sum(t.child_frame_id.startswith("cable_") for t in tf[0].ros_msg.transforms) == 8
    static = {t.child_frame_id: t.transform.translation for t in recording["/tf_static"][0].ros_msg.transforms}
    anchor = static["balancer_anchor"]
    assert np.allclose([anchor.x, anchor.y, anchor.z], cell.anchor) and "left_base_link" in static
    # The links the arms move, by forward kinematics: the left flange where Pinocchio puts it at the last sample.
    flange = next(t for t in tf[-1].ros_msg.transforms if t.child_frame_id == "left_tool0").transform.translation
    data = cell.robot.model.createData()
    pin.framesForwardKinematics(cell.robot.model, data, timeline(plan).q[-1])
    expected = data.oMf[cell.robot.model.getFrameId("left_tool0")].translation
    assert np.allclose([flange.x, flange.y, flange.z], expected, atol=1e-9)


def test_the_latched_topics_are_offered_transient_local(recording_path):
    with recording_path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    qos = {c.topic: c.metadata["offered_qos_profiles"] for c in summary.channels.values()}
    assert "durability: 1" in qos["/tf_static"] and "durability: 1" in qos["/robot_description"]
    assert "durability: 2" in qos["/joint_states"] and all("reliability: 1" in v for v in qos.values())
    assert summary.statistics.message_count > 0


def test_the_recording_carries_markers_trajectories_and_the_robot(cell, timed, recording):
    plan, _ = timed
    markers = recording["/tetherplan/markers"]
    assert markers[0].schema.name == "visualization_msgs/msg/MarkerArray"
    assert {m.ns for m in markers[0].ros_msg.markers} == {"goals"} and len(markers) == len(recording["/joint_states"]) + 1
    cable = next(m for m in markers[1].ros_msg.markers if m.ns == "cable")
    assert len(cable.points) == 2 and cable.color.g > 0.5  # the start: the cable far below θ_t, green
    urdf = recording["/robot_description"][0].ros_msg.data
    assert pin.buildModelFromXML(urdf).nq == cell.robot.nq and 'filename="file:///' in urdf and 'filename="/' not in urdf
    left = recording["/left/joint_trajectory"][0].ros_msg
    assert list(left.joint_names) == list(cell.config.arms["left"].own_joints) == ["shoulder_pan_joint", "shoulder_lift_joint",
                                                                                 "elbow_joint", "wrist_1_joint", "wrist_2_joint",
                                                                                 "wrist_3_joint"]  # fmt: skip
    assert np.allclose([p.positions for p in left.points], timeline(plan).q[:, :6], atol=1e-12)


def test_the_recording_is_the_same_bytes_every_time(cell, timed):
    first = pipeline.export(cell, timed[0], "mcap", None, "plan.json")[0][1]
    assert pipeline.export(cell, timed[0], "mcap", None, "plan.json")[0][1] == first


def test_trajectory_json_names_the_joints_as_the_controller_does(timed, tmp_path):
    _, path = timed
    out = tmp_path / "arm.json"
    run = subprocess.run([sys.executable, "-m", "tetherplan.cli", "export", str(path), "--format", "trajectory-json", "--out", str(out)],
                         capture_output=True, text=True)  # fmt: skip
    assert run.returncode == 0, run.stderr
    for arm in ("left", "right"):
        names = json.loads((tmp_path / f"arm_{arm}.json").read_text())["joint_names"]
        assert names[0] == "shoulder_pan_joint" and not any(n.startswith(arm) for n in names)
    urdf = tmp_path / "cell.urdf"
    run = subprocess.run([sys.executable, "-m", "tetherplan.cli", "export", str(path), "--format", "urdf", "--out", str(urdf)],
                         capture_output=True, text=True)  # fmt: skip
    assert run.returncode == 0 and pin.buildModelFromXML(urdf.read_text()).nq == 12


def test_a_one_arm_csv_and_a_cell_key_give_the_controllers_names(cell, timed, tmp_path):
    import csv
    import io

    from cells import cell_data, write_cell

    plan, path = timed
    (_, text), = pipeline.export(cell, plan, "csv", "right", "plan.json")  # fmt: skip
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0] == ["t", "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
                       "wrist_3_joint", "gripper_m"]  # fmt: skip
    assert np.allclose(np.array(rows[1:], dtype=float)[:, 1:7], timeline(plan).q[:, 6:], atol=1e-9)
    data = cell_data()
    data["robot"]["arms"]["right"]["controller_joints"] = [f"r{k}" for k in range(1, 7)]
    renamed = tp.WorkCell.from_file(write_cell(tmp_path, data))
    message = json.loads(pipeline.export(renamed, plan, "trajectory-json", "right", "plan.json")[0][1])
    assert message["joint_names"] == [f"r{k}" for k in range(1, 7)]
    data["robot"]["arms"]["right"]["controller_joints"] = ["r1"]
    with pytest.raises(tp.ConfigError, match=r"robot\.arms\.right\.controller_joints: 1 names for the arm's 6 joints"):
        tp.WorkCell.from_file(write_cell(tmp_path, data, "bad.yaml"))
