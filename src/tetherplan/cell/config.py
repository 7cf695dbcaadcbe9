"""Scene configuration: load ``config/scene.yaml``, validate it, resolve its paths.

Every problem ends in a :class:`~tetherplan.errors.ConfigError` whose message names the file
and the key.  Lengths are metres, angles are degrees in the file and radians once loaded.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import defaults
from ..defaults import MAX_JOINTS
from ..deprecation import renamed_names
from ..errors import ConfigError
from ..files.schema import NUM, POSITIVE, RANGE, STRING, VEC3, read_yaml, resolve_path, strict_object, validate
from .parts import (
    GRIPPER_BOXES,
    GRIPPER_FINGER_JOINTS,
    HOUSING_SCHEMA,
    OBSTACLE_SCHEMA,
    ROBOT_SCHEMA,
    ArmConfig,
    FingerJoints,
    GripperBoxes,
    Obstacle,
    arms_from_dict,
    finger_joints,
    gripper_boxes,
    housing,
    obstacles_from_list,
    resolve_file,
)

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
# A wheel carries config/ and urdf/ inside the package; a source checkout has them at the top.
_CONFIG_DIRS = (PACKAGE_ROOT / "config", PACKAGE_ROOT.parents[1] / "config")
DEFAULT_CONFIG_DIR = next((d for d in _CONFIG_DIRS if d.is_dir()), _CONFIG_DIRS[0])
DEFAULT_CELL = DEFAULT_CONFIG_DIR / "cells" / "dual_ur3.yaml"

MAX_CABLE_PIECES = 64
MAX_ANCHOR_DISTANCE_M = 10.0
MAX_JOINT_SPEED_DEG_S = 3600.0  # ten turns a second: anything above is a typo
MAX_PERIOD_S = 0.1
MAX_GRIPPER_S = 10.0

_JOINT_RATES = {"type": "array", "items": {"type": "number", "exclusiveMinimum": 0, "maximum": 1e6}, "minItems": 1, "maxItems": MAX_JOINTS}
_DURATION = {"type": "number", "minimum": 0, "maximum": MAX_GRIPPER_S}
MOTION_SCHEMA = strict_object(
    {
        "velocity_deg_s": {**_JOINT_RATES, "items": {"type": "number", "exclusiveMinimum": 0, "maximum": MAX_JOINT_SPEED_DEG_S}},
        "acceleration_deg_s2": _JOINT_RATES,
        "jerk_deg_s3": {"oneOf": [_JOINT_RATES, {"type": "null"}]},
        "speed_scale": {"type": "number", "exclusiveMinimum": 0, "maximum": 1},
        "controller_period_s": {"type": "number", "exclusiveMinimum": 0, "maximum": MAX_PERIOD_S},
    },
    required=[],
)

CELL_SETTABLE_SECTIONS = ("tool", "balancer", "cable")
CELL_SCHEMA = strict_object(
    {
        "robot": ROBOT_SCHEMA,
        "gripper": strict_object(
            {
                "stroke_m": POSITIVE,
                "min_opening_m": {"type": "number", "minimum": 0},
                "close_s": _DURATION,
                "open_s": _DURATION,
                **GRIPPER_BOXES,
                **GRIPPER_FINGER_JOINTS,
            },
            required=["stroke_m"],
        ),
        "obstacles": OBSTACLE_SCHEMA,
        "poses": STRING,
        "grasps": STRING,
        "motion": MOTION_SCHEMA,
        "table": strict_object({"top_z_m": NUM, "x_m": RANGE, "y_m": RANGE, "thickness_m": POSITIVE}),
        "tool": strict_object({"mesh": STRING, "collision_parts": {"type": "array", "items": STRING, "minItems": 1}, "mass_kg": POSITIVE}),
        "balancer": strict_object(
            {
                "anchor_m": VEC3,
                "min_extension_m": POSITIVE,
                "max_extension_m": POSITIVE,
                "tension_n": POSITIVE,
                "stop_margin_m": {"type": "number", "minimum": 0},
                "max_exit_angle_deg": {"type": "number", "exclusiveMinimum": 0, "maximum": 90},
                "housing": HOUSING_SCHEMA,
            },
            required=["anchor_m", "min_extension_m", "max_extension_m", "tension_n"],
        ),
        "physics": strict_object(
            {
                "max_tension_ratio": {"type": "number", "minimum": 1, "maximum": 100},
                "protective_stop_force_n": POSITIVE,
                "protective_stop_torque_nm": POSITIVE,
            },
            required=[],
        ),
        "cable": strict_object(
            {
                "radius_m": POSITIVE,
                "clearance_m": {"type": "number", "minimum": 0, "maximum": defaults.MAX_CABLE_CLEARANCE_M},
                "hull_standoff_m": {"type": "number", "minimum": 0},
                "exempt_m": POSITIVE,
                "mass_per_m_kg": {"type": "number", "exclusiveMinimum": 0, "maximum": 10},
                "bending_stiffness_nm2": {"type": "number", "minimum": 0, "maximum": 10},
                "damping_s": {"type": "number", "minimum": 0, "maximum": 1},
            },
            required=["radius_m", "exempt_m"],
        ),
    },
    required=["robot", "gripper", "table", "tool", "balancer", "cable"],
)


@dataclass(frozen=True, eq=False)
class MotionLimits:
    """What a trajectory may ask of each arm's joints, ``speed_scale`` already applied.

    Radians and seconds, one entry per joint of an arm; the same limits hold for both arms.
    """

    velocity: np.ndarray  # rad/s
    acceleration: np.ndarray  # rad/s^2
    jerk: np.ndarray | None  # rad/s^3 (None: no jerk limit, no Ruckig pass)
    speed_scale: float
    period: float  # s between controller set-points
    close_s: float  # gripper close (grasp) duration
    open_s: float  # gripper open (release) duration

    def to_json(self) -> dict:
        return {
            "velocity_rad_s": self.velocity.tolist(),
            "acceleration_rad_s2": self.acceleration.tolist(),
            "jerk_rad_s3": None if self.jerk is None else self.jerk.tolist(),
            "speed_scale": self.speed_scale,
            "controller_period_s": self.period,
            "gripper_close_s": self.close_s,
            "gripper_open_s": self.open_s,
        }

    @classmethod
    def from_json(cls, data: dict) -> MotionLimits:
        jerk = data.get("jerk_rad_s3")
        return cls(
            np.asarray(data["velocity_rad_s"], float),
            np.asarray(data["acceleration_rad_s2"], float),
            None if jerk is None else np.asarray(jerk, float),
            float(data["speed_scale"]),
            float(data["controller_period_s"]),
            float(data["gripper_close_s"]),
            float(data["gripper_open_s"]),
        )


def _rates(motion: dict, key: str, dof: int, path: Path) -> None:
    values = motion.get(key)
    if values is not None and len(values) != dof:
        raise ConfigError(f"{path}: motion.{key}: {len(values)} values for arms of {dof} joints")


def motion_limits(motion: dict, gripper: dict, dof: int = 6, path: Path | str = "scene") -> MotionLimits:
    """The scene's ``motion`` and ``gripper`` sections (defaults for what they leave out), in SI units."""
    for key in ("velocity_deg_s", "acceleration_deg_s2", "jerk_deg_s3"):
        _rates(motion, key, dof, path)
    if "velocity_deg_s" not in motion and dof != len(defaults.VELOCITY_DEG_S):
        raise ConfigError(f"{path}: motion.velocity_deg_s: the default is a UR's six joints; give {dof} values for these arms")
    scale = float(motion.get("speed_scale", defaults.SPEED_SCALE))
    velocity = np.deg2rad(motion.get("velocity_deg_s", defaults.VELOCITY_DEG_S))
    acceleration = (
        np.deg2rad(motion["acceleration_deg_s2"]) if "acceleration_deg_s2" in motion else np.full(dof, defaults.ACCELERATION_RAD_S2)
    )
    jerk = motion.get("jerk_deg_s3")
    return MotionLimits(
        velocity * scale,
        acceleration * scale,
        None if jerk is None else np.deg2rad(jerk),
        scale,
        float(motion.get("controller_period_s", defaults.CONTROLLER_PERIOD_S)),
        float(gripper.get("close_s", defaults.GRIPPER_CLOSE_S)),
        float(gripper.get("open_s", defaults.GRIPPER_OPEN_S)),
    )


