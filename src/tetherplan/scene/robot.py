"""The dual-UR3 robot model: Pinocchio kinematics of both arms from ``urdf/dual_ur3.urdf``.

The URDF refers to example-robot-data's meshes by ``package://`` URI; the package directory
is resolved from the installed distribution.  The scene's mounts and joint limits replace
the URDF's own values before Pinocchio parses it, so the YAML file is the single source.
"""

from __future__ import annotations

import importlib.metadata
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from .. import kernels
from ..errors import ConfigError
from .config import SceneConfig
from .geometry import invert

ARMS = ("left", "right")


def other_arm(arm: str) -> str:
    return "right" if arm == "left" else "left"


JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")
# Pinocchio's joint models as the kernels' chains read them: (kind, axis); kind 0 revolute, 1 prismatic.
_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
_JOINT_KINDS = {f"JointModel{k}{a}": (kind, axis) for k, kind in (("R", 0), ("P", 1)) for a, axis in _AXES.items()}


def package_share_dir() -> Path:
    """The ``share`` directory holding ``example-robot-data`` in the installed distribution."""
    dist = importlib.metadata.distribution("example-robot-data")
    share = Path(str(dist.locate_file("cmeel.prefix/share")))
    if not (share / "example-robot-data").is_dir():
        raise ConfigError(f"example-robot-data is installed but {share / 'example-robot-data'} is missing")
    return share


def ur3_urdf_path() -> Path:
    return package_share_dir() / "example-robot-data" / "robots" / "ur_description" / "urdf" / "ur3_robot.urdf"


def _fmt(values: "np.typing.ArrayLike") -> str:
    return " ".join(repr(float(v)) for v in values)


def _configured_urdf(scene: SceneConfig) -> str:
    """The URDF text with the scene's mounts and joint limits written in."""
    root = ET.parse(scene.urdf).getroot()
    joints = {j.get("name"): j for j in root.iter("joint")}
    for arm in ARMS:
        mount = joints.get(f"{arm}_mount")
        if mount is None:
            raise ConfigError(f"{scene.urdf}: no joint named {arm}_mount")
        T = scene.world_T_base[arm]
        origin = mount.find("origin")
        origin.set("xyz", _fmt(T[:3, 3]))
        origin.set("rpy", _fmt(pin.rpy.matrixToRpy(T[:3, :3])))
        for k, name in enumerate(JOINTS):
            limit = joints[f"{arm}_{name}"].find("limit")
            limit.set("lower", repr(float(scene.limits[arm].lower[k])))
            limit.set("upper", repr(float(scene.limits[arm].upper[k])))
    return ET.tostring(root, encoding="unicode")


@dataclass(frozen=True, eq=False)
class ArmIndex:
    """Where one arm lives in the 12-dof model."""

    q_slice: slice
    tcp_frame: int
    tool0_frame: int
    wrist_joint: int


