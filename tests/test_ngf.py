"""Nonlocal granular fluidity (rheo_model.ngf): homogeneous law, hstop and the rest state,
an independent ODE solver, grid convergence, the local limit A → 0, the creeping tail."""
import numpy as np
import pytest
from scipy.integrate import quad, solve_bvp

from rheo_model import NGF, InclinedPlane, PlaneShear, PlaneShearGravity, solve
from rheo_model.domain import Domain
from rheo_model.geometries import PLATE as PLATE_END
from rheo_model.grid import Grid
from rheo_model.steady_flow import solve_plate_speed
from rheo_model.thresholds import critical_friction, rest_state_stability, stopping_height

LAW = NGF()


def closed_form_hstop(theta, law=LAW):
    """hstop = (π/2) A d/√(tanθ − μs): the quarter wave sin(kz), g(0) = 0, g'(h) = 0."""
    return 0.5 * np.pi * law.a / np.sqrt(np.tan(np.radians(theta)) - law.mu_s)


def incline_bvp(theta, h, law=LAW):
    """g(z) from scipy's solve_bvp on A²g'' = (μs − μ)g + bμg²/√(φP), g(0) = 0, g'(h) = 0.
    With s = √(h − z) the 1/√(h − z) of the last term becomes regular at the surface:
    dg/ds = −2s q, dq/ds = −2[s(μs − μ)g + bμg²/√(φcosθ)]/A², q = dg/dz."""
    t = np.radians(theta)
    mu, root = np.tan(t), np.sqrt(law.phi * np.cos(t))

    def rhs(s, y):
        g, q = y
        return np.vstack([-2 * s * q, -2 * (s * (law.mu_s - mu) * g + law.b * mu * g * g / root) / law.a ** 2])

    s = np.linspace(0.0, np.sqrt(h), 200)
    guess = 0.3 * np.sqrt(np.clip(1.0 - s ** 2 / h, 0.0, None))  # positive, g = 0 at the base s = √h
    sol = solve_bvp(rhs, lambda ya, yb: np.array([ya[1], yb[0]]), s, np.vstack([guess, 0 * s]),
                    tol=1e-9, max_nodes=100_000)
    assert sol.success, sol.message
    return lambda z: sol.sol(np.sqrt(h - z))[0]


def plate_bvp(p0, mu0, depth, law=LAW):
    """g(z) from solve_bvp under a plate: μ = μ0p0/(p0 + z), P = p0 + z, g'(0) = 0 at the
    plate, g(depth) = 0 on the rough bottom (dirichlet-base)."""
    def rhs(z, y):
        g, q = y
        mu = mu0 * p0 / (p0 + z)
        return np.vstack([q, ((law.mu_s - mu) * g + law.b * mu * g * g / np.sqrt(law.phi * (p0 + z))) / law.a ** 2])

    z = np.linspace(0.0, depth, 400)
    guess = 0.4 * np.exp(-z / 3.0)
    sol = solve_bvp(rhs, lambda ya, yb: np.array([ya[1], yb[0]]), z, np.vstack([guess, -guess / 3.0]),
                    tol=1e-9, max_nodes=100_000)
    assert sol.success, sol.message
    return lambda zz: sol.sol(zz)[0]


def fluidity(flow):
    """g = γ̇/μ on the solver's grid."""
    return flow.gamma_dot / flow.mu


PLATE = PlaneShearGravity(20.0, 0.45, depth=33.75)  # the depth the automatic search settles on


@pytest.fixture(scope="module")
def plate_reference():
    return plate_bvp(PLATE.p0, PLATE.mu0, PLATE.depth)


def uniform_layer(pressure, mu, length=5.0, resolution=8):
    """A Domain of uniform P (ρgd) and τ = μP between two walls with g' = 0 (plates, under
    either boundary condition): g'' = 0 is allowed, so the steady fluidity equation's
    flowing solution is the homogeneous one."""
    grid = Grid.with_resolution(length, resolution)
    return Domain(grid, np.full(grid.n, pressure), np.full(grid.n, mu * pressure),
                  np.full(grid.n + 1, pressure), (PLATE_END, PLATE_END), mu)


