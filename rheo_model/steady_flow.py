"""Steady flow profiles: a rheology on a geometry.

    >>> from rheo_model import InclinedPlane, SelfActivated, solve
    >>> flow = solve(InclinedPlane(theta=24, h=10), SelfActivated())
    >>> flow.u_surface, flow.froude          # in √(gd) and dimensionless
"""
import numpy as np
from scipy.optimize import brentq

from rheo_model.domain import DEFAULT_RESOLUTION, discretise, on_deep_enough_bed
from rheo_model.geometries import PlaneShearGravity
from rheo_model.rheologies import SelfActivated
from rheo_model.solvers import RTOL
from rheo_model.thresholds import critical_friction, friction_steps
from rheo_model import units

__all__ = ["DEFAULT_RESOLUTION", "solve", "solve_plate_speed"]


def solve(geometry, rheology=None, resolution=DEFAULT_RESOLUTION, rtol=RTOL):
    """Steady profile of ``rheology`` (default :class:`SelfActivated`) on ``geometry``.

    Parameters
    ----------
    geometry : InclinedPlane, PlaneShearGravity, PlaneShear or SplitBottomCell
        The geometry; a PlaneShearGravity of depth None is a semi-infinite bed. A geometry
        with a ``solve`` method of its own (PlaneShear; SplitBottomCell, in 2D by
        :func:`rheo_model.antiplane.solve_split_bottom`) is solved by it.
    rheology : Law, optional
        The law; default :class:`SelfActivated`.
    resolution : float, optional
        Grid points per d (unused for :class:`PlaneShear`).
    rtol : float, optional
        Relative tolerance of the law's steady solve.

    Returns
    -------
    InclineProfile, ShearGravityProfile, HomogeneousShear or SplitBottomField
        The geometry's result type (:class:`InclineProfile`, :class:`ShearGravityProfile`,
        :class:`SplitBottomField`) or :class:`HomogeneousShear` for :class:`PlaneShear`.
        Below the flow threshold the result has ``flowing=False`` and zero velocities.

    Raises
    ------
    ModelValidityError
        If |τ|/P reaches the law's limit (μ2) anywhere.
    ConvergenceError
        If the solve fails.
    ValueError
        If ``resolution`` is below ``grid.MIN_RESOLUTION``.
    RuntimeError
        If a semi-infinite bed would need to be deeper than ``domain.MAX_DEPTH``.
    """
    rheology = SelfActivated() if rheology is None else rheology
    own = getattr(geometry, "solve", None)   # a flow that is not a depth profile (geometries' doc)
    if own is not None:
        return own(rheology, resolution, rtol)
    return on_deep_enough_bed(geometry, rheology.mu_s,
                              lambda fixed: _solve_on(fixed, rheology, resolution, rtol))


def _solve_on(geometry, rheology, resolution, rtol):
    domain = discretise(geometry, rheology, resolution)
    grid, pressure = domain.grid, domain.pressure
    rate = rheology.steady_shear_rate(domain, rtol=rtol)
    u = geometry.velocity(grid, rate.gamma_dot)
    flow = geometry.result_type(
        z=grid.z, u=u, gamma_dot=rate.gamma_dot,
        inertial_number=units.inertial_number(rate.gamma_dot, pressure, rheology.phi),
        mu=domain.shear_stress / pressure, pressure=pressure, flowing=rate.flowing,
        residual=rate.residual, iterations=rate.iterations, resolution=resolution,
        parameters={**rheology.parameters(), **geometry.parameters()},
        **geometry.derived(grid, u, rate.gamma_dot))
    return flow, rate.mode


def solve_plate_speed(p0, u_plate, rheology=None, resolution=DEFAULT_RESOLUTION, rtol=RTOL, density=1.0):
    """Plane shear under gravity driven at plate speed ``u_plate`` (√(gd)) under ``p0`` (ρgd),
    over a bed of ``density`` φ/φu (PlaneShearGravity), as a velocity-driven DEM run is: the
    τ0/P0 that gives that speed (u_plate rises monotonically with μ0, fig. 8c), found by
    bracketing root search on μ0 above the yield threshold (up to μ2 for laws that have it).

    Parameters
    ----------
    p0 : float
        The plate's confining pressure P0, in ρgd.
    u_plate : float
        The plate speed, in √(gd).
    rheology : Law, optional
        The law; default :class:`SelfActivated`.
    resolution, rtol : float, optional
        Grid points per d, and the relative tolerance of each steady solve.
    density : float, optional
        φ̂ = φ/φu of the bed, dimensionless.

    Returns
    -------
    ShearGravityProfile
        Its ``parameters['mu0']`` is the friction the plate needs (dimensionless).

    Raises
    ------
    ValueError
        If u_plate is beyond the model's largest speed (μ0 → μ2), if ``u_plate`` ≤ 0, or
        if the plate cannot move at ``p0`` (``critical_friction`` is inf).
    """
    rheology = SelfActivated() if rheology is None else rheology
    if not u_plate > 0:
        raise ValueError(f"u_plate must be > 0 (in sqrt(g d)), got {u_plate}")
    lo = critical_friction(p0, rheology, resolution, density)
    if not np.isfinite(lo):
        raise ValueError(f"p0 = {p0}: the plate cannot move below tau0/P0 = mu2 in this model")

    def speed(mu0):
        return solve(PlaneShearGravity(p0, mu0, density=density), rheology, resolution, rtol).u_plate

    for hi in friction_steps(rheology, lo, fractions=(1 - 1e-4,)):
        u_max = speed(hi)
        if u_max > u_plate:
            mu0 = brentq(lambda m: speed(m) - u_plate, lo, hi, xtol=1e-10, rtol=1e-12)
            return solve(PlaneShearGravity(p0, mu0, density=density), rheology, resolution, rtol)
        lo = hi
    raise ValueError(f"u_plate = {u_plate} exceeds the model's largest plate speed "
                     f"{u_max:.4g} at p0 = {p0} (tau0/P0 = {hi:.6g})")
