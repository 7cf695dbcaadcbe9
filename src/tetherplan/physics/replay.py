"""Replay a timed plan in MuJoCo and record what a real cable does: wrist force/torque, contacts,
bending at the connection point, winding around the holding wrist, the reel.

The arms follow the trajectory exactly (positions interpolated between the controller samples,
velocities their finite differences); the tool is welded to its holder, a gripper or a goal;
the cable and the balancer move freely.  One record per controller period.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from ..errors import ConfigError
from ..io.export import timeline
from ..io.plan_file import Plan
from ..scene.workcell import WorkCell
from .model import ARMS, CellModel, build
from .winding import winding_turns

ROBOT_PREFIXES = ("left_", "right_", "frame_")


@dataclass(eq=False)
class Record:
    """The simulated cell once per controller period (N records)."""

    t: np.ndarray  # (N,)
    force: dict = field(default_factory=dict)  # arm -> (N,3) N, in the tool0 frame, on the subtree below the flange
    torque: dict = field(default_factory=dict)  # arm -> (N,3) N·m, same
    holding: list = field(default_factory=list)  # (N,) the arms that hold the tool
    contacts: list = field(default_factory=list)  # (N,) robot links the cable touches
    table_contact: np.ndarray | None = None  # (N,) whether the cable touches the table
    bend_deg: np.ndarray | None = None  # (N,) angle between z_t (the strain relief) and the flex's first edge
    winding: dict = field(default_factory=dict)  # arm -> (N,) turns of the flexible cable about that wrist's axis
    reel_m: np.ndarray | None = None  # (N,) cable paid out: connection point to the anchor along the cable
    tension_n: np.ndarray | None = None  # (N,) the reel's pull, stop force included
    nodes: np.ndarray | None = None  # (N, nodes, 3) the flex's node positions
    wall_s: float = 0.0
    tracking_rad: float = 0.0  # worst gap between the simulated and the planned joints


class _Grip:
    """Which welds hold the tool; switched at the plan's grasps and releases."""

    def __init__(self, cell_model: CellModel):
        self.cm = cell_model
        self.holders: set[str] = set()

    def _on(self, name: str) -> None:
        m, d = self.cm.model, self.cm.data
        i = self.cm.weld(name)
        b1, b2 = m.eq_obj1id[i], m.eq_obj2id[i]
        relpos = d.xmat[b1].reshape(3, 3).T @ (d.xpos[b2] - d.xpos[b1])
        inverse, relquat = np.zeros(4), np.zeros(4)
        mujoco.mju_negQuat(inverse, d.xquat[b1])
        mujoco.mju_mulQuat(relquat, inverse, d.xquat[b2])
        m.eq_data[i] = [0.0, 0.0, 0.0, *relpos, *relquat, 1.0, 0.0]  # as it is now: closing does not yank the tool
        d.eq_active[i] = 1

    def _off(self, name: str) -> None:
        self.cm.data.eq_active[self.cm.weld(name)] = 0

    def grasp(self, arm: str) -> None:
        self._on(f"weld_{arm}")
        self._off("weld_holder")
        self.holders.add(arm)

    def release(self, arm: str) -> None:
        self._off(f"weld_{arm}")
        self.holders.discard(arm)
        if not self.holders:
            self._on("weld_holder")  # placed: the goal's fixture holds it


def _events(plan: Plan) -> list[tuple[float, str, str]]:
    return [(s.trajectory.start, s.kind, s.arm) for s in plan.segments if s.kind in ("grasp", "release")]


def _link_names(model: mujoco.MjModel) -> list[str]:
    return [model.body(model.geom_bodyid[g]).name for g in range(model.ngeom)]


def _cable_contacts(cm: CellModel, links: list[str]) -> tuple[set[str], bool]:
    """Robot links the cable touches now, and whether it touches the table."""
    touched, table = set(), False
    for c in cm.data.contact[: cm.data.ncon]:
        side = 0 if c.flex[0] >= 0 else 1 if c.flex[1] >= 0 else None
        if side is None or c.geom[1 - side] < 0:
            continue
        name = links[c.geom[1 - side]]
        if name.startswith(ROBOT_PREFIXES):
            touched.add(name)
        elif cm.model.geom(c.geom[1 - side]).name == "table":
            table = True
    return touched, table