@dataclass(frozen=True, eq=False)
class CellConfig:
    """The validated scene: everything the work cell is built from."""

    source: Path
    urdf: Path | None  # one URDF holding both arms; None: each arm's own, composed (ArmConfig.urdf)
    srdf: Path | None  # None: the disabled pairs are found by sampling (scene.srdf), and cached
    arms: dict[str, ArmConfig]
    fixed_joints: dict[
        str, float
    ]  # joints of the URDF in no arm, held at these values (as written: deg revolute, m prismatic; others at 0)
    remove_links: tuple[str, ...]  # links left out of the URDF with their subtrees
    gripper_stroke: float
    gripper_min_opening: float  # m: the narrowest the jaws close (0: fully)
    motion: MotionLimits
    table_top_z: float
    table_x: tuple[float, float]
    table_y: tuple[float, float]
    table_thickness: float
    tool_mesh: Path
    tool_parts: tuple[Path, ...]
    tool_mass: float
    anchor: np.ndarray  # the eyelet, where the cable leaves the balancer
    min_extension: float  # m: the reel's stops, as pay-out from the connection point along the hanging cable
    max_extension: float
    tension: float
    housing: Obstacle  # the balancer's body above the eyelet
    cable_radius: float
    cable_exempt: float
    cable_clearance: float = defaults.CABLE_CLEARANCE_M  # widens the cable obstacle (planning and check), not the physics cable
    hull_standoff: float = defaults.HULL_STANDOFF_M  # a link hull further than this off its mesh: its convex pieces meet the cable
    cable_mass_per_m: float = defaults.CABLE_MASS_PER_M_KG
    cable_bending_stiffness: float = defaults.CABLE_BENDING_STIFFNESS_NM2  # N·m² (EI)
    cable_damping: float = defaults.CABLE_DAMPING_S  # s: the bending's stiffness-proportional damping
    stop_margin: float = defaults.STOP_MARGIN_M  # m: the planner keeps the pay-out this far inside the stops
    max_exit_angle: float = math.radians(defaults.MAX_EXIT_ANGLE_DEG)  # rad: the cable's angle from straight down at the eyelet
    max_tension_ratio: float = defaults.MAX_TENSION_RATIO  # the physics check: the replay's tension over the balancer's, at most
    protective_stop_force_n: float = defaults.PROTECTIVE_STOP_FORCE_N  # the replay's accidents (physics/accidents.py)
    protective_stop_torque_nm: float = defaults.PROTECTIVE_STOP_TORQUE_NM
    poses: Path = DEFAULT_CONFIG_DIR / "goals.yaml"  # the cell's benchmark poses: start, goals, handovers (--goal N)
    grasps: Path | None = None  # a file of tcp_T_tool grasps; None: sampled on the tool for the gripper
    gripper_boxes: GripperBoxes | None = None  # None: the URDF carries {arm}_gripper_palm, {arm}_finger_a/_b and {arm}_tcp
    finger_joints: FingerJoints | None = None  # the URDF's fingers the opening moves (then the boxes' fingers are only the grasps' model)
    obstacles: tuple[Obstacle, ...] = ()
    overrides: tuple[tuple[str, float | int], ...] = ()  # (dotted key, value) set over the file's (a bench --set grid)

    @property
    def dof(self) -> int:
        """Joints per arm (both arms have as many)."""
        return len(self.arms["left"].joints)

    def files(self) -> list[Path]:
        """Every file the cell is built from (the cell file first): what its digest covers."""
        arm_urdfs = [a.urdf for a in self.arms.values() if a.urdf is not None]
        meshes = [o.mesh for o in self.obstacles if o.mesh is not None]
        optional = [p for p in (self.urdf, self.srdf, self.grasps) if p is not None]
        return [self.source, *optional, *arm_urdfs, self.tool_mesh, *self.tool_parts, *meshes]


