"""A timed plan as a ROS 2 recording: an MCAP file in ROS 2's message encoding, as ``ros2 bag record`` writes it.

Foxglove opens it as it is; ``ros2 bag play plan.mcap`` republishes it (ROS 2 Jazzy's message types).  Topics:

- ``/robot_description`` (``std_msgs/msg/String``, transient-local as robot_state_publisher offers it): the cell's
  composed URDF (meshes as ``file://`` URIs), once at the start; its joint and link names are the cell's.
- ``/joint_states`` (``sensor_msgs/msg/JointState``): both arms' joints by those names, one message per controller
  period; ``/left/joint_trajectory`` and ``/right/joint_trajectory`` (``trajectory_msgs/msg/JointTrajectory``): each
  arm's whole trajectory in its controller's own joint names, once at the start.
- ``/tf`` (``tf2_msgs/msg/TFMessage``): every link the arms move, each from ``world`` by forward kinematics (the
  recording is the whole tf tree: do not run robot_state_publisher beside it, whose parent-to-child frames would give
  each link a second parent), the tool (``tool``, at the cable's connection point) and the cable's pieces
  (``cable_0`` … along the straight line to the anchor, z along the cable), per period; ``/tf_static``
  (transient-local): the links no arm moves and the balancer's anchor.
- ``/tetherplan/markers`` (``visualization_msgs/msg/MarkerArray``): the cable as a line coloured by θ against θ_t
  (green, amber past ¾, red at the threshold) and the tool's mesh, per period; the goals, once.

Times run on the plan's clock from 0 (the recording starts at the epoch): the same plan gives the same bytes.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import numpy as np
import pinocchio as pin
from mcap_ros2.writer import Writer

from ..cell.geometry import matrix_to_quat_wxyz, pose_from_dict
from ..cell.parts import ARMS
from ..cell.workcell import WorkCell
from ..errors import ConfigError
from ..model.plan import Plan
from .export import timeline
from .ros2_messages import DATATYPES, MARKER_TYPES, definition

WORLD = "world"
CABLE_PIECES = 8
CABLE_WIDTH_M = 0.008
AMBER_FRACTION = 0.75  # of θ_t: the cable turns amber past it (tetherplan show's default bent fraction)
TOPICS = {
    "/robot_description": "std_msgs/msg/String",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/tetherplan/markers": "visualization_msgs/msg/MarkerArray",
    **{f"/{arm}/joint_trajectory": "trajectory_msgs/msg/JointTrajectory" for arm in ARMS},
}
_MARKER = {name: k for k, name in enumerate(MARKER_TYPES)}


@dataclass(eq=False)
class Samples:
    """The plan's samples as one series, as :func:`tetherplan.io.export.timeline` gives them, with the tool's pose
    and the cable's θ at each."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    world_T_tool: np.ndarray  # (N, 4, 4)
    theta_deg: np.ndarray


def samples(cell: WorkCell, plan: Plan) -> Samples:
    line = timeline(plan)
    robot, poses, thetas = cell.robot, [], []
    for k, seg in enumerate(plan.segments):
        traj = seg.trajectory
        q = traj.q[k > 0 :]
        if seg.holding is None:
            poses.append(np.broadcast_to(seg.tool_pose[0], (len(q), 4, 4)))
        else:
            poses.append(robot.tcp_poses_batch(seg.holding, robot.arm_q(q, seg.holding)) @ seg.tcp_T_tool)
        thetas.append(traj.theta_deg[k > 0 :])
    return Samples(line.t, line.q, line.qd, line.qdd, np.concatenate(poses), np.concatenate(thetas))


def _time(t: float) -> dict:
    ns = int(round(t * 1e9))
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _header(t: float, frame: str = WORLD) -> dict:
    return {"stamp": _time(t), "frame_id": frame}


def _quat(R: np.ndarray) -> dict:
    w, x, y, z = matrix_to_quat_wxyz(R)
    return {"x": x, "y": y, "z": z, "w": w}


def _point(p: np.ndarray) -> dict:
    return {"x": float(p[0]), "y": float(p[1]), "z": float(p[2])}


def _transform(t: float, child: str, T: np.ndarray) -> dict:
    return {"header": _header(t), "child_frame_id": child, "transform": {"translation": _point(T[:3, 3]), "rotation": _quat(T[:3, :3])}}


def _colour(theta: float, limit: float) -> dict:
    if theta >= limit:
        return {"r": 0.9, "g": 0.1, "b": 0.1, "a": 1.0}
    if theta >= AMBER_FRACTION * limit:
        return {"r": 1.0, "g": 0.7, "b": 0.0, "a": 1.0}
    return {"r": 0.1, "g": 0.75, "b": 0.2, "a": 1.0}


