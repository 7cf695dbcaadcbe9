"""The cell's robot model: Pinocchio kinematics of both arms from the cell's URDF text.

The text comes from :mod:`tetherplan.cell.compose` (arms composed or read, the cell file's
mounts, limits, gripper boxes and obstacles written in).  Joints of the URDF in neither arm (a
head, a gripper's prismatic fingers) are fixed there, so the planner's configuration is the two
arms' joints, the left arm's first (fingers named in ``gripper.finger_joints`` move in the collision
model only).
Meshes are ``package://`` URIs resolved in example-robot-data's installed share directory.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import cached_property

import coal
import numpy as np
import pinocchio as pin

from .. import kernels
from ..defaults import NUMERIC_IK
from ..errors import ConfigError
from .compose import cell_urdf
from .config import CellConfig
from .geometry import invert
from .parts import ARMS, check_limits, package_share_dir


def other_arm(arm: str) -> str:
    return "right" if arm == "left" else "left"


# Pinocchio's joint models as the kernels' chains read them: (kind, axis); kind 0 revolute, 1 prismatic.
_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
_JOINT_KINDS = {f"JointModel{k}{a}": (kind, axis) for k, kind in (("R", 0), ("P", 1)) for a, axis in _AXES.items()}
TURN = 2 * np.pi  # a revolute joint turned by a whole turn places every link where it did
_REVOLUTE = {f"JointModelR{a}" for a in _AXES} | {"JointModelRevoluteUnaligned"}


def _parse(xml: str, source: str) -> pin.Model:
    try:
        return pin.buildModelFromXML(xml)
    except (RuntimeError, ValueError) as exc:
        raise ConfigError(f"{source}: Pinocchio cannot read the URDF: {str(exc).splitlines()[0]}") from None


@dataclass(frozen=True, eq=False)
class ArmIndex:
    """Where one arm lives in the model."""

    q_slice: slice
    tcp_frame: int
    tool0_frame: int  # the flange the gripper hangs from
    wrist_joint: int
    joint_ids: tuple[int, ...]


class RobotModel:
    """Pinocchio model of both arms (their joints only, left arm first) and its URDF collision model."""

    def __init__(self, scene: CellConfig):
        self.config = scene
        self.source = str(scene.urdf or scene.source)
        self.urdf_xml = cell_urdf(scene)
        self.package_dirs = [str(package_share_dir())]
        self.model = _parse(self.urdf_xml, self.source)
        self.data = self.model.createData()
        self.arms = {arm: self._index(arm) for arm in ARMS}
        self._check_order()
        self.q_home = self.full_q(scene.arms["left"].home, scene.arms["right"].home)
        self._check_home()

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def dof(self) -> int:
        """Joints per arm."""
        return self.config.dof

    @property
    def joint_names(self) -> list[str]:
        """The names of the configuration entries, in order (left arm first)."""
        return list(self.model.names)[1:]

    def _index(self, arm: str) -> ArmIndex:
        config = self.config.arms[arm]
        for name in config.joints:
            j = self.model.getJointId(name) if self.model.existJointName(name) else None
            if j is None or self.model.joints[j].shortname() not in _REVOLUTE:
                what = "no such joint" if j is None else f"a {self.model.joints[j].shortname()}, not a revolute joint"
                raise ConfigError(f"{self.config.source}: robot.arms.{arm}.joints: {name!r}: {what}")
        self._check_ik(arm)
        ids = tuple(self.model.getJointId(name) for name in config.joints)
        start = self.model.idx_qs[ids[0]]
        if [self.model.idx_qs[j] for j in ids] != list(range(start, start + len(ids))):
            raise ConfigError(f"{self.config.source}: robot.arms.{arm}.joints: not one serial chain in the URDF's order (base to wrist)")
        index = ArmIndex(
            q_slice=slice(start, start + len(ids)),
            tcp_frame=self._frame(arm, f"{arm}_tcp", "gripper.tcp_z_m"),
            tool0_frame=self._frame(arm, config.flange, f"robot.arms.{arm}.flange"),
            wrist_joint=ids[-1],
            joint_ids=ids,
        )
        # The kernels' chain ends at the last joint: a flange (and TCP) hanging from another joint would
        # put the tool somewhere the planner does not compute.
        for key, frame in ((f"robot.arms.{arm}.flange", index.tool0_frame), ("gripper.tcp_z_m", index.tcp_frame)):
            parent = self.model.frames[frame].parentJoint
            if parent != ids[-1]:
                raise ConfigError(
                    f"{self.config.source}: {key}: {self.model.frames[frame].name!r} moves with joint {self.model.names[parent]!r}, "
                    f"not with the arm's last joint {self.model.names[ids[-1]]!r}"
                )
        return index

    def _check_ik(self, arm: str) -> None:
        config = self.config.arms[arm]
        if config.ik == NUMERIC_IK:
            if config.base is not None:
                self._frame(arm, config.base, f"robot.arms.{arm}.base")
            return
        if len(config.joints) != 6:
            raise ConfigError(
                f"{self.config.source}: robot.arms.{arm}.ik: {config.ik} is a six-joint UR arm's closed form; this arm has "
                f"{len(config.joints)} joints (use numeric)"
            )
        if config.base is None:
            raise ConfigError(
                f"{self.config.source}: robot.arms.{arm}.base: the closed-form {config.ik} solver needs the frame it solves in"
            )
        base = self._frame(arm, config.base, f"robot.arms.{arm}.base")
        if self.model.frames[base].parentJoint in {self.model.getJointId(j) for j in config.joints}:
            raise ConfigError(
                f"{self.config.source}: robot.arms.{arm}.base: {config.base!r} moves with the arm; give the frame at its base"
            )

    def _frame(self, arm: str, name: str, key: str) -> int:
        if not self.model.existFrame(name):
            raise ConfigError(f"{self.config.source}: {key}: the robot has no link {name!r} for the {arm} arm")
        return self.model.getFrameId(name)

    def _check_order(self) -> None:
        left, right = self.arms["left"].q_slice, self.arms["right"].q_slice
        if left.start != 0 or right.start != left.stop or right.stop != self.model.nq:
            raise ConfigError(
                f"{self.source}: the left arm's joints must come first in the model and the two arms must be all its moving joints "
                f"(Pinocchio orders sibling branches by joint name)"
            )

    def _check_home(self) -> None:
        for arm in ARMS:
            self.check_arm_q(arm, self.config.arms[arm].home, f"{self.config.source}: robot.arms.{arm}.home_deg")

    def check_arm_q(self, arm: str, q_arm: np.ndarray, where: str) -> np.ndarray:
        """``q_arm`` (rad) as one configuration of ``arm``: its joint count and limits, else a ConfigError
        prefixed ``where`` that names the joint, the value and the limit (degrees)."""
        q_arm = np.asarray(q_arm, dtype=float)
        names = self.config.arms[arm].joints
        if q_arm.shape != (len(names),):
            raise ConfigError(f"{where}: {q_arm.size} values for the {arm} arm's {len(names)} joints ({', '.join(names)})")
        check_limits(names, q_arm, *self.limits(arm), where)
        return q_arm

    def configuration(self, arms: dict[str, np.ndarray], where: str) -> np.ndarray:
        """The full configuration of the arms given (rad, by arm), an arm not given at home; each checked."""
        q = self.q_home.copy()
        for arm, q_arm in arms.items():
            q[self.arms[arm].q_slice] = self.check_arm_q(arm, q_arm, f"{where}.{arm}")
        return q

    def build_geometry(self, kind: pin.GeometryType = pin.GeometryType.COLLISION) -> pin.GeometryModel:
        # The cached loader reads a mesh the two arms share once (half the build time).
        try:
            return pin.buildGeomFromUrdfString(
                self.model, self.urdf_xml, kind, package_dirs=self.package_dirs, mesh_loader=coal.CachedMeshLoader()
            )
        except (RuntimeError, ValueError) as exc:
            raise ConfigError(f"{self.source}: a mesh of the robot cannot be read: {str(exc).splitlines()[0]}") from None

    def full_q(self, q_left: np.ndarray, q_right: np.ndarray) -> np.ndarray:
        q = np.zeros(self.model.nq)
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
        """The arm's joint limits (rad): the cell file's, else the URDF's."""
        config, index = self.config.arms[arm], self.arms[arm].q_slice
        if config.lower is not None:
            return config.lower, config.upper
        return self.model.lowerPositionLimit[index].copy(), self.model.upperPositionLimit[index].copy()

    def frame_pose(self, q: np.ndarray, frame: int) -> np.ndarray:
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return self.data.oMf[frame].homogeneous

    def tcp_pose(self, q: np.ndarray, arm: str) -> np.ndarray:
        """world_T_tcp of one arm for a full configuration."""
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
        """Each arm's closed-form IK root (``robot.arms.<arm>.base``, the UR ``base`` frame)."""
        out = {}
        for arm in ARMS:
            config = self.config.arms[arm]
            if config.ik == NUMERIC_IK:
                continue
            if config.base is None:
                raise ConfigError(
                    f"{self.config.source}: robot.arms.{arm}.base: the closed-form {config.ik} solver needs the frame it solves in"
                )
            out[arm] = self.frame_pose(self.q_home, self._frame(arm, config.base, f"robot.arms.{arm}.base")).copy()
        return out

    @cached_property
    def chains(self) -> dict[str, kernels.Chain]:
        """Each arm's serial chain from the world to its TCP (:class:`tetherplan.kernels.Chain`), read
        from the model: what every batched forward kinematics of the planner runs on."""
        return {arm: self._chain(arm) for arm in ARMS}

    def _chain(self, arm: str) -> kernels.Chain:
        try:
            return serial_chain(self.model, list(self.arms[arm].joint_ids), self.wrist_T_tcp[arm])
        except ValueError as exc:
            raise ConfigError(f"{self.config.source}: robot.arms.{arm}.joints: {exc}") from None

    @cached_property
    def joint_arm(self) -> dict[int, str]:
        """The arm each joint moves with: its own, or the arm of a joint it hangs from."""
        own = {j: arm for arm, index in self.arms.items() for j in index.joint_ids}
        out = {}
        for j in range(self.model.njoints):
            k = j
            while k and k not in own:
                k = self.model.parents[k]
            if k:
                out[j] = own[k]
        return out

    def revolute(self, arm: str) -> np.ndarray:
        """Which of the arm's joints turn (the others slide): a turn's 2π equivalents are the same pose."""
        return self.chains[arm].revolute

    def aliases(self, arm: str, q_arm: np.ndarray, margin: float = 0.0, turns: int = 1) -> np.ndarray:
        """Every configuration (K,dof) of the arm that differs from ``q_arm`` by up to ``turns`` whole turns either way
        of its revolute joints, each turned joint at least ``margin`` rad inside its limits, ``q_arm`` itself first:
        each places every link where ``q_arm`` does.  (``turns`` bounds K for joints a cell leaves nearly unlimited.)"""
        q_arm = np.asarray(q_arm, dtype=float)
        lower, upper = self.limits(arm)
        shifts = []
        for j, turning in enumerate(self.revolute(arm)):
            low, high = lower[j] + margin - q_arm[j], upper[j] - margin - q_arm[j]
            whole = [k * TURN for k in range(-turns, turns + 1) if k != 0] if turning else []
            shifts.append([0.0, *(s for s in whole if low <= s <= high)])
        return q_arm + np.array(list(itertools.product(*shifts)), dtype=float).reshape(-1, len(q_arm))

    def below_flange(self, arm: str) -> list[str]:
        """The links that hang rigidly from the arm's flange (the gripper's), by name."""
        frames, flange = self.model.frames, self.arms[arm].tool0_frame
        return [f.name for k, f in enumerate(frames) if f.type == pin.FrameType.BODY and k != flange and descends(frames, k, flange)]

    def tcp_poses_batch(self, arm: str, q_arm: np.ndarray) -> np.ndarray:
        """world_T_tcp (N,4,4) for N arm configurations (N,dof), compiled over the batch."""
        return self.chains[arm].fk(np.ascontiguousarray(np.atleast_2d(q_arm), dtype=float))

    def base_T_tool0(self, arm: str, world_T_tcp: np.ndarray) -> np.ndarray:
        return invert(self.world_T_base[arm]) @ world_T_tcp @ invert(self.tool0_T_tcp[arm])


def descends(frames: pin.StdVec_Frame, frame: int, ancestor: int) -> bool:
    """Whether Pinocchio frame ``frame`` is ``ancestor`` or hangs from it through fixed joints."""
    for _ in range(len(frames)):
        if frame == ancestor:
            return True
        parent = frames[frame].parentFrame
        if parent == frame or frames[frame].type == pin.FrameType.JOINT:
            return False
        frame = parent
    return False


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
