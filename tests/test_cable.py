"""Bending (Eq. 1-2) and angle accumulation (Eq. 3) as the method document defines them."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tetherplan import AccumulationRegion, accumulation, bending_angle
from tetherplan.cell.geometry import rpy_deg_to_matrix


def direction(theta_deg, phi_deg):
    t, p = np.radians(theta_deg), np.radians(phi_deg)
    return np.stack([np.sin(p) * np.cos(t), np.sin(p) * np.sin(t), np.cos(p)], axis=-1)


@pytest.mark.parametrize(
    "alpha,beta,expected",
    [([0, 0, 1], [0, 0, 2], 0.0), ([0, 0, 1], [1, 0, 0], 90.0), ([0, 0, 1], [0, 0, -3], 180.0), ([1, 1, 0], [1, 0, 0], 45.0)],
)
def test_bending_known_vectors(alpha, beta, expected):
    assert bending_angle(alpha, beta) == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("tilt_deg", [0, 30, 60, 90, 119, 121, 150])
def test_bending_of_tilted_tool_under_vertical_cable(tilt_deg):
    """Figure 4: a tool whose z_t is tilted from the vertical cable bends it by the tilt."""
    R = rpy_deg_to_matrix([tilt_deg, 0, 0])
    theta = bending_angle(R @ [0, 0, 1], [0, 0, 1.0])
    assert theta == pytest.approx(tilt_deg, abs=1e-9)
    assert (theta <= 120) == (tilt_deg <= 120)


REGION = AccumulationRegion(theta_h_deg=180.0, phi_h_deg=135.0)


def test_region_from_hand_and_contains():
    region = AccumulationRegion.from_hand(direction(180.0, 135.0))
    assert region.theta_h_deg == pytest.approx(180.0) and region.phi_h_deg == pytest.approx(135.0)
    assert region.contains(direction(180.0, 100.0))
    assert region.contains(direction(-140.0, 95.0))
    assert not region.contains(direction(120.0, 100.0))  # azimuth 60 deg away
    assert not region.contains(direction(180.0, 80.0))  # above the latitude band


@settings(max_examples=60, deadline=None)
@given(
    theta0=st.floats(-40, 40),
    dtheta=st.floats(-80, 80),
    phi=st.floats(5, 175),
)
def test_path_outside_region_accumulates_nothing(theta0, dtheta, phi):
    path = direction(theta0 + np.linspace(0, dtheta, 50), np.full(50, phi))
    assert np.all(accumulation(path, REGION) == 0.0)


@settings(max_examples=60, deadline=None)
@given(depth=st.floats(5, 40), phi=st.floats(95, 170), n=st.integers(40, 200))
def test_enter_and_leave_on_same_side_returns_to_zero(depth, phi, n):
    """In from azimuth 120 deg to 135+depth and back out the same way."""
    theta = np.concatenate([np.linspace(120, 135 + depth, n), np.linspace(135 + depth, 120, n)])
    gamma = accumulation(direction(theta, np.full(theta.size, phi)), REGION)
    assert gamma.max() > depth - 1
    assert gamma[-1] < 1.0


@settings(max_examples=60, deadline=None)
@given(phi=st.floats(95, 170), n=st.integers(60, 300))
def test_sweeping_across_region_adds_twice_the_half_width(phi, n):
    theta = np.linspace(100, 260, n)
    gamma = accumulation(direction(theta, np.full(n, phi)), REGION)
    step = 160 / (n - 1)
    assert 2 * REGION.w_theta_deg - 1e-9 <= gamma[-1] <= 2 * REGION.w_theta_deg + 2 * step + 1e-9


@settings(max_examples=30, deadline=None)
@given(phi=st.floats(95, 170), start=st.floats(-180, 180))
def test_full_winding_gives_at_least_360(phi, start):
    wide = AccumulationRegion(180.0, 135.0, w_theta_deg=180.0)
    theta = start + np.linspace(0, 360, 181)
    assert accumulation(direction(theta, np.full(theta.size, phi)), wide)[-1] >= 360 - 1e-9


@settings(max_examples=40, deadline=None)
@given(a=st.floats(100, 160), b=st.floats(200, 260), phi0=st.floats(95, 120), phi1=st.floats(95, 170))
def test_refining_the_discretization_changes_gamma_little(a, b, phi0, phi1):
    def path(n):
        s = np.linspace(0, 1, n)
        return direction(a + (b - a) * s, phi0 + (phi1 - phi0) * s)

    coarse, fine = accumulation(path(400), REGION)[-1], accumulation(path(4000), REGION)[-1]
    assert abs(coarse - fine) < 1.0


def test_start_accumulators_carry_in():
    path = direction(np.linspace(150, 170, 10), np.full(10, 120.0))
    base = accumulation(path, REGION)
    carried = accumulation(path, REGION, start=(30.0, -5.0))
    assert carried[0] == pytest.approx(35.0)
    assert carried[-1] == pytest.approx(30.0 + 20.0 + 5.0)
    assert base[-1] == pytest.approx(20.0)


@pytest.mark.parametrize(
    "kwargs,key",
    [
        ({"bending_max_deg": 0.0}, "bending.max_deg"),
        ({"bending_max_deg": 200.0}, "bending.max_deg"),
        ({"accumulation_max_deg": -5.0}, "accumulation.max_deg"),
        ({"w_theta_deg": float("nan")}, "accumulation.region_half_width_deg"),
    ],
)
def test_thresholds_out_of_range_are_named_by_their_task_file_key(kwargs, key):
    from tetherplan import CableConstraints, ConfigError

    with pytest.raises(ConfigError, match=key):
        CableConstraints(**kwargs)


def _direction(theta_deg: float, phi_deg: float) -> np.ndarray:
    t, p = np.radians(theta_deg), np.radians(phi_deg)
    return np.array([np.sin(p) * np.cos(t), np.sin(p) * np.sin(t), np.cos(p)])


@pytest.mark.parametrize("noise", [0.0, 1e-17, -3e-16, 5e-9, -4e-7])  # rounding, and IK residuals of ~1e-10 over a short cable
def test_a_cable_through_the_pole_adds_no_azimuth(noise):
    """A cable along the tool's axis (the tool upright under the anchor) has no azimuth: atan2 of two
    rounding errors gave any angle, and a step onto the axis added up to 180 deg of garbage to Γ (a
    Baxter handover under the anchor: 42 deg, and check and the planner disagreed on it)."""
    import reference
    from tetherplan.cable.angles import accumulate

    region = AccumulationRegion(theta_h_deg=-180.0, phi_h_deg=40.0, w_theta_deg=45.0, w_phi_deg=45.0)  # reaches the pole
    pole = np.array([noise, -noise, 1.0])
    b = np.array([_direction(-160.0, 2.0), _direction(-150.0, 1.0), pole, _direction(30.0, 1.0)])
    a_theta, a_phi = accumulate(b, region)
    assert a_theta[2] == pytest.approx(a_theta[1]) and a_theta[3] == pytest.approx(a_theta[2])  # to and from the axis
    assert a_phi[2] == pytest.approx(a_phi[1] - 1.0) and a_phi[3] == pytest.approx(a_phi[2] + 1.0)
    ref_theta, ref_phi = reference.accumulate(b, region)
    np.testing.assert_allclose(a_theta, ref_theta, atol=1e-12)
    np.testing.assert_allclose(a_phi, ref_phi, atol=1e-12)
    assert region.contains(pole)


def test_a_hand_on_the_tools_axis_makes_a_region_of_every_azimuth():
    on_axis = AccumulationRegion.from_hand([1e-12, -1e-12, 0.2])
    assert (
        on_axis.w_theta_deg == 180.0
        and on_axis.theta_h_deg == 0.0
        and on_axis.contains(_direction(17.0, 10.0))
        and on_axis.contains(_direction(-170.0, 10.0))
    )
    assert AccumulationRegion.from_hand([0.01, 0.0, 0.2]).w_theta_deg == 45.0
