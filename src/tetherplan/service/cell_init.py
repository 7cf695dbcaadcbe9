"""``tetherplan cell init``: a first cell file from an arm's URDF, as MoveIt's Setup Assistant starts a robot's config.

From the URDF alone it guesses what a cell file needs and says what it guessed:

- the arm's joints: the moving joints between the URDF's root and the flange, in order; its limits and velocity
  limits as the URDF gives them;
- the gripper: measured from what hangs below the flange (:mod:`tetherplan.cell.gripper_survey`);
- a layout: two copies of the arm (or a second URDF) upright on a bench, ``spacing`` apart along y and facing +x,
  a table in front of them 2 cm below their bases, the balancer above its middle;
- a home for each arm found by search: the gripper pointing down over the table, inside the limits, touching nothing;
- a poses file: a start in front of the left arm, goals in front of the right one and handovers between, each pose
  one the planner accepts (its pose checks: bending, the balancer's reach, the tool and cable clear, a grasp there),
  searched over the work height and distance until the first goal plans;
- the disabled link pairs, sampled once and written out as an SRDF beside the cell.

Nothing is written unless all of that succeeds: the files are made in a temporary folder, the plan to the first goal
is made there, and only then are the three files put in place.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml

from .. import defaults as D
from ..cell.collision import CollisionChecker
from ..cell.config import load_cell
from ..cell.gripper_survey import Survey, survey
from ..cell.ik import solve_ik
from ..cell.parts import ARMS, package_share_dir, resolve_file
from ..cell.query import CollisionQuery
from ..cell.robot import RobotModel
from ..cell.srdf import sample_disabled_pairs, srdf_text
from ..cell.workcell import WorkCell
from ..errors import ConfigError, TetherplanError
from ..files.disk import write_atomic
from ..io.task_file import task_from_dict
from ..regrasp.keyposes import KeyPose
from ..regrasp.planner import Planner

TABLE_BELOW_BASE_M = 0.02
ANCHOR_ABOVE_TABLE_M = 1.1
HOME_ABOVE_TABLE_M = (0.40, 0.35, 0.45, 0.30)  # tried in order
GOAL_ORIENTATIONS = ([0, 0, 0], [0, 90, 0], [90, 0, 0], [0, 0, 90], [0, -90, 0])  # rpy_deg, as config/goals.yaml's
HANDOVER_ORIENTATIONS = ([0, 0, 0], [0, 0, 90], [0, 0, 180], [0, 0, -90], [0, 90, 0], [90, 0, 0])
WORK_DISTANCES = (0.55, 0.45, 0.65, 0.5, 0.6)  # of the arm's reach, in front of its base
WORK_HEIGHTS = (0.25, 0.3, 0.2)  # m above the table
DEFAULT_VELOCITY_DEG_S = 90.0


@dataclass
class Layout:
    spacing_m: float = 0.7
    mount_height_m: float = 0.8
    ik: str = D.NUMERIC_IK


@dataclass
class Result:
    cell: Path
    poses: Path
    srdf: Path
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class _Arm:
    urdf: str  # as written into the cell file
    path: Path
    joints: list[str]
    velocity_deg_s: list[float]
    reach_m: float
    lower: np.ndarray
    upper: np.ndarray


def _read_arm(ref: str, flange: str, key: str) -> tuple[_Arm, pin.Model, pin.GeometryModel]:
    path = resolve_file(ref, Path.cwd(), key, "cell init")
    ref = ref if ref.startswith("package://") else str(path)  # the cell file is written elsewhere: no relative path
    try:
        model = pin.buildModelFromUrdf(str(path))
        geom = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.COLLISION, package_dirs=[str(package_share_dir())])
    except (RuntimeError, ValueError) as exc:
        raise ConfigError(f"{key}: Pinocchio cannot read {path}: {str(exc).splitlines()[0]}") from None
    if not model.existFrame(flange):
        raise ConfigError(f"--flange: {path} has no link {flange!r}")
    joints = _chain(model, model.frames[model.getFrameId(flange)].parentJoint, path)
    ids = [model.getJointId(j) for j in joints]
    velocity = [float(np.degrees(model.velocityLimit[model.idx_vs[j]])) for j in ids]
    velocity = [v if v > 0 else DEFAULT_VELOCITY_DEG_S for v in velocity]
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    origins = [data.oMi[j].translation for j in ids] + [data.oMf[model.getFrameId(flange)].translation]
    reach = float(sum(np.linalg.norm(b - a) for a, b in zip(origins, origins[1:])))
    lower = np.array([model.lowerPositionLimit[model.idx_qs[j]] for j in ids])
    upper = np.array([model.upperPositionLimit[model.idx_qs[j]] for j in ids])
    return _Arm(ref, path, joints, velocity, reach, lower, upper), model, geom


def _chain(model: pin.Model, joint: int, path: Path) -> list[str]:
    """The moving joints from the root to ``joint``, base first; each must be a revolute joint with limits."""
    out = []
    while joint > 0:
        kind, name = model.joints[joint].shortname(), model.names[joint]
        if not kind.startswith("JointModelR") or "Unbounded" in kind or kind.startswith("JointModelRUB"):
            raise ConfigError(
                f"--flange: {path}: joint {name!r} between the root and the flange is a {kind}; an arm's joints are revolute with limits"
            )
        q = model.idx_qs[joint]
        if not model.lowerPositionLimit[q] < model.upperPositionLimit[q]:
            raise ConfigError(f"--flange: {path}: joint {name!r} has no position limits in the URDF; an arm's joints need them")
        out.append(name)
        joint = model.parents[joint]
    if not out:
        raise ConfigError(f"--flange: {path}: no joint moves the flange")
    return out[::-1]


def _slower(arms: dict[str, _Arm]) -> list[float]:
    """Joint by joint, the lower of the two arms' velocity limits [deg/s]."""
    return [min(a, b) for a, b in zip(arms["left"].velocity_deg_s, arms["right"].velocity_deg_s)]