def _check_ranges(data: dict, path: Path) -> None:
    for key in ("x_m", "y_m"):
        lo, hi = data["table"][key]
        if lo >= hi:
            raise ConfigError(f"{path}: table.{key}: the first value must be below the second")
    gripper = data["gripper"]
    if gripper.get("min_opening_m", 0.0) >= gripper["stroke_m"]:
        raise ConfigError(f"{path}: gripper.min_opening_m: must be below gripper.stroke_m")
    bal = data["balancer"]
    if bal["min_extension_m"] >= bal["max_extension_m"]:
        raise ConfigError(f"{path}: balancer.min_extension_m: must be below balancer.max_extension_m")
    margin = bal.get("stop_margin_m", defaults.STOP_MARGIN_M)
    if 2 * margin >= bal["max_extension_m"] - bal["min_extension_m"]:
        raise ConfigError(
            f"{path}: balancer.stop_margin_m: {margin:g} m inside both stops leaves no pay-out between "
            f"{bal['min_extension_m']:g} and {bal['max_extension_m']:g} m"
        )
    exempt = data["cable"]["exempt_m"]
    if exempt >= bal["min_extension_m"]:
        raise ConfigError(f"{path}: cable.exempt_m: must be below balancer.min_extension_m")
    # The cable is covered by capsules of length min_extension - exempt, and one for its turn (cell.collision).
    pieces = math.ceil((bal["max_extension_m"] + exempt) / (bal["min_extension_m"] - exempt)) + 1
    if pieces > MAX_CABLE_PIECES:
        raise ConfigError(
            f"{path}: balancer.min_extension_m: {bal['min_extension_m']} m is too close to cable.exempt_m ({exempt} m): "
            f"covering the cable would take {pieces} capsules (at most {MAX_CABLE_PIECES})"
        )
    if math.dist(bal["anchor_m"], (0.0, 0.0, 0.0)) > MAX_ANCHOR_DISTANCE_M:
        raise ConfigError(
            f"{path}: balancer.anchor_m: more than {MAX_ANCHOR_DISTANCE_M:g} m from the world origin; the cell spans a few metres"
        )


