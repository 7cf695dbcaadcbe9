"""Coal collision checking of the work cell: both arms, grippers, the cell's obstacles, table, tool and cable.

One geometry model holds everything.  Arm links are the convex hulls of example-robot-data's
collision meshes (conservative, and GJK on hulls is what makes batches fast), and where a hull stands
off its mesh by more than ``cable.hull_standoff_m`` the cable meets the link's convex pieces instead
(:mod:`tetherplan.cell.decomposition`); the table is a box; the tool is its convex parts; the cable is a few overlapping capsules, each
carried by a free-flyer joint appended to the 12-dof model, so a cable whose length and
direction change with every state still goes through the same batched C++ call as the arms.

A :class:`~tetherplan.cell.query.CollisionQuery` fixes what does not change during one motion (who holds the tool,
with which grasp, the gripper openings, which arms move); :meth:`CollisionChecker.prepare`
turns it into a :class:`PreparedChecker` whose :meth:`~PreparedChecker.check` takes a batch of
12-dof configurations and returns one boolean per configuration in one call into C++.

The whole check is compiled: the pair bounds (:class:`tetherplan.kernels.PairBounds`) place every object in every
state of a batch, keep the pairs whose oriented boxes (each object's local AABB, placed) overlap somewhere in the
batch (world AABBs first, then the separating-axis test), and per state ask Coal's narrow phase
(:class:`tetherplan.kernels.NarrowPhase`: the geometry model's own shapes and requests) about the pairs whose boxes
overlap in that state.  A motion's states lie close together, so a few of ~400 pairs remain, no broad-phase tree is
refitted per state (that cost more than the narrow phase), and Pinocchio does not place the whole model again per
state.  ``tetherplan check`` judges collisions with Pinocchio's placement and Coal's broad phase instead
(:mod:`tetherplan.audit.collisions`).
"""

from __future__ import annotations

import dataclasses
import itertools
import xml.etree.ElementTree as ET

import coal
import numpy as np
import pinocchio as pin

from .. import kernels
from ..errors import ConfigError
from ..lru import Lru
from .balancer import cable_sag, cable_stiffness_length, payout_range
from .batches import CHUNK, CableMargins, Fingers, Pool, Slide, chunks, with_relief
from .coal_model import hull, hull_of, kinematic_tree, local_boxes, without_warm_start
from .config import CellConfig
from .decomposition import link_pieces
from .meshes import load_mesh
from .parts import HOUSING_NAME
from .query import CollisionQuery
from .robot import ARMS, RobotModel, descends
from .srdf import disabled_pairs

FINGERS = ("finger_a", "finger_b")
# example-robot-data's UR arms carry a 1 cm placeholder box inside wrist_3 (their ``ee_link``): not a body.
PLACEHOLDER_LINKS = frozenset(f"{arm}_ee_link" for arm in ARMS)
TOOL_PREFIX = "tool_"
CABLE_PREFIX = "cable_"
# Geometry pools (one per pair list: its pairs, requests and narrow phase) and finger placements (one per pair list
# and gripper openings) kept per checker, least recently used dropped: a process that plans again (a bench
# worker, a service) keeps those of its last few plans.
MAX_POOLS = 48
# A relieved pair (a state the world gives with a body inside the cable's clearance) is free down to this much
# closer than it was there: the state itself stays valid through rounding.
RELIEF_TOL_M = 1e-4


SUNK_TOL_M = 0.005  # a fixed link this far into the table or an obstacle is no mount on it but a mistake


