"""Pose helpers shared by every module: 4x4 homogeneous transforms, degrees at the surface."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def rpy_deg_to_matrix(rpy_deg) -> np.ndarray:
    """URDF convention R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return pin.rpy.rpyToMatrix(*np.deg2rad(np.asarray(rpy_deg, dtype=float)))


def quat_wxyz_to_matrix(quat_wxyz) -> np.ndarray:
    w, x, y, z = (float(v) for v in quat_wxyz)
    quat = pin.Quaternion(w, x, y, z)
    quat.normalize()
    return quat.toRotationMatrix()


def make_transform(rotation=None, translation=None) -> np.ndarray:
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


def se3(T: np.ndarray) -> pin.SE3:
    return pin.SE3(np.asarray(T[:3, :3]), np.asarray(T[:3, 3]))


def invert(T: np.ndarray) -> np.ndarray:
    inv = np.eye(4)
    inv[:3, :3] = T[:3, :3].T
    inv[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return inv


def rotation_aligning_z(directions: np.ndarray) -> np.ndarray:
    """Rotations (N,3,3) whose z column is each unit direction (N,3); x is chosen stably."""
    z = directions
    helper = np.where(np.abs(z[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=2)


def quat_xyzw(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (N,4) as (x, y, z, w) of rotation matrices (N,3,3), branch-free of w=0."""
    R = np.asarray(R, dtype=float)
    m00, m11, m22 = R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]
    # Pick, per matrix, the largest of the four squared components for a stable division.
    t = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], axis=1)
    k = np.argmax(t, axis=1)
    q = np.empty((len(R), 4))
    s = 0.5 / np.sqrt(np.maximum(t[np.arange(len(R)), k], 1e-300))
    w_case = k == 0
    q[w_case] = np.stack([(R[w_case, 2, 1] - R[w_case, 1, 2]), (R[w_case, 0, 2] - R[w_case, 2, 0]), (R[w_case, 1, 0] - R[w_case, 0, 1]), t[w_case, 0]], axis=1)
    x_case = k == 1
    q[x_case] = np.stack([t[x_case, 1], (R[x_case, 0, 1] + R[x_case, 1, 0]), (R[x_case, 0, 2] + R[x_case, 2, 0]), (R[x_case, 2, 1] - R[x_case, 1, 2])], axis=1)
    y_case = k == 2
    q[y_case] = np.stack([(R[y_case, 0, 1] + R[y_case, 1, 0]), t[y_case, 2], (R[y_case, 1, 2] + R[y_case, 2, 1]), (R[y_case, 0, 2] - R[y_case, 2, 0])], axis=1)
    z_case = k == 3
    q[z_case] = np.stack([(R[z_case, 0, 2] + R[z_case, 2, 0]), (R[z_case, 1, 2] + R[z_case, 2, 1]), t[z_case, 3], (R[z_case, 1, 0] - R[z_case, 0, 1])], axis=1)
    return q * s[:, None]
