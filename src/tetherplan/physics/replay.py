"""Replay a timed plan in MuJoCo and record what a real cable does: wrist force/torque, contacts along
the whole cable (every step), its distance to each robot link, its bend at the strain relief, its wraps
about each arm link, the reel.

The arms follow the trajectory exactly (positions interpolated between the controller samples,
velocities their finite differences); the tool is welded to its holder, a gripper or a goal;
the cable and the balancer move freely.  Before the plan's first sample the cell is left still
for ``SETTLE_S`` so the cable starts at rest, sagging.  One record per controller period.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from ..cell.workcell import WorkCell
from ..defaults import UPPER_CABLE_FROM_M as UPPER_FROM_M
from ..errors import ConfigError
from ..io.export import timeline
from ..model.plan import Plan
from .accidents import Accident, Watch
from .eyelet import exit_angle_deg, eyelet_crossing, in_housing
from .model import ARMS, DRAG_PER_S, FINE_LENGTH_M, REEL_GUIDE_PER_S, RELIEF_END, TOOL, CellModel, build
from .probe import Probe, cable_pairs, link_kinds
from .twist import TwistMeter
from .wrapping import linking_turns

SETTLE_S = 0.5
MIN_SEGMENT_M = 0.01  # joints closer than this share a link segment


@dataclass(eq=False)
class Record:
    """The simulated cell once per controller period (N records), and the contact totals of every step."""

    t: np.ndarray  # (N,)
    links: list[str]  # the robot links, in the order of the per-link arrays
    segments: list[str]  # the link segments the wraps are measured about
    force: dict = field(default_factory=dict)  # arm -> (N,3) N, in the tool0 frame, on the subtree below the flange
    torque: dict = field(default_factory=dict)  # arm -> (N,3) N·m, same
    holding: list = field(default_factory=list)  # (N,) the arms that hold the tool
    contacts: list = field(default_factory=list)  # (N,) robot links the cable touched during the period
    bend_deg: np.ndarray | None = None  # (N,) angle between z_t (the strain relief) and the cable 10 cm past it
    wraps: np.ndarray | None = None  # (N, segments) turns of the cable about each link segment (Gauss linking integral)
    reel_m: np.ndarray | None = None  # (N,) cable paid out: connection point to the eyelet along the cable
    tension_n: np.ndarray | None = None  # (N,) the cable's tension at the tool: its edge's constraint force 10 cm past the strain relief
    nodes: np.ndarray | None = None  # (N, vertices, 3) the cable's vertices
    contact_s: np.ndarray | None = None  # (links,) seconds each link touched the cable, counted every step
    min_distance_m: np.ndarray | None = None  # (links,) the cable's closest approach to each link (< 0: into it); inf: never within PROBE_M
    upper_min_distance_m: np.ndarray | None = None  # (links,) the same for cable beyond UPPER_FROM_M
    upper_contact_s: np.ndarray | None = None  # (links,) the same for cable beyond UPPER_FROM_M
    exit_deg: np.ndarray | None = None  # (N,) the cable's angle from straight down where it leaves the eyelet
    accident: Accident | None = None  # what ended the replay early (physics/accidents.py); None: it ran to the end
    twist_turns: np.ndarray | None = None  # (N,) the twist the cable carries since the start, in turns (physics/twist.py)
    stop_s: dict = field(default_factory=dict)  # "min" / "max" -> seconds a stop rested on the eyelet, counted every step
    stop_first_s: dict = field(default_factory=dict)  # "min" / "max" -> when it first did (absent: never)
    housing_contact_s: float = 0.0  # seconds anything touched the balancer's housing (records: the probe's period)
    housing: list = field(default_factory=list)  # (N,) what touched the housing at each record: robot links, "tool", "cable"
    housing_touched: list = field(default_factory=list)  # all that touched it
    housing_min_distance_m: dict = field(default_factory=dict)  # body -> its closest approach to the housing, within PROBE_M
    any_contact_s: float = 0.0  # seconds with any cable-robot contact
    any_upper_contact_s: float = 0.0  # seconds with any cable-robot contact beyond UPPER_FROM_M
    tool_contact_s: float = 0.0
    table_contact_s: float = 0.0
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
    """The plan's grasps and releases; a plan that starts with the tool in a hand (``start.held_by``) grasps it
    before the replay settles, where the hand holds it."""
    first = plan.segments[0]
    held = [(-math.inf, "grasp", first.holding)] if first.holding is not None else []
    return held + [(s.trajectory.start, s.kind, s.arm) for s in plan.segments if s.kind in ("grasp", "release")]


class _Contacts:
    """Cable contacts of every step: time per robot link (all of the cable, and beyond UPPER_FROM_M), with the
    tool and the table; and the closest approach per link, from the probe at each record and from every
    step's contacts where the cable sinks into a link."""

    def __init__(self, cm: CellModel, dt: float):
        self.links, self.kind = link_kinds(cm.model)
        n = len(self.links)
        self.upper = cm.arc[:-1] + np.diff(cm.arc) / 2 >= UPPER_FROM_M  # per flex element (edge)
        self.cm, self.dt, self.n = cm, dt, n
        self.probe = Probe(cm, self.kind, n)
        self.time = np.zeros(n + 2)
        self.upper_time = np.zeros(n)
        self.least = np.full(n, np.inf)
        self.upper_least = np.full(n, np.inf)
        self.any_time = self.any_upper_time = 0.0
        self.period = np.zeros(n, bool)  # the links touched since the last record
        self.housing_least = np.full(n + 1, np.inf)  # per link and (last) the tool
        self.housing_now: list[str] = []  # what the probe found touching the housing at the last record

    def step(self) -> None:
        kind, edge, dist = cable_pairs(self.cm.model, self.cm.data, self.kind)
        if len(kind) == 0:
            return
        touching = dist <= 0.0
        into = touching & (kind < self.n)  # the cable in a robot link
        into_upper = into & self.upper[edge]
        np.minimum.at(self.least, kind[into], dist[into])
        np.minimum.at(self.upper_least, kind[into_upper], dist[into_upper])
        hit = np.zeros(self.n + 2, bool)
        hit[kind[touching]] = True
        upper = np.zeros(self.n, bool)
        upper[kind[into_upper]] = True
        self.time += hit * self.dt
        self.upper_time += upper * self.dt
        self.any_time += self.dt * bool(hit[: self.n].any())
        self.any_upper_time += self.dt * bool(upper.any())
        self.period |= hit[: self.n]

    def take(self) -> list[str]:
        least, upper_least = self.probe.distances(self.cm.data, self.upper)
        self.least, self.upper_least = np.minimum(self.least, least), np.minimum(self.upper_least, upper_least)
        housing = self.probe.housing_distances()
        self.housing_least = np.minimum(self.housing_least, housing)
        self.housing_now = [([*self.links, "tool"])[i] for i in np.flatnonzero(housing <= 0.0)]
        hit, self.period = self.period, np.zeros(self.n, bool)
        return [self.links[i] for i in np.nonzero(hit)[0]]


