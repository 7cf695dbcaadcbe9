"""The cell's robot description: one URDF text built from the cell file at load time.

Composed cells join each arm's own URDF (its links and joints prefixed ``left_``/``right_``) at
a ``world`` link through a fixed ``{arm}_mount`` joint; a one-URDF cell's text is read as it
is, a mount pose written into the joint the cell file names.  Then the cell file's joint limits
replace the URDF's, the links it removes go (stock fingers its gripper boxes replace), every
moving joint in neither arm (a head, a gripper's fingers) becomes a fixed joint at its
``robot.fixed_joints`` value (the fingers of ``gripper.finger_joints`` at the open stroke, keeping
their axes for the collision model to slide them along), the gripper boxes (when the cell file gives them
and names no finger joints; with finger joints only the TCP) hang from each flange, and every obstacle and the balancer's housing becomes a link fixed to the root: the collision model, the viewer and
the MuJoCo replay all read the same bodies from the same text.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import ConfigError
from .config import CellConfig
from .parts import HOUSING_NAME, ArmConfig, GripperBoxes, Obstacle

WORLD = "world"
RESERVED = ("tool", "cable", "table")  # the collision model's bodies besides the robot's links
RESERVED_PREFIXES = ("tool_", "cable_")


MOVING = ("revolute", "continuous", "prismatic")


def _fmt(values: "np.typing.ArrayLike") -> str:
    return " ".join(f"{v:.6g}" for v in values)


def _exact(values: "np.typing.ArrayLike") -> str:
    return " ".join(repr(float(v)) for v in values)


def _body(robot: ET.Element, name: str, shape: tuple[str, dict] | None = None, xyz: str = "0 0 0", rpy: str = "0 0 0") -> None:
    """A link; with a ``shape`` (URDF geometry tag and attributes) its visual and collision at (xyz, rpy)."""
    link = ET.SubElement(robot, "link", name=name)
    if shape is None:
        return
    for tag in ("visual", "collision"):
        el = ET.SubElement(link, tag)
        ET.SubElement(el, "origin", xyz=xyz, rpy=rpy)
        ET.SubElement(ET.SubElement(el, "geometry"), shape[0], **shape[1])


def _fixed(robot: ET.Element, name: str, parent: str, child: str, xyz: str = "0 0 0", rpy: str = "0 0 0") -> None:
    joint = ET.SubElement(robot, "joint", name=name, type="fixed")
    ET.SubElement(joint, "origin", xyz=xyz, rpy=rpy)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)


def _parse_urdf(path: Path) -> ET.Element:
    """A URDF file's tree, its mesh paths made absolute (the text is parsed away from its folder):
    relative ones against the file's folder, ``package://PKG/...`` against the folder named PKG that
    holds the file (ROS's layout; example-robot-data's own URIs are left to its share directory)."""
    try:
        urdf = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ConfigError(f"{path}: not a URDF: {exc}") from None
    for mesh in urdf.iter("mesh"):
        name = mesh.get("filename", "")
        if name.startswith("package://"):
            package, _, rest = name[len("package://") :].partition("/")
            root = next((d for d in path.resolve().parents if d.name == package), None)
            if root is not None:
                mesh.set("filename", str(root / rest))
        elif name and "://" not in name and not Path(name).is_absolute():
            mesh.set("filename", str((path.parent / name).resolve()))
    return urdf


def _root_link(urdf: ET.Element) -> str:
    children = {c.get("link") for c in urdf.findall("joint/child")}
    roots = [link.get("name") for link in urdf.findall("link") if link.get("name") not in children]
    return roots[0] if roots else ""


def _copy_arm(robot: ET.Element, arm: ArmConfig) -> str:
    """The arm's links and joints, prefixed, into ``robot``; returns its (prefixed) root link.
    A ``world`` link the arm's URDF fixes itself to is dropped: the mount takes its place."""
    urdf = _parse_urdf(arm.urdf)
    root = _root_link(urdf)
    dropped = {WORLD} if root == WORLD else set()
    for el in urdf:
        if el.tag == "joint" and el.find("parent") is not None and el.find("parent").get("link") in dropped:
            root = el.find("child").get("link")
            continue
        if el.tag not in ("link", "joint") or el.get("name") in dropped:
            continue
        el = ET.fromstring(ET.tostring(el))
        el.set("name", arm.prefix + el.get("name"))
        for ref in el.iter():
            if ref.tag in ("parent", "child"):
                ref.set("link", arm.prefix + ref.get("link"))
            elif ref.tag == "mimic":  # the copy's fingers follow their own copy
                ref.set("joint", arm.prefix + ref.get("joint", ""))
        for vis in el.findall("visual"):
            for mat in vis.findall("material"):
                vis.remove(mat)  # material names clash between two copies of one arm
        robot.append(el)
    return arm.prefix + root


