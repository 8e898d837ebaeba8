"""Flow down a rough incline: Bagnold limit, hstop, profile shape (paper §3c, figs 5-7)."""
import numpy as np
import pytest

from rheo_model import InclinedPlane, LocalMuI, ModelValidityError, SelfActivated, solve
from rheo_model.thresholds import rest_state_eigenvalue, stopping_height

BAGNOLD_SHAPE = 1 - 0.5 ** 1.5  # u(h/2)/u(h) of the Bagnold profile, eq. 2.3


def bagnold(law, theta, h, z):
    """Eq. 2.3 in project units: u = (2/3) I √(φ cosθ) (h^{3/2} − (h − z)^{3/2})."""
    I = law.inertial_number(np.tan(np.radians(theta)))
    return 2 / 3 * I * np.sqrt(law.phi * np.cos(np.radians(theta))) * (h ** 1.5 - (h - z) ** 1.5)


def bagnold_shear_rate(law, theta, h, z):
    """du/dz of eq. 2.3: γ̇ = I √(φ cosθ) (h − z)^{1/2}, in √(g/d)."""
    I = law.inertial_number(np.tan(np.radians(theta)))
    return I * np.sqrt(law.phi * np.cos(np.radians(theta))) * np.sqrt(h - z)


@pytest.mark.parametrize("resolution", [8, 32])
def test_local_rheology_gives_the_bagnold_profile(resolution):
    # The local solve has no modelling error: γ̇ is exact at the nodes, the derivative of
    # eq. 2.3, I √(φ cosθ (h − z)), to round-off (1e-12). Only the midpoint rule's error
    # on u, the integral of γ̇ ∝ √(h − z), remains, O((dz/h)^{3/2}) with a constant well
    # below 1, so (dz/h)^{3/2} bounds it.
    law, theta, h = LocalMuI(), 24.0, 10.0
    flow = solve(InclinedPlane(theta, h), law, resolution)
    exact = bagnold(law, theta, h, flow.z)
    bound = (1 / (resolution * h)) ** 1.5
    assert np.max(np.abs(flow.u - exact)) / exact[-1] < bound
    assert flow.shape_ratio == pytest.approx(BAGNOLD_SHAPE, abs=bound)
    assert flow.gamma_dot == pytest.approx(bagnold_shear_rate(law, theta, h, flow.z), rel=1e-12)


def test_local_rheology_has_a_single_critical_angle():
    law = LocalMuI()
    stop = stopping_height([17.0, 20.0, 30.0], law)
    assert list(stop.hstop) == [np.inf, 0.0, 0.0]  # tan 17° < μs = 0.34 < tan 20°
    assert not solve(InclinedPlane(17.0, 50.0), law).flowing


def test_hstop_decreases_with_angle():
    stop = stopping_height(np.arange(19.0, 31.5, 1.0))
    assert np.all(np.isfinite(stop.hstop))
    assert np.all(np.diff(stop.hstop) < 0)


def test_hstop_diverges_as_tan_theta_approaches_mu_s():
    # Near μs the rest-state eigenvalue of a layer behaves as ρ∞(θ) − C/h² (confinement of
    # a smooth kernel), with ρ∞ − 1 ∝ tanθ − μs, so hstop ∝ (tanθ − μs)^{-1/2}. The fitted
    # exponent over ε = 2 %..0.5 % must be −1/2 within 0.1 (O(1/h) corrections at h ~ 10-25).
    r = SelfActivated()
    eps = np.array([0.02, 0.01, 0.005])
    theta = np.degrees(np.arctan(r.mu_s * (1 + eps)))
    hstop = stopping_height(theta, r, h_max=400).hstop
    assert np.all(np.diff(hstop) > 0) and hstop[-1] > 20
    slope = np.polyfit(np.log(eps), np.log(hstop), 1)[0]
    assert slope == pytest.approx(-0.5, abs=0.1)
    assert stopping_height(np.degrees(np.arctan(r.mu_s * 0.99)), r).hstop[0] == np.inf


