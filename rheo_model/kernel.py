"""The discretised self-activated kernel of eq. 3.8.

Eq. 3.8 in the project's units (lengths in d, stresses in ρgd):

    γ̇(z) [1 + γ̇(z)/c(z)] = ∫ K(z, z') γ̇(z') dz',      c(z) = I0 √(φ P(z)),
    K(z, z') = exp(−(μ2P(z) − τ(z)) a/P(z')) − exp(−(μ2P(z) + τ(z)) a/P(z')),
    a = 1 + α (z − z')²,

for γ̇ ≥ 0 (τ ≥ 0). The rest probability F = 1/(1 + I/I0) (eq. 3.3) is the factor
1/(1 + γ̇/c); the first exponential is the jump probability down the stress (eq. 3.7),
the second the jump against it.
"""
import numpy as np

from rheo_model.errors import ConvergenceError
from rheo_model.solvers import (RTOL, SteadyShearRate, perron_root, solve_adaptive, solve_newton,
                                supersolution)
from rheo_model.units import shear_rate


def self_activated_kernel(rheology, grid, pressure, shear_stress):
    """Matrix K_ij = w_j K(z_i, z_j) of eq. 3.8 on ``grid`` (midpoint weights w_j = dz).

    ``pressure`` and ``shear_stress`` (ρgd) are given at the cell centres; K_ij ≥ 0 when
    0 ≤ τ < μ2 P. Written as e^{−b⁻a/P'}(1 − e^{−2τa/P'}) so that small τ keeps its
    precision.

    Parameters
    ----------
    rheology : SelfActivated
        The law, through μ2 and α (dimensionless).
    grid : Grid
        The cell-centred grid, lengths in d.
    pressure, shear_stress : numpy.ndarray
        P and τ at the n cell centres, in ρgd.

    Returns
    -------
    numpy.ndarray
        The n × n matrix K_ij, dimensionless (K(z, z') in 1/d times dz in d).
    """
    z = grid.z
    a_over_p = (z[:, None] - z[None, :]) ** 2
    a_over_p *= rheology.alpha
    a_over_p += 1.0
    a_over_p /= pressure[None, :]
    jump = np.exp(-(rheology.mu2 * pressure - shear_stress)[:, None] * a_over_p)
    a_over_p *= -2.0 * shear_stress[:, None]
    jump *= -np.expm1(a_over_p)
    jump *= grid.dz
    return jump


def rest_scale(rheology, pressure):
    """c(z) = I0 √(φP) in √(g/d): the shear rate at which the rest probability is 1/2.

    Parameters
    ----------
    rheology : SelfActivated
        The law, through I0 and φ (dimensionless).
    pressure : float or numpy.ndarray
        P, in ρgd.

    Returns
    -------
    float or numpy.ndarray
        c, in √(g/d).
    """
    return shear_rate(rheology.i0, pressure, rheology.phi)


def steady_shear_rate(rheology, grid, pressure, shear_stress, rtol=RTOL):
    """Solve eq. 3.8 for γ̇ ≥ 0 on ``grid``.

    No flow (γ̇ = 0) when the Perron root of the zero-shear-rate linearisation K is ≤ 1.
    Otherwise plain iteration handing over to Newton (:func:`solve_adaptive`) from the
    homogeneous guess of eq. 3.9 (the paper's local guess) plus the unstable mode at
    scale c, which keeps it positive everywhere; should that fail, Newton from a
    supersolution, whence it decreases monotonically onto γ̇.

    Parameters
    ----------
    rheology : SelfActivated
        The law.
    grid : Grid
        The cell-centred grid, lengths in d.
    pressure, shear_stress : numpy.ndarray
        P and τ at the n cell centres, in ρgd.
    rtol : float, optional
        Relative tolerance of the solve (:data:`~rheo_model.solvers.RTOL`).

    Returns
    -------
    SteadyShearRate
        γ̇ in √(g/d) at the cell centres; its ``mode`` is γ̇ when flowing, else the
        Perron vector of K.

    Raises
    ------
    ConvergenceError
        If Newton from the supersolution does not reach ``rtol`` either.
    ModelValidityError
        If the layer flows and τ/P ≥ μ2 at a cell centre (the homogeneous guess).
    """
    K = self_activated_kernel(rheology, grid, pressure, shear_stress)
    c = rest_scale(rheology, pressure)
    root = perron_root(K)
    if root.value <= 1.0:
        return SteadyShearRate(np.zeros(grid.n), False, 0.0, 0, root.vector)
    homogeneous = shear_rate(rheology.inertial_number(shear_stress / pressure), pressure, rheology.phi)
    try:
        fixed = solve_adaptive(K, c, homogeneous + c * root.vector, rtol=rtol)
    except ConvergenceError:
        fixed = solve_newton(K, c, supersolution(K, c, root.vector), rtol=rtol)
    return SteadyShearRate(fixed.x, True, fixed.residual, fixed.iterations, fixed.x)
