"""Plane shear under gravity (paper §3d, fig. 8): yield, plate speed, shear band, tail."""
import numpy as np
import pytest

from rheo_model import LocalMuI, ModelValidityError, PlaneShearGravity, SelfActivated, solve
from rheo_model.thresholds import critical_friction

P0 = 20.0


@pytest.fixture(scope="module")
def threshold():
    return critical_friction(P0)


def test_yield_depends_on_confining_pressure():
    # Fig. 8b: shearing is harder at low P0/ρgd; the threshold falls towards μs as P0
    # grows, and stays above it (the plate truncates the integral of eq. 3.8).
    r = SelfActivated()
    mu_c = [critical_friction(p) for p in (5.0, 20.0, 100.0)]
    assert np.all(np.diff(mu_c) < 0)
    assert r.mu_s < mu_c[-1] < mu_c[0] < r.mu2
    assert critical_friction(1.0) == np.inf  # no plate motion below μ2 at all
    assert critical_friction(20.0, LocalMuI()) == LocalMuI().mu_s


def test_no_flow_below_threshold_is_a_valid_result(threshold):
    flow = solve(PlaneShearGravity(P0, threshold - 0.01))
    assert not flow.flowing
    assert flow.u_plate == 0.0 and np.all(flow.u == 0) and np.all(np.isfinite(flow.u))
    assert flow.band_width is None and flow.tail_length is None


def test_plate_speed_rises_with_mu0(threshold):
    mu0 = np.linspace(threshold + 0.005, 0.6, 6)
    speeds = [solve(PlaneShearGravity(P0, m)).u_plate for m in mu0]
    assert speeds[0] > 0
    assert np.all(np.diff(speeds) > 0)


def test_band_width_finite_in_quasi_static_limit_and_widening(threshold):
    # Fig. 8d: as u_plate → 0 the non-local band keeps a finite width (a few d); the
    # local band shrinks to nothing. u_plate spans 3 decades here.
    flows = [solve(PlaneShearGravity(P0, threshold + d)) for d in (1e-4, 1e-3, 1e-2, 0.1)]
    speeds = [f.u_plate for f in flows]
    widths = [f.band_width for f in flows]
    assert speeds[0] < 1e-2 and speeds[-1] > 1
    assert widths[0] > 3.0
    assert widths[1] == pytest.approx(widths[0], rel=0.02)  # u_plate-independent when quasi-static
    assert np.all(np.diff(widths) > 0)
    local = LocalMuI(mu_s=SelfActivated().mu_s)
    local_widths = [solve(PlaneShearGravity(P0, local.mu_s + d), local, resolution=32).band_width
                    for d in (0.01, 0.05)]
    assert local_widths[0] < 0.5 * widths[0] and local_widths[0] < local_widths[1]


def test_creeping_tail_is_exponential(threshold):
    # Fig. 8a inset: u never vanishes and decays exponentially below the band. The line
    # e^{-z/ℓ} with the reported tail_length must describe ln u over the fit window to 5 %
    # of its span (2 decades), and ℓ must agree with another estimator, the secant of
    # ln u across the two decades (depth between u = 1e-2 and 1e-4 u_plate, over ln 100),
    # within 10 %: the local decay length falls from 1.11 to 0.83 d across the window, so
    # two averages of it can differ by a fraction of that ±15 %. The local law must show
    # no tail (u = 0 beyond zc).
    flow = solve(PlaneShearGravity(P0, threshold + 0.05))
    assert np.all(flow.u > 0)
    ratio = flow.u / flow.u_plate
    window = (ratio > 1e-4) & (ratio < 1e-2)
    log_u = np.log(ratio[window])
    line = -flow.z[window] / flow.tail_length
    misfit = np.max(np.abs(line - np.mean(line - log_u) - log_u))
    assert misfit < 0.05 * np.log(100)
    depth = np.interp(np.log([1e-4, 1e-2]), np.log(ratio[::-1]), flow.z[::-1])
    assert flow.tail_length == pytest.approx((depth[0] - depth[1]) / np.log(100), rel=0.1)
    local = solve(PlaneShearGravity(P0, 0.45), LocalMuI())
    assert local.tail_length is None and local.u[-1] == 0.0


def test_bed_deep_enough(threshold):
    # Doubling the automatically chosen bed must not change the plate speed or band width
    # beyond the 1e-9 depth tolerance's effect (relative 1e-7 leaves margin for round-off).
    auto = solve(PlaneShearGravity(P0, 0.5))
    deeper = solve(PlaneShearGravity(P0, 0.5, depth=2 * auto.depth))
    assert deeper.u_plate == pytest.approx(auto.u_plate, rel=1e-7)
    assert deeper.band_width == pytest.approx(auto.band_width, rel=1e-7)


@pytest.mark.parametrize("p0, mu0, match", [(-2.0, 0.4, "p0"), (0.0, 0.4, "p0"), (20.0, -0.1, "mu0")])
def test_bad_input(p0, mu0, match):
    with pytest.raises(ValueError, match=match):
        PlaneShearGravity(p0, mu0)


def test_mu0_at_or_beyond_mu2_is_outside_the_model():
    with pytest.raises(ModelValidityError, match="mu2"):
        solve(PlaneShearGravity(P0, 0.62))


@pytest.mark.parametrize("rheology", ["nonlocal", "ngf", "local"])
def test_no_stress_at_the_plate_leaves_the_bed_at_rest(rheology):
    # mu0 = 0: the plate applies no shear stress, so tau = 0 everywhere; eq. 3.8 reads
    # gamma_dot (1 + gamma_dot/c) = 0 (K = 0), NGF's fluidity has no source: at rest at any
    # depth, as the local law says, on the first bed tried (no deepening to MAX_DEPTH)
    from rheo_model.law import LAWS

    flow = solve(PlaneShearGravity(P0, 0.0), LAWS[rheology]())
    assert not flow.flowing and flow.u_plate == 0.0 and np.all(flow.gamma_dot == 0)
    assert flow.band_width is None and flow.depth == 10.0  # the first bed tried


def test_perron_root_of_a_zero_kernel():
    from rheo_model.solvers import perron_root

    for n in (8, 200):  # the dense and the ARPACK path
        root = perron_root(np.zeros((n, n)))
        assert root.value == 0.0 and np.all(root.vector == 0)