def simulate(cell: WorkCell, plan: Plan) -> Record:
    """Run the plan's trajectory with the cable and balancer in MuJoCo; one record per period."""
    if not plan.timed:
        raise ConfigError(f"the plan has no trajectory (format {plan.format_version}): plan it again with this version to simulate it")
    line = timeline(plan)
    cm = build(cell, plan.segments[0].tool_pose[0], plan.joint_names)
    m, d = cm.model, cm.data
    dt = m.opt.timestep
    per_record = max(1, int(round(line.period / dt)))
    steps = int(round(line.t[-1] / dt))
    times = np.arange(steps + 1) * dt
    Q = np.stack([np.interp(times, line.t, line.q[:, j]) for j in range(12)], axis=1)
    V = np.vstack([np.diff(Q, axis=0) / dt, np.zeros((1, 12))])
    d.qpos[cm.qpos] = Q[0]
    mujoco.mj_forward(m, d)
    grip, events, links = _Grip(cm), _events(plan), _link_names(m)
    rec = _Recorder(cell, cm)
    t0, e, worst = time.perf_counter(), 0, 0.0
    for k in range(steps + 1):
        while e < len(events) and events[e][0] <= times[k] + 1e-9:
            _, kind, arm = events[e]
            grip.grasp(arm) if kind == "grasp" else grip.release(arm)
            e += 1
        d.qpos[cm.qpos], d.qvel[cm.qvel] = Q[k], V[k]
        mujoco.mj_step(m, d)
        if k % per_record == 0:
            worst = max(worst, float(np.abs(d.qpos[cm.qpos] - Q[min(k + 1, steps)]).max()))
            rec.take(times[k], sorted(grip.holders), *_cable_contacts(cm, links))
        if not np.isfinite(d.qpos).all():
            raise ConfigError(f"the simulation diverged at t = {times[k]:.3f} s")
    out = rec.record()
    out.wall_s, out.tracking_rad = time.perf_counter() - t0, worst
    return out


class _Recorder:
    def __init__(self, cell: WorkCell, cm: CellModel):
        self.cell, self.cm = cell, cm
        self.rows: list[dict] = []
        self.tool = cm.model.body("tool").id
        self.tool0 = {arm: cm.model.body(f"{arm}_tool0").id for arm in ARMS}

    def take(self, t: float, holding: list[str], touched: set[str], table: bool) -> None:
        m, d = self.cm.model, self.cm.data
        nodes = d.flexvert_xpos.copy()
        z_t = d.xmat[self.tool].reshape(3, 3)[:, 2]
        first = nodes[1] - nodes[0]
        bend = float(np.degrees(np.arccos(np.clip(z_t @ first / np.linalg.norm(first), -1.0, 1.0))))
        reel_length = float(d.sensor("reel_length").data[0])
        stop = float(d.sensor("reel_stop").data[0])
        lower, upper = m.tendon_range[m.tendon("reel").id]
        pull = self.cell.scene.tension + (-stop if reel_length < (lower + upper) / 2 else stop)  # the stop is unsigned
        winding = {}
        for arm in ARMS:  # about each wrist's last axis (the flange's z)
            R, p = d.xmat[self.tool0[arm]].reshape(3, 3), d.xpos[self.tool0[arm]]
            winding[arm] = winding_turns(nodes, p, R[:, 2])
        self.rows.append(
            {
                "t": t,
                "force": {a: d.sensor(f"{a}_force").data.copy() for a in ARMS},
                "torque": {a: d.sensor(f"{a}_torque").data.copy() for a in ARMS},
                "holding": holding,
                "contacts": sorted(touched),
                "table": table,
                "bend": bend,
                "winding": winding,
                "reel": reel_length + self.cm.flexible_m + self.cell.scene.cable_exempt,
                "tension": pull,
                "nodes": nodes,
            }
        )

    def record(self) -> Record:
        rows = self.rows
        return Record(
            t=np.array([r["t"] for r in rows]),
            force={a: np.array([r["force"][a] for r in rows]) for a in ARMS},
            torque={a: np.array([r["torque"][a] for r in rows]) for a in ARMS},
            holding=[r["holding"] for r in rows],
            contacts=[r["contacts"] for r in rows],
            table_contact=np.array([r["table"] for r in rows]),
            bend_deg=np.array([r["bend"] for r in rows]),
            winding={a: np.array([r["winding"][a] for r in rows]) for a in ARMS},
            reel_m=np.array([r["reel"] for r in rows]),
            tension_n=np.array([r["tension"] for r in rows]),
            nodes=np.array([r["nodes"] for r in rows]),
        )
