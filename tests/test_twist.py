"""The twist the tool puts into its cable (physics/twist.py): its net turns about its own axis."""

import numpy as np
import pytest

from tetherplan.physics.twist import TwistMeter, spin_about_z


def _rot(axis, angle):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * K @ K


def test_two_turns_about_the_tools_axis_read_two_turns_and_back_to_none():
    tilt = _rot([1.0, 1.0, 0.0], 0.7)  # the tool's axis anywhere in the world
    meter = TwistMeter()
    turns = [meter.take(tilt @ _rot([0, 0, 1], a)) for a in np.linspace(0.0, 4 * np.pi, 81)]
    assert turns[0] == 0.0 and turns[-1] == pytest.approx(2.0, abs=1e-9)
    back = [meter.take(tilt @ _rot([0, 0, 1], a)) for a in np.linspace(4 * np.pi, 0.0, 81)]
    assert back[-1] == pytest.approx(0.0, abs=1e-9)


def test_swinging_the_tool_about_another_axis_puts_no_twist_in():
    meter = TwistMeter()
    for a in np.r_[np.linspace(0.0, 1.5, 30), np.linspace(1.5, -1.5, 60)]:
        assert abs(meter.take(_rot([1.0, 0.0, 0.0], a))) < 1e-12


def test_a_step_combining_spin_and_swing_counts_the_spin():
    R = _rot([0.3, -0.2, 1.0], 0.4)
    expected = 0.4 * 1.0 / np.linalg.norm([0.3, -0.2, 1.0])
    assert spin_about_z(np.eye(3), R) == pytest.approx(expected, abs=1e-12)
