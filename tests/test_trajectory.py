"""Timed trajectories: limits, corner rounding, TOPP-RA, the Ruckig pass, re-verification and repair,
the plan file's trajectories and what `check` holds them to."""

import csv
import dataclasses
import io
import json
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml
from hypothesis import example, given, settings
from hypothesis import strategies as st

import reference
import tetherplan as tp
from cells import cell_data
from conftest import TRANSFER_ARM, TRANSFER_OPENING, TRANSFER_START, TRANSFER_TCP_T_TOOL
from tetherplan.audit.findings import cable_states, timing_findings
from tetherplan.audit.verify import verify
from tetherplan.cable.angles import AccumulationRegion
from tetherplan.cable.constraints import CableConstraints
from tetherplan.cell.config import load_cell
from tetherplan.io.export import export, timeline
from tetherplan.io.plan_file import plan_to_json
from tetherplan.model.plan import FORMAT_VERSION, Segment
from tetherplan.motion.search import plan_transfer
from tetherplan.trajectory.geometry import on_polyline, pieces
from tetherplan.trajectory.parameterize import DEVIATIONS, Clock, SegmentTimer, time_piece, time_polyline
from tetherplan.trajectory.reverify import check_samples

LIMITS = load_cell().motion


def finite_difference(q, period, order):
    return np.diff(q, order, axis=0) / period**order


# -- the scene's limits --------------------------------------------------------------------
def test_default_limits_are_the_ur3_datasheet_at_half_speed():
    assert np.allclose(LIMITS.velocity, np.deg2rad([180, 180, 180, 360, 360, 360]) * 0.5)
    assert np.allclose(LIMITS.acceleration, 1.4 * 0.5, atol=1e-5)
    assert LIMITS.jerk is None and LIMITS.period == 0.008 and LIMITS.close_s == LIMITS.open_s == 0.5


def test_a_scene_without_a_motion_section_gets_the_defaults(tmp_path):
    data = cell_data()
    data.pop("motion")
    data["gripper"] = {"stroke_m": 0.085}
    data["tool"]["mesh"] = data["tool"]["mesh"]
    (tmp_path / "scene.yaml").write_text(yaml.safe_dump(data))
    limits = load_cell(tmp_path / "scene.yaml").motion
    assert np.allclose(limits.velocity, LIMITS.velocity) and np.allclose(limits.acceleration, 0.7)
    assert limits.to_json() == type(limits).from_json(limits.to_json()).to_json()


# -- corner rounding -------------------------------------------------------------------------
polylines = st.lists(st.lists(st.floats(-2.0, 2.0), min_size=6, max_size=6), min_size=2, max_size=6).map(np.array)


@settings(max_examples=60, deadline=None)
@given(points=polylines, deviation=st.sampled_from([0.0, 0.01, 0.1, 0.3]))
def test_rounded_paths_stay_within_their_deviation_and_keep_the_ends(points, deviation):
    parts = pieces(points, deviation)
    if not parts:
        return
    assert np.allclose(parts[0](0.0), points[0]) and np.allclose(parts[-1](parts[-1].length), points[-1])
    for a, b in zip(parts, parts[1:]):  # a stop: one piece ends where the next starts
        assert np.allclose(a(a.length), b(0.0))
    for path in parts:
        s = np.linspace(0.0, path.length, 400)
        q, dq = path(s), path(s, 1)
        assert np.allclose(np.linalg.norm(dq, axis=1), 1.0)  # parameterized by arc length
        gaps = [np.min(np.linalg.norm(_closest(points, x) - x, axis=1)) for x in q]
        assert max(gaps) <= deviation + 1e-9
        # C1 across every line/arc junction: no direction jump inside a piece
        for b in path.breakpoints[1:-1]:
            assert np.allclose(path(max(b - 1e-10, 0.0), 1), path(min(b + 1e-10, path.length), 1), atol=1e-4)


def _closest(points, x):
    a, b = points[:-1], points[1:]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", x - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
    return a + t[:, None] * ab


