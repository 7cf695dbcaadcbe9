"""What a cell is made of, as the cell file gives it: the two arms, the gripper boxes, the obstacles.

Schemas and parsed records only; :mod:`tetherplan.cell.compose` turns them into one URDF and
:mod:`tetherplan.cell.robot` into the Pinocchio model.  Two ways to give the arms:

- **composed**: each arm its own URDF (``robot.arms.<arm>.urdf``) and a ``mount`` pose in the
  world; tetherplan prefixes every link and joint with ``left_``/``right_`` and joins them at a
  ``world`` link (the dual UR3: two example-robot-data ``ur3_robot.urdf``);
- **one URDF** holding both arms (``robot.urdf``, e.g. Baxter's), the joints named as in it.

Joint values are degrees in the file (arm joints are revolute), radians once loaded.
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import defaults
from ..defaults import IK_SOLVER, IK_SOLVERS, MAX_JOINTS
from ..errors import ConfigError
from ..files.schema import NUM, POSE_SCHEMA, POSITIVE, STRING, VEC3, resolve_path, strict_object
from .geometry import pose_from_dict

ARMS = ("left", "right")
COMPOSED_MOUNT = "{arm}_mount"  # the fixed joint tetherplan writes between the world and a composed arm
MESH_SUFFIXES = (".stl", ".obj")  # what Coal, MuJoCo and the viewer all read

_VALUES = {"type": "array", "items": NUM, "minItems": 1, "maxItems": MAX_JOINTS}
_NAMES = {"type": "array", "items": STRING, "minItems": 1, "maxItems": MAX_JOINTS, "uniqueItems": True}
ARM_SCHEMA = strict_object(
    {
        "urdf": STRING,
        "mount": POSE_SCHEMA,
        "mount_joint": STRING,
        "joints": _NAMES,
        "flange": STRING,
        "base": STRING,
        "joint_limits_deg": strict_object({"lower": _VALUES, "upper": _VALUES}),
        "home_deg": _VALUES,
        "ik": {"enum": list(IK_SOLVERS)},
        "controller_joints": _NAMES,
    },
    required=["joints", "flange", "home_deg"],
)
ROBOT_SCHEMA = strict_object(
    {
        "urdf": STRING,
        "srdf": STRING,
        "arms": strict_object({"left": ARM_SCHEMA, "right": ARM_SCHEMA}),
        "fixed_joints": {"type": "object", "additionalProperties": NUM, "maxProperties": 256},
        "remove_links": {"type": "array", "items": STRING, "maxItems": 256, "uniqueItems": True},
    },
    required=["arms"],
)
GRIPPER_BOX_KEYS = ("palm", "finger", "tcp_z_m")
GRIPPER_BOXES = {
    "palm": strict_object({"size_m": VEC3, "xyz_m": VEC3}),
    "finger": strict_object({"size_m": VEC3, "z_m": NUM}),
    "tcp_z_m": POSITIVE,
}
# The URDF's own fingers, moved by their prismatic joints: per joint, how much the jaws' gap grows per metre of it
# (+1 or -1 for a finger that slides straight across the jaw), and the gap with every finger joint at 0.
_FINGER_GAINS = {"type": "object", "additionalProperties": NUM, "minProperties": 1, "maxProperties": 4}
GRIPPER_FINGER_JOINTS = {
    "finger_joints": strict_object({"left": _FINGER_GAINS, "right": _FINGER_GAINS}, required=["left", "right"]),
    # one gap for both grippers, or one each (the two may carry different finger tips)
    "zero_opening_m": {
        "type": ["number", "object"],
        "minimum": 0,
        "properties": {"left": {**NUM, "minimum": 0}, "right": {**NUM, "minimum": 0}},
        "required": ["left", "right"],
        "additionalProperties": False,
    },
}
OBSTACLE_TYPES = {"box": ("size_m",), "cylinder": ("radius_m", "length_m"), "sphere": ("radius_m",), "mesh": ("file",)}
_SHAPE_KEYS = {
    "size_m": {**VEC3, "items": POSITIVE},
    "radius_m": POSITIVE,
    "length_m": POSITIVE,
    "file": STRING,
    "scale": {**VEC3, "items": POSITIVE},
}
HOUSING_TYPES = ("cylinder", "box")
HOUSING_NAME = "balancer_housing"
HOUSING_SCHEMA = strict_object(
    {"type": {"enum": list(HOUSING_TYPES)}, **{k: _SHAPE_KEYS[k] for k in ("size_m", "radius_m", "length_m")}}, required=["type"]
)
OBSTACLE_SCHEMA = {
    "type": "array",
    "maxItems": 256,
    "items": strict_object(
        {
            "name": {"type": "string", "pattern": "^[A-Za-z][A-Za-z0-9_]*$"},
            "type": {"enum": list(OBSTACLE_TYPES)},
            "pose": POSE_SCHEMA,
            **_SHAPE_KEYS,
        },
        required=["name", "type", "pose"],
    ),
}


@dataclass(frozen=True, eq=False)
class ArmConfig:
    """One arm as the cell file gives it; names are the cell model's (a composed arm's prefixed)."""

    name: str
    joints: tuple[str, ...]
    flange: str  # the link the gripper hangs from (UR: tool0)
    base: str | None  # the frame a closed-form IK solves in (UR: base); None: none named
    home: np.ndarray  # rad
    lower: np.ndarray | None  # rad; None: the URDF's limits
    upper: np.ndarray | None
    ik: str
    urdf: Path | None = None  # composed: the arm's own URDF
    mount_joint: str | None = None  # the fixed joint the mount pose is written into
    world_T_mount: np.ndarray | None = None
    controller_joints: tuple[str, ...] = ()  # the joints as the arm's controller names them (default: its own URDF's names)

    @property
    def own_joints(self) -> tuple[str, ...]:
        """The names a controller of this arm takes: the cell file's ``controller_joints``, else its own URDF's (a composed
        arm's without the prefix)."""
        return self.controller_joints or self.joints

    @property
    def prefix(self) -> str:
        """What composing prepends to the arm's link and joint names."""
        return f"{self.name}_" if self.urdf is not None else ""


@dataclass(frozen=True, eq=False)
class GripperBoxes:
    """A parallel-jaw gripper as boxes in the flange frame (z along the approach, y along closing)."""

    palm_size: tuple[float, float, float]
    palm_xyz: tuple[float, float, float]
    finger_size: tuple[float, float, float]
    finger_z: float
    tcp_z: float


@dataclass(frozen=True, eq=False)
class FingerJoints:
    """A URDF's finger joints (prismatic), per arm (name -> the jaws' gap per metre of the joint), and per arm the
    gap with every one at 0: the opening o puts joint i at k_i (o - zero_opening) / sum k^2 (the fingers share it)."""

    gains: dict[str, tuple[tuple[str, float], ...]]
    zero_opening: dict[str, float]

    def values(self, arm: str, opening: float) -> dict[str, float]:
        """Each of ``arm``'s finger joints at the jaws' gap ``opening`` [m]."""
        gains = self.gains[arm]
        norm = sum(k * k for _, k in gains)
        return {name: k * (opening - self.zero_opening[arm]) / norm for name, k in gains}


@dataclass(frozen=True, eq=False)
class Obstacle:
    """A fixed body of the cell: it blocks the arms, the tool and the cable."""

    name: str
    kind: str  # box, cylinder (along its z), sphere, mesh (checked as its convex hull)
    world_T_obstacle: np.ndarray
    size: tuple[float, ...] = ()  # box: edge lengths; cylinder: (radius, length); sphere: (radius,)
    mesh: Path | None = None
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)