def _marker(t: float, ns: str, kind: str, pose: np.ndarray, scale: tuple, colour: dict, **extra: object) -> dict:
    return {
        "header": _header(t),
        "ns": ns,
        "id": int(extra.pop("id", 0)),
        "type": _MARKER[kind],
        "action": 0,
        "pose": {"position": _point(pose[:3, 3]), "orientation": _quat(pose[:3, :3])},
        "scale": dict(zip("xyz", map(float, scale))),
        "color": colour,
        "lifetime": {"sec": 0, "nanosec": 0},
        "frame_locked": False,
        "points": extra.pop("points", []),
        "colors": [],
        "texture_resource": "",
        "texture": {"header": _header(0.0, ""), "format": "", "data": b""},
        "uv_coordinates": [],
        "text": str(extra.pop("text", "")),
        "mesh_resource": str(extra.pop("mesh_resource", "")),
        "mesh_file": {"filename": "", "data": b""},
        "mesh_use_embedded_materials": False,
    }


def _cable_frames(world_T_tool: np.ndarray, anchor: np.ndarray) -> list[np.ndarray]:
    """Frames along the straight cable from the connection point to the anchor, z along it."""
    start = world_T_tool[:3, 3]
    chord = anchor - start
    z = chord / max(np.linalg.norm(chord), 1e-12)
    x = np.cross([0.0, 1.0, 0.0], z) if abs(z[1]) < 0.9 else np.cross([1.0, 0.0, 0.0], z)
    R = np.column_stack([x / np.linalg.norm(x), np.cross(z, x / np.linalg.norm(x)), z])
    out = []
    for s in np.linspace(0.0, 1.0, CABLE_PIECES, endpoint=False):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, start + s * chord
        out.append(T)
    return out


def _qos(durability: int) -> str:
    """A channel's ``offered_qos_profiles`` as rosbag2 records it (reliable; 1 transient-local, 2 volatile): ``ros2 bag
    play`` offers each topic with it, so a latched topic reaches the subscribers that ask for transient-local."""
    forever = "{sec: 2147483647, nsec: 4294967295}"
    return (
        f"- history: 3\n  depth: 0\n  reliability: 1\n  durability: {durability}\n  deadline: {forever}\n  lifespan: {forever}\n"
        f"  liveliness: 1\n  liveliness_lease_duration: {forever}\n  avoid_ros_namespace_conventions: false\n"
    )


LATCHED = ("/robot_description", "/tf_static")


class _Recording:
    def __init__(self, stream: BinaryIO):
        self.writer = Writer(stream)
        self.schemas = {name: self.writer.register_msgdef(name, definition(name)) for name in DATATYPES}
        # mcap_ros2 registers a channel with no metadata on its first message: each is registered here first, with
        # the QoS rosbag2 needs (the writer's own McapWriter and channel table; mcap-ros2-support 0.5 – 0.6).
        if not (hasattr(self.writer, "_writer") and isinstance(getattr(self.writer, "_channel_ids", None), dict)):
            raise ConfigError("--format mcap: this mcap-ros2-support's writer has changed (tested with 0.5 and 0.6); install one of those")
        for topic, datatype in TOPICS.items():
            metadata = {"offered_qos_profiles": _qos(1 if topic in LATCHED else 2)}
            self.writer._channel_ids[topic] = self.writer._writer.register_channel(topic, "cdr", self.schemas[datatype].id, metadata)

    def write(self, topic: str, message: dict, t: float) -> None:
        ns = int(round(t * 1e9))
        self.writer.write_message(topic, self.schemas[TOPICS[topic]], message, log_time=ns, publish_time=ns)


