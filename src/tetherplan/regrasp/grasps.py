"""Antipodal parallel-jaw grasps on the tool mesh, cached on disk.

Contacts are sampled on the surface; a ray cast into the mesh along the inward normal finds
the opposite contact.  A pair is kept when both normals lie inside the friction cone about
the jaw axis and the width fits the stroke.  Each pair gives grasps rotated about the jaw
axis every ``ROLL_STEP_DEG`` and with both finger orders; grasps whose palm or fingers would
intersect the tool are dropped.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
from tqdm import tqdm

from ..cell.coal_model import mesh_bvh
from ..cell.geometry import invert, make_transform
from ..cell.meshes import face_normals, load_mesh, ray_hits, sample_surface_even
from ..cell.workcell import WorkCell
from ..errors import ConfigError
from ..files.cache import cached_arrays
from ..files.disk import digest
from ..files.schema import read_yaml, strict_object, validate

FRICTION = 0.5
ROLL_STEP_DEG = 30.0
MIN_WIDTH = 0.01
JAW_CLEARANCE = 0.005  # m each side: the fingers open this much wider than the width
PAIR_SPACING = 0.03  # m between the jaw centres of kept contact pairs


@dataclass(frozen=True)
class GripperShape:
    """The gripper's collision boxes in the TCP frame, read from the robot's geometry."""

    stroke: float
    min_opening: float  # the jaws close no further (fingers mounted for a wider range)
    palm: tuple  # (size (3,), centre (3,)) in the TCP frame
    finger: tuple  # (size (3,), z of centre) in the TCP frame

    def key(self) -> bytes:
        # The jaws close to a grasp's width and no further than min_opening (a rule of this database's keys since then).
        return repr(
            (round(self.stroke, 6), self.palm, self.finger) + ((round(self.min_opening, 6), "width>=min") if self.min_opening else ())
        ).encode()


@dataclass(frozen=True, eq=False)
class Grasp:
    tcp_T_tool: np.ndarray
    width: float  # jaw opening at contact, m

    @property
    def opening(self) -> float:
        return self.width + 2 * JAW_CLEARANCE


def gripper_shape(cell: WorkCell) -> GripperShape:
    """Palm and finger boxes of the left gripper expressed in its TCP frame: the collision model's, or with
    URDF fingers (``gripper.finger_joints``) the cell file's boxes, which then model the grasps alone."""
    robot, geom, scene = cell.robot, cell.collision.geom, cell.config
    tcp_T_wrist = pin.SE3(robot.wrist_T_tcp["left"]).inverse()
    rounded = lambda v: tuple(round(float(x), 6) for x in v)

    def box(name: str) -> tuple[tuple, tuple]:
        obj = geom.geometryObjects[geom.getGeometryId(name)]
        return rounded(2 * obj.geometry.halfSide), rounded((tcp_T_wrist * obj.placement).translation)

    if scene.finger_joints is None:
        palm, (finger_size, finger_centre) = box("left_gripper_palm"), box("left_finger_a")
    else:
        boxes, tcp_T_flange = scene.gripper_boxes, tcp_T_wrist * robot.model.frames[robot.arms["left"].tool0_frame].placement
        palm = rounded(boxes.palm_size), rounded(tcp_T_flange.act(np.asarray(boxes.palm_xyz, float)))
        finger_size, finger_centre = rounded(boxes.finger_size), rounded(tcp_T_flange.act(np.array([0.0, 0.0, boxes.finger_z])))
    return GripperShape(scene.gripper_stroke, scene.gripper_min_opening, palm, (finger_size, finger_centre[2]))


def _gripper_boxes(shape: GripperShape, opening: float) -> list[tuple[coal.Box, np.ndarray]]:
    """(box, tcp_T_box) pairs for the palm and both fingers at an opening."""
    (palm_size, palm_c), (finger_size, finger_z) = shape.palm, shape.finger
    out = [(coal.Box(*palm_size), make_transform(None, palm_c))]
    for sign in (1.0, -1.0):
        y = sign * (opening / 2 + finger_size[1] / 2)
        out.append((coal.Box(*finger_size), make_transform(None, (0.0, y, finger_z))))
    return out


