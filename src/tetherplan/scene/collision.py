"""Coal collision checking of the work cell: both arms, grippers, frame, table, tool and cable.

One geometry model holds everything.  Arm links are the convex hulls of example-robot-data's
collision meshes (conservative, and GJK on hulls is what makes batches fast); the table is a
box; the tool is its convex parts; the cable is a few overlapping capsules, each
carried by a free-flyer joint appended to the 12-dof model, so a cable whose length and
direction change with every state still goes through the same batched C++ call as the arms.

A :class:`CollisionQuery` fixes what does not change during one motion (who holds the tool,
with which grasp, the gripper openings, which arms move); :meth:`CollisionChecker.prepare`
turns it into a :class:`PreparedChecker` whose :meth:`~PreparedChecker.check` takes a batch of
12-dof configurations and returns one boolean per configuration in one call into C++.
"""

from __future__ import annotations

import itertools
import xml.etree.ElementTree as ET
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from .. import kernels
from .config import SceneConfig
from .meshes import load_mesh
from .robot import ARMS, RobotModel

FINGERS = ("finger_a", "finger_b")
TOOL_PREFIX = "tool_"
CABLE_PREFIX = "cable_"
# Broad-phase pools kept per checker (least recently used dropped): one per pair list and
# finger opening, ~7 MB each.  A plan uses 12-18 and building one takes 1.5-4 ms, so a process
# that plans again (a bench worker, a service) keeps those of its last few plans.
MAX_POOLS = 48


@dataclass(frozen=True, eq=False)
class CollisionQuery:
    """What stays fixed while checking a batch.

    ``holding``: the arm holding the tool, or None when it rests at ``world_T_tool``
    (None there too: no tool in the cell).  ``tcp_T_tool``: the grasp.  ``openings``: jaw
    opening per arm in metres.  ``touching``: arms whose fingers may touch the tool (the
    holder, and an arm closing on it in a handover).  ``moving``: arms whose links can move;
    pairs of bodies that are both static are not checked.
    """

    holding: str | None = None
    tcp_T_tool: np.ndarray | None = None
    world_T_tool: np.ndarray | None = None
    openings: dict = field(default_factory=dict)
    touching: frozenset = frozenset()
    moving: frozenset = frozenset(ARMS)
    cable: bool = True
    tool_moves: bool | None = None  # None: it moves when its holder does; True: poses come per state

    @property
    def has_tool(self) -> bool:
        return self.holding is not None or self.world_T_tool is not None or bool(self.tool_moves)

    @property
    def tool_moving(self) -> bool:
        if self.tool_moves is not None:
            return self.tool_moves
        return self.holding is not None and self.holding in self.moving

    def pool_key(self) -> tuple:
        """What the pair list and the finger placement depend on (not where the tool is)."""
        openings = tuple(sorted((k, round(float(v), 6)) for k, v in self.openings.items()))
        return (self.has_tool, self.tool_moving, openings, self.touching, self.moving, self.cable)


def mesh_bvh(vertices: np.ndarray, faces: np.ndarray) -> coal.BVHModelOBBRSS:
    """The triangle mesh as a Coal BVH (exact, slower than a hull; for offline checks)."""
    bvh = coal.BVHModelOBBRSS()
    verts = coal.StdVec_Vec3s()
    verts.extend(list(np.asarray(vertices, dtype=float)))
    tris = coal.StdVec_Triangle()
    tris.extend([coal.Triangle(int(a), int(b), int(c)) for a, b, c in faces])
    bvh.beginModel(len(faces), len(vertices))
    bvh.addSubModel(verts, tris)
    bvh.endModel()
    return bvh


def read_disabled_pairs(srdf_path: Path | str) -> set[frozenset]:
    root = ET.parse(srdf_path).getroot()
    return {frozenset((d.get("link1"), d.get("link2"))) for d in root.iter("disable_collisions")}


def _hull(geometry: coal.BVHModelBase) -> coal.ConvexBase:
    geometry.buildConvexHull(True, "Qt")
    return geometry.convex


def _hull_of(vertices: np.ndarray) -> coal.ConvexBase:
    points = coal.StdVec_Vec3s()
    points.extend(list(np.asarray(vertices, dtype=float)))
    return coal.Convex.convexHull(points, False, "Qt")


