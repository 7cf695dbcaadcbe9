"""The MuJoCo model of the work cell, built at run time from the planner's own URDF and scene file.

What is in it, and why:

- **Robot**: the URDF the planner uses (mounts and joint limits written in), with fixed frames
  kept (each arm's flange, ``robot.arms.<arm>.flange``, carries its wrist's force/torque sensor).  The arms are driven
  kinematically: their positions and velocities are written from the trajectory every step,
  with a large armature so that contact and weld reactions cannot push them off it — a plan
  is a position trajectory, and a UR's position controller tracks it to well under a mrad.
  Robot links do not collide with one another (the planner has checked that); they collide
  with the cable, as MuJoCo collides a mesh: its convex hull, or, for a link whose hull stands more
  than ``cable.hull_standoff_m`` off its mesh, the same convex pieces the planner's cable meets
  (``cell.decomposition``; the mesh itself is dropped).  The gripper (every link below a flange) is massless: like a sensor tared with its gripper, the
  wrist readings then hold the tool and the cable only, as the static model does.
- **Table** as a box, colliding with the cable.
- **Tool**: a free body with the mesh's mass (``tool.mass_kg``) and its inertia as a solid of
  uniform density, its collision parts (``tool.collision_parts``, convex) solid to the cable;
  held by welds: to the world in its holder and at a goal, to a gripper's TCP while grasped.
- **Cable**: the whole cable, one 1-D MuJoCo flex (a discrete elastic rod with
  ``cable.bending_stiffness_nm2``, ``cable.damping_s``, mass ``cable.mass_per_m_kg``, radius
  ``cable.radius_m``, inextensible edges) of the reel's full length, ``balancer.max_extension_m``
  from the connection point.  Its first ``RELIEF_END`` edges are the strain relief: ``cable.exempt_m``
  along z_t, their vertices pinned in the tool, the last of them ``RELIEF_CLAMP_M`` long, so the rod's
  bending stiffness clamps the free cable to the strain relief's direction where it leaves it, and not
  half the strain relief further in (a vertex's bending acts over half its two edges).  The first
  ``FINE_LENGTH_M`` beyond it, where the stiff cable turns, has nodes every ``FINE_SPACING_M``; their
  masses are scaled up (and their extra weight cancelled by gravity compensation) so the tension's waves stay stable
  at the timestep there.  It collides with every robot link, the
  tool's parts (beyond the edges that touch the strain relief), the table and the eyelet.
- **Balancer**: the cable runs up through a frictionless eyelet (a ring at ``balancer.anchor_m``)
  into the reel; a constant force ``balancer.tension_n`` pulls its top end upwards, and the cable
  above the eyelet — wound on the drum in the real device — carries no weight.  So the paid-out
  length is whatever the cable below the eyelet takes, sag included.  Two stops on the cable
  (spheres that cannot pass the ring, on vertices placed for it) end it at exactly ``min_extension_m``
  and ``max_extension_m``.  The housing (``balancer.housing``, a link of the URDF) is in the model
  but solid to nothing: the reeled cable runs inside it.  The replay measures what touches it instead
  (``probe.Probe``; the cable below the eyelet by its vertices).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from ..cell.config import CellConfig
from ..cell.decomposition import link_pieces
from ..cell.meshes import load_mesh
from ..cell.parts import HOUSING_NAME
from ..cell.workcell import WorkCell
from ..errors import ConfigError

MUJOCO_MESHES = (".stl", ".obj", ".msh")  # what MuJoCo reads itself
TIMESTEP_S = 0.001
ARMATURE = 10.0  # kg m^2 on every arm joint: the kinematic drive's stiffness against reactions
WAVE_MARGIN = 1.5  # node spacing >= this x (wave speed x timestep): the inextensible cable stays stable
# The strain relief resolved: a cantilever of the builder's cable matches beam theory within ~2 %
# (tests/test_physics.py), where one 3 cm pinned edge and 1.6 cm nodes read 60-95 % too soft.
RELIEF_CLAMP_M = 0.001  # the pinned edge that ends the strain relief: the clamp acts this far (/2) inside it
RELIEF_END = 2  # vertex index of the strain relief's end: vertices 0..RELIEF_END sit in the tool
FINE_SPACING_M = 0.005
FINE_LENGTH_M = 0.10
MAX_NODES = 160
HARD = {"solref": [0.004, 1.0], "solimp": [0.9999, 0.9999, 0.001, 0.5, 2.0]}  # welds: no give
EYELET_RADIUS_M = 0.03  # the ring's centre line; its tube, EYELET_TUBE_M thick, leaves a hole just wider than the cable
EYELET_TUBE_M = 0.021
EYELET_PIECES = 16
STOP_RADIUS_M = 0.03  # a cable stop: too big for the ring's hole
STOP_DROP_M = math.sqrt((STOP_RADIUS_M + EYELET_TUBE_M) ** 2 - EYELET_RADIUS_M**2)  # a resting stop's centre off the ring's plane
DRAG_PER_S = 1.0  # air and internal friction: a free cable's swing decays in about a second (force -DRAG x mass x velocity)
REEL_GUIDE_PER_S = 50.0  # the drum's guide: the reeled cable's sideways motion dies in 20 ms
# Contacts with the cable: stiff on both parties (a light vertex under 10 N sinks centimetres into a default-soft contact).
SOLREF, SOLIMP = [0.002, 1.0], [0.95, 0.99, 0.001, 0.5, 2.0]
CONTACT = f'solref="{SOLREF[0]} {SOLREF[1]}" solimp="{" ".join(map(str, SOLIMP))}"'
ARMS = ("left", "right")
FRAGMENT = "tool/"  # the tool and its cable come in one fragment (a flex pins its vertices to its own body)
TOOL = f"{FRAGMENT}body"
# Collision bits: robot links, the table, the tool and the eyelet (1) meet the cable (2); the stops (4) meet only the eyelet;
# the housing (8) meets nothing in the simulated model, and the links and the tool in the replay's probe.
ROBOT, CABLE, STOP, HOUSING = 1, 2, 4, 8


@dataclass(eq=False)
class CellModel:
    """The compiled model and the indices the replay needs."""

    model: mujoco.MjModel
    data: mujoco.MjData
    qpos: np.ndarray  # qpos addresses of the arms' joints, in the plan's order
    qvel: np.ndarray
    arc: np.ndarray  # (V,) each cable vertex's arc length from the connection point [m]
    free_bodies: np.ndarray  # body ids of the vertices that move (all but the strain relief's, 0..RELIEF_END)
    free_dofs: np.ndarray  # (F,3) their slides' dof addresses, along the world's x, y, z
    free_mass: np.ndarray  # (F,) their masses
    gravcomp: np.ndarray  # (F,) the share of each one's weight cancelled: what its mass carries beyond the cable's own
    top: int  # body id of the cable's top vertex, pulled by the balancer
    edges: int  # the equality holding the cable's edges, a row per free edge in order (the strain relief has none)
    fingers: dict = field(default_factory=dict)  # arm -> [FingerSlide]: the bodies its jaw opening moves

    def weld(self, name: str) -> int:
        return self.model.equality(name).id


def _quat(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(R, float).ravel())
    return q


def _robot_spec(cell: WorkCell) -> mujoco.MjSpec:
    xml = cell.robot.urdf_xml.replace("package://", cell.robot.package_dirs[0].rstrip("/") + "/")
    spec = mujoco.MjSpec.from_string(xml)
    _decompose_links(spec, cell.config.hull_standoff)
    _inline_meshes(spec)
    spec.compiler.fusestatic = False  # keep the flanges and {arm}_tcp
    spec.option.timestep = TIMESTEP_S
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_DISCRETE  # the rod's bending elasticity needs it
    for g in spec.geoms:
        if g.contype or g.conaffinity:  # a decomposed link's own mesh: solid to nothing (and dropped)
            _solid(g, ROBOT)
    for g in spec.body(HOUSING_NAME).geoms:  # its own bit and no affinity: it meets nothing (and is not discarded as visual)
        g.contype, g.conaffinity = HOUSING, 0
    for j in spec.joints:
        j.armature = ARMATURE
    gripper = {name for arm in ARMS for name in cell.robot.below_flange(arm)}
    for b in spec.bodies:
        if b.name in gripper and (b.geoms or b.explicitinertial):  # a frame with neither (a TCP) has no mass anyway
            b.mass, b.explicitinertial = 1e-9, True
            if np.isnan(b.fullinertia[0]):
                b.inertia = [1e-12] * 3
            else:  # a URDF inertia with products: MuJoCo takes one form or the other
                b.fullinertia = [1e-12] * 3 + [0.0] * 3
        elif b.name != "world":
            b.gravcomp = 1.0
    return spec


def _decompose_links(spec: mujoco.MjSpec, limit_m: float) -> None:
    """A link mesh whose hull stands further than ``limit_m`` off it meets the cable as its convex pieces, as
    in the planner (MuJoCo collides a mesh as its hull).  The mesh's own geom is made solid to nothing, and the
    compiler then drops it as visual (the URDF reader sets ``discardvisual``)."""
    meshes, cut = {m.name: m for m in spec.meshes}, {}
    for g in list(spec.geoms):
        mesh = meshes.get(g.meshname) if g.type == mujoco.mjtGeom.mjGEOM_MESH else None
        if mesh is None or not mesh.file:
            continue
        if g.meshname not in cut:  # both arms' links share one mesh asset: its pieces too
            pieces = link_pieces(mesh.file, np.asarray(mesh.scale), limit_m)
            cut[g.meshname] = len(pieces)
            for k, vertices in enumerate(pieces):
                spec.add_mesh(name=f"{g.meshname}#{k}", uservert=np.asarray(vertices, np.float32).ravel().tolist())
        for k in range(cut[g.meshname]):
            g.parent.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"{g.meshname}#{k}", pos=g.pos, quat=g.quat, density=0.0)
        if cut[g.meshname]:
            g.contype = g.conaffinity = 0


def _inline_meshes(spec: mujoco.MjSpec) -> None:
    """Meshes in a format MuJoCo does not read (Baxter's COLLADA .DAE) given to it as vertices and faces."""
    for mesh in spec.meshes:
        if mesh.file and Path(mesh.file).suffix.lower() not in MUJOCO_MESHES:
            vertices, faces = load_mesh(mesh.file)
            mesh.file = ""
            mesh.uservert = np.asarray(vertices, np.float32).ravel().tolist()
            mesh.userface = np.asarray(faces, np.int32).ravel().tolist()


def _solid(geom: mujoco.MjsGeom, bits: int) -> None:
    """A geom the cable meets (and only the cable).  No margin: MuJoCo 4 adds the margins of a flex contact
    but ignores its gap, so a margin would push the cable off at a distance instead of reporting it."""
    geom.contype, geom.conaffinity = bits, 0
    geom.solref, geom.solimp = SOLREF, SOLIMP


def _add_table(spec: mujoco.MjSpec, cell: WorkCell) -> None:
    s = cell.config
    (x0, x1), (y0, y1), t = s.table_x, s.table_y, s.table_thickness
    centre = [(x0 + x1) / 2, (y0 + y1) / 2, s.table_top_z - t / 2]
    _solid(
        spec.worldbody.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[(x1 - x0) / 2, (y1 - y0) / 2, t / 2], pos=centre), ROBOT
    )


