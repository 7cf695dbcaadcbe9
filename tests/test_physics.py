"""The MuJoCo replay: wraps, the balancer, cases the straight cable model gets wrong, a plan replayed against the
static model, bad input."""

import dataclasses
import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tetherplan as tp
from conftest import HELD_TCP_T_TOOL
from reference import assert_bench_rows
from tetherplan.cell.workcell import WorkCell
from tetherplan.defaults import CABLE_PROBE_M as PROBE_M
from tetherplan.physics.metrics import summary
from tetherplan.physics.model import (
    EYELET_RADIUS_M,
    EYELET_TUBE_M,
    FINE_LENGTH_M,
    FINE_SPACING_M,
    RELIEF_END,
    TIMESTEP_S,
    build,
    cable_arc,
    cable_fragment,
)
from tetherplan.physics.probe import Probe, link_kinds
from tetherplan.physics.replay import run, simulate
from tetherplan.physics.wrapping import linking_turns


def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


@settings(max_examples=40, deadline=None)
@given(
    turns=st.integers(-3, 3),
    spin=st.floats(0.0, 2 * np.pi),
    tilt=st.floats(0.0, np.pi),
    radius=st.floats(0.03, 0.1),
)
def test_a_cable_coiled_n_times_about_a_link_links_it_n_times(turns, spin, tilt, radius):
    """A helix of N turns about a link's segment, the two turned and tilted anywhere: Lk = N ± 0.05."""
    s = np.linspace(0.0, 1.0, 60 * max(abs(turns), 1) + 2)
    local = np.stack([radius * np.cos(2 * np.pi * turns * s + spin), radius * np.sin(2 * np.pi * turns * s + spin), 0.2 * s - 0.1], axis=1)
    R = rotation([1.0, 0.3, 0.0], tilt)
    centre = np.array([0.4, -0.1, 1.2])
    link = np.array([[0.0, 0.0, -2.0], [0.0, 0.0, 2.0]]) @ R.T + centre
    assert linking_turns(local @ R.T + centre, link[None])[0] == pytest.approx(turns, abs=0.05)


def test_a_straight_cable_past_a_link_links_it_less_than_half_a_turn():
    link = np.array([[[0.0, 0.0, -0.05], [0.0, 0.0, 0.05]]])
    across = np.linspace([-1.0, 0.01, 0.0], [1.0, 0.01, 0.0], 50)  # grazing the link, within its extent
    assert 0.3 < abs(linking_turns(across, link)[0]) < 0.5
    beyond = np.linspace([-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], 50)  # crossing the link's axis 1 m past its end
    assert abs(linking_turns(beyond, link)[0]) < 0.01


def test_the_cable_runs_through_the_eyelet_at_the_balancers_tension(cell):
    """The tool in its holder, the cable hanging from it for 1 s: it leaves through the eyelet at the anchor,
    the length paid out is the straight distance, and its pull near the tool is F less the weight of the cable below."""
    start, home = tp.task_for_goals([1]).start, cell.robot.q_home
    rec = run(cell, start, cell.robot.joint_names, np.array([0.0, 1.0]), np.stack([home, home]), [], 0.008)
    x = rec.nodes[-1]
    top = np.nonzero(x[:, 2] > cell.anchor[2])[0][0]
    assert np.linalg.norm(x[top, :2] - cell.anchor[:2]) < EYELET_RADIUS_M - EYELET_TUBE_M  # through the ring's hole
    straight = np.linalg.norm(cell.anchor - start[:3, 3])
    assert rec.reel_m[-1] == pytest.approx(straight, abs=0.005)
    below = cell.config.cable_mass_per_m * (straight - cell.config.cable_exempt - FINE_LENGTH_M) * 9.81  # read 10 cm on
    assert rec.tension_n[-1] == pytest.approx(cell.config.tension - below, abs=0.2)
    assert rec.any_contact_s == rec.tool_contact_s == 0.0


def rotated(p, tilt_deg, spin_deg):
    T = np.eye(4)
    T[:3, :3] = rotation([1.0, 0.0, 0.0], np.radians(tilt_deg)) @ rotation([0.0, 0.0, 1.0], np.radians(spin_deg))
    T[:3, 3] = p
    return T