class CollisionChecker:
    """The work cell's geometry; :meth:`prepare` specialises it for one query."""

    def __init__(self, robot: RobotModel):
        self.robot = robot
        scene = robot.scene
        self.model = pin.Model(robot.model)
        # Overlapping pieces of one length cover any cable from the shortest to the longest.
        self.piece_length = scene.min_extension - scene.cable_exempt
        self.n_pieces = int(np.ceil((scene.max_extension - scene.cable_exempt) / self.piece_length))
        self.tool_joint = self.model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "tool")
        self.cable_joints = [
            self.model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), f"{CABLE_PREFIX}{k}") for k in range(self.n_pieces)
        ]
        self.geom = pin.GeometryModel()
        self.body = {}  # geometry index -> the link (or scene body) it belongs to
        self._add_robot_links()
        self._add_table(scene)
        self._add_tool(scene)
        self._add_cable(scene)
        self.disabled = read_disabled_pairs(scene.srdf)
        self._pools: OrderedDict = OrderedDict()
        self.finger_geoms = {arm: {f: self.geom.getGeometryId(f"{arm}_{f}") for f in FINGERS} for arm in ARMS}
        self._finger_open = {
            arm: {f: self.geom.geometryObjects[g].placement.copy() for f, g in ids.items()} for arm, ids in self.finger_geoms.items()
        }

    # -- building the geometry model ---------------------------------------------------
    def _add(self, name: str, body: str, joint: int, frame: int, geometry: coal.CollisionGeometry, placement: pin.SE3) -> int:
        obj = pin.GeometryObject(name, joint, frame, placement, geometry)
        gid = self.geom.addGeometryObject(obj)
        self.body[gid] = body
        return gid

    def _add_robot_links(self) -> None:
        urdf_geom = self.robot.build_geometry()  # keep alive: geometryObjects are references into it
        for obj in urdf_geom.geometryObjects:
            link = self.robot.model.frames[obj.parentFrame].name
            if link.endswith("ee_link"):
                continue  # a 1 cm placeholder box inside wrist_3
            geometry = obj.geometry
            if isinstance(geometry, coal.BVHModelBase):
                geometry = _hull(geometry)
            self._add(link, link, obj.parentJoint, obj.parentFrame, geometry, obj.placement)

    def _add_table(self, scene: SceneConfig) -> None:
        (x0, x1), (y0, y1), t = scene.table_x, scene.table_y, scene.table_thickness
        centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2, scene.table_top_z - t / 2])
        self._add("table", "table", 0, 0, coal.Box(x1 - x0, y1 - y0, t), pin.SE3(np.eye(3), centre))

    def _add_tool(self, scene: SceneConfig) -> None:
        self.tool_geoms = []
        for path in scene.tool_parts:
            name = TOOL_PREFIX + path.stem.removeprefix("tool_")
            vertices, _ = load_mesh(path)
            self.tool_geoms.append(self._add(name, "tool", self.tool_joint, 0, _hull_of(vertices), pin.SE3.Identity()))

    def _add_cable(self, scene: SceneConfig) -> None:
        self.cable_geoms = []
        for k, joint in enumerate(self.cable_joints):
            capsule = coal.Capsule(scene.cable_radius, self.piece_length)
            self.cable_geoms.append(self._add(f"{CABLE_PREFIX}{k}", "cable", joint, 0, capsule, pin.SE3.Identity()))

    # -- specialising to a query -------------------------------------------------------
    def _owner(self, body: str) -> str | None:
        for arm in ARMS:
            if body.startswith(arm + "_"):
                return arm
        return None

    def _is_moving(self, body: str, query: CollisionQuery) -> bool:
        if body in ("tool", "cable"):
            return query.tool_moving
        owner = self._owner(body)
        return owner is not None and owner in query.moving and not body.endswith("base_link")

    def _pair_allowed(self, a: int, b: int, query: CollisionQuery) -> bool:
        ba, bb = self.body[a], self.body[b]
        kinds = {ba, bb}
        if frozenset(kinds) in self.disabled or ba == bb:
            return False
        if not (self._is_moving(ba, query) or self._is_moving(bb, query)):
            return False
        return self._tool_pair_allowed(kinds, query) if kinds & {"tool", "cable"} else True

    @staticmethod
    def _tool_pair_allowed(kinds: set, query: CollisionQuery) -> bool:
        """The tool touches its cable and the fingers that hold it; nothing else is exempt."""
        if not query.has_tool or kinds == {"tool", "cable"} or ("cable" in kinds and not query.cable):
            return False
        touching = {f"{arm}_{finger}" for arm in query.touching for finger in FINGERS}
        return not ("tool" in kinds and kinds & touching)

    def pairs_for(self, query: CollisionQuery) -> list[tuple[int, int]]:
        n = len(self.geom.geometryObjects)
        return [(a, b) for a, b in itertools.combinations(range(n), 2) if self._pair_allowed(a, b, query)]

    def _place_fingers(self, geom: pin.GeometryModel, query: CollisionQuery) -> None:
        stroke = self.robot.scene.gripper_stroke
        for arm, ids in self.finger_geoms.items():
            opening = float(np.clip(query.openings.get(arm, stroke), 0.0, stroke))
            tool0 = self.robot.model.frames[self.robot.arms[arm].tool0_frame].placement
            for finger, gid in ids.items():
                # Fingers sit at +-(stroke/2 + t/2) along y of the flange frame when open.
                local = tool0.inverse() * self._finger_open[arm][finger]
                sign = np.sign(local.translation[1])
                local.translation = local.translation + np.array([0.0, sign * (opening - stroke) / 2, 0.0])
                geom.geometryObjects[gid].placement = tool0 * local

    def _pool(self, query: CollisionQuery) -> tuple[pin.GeometryModel, pin.BroadPhaseManagerPool_DynamicAABBTreeCollisionManager]:
        """A broad-phase pool per pair list and finger opening, built once and reused."""
        key = query.pool_key()
        if key in self._pools:
            self._pools.move_to_end(key)
        else:
            geom = self.geom.copy()
            self._place_fingers(geom, query)
            for a, b in self.pairs_for(query):
                geom.addCollisionPair(pin.CollisionPair(a, b))
            # A broad phase culls the pairs whose AABBs are apart before Coal's GJK sees them.
            self._pools[key] = (geom, pin.BroadPhaseManagerPool_DynamicAABBTreeCollisionManager(self.model, geom, 1))
            if len(self._pools) > MAX_POOLS:
                self._pools.popitem(last=False)
        return self._pools[key]

    def prepare(self, query: CollisionQuery) -> "PreparedChecker":
        geom, pool = self._pool(query)
        return PreparedChecker(self, query, geom, pool)