class CollisionChecker:
    """The work cell's geometry; :meth:`prepare` specialises it for one query."""

    def __init__(self, robot: RobotModel):
        self.robot = robot
        scene = robot.config
        self.model = pin.Model(robot.model)
        # Overlapping pieces of one length cover any cable from the shortest to the longest along the stiff
        # cable's line, and one more (the knee, piece 0) its turn onto that line from the strain relief's end,
        # within ``exempt`` of the connection point (kernels.pack).
        self.piece_length = scene.min_extension - scene.cable_exempt
        self.n_pieces = int(np.ceil((scene.max_extension + scene.cable_exempt) / self.piece_length)) + 1
        self.tool_joint = self.model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "tool")
        self.cable_joints = [
            self.model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), f"{CABLE_PREFIX}{k}") for k in range(self.n_pieces)
        ]
        self.geom = pin.GeometryModel()
        self.body = {}  # geometry index -> the link (or scene body) it belongs to
        # A link's hull and its convex pieces (geometry indices): the pieces meet the cable, the hull everything else.
        self.decomposed, self.pieces = set(), set()
        self.owner = {}  # link -> the arm it moves with (links fixed in the world: none)
        self._add_robot_links()
        self._add_table(scene)
        self._check_fixed_links(scene)
        self._add_tool(scene)
        self._add_cable(scene)

        self._pools, self._fingers, self._margins = Lru(MAX_POOLS), Lru(MAX_POOLS), Lru(MAX_POOLS)
        self.tree = kinematic_tree(self.model)
        self._object_joint, self._object_placements, self._boxes = local_boxes(self.geom)
        if scene.finger_joints is None:
            self._check_gripper_boxes(scene)
        self.disabled = disabled_pairs(self)
        self._slides = self._box_slides() if scene.finger_joints is None else self._urdf_slides(scene)
        self.finger_bodies = {arm: frozenset(self.body[s.gid] for s in slides) for arm, slides in self._slides.items()}

    def _check_gripper_boxes(self, scene: CellConfig) -> None:
        """The palm and finger boxes the grasps and the opening are modelled by (the cell file's, or the URDF's)."""
        for arm in ARMS:
            for name in (f"{arm}_gripper_palm", *(f"{arm}_{f}" for f in FINGERS)):
                if not self.geom.existGeometryName(name) or not isinstance(
                    self.geom.geometryObjects[self.geom.getGeometryId(name)].geometry, coal.Box
                ):
                    raise ConfigError(
                        f"{scene.source}: gripper: the robot has no box link {name!r}; give gripper.palm, gripper.finger and "
                        f"gripper.tcp_z_m, or a URDF with box links {arm}_gripper_palm, {arm}_finger_a and {arm}_finger_b"
                    )

    def _box_slides(self) -> dict[str, list["Slide"]]:
        """The cell file's finger boxes: open at ±(stroke/2 + t/2) along the flange's y, each moving half the
        change of opening."""
        out = {}
        for arm in ARMS:
            tool0 = self.robot.model.frames[self.robot.arms[arm].tool0_frame].placement
            out[arm] = []
            for f in FINGERS:
                gid = self.geom.getGeometryId(f"{arm}_{f}")
                placement = self.geom.geometryObjects[gid].placement.copy()
                sign = np.sign((tool0.inverse() * placement).translation[1])
                out[arm].append(Slide(gid, tool0, np.array([0.0, sign, 0.0]), 0.5, placement))
        return out

    def _urdf_slides(self, scene: CellConfig) -> dict[str, list["Slide"]]:
        """The URDF's fingers (``gripper.finger_joints``): every geometry below a finger joint slides along the
        joint's axis by its share of the change of opening (the joint is fixed open in the cell's URDF)."""
        joints = {j.get("name"): j for j in ET.fromstring(self.robot.urdf_xml).findall("joint")}
        frames = self.robot.model.frames
        out = {}
        for arm, gains in scene.finger_joints.gains.items():
            norm = sum(k * k for _, k in gains)
            out[arm] = []
            for name, k in gains:
                axis = np.array([float(v) for v in joints[name].find("axis").get("xyz", "1 0 0").split()])
                axis = axis / np.linalg.norm(axis)
                frame = self.robot.model.getFrameId(name, pin.FrameType.FIXED_JOINT)
                slides = [
                    Slide(gid, frames[frame].placement, axis, k / norm, obj.placement.copy())
                    for gid, obj in enumerate(self.geom.geometryObjects)
                    if descends(frames, obj.parentFrame, frame)
                ]
                self._check_jaw_axis(scene, arm, name, k, slides)
                out[arm] += slides
        return out

    def _check_jaw_axis(self, scene: CellConfig, arm: str, name: str, gain: float, slides: list["Slide"]) -> None:
        """The grasps are sampled for jaws that close along the flange's y: a finger must slide along it, and
        away from the jaw's centre as the opening grows."""
        key = f"{scene.source}: gripper.finger_joints.{arm}.{name.removeprefix(scene.arms[arm].prefix)}"
        flange = self.robot.model.frames[self.robot.arms[arm].tool0_frame]
        if not slides:
            raise ConfigError(f"{key}: no collision geometry hangs from the joint: it moves no finger")
        joint = self.geom.geometryObjects[slides[0].gid].parentJoint
        if joint != flange.parentJoint:
            raise ConfigError(f"{key}: the finger and robot.arms.{arm}.flange hang from different joints of the arm")
        along = flange.placement.rotation.T @ (slides[0].frame.rotation @ slides[0].axis)
        if abs(along[1]) < 1.0 - 1e-6:
            raise ConfigError(
                f"{key}: the finger slides along ({along[0]:.3g}, {along[1]:.3g}, {along[2]:.3g}) in the flange frame; the grasps "
                f"close along its y: name the gripper's own frame as robot.arms.{arm}.flange"
            )
        # Which side of the jaw the finger is on: where it sits with its joint at 0 (held open in the model).
        q_open = slides[0].per_opening * (scene.gripper_stroke - scene.finger_joints.zero_opening[arm])
        side = self._flange_y(flange.placement, slides) - along[1] * q_open
        if abs(side) < 1e-6:
            raise ConfigError(f"{key}: the finger's geometry is centred on the jaw's axis: which side it opens to cannot be told")
        if np.sign(gain * along[1]) != np.sign(side):
            raise ConfigError(f"{key}: a gain of {gain:g} moves this finger towards the jaw's centre as the gripper opens; flip its sign")

    def _flange_y(self, flange: pin.SE3, slides: list["Slide"]) -> float:
        """The mean of the open finger geometries' centres (a mesh's origin may lie at its joint) along the flange's y."""
        centres = []
        for s in slides:
            shape = self.geom.geometryObjects[s.gid].geometry
            shape.computeLocalAABB()
            centres.append((flange.inverse() * s.open).act(np.asarray(shape.aabb_local.center()))[1])
        return float(np.mean(centres))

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
            if link in PLACEHOLDER_LINKS:
                continue
            geometry = obj.geometry
            if isinstance(geometry, coal.BVHModelBase):
                geometry = hull(geometry)
            gid = self._add(link, link, obj.parentJoint, obj.parentFrame, geometry, obj.placement)
            if isinstance(obj.geometry, coal.BVHModelBase):
                self._add_pieces(gid, obj, link)
            if obj.parentJoint in self.robot.joint_arm:
                self.owner[link] = self.robot.joint_arm[obj.parentJoint]

    def _add_pieces(self, gid: int, obj: pin.GeometryObject, link: str) -> None:
        pieces = link_pieces(obj.meshPath, obj.meshScale, self.robot.config.hull_standoff)
        if pieces:
            self.decomposed.add(gid)
        for k, vertices in enumerate(pieces):
            self.pieces.add(self._add(f"{link}#{k}", link, obj.parentJoint, obj.parentFrame, hull_of(vertices), obj.placement))

    def _add_table(self, scene: CellConfig) -> None:
        (x0, x1), (y0, y1), t = scene.table_x, scene.table_y, scene.table_thickness
        centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2, scene.table_top_z - t / 2])
        self._add("table", "table", 0, 0, coal.Box(x1 - x0, y1 - y0, t), pin.SE3(np.eye(3), centre))

    def _check_fixed_links(self, scene: CellConfig) -> None:
        """A link no arm moves (a base, a pedestal) is never checked while planning, since nothing moves it: one sunk
        into the table or an obstacle is a mistake in the cell file, refused here by name."""
        fixed = {"table", *(o.name for o in scene.obstacles)}
        q = pin.neutral(self.model)
        q[: self.robot.nq] = self.robot.q_home
        data, gdata = self.model.createData(), pin.GeometryData(self.geom)
        pin.updateGeometryPlacements(self.model, data, self.geom, gdata, q)
        bodies = {k: self.body[k] for k in range(len(self.geom.geometryObjects))}
        links = [k for k, b in bodies.items() if b not in fixed and b != HOUSING_NAME and b not in self.owner and k not in self.pieces]
        for a in links:
            for b in (k for k, name in bodies.items() if name in fixed):
                ga, gb = self.geom.geometryObjects[a].geometry, self.geom.geometryObjects[b].geometry
                ta, tb = (coal.Transform3s(gdata.oMg[k].rotation, gdata.oMg[k].translation) for k in (a, b))
                depth = -coal.distance(ga, ta, gb, tb, coal.DistanceRequest(), coal.DistanceResult())
                if depth > SUNK_TOL_M:
                    raise ConfigError(
                        f"{scene.source}: {self._key_of(bodies[a])}: {bodies[a]} is {100 * depth:.1f} cm into {bodies[b]} "
                        f"(a link no arm moves may touch a body, not sink into it)"
                    )

    def _key_of(self, link: str) -> str:
        """The cell file's key that places a link no arm moves: its arm's mount, else the robot's URDF."""
        arm = next((a for a in ARMS if link.startswith(f"{a}_") and self.robot.config.arms[a].world_T_mount is not None), None)
        return f"robot.arms.{arm}.mount" if arm else "robot.urdf"

    def _add_tool(self, scene: CellConfig) -> None:
        self.tool_geoms = []
        for path in scene.tool_parts:
            name = TOOL_PREFIX + path.stem.removeprefix("tool_")
            vertices, _ = load_mesh(path)
            self.tool_geoms.append(self._add(name, "tool", self.tool_joint, 0, hull_of(vertices), pin.SE3.Identity()))

    def _add_cable(self, scene: CellConfig) -> None:
        self.cable_geoms = []
        for k, joint in enumerate(self.cable_joints):
            capsule = coal.Capsule(scene.cable_radius + scene.cable_clearance, self.piece_length)
            self.cable_geoms.append(self._add(f"{CABLE_PREFIX}{k}", "cable", joint, 0, capsule, pin.SE3.Identity()))

    # -- specialising to a query -------------------------------------------------------
    def _is_moving(self, body: str, query: CollisionQuery) -> bool:
        if body in ("tool", "cable"):
            return query.tool_moving
        return self.owner.get(body) in query.moving

    def _pair_allowed(self, a: int, b: int, query: CollisionQuery) -> bool:
        ba, bb = self.body[a], self.body[b]
        kinds = {ba, bb}
        if not self._geometry_meets(a, b, "cable" in kinds):
            return False
        if frozenset(kinds) in self.disabled or ba == bb or self._rigidly_joined(a, b):
            return False
        if not (self._is_moving(ba, query) or self._is_moving(bb, query)):
            return False
        return self._tool_pair_allowed(kinds, query) if kinds & {"tool", "cable"} else True

    def _geometry_meets(self, a: int, b: int, with_cable: bool) -> bool:
        """The cable meets a decomposed link's pieces, not its hull; everything else its hull, not its pieces."""
        return not ({a, b} & (self.decomposed if with_cable else self.pieces))

    def _rigidly_joined(self, a: int, b: int) -> bool:
        """Two links on one moving joint: no motion brings them into contact (an SRDF that does not
        know a gripper's boxes leaves them with the wrist they hang from)."""
        objs = self.geom.geometryObjects
        joint = objs[a].parentJoint
        return joint == objs[b].parentJoint and joint in self.robot.joint_arm

    def _tool_pair_allowed(self, kinds: set, query: CollisionQuery) -> bool:
        """The tool touches its cable and the fingers that hold it, and the cable the balancer's housing it runs
        into at the eyelet (below it, the exit cone keeps the cable clear of the housing: ``kernels.pack``);
        nothing else is exempt."""
        if not query.has_tool or kinds == {"tool", "cable"} or ("cable" in kinds and not query.cable):
            return False
        if kinds == {"cable", HOUSING_NAME}:
            return False
        touching = set().union(*(self.finger_bodies[arm] for arm in query.touching))
        return not ("tool" in kinds and kinds & touching)

    def pairs_for(self, query: CollisionQuery) -> list[tuple[int, int]]:
        n = len(self.geom.geometryObjects)
        return [(a, b) for a, b in itertools.combinations(range(n), 2) if self._pair_allowed(a, b, query)]

    def finger_placements(self, query: CollisionQuery) -> dict[int, pin.SE3]:
        """Each finger's placement in its joint's frame at the query's gripper openings."""
        stroke = self.robot.config.gripper_stroke
        placements = {}
        for arm, slides in self._slides.items():
            opening = float(np.clip(query.openings.get(arm, stroke), self.robot.config.gripper_min_opening, stroke))
            for s in slides:
                local = s.frame.inverse() * s.open
                local.translation = local.translation + s.axis * (s.per_opening * (opening - stroke))
                placements[s.gid] = s.frame * local
        return placements

    def _pool(self, query: CollisionQuery) -> tuple["Pool", "Fingers"]:
        """The query's geometry pool (one per pair list: building one costs ~3 ms) and its fingers
        (one per pair list and gripper openings), built once and reused."""
        pair_key, opening_key = query.pair_key(), query.opening_key()
        pool = self._pools.get(pair_key, lambda: self._new_pool(query))
        fingers = self._fingers.get((pair_key, opening_key), lambda: self._new_fingers(query, pool))
        return pool, fingers

    def _new_pool(self, query: CollisionQuery) -> "Pool":
        geom = self.geom.copy()
        pairs = self.pairs_for(query)
        for a, b in pairs:
            geom.addCollisionPair(pin.CollisionPair(a, b))
        return Pool.of(geom, with_relief(without_warm_start(pin.GeometryData(geom)), geom, query.relief))

    def _new_fingers(self, query: CollisionQuery, pool: "Pool") -> "Fingers":
        placements = self.finger_placements(query)
        object_placements = self._object_placements.copy()
        for gid, placement in placements.items():
            object_placements[gid] = placement.homogeneous
        bounds = kernels.PairBounds(*self.tree, self._object_joint, object_placements, self._boxes, pool.pairs)
        return Fingers(query.opening_key(), placements, bounds)

    def prepare(self, query: CollisionQuery) -> "PreparedChecker":
        """The checker of one query.  A tool resting where the world put it (its start, a goal: the only places
        it rests) brings the relief of its cable's margins there (:meth:`cable_margins`)."""
        if query.cable and query.holding is None and query.world_T_tool is not None and query.tool_moves is None and not query.relief:
            query = dataclasses.replace(query, relief=self.cable_margins(query.world_T_tool).relief)
        return PreparedChecker(self, query, *self._pool(query))

    def cable_margins(self, world_T_tool: np.ndarray, q: np.ndarray | None = None) -> "CableMargins":
        """The cable of a tool resting at ``world_T_tool``, the arms at ``q`` (default home: the state the world gives
        at a start or a goal), against every body within ``cable.clearance_m`` of it (cached per pose and q)."""
        T = np.ascontiguousarray(world_T_tool, dtype=float)
        q = self.robot.q_home if q is None else np.asarray(q, dtype=float)
        return self._margins.get(T.round(12).tobytes() + q.round(12).tobytes(), lambda: self._cable_margins(T, q))

    def _cable_margins(self, world_T_tool: np.ndarray, q: np.ndarray) -> "CableMargins":
        query = CollisionQuery(world_T_tool=world_T_tool, moving=frozenset(), tool_moves=True)
        checker = PreparedChecker(self, query, *self._pool(query))
        Qx, _ = checker._batch(q[None], world_T_tool[None])
        geom = checker.geom
        data, gdata = self.model.createData(), pin.GeometryData(geom)
        pin.updateGeometryPlacements(self.model, data, geom, gdata, Qx[:, 0])
        clearance = self.robot.config.cable_clearance
        relief, near, contact = [], {}, {}
        for k, pair in enumerate(geom.collisionPairs):
            a, b = pair.first, pair.second
            if "cable" not in (self.body[a], self.body[b]):
                continue
            widened = pin.computeDistance(geom, gdata, k).min_distance  # to the cable widened by its clearance
            if widened >= 0.0:
                continue
            other, gap = self.body[b] if self.body[a] == "cable" else self.body[a], widened + clearance
            if gap > 0.0:
                relief.append((a, b, widened - RELIEF_TOL_M))
                near[other] = min(near.get(other, np.inf), gap)
            else:
                contact[other] = min(contact.get(other, 0.0), gap)
        return CableMargins(tuple(relief), near, contact)