def test_a_tool_bent_to_150_degrees_has_its_cable_on_the_tool(cell):
    """The straight model lets the cable pass the tool; the simulated cable, leaving the strain relief at
    θ = 150°, comes back round and lies on the tool's body."""
    T = rotated([0.45, 0.0, 1.35], 150.0, 270.0)
    up = (cell.anchor - T[:3, 3]) / np.linalg.norm(cell.anchor - T[:3, 3])
    assert np.degrees(np.arccos(T[:3, 2] @ up)) == pytest.approx(150.0)
    home = cell.robot.q_home
    rec = run(cell, T, cell.robot.joint_names, np.array([0.0, 0.5]), np.stack([home, home]), [], 0.008)
    assert rec.tool_contact_s > 0.2 and rec.any_contact_s == 0.0
    upright = run(
        cell, rotated([0.45, 0.0, 1.35], 10.0, 270.0), cell.robot.joint_names, np.array([0.0, 0.5]), np.stack([home, home]), [], 0.008
    )
    assert upright.tool_contact_s == 0.0  # the same tool upright: the cable leaves it


def test_two_turns_of_the_wrist_coil_the_cable_about_it(cell):
    """Wrist 3 turned 720° while it holds the tool, the cable against the palm: ≥ 1.5 turns about that link, in a
    replay whose arm never stops; with the cell's protective stop the coil ends in an accident first."""
    names, q0 = cell.robot.joint_names, cell.robot.q_home.copy()
    stopped, cell = (
        cell,
        tp.WorkCell(
            dataclasses.replace(cell.config, protective_stop_force_n=np.inf, protective_stop_torque_nm=np.inf, max_tension_ratio=np.inf)
        ),
    )
    j = names.index("left_wrist_3_joint")
    q0[j] = 3.0 - 2 * np.pi
    T = cell.robot.tcp_poses_batch("left", cell.robot.arm_q(q0, "left")[None])[0] @ HELD_TCP_T_TOOL
    t = np.linspace(0.0, 8.0, 9)
    q = np.repeat(q0[None], len(t), axis=0)
    q[:, j] += np.clip((t - 1.0) / 6.0, 0.0, 1.0) * 4 * np.pi
    rec = run(cell, T, names, t, q, [(0.0, "grasp", "left")], 0.008)
    wrist = np.abs(rec.wraps[:, rec.segments.index("left_wrist_3_link")])
    assert wrist[-1] >= 1.5 and wrist[: len(wrist) // 8].max() < 0.5  # coiled by the turning, not from the start
    assert rec.contact_s[rec.links.index("left_wrist_3_link")] > 0 and rec.accident is None
    assert abs(rec.twist_turns[-1]) >= 1.5  # z_t lies along wrist 3's axis: two turns of the tool about it go into the cable
    real = run(stopped, T, names, t, q, [(0.0, "grasp", "left")], 0.008)
    assert real.accident is not None and real.accident.t_s < t[-1], real.accident


def _lay_cable(cm, points):
    """Put the cable's free vertices on ``points`` (in order), the strain relief where the tool holds it."""
    import mujoco

    m, d = cm.model, cm.data
    mujoco.mj_forward(m, d)
    vertex = {int(b): v for v, b in enumerate(m.flex_vertbodyid)}
    for body, p in zip(cm.free_bodies, points):
        adr = m.jnt_qposadr[m.body_jntadr[body]]
        d.qpos[adr : adr + 3] += p - d.flexvert_xpos[vertex[int(body)]]
    mujoco.mj_forward(m, d)
    return d.flexvert_xpos.copy()


def _capsules_to_box(x, radius, box_size, world_T_box, edges=None):
    """Coal's distance from the cable's edges (capsules; the strain relief's, edge 0, left out; ``edges``: only
    those set) to a box."""
    import coal

    box, at = coal.Box(*box_size), coal.Transform3s(world_T_box[:3, :3], world_T_box[:3, 3])
    best = np.inf
    for e in range(1, len(x) - 1):
        if edges is not None and not edges[e]:
            continue
        p, q = x[e], x[e + 1]
        z = (q - p) / np.linalg.norm(q - p)
        side = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
        side /= np.linalg.norm(side)
        pose = coal.Transform3s(np.stack([side, np.cross(z, side), z], axis=1), (p + q) / 2)
        result = coal.DistanceResult()
        coal.distance(coal.Capsule(radius, float(np.linalg.norm(q - p))), pose, box, at, coal.DistanceRequest(), result)
        best = min(best, result.min_distance)
    return best


@pytest.mark.parametrize("gap", [0.0, 0.02, 0.05, 0.09, 0.15])
def test_the_probe_reads_the_cables_distance_to_each_link(cell, gap):
    """The cable laid along a finger box ``gap`` from its face: the probe reads what Coal computes from the
    same vertices (to 0.1 mm), and nothing for a link beyond its reach."""
    cm = build(cell, tp.task_for_goals([1]).start, cell.robot.joint_names)
    links, kind = link_kinds(cm.model)
    probe = Probe(cm, kind, len(links))
    m, d = cm.model, cm.data
    (g,) = [g for g in range(m.ngeom) if m.geom_bodyid[g] == m.body("left_finger_a").id]
    R, c, half = d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g].copy(), m.geom_size[g]
    face = c + R[:, 1] * (half[1] + cell.config.cable_radius + gap)
    x = _lay_cable(cm, face + np.outer(np.linspace(-0.3, 0.3, len(cm.free_bodies)), R[:, 2]))
    world_T_box = np.eye(4)
    world_T_box[:3, :3], world_T_box[:3, 3] = R, c
    expected = _capsules_to_box(x, cell.config.cable_radius, 2 * half, world_T_box)
    every_edge = np.ones(len(x) - 1, bool)
    measured, upper = (a[links.index("left_finger_a")] for a in probe.distances(d, every_edge))
    assert expected <= gap + 1e-9  # the laid part is this close (the edge from the tool may pass nearer)
    if expected < PROBE_M:
        assert measured == upper == pytest.approx(expected, abs=1e-4)
    else:
        assert measured == upper == np.inf
    assert probe.distances(d, ~every_edge)[1][links.index("left_finger_a")] == np.inf  # no edge asked for
    beyond = cm.arc[:-1] + np.diff(cm.arc) / 2 >= 0.3  # the edges the replay's beyond-0.3 m figure takes
    far = _capsules_to_box(x, cell.config.cable_radius, 2 * half, world_T_box, beyond)
    measured_far = probe.distances(d, beyond)[1][links.index("left_finger_a")]
    assert measured_far == (pytest.approx(far, abs=1e-4) if far < PROBE_M else np.inf)