class RobotModel:
    """Pinocchio model of both arms (12 revolute joints, left first) and its URDF collision model."""

    def __init__(self, scene: SceneConfig):
        self.scene = scene
        self.urdf_xml = _configured_urdf(scene)
        self.package_dirs = [str(package_share_dir())]
        self.model = pin.buildModelFromXML(self.urdf_xml)
        self.data = self.model.createData()
        if self.model.nq != 12:
            raise ConfigError(f"{scene.urdf}: expected 12 joints, found {self.model.nq}")
        self.arms = {arm: self._index(arm) for arm in ARMS}
        self.q_home = self.full_q(scene.home["left"], scene.home["right"])

    @property
    def joint_names(self) -> list[str]:
        """The names of the 12 configuration entries, in order (left arm first)."""
        return list(self.model.names)[1:]

    def _index(self, arm: str) -> ArmIndex:
        first = self.model.getJointId(f"{arm}_{JOINTS[0]}")
        start = self.model.idx_qs[first]
        return ArmIndex(
            q_slice=slice(start, start + 6),
            tcp_frame=self.model.getFrameId(f"{arm}_tcp"),
            tool0_frame=self.model.getFrameId(f"{arm}_tool0"),
            wrist_joint=self.model.getJointId(f"{arm}_{JOINTS[-1]}"),
        )

    def build_geometry(self, kind: pin.GeometryType = pin.GeometryType.COLLISION) -> pin.GeometryModel:
        # The cached loader reads a mesh the two arms share once (half the build time).
        return pin.buildGeomFromUrdfString(
            self.model, self.urdf_xml, kind, package_dirs=self.package_dirs, mesh_loader=coal.CachedMeshLoader()
        )

    def full_q(self, q_left: np.ndarray, q_right: np.ndarray) -> np.ndarray:
        q = np.zeros(12)
        q[self.arms["left"].q_slice] = q_left
        q[self.arms["right"].q_slice] = q_right
        return q

    def arm_q(self, q: np.ndarray, arm: str) -> np.ndarray:
        return np.asarray(q)[..., self.arms[arm].q_slice]

    def with_arm(self, base: np.ndarray, arm: str, q_arm: "np.typing.ArrayLike") -> np.ndarray:
        """Full configurations (N,nq): ``base`` (nq,) with ``arm`` at each row of ``q_arm`` (N,dof)."""
        index = self.arms[arm].q_slice
        q_arm = np.asarray(q_arm, dtype=float).reshape(-1, index.stop - index.start)
        Q = np.tile(base, (len(q_arm), 1))
        Q[:, self.arms[arm].q_slice] = q_arm
        return Q

    def limits(self, arm: str) -> tuple[np.ndarray, np.ndarray]:
        lim = self.scene.limits[arm]
        return lim.lower, lim.upper

    def frame_pose(self, q: np.ndarray, frame: int) -> np.ndarray:
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return self.data.oMf[frame].homogeneous

    def tcp_pose(self, q: np.ndarray, arm: str) -> np.ndarray:
        """world_T_tcp of one arm for a full 12-vector."""
        return self.frame_pose(q, self.arms[arm].tcp_frame)

    @cached_property
    def tool0_T_tcp(self) -> dict[str, np.ndarray]:
        out = {}
        for arm, idx in self.arms.items():
            frames = self.model.frames
            out[arm] = (frames[idx.tool0_frame].placement.inverse() * frames[idx.tcp_frame].placement).homogeneous
        return out

    @cached_property
    def wrist_T_tcp(self) -> dict[str, np.ndarray]:
        """The TCP in its parent joint's frame (where a held tool's geometry hangs)."""
        return {arm: self.model.frames[idx.tcp_frame].placement.homogeneous for arm, idx in self.arms.items()}

    @cached_property
    def world_T_base(self) -> dict[str, np.ndarray]:
        """The UR ``base`` frame (the analytic-IK root) of each arm."""
        out = {}
        for arm in ARMS:
            out[arm] = self.frame_pose(self.q_home, self.model.getFrameId(f"{arm}_base")).copy()
        return out

    @cached_property
    def chains(self) -> dict[str, kernels.Chain]:
        """Each arm's serial chain from the world to its TCP (:class:`tetherplan.kernels.Chain`), read
        from the model: what every batched forward kinematics of the planner runs on."""
        return {arm: self._chain(arm) for arm in ARMS}

    def _chain(self, arm: str) -> kernels.Chain:
        ids = [self.model.getJointId(f"{arm}_{name}") for name in JOINTS]
        try:
            return serial_chain(self.model, ids, self.wrist_T_tcp[arm])
        except ValueError as exc:
            raise ConfigError(f"{self.scene.urdf}: {exc}") from None

    def revolute(self, arm: str) -> np.ndarray:
        """Which of the arm's joints turn (the others slide): a turn's 2π equivalents are the same pose."""
        return self.chains[arm].revolute

    def tcp_poses_batch(self, arm: str, q_arm: np.ndarray) -> np.ndarray:
        """world_T_tcp (N,4,4) for N arm configurations (N,dof), compiled over the batch."""
        return self.chains[arm].fk(np.ascontiguousarray(np.atleast_2d(q_arm), dtype=float))

    def base_T_tool0(self, arm: str, world_T_tcp: np.ndarray) -> np.ndarray:
        return invert(self.world_T_base[arm]) @ world_T_tcp @ invert(self.tool0_T_tcp[arm])


def serial_chain(model: pin.Model, joint_ids: list[int], last_T_x: np.ndarray) -> kernels.Chain:
    """The kernels' chain of ``joint_ids`` (each hanging from the one before, the first from the
    world), ending at ``last_T_x`` in the last joint's frame; ValueError naming a joint that breaks it."""
    placements, axes, kinds = [], [], []
    for k, j in enumerate(joint_ids):
        if model.parents[j] != (joint_ids[k - 1] if k else 0):
            what = f"joint {model.names[joint_ids[k - 1]]!r}" if k else "the world (a fixed mount)"
            raise ValueError(f"joint {model.names[j]!r} does not hang from {what}: not a serial chain")
        joint, name = model.joints[j], model.joints[j].shortname()
        if name in _JOINT_KINDS:
            kind, axis = _JOINT_KINDS[name]
        elif name in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
            kind, axis = int("Prismatic" in name), tuple(np.asarray(joint.extract().axis, float))
        else:
            raise ValueError(f"joint {model.names[j]!r} is a {name}, not a revolute or prismatic joint")
        placements.append(model.jointPlacements[j].homogeneous)
        axes.append(axis)
        kinds.append(kind)
    return kernels.Chain(
        np.ascontiguousarray(placements, float),
        np.array(axes, float),
        np.array(kinds, np.int64),
        np.eye(4),
        np.ascontiguousarray(last_T_x, dtype=float),
    )
