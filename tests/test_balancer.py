"""The balancer as both models see it: the hanging cable's pay-out, the reel's stops, the eyelet's exit cone
and the housing.  Each case is one the planner and the MuJoCo replay must agree on, built so that release
0.8's straight-distance rule would have let it through."""

import dataclasses

import mujoco
import numpy as np
import pytest

import reference as ref
import tetherplan as tp
from tetherplan import kernels
from tetherplan.cell.balancer import balancer_refusal, cable_sag, cable_stiffness_length, hanging
from tetherplan.cell.config import DEFAULT_CONFIG_DIR, load_cell
from tetherplan.cell.query import CollisionQuery
from tetherplan.cell.workcell import WorkCell
from tetherplan.physics.check import verdict
from tetherplan.physics.eyelet import eyelet_crossing
from tetherplan.physics.metrics import balancer, summary
from tetherplan.physics.model import STOP_DROP_M, build, cable_arc
from tetherplan.physics.probe import Probe, link_kinds
from tetherplan.physics.replay import _Jaws, run, simulate


def bent_pose(cell, distance, theta_deg, towards=(0.0, 0.6, -0.8)):
    """The tool with its connection point ``distance`` straight from the anchor along ``towards`` (off the table),
    z_t turned ``theta_deg`` off the cable's line."""
    d = np.asarray(towards) / np.linalg.norm(towards)
    c, s = np.cos(np.radians(theta_deg)), np.sin(np.radians(theta_deg))
    z = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]) @ -d  # the line's direction turned about x
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = (1.0, 0.0, 0.0), np.cross(z, [1.0, 0.0, 0.0]), z, cell.anchor + distance * d
    return T


def held_still(cell, T, seconds=1.0):
    """The replay of the tool resting at T (its holder's weld), the arms at home, and its balancer metrics."""
    q = cell.robot.q_home
    rec = run(cell, T, cell.robot.joint_names, np.array([0.0, seconds]), np.array([q, q]), [], 0.008)
    accident = None if rec.accident is None else rec.accident.to_json()
    return rec, {"summary": {"accident": accident, "contact_s": 0.0, "wraps": []}, "balancer": balancer(cell, rec)}


def test_the_hanging_pay_out_is_the_oracles_and_the_replays(cell, rng):
    """kernels.hang against the NumPy reading on random poses, and against the replay's cable at rest, where the
    planner's estimate must be the longer (it keeps the margin at the longest stop) and within 0.6 cm (a margin's
    third, at the shortest stop)."""
    s = cell.config
    T = np.stack([bent_pose(cell, rng.uniform(0.4, 1.2), rng.uniform(0, 150), (rng.normal(), rng.normal(), -2.0)) for _ in range(64)])
    paid, exit_deg = kernels.hang(T, s.anchor, s.cable_exempt, cable_sag(s), cable_stiffness_length(s))
    expected, chi = ref.hanging_payout(T, s)
    np.testing.assert_allclose(paid, expected, atol=1e-12)
    np.testing.assert_allclose(exit_deg, chi, atol=1e-9)
    for distance, theta in ((0.4, 60.0), (1.0, 0.0), (1.0, 100.0), (1.2, 60.0)):
        T = bent_pose(cell, distance, theta)
        rec, _ = held_still(cell, T)
        planner = float(hanging(s, T)[0][0])
        # 0.2-0.4 cm measured: the stop margin (2 cm) covers it at the shortest stop too, where the estimate is the unsafe side
        assert 0.0 <= planner - rec.reel_m[-60:].mean() < 0.006, (distance, theta)
        assert planner >= distance  # never shorter than the straight line from the connection point


def test_a_cable_past_the_stop_is_refused_and_rests_on_the_replays_stop(cell):
    """1.27 m straight (inside 0.3-1.3 m) but bent 100 deg at the tool: the hanging cable needs ~1.32 m."""
    T = bent_pose(cell, 1.27, 100.0)
    refusal = balancer_refusal(cell.config, T)
    assert refusal.startswith("the hanging cable would pay out 1.32") and "(1.270 m straight)" in refusal
    query = CollisionQuery(world_T_tool=T, moving=frozenset(), tool_moves=True)
    assert not cell.prepare(query).check(cell.robot.q_home[None], T[None])[0]
    rec, metrics = held_still(cell, T)
    b = metrics["balancer"]
    assert b["stop_s"]["max"] > 0.0 and b["stop_s"]["min"] == 0.0 and b["max_tension_ratio"] > 1.5
    assert rec.accident.kind == "pulled onto the stop" and rec.accident.link == "reel" and rec.t[-1] < 0.1  # the replay ends there
    assert verdict(metrics)[0] == "an accident: pulled onto the stop"
    metrics["summary"]["accident"] = None  # the same replay, had it gone on: the stop is what the check names
    assert verdict(metrics) == ("the cable rests on a stop", "the cable rests on the reel's longest stop")
    ok = bent_pose(cell, 1.2, 60.0)  # the same cable well inside: no stop, no refusal
    assert balancer_refusal(cell.config, ok) == "" and held_still(cell, ok)[1]["balancer"]["stop_s"] == {"min": 0.0, "max": 0.0}