@pytest.fixture(scope="module")
def replay(cell):
    plan = tp.plan_task(tp.task_for_goals([1]), "proposed", seed=0, cell=cell)
    record = simulate(cell, plan)
    return plan, record, summary(cell, plan, record)


def test_a_replay_follows_the_plan_and_matches_the_static_model(replay):
    plan, record, m = replay
    assert record.tracking_rad < 1e-4  # the arms are where the trajectory says
    assert len(record.t) == pytest.approx(plan.duration_s / plan.limits["controller_period_s"], abs=2)
    assert m["real_time_factor"] > 0 and m["wall_s"] > 0  # speed is measured by the replays of `bench --physics`, not here
    for arm in ("left", "right"):
        w = m["wrists"][arm]
        assert w["mean_static_torque_nm"] > 0
        assert w["mean_torque_nm"] == pytest.approx(w["mean_static_torque_nm"], rel=0.10)
    s = m["summary"]
    assert plan.task["name"] and 0.3 <= m["reel"]["min_m"] <= m["reel"]["max_m"] <= 1.3
    assert 5.0 < s["tension_at_tool_n"]["min"] <= s["tension_at_tool_n"]["mean"] <= s["tension_at_tool_n"]["max"] < 15.0
    assert s["contact_s"] == 0.0 and not s["wraps"]  # a proposed plan keeps the cable off the arms
    assert set(s) >= {"contact_s", "contact_by_link", "tool_contact_s", "max_wrap_turns", "tension_at_tool_n"}
    near = list(s["min_distance_by_link_m"].values())  # no contact, so every link the probe saw is some way off
    assert s["probe_m"] == 0.1 and near == sorted(near) and all(0.0 < x < 0.1 for x in near)
    upper = s["upper_min_distance_by_link_m"]  # the cable beyond 0.3 m passes no link nearer than all of it does
    assert all(upper[link] >= s["min_distance_by_link_m"][link] for link in upper)
    gap = s["cable_gap_m"]  # on this plan the real cable stays within the clearance of the planner's line
    strays = [gap[kind][part] for kind in ("rest", "moving") for part in ("near_tool_m", "beyond_m")]
    assert gap["clearance_m"] == 0.02 and 0.0 < max(strays) < gap["clearance_m"]