def test_a_reversal_is_a_stop_and_a_straight_line_has_no_corner():
    line = np.array([[0.0] * 6, [1.0] + [0.0] * 5, [2.0] + [0.0] * 5])
    assert len(pieces(line, 0.1)) == 1 and pieces(line, 0.1)[0].straight
    back = np.array([[0.0] * 6, [1.0] + [0.0] * 5, [0.5] + [0.0] * 5])
    assert len(pieces(back, 0.1)) == 2
    assert on_polyline(np.array([0.5] + [0.0] * 5), line) and not on_polyline(np.array([0.5, 0.1, 0, 0, 0, 0]), line)


def test_each_corner_has_its_own_rounding_and_a_zero_is_a_stop():
    zigzag = np.array([[0.0] * 6, [1.0, 0, 0, 0, 0, 0], [1.0, 1.0, 0, 0, 0, 0], [2.0, 1.0, 0, 0, 0, 0], [2.0, 2.0, 0, 0, 0, 0]])
    assert len(pieces(zigzag, 0.1)) == 1 and len(pieces(zigzag, np.array([0.1, 0.0, 0.1]))) == 2
    wide, mixed = pieces(zigzag, 0.3)[0], pieces(zigzag, np.array([0.3, 0.01, 0.3]))[0]
    # The closely rounded middle corner passes nearer its corner, the others as widely as before.
    middle = [1.0, 1.0, 0, 0, 0, 0]
    s = np.linspace(0, wide.length, 4001)
    assert np.linalg.norm(mixed(np.linspace(0, mixed.length, 4001)) - middle, axis=1).min() < np.linalg.norm(wide(s) - middle, axis=1).min()
    assert mixed.length > wide.length  # a closer corner is a longer way round it
    with pytest.raises(ValueError):
        pieces(zigzag, np.array([0.1, 0.1]))  # one per interior corner, or one for all


# -- time parameterization -------------------------------------------------------------------
CORNERS = np.array([[0.0] * 6, [1.2, 0.3, -0.4, 0.0, 0.5, 0.0], [1.5, -0.8, 0.2, 0.9, 0.0, -1.0], [0.4, -0.5, 1.0, 0.2, -0.3, 0.5]])


@pytest.mark.parametrize("deviation", [0.0, 0.03, 0.3])
def test_a_timed_polyline_keeps_the_limits_and_rests_at_its_ends(deviation):
    t, q, qd, qdd = time_polyline(CORNERS, LIMITS, deviation)
    p = LIMITS.period
    assert np.allclose(np.diff(t), p)  # one sample per controller period
    assert np.allclose(q[0], CORNERS[0]) and np.allclose(q[-1], CORNERS[-1], atol=1e-9)
    assert not qd[0].any() and not qd[-1].any()
    assert (np.abs(finite_difference(q, p, 1)) <= LIMITS.velocity + 1e-9).all()
    assert (np.abs(finite_difference(q, p, 2)) <= LIMITS.acceleration + 1e-6).all()
    # the stored velocities are the positions' own
    central = (q[2:] - q[:-2]) / (2 * p)
    assert np.abs(qd[1:-1] - central).max() <= LIMITS.acceleration.max() * p + 1e-6


@settings(max_examples=40, deadline=None)
@given(points=polylines, deviation=st.sampled_from([0.0, 0.1, 0.3]))
# A corner where one joint's q' nearly vanishes (1e-38) on a curve: the forward pass once stopped there.
@example(
    points=np.array(
        [
            [0.0, 0.3125, 0.0, 0.0, 1.7289004567704707, 0.125],
            [0.0, 0.0, -1.1754943508222875e-38, 0.0, 1.25, 0.5],
            [0.0, 0.0, -2.0, 0.0, 1.0, 1.0],
        ]
    ),
    deviation=0.1,
)
def test_our_topp_ra_gives_the_toppra_packages_speed_profile(points, deviation):
    """The closed-form stages against toppra's seidel solver, same grid, same discretization."""
    import toppra.algorithm
    import toppra.constraint
    from toppra.interpolator import AbstractGeometricPath

    from tetherplan.trajectory import topp

    class Path(AbstractGeometricPath):
        def __init__(self, path):
            self.path = path

        def __call__(self, s, order=0):
            return self.path(s, order)

        dof = property(lambda self: self.path.dof)
        path_interval = property(lambda self: self.path.path_interval)

    v, a = LIMITS.velocity, LIMITS.acceleration
    for path in pieces(points, deviation):
        grid = reference.topp_grid(path)
        constraints = [toppra.constraint.JointVelocityConstraint(np.c_[-v, v]), toppra.constraint.JointAccelerationConstraint(np.c_[-a, a])]
        algo = toppra.algorithm.TOPPRA(constraints, Path(path), gridpoints=grid, solver_wrapper="seidel")
        algo.compute_parameterization(0.0, 0.0)
        theirs = np.maximum(algo.problem_data.sd_vec, 0.0)
        ours = topp.parameterize(path, grid, v, a)
        # Where a joint's q' nearly vanishes on a curve, x sits on a bound that rounding makes
        # binding or not: the two solvers may then differ locally, ours being the slower; elsewhere
        # they agree to toppra's solver tolerance (its seidel LP keeps a margin of ~1e-8 in ṡ²,
        # which on a short, slow piece is 1e-5 of ṡ).
        assert np.median(np.abs(ours - theirs)) <= 1e-4 * theirs.max()
        assert reference.SpeedProfile(grid, ours).duration == pytest.approx(reference.SpeedProfile(grid, theirs).duration, rel=0.01)


