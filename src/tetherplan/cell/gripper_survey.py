"""A gripper measured from its URDF: what ``tetherplan cell init`` writes into a cell file's ``gripper`` section.

Everything that hangs from the flange is measured in the flange frame with the arm's joints at zero: the palm as the
box around the geometry no finger joint moves, a finger as the box around the geometry below one prismatic finger
joint.  Each finger joint's gain (how much the jaws' gap grows per metre of it) is +1 or -1 from the side its finger
is on and the way its axis points; both must lie along the flange's y, where the grasps close.  The gap with the
joints at zero is the distance between the fingers' inner faces; the stroke is what the joint limits allow.

With nothing below the flange (a bare UR tool flange), the gripper is the cell files' Robotiq-85-like boxes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin

from ..errors import ConfigError

AXIS_TOL = 1e-6
# The Robotiq-85-like gripper of config/cells/dual_ur3.yaml, for a flange with nothing below it.
DEFAULT_GRIPPER = {
    "stroke_m": 0.085,
    "palm": {"size_m": [0.065, 0.095, 0.10], "xyz_m": [0.0, 0.0, 0.05]},
    "finger": {"size_m": [0.022, 0.012, 0.06], "z_m": 0.13},
    "tcp_z_m": 0.15,
}
_PRISMATIC = {"JointModelPX": (1.0, 0.0, 0.0), "JointModelPY": (0.0, 1.0, 0.0), "JointModelPZ": (0.0, 0.0, 1.0)}


@dataclass
class Survey:
    """The cell file's ``gripper`` section, and what was measured or assumed, in words."""

    gripper: dict
    notes: list[str] = field(default_factory=list)


def _points(geometry: coal.CollisionGeometry) -> np.ndarray:
    """Points whose bounding box in any frame is the geometry's (a box's corners, a mesh's vertices, ...)."""
    if isinstance(geometry, coal.Box):
        h = np.asarray(geometry.halfSide)
        return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    if isinstance(geometry, coal.Sphere):
        return np.vstack([np.eye(3), -np.eye(3)]) * geometry.radius
    if isinstance(geometry, (coal.Cylinder, coal.Capsule)):
        a = np.linspace(0.0, 2 * np.pi, 32, endpoint=False)
        ring = np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)]) * geometry.radius
        tip = geometry.halfLength + (geometry.radius if isinstance(geometry, coal.Capsule) else 0.0)
        return np.vstack([ring + [0, 0, geometry.halfLength], ring - [0, 0, geometry.halfLength], [[0, 0, tip], [0, 0, -tip]]])
    if hasattr(geometry, "vertices"):
        return np.asarray(geometry.vertices(), dtype=float).reshape(-1, 3)
    raise ConfigError(f"cell init: cannot measure a {type(geometry).__name__} below the flange")


def _below(frames: pin.StdVec_Frame, frame: int, flange: int) -> bool:
    """Whether ``frame`` hangs from ``flange`` (through any joints)."""
    for _ in range(len(frames)):
        if frame == flange:
            return True
        parent = frames[frame].parentFrame
        if parent == frame:
            return False
        frame = parent
    return False