def test_homogeneous_law_is_the_uniform_steady_state_of_the_fluidity_equation():
    # friction(I) and inertial_number(μ) are closed forms; the reference is the steady
    # fluidity equation itself, solved by the Newton solver (its residual and dissipation
    # coefficient) on a uniform layer: μ must come back from the I that solve gives, at
    # every stress ratio, to round-off (1e-12: the solve stops at a relative residual of
    # 1e-10 on g, and g is uniform and exact here, so only round-off remains).
    law = NGF(mu_s=0.3, b=0.6)  # away from the defaults, so that a swapped field shows
    for mu in (0.31, 0.45, 0.8, 2.0):
        domain = uniform_layer(4.0, mu)
        rate = law.steady_shear_rate(domain)
        I = rate.gamma_dot / np.sqrt(law.phi * domain.pressure)
        assert rate.flowing and rate.residual <= 1e-10
        assert law.friction(I) == pytest.approx(np.full_like(I, mu), rel=1e-12)
        assert law.inertial_number(mu) == pytest.approx(I, rel=1e-12)
        assert solve(PlaneShear(pressure=4.0, mu=mu), law).inertial_number == pytest.approx(I[0], rel=1e-12)
    below = law.steady_shear_rate(uniform_layer(4.0, 0.29))
    assert not below.flowing and np.all(below.gamma_dot == 0)
    assert not solve(PlaneShear(pressure=4.0, mu=0.29), law).flowing


@pytest.mark.parametrize("theta", [22.0, 24.0, 28.0])
def test_hstop_matches_closed_form(theta):
    # The discrete quarter wave misses the continuum hstop by (π/4n)²/6 ≈ 4e-4 with
    # n ≥ 16 cells across hstop ≥ 1.9 d, and brentq stops within 1e-3 d (5e-4 of hstop):
    # 1e-3 bounds both, ten times tighter than the 1 % the issue asks for.
    hstop = stopping_height(theta, LAW).hstop[0]
    assert hstop == pytest.approx(closed_form_hstop(theta), rel=1e-3)


def test_rest_state_eigenvalue_is_the_discrete_quarter_wave():
    # sin(kz), k = π/2h, is an exact eigenvector of the cell-centred Laplacian with the
    # mirror ghost values, eigenvalue −(2/dz)² sin²(k dz/2): only round-off remains.
    theta, h, n = 24.0, 3.0, 24
    state = rest_state_stability(InclinedPlane(theta, h), LAW)
    dz = h / n
    expected = np.tan(np.radians(theta)) - LAW.mu_s - LAW.a ** 2 * (2 / dz * np.sin(np.pi / (4 * h) * dz)) ** 2
    assert state.value == pytest.approx(expected, abs=1e-12)
    assert state.threshold == 0.0
    z = (np.arange(n) + 0.5) * dz
    assert state.mode == pytest.approx(np.sin(np.pi * z / (2 * h)) / np.sin(np.pi * z[-1] / (2 * h)), abs=1e-10)


def test_no_flow_below_hstop_and_flow_above():
    hstop = stopping_height(24.0, LAW).hstop[0]
    assert hstop == pytest.approx(3.0, abs=0.01)  # the example
    below, above = (solve(InclinedPlane(24.0, f * hstop), LAW) for f in (0.98, 1.02))
    assert not below.flowing and below.u_surface == 0.0 and np.all(below.u == 0)
    assert above.flowing and 0 < above.u_surface < 0.05
    assert not solve(InclinedPlane(24.0, 2.0), LAW).flowing


def test_zero_flux_walls_have_no_hstop():
    # g' = 0 at both ends: the uniform mode has eigenvalue tanθ − μs, so any layer flows
    # once tanθ > μs and none below (tan 20° = 0.364 < μs = 0.3819 < tan 22°).
    law = NGF(bc="zero-flux")
    assert list(stopping_height([20.0, 22.0, 28.0], law).hstop) == [np.inf, 0.0, 0.0]
    assert rest_state_stability(InclinedPlane(24.0, 1.0), law).value == pytest.approx(
        np.tan(np.radians(24.0)) - law.mu_s, abs=1e-12)
    assert solve(InclinedPlane(24.0, 1.0), law).flowing