class PreparedChecker:
    """Batch collision check for one query: ``check(Q)`` with Q of shape (N,12)."""

    def __init__(self, parent: CollisionChecker, query: CollisionQuery, pool: Pool, fingers: Fingers):
        self.parent = parent
        self.robot = parent.robot
        self.query = query
        self._pool, self._fingers = pool, fingers
        config = self.robot.config
        self.anchor = config.anchor
        min_len, max_len = payout_range(config)
        # The cable's layout in the packed states and the balancer's limits on it, as every kernel that packs reads them.
        self.cable_layout = kernels.CableLayout(
            exempt=config.cable_exempt,
            piece=parent.piece_length,
            pieces=parent.n_pieces,
            min_len=min_len,
            max_len=max_len,
            sag=cable_sag(config),
            stiff=cable_stiffness_length(config),
            cos_exit=float(np.cos(config.max_exit_angle)),
        )

    @property
    def geom(self) -> pin.GeometryModel:
        """This query's geometry, fingers at its openings and its pairs listed (a copy, to inspect)."""
        geom = self._pool.geom.copy()
        for gid, placement in self._fingers.placements.items():
            geom.geometryObjects[gid].placement = placement
        return geom

    @property
    def key(self) -> tuple:
        """Equal for queries that check the same pairs with the fingers at the same openings."""
        return (self.query.pair_key(), self._fingers.key)

    def tool_poses(self, Q: np.ndarray) -> np.ndarray:
        """world_T_tool (N,4,4) for a batch of 12-dof configurations."""
        q = self.query
        if q.holding is None:
            return np.broadcast_to(q.world_T_tool if q.world_T_tool is not None else np.eye(4), (len(Q), 4, 4))
        return self.robot.tcp_poses_batch(q.holding, self.robot.arm_q(Q, q.holding)) @ q.tcp_T_tool

    def _batch(self, Q: np.ndarray, world_T_tool: np.ndarray | None, order: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The collision model's joint vectors (one column per state, in ``order``) and whether the balancer allows each
        state (the cable's pay-out, its exit angle, the connection point below the eyelet)."""
        Q = np.ascontiguousarray(np.atleast_2d(Q), dtype=float)
        poses = self.tool_poses(Q) if world_T_tool is None else world_T_tool
        poses = np.ascontiguousarray(poses, dtype=float)
        if order is None:
            order = np.arange(len(Q))
        return kernels.pack(Q, poses, order, self.anchor, self.cable_layout, self.query.has_tool)

    def packed(self, Q: np.ndarray, world_T_tool: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Q's states as the collision model's joint vectors (one column each) and whether the balancer allows each."""
        return self._batch(Q, world_T_tool)

    def check(self, Q: np.ndarray, world_T_tool: np.ndarray | None = None) -> np.ndarray:
        """True where a configuration is free of collision (tool, cable and its length included).

        ``world_T_tool`` (N,4,4): the tool poses, when the caller has them (or the query says
        they come per state); otherwise they follow from the query and Q.
        """
        Qx, length_ok = self._batch(Q, world_T_tool)
        collide = [self.bounds.collide(Qx, self.narrow, False, a, b - a) for a, b in chunks(np.atleast_2d(Q))]
        return ~np.concatenate(collide or [np.zeros(0, bool)]) & length_ok

    def touching(self, q: np.ndarray, world_T_tool: np.ndarray | None = None) -> list[tuple[str, str]]:
        """The bodies in collision at one configuration, each pair once, as names: links, "table",
        "frame_…", "tool" (any of its parts), "cable" (any of its pieces)."""
        Qx, _ = self._batch(np.asarray(q, float)[None], None if world_T_tool is None else np.asarray(world_T_tool, float)[None])
        geom = self.geom
        data, gdata = self.parent.model.createData(), with_relief(pin.GeometryData(geom), geom, self.query.relief)
        pin.updateGeometryPlacements(self.parent.model, data, geom, gdata, Qx[:, 0])
        pin.computeCollisions(geom, gdata, False)
        body = self.parent.body
        hits = {
            tuple(sorted((body[p.first], body[p.second]))) for p, r in zip(geom.collisionPairs, gdata.collisionResults) if r.isCollision()
        }
        return sorted(hits)

    def first_collision(self, Q: np.ndarray, world_T_tool: np.ndarray | None = None) -> int | None:
        """A configuration of Q that collides (None: all free), as :meth:`check` would find it.

        Runs of close states are checked in bisection order and the search ends at the first
        run with a collision: a trajectory that fails re-verification usually fails in a few
        places (a rounded corner), and the states after them need not be checked.
        """
        Qx, length_ok = self._batch(Q, world_T_tool)
        if not length_ok.all():
            return int(np.flatnonzero(~length_ok)[0])
        runs = chunks(np.atleast_2d(Q))
        for r in kernels.bisection_order(len(runs)):
            a, b = runs[r]
            hit = self.bounds.collide(Qx, self.narrow, True, a, b - a)
            if hit.any():
                return a + int(np.flatnonzero(hit)[0])
        return None

    def columns_free(self, columns: np.ndarray) -> bool:
        """Whether every packed state (columns as :func:`tetherplan.kernels.pack` lays them out) is
        free; stops at the first collision (``kernels.PairBounds.all_free``)."""
        return self.bounds.all_free(columns, self.narrow)

    @property
    def bounds(self) -> kernels.PairBounds:
        """Which of this query's pairs may collide in a batch of packed states."""
        return self._fingers.bounds

    @property
    def narrow(self) -> kernels.NarrowPhase:
        """Coal's narrow phase on this query's pairs (what :attr:`bounds` lets through reaches it)."""
        return self._pool.narrow

    def all_free(self, Q: np.ndarray, world_T_tool: np.ndarray | None = None) -> bool:
        """Whether every configuration is free; stops at the first collision (motion checks)."""
        n = len(np.atleast_2d(Q))
        if n <= 2 * CHUNK:
            # Bisection order: a colliding motion is found after fewer states than walking it.
            Qx, length_ok = self._batch(Q, world_T_tool, kernels.bisection_order(n))
            return bool(length_ok.all()) and self.columns_free(Qx)
        # A long path: contiguous blocks (tight bounds), the blocks themselves in bisection order.
        Qx, length_ok = self._batch(Q, world_T_tool)
        if not length_ok.all():
            return False
        starts = np.arange(0, n, CHUNK)
        return all(self.columns_free(Qx[:, starts[b] : starts[b] + CHUNK]) for b in kernels.bisection_order(len(starts)))
