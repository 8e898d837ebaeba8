"""Flow thresholds from the stability of the state at rest, for any registered law.

γ̇ = 0 is a steady state of every law. Each law says how stable it is on a domain
(``rheology.rest_state``: the Perron root of the zero-shear-rate kernel of eq. 3.8 against
1 for the self-activated model, the largest eigenvalue of the linearised fluidity
equation against 0 for NGF, the largest stress ratio against μs for the local law); a
flowing solution appears where the rest state loses stability. On an incline that is a
root in h at given θ, hstop(θ); under a plate a root in μ0 at given P0.
"""
import numpy as np
from scipy.optimize import brentq

from rheo_model.domain import DEFAULT_RESOLUTION, discretise, on_deep_enough_bed
from rheo_model.geometries import InclinedPlane, PlaneShearGravity
from rheo_model.results import StoppingHeight
from rheo_model.rheologies import SelfActivated, check_stress_ratio

H_MIN = 0.25
"""Thinnest layer (d) tried. The self-activated ρ(K) ≪ 1 there for any valid θ; a law
whose rest state is unstable even there (the local law, NGF with zero-flux walls, or NGF
at steep angles) gets hstop = 0."""

CRITICAL_FRACTIONS = (0.1, 0.25, 0.5, 0.75, 0.9, 0.99, 1 - 1e-6)
"""Trial μ0 between μs and μ2, as fractions of the way, bracketing the yield threshold
from below: deep beds are costly near μ2."""


def rest_state_stability(geometry, rheology=None, resolution=DEFAULT_RESOLUTION):
    """The law's :class:`~rheo_model.solvers.RestState` on ``geometry`` (a semi-infinite
    bed deepened until the least stable mode has decayed at its bottom).

    Parameters
    ----------
    geometry : InclinedPlane or PlaneShearGravity
        The geometry; a PlaneShearGravity of depth None is a semi-infinite bed.
    rheology : Law, optional
        The law; default :class:`~rheo_model.rheologies.SelfActivated`.
    resolution : float, optional
        Grid points per d.

    Returns
    -------
    RestState

    Raises
    ------
    ModelValidityError
        If max |τ|/P reaches the law's ``stress_ratio_limit``.
    RuntimeError
        If a semi-infinite bed would need to be deeper than ``domain.MAX_DEPTH``.
    """
    rheology = SelfActivated() if rheology is None else rheology

    def evaluate(fixed):
        state = rheology.rest_state(discretise(fixed, rheology, resolution))
        return state, state.mode

    return on_deep_enough_bed(geometry, rheology.mu_s, evaluate)


def rest_state_eigenvalue(geometry, rheology=None, resolution=DEFAULT_RESOLUTION):
    """The law's measure of rest-state stability on ``geometry``: for the self-activated
    model the Perron root ρ(K) of the zero-shear-rate linearisation of eq. 3.8 (> 1: the
    rest state is unstable and the layer flows).

    Parameters
    ----------
    geometry : InclinedPlane or PlaneShearGravity
        The geometry; a PlaneShearGravity of depth None is a semi-infinite bed.
    rheology : Law, optional
        The law; default :class:`~rheo_model.rheologies.SelfActivated`.
    resolution : float, optional
        Grid points per d.

    Returns
    -------
    float
        ``RestState.value``: ρ(K) for the self-activated model, λ for NGF, max |τ|/P
        for the local law (all dimensionless).

    Raises
    ------
    ModelValidityError
        If max |τ|/P reaches the law's ``stress_ratio_limit``.
    RuntimeError
        If a semi-infinite bed would need to be deeper than ``domain.MAX_DEPTH``.
    """
    return rest_state_stability(geometry, rheology, resolution).value


def stopping_height(theta, rheology=None, resolution=DEFAULT_RESOLUTION, h_max=200.0):
    """hstop(θ) (d) for angles ``theta`` (degrees); see :class:`StoppingHeight`.

    The local μ(I) law has no thickness dependence: hstop = 0 for tanθ > μs, inf below;
    so does NGF with zero-flux walls. NGF with a Dirichlet base gives (π/2)A/√(tanθ − μs).

    Parameters
    ----------
    theta : float or array_like
        Inclinations θ, in degrees.
    rheology : Law, optional
        The law; default :class:`~rheo_model.rheologies.SelfActivated`.
    resolution : float, optional
        Grid points per d.
    h_max : float, optional
        The bound of the search, in d: hstop = inf when no layer up to h_max flows (then
        ``above_h_max`` says whether that is because tanθ > μs and hstop lies beyond it).

    Returns
    -------
    StoppingHeight

    Raises
    ------
    ValueError
        If an angle is outside (0, 90) degrees.
    ModelValidityError
        If tanθ reaches the law's ``stress_ratio_limit`` (μ2).
    """
    rheology = SelfActivated() if rheology is None else rheology
    theta = np.atleast_1d(np.asarray(theta, dtype=float))
    hstop = np.array([_stopping_height(t, rheology, resolution, h_max) for t in theta])
    above = np.isinf(hstop) & (np.tan(np.radians(theta)) > rheology.mu_s)
    return StoppingHeight(theta=theta, hstop=hstop, hstop_minus_layer=np.clip(hstop - 1.0, 0.0, None),
                          resolution=resolution, h_max=h_max, parameters=rheology.parameters(),
                          above_h_max=above)


