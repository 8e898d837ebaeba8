"""Steady flow profiles: a rheology on a geometry.

    >>> from rheo_model import InclinedPlane, SelfActivated, solve
    >>> flow = solve(InclinedPlane(theta=24, h=10), SelfActivated())
    >>> flow.u_surface, flow.froude          # in √(gd) and dimensionless
"""
import numpy as np

from rheo_model.geometries import PlaneShear
from rheo_model.grid import Grid
from rheo_model.results import HomogeneousShear
from rheo_model.rheologies import SelfActivated, check_stress_ratio
from rheo_model.solvers import RTOL

DEFAULT_RESOLUTION = 8.0
"""Grid points per d. tests/test_solver_convergence.py shows the error of u_surface falls
as dz^1.5 (the √(h − z) surface behaviour of γ̇) and is ~0.1 % at 8 points per d."""

DEPTH_TOLERANCE = 1e-9
"""A semi-infinite bed is deep enough when γ̇ (or the unstable mode) at its bottom is
below this fraction of its maximum; the bed is deepened by half until it is."""

MAX_DEPTH = 400.0
"""Deepest bed (d) the solver will try before giving up."""


def solve(geometry, rheology=None, resolution=DEFAULT_RESOLUTION, rtol=RTOL):
    """Steady profile of ``rheology`` (default :class:`SelfActivated`) on ``geometry``.

    Returns the geometry's result type (:class:`InclineProfile`,
    :class:`ShearGravityProfile`) or :class:`HomogeneousShear` for :class:`PlaneShear`.
    Below the flow threshold the result has ``flowing=False`` and zero velocities.
    Raises ModelValidityError if |τ|/P ≥ μ2 anywhere, ConvergenceError if the solve fails.
    """
    rheology = SelfActivated() if rheology is None else rheology
    if isinstance(geometry, PlaneShear):
        return _homogeneous(geometry, rheology)
    return on_deep_enough_bed(geometry, rheology.mu_s,
                              lambda fixed: _solve_on(fixed, rheology, resolution, rtol))


def on_deep_enough_bed(geometry, mu_s, evaluate):
    """``evaluate(geometry)`` → (result, mode) on a finite geometry; for a semi-infinite
    one (length None) the bed is deepened until the mode has decayed at its bottom
    (DEPTH_TOLERANCE). Returns the result."""
    if geometry.length is not None:
        return evaluate(geometry)[0]
    depth = geometry.initial_depth(mu_s)
    while depth <= MAX_DEPTH:
        result, mode = evaluate(geometry.with_depth(depth))
        if mode[-1] <= DEPTH_TOLERANCE * mode.max():
            return result
        depth *= 1.5
    raise RuntimeError(f"the bed would need to be deeper than {MAX_DEPTH} d for the answer not to "
                       f"depend on its depth ({geometry}); lower resolution or mu0, or raise MAX_DEPTH")


def _homogeneous(geometry, rheology):
    """Homogeneous plane shear: I from the rheology's homogeneous law (eq. 3.9 or 2.1)."""
    inertial_number = float(rheology.inertial_number(geometry.mu))
    return HomogeneousShear(
        mu=geometry.mu, pressure=geometry.pressure, inertial_number=inertial_number,
        gamma_dot=inertial_number * np.sqrt(rheology.phi * geometry.pressure),
        flowing=inertial_number > 0,
        parameters={**rheology.parameters(), **geometry.parameters()})


def stresses_on_grid(geometry, rheology, resolution):
    """The grid of a finite geometry and (P, τ) on it, after checking max |τ|/P < μ2."""
    check_stress_ratio(rheology, geometry.max_stress_ratio)
    grid = Grid.with_resolution(geometry.length, resolution)
    pressure, shear_stress = geometry.stresses(grid.z)
    return grid, pressure, shear_stress


def _solve_on(geometry, rheology, resolution, rtol):
    grid, pressure, shear_stress = stresses_on_grid(geometry, rheology, resolution)
    rate = rheology.steady_shear_rate(grid, pressure, shear_stress, rtol=rtol)
    u = geometry.velocity(grid, rate.gamma_dot)
    flow = geometry.result_type(
        z=grid.z, u=u, gamma_dot=rate.gamma_dot,
        inertial_number=rate.gamma_dot / np.sqrt(rheology.phi * pressure),
        mu=shear_stress / pressure, pressure=pressure, flowing=rate.flowing, residual=rate.residual,
        iterations=rate.iterations, resolution=resolution,
        parameters={**rheology.parameters(), **geometry.parameters()},
        **geometry.derived(grid, u, rate.gamma_dot))
    return flow, rate.mode


def solve_plate_speed(p0, u_plate, rheology=None, resolution=DEFAULT_RESOLUTION, rtol=RTOL):
    """Plane shear under gravity driven at plate speed ``u_plate`` (√(gd)) under ``p0``
    (ρgd), as a velocity-driven DEM run is: the τ0/P0 that gives that speed (u_plate
    rises monotonically with μ0, fig. 8c), found by bracketing root search on
    μ0 ∈ (threshold, μ2). Returns the ShearGravityProfile; its ``parameters['mu0']`` is
    the friction the plate needs. Raises ValueError if u_plate is beyond the model's
    largest speed (μ0 → μ2).
    """
    from scipy.optimize import brentq

    from rheo_model.geometries import PlaneShearGravity
    from rheo_model.thresholds import critical_friction

    rheology = SelfActivated() if rheology is None else rheology
    if not u_plate > 0:
        raise ValueError(f"u_plate must be > 0 (in sqrt(g d)), got {u_plate}")
    lo = critical_friction(p0, rheology, resolution)
    top = rheology.mu2 * (1 - 1e-4)
    if not np.isfinite(lo):
        raise ValueError(f"p0 = {p0}: the plate cannot move below tau0/P0 = mu2 in this model")

    def speed(mu0):
        return solve(PlaneShearGravity(p0, mu0), rheology, resolution, rtol).u_plate

    u_max = speed(top)
    if u_plate >= u_max:
        raise ValueError(f"u_plate = {u_plate} exceeds the model's largest plate speed "
                         f"{u_max:.4g} at p0 = {p0} (tau0/P0 -> mu2)")
    mu0 = brentq(lambda m: speed(m) - u_plate, lo, top, xtol=1e-10, rtol=1e-12)
    return solve(PlaneShearGravity(p0, mu0), rheology, resolution, rtol)