def test_the_replays_stops_sit_at_the_cells_extensions(cell):
    arc = cable_arc(cell.config)
    assert np.isclose(arc, cell.config.min_extension - STOP_DROP_M, atol=1e-12).any()
    assert arc[-1] == pytest.approx(cell.config.max_extension + STOP_DROP_M, abs=1e-12)
    assert np.diff(arc).min() > 0.0


def test_a_tool_raised_into_the_housing_is_refused_and_touches_it_in_the_replay(cell):
    """The connection point 5 cm above the eyelet, the tool's body reaching back into the housing."""
    T = np.eye(4)
    T[:3, :3] = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]  # z_t along +x: the body points at the housing
    T[:3, 3] = cell.anchor + [0.20, 0.0, 0.05]
    assert (
        balancer_refusal(cell.config, T)
        == "the connection point would be 5.0 cm above the balancer's eyelet (the cable leaves it downwards)"
    )
    query = CollisionQuery(world_T_tool=T, moving=frozenset(), tool_moves=True, cable=False)
    assert ("balancer_housing", "tool") in cell.prepare(query).touching(cell.robot.q_home, T)
    rec, metrics = held_still(cell, T, 0.3)
    b = metrics["balancer"]
    assert "tool" in b["housing_touched"] and b["housing_min_distance_m"]["tool"] < -0.05
    assert b["housing_contact_s"] > 0.0 and rec.accident is not None  # the first record: here the cable is short of the stop too


def test_the_exit_cone_refuses_a_cable_leaving_the_eyelet_sideways(cell):
    wide = bent_pose(cell, 0.8, 0.0, (0.0, 0.9, -0.3))  # 72 deg from straight down
    assert balancer_refusal(cell.config, wide).startswith("the cable would leave the balancer's eyelet 7")
    narrow = bent_pose(cell, 0.8, 0.0, (0.0, 0.5, -0.9))
    assert balancer_refusal(cell.config, narrow) == ""


def test_the_eyelet_is_found_along_the_cable_not_by_height():
    """A cable whose first vertices rise above the anchor beside the housing, then come down and pass the eyelet."""
    anchor = np.array([0.0, 0.0, 1.0])
    beside = np.stack([np.full(20, 0.2), np.zeros(20), np.linspace(0.9, 1.1, 20)], axis=1)
    over = np.stack([np.linspace(0.2, 0.0, 10), np.zeros(10), np.full(10, 0.95)], axis=1)
    up = np.stack([np.zeros(40), np.zeros(40), np.linspace(0.96, 1.5, 40)], axis=1)
    nodes = np.vstack([beside, over, up])
    edge, along = eyelet_crossing(nodes, anchor)
    assert edge >= 30 and nodes[edge, 2] <= 1.0 <= nodes[edge + 1, 2] and 0.0 <= along <= 1.0


def test_a_squeeze_ends_the_replay_in_an_accident(cell):
    """A cable-blind plan whose left gripper pins the cable: the replay stops at the squeeze instead of reading it as
    torque, and the physics check names it."""
    plan = tp.plan_task(tp.task_for_goals([2]), "unconstrained", seed=1, cell=cell)
    m = summary(cell, plan, rec := simulate(cell, plan))
    assert m["summary"]["accident"] == rec.accident.to_json() and rec.accident.kind == "squeeze", m["summary"]["accident"]
    assert rec.t[-1] == pytest.approx(rec.accident.t_s) and rec.accident.t_s < plan.duration_s - 1.0  # it ended there
    assert rec.accident.link.startswith("left_") and verdict(m)[0] == "an accident: squeeze"
    assert max(w["mean_torque_nm"] for w in m["wrists"].values()) < cell.config.protective_stop_torque_nm


@pytest.mark.parametrize("cell_file", [None, "baxter_stock_grippers.yaml"])
def test_the_replay_closes_the_fingers_at_the_plans_opening(cell, cell_file):
    """Box fingers (the dual UR3) and a URDF's prismatic fingers (Baxter's stock grippers): the jaws' gap in MuJoCo
    changes by exactly the change of opening, and the probe's copy follows."""
    if cell_file:
        cell = tp.WorkCell(load_cell(DEFAULT_CONFIG_DIR / "cells" / cell_file))
    cm = build(cell, tp.task_for_goals([1], cell.config.source if cell_file else None).start, cell.robot.joint_names)
    copy = Probe(cm, link_kinds(cm.model)[1], len(link_kinds(cm.model)[0])).model
    jaws = _Jaws(cell, cm, [cm.model, copy])
    stroke = cell.config.gripper_stroke

    def gap(model):
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        a, b = (f.body for f in cm.fingers["left"][:2])
        return float(np.linalg.norm(data.xpos[a] - data.xpos[b]))

    jaws.set(np.array([stroke, stroke]))
    open_gap = gap(cm.model)
    opening = cell.config.gripper_min_opening + 0.02
    jaws.set(np.array([opening, stroke]))
    assert open_gap - gap(cm.model) == pytest.approx(stroke - opening, abs=1e-9)
    assert gap(copy) == pytest.approx(gap(cm.model), abs=1e-12)  # the probe copies the model: it is moved too