def test_threshold_from_eigenvalue_agrees_with_flow_solutions():
    # The eigenvalue criterion and the Newton solve must agree on either side of hstop:
    # 2 % away the rest-state eigenvalue differs from 1 by ~1e-2, far above its ~1e-10 error.
    hstop = stopping_height(24.0).hstop[0]
    assert rest_state_eigenvalue(InclinedPlane(24.0, hstop)) == pytest.approx(1.0, abs=1e-3)
    below = solve(InclinedPlane(24.0, 0.98 * hstop))
    above = solve(InclinedPlane(24.0, 1.02 * hstop))
    assert not below.flowing and below.u_surface == 0.0 and np.all(below.u == 0)
    assert above.flowing and 0 < above.u_surface < 0.1


def test_profiles_turn_from_bagnold_to_concave_at_24_degrees():
    # Fig. 7b: thick layers approach the Bagnold shape, thin ones become concave
    # (u(h/2)/u_s < 1/2, below the linear profile). At h = 38 the non-local profile is
    # within 0.05 of Bagnold's 0.646 (the base and surface boundary layers span a few d
    # out of 38); the shape ratio falls monotonically as h decreases.
    thicknesses = [38.0, 20.0, 10.0, 6.0, 4.0, 3.0]
    shapes = [solve(InclinedPlane(24.0, h)).shape_ratio for h in thicknesses]
    assert shapes[0] == pytest.approx(BAGNOLD_SHAPE, abs=0.05)
    assert np.all(np.diff(shapes) < 0)
    assert shapes[-1] < 0.5


@pytest.mark.parametrize("resolution", [8, 32])
def test_froude_number_of_the_bagnold_profile(resolution):
    # Eq. 2.3 averaged over the layer: ū = (2/5) I √(φ cosθ) h^{3/2}, so
    # Fr = ū/√(h cosθ) = (2/5) I √φ h. The midpoint rules on u and on ū leave an error
    # the (dz/h)^{3/2} of the profile test bounds (measured 1.1e-5 at 8 points per d,
    # 6.7e-7 at 32: second order on the mean).
    law, theta, h = LocalMuI(), 26.0, 15.0
    flow = solve(InclinedPlane(theta, h), law, resolution)
    I = law.inertial_number(np.tan(np.radians(theta)))
    bound = (1 / (resolution * h)) ** 1.5
    assert flow.u_mean == pytest.approx(0.4 * I * np.sqrt(law.phi * np.cos(np.radians(theta))) * h ** 1.5,
                                        rel=bound)
    assert flow.froude == pytest.approx(0.4 * I * np.sqrt(law.phi) * h, rel=bound)


def test_froude_number_of_the_nonlocal_profile_converges():
    # No closed form: the reference is the Richardson extrapolation of 8, 16 and 32
    # points per d. The change must shrink at better than first order (measured order 2:
    # ratio 4.1) and the default grid be within the 2e-3 that DEFAULT_RESOLUTION
    # promises for u_surface (measured 9e-5).
    froude = np.array([solve(InclinedPlane(26.0, 15.0), resolution=r).froude for r in (8, 16, 32)])
    changes = np.abs(np.diff(froude))
    assert changes[0] / changes[1] > 2.0
    reference = froude[-1] + (froude[-1] - froude[-2]) / 3
    assert froude[0] == pytest.approx(reference, rel=2e-3)


@pytest.mark.parametrize("theta, h, match", [
    (0.0, 10.0, "theta"), (90.0, 10.0, "theta"), (24.0, 0.0, "h must be"), (24.0, -3.0, "h must be")])
def test_bad_incline_input(theta, h, match):
    with pytest.raises(ValueError, match=match):
        InclinedPlane(theta, h)


def test_slope_beyond_mu2_is_outside_the_model():
    with pytest.raises(ModelValidityError, match="mu2"):
        solve(InclinedPlane(35.0, 10.0))
    with pytest.raises(ModelValidityError, match="mu2"):
        stopping_height(35.0)


def test_grid_too_coarse():
    with pytest.raises(ValueError, match="resolution"):
        solve(InclinedPlane(24.0, 10.0), resolution=2)