def _mount_origin(T: np.ndarray) -> dict:
    return {"xyz": _exact(T[:3, 3]), "rpy": _exact(pin.rpy.matrixToRpy(T[:3, :3]))}


def _check_flange(robot: ET.Element, arm: ArmConfig, scene: CellConfig) -> None:
    if not any(link.get("name") == arm.flange for link in robot.findall("link")):
        raise ConfigError(f"{scene.source}: robot.arms.{arm.name}.flange: the robot has no link {arm.flange!r}")


def _add_gripper(robot: ET.Element, arm: str, flange: str, scene: CellConfig) -> None:
    """The cell file's gripper boxes at the flange, open; with URDF fingers (``gripper.finger_joints``) only its TCP:
    the URDF's own gripper links collide, and the boxes model the grasps alone."""
    boxes, stroke = scene.gripper_boxes, scene.gripper_stroke
    if scene.finger_joints is None:
        _add_boxes(robot, arm, flange, boxes, stroke)
    _body(robot, f"{arm}_tcp")
    _fixed(robot, f"{arm}_tcp_joint", flange, f"{arm}_tcp", xyz=_fmt((0, 0, boxes.tcp_z)))


def _add_boxes(robot: ET.Element, arm: str, flange: str, boxes: GripperBoxes, stroke: float) -> None:
    _body(robot, f"{arm}_gripper_palm", ("box", {"size": _fmt(boxes.palm_size)}), xyz=_fmt(boxes.palm_xyz))
    _fixed(robot, f"{arm}_gripper_palm_joint", flange, f"{arm}_gripper_palm")
    for side, sign in (("a", 1.0), ("b", -1.0)):
        y = sign * (stroke / 2 + boxes.finger_size[1] / 2)  # open: each finger half the stroke off the centre
        name = f"{arm}_finger_{side}"
        _body(robot, name, ("box", {"size": _fmt(boxes.finger_size)}))
        _fixed(robot, f"{name}_joint", flange, name, xyz=_fmt((0, y, boxes.finger_z)))


def _geometry(o: Obstacle) -> tuple[str, dict]:
    if o.kind == "box":
        return "box", {"size": _exact(o.size)}
    if o.kind == "cylinder":
        return "cylinder", {"radius": repr(o.size[0]), "length": repr(o.size[1])}
    if o.kind == "sphere":
        return "sphere", {"radius": repr(o.size[0])}
    return "mesh", {"filename": str(o.mesh), "scale": _exact(o.scale)}


def _add_obstacles(robot: ET.Element, scene: CellConfig, root: str) -> None:
    for o in (*scene.obstacles, scene.housing):
        # The obstacle's link sits at the root; its geometry carries the pose (so the link has no joint to move).
        _body(robot, o.name, _geometry(o), **_mount_origin(o.world_T_obstacle))
        _fixed(robot, f"{o.name}_joint", root, o.name)


def _owner_key(scene: CellConfig, name: str) -> str:
    """The cell file key that put a link or joint of this name into the robot."""
    for k, o in enumerate(scene.obstacles):
        if name in (o.name, f"{o.name}_joint"):
            return f"obstacles.{k}.name"
    if name in (HOUSING_NAME, f"{HOUSING_NAME}_joint"):
        return "balancer.housing"
    if any(name.startswith(f"{arm}_") and ("gripper" in name or "finger" in name or "tcp" in name) for arm in scene.arms):
        return "gripper"
    return "robot.urdf" if scene.urdf is not None else "robot.arms"


