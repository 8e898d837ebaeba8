"""Nonlocal granular fluidity (NGF) of Kamrin & Koval (2012) and Henann & Kamrin (2013),
steady and one-dimensional, on the project's geometries.

Units: lengths in d (d = 1), shear rates and the fluidity g in √(g/d), stresses in ρgd
with ρ = φρp, so √(P/ρp) = √(φP) and I = γ̇/√(φP). With μ = |τ|/P:

    γ̇ = μ g                                                       (flow rule)
    t0 ∂g/∂t = A² g'' − (μs − μ) g − b μ g²/√(φP)                   (dynamic form)

and the steady state sets the left side to zero.

- Homogeneous (g'' = 0): g = 0, or for μ > μs g_loc = √(φP)(μ − μs)/(bμ), so that
  I = μ g_loc/√(φP) = (μ − μs)/b: the homogeneous law is μ(I) = μs + bI.
- About the rest state g = 0 the equation is linear, t0 ∂g/∂t = Lg with
  Lg = A² g'' + (μ − μs) g. The rest state is unstable when the largest eigenvalue λ of
  L (with the boundary conditions) is > 0, and a positive (flowing) steady state exists
  exactly then, and is unique: f(g)/g = μ − μs − bμg/√(φP) decreases in g (the standard
  result for logistic equations). On an incline with g(0) = 0 and g'(h) = 0 the modes are
  sin(kz), k = π/(2h), so λ = tanθ − μs − A²π²/(4h²) and
  hstop = (π/2) A/√(tanθ − μs) (in d).
- Below yield (μ < μs, g small) g'' = (μs − μ) g/A²: g decays over A/√(μs − μ), the
  creeping tail. The linearisation about g_loc, g'' = (g − g_loc)/ξ² with
  ξ = A/√|μ − μs|, is what most codes solve; it is not used here because it flows at any
  thickness once tanθ > μs, so it has no hstop.

Boundary conditions, the parameter ``bc``: "dirichlet-base" puts g = 0 on a rough base
(boundaries.ROUGH_BASE) and g' = 0 on a free surface or a plate; "zero-flux" puts g' = 0
at every end, which leaves the incline without hstop (the uniform mode has λ = tanθ − μs).

Discretisation: finite volumes on the cell-centred grid of :mod:`rheo_model.grid` (no
node on the free surface, where P = 0); three-point Laplacian D, an end with g = 0 taking
the ghost value −g of its cell, an end with g' = 0 the value +g (both second order, and
the sin(kz) modes above are then exact discrete eigenvectors). The discrete residual

    F(g) = A² D g + (μ − μs) g − c g²,   c = bμ⟨P^{-1/2}⟩/√φ,

takes the coefficient c with 1/√P averaged over each cell, exactly for P linear in z
(both geometries): ⟨P^{-1/2}⟩ = 2/(√P₋ + √P₊) from the face pressures P∓. On an incline
c diverges as (h − z)^{-1/2} at the surface; its midpoint value would miss the last
cell's integral by a factor √2 and the error would fall only as dz^{1/2}. F is solved by
Newton's method with the tridiagonal Jacobian J = A²D + diag(μ − μs − 2cg) (banded LU),
written as (−J(gₖ)) gₖ₊₁ = c gₖ². F is concave and −J an M-matrix at and above the
solution, so from the supersolution g₀ = max g_loc (a constant: F(g₀) ≤ 0) the iterates
decrease monotonically onto the flowing solution and stay positive; they cannot fall onto
g = 0. tests/test_ngf.py checks the solution against scipy's solve_bvp (second order
under a plate; order ~1.6 on an incline, where g has an (h − z)^{3/2} surface layer).

Sources. Read through the project's search tools: the abstract of Kamrin & Henann,
"Nonlocal modeling of granular flows down inclines", Soft Matter (2015), doi
10.1039/c4sm01838a, which obtains hstop from the model's dynamic form; and public codes:
Dunatunga's mpm_2d material files (μs = 0.3819 and A = 0.48 "from Dave + Ken's paper",
b = 0.9377 in a commented, rescaled variant) and a fjord-mélange solver that writes
g_loc = √(P/ρ)(μ − μs)/(μb) and 1/ξ² = |μ − μs|/(A²d²). The full texts of Kamrin & Koval
(PRL 108, 178301, 2012) and Henann & Kamrin (PNAS 2013) were not reachable. Second-hand,
from the project's issue 11 and shared notes: the dynamic form with its bμ√(ρp d²/P) g²
term, b = 0.9377 as the published glass-bead value, the zero-flux condition of the public
Abaqus code, and the closed form of hstop (re-derived above and checked numerically).
"""
from dataclasses import asdict, dataclass