def package_share_dir() -> Path:
    """The ``share`` directory holding ``example-robot-data`` in the installed distribution."""
    dist = importlib.metadata.distribution("example-robot-data")
    share = Path(str(dist.locate_file("cmeel.prefix/share")))
    if not (share / "example-robot-data").is_dir():
        raise ConfigError(f"example-robot-data is installed but {share / 'example-robot-data'} is missing")
    return share


def resolve_file(ref: str, base_dir: Path, key: str, source: Path | str) -> Path:
    """A file of the cell: ``package://example-robot-data/...`` from the installed robots, anything
    else as :func:`tetherplan.files.schema.resolve_path` resolves it."""
    prefix = "package://example-robot-data/"
    if ref.startswith(prefix):
        path = package_share_dir() / "example-robot-data" / ref[len(prefix) :]
        if not path.is_file():
            raise ConfigError(f"{source}: {key}: file not found: {path}")
        return path
    return resolve_path(ref, base_dir, key, source)


def _values(data: dict, key: str, count: int, where: str, path: Path) -> np.ndarray | None:
    if key not in data:
        return None
    values = data[key]
    if len(values) != count:
        raise ConfigError(f"{path}: {where}.{key}: {len(values)} values for {count} joints")
    return np.deg2rad(np.asarray(values, dtype=float))


