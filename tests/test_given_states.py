"""States the world gives (a start, a goal with the arms at home): refused only for real contact, and a body inside
the cable's clearance there may stay as close as it is, never closer (docs/config.md, "States the world gives")."""

import numpy as np
import pinocchio as pin
import pytest

import tetherplan as tp
from tetherplan.cell.geometry import pose_from_dict
from tetherplan.cell.query import CollisionQuery
from tetherplan.errors import PoseCollision

# The cable 0.5 cm from the left finger at home (1.4 cm from the chord of release 0.10, which it does not run on).
NEAR = {"xyz": [0.25, 0.25, 1.25], "rpy_deg": [0, 0, -90]}
INTO = {"xyz": [0.22, 0.28, 1.25], "rpy_deg": [0, 0, -90]}  # the cable 13 mm into it
GOAL = {"xyz": [0.25, -0.20, 1.30], "rpy_deg": [90, 0, 0]}  # benchmark 3's goal


def task_file(tmp_path, start):
    path = tmp_path / "task.yaml"
    path.write_text(f"name: given\nstart: {start}\ngoals:\n  - {GOAL}\n".replace("'", ""))
    return path


def finger_gap(cell, T, q):
    """The true distance of the resting cable to left_finger_a at q: Coal on the widened capsules, plus the clearance."""
    checker = cell.prepare(CollisionQuery(world_T_tool=T, moving=frozenset(), tool_moves=True))
    Qx, _ = checker._batch(q[None], T[None])
    geom = checker.geom
    data, gdata = cell.collision.model.createData(), pin.GeometryData(geom)
    pin.updateGeometryPlacements(cell.collision.model, data, geom, gdata, Qx[:, 0])
    body = cell.collision.body
    gaps = [
        pin.computeDistance(geom, gdata, k).min_distance
        for k, p in enumerate(geom.collisionPairs)
        if {body[p.first], body[p.second]} == {"cable", "left_finger_a"}
    ]
    return min(gaps) + cell.config.cable_clearance


def test_a_start_inside_the_clearance_plans_and_passes_check(cell, tmp_path):
    T = pose_from_dict(NEAR)
    margins = cell.collision.cable_margins(T)
    assert not margins.contact and 0.004 < margins.near["left_finger_a"] < 0.006 < cell.config.cable_clearance
    unrelieved = cell.prepare(CollisionQuery(world_T_tool=T, moving=frozenset(), tool_moves=True))
    assert ("cable", "left_finger_a") in unrelieved.touching(cell.robot.q_home, T)  # release 0.8 refused it for this
    plan = tp.plan_task(tp.load_task(task_file(tmp_path, NEAR)), "proposed", seed=0, cell=cell)
    assert plan.status == "success"
    audit = tp.verify(cell, plan)
    assert audit.passed and audit.cable_collisions == 0, audit.findings


def test_a_body_inside_the_clearance_may_not_come_closer(cell):
    """The left wrist bent either way from home: the resting cable's checker takes the states that keep the finger
    at least as far as home does, and refuses those that bring it closer (the other pairs are clear here)."""
    T = pose_from_dict(NEAR)
    resting = cell.prepare(CollisionQuery(world_T_tool=T, moving=frozenset({"left"}), touching=frozenset({"left"})))
    assert resting.query.relief  # the tool rests where the world put it: its margins come with it
    home, joint = cell.robot.q_home, cell.robot.joint_names.index("left_wrist_1_joint")
    at_home = finger_gap(cell, T, home)
    seen = set()
    for step in np.linspace(-0.05, 0.05, 11):
        q = home.copy()
        q[joint] += step
        gap = finger_gap(cell, T, q)
        if abs(gap - at_home) < 2e-4:
            continue  # within the tolerance of the rule: either verdict is right
        closer = gap < at_home
        assert bool(resting.check(q[None])[0]) != closer, (step, gap, at_home)
        seen.add(closer)
    assert seen == {True, False}  # the case turns the finger both ways


def test_a_start_with_its_cable_in_contact_is_refused_with_the_depth(cell, tmp_path):
    with pytest.raises(PoseCollision, match=r"start: the cable there collides with left_finger_a \(13 mm deep\), the arms at home"):
        tp.plan_task(tp.load_task(task_file(tmp_path, INTO)), "proposed", seed=0, cell=cell)


def test_a_start_inside_the_clearance_of_a_body_that_stays_is_refused_saying_how_near(cell, tmp_path):
    """The right arm does not move while the tool rests at the start (the left arm picks it): its finger 0.9 cm and
    its palm 1.4 cm from the cable stay there, so the start is refused, naming the distances and the clearance — not
    as a collision."""
    start = {"xyz": [0.15, -0.30, 1.25], "rpy_deg": [0, 0, -90]}
    message = (
        r"start: the cable there is within 0\.9 cm of right_finger_b, 1\.4 cm of right_gripper_palm \(clearance 2 cm\), "
        r"the arms at home"
    )
    with pytest.raises(PoseCollision, match=message):
        tp.plan_task(tp.load_task(task_file(tmp_path, start)), "proposed", seed=0, cell=cell)