import numpy as np
from scipy.linalg import eigh_tridiagonal, solve_banded

from rheo_model.errors import ConvergenceError
from rheo_model.boundaries import ROUGH_BASE
from rheo_model.law import Law
from rheo_model.parameters import PHI, Parameter, check_parameters
from rheo_model.solvers import RTOL, FixedPoint, RestState, SteadyShearRate
from rheo_model.units import PHI_UNITS

DIRICHLET_BASE = "dirichlet-base"
ZERO_FLUX = "zero-flux"


@dataclass(frozen=True)
class NGF(Law):
    """Nonlocal granular fluidity; see the module docstring for the equations.

    Parameters (dimensionless): ``mu_s`` the static friction, ``b`` the slope of the
    homogeneous law μ = μs + bI, ``a`` the nonlocal amplitude A (the cooperativity length
    is A d/√|μ − μs|), ``phi`` the volume fraction converting stresses in ρgd to
    √(P/ρp) = √(φP), ``bc`` the boundary conditions (DIRICHLET_BASE or ZERO_FLUX).
    Defaults: the glass-bead calibration μs = 0.3819, b = 0.9377, A = 0.48.

    Raises
    ------
    ValueError
        If a parameter is outside its declared range or ``bc`` is not one of its choices.
    """

    mu_s: float = 0.3819
    b: float = 0.9377
    a: float = 0.48
    phi: float = PHI_UNITS
    bc: str = DIRICHLET_BASE

    name = "ngf"
    PARAMETERS = (
        Parameter("mu_s", "static friction mu_s of mu(I) = mu_s + b I, the tangent of the angle "
                          "of repose: at most 1 (45 degrees; glass beads 0.38, rough grains ~0.6)",
                  low=0.0, high=1.0, high_closed=True, search=(0.05, 1.0)),
        Parameter("b", "slope b of the homogeneous law mu(I) = mu_s + b I", low=0.0, search=(1e-3, 10.0)),
        Parameter("a", "nonlocal amplitude A: cooperativity length A d/sqrt|mu - mu_s|", low=0.0,
                  search=(0.01, 5.0)),
        PHI,
        Parameter("bc", "fluidity boundary conditions: g = 0 on a rough base (dirichlet-base) "
                        "or zero flux at every wall (zero-flux)", choices=(DIRICHLET_BASE, ZERO_FLUX)),
    )
    HOMOGENEOUS = ("mu_s", "b")
    FREE_LENGTH = "a"
    """A never enters μ(I): it is always fitted on the held-out observable."""
    stress_ratio_limit = np.inf
    """μ(I) = μs + bI has a steady state at every stress ratio."""

    def __post_init__(self):
        check_parameters(self)

    def friction(self, inertial_number):
        """μ(I) = μs + bI for I ≥ 0 (array or scalar).

        Parameters
        ----------
        inertial_number : float or array_like
            I ≥ 0, dimensionless.

        Returns
        -------
        float or numpy.ndarray
            μ = τ/P, dimensionless.

        Raises
        ------
        ValueError
            If any I < 0.
        """
        I = np.asarray(inertial_number, dtype=float)
        if not np.all(I >= 0):
            raise ValueError("inertial number must be >= 0")
        return self.mu_s + self.b * I

    def inertial_number(self, mu):
        """Inverse law I = (|μ| − μs)/b, 0 for |μ| ≤ μs.

        Parameters
        ----------
        mu : float or array_like
            Stress ratio τ/P, dimensionless.

        Returns
        -------
        float or numpy.ndarray
            I, dimensionless.
        """
        return np.clip(np.abs(np.asarray(mu, dtype=float)) - self.mu_s, 0.0, None) / self.b

    def parameters(self):
        """The dict recorded with every result: ``rheology`` (the law's name) and each field.

        Returns
        -------
        dict
        """
        return {"rheology": self.name, **asdict(self)}

    def rest_state(self, domain):
        """Largest eigenvalue of L = A²D + diag(μ − μs) (threshold 0) and its eigenvector.

        Parameters
        ----------
        domain : Domain
            The discretised geometry.

        Returns
        -------
        RestState
            ``value`` λ (dimensionless, lengths in d), ``threshold`` 0, ``mode`` the
            eigenvector (≥ 0, max 1).
        """
        value, mode = largest_rest_mode(self, domain)
        return RestState(value, 0.0, mode)

    def steady_shear_rate(self, domain, rtol=RTOL):
        """γ̇ = μg from the steady fluidity equation; no flow (γ̇ = 0) when the rest state is
        stable, else Newton onto the flowing solution (:func:`steady_fluidity`).

        Parameters
        ----------
        domain : Domain
            The discretised geometry.
        rtol : float, optional
            Relative tolerance of the Newton solve.

        Returns
        -------
        SteadyShearRate
            γ̇ in √(g/d) at the cell centres; its ``mode`` is γ̇ when flowing, else the
            rest mode.

        Raises
        ------
        ConvergenceError
            If Newton does not reach ``rtol``.
        """
        rest = self.rest_state(domain)
        if rest.margin <= 0:
            return SteadyShearRate(np.zeros(domain.grid.n), False, 0.0, 0, rest.mode)
        fixed = steady_fluidity(self, domain, rtol)
        gamma_dot = domain.stress_ratio * fixed.x
        return SteadyShearRate(gamma_dot, True, fixed.residual, fixed.iterations, gamma_dot)