def _check_names(robot: ET.Element, scene: CellConfig) -> None:
    """One link and one joint per name, and none a name the collision model keeps for its own bodies."""
    for tag in ("link", "joint"):
        seen: set[str] = set()
        for el in robot.findall(tag):
            name = el.get("name")
            if name in seen:
                raise ConfigError(f"{scene.source}: {_owner_key(scene, name)}: the robot has another {tag} named {name!r}")
            if tag == "link" and (name in RESERVED or name.startswith(RESERVED_PREFIXES)):
                raise ConfigError(
                    f"{scene.source}: {_owner_key(scene, name)}: a link may not be named {name!r} (tool, cable, table and tool_/cable_ name the cell's own bodies)"
                )
            seen.add(name)


def _write_arm(joints: dict, arm: ArmConfig, source: str) -> None:
    """The arm's mount pose and joint limits (the cell file's) into the URDF's joints; a continuous
    joint becomes a revolute one, within the cell file's limits or one turn each way."""
    for name in arm.joints:
        if name not in joints:
            raise ConfigError(f"{source}: robot.arms.{arm.name}.joints: the URDF has no joint {name!r}")
    if arm.mount_joint is not None and arm.urdf is None:
        mount = joints.get(arm.mount_joint)
        if mount is None or mount.get("type") != "fixed":
            raise ConfigError(f"{source}: robot.arms.{arm.name}.mount_joint: the URDF has no fixed joint {arm.mount_joint!r}")
        origin = mount.find("origin") if mount.find("origin") is not None else ET.SubElement(mount, "origin")
        for key, value in _mount_origin(arm.world_T_mount).items():
            origin.set(key, value)
    for k, name in enumerate(arm.joints):
        joint = joints[name]
        limit = joint.find("limit")
        if joint.get("type") == "continuous":
            joint.set("type", "revolute")
            if limit is None:
                limit = ET.SubElement(joint, "limit", effort="0", velocity="0")
            limit.set("lower", repr(-2 * np.pi)), limit.set("upper", repr(2 * np.pi))
        if arm.lower is not None:
            if limit is None:
                limit = ET.SubElement(joint, "limit", effort="0", velocity="0")
            limit.set("lower", repr(float(arm.lower[k])))
            limit.set("upper", repr(float(arm.upper[k])))


def _remove_links(robot: ET.Element, scene: CellConfig) -> None:
    """The links ``robot.remove_links`` names, everything hanging from them, and the joints to them."""
    children: dict[str, list[str]] = {}
    for joint in robot.findall("joint"):
        children.setdefault(joint.find("parent").get("link"), []).append(joint.find("child").get("link"))
    links = {link.get("name"): link for link in robot.findall("link")}
    gone: set[str] = set()
    for k, name in enumerate(scene.remove_links):
        if name not in links:
            raise ConfigError(f"{scene.source}: robot.remove_links.{k}: the URDF has no link {name!r}")
        stack = [name]
        while stack:
            link = stack.pop()
            gone.add(link)
            stack.extend(children.get(link, []))
    for el in list(robot):
        if (el.tag == "link" and el.get("name") in gone) or (el.tag == "joint" and el.find("child").get("link") in gone):
            robot.remove(el)


def _origin(joint: ET.Element) -> np.ndarray:
    origin = joint.find("origin")
    xyz = [float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()]
    rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = pin.rpy.rpyToMatrix(*rpy), xyz
    return T


def _check_chains(robot: ET.Element, scene: CellConfig) -> None:
    """Each arm's listed joints are the moving joints between the URDF's root and its flange: a fixed joint listed
    cannot move, and a moving one left out would be frozen at 0 unnoticed (unless ``robot.fixed_joints`` holds it)."""
    joints = {j.get("name"): j for j in robot.findall("joint")}
    by_child = {j.find("child").get("link"): j for j in joints.values() if j.find("child") is not None}
    for arm in scene.arms.values():
        key = f"{scene.source}: robot.arms.{arm.name}.joints"
        for name in arm.joints:
            if name in joints and joints[name].get("type") == "fixed":
                raise ConfigError(f"{key}: {name.removeprefix(arm.prefix)!r} is a fixed joint in the URDF; list the arm's moving joints")
        link, seen = arm.flange, set()
        while link in by_child and link not in seen:
            seen.add(link)
            joint = by_child[link]
            name = joint.get("name")
            if joint.get("type") in MOVING and name not in arm.joints and name not in scene.fixed_joints:
                own = name.removeprefix(arm.prefix)
                raise ConfigError(
                    f"{key}: {own!r} moves {arm.flange.removeprefix(arm.prefix)!r} but is not listed; "
                    f"list it, or hold it still with robot.fixed_joints.{name}"
                )
            link = joint.find("parent").get("link")