@pytest.mark.parametrize("theta, h", [(24.0, 10.0), (24.0, 4.0), (28.0, 6.0)])
def test_incline_agrees_with_solve_bvp(theta, h):
    # solve_bvp's own error (tol 1e-9) is negligible; what remains is our grid error at
    # 8 points per d: u_surface (an integral) within 1e-3 (3.7e-4 measured at worst), the
    # profile within 2e-3 of max g (1.1e-3 measured: the (h − z)^{3/2} layer at the surface).
    flow = solve(InclinedPlane(theta, h), LAW)
    reference = incline_bvp(theta, h)
    mu = np.tan(np.radians(theta))
    u_surface = quad(lambda z: mu * reference(z), 0.0, h, limit=200, epsabs=1e-13)[0]
    assert flow.flowing and flow.residual <= 1e-10
    assert flow.u_surface == pytest.approx(u_surface, rel=1e-3)
    g = fluidity(flow)
    assert np.max(np.abs(g - reference(flow.z))) < 2e-3 * g.max()


def test_plate_agrees_with_solve_bvp(plate_reference):
    # Under a plate everything is smooth and the error is O(dz²): 1.5e-4 measured at 8
    # points per d for u_plate and 1.1e-4 of max g for the profile; 3e-4 bounds both.
    flow = solve(PLATE, LAW)
    u_plate = quad(lambda z: PLATE.mu0 * PLATE.p0 / (PLATE.p0 + z) * plate_reference(z), 0.0, PLATE.depth,
                   limit=400, epsabs=1e-14)[0]
    assert flow.u_plate == pytest.approx(u_plate, rel=3e-4)
    g = fluidity(flow)
    assert np.max(np.abs(g - plate_reference(flow.z))) < 3e-4 * g.max()
    # the automatic bed search stops at this depth, and the far boundary condition no
    # longer matters there (zero-flux differs only by the 1e-9 decayed tail)
    assert solve(PlaneShearGravity(PLATE.p0, PLATE.mu0), LAW).u_plate == flow.u_plate
    assert solve(PLATE, NGF(bc="zero-flux")).u_plate == pytest.approx(flow.u_plate, rel=1e-8)


@pytest.mark.parametrize("geometry, order", [(PLATE, 2.0), (InclinedPlane(24.0, 10.0), 1.5)])
def test_grid_convergence(geometry, order, plate_reference):
    # Errors of g against solve_bvp must fall monotonically at 8, 16, 32 points per d, at
    # second order under the plate (measured 2.00) and at least 1.5 on the incline, where
    # the (h − z)^{3/2} surface layer of g limits it (measured 1.6).
    reference = plate_reference if geometry is PLATE else incline_bvp(geometry.theta, geometry.h)
    errors = []
    for resolution in (8, 16, 32):
        flow = solve(geometry, LAW, resolution=resolution)
        errors.append(np.max(np.abs(fluidity(flow) - reference(flow.z))))
    observed = np.log2(np.array(errors[:-1]) / errors[1:])
    assert np.all(observed > order - 0.1)


def test_local_limit_on_the_incline():
    # Away from the walls g → g_loc as A → 0, so I → (tanθ − μs)/b: the linear local law.
    # The correction A²g_loc''/((μ − μs)g_loc) is O(A²); the grid's own O(dz²) floor
    # (~3e-5 at 16 points per d) is below both deviations compared here.
    theta, h = 24.0, 10.0
    local = (np.tan(np.radians(theta)) - LAW.mu_s) / LAW.b

    def bulk_deviation(a):
        flow = solve(InclinedPlane(theta, h), NGF(a=a), resolution=16)
        bulk = (flow.z > 2.0) & (flow.z < h - 2.0)
        return np.max(np.abs(flow.inertial_number[bulk] / local - 1))

    deviations = [bulk_deviation(a) for a in (0.1, 0.03, 0.01)]
    assert deviations[-1] < 1e-3
    assert deviations[0] / deviations[1] == pytest.approx((0.1 / 0.03) ** 2, rel=0.2)