def zero_fluidity_ends(bc, boundaries):
    """(lower, upper): True at each end where g = 0 is imposed (a rough base under
    DIRICHLET_BASE), False where g' = 0.

    Parameters
    ----------
    bc : str
        DIRICHLET_BASE or ZERO_FLUX.
    boundaries : tuple of str
        The kinds of the ends z = 0 and z = L (:mod:`rheo_model.geometries`).

    Returns
    -------
    tuple of bool
    """
    return tuple(bc == DIRICHLET_BASE and kind == ROUGH_BASE for kind in boundaries)


def scaled_laplacian(rheology, domain):
    """A² times the three-point d²/dz² on the cell centres, as (diagonal, off-diagonal) of
    a symmetric tridiagonal matrix (in d⁻²): ghost value −g at an end with g = 0, +g at
    an end with g' = 0.

    Parameters
    ----------
    rheology : NGF
        The law.
    domain : Domain
        The discretised geometry.

    Returns
    -------
    diagonal : numpy.ndarray
        The n diagonal entries, in d⁻².
    off_diagonal : numpy.ndarray
        The n − 1 off-diagonal entries A²/dz², in d⁻².
    """
    grid = domain.grid
    scale = rheology.a ** 2 / grid.dz ** 2
    diagonal = np.full(grid.n, -2.0 * scale)
    for end, zero in zip((0, -1), zero_fluidity_ends(rheology.bc, domain.boundaries)):
        diagonal[end] += -scale if zero else scale
    return diagonal, np.full(grid.n - 1, scale)


def largest_rest_mode(rheology, domain):
    """Largest eigenvalue λ of L = A²D + diag(μ − μs) and its eigenvector (≥ 0, max 1):
    t0 ∂g/∂t = Lg about the rest state, unstable for λ > 0.

    Parameters
    ----------
    rheology : NGF
        The law.
    domain : Domain
        The discretised geometry.

    Returns
    -------
    value : float
        λ, dimensionless (lengths in d).
    mode : numpy.ndarray
        The eigenvector at the n cell centres, ≥ 0 with max 1.
    """
    diagonal, off = scaled_laplacian(rheology, domain)
    n = domain.grid.n
    values, vectors = eigh_tridiagonal(diagonal + domain.stress_ratio - rheology.mu_s, off,
                                       select="i", select_range=(n - 1, n - 1))
    mode = np.abs(vectors[:, 0])
    return float(values[0]), mode / mode.max()