def _static_moments(cell, plan, arm, clamp=True):
    """The static model's τ at the flange, in the flange frame, at the samples where ``arm`` alone holds the tool."""
    from tetherplan.audit.wrist_torque import _handover
    from tetherplan.cable import wrist_load as W

    times, moments = [], []
    for seg in plan.segments:
        if seg.holding != arm or _handover(seg):
            continue
        world_T_tcp = cell.robot.tcp_poses_batch(arm, cell.robot.arm_q(seg.trajectory.q, arm))
        world_T_tool = world_T_tcp @ seg.tcp_T_tool
        tau = W.wrist_load(cell, arm, world_T_tool, seg.tcp_T_tool).moment_nm
        if not clamp:
            z_t = world_T_tool[:, :3, 2]
            pull = W.cable_pull(cell, world_T_tool[:, :3, 3] + cell.config.cable_exempt * z_t)
            tau = tau - W.clamp_moment(cell, z_t, pull)
        world_R_flange = (world_T_tcp @ np.linalg.inv(cell.robot.tool0_T_tcp[arm]))[:, :3, :3]
        times.append(seg.trajectory.t)
        moments.append(np.einsum("nji,nj->ni", world_R_flange, tau))
    return np.concatenate(times), np.concatenate(moments)


def test_the_stiff_cables_clamp_moment_is_what_the_wrist_sensor_reads(cell, replay):
    """Sample by sample, the flange sensor's torque vector (the sensor reads what the tool puts on the arm, with
    MuJoCo's sign) is the static model's with the cable's moment at the strain relief, not without it."""
    plan, record, _ = replay
    for arm in ("left", "right"):
        alone = np.array([h == [arm] for h in record.holding])
        with_clamp, without = (_static_moments(cell, plan, arm, clamp) for clamp in (True, False))
        k = np.clip(np.searchsorted(with_clamp[0], record.t[alone] - 1e-6), 0, len(with_clamp[0]) - 1)
        same = np.abs(with_clamp[0][k] - record.t[alone]) < 1e-6  # records and samples share the controller clock
        assert same.mean() > 0.95  # (but where a segment's motion ends and a gripper's action begins)
        k, measured = k[same], record.torque[arm][alone][same]
        gap = np.linalg.norm(measured + with_clamp[1][k], axis=1).mean()
        gap_without = np.linalg.norm(measured + without[1][k], axis=1).mean()
        assert gap < 0.1 and gap < 0.75 * gap_without, (arm, gap, gap_without)


def _cantilever_tip_drop(cell, arc, steps=6000):
    """The replay's own cable for ``arc`` (strain relief pinned in a tool held still, z_t horizontal), no tension,
    settled under gravity with heavy damping: how far its free end sinks."""
    world_T_tool = np.eye(4)
    world_T_tool[:3, :3] = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]  # z_t along the world's x
    world_T_tool[:3, 3] = [0.0, 0.0, 1.0]
    spec = cable_fragment(cell, arc, world_T_tool)
    spec.option.timestep, spec.option.integrator = TIMESTEP_S, mujoco.mjtIntegrator.mjINT_DISCRETE  # as the replay's
    m = spec.compile()
    d = mujoco.MjData(m)
    free = m.flex_vertbodyid[RELIEF_END + 1 :]
    dofs = m.body_dofadr[free][:, None] + np.arange(3)
    for _ in range(steps):
        d.qfrc_applied[dofs] = -5.0 * m.body_mass[free][:, None] * d.qvel[dofs]
        mujoco.mj_step(m, d)
    assert np.abs(d.qvel[dofs]).max() < 1e-6  # settled
    return 1.0 - d.flexvert_xpos[-1][2]


def test_the_cable_clamped_at_its_strain_relief_bends_as_a_cantilever(cell):
    """The replay's cable over its first FINE_LENGTH_M beyond the strain relief (its own nodes, at most
    FINE_SPACING_M apart), held out level from a tool: the tip sinks w·L⁴/(8·EI) within 5 % (beam theory,
    uniform load w = its weight per metre).  A vertex bends over half its two edges: with the strain relief one
    pinned 3 cm edge, as before, the clamp acted 1.5 cm inside it and the tip sank ~60 % more (~95 % with the
    old 1.6 cm nodes and end masses)."""
    s = cell.config
    arc = cable_arc(s)
    end = s.cable_exempt + FINE_LENGTH_M
    cantilever = arc[: int(np.searchsorted(arc, end - 1e-9)) + 1]
    assert cantilever[-1] == pytest.approx(end, abs=1e-9)
    assert np.diff(cantilever[RELIEF_END:]).max() <= FINE_SPACING_M + 1e-12
    beam = s.cable_mass_per_m * 9.81 * FINE_LENGTH_M**4 / (8.0 * s.cable_bending_stiffness)
    assert _cantilever_tip_drop(cell, cantilever) == pytest.approx(beam, rel=0.05)  # 1.02 measured
    # The strain relief's last pinned edge as long as the relief itself, as it was: the clamp acts inside it.
    unresolved = cantilever.copy()
    unresolved[1] = 0.001
    assert _cantilever_tip_drop(cell, unresolved) > 1.4 * beam  # 1.58 measured