def _physics_limits(physics: dict) -> dict:
    """The cell file's ``physics`` section as CellConfig fields, defaults for what it leaves out."""
    return {
        "max_tension_ratio": float(physics.get("max_tension_ratio", defaults.MAX_TENSION_RATIO)),
        "protective_stop_force_n": float(physics.get("protective_stop_force_n", defaults.PROTECTIVE_STOP_FORCE_N)),
        "protective_stop_torque_nm": float(physics.get("protective_stop_torque_nm", defaults.PROTECTIVE_STOP_TORQUE_NM)),
    }


def cell_digest(scene: CellConfig) -> str:
    """A hash of every file the cell is built from (:meth:`CellConfig.files`) and of the values set
    over them, for caches and plan files."""
    h = hashlib.sha256()
    for path in scene.files():
        h.update(Path(path).read_bytes())
    if scene.overrides:  # the values, not how they were written: 5 and 5.0, in any order, are one cell
        h.update(repr(sorted((k, float(v)) for k, v in scene.overrides)).encode())
    return h.hexdigest()[:16]


__getattr__ = renamed_names(
    __name__, {"SceneConfig": "CellConfig", "load_scene": "load_cell", "scene_digest": "cell_digest", "SCENE_SCHEMA": "CELL_SCHEMA"}, "0.10"
)


def settable_cell_keys() -> list[str]:
    """The cell file's physical scalars a bench ``--set`` grid may vary: the tool's mass, the
    balancer's pull and reach, the cable's size, weight, stiffness and damping."""
    sections = CELL_SCHEMA["properties"]
    return [
        f"{section}.{name}"
        for section in CELL_SETTABLE_SECTIONS
        for name, sub in sections[section]["properties"].items()
        if sub.get("type") == "number"
    ]


