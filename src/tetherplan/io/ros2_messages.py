"""The ROS 2 message definitions a recording carries (ROS 2 Jazzy's, in the ``ros2msg`` text rosbag2 writes into MCAP).

A reader decodes the messages with these, so Foxglove needs no ROS installation; ``ros2 bag play`` republishes them as
the installed types, which must be Jazzy's (``visualization_msgs/Marker`` gained fields in Iron).
"""

from __future__ import annotations

SEPARATOR = "=" * 80
MARKER_TYPES = (
    "ARROW", "CUBE", "SPHERE", "CYLINDER", "LINE_STRIP", "LINE_LIST", "CUBE_LIST", "SPHERE_LIST", "POINTS", "TEXT_VIEW_FACING",
    "MESH_RESOURCE", "TRIANGLE_LIST",
)  # fmt: skip

_PARTS = {
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec",
    "builtin_interfaces/Duration": "int32 sec\nuint32 nanosec",
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id",
    "std_msgs/ColorRGBA": "float32 r\nfloat32 g\nfloat32 b\nfloat32 a",
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z",
    "geometry_msgs/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1",
    "geometry_msgs/Pose": "Point position\nQuaternion orientation",
    "geometry_msgs/Transform": "Vector3 translation\nQuaternion rotation",
    "geometry_msgs/TransformStamped": "std_msgs/Header header\nstring child_frame_id\nTransform transform",
    "sensor_msgs/CompressedImage": "std_msgs/Header header\nstring format\nuint8[] data",
    "visualization_msgs/UVCoordinate": "float32 u\nfloat32 v",
    "visualization_msgs/MeshFile": "string filename\nuint8[] data",
    "visualization_msgs/Marker": "\n".join(
        [
            *(f"int32 {name}={k}" for k, name in enumerate(MARKER_TYPES)),
            "int32 ADD=0",
            "int32 MODIFY=0",
            "int32 DELETE=2",
            "int32 DELETEALL=3",
            "std_msgs/Header header",
            "string ns",
            "int32 id",
            "int32 type",
            "int32 action",
            "geometry_msgs/Pose pose",
            "geometry_msgs/Vector3 scale",
            "std_msgs/ColorRGBA color",
            "builtin_interfaces/Duration lifetime",
            "bool frame_locked",
            "geometry_msgs/Point[] points",
            "std_msgs/ColorRGBA[] colors",
            "string texture_resource",
            "sensor_msgs/CompressedImage texture",
            "UVCoordinate[] uv_coordinates",
            "string text",
            "string mesh_resource",
            "MeshFile mesh_file",
            "bool mesh_use_embedded_materials",
        ]
    ),
    "trajectory_msgs/JointTrajectoryPoint": (
        "float64[] positions\nfloat64[] velocities\nfloat64[] accelerations\nfloat64[] effort\nbuiltin_interfaces/Duration time_from_start"
    ),
}

# Each message: its own fields, then the types it uses (each once, in the order a reader meets them).
_MESSAGES = {
    "std_msgs/msg/String": ("string data", []),
    "sensor_msgs/msg/JointState": (
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort",
        ["std_msgs/Header", "builtin_interfaces/Time"],
    ),
    "tf2_msgs/msg/TFMessage": (
        "geometry_msgs/TransformStamped[] transforms",
        [
            "geometry_msgs/TransformStamped",
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "geometry_msgs/Transform",
            "geometry_msgs/Vector3",
            "geometry_msgs/Quaternion",
        ],
    ),  # fmt: skip
    "visualization_msgs/msg/MarkerArray": (
        "Marker[] markers",
        [
            "visualization_msgs/Marker",
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "geometry_msgs/Pose",
            "geometry_msgs/Point",
            "geometry_msgs/Quaternion",
            "geometry_msgs/Vector3",
            "std_msgs/ColorRGBA",
            "builtin_interfaces/Duration",
            "sensor_msgs/CompressedImage",
            "visualization_msgs/UVCoordinate",
            "visualization_msgs/MeshFile",
        ],
    ),  # fmt: skip
    "trajectory_msgs/msg/JointTrajectory": (
        "std_msgs/Header header\nstring[] joint_names\nJointTrajectoryPoint[] points",
        ["std_msgs/Header", "builtin_interfaces/Time", "trajectory_msgs/JointTrajectoryPoint", "builtin_interfaces/Duration"],
    ),
}


def definition(datatype: str) -> str:
    """The full ``ros2msg`` definition text of ``datatype`` (e.g. ``sensor_msgs/msg/JointState``)."""
    fields, uses = _MESSAGES[datatype]
    return "\n".join([fields, *(f"{SEPARATOR}\nMSG: {name}\n{_PARTS[name]}" for name in uses)]) + "\n"


DATATYPES = tuple(_MESSAGES)