def test_the_cables_nodes_have_no_empty_edge_even_with_the_shortest_stop_near_the_strain_relief(cell):
    """The fine part gives way when the shortest stop leaves no room for it: every edge has a length."""
    from tetherplan.physics.model import STOP_DROP_M, stable_spacing

    s = cell.config
    for room in (0.0, 0.001, 0.004, 0.05):
        tight = dataclasses.replace(s, min_extension=s.cable_exempt + STOP_DROP_M + stable_spacing(s) + room)
        assert np.diff(cable_arc(tight)).min() > 1e-4, room


def test_the_gap_to_the_planners_line_is_zero_on_it_and_the_offset_beside_it():
    """A cable lying on the taut string's curve (the chord, sagging across it and downwards) is 0 off it;
    moved 1 cm sideways beyond the tool's first 0.1 m, 1 cm off, and near the tool still 0."""
    from tetherplan.physics.metrics import _gap

    start, anchor, droop = np.array([0.3, -0.2, 1.0]), np.array([0.45, 0.0, 1.93]), 0.044
    chord = anchor - start
    length = np.linalg.norm(chord)
    u = chord / length
    down = np.array([0.0, 0.0, -1.0]) + u[2] * u
    down /= np.linalg.norm(down)
    s = np.linspace(0.0, length, 80)
    on = start + s[:, None] * u + (droop * np.hypot(u[0], u[1]) * s * (length - s))[:, None] * down
    near, beyond = _gap(on, anchor, droop)
    assert near < 1e-9 and beyond < 2e-4  # (the closest point is taken along the chord, not the curve)
    side = np.cross(u, down)
    moved = on + np.where(s[:, None] > 0.1, 0.01 * side, 0.0)
    near, beyond = _gap(moved, anchor, droop)
    assert near < 1e-9 and beyond == pytest.approx(0.01, abs=3e-4)


def test_cli_simulate_writes_metrics_and_refuses_bad_plans(replay, tmp_path):
    plan, _, _ = replay
    path = tp.write_plan(plan, tmp_path / "p.json")
    run = lambda *a: subprocess.run([sys.executable, "-m", "tetherplan.cli", "simulate", *a], capture_output=True, text=True)
    result = run(str(path), "--out", str(tmp_path / "m.json"), "--plots", str(tmp_path / "plots"))
    assert result.returncode == 0, result.stderr
    metrics = json.loads((tmp_path / "m.json").read_text())
    assert set(metrics["wrists"]) == {"left", "right"} and (tmp_path / "plots" / "physics.png").is_file()
    assert "wraps" in result.stdout and "tension at the tool" in result.stdout and "the cable to the robot" in result.stdout
    result = run(str(tmp_path / "none.json"))
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1 and "file not found" in result.stderr
    data = json.loads(path.read_text())
    data["cell"]["digest"] = "0" * 16
    other = tmp_path / "other.json"
    other.write_text(json.dumps(data))
    result = run(str(other), "--out", str(tmp_path / "x.json"))
    assert result.returncode == 2 and "digest" in result.stderr and not (tmp_path / "x.json").exists()


def test_the_physics_check_rejects_a_plan_whose_cable_touches_the_robot_and_plans_another(cell):
    """The cable-blind planner's benchmark-3 plan drags the cable over an arm: the check rejects it, takes
    the element it happened in out of the regrasp graph and replays the next chain, which differs."""
    from tetherplan.physics.check import plan_checked

    plan = plan_checked(cell, tp.task_for_goals([3]), "unconstrained", seed=0, max_candidates=2)
    first, second = plan.physics["candidates"]
    # Dragged until an accident ends it (a squeeze on the right palm at 26.7 s), with the cable on the robot before it.
    assert not first["accepted"] and first["rejected_for"].startswith("an accident: ") and first["contact_s"] > 1.0
    assert (first["key_poses"], first["contact_by_link"]) != (second["key_poses"], second["contact_by_link"])
    assert plan.physics["accepted"] == second["accepted"]
    assert sum(n for k, n in plan.failures.items() if k.startswith("physics:")) == 1 + (not second["accepted"])