def _add_tool(spec: mujoco.MjSpec, cell: WorkCell, world_T_tool: np.ndarray) -> np.ndarray:
    """The tool and, inside it, the cable (a flex pins its vertices to the body that holds it)."""
    arc = cable_arc(cell.config)
    spec.attach(cable_fragment(cell, arc, world_T_tool), frame=spec.worldbody.add_frame(), prefix="tool/")
    tool = spec.body(TOOL)
    spec.add_mesh(name="tool_mesh", file=str(cell.config.tool_mesh))
    tool.add_freejoint(name="tool_free")
    tool.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="tool_mesh", mass=cell.config.tool_mass, contype=0, conaffinity=0, group=1)
    for i, part in enumerate(cell.config.tool_parts):
        spec.add_mesh(name=f"tool_part_{i}", file=str(part))
        _solid(tool.add_geom(name=f"tool_part_{i}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"tool_part_{i}", density=0.0), ROBOT)
    for name, body in (("weld_holder", "world"), *((f"weld_{arm}", f"{arm}_tcp") for arm in ARMS)):
        relative = [*world_T_tool[:3, 3], *_quat(world_T_tool[:3, :3])] if body == "world" else [0.0] * 3 + [1.0, 0.0, 0.0, 0.0]
        weld = spec.add_equality(
            name=name, type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY, name1=body, name2=TOOL,
            data=[0.0, 0.0, 0.0, *relative, 1.0, 0.0], **HARD,
        )  # fmt: skip
        weld.active = body == "world"
    _add_eyelet(spec, cell)
    # The stops: the cable's top end (full extension) and the vertex where a stop resting under the ring's
    # hole leaves min_extension_m paid out (cable_arc places both).
    for name, k in (("stop_max", len(arc) - 1), ("stop_min", int(np.argmin(np.abs(arc - (cell.config.min_extension - STOP_DROP_M)))))):
        spec.body(f"tool/cable_{k}").add_geom(
            name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[STOP_RADIUS_M, 0, 0], density=0.0, contype=STOP, conaffinity=STOP, group=3
        )
    return arc


def cable_arc(s: CellConfig) -> np.ndarray:
    """Arc lengths of the cable's vertices from the connection point: the strain relief's three (its start,
    RELIEF_CLAMP_M before its end, its end), nodes every FINE_SPACING_M over the next FINE_LENGTH_M, then
    nodes spaced for stability at the tension and timestep up to the reel's full length, with a vertex for
    each stop where it leaves exactly the cell's extension paid out when it rests on the ring (a stop's
    centre STOP_DROP_M below the eyelet for the shortest, above it for the longest).  A cable too many nodes
    would need is a ConfigError."""
    spacing = stable_spacing(s)
    short, full = s.min_extension - STOP_DROP_M, s.max_extension + STOP_DROP_M
    if short - s.cable_exempt < spacing:
        raise ConfigError(
            f"{s.source}: balancer.min_extension_m: the replay's shortest stop needs {s.cable_exempt + STOP_DROP_M + spacing:.3g} m "
            f"(cable.exempt_m, the stop's {STOP_DROP_M:.3g} m below the eyelet and one node of {spacing:.3g} m)"
        )
    fine_end = min(s.cable_exempt + FINE_LENGTH_M, short - spacing)
    if fine_end - s.cable_exempt < FINE_SPACING_M:  # a shortest stop this close leaves no room for the fine part
        fine_end = s.cable_exempt
    fine = math.ceil((fine_end - s.cable_exempt) / FINE_SPACING_M - 1e-9)  # no edge over FINE_SPACING_M
    first, second = (max(1, math.floor((b - a) / spacing)) for a, b in ((fine_end, short), (short, full)))  # no edge under spacing
    nodes = RELIEF_END + 1 + fine + first + second
    if nodes > MAX_NODES:
        raise ConfigError(
            f"{s.source}: cable.mass_per_m_kg: {s.cable_mass_per_m:g} kg/m at {s.tension:g} N needs {nodes} cable nodes "
            f"over {full - s.cable_exempt:g} m (at most {MAX_NODES}); a lighter cable or a higher tension is needed"
        )
    return np.r_[
        0.0,
        s.cable_exempt - RELIEF_CLAMP_M,
        np.linspace(s.cable_exempt, fine_end, fine + 1),
        np.linspace(fine_end, short, first + 1)[1:],
        np.linspace(short, full, second + 1)[1:],
    ]


def stable_spacing(s: CellConfig) -> float:
    """The node spacing at which the tension's waves in the cable's own mass stay stable at the timestep."""
    wave = math.sqrt(s.tension / s.cable_mass_per_m) * TIMESTEP_S
    return max(WAVE_MARGIN * wave, 2.5 * s.cable_radius)


def vertex_masses(s: CellConfig, arc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(simulated, real) mass of each vertex: the cable halfway to its neighbours; a vertex whose edges are
    shorter than the stable spacing weighs (spacing / edge)² more, which slows the waves there by as much."""
    edges = np.diff(arc)
    real = s.cable_mass_per_m * (np.r_[edges, 0.0] + np.r_[0.0, edges]) / 2.0
    shortest = np.minimum(np.r_[edges, np.inf], np.r_[np.inf, edges])
    shortest[: RELIEF_END + 1] = np.inf  # in the tool: they do not move
    return real * np.maximum(1.0, (stable_spacing(s) / shortest) ** 2), real


def _initial_cable(cell: WorkCell, world_T_tool: np.ndarray, arc: np.ndarray) -> np.ndarray:
    """World positions of the vertices at the start: straight from the strain relief to the eyelet, then up."""
    s = cell.config
    z_t, p_c = world_T_tool[:3, 2], world_T_tool[:3, 3]
    start = p_c + s.cable_exempt * z_t
    reach = np.linalg.norm(cell.anchor - start)
    u = (cell.anchor - start) / reach
    along = arc - s.cable_exempt
    up = np.maximum(along - reach, 0.0)
    pos = start + np.outer(along - up, u) + np.outer(up, [0.0, 0.0, 1.0])
    pos[0] = p_c
    return pos


def cable_fragment(cell: WorkCell, arc: np.ndarray, world_T_tool: np.ndarray) -> mujoco.MjSpec:
    """The tool's body and the cable: a flex whose first vertices (the strain relief's, to RELIEF_END) sit in the tool,
    the others on bodies of their own in the world (three slides along the world's axes each: cheaper
    than under the tool).  The bodies lie on the straight line along z_t, the rod's rest shape."""
    s = cell.config
    mass, real = vertex_masses(s, arc)
    lift = 1.0 - real / mass  # gravity compensation: the weight of what a vertex's mass carries beyond the cable's own
    straight = world_T_tool[:3, 3] + np.outer(arc, world_T_tool[:3, 2])
    free = range(RELIEF_END + 1, len(arc))
    nodes = "".join(
        f'<body name="cable_{k}" pos="{_xyz(straight[k])}" gravcomp="{lift[k]:.9g}"><joint type="slide" axis="1 0 0"/><joint type="slide" axis="0 1 0"/>'
        f'<joint type="slide" axis="0 0 1"/><inertial pos="0 0 0" mass="{mass[k]:.9g}" diaginertia="1e-9 1e-9 1e-9"/></body>'
        for k in free
    )  # fmt: skip
    bodies = "relief " * (RELIEF_END + 1) + " ".join(f"cable_{k}" for k in free)
    vertices = " ".join(f"0 0 {a:.9g}" for a in arc[: RELIEF_END + 1]) + " " + " ".join("0 0 0" for _ in free)
    elements = " ".join(f"{k} {k + 1}" for k in range(len(arc) - 1))
    young = s.cable_bending_stiffness / (math.pi * s.cable_radius**4 / 4)
    elastic = f'<elasticity young="{young:.6g}" damping="{s.cable_damping:.6g}"/>' if young > 0 else ""
    return mujoco.MjSpec.from_string(
        f"""<mujoco><worldbody><body name="body" pos="{_xyz(world_T_tool[:3, 3])}" quat="{_xyz(_quat(world_T_tool[:3, :3]))}">
        <body name="relief"/></body>{nodes}</worldbody>
        <deformable><flex name="cable" dim="1" radius="{s.cable_radius:.9g}" body="{bodies}" vertex="{vertices}" element="{elements}">
          <contact contype="{CABLE}" conaffinity="{ROBOT}" selfcollide="none" {CONTACT}/>{elastic}
        </flex></deformable>
        <equality><flex name="edges" flex="cable" solref="0.004 1" solimp="0.9999 0.9999 0.001"/></equality></mujoco>"""
    )  # the inextensible edges are one equality


def _xyz(v: np.ndarray) -> str:
    return " ".join(f"{x:.9g}" for x in v)


def _add_eyelet(spec: mujoco.MjSpec, cell: WorkCell) -> None:
    """A frictionless ring around the anchor, in the horizontal plane: the balancer's cable exit."""
    half = math.pi * EYELET_RADIUS_M / EYELET_PIECES
    for k in range(EYELET_PIECES):
        a = 2 * math.pi * (k + 0.5) / EYELET_PIECES
        pos = cell.anchor + EYELET_RADIUS_M * np.array([math.cos(a), math.sin(a), 0.0])
        tangent = np.array([-math.sin(a), math.cos(a), 0.0])
        q = np.r_[1.0 + tangent[2], np.cross([0.0, 0.0, 1.0], tangent)]  # z onto the tangent
        spec.worldbody.add_geom(
            name=f"eyelet_{k}", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[EYELET_TUBE_M, half, 0], pos=pos, quat=q / np.linalg.norm(q),
            contype=ROBOT | STOP, conaffinity=STOP, friction=[0.0, 0.0, 0.0], condim=1, priority=1, solref=SOLREF, solimp=SOLIMP,
        )  # fmt: skip  # priority: its condim and friction, not the cable's, rule the contact


@dataclass(frozen=True, eq=False)
class FingerSlide:
    """A finger's body: at jaw opening o its position in its parent is ``open_pos + per_opening · (o − stroke)``."""

    body: int
    open_pos: np.ndarray
    per_opening: np.ndarray  # m of travel (in the parent's frame) per m of opening


def _side(model: mujoco.MjModel, body: int) -> float:
    """Which side of the flange's y a finger box is on (+1 or -1): where its geometry's centre sits."""
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, model.body_quat[body])
    return float(np.sign(model.body_pos[body][1] + (R.reshape(3, 3) @ model.geom_pos[model.body_geomadr[body]])[1]))


def finger_slides(cell: WorkCell, model: mujoco.MjModel) -> dict[str, list[FingerSlide]]:
    """The bodies each arm's jaw opening moves, read from the cell file: its finger boxes (open at the stroke,
    each moving half the change along the flange's y, towards the jaw's centre), or the URDF's finger links,
    each sliding along its prismatic joint's axis by its share of the opening (``gripper.finger_joints``)."""
    s = cell.config
    out: dict[str, list[FingerSlide]] = {}
    if s.finger_joints is None:
        for arm in ARMS:
            bodies = [model.body(f"{arm}_finger_{side}").id for side in ("a", "b")]
            out[arm] = [FingerSlide(b, model.body_pos[b].copy(), np.array([0.0, 0.5 * _side(model, b), 0.0])) for b in bodies]
        return out
    joints = {j.get("name"): j for j in ET.fromstring(cell.robot.urdf_xml).findall("joint")}
    for arm, gains in s.finger_joints.gains.items():
        norm = sum(k * k for _, k in gains)
        out[arm] = []
        for name, k in gains:
            joint = joints[name]
            axis = np.array(
                [float(v) for v in (joint.find("axis").get("xyz", "1 0 0") if joint.find("axis") is not None else "1 0 0").split()]
            )
            body = model.body(joint.find("child").get("link")).id
            R = np.zeros(9)
            mujoco.mju_quat2Mat(R, model.body_quat[body])
            step = R.reshape(3, 3) @ (axis / np.linalg.norm(axis)) * (k / norm)  # the joint's axis, in the parent's frame
            out[arm].append(FingerSlide(body, model.body_pos[body].copy(), step))
    return out


def _add_wrist_sensors(spec: mujoco.MjSpec, cell: WorkCell) -> None:
    for arm in ARMS:
        flange = cell.robot.model.frames[cell.robot.arms[arm].tool0_frame].name
        spec.body(flange).add_site(name=f"{arm}_ft")
        for kind, sensor in (("force", mujoco.mjtSensor.mjSENS_FORCE), ("torque", mujoco.mjtSensor.mjSENS_TORQUE)):
            spec.add_sensor(name=f"{arm}_{kind}", type=sensor, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"{arm}_ft")


def _place_cable(cm: CellModel, cell: WorkCell, world_T_tool: np.ndarray) -> None:
    """Move the free vertices from the straight rest line onto the initial cable."""
    m, d = cm.model, cm.data
    mujoco.mj_forward(m, d)
    target = _initial_cable(cell, world_T_tool, cm.arc)
    for v, body in enumerate(m.flex_vertbodyid):
        if body in cm.free_bodies:
            adr = m.jnt_qposadr[m.body_jntadr[body]]
            d.qpos[adr : adr + 3] = target[v] - d.flexvert_xpos[v]
    mujoco.mj_forward(m, d)


def build(cell: WorkCell, world_T_tool: np.ndarray, joint_names: list[str]) -> CellModel:
    """The cell with the tool at ``world_T_tool`` in its holder and the cable straight to the eyelet."""
    world_T_tool = np.asarray(world_T_tool, float)
    spec = _robot_spec(cell)
    _add_table(spec, cell)
    arc = _add_tool(spec, cell, world_T_tool)
    _add_wrist_sensors(spec, cell)
    model = spec.compile()
    data = mujoco.MjData(model)
    joints = [model.joint(name).id for name in joint_names]
    vert = model.flex_vertbodyid
    free = vert[vert != model.body("tool/relief").id]
    dofs = model.body_dofadr[free][:, None] + np.arange(3)
    cm = CellModel(
        model, data, model.jnt_qposadr[joints], model.jnt_dofadr[joints], arc, free, dofs, model.body_mass[free].copy(),
        model.body_gravcomp[free].copy(),
        int(vert[-1]), model.equality("tool/edges").id, finger_slides(cell, model),
    )  # fmt: skip
    _place_cable(cm, cell, world_T_tool)
    data.xfrc_applied[cm.top, 2] = cell.config.tension
    return cm