def _box(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = points.min(axis=0), points.max(axis=0)
    return (lo + hi) / 2.0, hi - lo


def survey(model: pin.Model, geom: pin.GeometryModel, flange: str, source: str) -> Survey:
    """The gripper hanging from link ``flange`` of the arm's URDF (``source`` names it in errors)."""
    if not model.existFrame(flange):
        raise ConfigError(f"--flange: {source} has no link {flange!r}")
    frames, f = model.frames, model.getFrameId(flange)
    data, gdata = model.createData(), pin.GeometryData(geom)
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    pin.updateGeometryPlacements(model, data, geom, gdata)
    flange_inv = data.oMf[f].inverse()
    fingers = [j for j in range(1, model.njoints) if _axis(model, j) is not None and _below(frames, _joint_frame(model, j), f)]
    per_body: dict[int, list[np.ndarray]] = {}
    for k, obj in enumerate(geom.geometryObjects):
        if not _below(frames, obj.parentFrame, f):
            continue
        placement = flange_inv * gdata.oMg[k]
        owner = next((j for j in fingers if obj.parentJoint == j), 0)
        per_body.setdefault(owner, []).append(_points(obj.geometry) @ placement.rotation.T + placement.translation)
    if not per_body:
        return Survey(dict(DEFAULT_GRIPPER), [f"nothing hangs from {flange!r}: the gripper is the dual UR3's Robotiq-85-like boxes"])
    if 0 not in per_body:
        raise ConfigError(f"--flange: below {flange!r} only finger geometry hangs; name the gripper's palm link")
    palm_c, palm_s = _box(np.vstack(per_body[0]))
    gripper = {"palm": {"size_m": _round(palm_s), "xyz_m": _round(palm_c)}}
    notes = [f"palm: the box around the geometry below {flange!r} that no finger moves ({_mm(palm_s)} mm)"]
    if not fingers:
        gripper.update({k: v for k, v in DEFAULT_GRIPPER.items() if k != "palm"})
        gripper["finger"] = {**DEFAULT_GRIPPER["finger"], "z_m": round(float(palm_c[2] + palm_s[2] / 2 + 0.03), 4)}
        gripper["tcp_z_m"] = round(gripper["finger"]["z_m"] + 0.02, 4)
        notes.append(
            "no prismatic finger joints below the flange: finger boxes of a Robotiq-85-like gripper set at the palm's end; check them"
        )
        return Survey(gripper, notes)
    gripper.update(_fingers(model, data, f, fingers, per_body, source, notes))
    return Survey(gripper, notes)


def _fingers(model: pin.Model, data: pin.Data, f: int, fingers: list[int], per_body: dict, source: str, notes: list[str]) -> dict:
    boxes = {j: _box(np.vstack(per_body[j])) for j in fingers if j in per_body}
    if len(boxes) < 2:
        raise ConfigError(f"--flange: {source}: the finger joints below the flange carry {len(boxes)} fingers' geometry, not two")
    gains, limits = {}, {}
    flange_R = data.oMf[f].rotation
    for j, (centre, _) in boxes.items():
        axis = flange_R.T @ data.oMi[j].rotation @ _axis(model, j)
        name = model.names[j]
        if abs(abs(axis[1]) - 1.0) > AXIS_TOL:
            raise ConfigError(
                f"--flange: {name} slides along {np.round(axis, 3).tolist()} in the flange frame, not its y: name the gripper's own frame"
            )
        gains[name] = 1 if np.sign(axis[1]) == np.sign(centre[1]) else -1
        q = model.idx_qs[j]
        limits[name] = (float(model.lowerPositionLimit[q]), float(model.upperPositionLimit[q]))
    outer = [boxes[j] for j in boxes if boxes[j][0][1] > 0], [boxes[j] for j in boxes if boxes[j][0][1] < 0]
    if not outer[0] or not outer[1]:
        raise ConfigError(f"--flange: {source}: the fingers are not on both sides of the flange's y axis")
    inner_pos = min(c[1] - s[1] / 2 for c, s in outer[0])
    inner_neg = max(c[1] + s[1] / 2 for c, s in outer[1])
    zero = max(0.0, float(inner_pos - inner_neg))
    # An opening o puts joint i at k_i (o - zero) / Σk² (every gain ±1: Σk² is the count), so joint i allows
    # openings from zero + n·min(k_i·lo, k_i·hi) to zero + n·max(k_i·lo, k_i·hi); the jaws have what all allow.
    n = float(len(gains))
    spans = [sorted((gains[name] * lo, gains[name] * hi)) for name, (lo, hi) in limits.items()]
    stroke = zero + n * min(hi for _, hi in spans)
    least = max(zero + n * max(lo for lo, _ in spans), zero)
    if stroke <= least:
        raise ConfigError(f"--flange: {source}: the finger joints' limits leave the jaws no range to open over")
    centre, size = next(iter(boxes.values()))
    notes.append(
        f"fingers: {', '.join(f'{n} (gain {k:+d})' for n, k in gains.items())}; the jaws' gap {1000 * zero:.1f} mm with them at 0, "
        f"{1000 * stroke:.1f} mm at their limits; a finger {_mm(size)} mm"
    )
    tcp = _tcp_z(model, data, f)
    if tcp is None:
        tcp = float(centre[2] + size[2] / 4)
        notes.append(f"TCP: no frame named *tcp* below the flange; set {1000 * tcp:.0f} mm out, a quarter of the finger from its middle")
    out = {
        "stroke_m": round(float(stroke), 4),
        "finger": {"size_m": _round(size), "z_m": round(float(centre[2]), 4)},
        "tcp_z_m": round(float(tcp), 4),
        "finger_joints": gains,
        "zero_opening_m": round(zero, 4),
    }
    if least > 0.0:
        out["min_opening_m"] = round(float(least), 4)
    return out


def _tcp_z(model: pin.Model, data: pin.Data, f: int) -> float | None:
    for k, frame in enumerate(model.frames):
        if "tcp" in frame.name.lower() and k != f and _below(model.frames, k, f):
            offset = data.oMf[f].inverse() * data.oMf[k]
            if np.linalg.norm(offset.translation[:2]) < 1e-6:
                return float(offset.translation[2])
    return None


def _axis(model: pin.Model, j: int) -> np.ndarray | None:
    """A prismatic joint's axis in its own frame (None: not a prismatic joint)."""
    kind = model.joints[j].shortname()
    if kind in _PRISMATIC:
        return np.array(_PRISMATIC[kind])
    if kind == "JointModelPrismaticUnaligned":
        return np.asarray(model.joints[j].extract().axis, dtype=float)
    return None


def _joint_frame(model: pin.Model, j: int) -> int:
    return model.getFrameId(model.names[j], pin.FrameType.JOINT)


def _round(v: np.ndarray) -> list[float]:
    return [round(float(x), 4) + 0.0 for x in v]  # + 0.0: no "-0.0" in the file


def _mm(v: np.ndarray) -> str:
    return " × ".join(f"{1000 * x:.0f}" for x in v)