def _arm_entry(arm: _Arm, y: float, layout: Layout, home: np.ndarray, flange: str) -> dict:
    entry = {
        "urdf": arm.urdf,
        "mount": {"xyz": [0.0, round(y, 4), layout.mount_height_m]},
        "joints": arm.joints,
        "flange": flange,
        "ik": layout.ik,
        "home_deg": [round(float(np.degrees(x)), 3) for x in home],
    }
    if layout.ik != D.NUMERIC_IK:
        entry["base"] = "base"
    return entry


def _cell_data(arms: dict[str, _Arm], flanges: dict[str, str], layout: Layout, gripper: dict, homes: dict) -> dict:
    """The cell file's content (home: per arm, rad)."""
    reach = min(a.reach_m for a in arms.values())
    top = layout.mount_height_m - TABLE_BELOW_BASE_M
    half = layout.spacing_m / 2
    x0 = 0.2
    gripper = dict(gripper)
    fingers = gripper.pop("finger_joints", None)
    if fingers is not None:
        gripper["finger_joints"] = {arm: dict(fingers) for arm in ARMS}
    return {
        "robot": {
            "arms": {arm: _arm_entry(arms[arm], half if arm == "left" else -half, layout, homes[arm], flanges[arm]) for arm in ARMS},
            "srdf": "SRDF",
        },
        "poses": "POSES",
        "gripper": gripper,
        "motion": {"velocity_deg_s": [round(v, 2) for v in _slower(arms)]},  # one set for both arms: the slower's
        "table": {
            "top_z_m": round(top, 4),
            "x_m": [x0, round(x0 + reach, 3)],
            "y_m": [-round(half + 0.4, 3), round(half + 0.4, 3)],
            "thickness_m": 0.05,
        },  # fmt: skip
        "tool": {
            "mesh": "package://tetherplan/data/tool.stl",
            "collision_parts": ["package://tetherplan/data/tool_body.stl", "package://tetherplan/data/tool_handle.stl"],
            "mass_kg": 0.8,
        },
        "balancer": {
            "anchor_m": [round(x0 + reach / 2, 3), 0.0, round(top + ANCHOR_ABOVE_TABLE_M, 3)],
            "min_extension_m": 0.3,
            "max_extension_m": 1.4,
            "tension_n": 10.0,
        },  # fmt: skip
        "cable": {"radius_m": 0.004, "exempt_m": 0.03},
    }