def _fix_joints(robot: ET.Element, scene: CellConfig) -> None:
    """Every moving joint in neither arm becomes a fixed one at ``robot.fixed_joints`` (0 otherwise):
    the planner's configuration is the two arms' joints."""
    arm_joints = {name for arm in scene.arms.values() for name in arm.joints}
    joints = {j.get("name"): j for j in robot.findall("joint")}
    fingers = _finger_values(robot, joints, scene)
    for name in scene.fixed_joints:
        if name not in joints or joints[name].get("type") == "fixed":
            raise ConfigError(f"{scene.source}: robot.fixed_joints.{name}: the URDF has no such moving joint")
        if name in arm_joints:
            raise ConfigError(f"{scene.source}: robot.fixed_joints.{name}: a joint of an arm cannot be fixed")
    for name, joint in joints.items():
        kind = joint.get("type")
        if kind == "fixed" or name in arm_joints:
            continue
        if kind not in ("revolute", "continuous", "prismatic"):
            raise ConfigError(f"{scene.source}: robot: joint {name!r} is {kind}; only revolute and prismatic joints can be held fixed")
        axis_el = joint.find("axis")
        axis = np.array([float(v) for v in (axis_el.get("xyz", "1 0 0") if axis_el is not None else "1 0 0").split()])
        axis /= np.linalg.norm(axis)
        value = fingers.get(name, scene.fixed_joints.get(name, 0.0))  # metres for a prismatic joint, degrees otherwise
        motion = np.eye(4)
        if kind == "prismatic":
            motion[:3, 3] = axis * value
        else:
            motion[:3, :3] = pin.AngleAxis(np.radians(value), axis).matrix()
        parent_T_child = _origin(joint) @ motion
        # A finger keeps its axis (a fixed joint's is ignored by URDF readers): the collision model slides it along it.
        dropped = ("origin", "limit", "dynamics", "mimic", "safety_controller", "calibration", *(() if name in fingers else ("axis",)))
        for el in list(joint):
            if el.tag in dropped:
                joint.remove(el)
        joint.set("type", "fixed")
        joint.insert(0, ET.Element("origin", **_mount_origin(parent_T_child)))


def _finger_values(robot: ET.Element, joints: dict[str, ET.Element], scene: CellConfig) -> dict[str, float]:
    """Each finger joint (``gripper.finger_joints``) at the open gripper, checked: a prismatic joint below its
    arm's flange whose limits span the gripper's range."""
    if scene.finger_joints is None:
        return {}
    by_child = {j.find("child").get("link"): j for j in robot.findall("joint")}
    listed = {name: arm for arm, gains in scene.finger_joints.gains.items() for name, _ in gains}
    out = {}
    for arm, gains in scene.finger_joints.gains.items():
        flange, prefix = scene.arms[arm].flange, scene.arms[arm].prefix
        for name, _ in gains:
            key = f"{scene.source}: gripper.finger_joints.{arm}.{name.removeprefix(prefix)}"
            joint = joints.get(name)
            if joint is None or joint.get("type") != "prismatic":
                raise ConfigError(f"{key}: the URDF has no prismatic joint of that name")
            if name in scene.fixed_joints:
                raise ConfigError(f"{key}: also in robot.fixed_joints; a finger joint is set by the opening")
            _check_finger_place(joint, by_child, listed, flange, f"{key}: the joint", arm)
            ends = (scene.gripper_min_opening, scene.gripper_stroke)
            _check_finger_limits(joint, key, [scene.finger_joints.values(arm, o)[name] for o in ends])
            if joint.find("axis") is None:  # URDF's default, written out: the collision model reads it
                ET.SubElement(joint, "axis", xyz="1 0 0")
        out.update(scene.finger_joints.values(arm, scene.gripper_stroke))
    _check_mimics(joints, scene, listed)
    return out