def check_limits(names: "list[str] | tuple[str, ...]", q: np.ndarray, lower: np.ndarray, upper: np.ndarray, where: str) -> None:
    """A ConfigError prefixed ``where`` naming the first joint of ``q`` (rad) past its limit, its value and the limit."""
    for name, x, lo, hi in zip(names, q, lower, upper):
        if not lo - 1e-12 <= x <= hi + 1e-12:
            side, limit = ("lower", lo) if x < lo else ("upper", hi)
            raise ConfigError(f"{where}: {name} at {np.degrees(x):.6g} deg is past its {side} limit {np.degrees(limit):.6g} deg")


def _controller_joints(data: dict, where: str, path: Path) -> tuple[str, ...]:
    """The names the arm's controller takes for its joints: ``controller_joints`` where they differ, else the URDF's."""
    names = tuple(data.get("controller_joints", data["joints"]))
    if len(names) != len(data["joints"]):
        raise ConfigError(f"{path}: {where}.controller_joints: {len(names)} names for the arm's {len(data['joints'])} joints")
    return names


def _arm(arm: str, data: dict, composed: bool, base_dir: Path, path: Path) -> ArmConfig:
    where = f"robot.arms.{arm}"
    if composed != ("urdf" in data):
        raise ConfigError(f"{path}: {where}.urdf: give a URDF for both arms (composed) or robot.urdf for both, not a mix")
    if composed and "mount" not in data:
        raise ConfigError(f"{path}: {where}.mount: a composed arm needs its mount pose in the world")
    if "mount" in data and not composed and "mount_joint" not in data:
        raise ConfigError(f"{path}: {where}.mount_joint: a mount pose in a one-URDF cell needs the fixed joint to write it into")
    if composed and "mount_joint" in data:
        raise ConfigError(f"{path}: {where}.mount_joint: a composed arm is mounted by tetherplan's own {COMPOSED_MOUNT.format(arm=arm)}")
    prefix = f"{arm}_" if composed else ""
    n = len(data["joints"])
    limits = data.get("joint_limits_deg", {})
    lower, upper = (_values(limits, k, n, f"{where}.joint_limits_deg", path) for k in ("lower", "upper"))
    if lower is not None and np.any(lower >= upper):
        raise ConfigError(f"{path}: {where}.joint_limits_deg: every lower limit must be below its upper limit")
    home = _values(data, "home_deg", n, where, path)
    if lower is not None:
        check_limits(data["joints"], home, lower, upper, f"{path}: {where}.home_deg")
    return ArmConfig(
        name=arm,
        joints=tuple(prefix + j for j in data["joints"]),
        flange=prefix + data["flange"],
        base=prefix + data["base"] if "base" in data else None,
        home=home,
        lower=lower,
        upper=upper,
        ik=data.get("ik", IK_SOLVER),
        urdf=resolve_file(data["urdf"], base_dir, f"{where}.urdf", path) if composed else None,
        mount_joint=COMPOSED_MOUNT.format(arm=arm) if composed else data.get("mount_joint"),
        world_T_mount=pose_from_dict(data["mount"]) if "mount" in data else None,
        controller_joints=_controller_joints(data, where, path),
    )


def arms_from_dict(robot: dict, base_dir: Path, path: Path) -> dict[str, ArmConfig]:
    composed = "urdf" not in robot
    arms = {arm: _arm(arm, robot["arms"][arm], composed, base_dir, path) for arm in ARMS}
    shared = set(arms["left"].joints) & set(arms["right"].joints)
    if shared:
        first = next(j for j in arms["right"].joints if j in shared)
        raise ConfigError(f"{path}: robot.arms.right.joints: {first!r} is also a joint of the left arm")
    counts = {len(a.joints) for a in arms.values()}
    if len(counts) > 1:
        raise ConfigError(
            f"{path}: robot.arms.right.joints: the arms have {len(arms['left'].joints)} and {len(arms['right'].joints)} joints; both must have the same count"
        )
    return arms


def gripper_boxes(gripper: dict, path: Path) -> GripperBoxes | None:
    given = [k for k in GRIPPER_BOX_KEYS if k in gripper]
    if not given:
        return None
    if len(given) < len(GRIPPER_BOX_KEYS):
        missing = next(k for k in GRIPPER_BOX_KEYS if k not in gripper)
        alone = "" if "finger_joints" in gripper else " (or none, when the URDF has the gripper)"
        raise ConfigError(f"{path}: gripper.{missing}: give palm, finger and tcp_z_m together{alone}")
    palm, finger = gripper["palm"], gripper["finger"]
    return GripperBoxes(
        tuple(palm["size_m"]), tuple(palm["xyz_m"]), tuple(finger["size_m"]), float(finger["z_m"]), float(gripper["tcp_z_m"])
    )


