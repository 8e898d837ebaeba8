"""Flow thresholds of the self-activated model from the stability of the state at rest.

γ̇ = 0 always solves eq. 3.8. Linearised about it (F = 1, γ̇ ≪ c) eq. 3.8 reads
γ̇ = Kγ̇ with the kernel K of :mod:`rheo_model.kernel`; the rest state loses stability,
and a flowing solution appears, where the Perron root ρ(K) crosses 1. On an incline K
depends on θ and h only (cosθ cancels in P(z)/P(z')), so hstop(θ) is the root of
ρ(K(θ, h)) = 1 in h; under a plate it is the root in μ0 at given P0.
"""
import numpy as np
from scipy.optimize import brentq

from rheo_model.geometries import InclinedPlane, PlaneShearGravity
from rheo_model.kernel import self_activated_kernel
from rheo_model.results import StoppingHeight
from rheo_model.rheologies import LocalMuI, SelfActivated
from rheo_model.solvers import perron_root
from rheo_model.steady_flow import DEFAULT_RESOLUTION, on_deep_enough_bed, stresses_on_grid

H_MIN = 0.25
"""Thinnest layer (d) tried: ρ(K) ≪ 1 there for any valid θ."""


def rest_state_eigenvalue(geometry, rheology=None, resolution=DEFAULT_RESOLUTION):
    """Perron root ρ(K) of the zero-shear-rate linearisation of eq. 3.8 on ``geometry``
    (> 1: the rest state is unstable and the layer flows)."""
    rheology = SelfActivated() if rheology is None else rheology

    def evaluate(fixed):
        grid, pressure, shear_stress = stresses_on_grid(fixed, rheology, resolution)
        root = perron_root(self_activated_kernel(rheology, grid, pressure, shear_stress))
        return root.value, root.vector

    return on_deep_enough_bed(geometry, rheology.mu_s, evaluate)


def stopping_height(theta, rheology=None, resolution=DEFAULT_RESOLUTION, h_max=200.0):
    """hstop(θ) (d) for angles ``theta`` (degrees); see :class:`StoppingHeight`.

    The local μ(I) law has no thickness dependence: hstop = 0 for tanθ > μs, inf below.
    """
    rheology = SelfActivated() if rheology is None else rheology
    theta = np.atleast_1d(np.asarray(theta, dtype=float))
    hstop = np.array([_stopping_height(t, rheology, resolution, h_max) for t in theta])
    return StoppingHeight(theta=theta, hstop=hstop, hstop_minus_layer=np.clip(hstop - 1.0, 0.0, None),
                          resolution=resolution, h_max=h_max, parameters=rheology.parameters())


def _stopping_height(theta, rheology, resolution, h_max):
    InclinedPlane(theta, 1.0)  # validates θ
    tan_theta = np.tan(np.radians(theta))
    if isinstance(rheology, LocalMuI):
        rheology.inertial_number(tan_theta)  # validates tanθ < μ2
        return 0.0 if tan_theta > rheology.mu_s else np.inf
    if tan_theta <= rheology.mu_s:
        rheology.inertial_number(tan_theta)
        return np.inf

    def excess(h):
        return rest_state_eigenvalue(InclinedPlane(theta, h), rheology, resolution) - 1.0

    lo, hi = H_MIN, 2.0
    while excess(hi) <= 0:
        lo, hi = hi, 2.0 * hi
        if lo >= h_max:
            return np.inf
    return brentq(excess, lo, hi, xtol=1e-3)


def critical_friction(p0, rheology=None, resolution=DEFAULT_RESOLUTION):
    """Smallest τ0/P0 for the plate to move under confining pressure ``p0`` (ρgd), plane
    shear under gravity (fig. 8b). The local law gives μs whatever p0. Returns inf when
    the rest state stays stable up to the model's limit τ0/P0 → μ2 (small p0: for the
    paper's parameters below p0 ≈ 2 ρgd the plate cannot be moved)."""
    rheology = SelfActivated() if rheology is None else rheology
    PlaneShearGravity(p0, 0.0)  # validates p0
    if isinstance(rheology, LocalMuI):
        return rheology.mu_s

    def excess(mu0):
        return rest_state_eigenvalue(PlaneShearGravity(p0, mu0), rheology, resolution) - 1.0

    lo = rheology.mu_s
    for fraction in (0.1, 0.25, 0.5, 0.75, 0.9, 0.99, 1 - 1e-6):  # bracket from below: deep beds are costly near μ2
        hi = rheology.mu_s + fraction * (rheology.mu2 - rheology.mu_s)
        if excess(hi) > 0:
            return brentq(excess, lo, hi, xtol=1e-6)
        lo = hi
    return np.inf