class _Stops:
    """Time each of the cable's stops rests on the eyelet, counted every step."""

    def __init__(self, cm: CellModel):
        m = cm.model
        self.cm = cm
        self.stops = {name: m.geom(f"stop_{name}").id for name in ("min", "max")}
        self.eyelet = np.array([g for g in range(m.ngeom) if m.geom(g).name.startswith("eyelet_")])
        self.time = dict.fromkeys(self.stops, 0.0)
        self.first: dict[str, float] = {}  # when each stop first rested on the eyelet
        self.since_record = False  # a stop rested on it since the last record

    def step(self, now: float, dt: float) -> None:
        d = self.cm.data
        if d.ncon == 0:
            return
        geom, dist = d.contact.geom, d.contact.dist
        on_ring = np.isin(geom, self.eyelet).any(axis=1) & (dist <= 0.0)
        for name, g in self.stops.items():
            if (on_ring & (geom == g).any(axis=1)).any():
                self.time[name] += dt
                self.first.setdefault(name, now)
                self.since_record = True

    def rested(self) -> bool:
        """Whether a stop rested on the eyelet since the last call."""
        rested, self.since_record = self.since_record, False
        return rested


class _Jaws:
    """The fingers at the plan's jaw openings, in the simulated model and its probe (a finger's body moved in its parent)."""

    def __init__(self, cell: WorkCell, cm: CellModel, models: list[mujoco.MjModel]):
        s = cell.config
        self.cm, self.models, self.range = cm, models, (s.gripper_min_opening, s.gripper_stroke)
        self.now: tuple | None = None

    def set(self, openings: np.ndarray) -> None:
        lo, hi = self.range
        key = tuple(np.clip(openings, lo, hi).round(9))
        if key == self.now:
            return
        self.now = key
        for arm, opening in zip(ARMS, key):
            for f in self.cm.fingers[arm]:
                for m in self.models:
                    m.body_pos[f.body] = f.open_pos + f.per_opening * (opening - hi)