def _check_mimics(joints: dict[str, ET.Element], scene: CellConfig, listed: dict[str, str]) -> None:
    """A joint the URDF makes follow a finger joint is a finger joint too, its gain the multiplier times the
    leader's: the opening sets every finger, as the URDF couples them."""
    gains = {name: k for arm_gains in scene.finger_joints.gains.values() for name, k in arm_gains}
    for name, joint in joints.items():
        mimic = joint.find("mimic")
        leader = mimic.get("joint") if mimic is not None else None
        if name in listed and leader is not None and leader not in listed:
            arm = listed[name]
            raise ConfigError(
                f"{scene.source}: gripper.finger_joints.{arm}.{name.removeprefix(scene.arms[arm].prefix)}: the URDF makes it follow "
                f"{leader.removeprefix(scene.arms[arm].prefix)!r}; list that joint too (held still, it would break the coupling)"
            )
        if leader not in listed:
            continue
        arm, prefix = listed[leader], scene.arms[listed[leader]].prefix
        own, lead = name.removeprefix(prefix), leader.removeprefix(prefix)
        if name not in listed:
            raise ConfigError(
                f"{scene.source}: gripper.finger_joints.{arm}: {own!r} mimics finger joint {lead!r}; list it too, with its gain "
                "(a gripper whose fingers follow through a revolute linkage cannot be modelled here)"
            )
        multiplier, offset = float(mimic.get("multiplier", "1")), float(mimic.get("offset", "0"))
        if offset != 0.0 or abs(gains[name] - multiplier * gains[leader]) > 1e-9:
            raise ConfigError(
                f"{scene.source}: gripper.finger_joints.{arm}.{own}: the URDF makes it follow {lead!r} × {multiplier:g} "
                f"(offset {offset:g}); its gain must be {multiplier * gains[leader]:g} with no offset"
            )


def _check_finger_place(joint: ET.Element, by_child: dict, listed: dict, flange: str, what: str, arm: str) -> None:
    """A finger joint hangs from its arm's flange through fixed joints and no other finger joint."""
    link = joint.find("parent").get("link")
    while link != flange and link in by_child:
        above = by_child[link]
        if above.get("name") in listed:
            raise ConfigError(f"{what} hangs from finger joint {above.get('name')!r}; list the fingers' own joints, not nested ones")
        link = above.find("parent").get("link")
    if link != flange:
        raise ConfigError(f"{what} does not hang from the {arm} arm's flange {flange!r}")


def _check_finger_limits(joint: ET.Element, key: str, values: list[float]) -> None:
    limit = joint.find("limit")
    if limit is None:
        return
    lower, upper = float(limit.get("lower", "0")), float(limit.get("upper", "0"))
    for v in values:
        if not lower - 1e-9 <= v <= upper + 1e-9:
            raise ConfigError(
                f"{key}: the gripper's range (gripper.min_opening_m to gripper.stroke_m) puts the joint at {v:.6g} m, "
                f"outside its limits {lower:g}–{upper:g} m"
            )


def _composed(scene: CellConfig) -> ET.Element:
    robot = ET.Element("robot", name=scene.source.stem)
    _body(robot, WORLD)
    _add_obstacles(robot, scene, WORLD)
    for arm in scene.arms.values():
        arm_root = _copy_arm(robot, arm)
        _fixed(robot, arm.mount_joint, WORLD, arm_root, **_mount_origin(arm.world_T_mount))
        _check_flange(robot, arm, scene)
        if scene.gripper_boxes is not None:
            _add_gripper(robot, arm.name, arm.flange, scene)
    _remove_links(robot, scene)
    return robot


def _one_urdf(scene: CellConfig) -> ET.Element:
    robot = _parse_urdf(scene.urdf)
    _remove_links(robot, scene)
    _add_obstacles(robot, scene, _root_link(robot))
    for arm in scene.arms.values():
        _check_flange(robot, arm, scene)
        if scene.gripper_boxes is not None:
            _add_gripper(robot, arm.name, arm.flange, scene)
    return robot


def cell_urdf(scene: CellConfig) -> str:
    """The robot description the whole cell is built from, as URDF text."""
    robot = _composed(scene) if scene.urdf is None else _one_urdf(scene)
    _check_names(robot, scene)
    joints = {j.get("name"): j for j in robot.findall("joint")}
    for arm in scene.arms.values():
        _write_arm(joints, arm, str(scene.source))  # before the other joints are fixed: a mount joint must be fixed already
    _check_chains(robot, scene)
    _fix_joints(robot, scene)
    return ET.tostring(robot, encoding="unicode")