def _write_cell(folder: Path, name: str, data: dict, poses: dict | None) -> Path:
    data = {**data, "robot": {**data["robot"], "srdf": f"{name}.srdf"}, "poses": f"{name}_poses.yaml"}
    (folder / f"{name}_poses.yaml").write_text(_dump(poses or _placeholder_poses(data)))
    path = folder / f"{name}.yaml"
    path.write_text(_dump(data))
    return path


class _NoAliases(yaml.SafeDumper):
    """Shared lists written out each time (tetherplan refuses YAML aliases)."""

    def ignore_aliases(self, data: object) -> bool:
        return True


def _dump(data: dict) -> str:
    return yaml.dump(data, Dumper=_NoAliases, sort_keys=False, default_flow_style=None, allow_unicode=True)


def _placeholder_poses(data: dict) -> dict:
    x = data["balancer"]["anchor_m"][0]
    z = data["table"]["top_z_m"] + 0.25
    pose = {"xyz": [x, 0.0, z], "rpy_deg": [0, 0, 0]}
    return {"start": pose, "goals": [pose], "handovers": [pose]}


def _down(xyz: np.ndarray, yaw_deg: float) -> np.ndarray:
    """A TCP pose at ``xyz`` with the gripper pointing straight down."""
    T = np.eye(4)
    T[:3, :3] = pin.utils.rotate("z", np.radians(yaw_deg)) @ pin.utils.rotate("x", np.pi)
    T[:3, 3] = xyz
    return T


def _homes(cell: WorkCell, notes: list[str]) -> dict[str, np.ndarray]:
    """Per arm, a configuration with the gripper down over the table in front of it, both touching nothing."""
    robot, scene = cell.robot, cell.config
    checker = cell.prepare(CollisionQuery(cable=False))
    x = (scene.table_x[0] + scene.anchor[0]) / 2
    for height in HOME_ABOVE_TABLE_M:
        found = {}
        for arm in ARMS:
            y = scene.arms[arm].world_T_mount[1, 3]
            for yaw in (0.0, 90.0, -90.0, 180.0):
                sols = solve_ik(robot, arm, _down(np.array([x, y, scene.table_top_z + height]), yaw), robot.arm_q(robot.q_home, arm))
                if len(sols):
                    found[arm] = sols[0]
                    break
        if len(found) == 2:
            q = robot.full_q(found["left"], found["right"])
            hits = checker.touching(q)
            if not hits:
                notes.append(
                    f"home: the grippers pointing down {100 * height:.0f} cm above the table, {100 * x:.0f} cm in front of the bases"
                )
                return found
    raise ConfigError("cell init: no collision-free home with the grippers down over the table was found; give --spacing or --mount-height")


def _accepted(cell_path: Path, cell: WorkCell, poses: dict) -> dict | None:
    """The poses the planner accepts (a start for the left arm, goals for the right, handovers for both); None if
    the start, or every goal, or every handover is refused."""
    task = task_from_dict({"name": "init", "start": poses["start"], "goals": poses["goals"], "handovers": poses["handovers"]},
                          cell_path, cell=cell_path)  # fmt: skip
    planner = Planner(cell, task)
    try:
        planner.check_start()
    except TetherplanError:
        return None
    goals = [g for g, T in zip(poses["goals"], task.goals) if _ok(lambda T=T: planner.check_pose(KeyPose("goal", "goal", T), "right"))]
    handovers = [
        h for k, (h, T) in enumerate(zip(poses["handovers"], task.handovers))
        if _ok(lambda T=T, k=k: _both_arms(planner, KeyPose(f"handover{k}", "handover", T)))
    ]  # fmt: skip
    return {"start": poses["start"], "goals": goals, "handovers": handovers} if goals and handovers else None