@settings(max_examples=80, deadline=None)
@given(points=polylines, deviation=st.sampled_from([0.0, 0.01, 0.1, 0.3, 1.0]))
def test_the_compiled_piece_timing_gives_the_numpy_readings_samples(points, deviation):
    """kernels.time_piece (rounded corners, grid, TOPP-RA, speed profile, samples, stretch) against
    the NumPy reading in tests/reference.py: the same samples, bit for bit (both sum in order and
    use the C library's trigonometry)."""
    for path in pieces(points, deviation):
        ours, theirs = time_piece(path, LIMITS), reference.time_piece(path, LIMITS)
        assert (ours is None) == (theirs is None)
        if ours is not None:
            assert all(np.array_equal(x, y) for x, y in zip(ours, theirs))


def test_the_compiled_piece_timing_agrees_on_fuzzed_pieces_of_every_scale():
    """Random polylines from 1e-9 to 10 rad, near-duplicate corners, frozen joints, deviations from
    1e-6 to 5 rad: the compiled timing and the NumPy reading give the same samples or both none."""
    rng = np.random.default_rng(0)
    timed = 0
    for _ in range(300):
        points = rng.normal(size=(rng.integers(2, 9), 6)) * 10.0 ** rng.uniform(-9, 1)
        if rng.random() < 0.3:
            points[:, rng.integers(6)] = 0.0
        if rng.random() < 0.2:
            points[1] = points[0] + 1e-10 * rng.normal(size=6)
        for path in pieces(points, rng.choice([0.0, 1e-6, 0.01, 0.3, 1.0, 5.0])):
            ours, theirs = time_piece(path, LIMITS), reference.time_piece(path, LIMITS)
            assert (ours is None) == (theirs is None)
            if ours is not None:
                timed += 1
                assert all(np.array_equal(x, y) for x, y in zip(ours, theirs))
    assert timed > 300


def test_the_compiled_piece_timing_agrees_where_a_sample_falls_on_the_switch_of_the_speed_profile():
    """A straight transfer of a plan: its profile accelerates, then brakes, and the switch falls on
    a sample; one ulp in the path length once put that sample's s̈ on the other side of it."""
    for k in range(40):
        line = np.array([[-1.973331711796, -3.070472405958, -1.578426673523, -0.431437425012, -1.48289146953, -0.782975227315],
                         [-2.333068847844, -2.78160560876, -1.325439822476, -1.659316654004, -2.501104784849, -3.951311476828]])  # fmt: skip
        line[1] = line[0] + (line[1] - line[0]) * (1.0 - 0.01 * k)
        (path,) = pieces(line, 0.5)
        ours, theirs = time_piece(path, LIMITS), reference.time_piece(path, LIMITS)
        assert all(np.array_equal(x, y) for x, y in zip(ours, theirs))