def test_local_limit_under_a_plate():
    # u_plate → ∫ √(φP)(μ − μs)/b dz over the yielded band z < zc as A → 0. Where μ
    # crosses μs the cooperativity length diverges and the layer there is an Airy one of
    # width (A²/|μ'|)^{1/3}, so the deviation falls as A^{4/3} (measured slope 1.28).
    p0, mu0 = 20.0, 0.45
    zc = p0 * (mu0 / LAW.mu_s - 1)
    local = quad(lambda z: np.sqrt(LAW.phi * (p0 + z)) * (mu0 * p0 / (p0 + z) - LAW.mu_s) / LAW.b, 0, zc)[0]
    deviations = [solve(PlaneShearGravity(p0, mu0), NGF(a=a)).u_plate / local - 1 for a in (0.03, 0.01)]
    assert 0 < deviations[1] < 0.01
    assert np.log(deviations[0] / deviations[1]) / np.log(3.0) == pytest.approx(4 / 3, abs=0.2)


def test_creeping_tail_decays_over_the_cooperativity_length():
    # Below the band (g < 1e-4 max: the g² term is < 1e-5 of the others) g'' = k²g with
    # k = √(μs − μ)/A: −(ln g)' = k to within the WKB correction k'/2k (< 2 % here, μ
    # varies with depth), and to 3e-3 once it is included (the next WKB order ~1e-3;
    # the stencil's (k dz)²/24 ~ 1e-4 at 16 points per d).
    flow = solve(PlaneShearGravity(20.0, 0.45), LAW, resolution=16)
    g = fluidity(flow)
    z = 0.5 * (flow.z[1:] + flow.z[:-1])
    rate = -np.diff(np.log(g)) / np.diff(flow.z)
    window = (g[1:] < 1e-4 * g.max()) & (g[:-1] > 1e-8 * g.max())
    assert window.sum() > 100
    mu = 0.45 * 20.0 / (20.0 + z[window])
    k = np.sqrt(LAW.mu_s - mu) / LAW.a
    assert rate[window] == pytest.approx(k, rel=0.03)
    wkb = k + np.gradient(k, z[window]) / (2 * k)
    assert rate[window] == pytest.approx(wkb, rel=3e-3)


def test_yield_threshold_under_a_plate():
    # Like fig. 8b: the plate moves only above a τ0/P0 > μs that falls towards μs as P0
    # grows; both boundary conditions agree (zero flux at the plate in both, the bed deep).
    thresholds = [critical_friction(p0, LAW) for p0 in (2.0, 5.0, 20.0, 100.0)]
    assert np.all(np.diff(thresholds) < 0) and LAW.mu_s < thresholds[-1] < thresholds[0]
    assert critical_friction(20.0, NGF(bc="zero-flux")) == pytest.approx(thresholds[2], abs=1e-6)
    assert not solve(PlaneShearGravity(20.0, thresholds[2] - 1e-3), LAW).flowing
    assert solve(PlaneShearGravity(20.0, thresholds[2] + 1e-3), LAW).flowing


@pytest.mark.parametrize("kwargs, message", [
    ({"mu_s": -0.1}, r"mu_s must lie in \(0, 1\]"), ({"mu_s": 2.0}, r"mu_s must lie in \(0, 1\]"), ({"b": 0.0}, "b must be > 0"), ({"a": -1.0}, "a must be > 0"),
    ({"phi": 1.5}, r"phi must lie in \(0, 1\]"), ({"bc": "periodic"}, "bc must be one of dirichlet-base, zero-flux")])
def test_bad_parameters_name_their_range(kwargs, message):
    with pytest.raises(ValueError, match=message):
        NGF(**kwargs)


def test_plate_speed_driven_solve():
    # NGF has no μ2: the μ0 bracket above the yield threshold grows until the plate is
    # fast enough; brentq then finds μ0 to 1e-10, far below the 1e-6 asked of the speed.
    flow = solve_plate_speed(20.0, 1.0, LAW)
    assert flow.u_plate == pytest.approx(1.0, rel=1e-6)
    assert flow.parameters["mu0"] > critical_friction(20.0, LAW)