def finger_joints(gripper: dict, arms: dict[str, ArmConfig], path: Path) -> FingerJoints | None:
    """The URDF fingers the opening drives (``gripper.finger_joints``), or None: the cell's boxes are the fingers."""
    if "finger_joints" not in gripper:
        if "zero_opening_m" in gripper:
            raise ConfigError(f"{path}: gripper.zero_opening_m: only with gripper.finger_joints")
        return None
    if "zero_opening_m" not in gripper:
        raise ConfigError(f"{path}: gripper.zero_opening_m: give the jaws' gap with the finger joints at 0 (with gripper.finger_joints)")
    missing = [k for k in GRIPPER_BOX_KEYS if k not in gripper]
    if missing:
        raise ConfigError(
            f"{path}: gripper.{missing[0]}: give palm, finger and tcp_z_m with gripper.finger_joints (the grasps are sampled for these boxes)"
        )
    gains = {}
    for arm, given in gripper["finger_joints"].items():
        for name, k in given.items():
            if k == 0:
                raise ConfigError(
                    f"{path}: gripper.finger_joints.{arm}.{name}: 0 does not move the jaws; give the gap per metre (e.g. 1 or -1)"
                )
        gains[arm] = tuple((arms[arm].prefix + name, float(k)) for name, k in given.items())
    zero = gripper["zero_opening_m"]
    return FingerJoints(gains, {arm: float(zero[arm] if isinstance(zero, dict) else zero) for arm in gains})


def _obstacle(k: int, data: dict, base_dir: Path, path: Path) -> Obstacle:
    where, kind = f"obstacles.{k}", data["type"]
    needed = OBSTACLE_TYPES[kind]
    allowed = {*needed, *(("scale",) if kind == "mesh" else ())}
    for key in _SHAPE_KEYS:
        if key in data and key not in allowed:
            raise ConfigError(f"{path}: {where}.{key}: a {kind} takes {', '.join(needed)}")
    for key in needed:
        if key not in data:
            raise ConfigError(f"{path}: {where}.{key}: a {kind} needs {', '.join(needed)}")
    mesh = None
    if kind == "mesh":
        mesh = resolve_file(data["file"], base_dir, f"{where}.file", path)
        if mesh.suffix.lower() not in MESH_SUFFIXES:
            raise ConfigError(
                f"{path}: {where}.file: {mesh.name}: give an STL or OBJ mesh (MuJoCo and the viewer read no other; trimesh converts)"
            )
    size = tuple(data["size_m"]) if kind == "box" else tuple(float(data[key]) for key in needed if key != "file")
    return Obstacle(data["name"], kind, pose_from_dict(data["pose"]), size, mesh, tuple(data.get("scale", (1.0, 1.0, 1.0))))


def housing(balancer: dict, path: Path) -> Obstacle:
    """The balancer's body: ``balancer.housing`` (default a cylinder of defaults.HOUSING_RADIUS_M and
    HOUSING_HEIGHT_M), standing on the eyelet with its axis vertical, its underside at the anchor's height."""
    data = balancer.get("housing", {"type": "cylinder"})
    kind, where = data["type"], "balancer.housing"
    needed = OBSTACLE_TYPES[kind]
    for key in ("size_m", "radius_m", "length_m"):
        if key in data and key not in needed:
            raise ConfigError(f"{path}: {where}.{key}: a {kind} housing takes {', '.join(needed)}")
    if kind == "box":
        if "size_m" not in data:
            raise ConfigError(f"{path}: {where}.size_m: a box housing needs its size")
        size = tuple(float(v) for v in data["size_m"])
    else:
        size = (float(data.get("radius_m", defaults.HOUSING_RADIUS_M)), float(data.get("length_m", defaults.HOUSING_HEIGHT_M)))
    height = size[2] if kind == "box" else size[1]
    world_T_housing = np.eye(4)
    world_T_housing[:3, 3] = np.asarray(balancer["anchor_m"], float) + [0.0, 0.0, height / 2]
    return Obstacle(HOUSING_NAME, kind, world_T_housing, size)


def obstacles_from_list(items: list, base_dir: Path, path: Path) -> tuple[Obstacle, ...]:
    obstacles = tuple(_obstacle(k, data, base_dir, path) for k, data in enumerate(items))
    names = [o.name for o in obstacles]
    for k, name in enumerate(names):
        if name == HOUSING_NAME:
            raise ConfigError(f"{path}: obstacles.{k}.name: {name!r} is the balancer's housing (balancer.housing)")
        if name in names[:k]:
            raise ConfigError(f"{path}: obstacles.{k}.name: {name!r} names two obstacles")
    return obstacles