def write_recording(cell: WorkCell, plan: Plan, stream: BinaryIO, controller_names: dict[str, list[str]], mesh_uri: str) -> None:
    """Write ``plan`` as a ROS 2 MCAP recording to ``stream`` (``controller_names``: each arm's joints as its
    controller names them; ``mesh_uri``: the tool mesh for the markers)."""
    line = samples(cell, plan)  # a plan without its trajectory is refused here
    limit = plan.thresholds.bending_max_deg
    anchor = np.asarray(cell.anchor, dtype=float)
    rec = _Recording(stream)
    rec.write("/robot_description", {"data": file_uris(cell.robot.urdf_xml)}, 0.0)
    at_anchor = np.eye(4)
    at_anchor[:3, 3] = anchor
    links = _Links(cell)
    fixed = [_transform(0.0, name, T) for name, T in links.fixed()]
    rec.write("/tf_static", {"transforms": [*fixed, _transform(0.0, "balancer_anchor", at_anchor)]}, 0.0)
    _write_trajectories(rec, line, plan, controller_names)
    goals = plan.task.get("goals", []) if isinstance(plan.task, dict) else []
    goal_markers = [
        _marker(
            0.0, "goals", "ARROW", pose_from_dict(g) @ _axis_arrow(), (0.08, 0.01, 0.01), {"r": 0.2, "g": 0.4, "b": 0.9, "a": 0.8}, id=k
        )
        for k, g in enumerate(goals)
    ]
    rec.write("/tetherplan/markers", {"markers": goal_markers}, 0.0)
    names = list(plan.joint_names)
    for t, q, qd, T, theta in zip(line.t, line.q, line.qd, line.world_T_tool, line.theta_deg):
        rec.write(
            "/joint_states", {"header": _header(t, ""), "name": names, "position": q.tolist(), "velocity": qd.tolist(), "effort": []}, t
        )
        frames = [*(_transform(t, name, L) for name, L in links.moving(q)), _transform(t, "tool", T)]
        frames += [_transform(t, f"cable_{k}", F) for k, F in enumerate(_cable_frames(T, anchor))]
        rec.write("/tf", {"transforms": frames}, t)
        cable = _marker(t, "cable", "LINE_STRIP", np.eye(4), (CABLE_WIDTH_M, 0, 0), _colour(float(theta), limit),
                        points=[_point(T[:3, 3]), _point(anchor)], text=f"θ {theta:.1f}°")  # fmt: skip
        tool = _marker(t, "tool", "MESH_RESOURCE", T, (1, 1, 1), {"r": 0.55, "g": 0.55, "b": 0.6, "a": 1.0}, mesh_resource=mesh_uri)
        rec.write("/tetherplan/markers", {"markers": [cable, tool]}, t)
    rec.writer.finish()


class _Links:
    """The robot's links as tf frames from ``world``: those the arms move, and those they do not."""

    def __init__(self, cell: WorkCell):
        robot = cell.robot
        self.model, self.data = robot.model, robot.model.createData()
        moving = set(robot.joint_arm)
        bodies = [k for k, f in enumerate(self.model.frames) if f.type == pin.FrameType.BODY and f.name != WORLD]
        self.moves = [k for k in bodies if self._moved(self.model.frames[k].parentJoint, moving)]
        self.still = [k for k in bodies if k not in self.moves]
        pin.framesForwardKinematics(self.model, self.data, robot.q_home)

    def _moved(self, joint: int, moving: set[int]) -> bool:
        while joint > 0:
            if joint in moving:
                return True
            joint = self.model.parents[joint]
        return False

    def fixed(self) -> list[tuple[str, np.ndarray]]:
        return [(self.model.frames[k].name, self.data.oMf[k].homogeneous) for k in self.still]

    def moving(self, q: np.ndarray) -> list[tuple[str, np.ndarray]]:
        pin.framesForwardKinematics(self.model, self.data, q)
        return [(self.model.frames[k].name, self.data.oMf[k].homogeneous) for k in self.moves]


def file_uris(urdf_xml: str) -> str:
    """The URDF with each mesh at an absolute path named by a ``file://`` URI (what RViz's and Foxglove's loaders read)."""
    root = ET.fromstring(urdf_xml)
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        if name.startswith("/"):
            mesh.set("filename", Path(name).as_uri())
    return ET.tostring(root, encoding="unicode")


def _axis_arrow() -> np.ndarray:
    """An ARROW marker points along its x axis: turned onto the tool's z_t (the cable side)."""
    T = np.eye(4)
    T[:3, :3] = pin.utils.rotate("y", -np.pi / 2)
    return T


def _write_trajectories(rec: _Recording, line: Samples, plan: Plan, controller_names: dict[str, list[str]]) -> None:
    half = line.q.shape[1] // 2
    for arm, cols in (("left", slice(0, half)), ("right", slice(half, 2 * half))):
        points = [
            {"positions": q[cols].tolist(), "velocities": qd[cols].tolist(), "accelerations": qdd[cols].tolist(), "effort": [],
             "time_from_start": _time(t)}
            for t, q, qd, qdd in zip(line.t, line.q, line.qd, line.qdd)
        ]  # fmt: skip
        rec.write(
            f"/{arm}/joint_trajectory", {"header": _header(0.0, ""), "joint_names": list(controller_names[arm]), "points": points}, 0.0
        )