def test_cli_plan_with_the_physics_check_records_the_replay(tmp_path):
    out = tmp_path / "p.json"
    result = subprocess.run(
        [sys.executable, "-m", "tetherplan.cli", "plan", "--goal", "1", "--physics-check", "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    assert "physics 1" in result.stdout and "accepted" in result.stdout
    physics = tp.read_plan(out).physics
    assert physics["accepted"] and len(physics["candidates"]) == 1 and physics["candidates"][0]["contact_s"] == 0.0


def _closest_clear(planner_cell, T, mid, u, down):
    """The right arm's configuration with its gripper pointing up at the cable's chord from below, as close to
    it as ``planner_cell``'s collision check lets it (the gripper d below the chord's middle)."""
    from tetherplan.cell.query import CollisionQuery

    query = CollisionQuery(world_T_tool=T, openings={"left": 0.085, "right": 0.085})
    q_left, clear = planner_cell.robot.arm_q(planner_cell.robot.q_home, "left"), None
    for d in np.arange(0.06, 0.0, -0.002):
        tcp = np.eye(4)
        tcp[:3, :3] = np.stack([np.cross(-down, u), np.cross(-down, np.cross(-down, u)), -down], axis=1)
        tcp[:3, 3] = mid + d * down
        Q = planner_cell.robot.full_q(q_left=q_left, q_right=np.atleast_2d(planner_cell.ik("right", tcp))[0])
        if not planner_cell.prepare(query).check(Q[None])[0]:
            assert planner_cell.prepare(dataclasses.replace(query, cable=False)).check(Q[None])[0]  # what stops it is the cable
            return clear
        clear = Q
    raise AssertionError("the gripper never met the cable")


def test_the_planners_cable_obstacle_follows_the_sag_the_simulation_shows(cell):
    """The right gripper raised under the middle of a 0.96 m span as close as the planner lets it. With a
    straight cable obstacle (release 0.8's model) the simulated cable sags onto the fingers; with the
    obstacle along the sag (the planner's now) it stays clear; a near-weightless cable does not sag."""
    mid = np.array([0.35, -0.35, 1.62])
    T = np.eye(4)
    T[:3, 3] = 2 * mid - cell.anchor
    u = (cell.anchor - T[:3, 3]) / np.linalg.norm(cell.anchor - T[:3, 3])
    x = np.cross([0.0, 0.0, 1.0], u) / np.linalg.norm(np.cross([0.0, 0.0, 1.0], u))
    T[:3, :3] = np.stack([x, np.cross(u, x), u], axis=1)  # the cable leaves along the chord: no bend at the tool
    down = np.array([0.0, 0.0, -1.0]) + u[2] * u
    down /= np.linalg.norm(down)
    # The planner's obstacle of release 0.8 (straight: its sag vanishes; 1 cm of clearance) and the same
    # clearance with the sag: the 2 cm of today's clearance would keep the fingers off either way.
    straight_model = WorkCell(dataclasses.replace(cell.config, cable_mass_per_m=1e-9, cable_clearance=0.01))
    sagging_model = WorkCell(dataclasses.replace(cell.config, cable_clearance=0.01))
    hold = lambda c, Q: run(c, T, cell.robot.joint_names, np.array([0.0, 1.5]), np.stack([Q, Q]), [], 0.008)
    fingers = [f"right_finger_{s}" for s in "ab"]
    near = _closest_clear(straight_model, T, mid, u, down)
    sagging = hold(cell, near)
    index = [sagging.links.index(f) for f in fingers]
    assert sagging.contact_s[index].max() > 1.0 and sagging.min_distance_m[index].min() <= 0.0
    assert hold(WorkCell(dataclasses.replace(cell.config, cable_mass_per_m=0.01)), near).any_contact_s == 0.0
    clear = hold(cell, _closest_clear(sagging_model, T, mid, u, down))
    assert clear.any_contact_s == 0.0 and 0.0 < clear.min_distance_m[index].min() < 0.03  # close by, as the planner allowed


def test_a_proposed_physics_bench_run_reports_its_candidates_and_the_accepted_replay():
    from tetherplan.bench import runner, sweep

    (run,) = sweep.expand(sweep.builtin_tasks(["1"]), ["RRTConnect"], [runner.PHYSICS_CHECKED], [0], [()], None, False)
    row = runner.run_one(run)
    assert_bench_rows([row])
    assert row["status"] == "success" and row["phys_candidates"] == 1 and row["phys_check_s"] > 0
    assert row["phys_contact_s"] == 0.0 and not row["phys_wrapped"] and row["phys_torque_left_nm"] > 0
