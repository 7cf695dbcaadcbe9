"""The MuJoCo model of the work cell, built at run time from the planner's own URDF and scene file.

What is in it, and why:

- **Robot**: the URDF the planner uses (mounts and joint limits written in), with fixed frames
  kept (``{arm}_tool0`` carries each wrist's force/torque sensor).  The arms are driven
  kinematically: their positions and velocities are written from the trajectory every step,
  with a large armature so that contact and weld reactions cannot push them off it — a plan
  is a position trajectory, and a UR's position controller tracks it to well under a mrad.
  Robot links do not collide with one another (the planner has checked that); they collide
  with the cable.  The gripper boxes are massless: like a sensor tared with its gripper, the
  wrist readings then hold the tool and the cable only, as the static model does.
- **Table** as a box, colliding with the cable.
- **Tool**: a free body with the mesh's mass (``tool.mass_kg``) and its inertia as a solid of
  uniform density, held by welds: to the world in its holder and at a goal, to a gripper's TCP
  while grasped (switched on at a grasp, off at a release; both during a handover).
- **Cable**: its first ``cable.exempt_m`` is the strain relief, rigid along z_t from the
  connection point (the length the planner lets touch the tool); the rest of the last
  ``balancer.min_extension_m`` — the length that never enters the reel — is a 1-D MuJoCo flex
  (a discrete elastic rod with ``cable.bending_stiffness_nm2``, mass ``cable.mass_per_m_kg``,
  radius ``cable.radius_m``), its first node pinned to the strain relief's end.  Above it, a
  straight tendon runs to the anchor: the balancer.
- **Balancer**: a constant force ``balancer.tension_n`` on that tendon, its range the reel's
  extension range; the clamp where it holds the cable is a 50 g weightless body.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import ConfigError
from ..scene.workcell import WorkCell

TIMESTEP_S = 0.001
ARMATURE = 10.0  # kg m^2 on every arm joint: the kinematic drive's stiffness against reactions
CLAMP_MASS_KG = 0.05
WAVE_MARGIN = 1.5  # node spacing >= this x (wave speed x timestep): the inextensible cable stays stable
MAX_NODES = 40
HARD = {"solref": [0.004, 1.0], "solimp": [0.9999, 0.9999, 0.001, 0.5, 2.0]}  # welds and the pin: no give
GRIPPER_BODIES = ("gripper_palm", "finger_a", "finger_b")
ARMS = ("left", "right")


@dataclass(eq=False)
class CellModel:
    """The compiled model and the indices the replay needs."""

    model: mujoco.MjModel
    data: mujoco.MjData
    qpos: np.ndarray  # qpos addresses of the 12 arm joints, in the plan's order
    qvel: np.ndarray
    flexible_m: float  # length of the flex part of the cable
    nodes: int

    def weld(self, name: str) -> int:
        return self.model.equality(name).id


def _quat(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(R, float).ravel())
    return q


def _x_onto(u: np.ndarray) -> np.ndarray:
    """The quaternion turning +x onto the unit vector ``u``."""
    q = np.r_[1.0 + u[0], np.cross([1.0, 0.0, 0.0], u)]
    if np.linalg.norm(q) < 1e-9:
        return np.array([0.0, 0.0, 0.0, 1.0])
    return q / np.linalg.norm(q)


def _robot_spec(cell: WorkCell) -> mujoco.MjSpec:
    xml = cell.robot.urdf_xml.replace("package://", cell.robot.package_dirs[0].rstrip("/") + "/")
    spec = mujoco.MjSpec.from_string(xml)
    spec.compiler.fusestatic = False  # keep {arm}_tool0 and {arm}_tcp
    spec.option.timestep = TIMESTEP_S
    for g in spec.geoms:
        g.contype, g.conaffinity = 1, 0  # robot links hit the cable, not one another
    for j in spec.joints:
        j.armature = ARMATURE
    for b in spec.bodies:
        if b.name.endswith(GRIPPER_BODIES):
            b.mass, b.inertia, b.explicitinertial = 1e-9, [1e-12] * 3, True
        elif b.name != "world":
            b.gravcomp = 1.0
    return spec


def _add_table(spec: mujoco.MjSpec, cell: WorkCell) -> None:
    s = cell.scene
    (x0, x1), (y0, y1), t = s.table_x, s.table_y, s.table_thickness
    centre = [(x0 + x1) / 2, (y0 + y1) / 2, s.table_top_z - t / 2]
    spec.worldbody.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[(x1 - x0) / 2, (y1 - y0) / 2, t / 2], pos=centre)
    spec.geoms[-1].contype, spec.geoms[-1].conaffinity = 1, 0


def _add_tool(spec: mujoco.MjSpec, cell: WorkCell, world_T_tool: np.ndarray) -> None:
    spec.add_mesh(name="tool_mesh", file=str(cell.scene.tool_mesh))
    tool = spec.worldbody.add_body(name="tool", pos=world_T_tool[:3, 3], quat=_quat(world_T_tool[:3, :3]))
    tool.add_freejoint(name="tool_free")
    tool.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="tool_mesh", mass=cell.scene.tool_mass, contype=0, conaffinity=0)
    for name, body in (("weld_holder", "world"), *((f"weld_{arm}", f"{arm}_tcp") for arm in ARMS)):
        relative = [*world_T_tool[:3, 3], *_quat(world_T_tool[:3, :3])] if body == "world" else [0.0] * 3 + [1.0, 0.0, 0.0, 0.0]
        weld = spec.add_equality(
            name=name, type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY, name1=body, name2="tool",
            data=[0.0, 0.0, 0.0, *relative, 1.0, 0.0], **HARD,
        )  # fmt: skip
        weld.active = body == "world"


def cable_nodes(cell: WorkCell) -> tuple[float, int]:
    """Length of the flex part and its node count: spaced for stability at the tension and timestep."""
    s = cell.scene
    length = s.min_extension - s.cable_exempt
    wave = math.sqrt(s.tension / s.cable_mass_per_m) * TIMESTEP_S
    spacing = max(WAVE_MARGIN * wave, 2.5 * s.cable_radius)
    nodes = min(MAX_NODES, int(length / spacing) + 1)
    if nodes < 3:
        raise ConfigError(
            f"{s.source}: cable.mass_per_m_kg: {s.cable_mass_per_m:g} kg/m at {s.tension:g} N leaves fewer than 3 cable nodes "
            f"in {length:g} m; a heavier cable or a longer balancer.min_extension_m is needed"
        )
    return length, nodes


def _add_cable(spec: mujoco.MjSpec, cell: WorkCell, world_T_tool: np.ndarray) -> tuple[float, int]:
    s = cell.scene
    length, n = cable_nodes(cell)
    # The strain relief: the cable's first cable.exempt_m leaves the tool rigidly along z_t.
    start = world_T_tool[:3, 3] + s.cable_exempt * world_T_tool[:3, 2]
    u = (cell.anchor - start) / np.linalg.norm(cell.anchor - start)
    centre, q = start + u * length / 2, _x_onto(u)
    inertia = math.pi * s.cable_radius**4 / 4
    young = s.cable_bending_stiffness / inertia
    elastic = f'<elasticity young="{young:.6g}" damping="0.002"/>' if young > 0 else ""
    fragment = mujoco.MjSpec.from_string(
        f"""<mujoco><worldbody>
        <flexcomp name="cable" type="grid" dim="1" count="{n} 1 1" spacing="{length / (n - 1):.9g} 1 1"
                  radius="{s.cable_radius:.9g}" mass="{s.cable_mass_per_m * length:.9g}"
                  pos="{centre[0]:.9g} {centre[1]:.9g} {centre[2]:.9g}" quat="{q[0]:.9g} {q[1]:.9g} {q[2]:.9g} {q[3]:.9g}">
          <edge equality="true" solref="0.004 1" solimp="0.9999 0.9999 0.001"/>
          <contact contype="2" conaffinity="1" selfcollide="none"/>{elastic}
        </flexcomp></worldbody></mujoco>"""
    )
    spec.attach(fragment, frame=spec.worldbody.add_frame(), prefix="cable/")
    if young > 0:
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_DISCRETE  # the rod's elasticity needs it
    # The first node stays where it starts in the tool's frame: the strain relief's end.
    pin = spec.add_equality(name="cable_pin", type=mujoco.mjtEq.mjEQ_CONNECT, objtype=mujoco.mjtObj.mjOBJ_BODY, data=[0.0] * 12, **HARD)
    pin.name1, pin.name2 = "cable/cable_0", "tool"
    clamp = spec.body(f"cable/cable_{n - 1}")
    clamp.mass, clamp.gravcomp = CLAMP_MASS_KG, 1.0
    clamp.add_site(name="clamp")
    spec.worldbody.add_site(name="anchor", pos=cell.anchor)
    reel = spec.add_tendon(name="reel", limited=mujoco.mjtLimited.mjLIMITED_TRUE, range=[0.0, s.max_extension - s.min_extension])
    reel.wrap_site("anchor"), reel.wrap_site("clamp")
    motor = spec.add_actuator(name="balancer", target="reel", trntype=mujoco.mjtTrn.mjTRN_TENDON)
    motor.set_to_motor()
    motor.ctrlrange = [-10 * s.tension, 0.0]
    for name, kind in (("reel_length", mujoco.mjtSensor.mjSENS_TENDONPOS), ("reel_stop", mujoco.mjtSensor.mjSENS_TENDONLIMITFRC)):
        spec.add_sensor(name=name, type=kind, objtype=mujoco.mjtObj.mjOBJ_TENDON, objname="reel")
    return length, n


def _add_wrist_sensors(spec: mujoco.MjSpec) -> None:
    for arm in ARMS:
        spec.body(f"{arm}_tool0").add_site(name=f"{arm}_ft")
        for kind, sensor in (("force", mujoco.mjtSensor.mjSENS_FORCE), ("torque", mujoco.mjtSensor.mjSENS_TORQUE)):
            spec.add_sensor(name=f"{arm}_{kind}", type=sensor, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"{arm}_ft")


def build(cell: WorkCell, world_T_tool: np.ndarray, joint_names: list[str]) -> CellModel:
    """The cell with the tool at ``world_T_tool`` in its holder and the cable hanging straight."""
    spec = _robot_spec(cell)
    _add_table(spec, cell)
    _add_tool(spec, cell, np.asarray(world_T_tool, float))
    length, nodes = _add_cable(spec, cell, np.asarray(world_T_tool, float))
    _add_wrist_sensors(spec)
    model = spec.compile()
    data = mujoco.MjData(model)
    joints = [model.joint(name).id for name in joint_names]
    data.ctrl[model.actuator("balancer").id] = -cell.scene.tension
    return CellModel(model, data, model.jnt_qposadr[joints], model.jnt_dofadr[joints], length, nodes)