def test_the_compiled_piece_timing_refuses_malformed_input():
    from tetherplan import kernels
    from tetherplan.trajectory.parameterize import GRID, LIMIT_MARGIN

    v, a = LIMITS.velocity, LIMITS.acceleration
    with pytest.raises(ValueError, match="deviation per interior corner"):
        kernels.time_piece(CORNERS, np.zeros(len(CORNERS)), v, a, 0.008, GRID, LIMIT_MARGIN)
    with pytest.raises(ValueError):
        kernels.time_piece(CORNERS, np.full(len(CORNERS) - 2, 0.1), v, a, 0.0, GRID, LIMIT_MARGIN)
    with pytest.raises(ValueError, match="coincide"):
        kernels.time_piece(np.zeros((2, 6)), np.zeros(0), v, a, 0.008, GRID, LIMIT_MARGIN)
    with pytest.raises(ValueError, match="finite"):
        kernels.time_piece(np.array([[0.0] * 6, [np.nan] + [0.0] * 5]), np.zeros(0), v, a, 0.008, GRID, LIMIT_MARGIN)
    with pytest.raises(ValueError, match="grid"):
        kernels.time_piece(CORNERS[:2], np.zeros(0), v, a, 0.008, np.array([0.05, 0.0, 200.0, 3.0]), LIMIT_MARGIN)
    # Shorter than the grid's 1e-9 resolution (it once read past its profile): no profile, as the NumPy reading.
    tiny = np.array([[0.0] * 6, [1e-8] + [0.0] * 5])
    assert kernels.time_piece(tiny, np.zeros(0), v, a, 0.008, GRID, LIMIT_MARGIN) is None
    assert reference.time_piece(pieces(tiny, 0.5)[0], LIMITS) is None


def test_rounding_corners_is_faster_than_stopping_at_them():
    assert time_polyline(CORNERS, LIMITS, 0.3)[0][-1] < time_polyline(CORNERS, LIMITS, 0.0)[0][-1]
    # a gentle arc of many short edges (an IK-tracked line): stopping at each would crawl
    s = np.linspace(0.0, 1.0, 21)[:, None]
    arc = np.hstack([np.sin(s), 1 - np.cos(s), s, 0 * s, 0 * s, 0 * s])
    assert time_polyline(arc, LIMITS, 0.005)[0][-1] < 0.5 * time_polyline(arc, LIMITS, 0.0)[0][-1]


def test_a_jerk_limit_adds_a_ruckig_pass_that_keeps_every_limit():
    limits = dataclasses.replace(LIMITS, jerk=np.full(6, 10.0))
    for deviation in (0.0, 0.1):
        t, q, qd, qdd = time_polyline(CORNERS, limits, deviation)
        p = limits.period
        assert np.allclose(q[-1], CORNERS[-1], atol=1e-9) and not qd[-1].any()
        assert (np.abs(finite_difference(q, p, 1)) <= limits.velocity * 1.001).all()
        assert (np.abs(finite_difference(q, p, 2)) <= limits.acceleration * 1.001).all()
        assert (np.abs(finite_difference(q, p, 3)) <= 10.0 * 1.01).all()
    # jerk-limited motion takes longer than the same path without the limit
    assert time_polyline(CORNERS, limits, 0.1)[0][-1] > time_polyline(CORNERS, LIMITS, 0.1)[0][-1]