def _stopping_height(theta, rheology, resolution, h_max):
    """The root in h of the rest-state margin: inf for tanθ ≤ μs (no layer flows there),
    0 if even H_MIN flows, inf if no layer up to h_max does (the thickness doubles from 2 d,
    the last step cut to h_max: a root is never above it)."""
    InclinedPlane(theta, 1.0)  # validates θ
    tan_theta = np.tan(np.radians(theta))
    check_stress_ratio(rheology, tan_theta)
    if tan_theta <= rheology.mu_s:
        return np.inf

    def excess(h):
        return rest_state_stability(InclinedPlane(theta, h), rheology, resolution).margin

    if excess(H_MIN) > 0:
        return 0.0
    lo, hi = H_MIN, min(2.0, h_max)
    while excess(hi) <= 0:
        if hi >= h_max:
            return np.inf
        lo, hi = hi, min(2.0 * hi, h_max)
    return brentq(excess, lo, hi, xtol=1e-3)


def friction_steps(rheology, lo, fractions=CRITICAL_FRACTIONS):
    """Increasing trial stress ratios above ``lo``: lo + f (μ2 − lo) for each fraction f
    when the law has a limit μ2; lo + 0.05·2^k (k = 0..9, up to lo + 25.6) when it has none.

    Parameters
    ----------
    rheology : Law
        The law, through its ``stress_ratio_limit``.
    lo : float
        The lowest stress ratio, dimensionless.
    fractions : sequence of float, optional
        Fractions of the way from ``lo`` to μ2 (unused for a law without a limit).

    Returns
    -------
    list of float
        The stress ratios, dimensionless.
    """
    limit = rheology.stress_ratio_limit
    if np.isfinite(limit):
        return [lo + f * (limit - lo) for f in fractions]
    return [lo + 0.05 * 2.0 ** k for k in range(10)]


def critical_friction(p0, rheology=None, resolution=DEFAULT_RESOLUTION, density=1.0):
    """Smallest τ0/P0 for the plate to move under confining pressure ``p0`` (ρgd), plane
    shear under gravity (fig. 8b), over a bed of ``density`` φ/φu (rheo_model.units). The local law gives μs
    whatever p0. Returns inf when the rest state stays stable up to the model's limit
    τ0/P0 → μ2 (small p0: for the paper's parameters below p0 ≈ 2 ρgd the plate cannot
    be moved).

    Parameters
    ----------
    p0 : float
        The plate's confining pressure P0, in ρgd.
    rheology : Law, optional
        The law; default :class:`~rheo_model.rheologies.SelfActivated`.
    resolution : float, optional
        Grid points per d.
    density : float, optional
        φ̂ = φ/φu of the bed, dimensionless.

    Returns
    -------
    float
        μ0c = τ0/P0, dimensionless; inf if the rest state is stable at every trial of
        :func:`friction_steps` (up to 1 − 1e-6 of the way from μs to μ2, or μs + 25.6
        for a law without μ2).

    Raises
    ------
    ValueError
        If ``p0`` ≤ 0 or ``density`` ≤ 0.
    RuntimeError
        If the bed would need to be deeper than ``domain.MAX_DEPTH``.
    """
    rheology = SelfActivated() if rheology is None else rheology
    PlaneShearGravity(p0, 0.0, density=density)  # validates p0 and the density

    def excess(mu0):
        return rest_state_stability(PlaneShearGravity(p0, mu0, density=density), rheology, resolution).margin

    lo = rheology.mu_s
    if excess(lo) >= 0:  # yields as soon as μ0 reaches μs: the local law
        return lo
    for hi in friction_steps(rheology, lo):
        if excess(hi) > 0:
            return brentq(excess, lo, hi, xtol=1e-6)
        lo = hi
    return np.inf