def _both_arms(planner: Planner, pose: KeyPose) -> None:
    planner.check_clearance(pose)
    for arm in ARMS:
        if not planner.nodes_at(pose, arm):
            raise ConfigError(f"{pose.name}: no grasp of the {arm} arm")


def _ok(check: "Callable[[], object]") -> bool:
    try:
        check()
    except TetherplanError:
        return False
    return True


def _candidate_poses(cell: WorkCell, reach: float, distance: float, height: float) -> dict:
    scene = cell.config
    x = round(float(distance * reach), 3)
    z = round(float(scene.table_top_z + height), 3)
    y = {arm: round(float(scene.arms[arm].world_T_mount[1, 3]) * 0.7, 3) for arm in ARMS}
    return {
        "start": {"xyz": [x, y["left"], z], "rpy_deg": [0, 0, -90]},
        "goals": [{"xyz": [x, y["right"], z], "rpy_deg": rpy} for rpy in GOAL_ORIENTATIONS],
        "handovers": [{"xyz": [x, 0.0, round(z + 0.05, 3)], "rpy_deg": rpy} for rpy in HANDOVER_ORIENTATIONS],
    }


def _plans(cell: WorkCell, cell_path: Path, poses: dict) -> dict | None:
    """The poses with a first goal that plans (the goals reordered so it is goal 1), or None."""
    for k, goal in enumerate(poses["goals"]):
        task = task_from_dict({"name": "init", "start": poses["start"], "goals": [goal], "handovers": poses["handovers"]},
                              cell_path, cell=cell_path)  # fmt: skip
        try:
            plan = Planner(cell, task).plan(seed=0, time_limit=60.0)
        except TetherplanError:
            continue
        if plan.status == "success":
            return {**poses, "goals": [goal, *poses["goals"][:k], *poses["goals"][k + 1 :]]}
    return None


def init_cell(urdf: str, flange: str, out: Path, layout: Layout, second: tuple[str, str] | None = None) -> Result:
    """Write ``out`` (the cell), ``out``'s ``_poses.yaml`` and ``.srdf`` beside it; see the module's docstring."""
    out = Path(out)
    if out.suffix not in (".yaml", ".yml"):
        raise ConfigError(f"--out: {out} is not a .yaml file")
    arms, flanges, gripper = _read_arms(urdf, flange, second)
    notes = [*gripper.notes, *_layout_notes(arms, layout)]
    provisional = {arm: np.clip((a.lower + a.upper) / 2, a.lower, a.upper) for arm, a in arms.items()}
    with tempfile.TemporaryDirectory(prefix="tetherplan-init-") as tmp:
        folder, name = Path(tmp), out.stem
        data = _cell_data(arms, flanges, layout, gripper.gripper, provisional)
        _sample_srdf(folder, name, data)
        homes = _homes(WorkCell.from_file(_write_cell(folder, name, data, None)), notes)
        data = _cell_data(arms, flanges, layout, gripper.gripper, homes)
        cell_path = _write_cell(folder, name, data, None)
        poses = _search_poses(WorkCell.from_file(cell_path), cell_path, arms["left"].reach_m, notes)
        _write_cell(folder, name, data, poses)
        return _put_in_place(folder, name, out, notes)