def test_the_polyline_with_stops_stays_on_the_polyline():
    _, q, _, _ = time_polyline(CORNERS, LIMITS, 0.0)
    assert all(on_polyline(x, CORNERS, tol=1e-8) for x in q[:: max(1, len(q) // 200)])


# -- re-verification and repair ------------------------------------------------------------------
# A benchmark-3 transfer of release 0.8 whose corners, rounded widely, cut into the cell; its ends
# are clear of the cable obstacle with release 0.8's 1 cm of clearance, not with today's 2 cm.
CORNER_TCP_T_TOOL = np.array(
    [[0.056641, 0.864171, 0.5, 0.001105], [0.997859, -0.065404, 0.0, 0.0], [0.032702, 0.498929, -0.866025, -0.00062], [0.0, 0.0, 0.0, 1.0]]
)
CORNER_OPENING = 0.0559
CORNER_START = np.array([2.013, 0.0882, 1.8073, -2.1045, 1.0514, -0.0787])
CORNER_GOAL = np.array([2.1038, -1.6072, 1.4013, -1.6087, 4.6085, 2.1435])


@pytest.fixture(scope="module")
def thin_cell(cell):
    """The cell with release 0.8's cable clearance (1 cm), its balancer without an exit cone (in the cone the
    case's transfer takes another path, whose rounded corners are free) and its obstacle on the chord (a cable
    without stiffness has no stiff line to move it onto, where this transfer's start is not clear)."""
    config = dataclasses.replace(cell.config, cable_clearance=0.01, max_exit_angle=np.pi / 2, cable_bending_stiffness=1e-12)
    return tp.WorkCell(config)


@pytest.fixture(scope="module")
def transfer_segment(thin_cell):
    """That transfer as a plan segment (the other arm at home), in the thin cell."""
    cell = thin_cell
    path = plan_transfer(
        cell, "right", CORNER_TCP_T_TOOL, CORNER_START, CORNER_GOAL, cell.robot.arm_q(cell.robot.q_home, "left"),
        opening=CORNER_OPENING, seed=0,
    )  # fmt: skip
    Q = np.tile(cell.robot.q_home, (len(path), 1))
    Q[:, cell.robot.arms["right"].q_slice] = path.q
    region = AccumulationRegion.for_grasp(CORNER_TCP_T_TOOL, cell.robot.tool0_T_tcp["right"], (45.0, 45.0))
    openings = {"left": cell.config.gripper_stroke, "right": CORNER_OPENING}
    return Segment("transfer", "right", "right", CORNER_TCP_T_TOOL, openings, path.with_q(Q), region)


def _samples(cell, seg, deviation):
    sl = cell.robot.arms[seg.arm].q_slice
    t, q6, _, _ = time_polyline(seg.q[:, sl], LIMITS, deviation)
    Q = np.tile(seg.q[0], (len(t), 1))
    Q[:, sl] = q6
    return Q


def test_a_rounded_corner_that_collides_is_repaired_by_a_closer_fit(thin_cell, transfer_segment):
    """The benchmark-3 transfer: rounded by 0.3 rad its corners cut into the cell, while its polyline
    is free; the timer must fall back to a closer fit that passes — of the corners that went wrong
    only, the others keep the widest rounding."""
    cell, seg, free = thin_cell, transfer_segment, CableConstraints()
    wide = check_samples(cell, free, seg, _samples(cell, seg, 0.3), seg.tool_pose[0], (0.0, 0.0, 0.0))
    assert wide.colliding is not None, "the widely rounded path must collide for the case to mean anything"
    assert check_samples(cell, free, seg, _samples(cell, seg, 0.0), seg.tool_pose[0], (0.0, 0.0, 0.0)).valid
    _, (traj,), clock = SegmentTimer(cell, free).time_segments([seg], Clock())
    corners = np.array(traj.stats["corner_deviations_rad"])
    assert traj.stats["attempts"] > 1 and corners.min() < DEVIATIONS[0] and traj.stats["deviation_rad"] == corners.max()
    assert (corners == DEVIATIONS[0]).any(), "only the corners that went wrong are rounded closer"
    assert check_samples(cell, free, seg, traj.q, seg.tool_pose[0], (0.0, 0.0, 0.0)).valid
    assert clock.t == pytest.approx(traj.t[-1]) and clock.acc == traj.end_accumulators


def test_no_trajectory_at_all_is_a_motion_failure_naming_the_segment(thin_cell, transfer_segment):
    constraints = CableConstraints(bending_max_deg=1.0)  # nothing passes: not even the polyline
    with pytest.raises(tp.MotionFailure) as failure:
        SegmentTimer(thin_cell, constraints).time_segments([transfer_segment], Clock(), elements=[("edge",)])
    assert failure.value.reason == "trajectory" and failure.value.element == ("edge",) and failure.value.kind == "transfer"


# -- plans, files and check ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def timed_plan(cell):
    return tp.plan_task(tp.task_for_goals([1]), "proposed", seed=0, cell=cell)


def test_every_segment_of_a_plan_is_timed_on_one_clock(timed_plan):
    plan = timed_plan
    assert plan.timed and plan.format_version == FORMAT_VERSION and len(plan.joint_names) == 12
    t_end = 0.0
    for seg in plan.segments:
        traj = seg.trajectory
        assert traj.t[0] == pytest.approx(t_end, abs=1e-9)
        assert np.allclose(traj.q[0], seg.q[0]) and np.allclose(traj.q[-1], seg.q[-1], atol=1e-8)
        t_end = traj.t[-1]
        if seg.kind in ("grasp", "release"):
            assert traj.duration == pytest.approx(0.5, abs=plan.limits["controller_period_s"])
    assert plan.duration_s == pytest.approx(t_end)
    assert plan.max_theta() >= max(s.trajectory.theta_deg.max() for s in plan.segments)


def test_a_timed_plan_round_trips_and_passes_check(cell, timed_plan, tmp_path):
    path = tp.write_plan(timed_plan, tmp_path / "p.json")
    again = tp.read_plan(path)
    assert again.timed and again.duration_s == timed_plan.duration_s
    for a, b in zip(again.segments, timed_plan.segments):
        assert np.array_equal(a.trajectory.q, b.trajectory.q) and np.array_equal(a.trajectory.t, b.trajectory.t)
    v = verify(cell, again)
    assert v.passed and v.samples == sum(len(s.trajectory) for s in again.segments), v.findings[:3]


def _tampered(cell, plan, tmp_path, change):
    data = json.loads(json.dumps(plan_to_json(plan)))
    change(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    bad = tp.read_plan(path)
    return timing_findings(cell, bad, cable_states(cell, bad, (45.0, 45.0), samples=True))


def _moving(data):
    return next(s for s in data["segments"] if s["kind"] == "transit")["trajectory"]


def test_check_catches_a_trajectory_too_fast_for_its_limits(cell, timed_plan, tmp_path):
    def faster(data):
        data["limits"]["velocity_rad_s"] = [v / 3 for v in data["limits"]["velocity_rad_s"]]

    found = _tampered(cell, timed_plan, tmp_path, faster)
    assert any("velocity" in f and "over its limit" in f for f in found), found


def test_check_catches_time_that_stands_still_and_velocities_that_lie(cell, timed_plan, tmp_path):
    def stall(data):
        traj = _moving(data)
        traj["t"][5] = traj["t"][4]

    assert any("time does not increase" in f for f in _tampered(cell, timed_plan, tmp_path, stall))

    def lie(data):
        traj = _moving(data)
        traj["qd"][len(traj["qd"]) // 2] = [2.0] * 12

    assert any("disagrees with its positions" in f for f in _tampered(cell, timed_plan, tmp_path, lie))


def test_check_catches_a_stored_bending_that_is_not_the_samples_own(cell, timed_plan, tmp_path):
    def bend(data):
        held = next(s for s in data["segments"] if s["holding"])["trajectory"]
        held["theta_deg"][1] += 3.0

    assert any("sample 1: stored theta_deg" in f for f in _tampered(cell, timed_plan, tmp_path, bend))


# -- exports ---------------------------------------------------------------------------------------
def test_csv_export_round_trips(timed_plan):
    line = timeline(timed_plan)
    rows = list(csv.reader(io.StringIO(export(timed_plan, "csv"))))
    assert rows[0] == ["t", *timed_plan.joint_names, "gripper_left_m", "gripper_right_m"]
    table = np.array(rows[1:], dtype=float)
    assert len(table) == len(line.t) and np.allclose(np.diff(table[:, 0]), line.period, atol=2e-6)
    assert np.allclose(table[:, 1:13], line.q, atol=1e-9) and np.allclose(table[:, 13:], line.gripper, atol=1e-6)
    assert set(np.round(table[:, 13], 4)) > {0.085}  # the left gripper closes on the tool at some point


@pytest.mark.parametrize("arm", ["left", "right"])
def test_joint_trajectory_export_round_trips(timed_plan, arm):
    message = json.loads(export(timed_plan, "trajectory-json", arm))
    line = timeline(timed_plan)
    cols = slice(0, 6) if arm == "left" else slice(6, 12)
    assert message["joint_names"] == timed_plan.joint_names[cols] and all(n.startswith(arm) for n in message["joint_names"])
    points = message["points"]
    t = np.array([p["time_from_start"]["sec"] + p["time_from_start"]["nanosec"] * 1e-9 for p in points])
    assert np.allclose(t, line.t, atol=1e-9) and (np.diff(t) > 0).all()
    for key, series in (("positions", line.q), ("velocities", line.qd), ("accelerations", line.qdd)):
        assert np.allclose(np.array([p[key] for p in points]), series[:, cols])


def test_urscript_export_servos_every_period_and_the_arms_stay_in_step(timed_plan):
    scripts = {arm: export(timed_plan, "urscript", arm) for arm in ("left", "right")}
    line = timeline(timed_plan)
    number = r"(-?\d+\.\d+)"
    for arm, text in scripts.items():
        assert "synchronized by time" in text and text.rstrip().endswith(f"tetherplan_{arm}()")
        servo = re.findall(r"servoj\(\[" + ", ".join([number] * 6) + r"\], 0, 0, 0.008, 0.1, 300\)", text)
        q = np.array(servo, dtype=float)
        cols = slice(0, 6) if arm == "left" else slice(6, 12)
        assert len(q) == len(line.t) and np.allclose(q, line.q[:, cols], atol=1e-9)
        assert text.count("tetherplan_gripper(") >= 3  # the hook's definition, the start, and a step
    assert len(re.findall("servoj", scripts["left"])) == len(re.findall("servoj", scripts["right"]))


def test_cli_export_writes_one_file_per_arm_and_refuses_an_untimed_plan(timed_plan, tmp_path):
    plan = tp.write_plan(timed_plan, tmp_path / "p.json")
    run = lambda *a: subprocess.run([sys.executable, "-m", "tetherplan.cli", "export", str(plan), *a], capture_output=True, text=True)
    result = run("--format", "urscript", "--out", str(tmp_path / "robot.script"))
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "robot_left.script").is_file() and (tmp_path / "robot_right.script").is_file()
    result = run("--format", "trajectory-json", "--arm", "right", "--out", str(tmp_path / "right.json"))
    assert (
        result.returncode == 0 and json.loads((tmp_path / "right.json").read_text())["joint_names"][0] == "shoulder_pan_joint"
    )  # the controller's own name
    data = json.loads(plan.read_text())
    data["format_version"] = 2
    for seg in data["segments"]:
        seg.pop("trajectory")
    plan.write_text(json.dumps(data))
    result = run("--format", "csv", "--out", str(tmp_path / "old.csv"))
    assert result.returncode == 2 and "no trajectory (format 2)" in result.stderr and not (tmp_path / "old.csv").exists()


# -- what the samples found about the motions ------------------------------------------------------
def test_a_motion_whose_samples_collide_between_waypoints_is_planned_again_finer(cell):
    """Benchmark 2, shortest-chain objective, seed 11: a polyline steps over a thin collision at 0.05 rad that
    its 8 ms samples find; the motion is planned again with edges checked 5x finer, and passes."""
    plan = tp.plan_task(tp.task_for_goals([2]), "proposed", seed=11, cell=cell, objective="shortest")
    again = [s for s in plan.segments if "joint_step_rad" in s.path.stats]
    assert again and all(s.kind in ("transit", "home") for s in again)
    assert all(s.path.stats["joint_step_rad"] == pytest.approx(0.01) for s in again)
    assert verify(cell, plan).passed


def test_a_shortcut_path_is_collision_checked_densely(cell):
    """Unconstrained benchmark 1, seed 0: OMPL's rope shortcut once returned an edge through the
    robot; every waypoint of every plan must be collision-free."""
    plan = tp.plan_task(tp.task_for_goals([1]), "unconstrained", seed=0, cell=cell)
    v = verify(cell, plan)
    assert v.collisions == 0 and not v.findings


def test_finer_evaluators_check_more_states(cell):
    from tetherplan.motion.evaluators import HeldToolEvaluator

    ev = HeldToolEvaluator(cell, TRANSFER_ARM, TRANSFER_TCP_T_TOOL, cell.robot.arm_q(cell.robot.q_home, "left"), opening=TRANSFER_OPENING)
    coarse = ev.edge(TRANSFER_START, TRANSFER_START + 0.5, check_collision=False).path
    fine = ev.finer(5).edge(TRANSFER_START, TRANSFER_START + 0.5, check_collision=False).path
    assert np.abs(np.diff(fine.q, axis=0)).max() <= 0.01 + 1e-12 < np.abs(np.diff(coarse.q, axis=0)).max()