class _Reel:
    """What the balancer does to the cable above its eyelet (wound on the drum in the real device): carries
    its weight and guides it (sideways damping); and the cable's drag in the air below it."""

    def __init__(self, cell: WorkCell, cm: CellModel):
        self.cm, self.anchor = cm, cell.anchor
        self.vertices = np.isin(cm.model.flex_vertbodyid, cm.free_bodies)

    def step(self) -> None:
        m, d, cm = self.cm.model, self.cm.data, self.cm
        edge, _ = eyelet_crossing(d.flexvert_xpos, self.anchor)
        reeled = (np.arange(len(self.vertices)) > edge)[self.vertices]  # past the eyelet, by arc length
        m.body_gravcomp[cm.free_bodies] = np.where(reeled, 1.0, cm.gravcomp)
        rate = np.where(reeled, REEL_GUIDE_PER_S, DRAG_PER_S)[:, None] * np.array([1.0, 1.0, 0.0]) + np.array([0.0, 0.0, 1.0]) * DRAG_PER_S
        d.qfrc_applied[cm.free_dofs] = -(rate * cm.free_mass[:, None]) * d.qvel[cm.free_dofs]


def link_segments(cm: CellModel, arm_joints: dict[str, list[str]]) -> tuple[list[str], np.ndarray]:
    """Each arm link's own segment, as pairs of body ids: a joint's body to the next joint's, and the last
    joint's to the TCP — the wrist's last link and the gripper it carries are one rigid body, and a cable
    coiled about the wrist spans both.  Segments are named by the link's body."""
    m = cm.model
    names, pairs = [], []
    for arm in ARMS:
        chain = [m.jnt_bodyid[m.joint(j).id] for j in arm_joints[arm]] + [m.body(f"{arm}_tcp").id]
        for a, b in zip(chain[:-1], chain[1:]):
            names.append(m.body(a).name)
            pairs.append((a, b))
    return names, np.array(pairs)


def simulate(cell: WorkCell, plan: Plan, progress: Callable[[float], None] | None = None) -> Record:
    """Run the plan's trajectory with the cable and balancer in MuJoCo; one record per period
    (``progress``: told the fraction of the plan's time replayed, every simulated second)."""
    if not plan.timed:
        raise ConfigError(f"the plan has no trajectory (format {plan.format_version}): plan it again with this version to simulate it")
    line = timeline(plan)
    start = plan.task.get("start", {}) if isinstance(plan.task, dict) else {}
    twist = float(start.get("twist_deg", 0.0))  # what a plan that continues another starts with
    return run(
        cell, plan.segments[0].tool_pose[0], plan.joint_names, line.t, line.q, _events(plan), line.period, progress, line.gripper, twist
    )