def test_check_audits_the_balancer_with_its_own_reading(cell, rng):
    """The auditor's pay-out agrees with the kernel's; a plan held against a shorter reel fails it, naming the pay-out."""
    from tetherplan.audit.findings import hanging_payout

    s = cell.config
    T = np.stack([bent_pose(cell, rng.uniform(0.4, 1.2), rng.uniform(0, 150), (rng.normal(), rng.normal(), -2.0)) for _ in range(32)])
    paid, exit_deg = hanging_payout(cell, T)
    np.testing.assert_allclose(paid, hanging(s, T)[0], atol=1e-12)
    np.testing.assert_allclose(exit_deg, hanging(s, T)[1], atol=1e-9)
    plan = tp.plan_task(tp.task_for_goals([3]), "proposed", seed=0, cell=cell)
    assert tp.verify(cell, plan).passed
    most = max(float(hanging(s, seg.tool_pose)[0].max()) for seg in plan.segments)
    short = tp.WorkCell(dataclasses.replace(s, max_extension=most + s.stop_margin - 0.01))
    audit = tp.verify(short, plan)
    assert any("the hanging cable pays out" in f and "the balancer allows" in f for f in audit.findings), audit.findings


def test_the_physics_check_rejects_a_cable_twisted_half_a_turn(cell):
    """A tool at rest well inside the balancer's limits passes the check; the same replay read with the tool turned
    0.6 turns about its axis is rejected for the twist, and 0.4 turns is not."""
    rec, metrics = held_still(cell, bent_pose(cell, 1.2, 60.0))
    metrics["summary"]["max_twist_turns"] = float(np.abs(rec.twist_turns).max())
    assert metrics["summary"]["max_twist_turns"] < 0.01 and verdict(metrics) == ("", "")
    metrics["summary"]["max_twist_turns"] = 0.6
    assert verdict(metrics) == ("the cable is twisted", "the tool turns 0.60 turns about its axis (under 0.5)")
    metrics["summary"]["max_twist_turns"] = 0.4
    assert verdict(metrics) == ("", "")


def _piece_axes(cell, T):
    """The planner's cable pieces at tool pose T: each capsule's axis as (start, end)."""
    from tetherplan.cell.collision import CABLE_PREFIX

    checker = cell.prepare(CollisionQuery(world_T_tool=T))
    columns, _ = checker._batch(cell.robot.q_home[None], T[None])
    capsules = [o.geometry for o in cell.collision.geom.geometryObjects if o.name.startswith(CABLE_PREFIX)]
    first = len(cell.robot.q_home) + 7
    axes = []
    for p, capsule in enumerate(capsules):
        xyz, quat = columns[first + 7 * p : first + 7 * p + 3, 0], columns[first + 7 * p + 3 : first + 7 * p + 7, 0]
        axis = mujoco_z(quat)
        axes.append((xyz - capsule.halfLength * axis, xyz + capsule.halfLength * axis))
    return axes


def mujoco_z(quat_xyzw):
    x, y, z, w = quat_xyzw
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


def _off_axes(points, axes):
    """Each point's distance to the nearest of the segments ``axes``."""
    out = np.full(len(points), np.inf)
    for a, b in axes:
        t = np.clip((points - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
        out = np.minimum(out, np.linalg.norm(points - (a + t[:, None] * (b - a)), axis=1))
    return out


def test_the_planners_cable_obstacle_runs_on_the_stiff_cables_line(cell):
    """A tool resting with its cable bent 110° at the strain relief: once the stiff cable has turned (10 cm on),
    the simulated cable runs within 1 cm of the planner's pieces, on a line ~3.7 cm (2·sqrt(EI/F)·sin(ψ/2)) off
    the chord from the strain relief's end, where the obstacle of release 0.10 ran; on that chord it is 2.5 cm off
    and more.  A cable without stiffness has no offset to find."""
    T = bent_pose(cell, 0.8, 110.0)
    rec, _ = held_still(cell, T, 1.5)
    s = cell.config
    x = rec.nodes[-1]
    arc = cable_arc(s)
    below = x[(arc > s.cable_exempt + 0.1) & (np.arange(len(x)) <= eyelet_crossing(x, cell.anchor)[0])]
    assert _off_axes(below[:10], _piece_axes(cell, T)).max() < 0.01
    chord = WorkCell(dataclasses.replace(s, cable_bending_stiffness=1e-12))  # the same pieces along the chord
    assert _off_axes(below[:10], _piece_axes(chord, T)).min() > 0.02
