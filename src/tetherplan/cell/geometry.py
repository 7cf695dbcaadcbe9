"""Pose helpers shared by every module: 4x4 homogeneous transforms, degrees at the surface."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def rpy_deg_to_matrix(rpy_deg: "np.typing.ArrayLike") -> np.ndarray:
    """URDF convention R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return pin.rpy.rpyToMatrix(*np.deg2rad(np.asarray(rpy_deg, dtype=float)))


def matrix_to_quat_wxyz(R: "np.typing.ArrayLike") -> tuple[float, float, float, float]:
    """A rotation matrix as a unit quaternion (w, x, y, z)."""
    q = pin.Quaternion(np.asarray(R, dtype=float))
    return (float(q.w), float(q.x), float(q.y), float(q.z))


def quat_wxyz_to_matrix(quat_wxyz: "np.typing.ArrayLike") -> np.ndarray:
    w, x, y, z = (float(v) for v in quat_wxyz)
    quat = pin.Quaternion(w, x, y, z)
    quat.normalize()
    return quat.toRotationMatrix()


def make_transform(rotation: "np.typing.ArrayLike | None" = None, translation: "np.typing.ArrayLike | None" = None) -> np.ndarray:
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    if translation is not None:
        T[:3, 3] = translation
    return T


def pose_from_dict(pose: dict) -> np.ndarray:
    """A config pose ``{xyz, rpy_deg}`` or ``{xyz, quat_wxyz}`` as a 4x4 matrix."""
    if "quat_wxyz" in pose:
        rotation = quat_wxyz_to_matrix(pose["quat_wxyz"])
    else:
        rotation = rpy_deg_to_matrix(pose.get("rpy_deg", (0.0, 0.0, 0.0)))
    return make_transform(rotation, pose["xyz"])


def invert(T: np.ndarray) -> np.ndarray:
    inv = np.eye(4)
    inv[:3, :3] = T[:3, :3].T
    inv[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return inv