def run(
    cell: WorkCell,
    world_T_tool: np.ndarray,
    joint_names: list[str],
    t: np.ndarray,
    q: np.ndarray,
    events: list,
    period: float,
    progress: Callable[[float], None] | None = None,
    openings: np.ndarray | None = None,
    twist_deg: float = 0.0,
) -> Record:
    """Drive the arms along joints ``q`` (N, joints) at times ``t`` (from 0), the tool starting in its holder
    at ``world_T_tool``; ``events`` are (time, "grasp" | "release", arm) in time order; ``openings`` (N, 2): the
    left and right jaws' openings at each sample (None: both open); ``twist_deg``: the twist the cable carries at
    the start (the replay's cable starts untwisted; the count it reports starts here)."""
    cm = build(cell, world_T_tool, joint_names)
    m, d = cm.model, cm.data
    dt = m.opt.timestep
    per_record = max(1, int(round(period / dt)))
    settle, steps = int(round(SETTLE_S / dt)), int(round(t[-1] / dt))
    second = max(1, int(round(1.0 / dt)))
    times = np.arange(-settle, steps + 1) * dt
    Q = np.stack([np.interp(times, t, q[:, j]) for j in range(q.shape[1])], axis=1)
    V = np.vstack([np.diff(Q, axis=0) / dt, np.zeros((1, Q.shape[1]))])
    d.qpos[cm.qpos] = Q[0]
    mujoco.mj_forward(m, d)
    grip, reel, stops = _Grip(cm), _Reel(cell, cm), _Stops(cm)
    contacts, rec = _Contacts(cm, dt), _Recorder(cell, cm, joint_names, twist_deg)
    watch, accident = Watch(cell, cm, contacts.links, contacts.kind), None
    jaws = _Jaws(cell, cm, [cm.model, contacts.probe.model])
    t0, e, worst = time.perf_counter(), 0, 0.0
    for k, now in enumerate(times):
        while e < len(events) and events[e][0] <= now + 1e-9:
            _, kind, arm = events[e]
            grip.grasp(arm) if kind == "grasp" else grip.release(arm)
            e += 1
        reel.step()
        if openings is not None:
            jaws.set(openings[max(int(np.searchsorted(t, now, side="right")) - 1, 0)])
        d.qpos[cm.qpos], d.qvel[cm.qvel] = Q[k], V[k]
        mujoco.mj_step(m, d)
        if not np.isfinite(d.qpos).all():
            raise ConfigError(f"the simulation diverged at t = {now:.3f} s")
        if k < settle:
            continue
        contacts.step()
        stops.step(float(now), dt)
        accident = watch.step(float(now))
        if progress is not None and (k - settle) % second == 0:
            progress((k - settle) / max(steps, 1))
        if accident is not None or (k - settle) % per_record == 0:
            worst = max(worst, float(np.abs(d.qpos[cm.qpos] - Q[min(k + 1, len(Q) - 1)]).max()))
            rec.take(float(now), sorted(grip.holders), contacts.take(), contacts.housing_now)
            accident = accident or watch.take(float(now), rec.rows[-1]["tension"], stops.rested(), rec.rows[-1]["housing"])
        if accident is not None:
            break  # the robot has stopped, or the cable has been pulled: what follows did not happen
    out = rec.record(contacts, stops, per_record * dt)
    out.accident = accident
    out.wall_s, out.tracking_rad = time.perf_counter() - t0, worst
    return out