def dissipation_coefficient(rheology, domain):
    """c = bμ⟨P^{-1/2}⟩/√φ per cell, in √(d/g) (c g² is in √(g/d), as (μ − μs) g is), with
    ⟨P^{-1/2}⟩ = 2/(√P₋ + √P₊) the cell average of 1/√P for P linear between the face
    values P₋, P₊ (P = 0 on a free surface is allowed).

    Parameters
    ----------
    rheology : NGF
        The law.
    domain : Domain
        The discretised geometry.

    Returns
    -------
    numpy.ndarray
        c at the n cell centres, in √(d/g).
    """
    root = np.sqrt(np.clip(domain.face_pressure, 0.0, None))
    mean_inverse_root = 2.0 / (root[:-1] + root[1:])
    return rheology.b * domain.stress_ratio * mean_inverse_root / np.sqrt(rheology.phi)


def local_fluidity(rheology, mu, pressure):
    """g_loc = √(φP)(μ − μs)/(bμ) in √(g/d) where μ > μs, else 0: the homogeneous solution.

    Parameters
    ----------
    rheology : NGF
        The law.
    mu : numpy.ndarray
        Stress ratio |τ|/P, dimensionless.
    pressure : numpy.ndarray
        P, in ρgd.

    Returns
    -------
    numpy.ndarray
        g_loc, in √(g/d).
    """
    excess = np.clip(mu - rheology.mu_s, 0.0, None)
    return np.sqrt(rheology.phi * pressure) * excess / (rheology.b * np.maximum(mu, rheology.mu_s))


def steady_fluidity(rheology, domain, rtol=RTOL, max_iter=100):
    """The positive solution g (√(g/d)) of F(g) = A²Dg + (μ − μs)g − cg² = 0 by monotone
    Newton from g₀ = max g_loc: (−J(gₖ)) gₖ₊₁ = c gₖ² with J = A²D + diag(μ − μs − 2cgₖ).

    Stops when max|F| ≤ rtol · max(|A²Dg| + |μ − μs| g + cg²), each term's size; raises
    ConvergenceError after ``max_iter`` steps. Needs an unstable rest state (else g → 0).

    Parameters
    ----------
    rheology : NGF
        The law.
    domain : Domain
        The discretised geometry.
    rtol : float, optional
        Relative tolerance of the stopping rule above.
    max_iter : int, optional
        Most Newton steps.

    Returns
    -------
    FixedPoint
        ``x`` the fluidity g at the n cell centres, in √(g/d).

    Raises
    ------
    ConvergenceError
        If ``max_iter`` steps do not reach ``rtol``.
    """
    diagonal, off = scaled_laplacian(rheology, domain)
    mu = domain.stress_ratio
    growth = mu - rheology.mu_s
    c = dissipation_coefficient(rheology, domain)
    g = np.full(domain.grid.n, np.max(local_fluidity(rheology, mu, domain.pressure)))
    minus_jacobian = np.zeros((3, domain.grid.n))
    minus_jacobian[0, 1:] = minus_jacobian[2, :-1] = -off
    for it in range(max_iter + 1):
        diffusion = diagonal * g
        diffusion[:-1] += off * g[1:]
        diffusion[1:] += off * g[:-1]
        dissipation = c * g * g
        residual = np.max(np.abs(diffusion + growth * g - dissipation)) / np.max(
            np.abs(diffusion) + np.abs(growth) * g + dissipation)
        if residual <= rtol:
            return FixedPoint(g, float(residual), it)
        minus_jacobian[1] = -(diagonal + growth - 2.0 * c * g)
        g = solve_banded((1, 1), minus_jacobian, dissipation, check_finite=False)
    raise ConvergenceError(f"NGF Newton iteration did not converge in {max_iter} iterations", residual)