def _set_over(data: dict, overrides: tuple, path: Path) -> None:
    known = settable_cell_keys()
    for key, value in overrides:
        if key not in known:
            raise ConfigError(f"{path}: {key}: not a cell value that can be set over the file; settable: {', '.join(known)}")
        section, name = key.split(".")
        data[section][name] = value


def load_cell(path: Path | str | None = None, overrides: tuple = ()) -> CellConfig:
    """Load and validate a cell file (default: the repository's dual UR3, ``config/cells/dual_ur3.yaml``),
    with ``overrides`` ((dotted key, value), of :func:`settable_cell_keys`) set over its values."""
    path = Path(path) if path is not None else DEFAULT_CELL
    data = read_yaml(path)
    validate(data, CELL_SCHEMA, path)
    if overrides:  # the file is checked as written, then with the values set over it
        _set_over(data, tuple(overrides), path)
        validate(data, CELL_SCHEMA, path)
    _check_ranges(data, path)
    base = path.resolve().parent
    robot, tool, bal, table = data["robot"], data["tool"], data["balancer"], data["table"]
    arms = arms_from_dict(robot, base, path)
    return CellConfig(
        source=path,
        urdf=resolve_file(robot["urdf"], base, "robot.urdf", path) if "urdf" in robot else None,
        srdf=resolve_file(robot["srdf"], base, "robot.srdf", path) if "srdf" in robot else None,
        arms=arms,
        fixed_joints={k: float(v) for k, v in robot.get("fixed_joints", {}).items()},
        remove_links=tuple(robot.get("remove_links", ())),
        gripper_stroke=float(data["gripper"]["stroke_m"]),
        gripper_min_opening=float(data["gripper"].get("min_opening_m", 0.0)),
        gripper_boxes=gripper_boxes(data["gripper"], path),
        finger_joints=finger_joints(data["gripper"], arms, path),
        obstacles=obstacles_from_list(data.get("obstacles", []), base, path),
        poses=resolve_path(data["poses"], base, "poses", path) if "poses" in data else DEFAULT_CONFIG_DIR / "goals.yaml",
        grasps=resolve_path(data["grasps"], base, "grasps", path) if "grasps" in data else None,
        motion=motion_limits(data.get("motion", {}), data["gripper"], len(arms["left"].joints), path),
        table_top_z=float(table["top_z_m"]),
        table_x=tuple(table["x_m"]),
        table_y=tuple(table["y_m"]),
        table_thickness=float(table["thickness_m"]),
        tool_mesh=resolve_path(tool["mesh"], base, "tool.mesh", path),
        tool_parts=tuple(resolve_path(p, base, f"tool.collision_parts.{i}", path) for i, p in enumerate(tool["collision_parts"])),
        tool_mass=float(tool["mass_kg"]),
        anchor=np.asarray(bal["anchor_m"], dtype=float),
        min_extension=float(bal["min_extension_m"]),
        max_extension=float(bal["max_extension_m"]),
        tension=float(bal["tension_n"]),
        housing=housing(bal, path),
        stop_margin=float(bal.get("stop_margin_m", defaults.STOP_MARGIN_M)),
        max_exit_angle=math.radians(bal.get("max_exit_angle_deg", defaults.MAX_EXIT_ANGLE_DEG)),
        **_physics_limits(data.get("physics", {})),
        cable_radius=float(data["cable"]["radius_m"]),
        cable_exempt=float(data["cable"]["exempt_m"]),
        cable_clearance=float(data["cable"].get("clearance_m", defaults.CABLE_CLEARANCE_M)),
        hull_standoff=float(data["cable"].get("hull_standoff_m", defaults.HULL_STANDOFF_M)),
        cable_mass_per_m=float(data["cable"].get("mass_per_m_kg", defaults.CABLE_MASS_PER_M_KG)),
        cable_bending_stiffness=float(data["cable"].get("bending_stiffness_nm2", defaults.CABLE_BENDING_STIFFNESS_NM2)),
        cable_damping=float(data["cable"].get("damping_s", defaults.CABLE_DAMPING_S)),
        overrides=tuple(overrides),
    )