def _tcp_frames(p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
    """tool_T_tcp (24,4,4) for every roll about the jaw axis p1->p2, both finger orders."""
    centre, y = (p1 + p2) / 2, (p2 - p1) / np.linalg.norm(p2 - p1)
    roll = np.radians(np.arange(0.0, 360.0, ROLL_STEP_DEG))[:, None]
    frames = []
    for axis in (y, -y):
        helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        z0 = np.cross(axis, helper)
        z0 /= np.linalg.norm(z0)
        z = np.cos(roll) * z0 + np.sin(roll) * np.cross(axis, z0)
        T = np.broadcast_to(np.eye(4), (len(roll), 4, 4)).copy()
        T[:, :3, 0], T[:, :3, 1], T[:, :3, 2], T[:, :3, 3] = np.cross(axis, z), axis, z, centre
        frames.append(T)
    return np.concatenate(frames)


def _antipodal_pairs(
    vertices: np.ndarray, faces: np.ndarray, samples: int, shape: GripperShape, seed: int
) -> list[tuple[np.ndarray, np.ndarray, float]]:
    stroke, narrowest = shape.stroke, max(MIN_WIDTH, shape.min_opening)  # the jaws close to the width, no further than min_opening
    points, face = sample_surface_even(vertices, faces, samples, seed)
    normal, _ = face_normals(vertices, faces)
    inward = -normal[face]
    origins = points + 1e-5 * inward
    ray, hit_face, t = ray_hits(vertices, faces, origins, inward, max_t=stroke)  # wider pairs do not fit
    hits = inward[ray] * t[:, None] + origins[ray]
    pairs: dict[int, tuple[np.ndarray, float, int]] = {}  # ray -> the opposite contact: its nearest fitting crossing
    for k in _database_order(hits, ray):
        width = float(np.linalg.norm(hits[k] - points[ray[k]]))
        if narrowest <= width <= stroke - 2 * JAW_CLEARANCE and not (ray[k] in pairs and pairs[ray[k]][1] < width):
            pairs[ray[k]] = (hits[k], width, hit_face[k])
    cos_cone = np.cos(np.arctan(FRICTION))
    out, cells = [], set()
    for r, (hit, width, f) in pairs.items():
        axis = (hit - points[r]) / width
        # One pair per PAIR_SPACING cell of jaw centre and axis keeps the database small.
        cell = tuple(np.round((hit + points[r]) / 2 / PAIR_SPACING).astype(int)) + tuple(np.round(np.abs(axis) * 2).astype(int))
        if inward[r] @ axis >= cos_cone and normal[f] @ axis >= cos_cone and cell not in cells:
            cells.add(cell)
            out.append((points[r], hit, width))
    return out


def _database_order(hits: np.ndarray, ray: np.ndarray) -> np.ndarray:
    """The distinct hits, in the order the database has always taken them (which pair stands
    for a cell depends on it): trimesh's ``ray.intersects_location``, which built it up to
    release 0.7, sorts the rows (hit point, ray) rounded to 1e-8 by their bytes."""
    rows = np.ascontiguousarray(np.round(np.column_stack([hits, ray]) * 10**8 - 1e-6).astype(np.int64))
    _, first = np.unique(rows.view(np.dtype((np.void, rows.itemsize * rows.shape[1]))).ravel(), return_index=True)
    return first


def sample_grasps(vertices: np.ndarray, faces: np.ndarray, shape: GripperShape, samples: int = 400, seed: int = 0) -> list[Grasp]:
    tool_bvh = mesh_bvh(vertices, faces)
    identity = coal.Transform3s()
    grasps, seen = [], set()
    for p1, p2, width in tqdm(_antipodal_pairs(vertices, faces, samples, shape, seed), desc="grasps", leave=False, disable=None):
        for tool_T_tcp in _tcp_frames(p1, p2):
            key = tuple(np.round(np.concatenate([tool_T_tcp[:3, 3] / 0.01, tool_T_tcp[:3, 1:].ravel() * 4])).astype(int))
            if key in seen:
                continue
            seen.add(key)
            if not _collides(tool_bvh, identity, tool_T_tcp, shape, width + 2 * JAW_CLEARANCE):
                grasps.append(Grasp(invert(tool_T_tcp), float(width)))
    return grasps


def _collides(
    tool_bvh: coal.BVHModelOBBRSS, identity: coal.Transform3s, tool_T_tcp: np.ndarray, shape: GripperShape, opening: float
) -> bool:
    for box, tcp_T_box in _gripper_boxes(shape, opening):
        T = tool_T_tcp @ tcp_T_box
        request, result = coal.CollisionRequest(), coal.CollisionResult()
        if coal.collide(tool_bvh, identity, box, coal.Transform3s(T[:3, :3], T[:3, 3]), request, result):
            return True
    return False


_MATRIX = {
    "type": "array",
    "items": {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4},
    "minItems": 4,
    "maxItems": 4,
}
GRASP_FILE_SCHEMA = strict_object(
    {
        "grasps": {
            "type": "array",
            "minItems": 1,
            "maxItems": 100_000,
            "items": strict_object({"tcp_T_tool": _MATRIX, "width_m": {"type": "number", "exclusiveMinimum": 0}}),
        }
    }
)
RIGID_TOL = 1e-6


def read_grasp_file(path: Path, shape: GripperShape) -> list[Grasp]:
    """A cell's own grasps (``grasps`` in the cell file): each a rigid ``tcp_T_tool`` and the jaw
    width at contact, which the gripper must open to (``width_m`` plus the clearance each side)."""
    data = read_yaml(path)
    validate(data, GRASP_FILE_SCHEMA, path)
    grasps = []
    for k, item in enumerate(data["grasps"]):
        T, width = np.array(item["tcp_T_tool"], dtype=float), float(item["width_m"])
        R = T[:3, :3]
        if not (np.allclose(R @ R.T, np.eye(3), atol=RIGID_TOL) and np.linalg.det(R) > 0 and np.allclose(T[3], [0, 0, 0, 1], atol=0)):
            raise ConfigError(f"{path}: grasps.{k}.tcp_T_tool: not a rigid transform (a rotation and a translation, last row 0 0 0 1)")
        opening = width + 2 * JAW_CLEARANCE
        if not (shape.min_opening <= width and opening <= shape.stroke):
            raise ConfigError(
                f"{path}: grasps.{k}.width_m: {width:g} m needs the jaws to close to it and open to {opening:g} m; the gripper spans "
                f"{shape.min_opening:g}–{shape.stroke:g} m"
            )
        grasps.append(Grasp(T, width))
    return grasps


def load_grasps(cell: WorkCell, samples: int = 400, seed: int = 0) -> list[Grasp]:
    """The tool's grasp database: the cell's grasp file, or sampled on the tool mesh for the gripper
    (from the cache when it matches the mesh and the gripper)."""
    if cell.config.grasps is not None:
        return read_grasp_file(cell.config.grasps, gripper_shape(cell))
    mesh_path = cell.config.tool_mesh
    shape = gripper_shape(cell)
    key = digest(mesh_path.read_bytes(), shape.key(), repr((samples, seed, FRICTION, ROLL_STEP_DEG)))

    def compute() -> dict[str, np.ndarray]:
        grasps = sample_grasps(*load_mesh(mesh_path), shape, samples, seed)
        return {"tcp_T_tool": np.array([g.tcp_T_tool for g in grasps]).reshape(-1, 4, 4), "width": np.array([g.width for g in grasps])}

    data = cached_arrays("grasps", key, compute, _valid_grasps)
    return [Grasp(T, float(w)) for T, w in zip(data["tcp_T_tool"], data["width"])]


def _valid_grasps(data: dict[str, np.ndarray]) -> bool:
    """Rigid transforms and positive widths, one per grasp (a damaged file can hold anything)."""
    T, w = data.get("tcp_T_tool"), data.get("width")
    if T is None or w is None or T.ndim != 3 or T.shape[1:] != (4, 4) or len(T) != len(w) or not np.all(np.isfinite(T)):
        return False
    R = T[:, :3, :3]
    return bool(np.allclose(R @ R.transpose(0, 2, 1), np.eye(3), atol=1e-6) and np.allclose(T[:, 3], [0, 0, 0, 1]) and np.all(w > 0))