def _sample_srdf(folder: Path, name: str, data: dict) -> None:
    """The link pairs that need no check, sampled once (they do not depend on the home) and written as the cell's SRDF."""
    (folder / f"{name}.srdf").write_text(srdf_text(name, [], "<!-- none yet -->"))
    rows = sample_disabled_pairs(CollisionChecker(RobotModel(load_cell(_write_cell(folder, name, data, None)))))
    (folder / f"{name}.srdf").write_text(srdf_text(name, rows, "<!-- Written by tetherplan cell init (sampled link pairs). -->"))


def _read_arms(urdf: str, flange: str, second: tuple[str, str] | None) -> tuple[dict[str, _Arm], dict[str, str], Survey]:
    """Both arms (the second a copy of the first unless given) and their one gripper."""
    left, model, geom = _read_arm(urdf, flange, "--urdf")
    right, model_r, geom_r = _read_arm(*second, "--second-urdf") if second else (left, model, geom)
    if len(left.joints) != len(right.joints):
        raise ConfigError(
            f"--second-urdf: its arm has {len(right.joints)} joints, the first {len(left.joints)}; both arms need the same count"
        )
    gripper = survey(model, geom, flange, str(left.path))
    if second and survey(model_r, geom_r, second[1], str(right.path)).gripper != gripper.gripper:
        raise ConfigError("--second-urdf: its gripper differs from the first arm's; a cell has one gripper (give both arms the same)")
    return {"left": left, "right": right}, {"left": flange, "right": second[1] if second else flange}, gripper


def _layout_notes(arms: dict[str, _Arm], layout: Layout) -> list[str]:
    left = arms["left"]
    return [
        f"arm: {len(left.joints)} joints ({left.joints[0]} … {left.joints[-1]}), reach ~{left.reach_m:.2f} m, IK {layout.ik}",
        f"motion: the URDF's velocity limits ({', '.join(f'{v:.0f}' for v in _slower(arms))} deg/s); the acceleration "
        f"({np.degrees(D.ACCELERATION_RAD_S2):.0f} deg/s²) and the controller period ({1000 * D.CONTROLLER_PERIOD_S:g} ms) are defaults: "
        "a URDF holds neither, set them to the controller's",
        f"layout: the bases {layout.spacing_m:g} m apart at {layout.mount_height_m:g} m, a table 2 cm below them in front, the balancer "
        f"{ANCHOR_ABOVE_TABLE_M:g} m above it: move them to the real cell",
    ]


def _search_poses(cell: WorkCell, cell_path: Path, reach: float, notes: list[str]) -> dict:
    for height in WORK_HEIGHTS:
        for distance in WORK_DISTANCES:
            accepted = _accepted(cell_path, cell, _candidate_poses(cell, reach, distance, height))
            planned = accepted and _plans(cell, cell_path, accepted)
            if planned:
                notes.append(
                    f"poses: the work {100 * height:.0f} cm above the table, {100 * distance * reach:.0f} cm in front of the bases; "
                    f"{len(planned['goals'])} goals and {len(planned['handovers'])} handovers the planner accepts; goal 1 plans"
                )
                return planned
    raise ConfigError(
        "cell init: no start, goals and handovers the planner accepts (and a first goal that plans) were found in front of the arms"
    )


def _put_in_place(folder: Path, name: str, out: Path, notes: list[str]) -> Result:
    target = out.parent
    paths = {}
    for suffix in (".srdf", "_poses.yaml", ".yaml"):  # the cell last: a cell file is never left naming files not there
        source = folder / f"{name}{suffix}"
        text = source.read_text()
        if suffix == ".yaml":
            text = _header(notes) + text
        paths[suffix] = write_atomic(target / f"{name}{suffix}", text)
    return Result(paths[".yaml"], paths["_poses.yaml"], paths[".srdf"], notes)


def _header(notes: list[str]) -> str:
    lines = ["# Written by `tetherplan cell init`. What it guessed — check each against the robot:", *(f"# - {n}" for n in notes)]
    lines += ["# docs/config.md describes every key. Metres, degrees.", ""]
    return "\n".join(lines) + "\n"