class _Recorder:
    def __init__(self, cell: WorkCell, cm: CellModel, joint_names: list[str], twist_deg: float = 0.0):
        self.cell, self.cm = cell, cm
        # The tension is read where the stiff cable has straightened out of the strain relief's clamp, whose
        # bending loads the edges next to it (a row per free edge, in order from RELIEF_END's).
        self.tension_row = int(np.searchsorted(cm.arc, cell.config.cable_exempt + FINE_LENGTH_M)) - RELIEF_END
        self.rows: list[dict] = []
        self.tool = cm.model.body(TOOL).id
        arm_joints = {arm: joint_names[index.q_slice] for arm, index in cell.robot.arms.items()}
        self.segment_names, self.segment_bodies = link_segments(cm, arm_joints)
        self.twist = TwistMeter(math.radians(twist_deg))

    def _tension(self) -> float:
        d = self.cm.data
        rows = np.nonzero((d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (d.efc_id == self.cm.edges))[0]
        return float(abs(d.efc_force[rows[self.tension_row]])) if len(rows) > self.tension_row else 0.0

    def take(self, t: float, holding: list[str], touched: list[str], housing: list[str]) -> None:
        d, cm = self.cm.data, self.cm
        nodes = d.flexvert_xpos.copy()
        z_t = d.xmat[self.tool].reshape(3, 3)[:, 2]
        turned = RELIEF_END + self.tension_row  # the edge 10 cm on: past the stiff cable's turn
        first = nodes[turned + 1] - nodes[turned]
        bend = float(np.degrees(np.arccos(np.clip(z_t @ first / np.linalg.norm(first), -1.0, 1.0))))
        edge, along = eyelet_crossing(nodes, self.cell.anchor)
        reel = cm.arc[edge] + along * (cm.arc[edge + 1] - cm.arc[edge])
        top = edge + 1  # the first vertex past the eyelet
        lower = np.vstack([nodes[:top], self.cell.anchor])  # the cable below the eyelet, closed at the anchor
        if in_housing(self.cell.config, nodes[RELIEF_END + 1 : top]).any():  # past the strain relief, below the eyelet: inside the body
            housing = [*housing, "cable"]
        twist = self.twist.take(d.xmat[self.tool].reshape(3, 3))
        ends = d.xpos[self.segment_bodies]
        length = np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1)
        wraps = np.where(length > MIN_SEGMENT_M, linking_turns(lower, ends), 0.0)
        self.rows.append(
            {
                "t": t,
                "force": {a: d.sensor(f"{a}_force").data.copy() for a in ARMS},
                "torque": {a: d.sensor(f"{a}_torque").data.copy() for a in ARMS},
                "holding": holding,
                "contacts": touched,
                "bend": bend,
                "wraps": wraps,
                "reel": float(reel),
                "exit": exit_angle_deg(lower, cm.arc[:top], reel),
                "twist": twist,
                "housing": housing,
                "tension": self._tension(),
                "nodes": nodes,
            }
        )

    def record(self, contacts: _Contacts, stops: _Stops, period: float) -> Record:
        rows, n = self.rows, contacts.n
        housing = {(*contacts.links, "tool")[i]: float(x) for i, x in enumerate(contacts.housing_least) if np.isfinite(x)}
        return Record(
            t=np.array([r["t"] for r in rows]),
            links=contacts.links,
            segments=self.segment_names,
            force={a: np.array([r["force"][a] for r in rows]) for a in ARMS},
            torque={a: np.array([r["torque"][a] for r in rows]) for a in ARMS},
            holding=[r["holding"] for r in rows],
            contacts=[r["contacts"] for r in rows],
            bend_deg=np.array([r["bend"] for r in rows]),
            wraps=np.array([r["wraps"] for r in rows]),
            reel_m=np.array([r["reel"] for r in rows]),
            exit_deg=np.array([r["exit"] for r in rows]),
            twist_turns=np.array([r["twist"] for r in rows]),
            stop_s=dict(stops.time),
            stop_first_s=dict(stops.first),
            housing_contact_s=period * sum(bool(r["housing"]) for r in rows),
            housing=[r["housing"] for r in rows],
            housing_touched=sorted({b for r in rows for b in r["housing"]}),
            housing_min_distance_m=housing,
            tension_n=np.array([r["tension"] for r in rows]),
            nodes=np.array([r["nodes"] for r in rows]),
            contact_s=contacts.time[:n].copy(),
            min_distance_m=contacts.least.copy(),
            upper_min_distance_m=contacts.upper_least.copy(),
            upper_contact_s=contacts.upper_time.copy(),
            any_contact_s=contacts.any_time,
            any_upper_contact_s=contacts.any_upper_time,
            tool_contact_s=float(contacts.time[n]),
            table_contact_s=float(contacts.time[n + 1]),
        )