class PreparedChecker:
    """Batch collision check for one query: ``check(Q)`` with Q of shape (N,12)."""

    def __init__(
        self,
        parent: CollisionChecker,
        query: CollisionQuery,
        geom: pin.GeometryModel,
        pool: pin.BroadPhaseManagerPool_DynamicAABBTreeCollisionManager,
    ):
        self.parent = parent
        self.robot = parent.robot
        self.query = query
        self.geom, self.pool = geom, pool
        scene = self.robot.scene
        self.anchor = scene.anchor
        self.min_len, self.max_len = scene.min_extension, scene.max_extension
        self.exempt = scene.cable_exempt

    def tool_poses(self, Q: np.ndarray) -> np.ndarray:
        """world_T_tool (N,4,4) for a batch of 12-dof configurations."""
        q = self.query
        if q.holding is None:
            return np.broadcast_to(q.world_T_tool if q.world_T_tool is not None else np.eye(4), (len(Q), 4, 4))
        return self.robot.tcp_poses_batch(q.holding, self.robot.arm_q(Q, q.holding)) @ q.tcp_T_tool

    def _batch(self, Q: np.ndarray, world_T_tool: np.ndarray | None, order: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The collision model's joint vectors (one column per state, in ``order``) and cable-length verdicts."""
        Q = np.ascontiguousarray(np.atleast_2d(Q), dtype=float)
        poses = self.tool_poses(Q) if world_T_tool is None else world_T_tool
        poses = np.ascontiguousarray(poses, dtype=float)
        if order is None:
            order = np.arange(len(Q))
        p = self.parent
        return kernels.pack(
            Q, poses, order, self.anchor, self.exempt, p.piece_length, p.n_pieces, self.min_len, self.max_len, self.query.has_tool
        )

    def check(self, Q: np.ndarray, world_T_tool: np.ndarray | None = None) -> np.ndarray:
        """True where a configuration is free of collision (tool, cable and its length included).

        ``world_T_tool`` (N,4,4): the tool poses, when the caller has them (or the query says
        they come per state); otherwise they follow from the query and Q.
        """
        Qx, length_ok = self._batch(Q, world_T_tool)
        collide = pin.computeCollisionsInParallel(1, self.pool, Qx, True, False)
        return ~np.asarray(collide, dtype=bool) & length_ok

    def columns_free(self, columns: np.ndarray) -> bool:
        """Whether every packed state (columns as :func:`tetherplan.kernels.pack` lays them out) is
        free; stops at the first collision."""
        return not np.any(pin.computeCollisionsInParallel(1, self.pool, columns, True, True))

    @property
    def cable_params(self) -> tuple[float, float, float, float, int]:
        """(exempt, piece length, min length, max length, pieces): the cable's layout for the kernels."""
        return self.exempt, self.parent.piece_length, self.min_len, self.max_len, self.parent.n_pieces

    def all_free(self, Q: np.ndarray, world_T_tool: np.ndarray | None = None) -> bool:
        """Whether every configuration is free; stops at the first collision (motion checks)."""
        # Bisection order: a colliding motion is found after fewer states than walking it.
        Qx, length_ok = self._batch(Q, world_T_tool, kernels.bisection_order(len(np.atleast_2d(Q))))
        return bool(length_ok.all()) and self.columns_free(Qx)
