"""Solvers of the discretised eq. 3.8, x = G(x) with G(x) = g(Kx) and

    g(s) = c/2 (√(1 + 4s/c) − 1) = 2s / (1 + √(1 + 4s/c)),

the positive root of x(1 + x/c) = s (see :mod:`rheo_model.kernel`). x = 0 always solves
it. G is monotone and concave with G'(0) = K, so a positive (flowing) solution exists
exactly when the Perron root ρ(K) of the zero-shear-rate linearisation exceeds 1, and it
is then unique. Near that threshold G'(x*) has spectral radius close to 1, so plain
fixed-point iteration crawls; Newton's method on F(x) = x − G(x), started from a
supersolution, decreases monotonically onto x* and converges quadratically.
"""
from dataclasses import dataclass

import numpy as np
from scipy.sparse.linalg import eigs

from rheo_model.errors import ConvergenceError

RTOL = 1e-10
"""Default stopping rule: max|x − G(x)| ≤ RTOL · max|x|."""


@dataclass(frozen=True)
class PerronRoot:
    """Largest eigenvalue ``value`` of a non-negative matrix and its eigenvector ``vector``
    (non-negative, max 1). For K ≥ 0 it is real and ≥ |λ| for every other eigenvalue.
    K = 0 has value 0 and no preferred direction: ``vector`` is then 0."""

    value: float
    vector: np.ndarray


def perron_root(K):
    """Perron root of K ≥ 0: dense eigensolver for small K, ARPACK (largest real part,
    start vector of ones, so deterministic) otherwise. K = 0 (eq. 3.8 with τ = 0
    everywhere: nothing is activated) is answered without either: value 0, vector 0.

    Parameters
    ----------
    K : numpy.ndarray
        A square non-negative matrix; dense eigensolver up to n = 64.

    Returns
    -------
    PerronRoot
    """
    n = K.shape[0]
    if not K.any():
        return PerronRoot(0.0, np.zeros(n))
    if n <= 64:
        values, vectors = np.linalg.eig(K)
        i = np.argmax(values.real)
        value, vector = values[i].real, vectors[:, i].real
    else:
        values, vectors = eigs(K, k=1, which="LR", v0=np.ones(n), ncv=16, tol=1e-10)
        value, vector = values[0].real, vectors[:, 0].real
    vector = np.abs(vector)
    return PerronRoot(float(value), vector / vector.max())


def rest_limited(s, c):
    """g(s): the shear rate x ≥ 0 with x(1 + x/c) = s.

    Parameters
    ----------
    s : numpy.ndarray
        s = Kx ≥ 0, in √(g/d).
    c : numpy.ndarray or float
        The rest scale, in √(g/d).

    Returns
    -------
    numpy.ndarray
        x, in √(g/d).
    """
    return 2.0 * s / (1.0 + np.sqrt(1.0 + 4.0 * s / c))


@dataclass(frozen=True)
class FixedPoint:
    """Solution ``x`` of an iterative solve, with its relative ``residual`` and
    ``iterations``: x = g(Kx) of eq. 3.8 (x = γ̇), or F(g) = 0 of NGF
    (:func:`rheo_model.ngf.steady_fluidity`, x = the fluidity g); x in √(g/d)."""

    x: np.ndarray
    residual: float
    iterations: int


def supersolution(K, c, direction):
    """A positive x0 with G(x0) ≤ x0: the Perron vector scaled up until it is one.

    g(s) ≤ √(cs) grows like the square root of the scale, so scaling up terminates.

    Parameters
    ----------
    K : numpy.ndarray
        The n × n kernel matrix of eq. 3.8, K ≥ 0, dimensionless.
    c : numpy.ndarray
        The rest scale c = I0 √(φP) at the n cell centres, in √(g/d).
    direction : numpy.ndarray
        A positive vector (the Perron vector of K), scaled to max c first, then by 4
        until it is a supersolution.

    Returns
    -------
    numpy.ndarray
        x0, in √(g/d).
    """
    x = direction * (c.max() / direction.max())
    while np.any(rest_limited(K @ x, c) > x):
        x = 4.0 * x
    return x


def _relative_residual(x, gx):
    return np.max(np.abs(x - gx)) / max(np.max(np.abs(x)), np.finfo(float).tiny)


def solve_newton(K, c, x0, rtol=RTOL, max_iter=60):
    """Newton's method on F(x) = x − g(Kx); Jacobian J = 1 − diag(g'(Kx)) K with
    g'(s) = 1/√(1 + 4s/c). A component that a step would make ≤ 0 is halved instead
    (G maps x > 0 into x > 0, so the solution is positive).

    Parameters
    ----------
    K : numpy.ndarray
        The n × n kernel matrix of eq. 3.8, K ≥ 0, dimensionless.
    c : numpy.ndarray
        The rest scale c = I0 √(φP) at the n cell centres, in √(g/d).
    x0 : numpy.ndarray
        The starting shear rate, in √(g/d).
    rtol : float, optional
        Stop when max|x − g(Kx)| ≤ rtol · max|x|.
    max_iter : int, optional
        Most Newton steps.

    Returns
    -------
    FixedPoint
        ``x`` = g(Kx) at the last iterate, in √(g/d).

    Raises
    ------
    ConvergenceError
        If ``max_iter`` steps do not reach ``rtol``.
    """
    x = x0
    diagonal = np.diag_indices(len(x))
    for it in range(max_iter + 1):
        s = K @ x
        gx = rest_limited(s, c)
        residual = _relative_residual(x, gx)
        if residual <= rtol:
            return FixedPoint(gx, residual, it)
        jacobian = K * (-1.0 / np.sqrt(1.0 + 4.0 * s / c))[:, None]
        jacobian[diagonal] += 1.0
        stepped = x + np.linalg.solve(jacobian, gx - x)
        x = np.where(stepped > 0, stepped, 0.5 * x)
    raise ConvergenceError(f"Newton iteration did not converge in {max_iter} iterations", residual)


NEWTON_STEPS = 5
"""Newton steps a solve typically needs from where plain iteration hands over."""


def solve_adaptive(K, c, x0, rtol=RTOL):
    """Plain iteration while it is the cheaper way to the tolerance, then Newton.

    A plain step costs one matrix-vector product, a Newton step one LU (~n/3 products,
    at least ~2 for small n, where Python overhead dominates). From the observed
    contraction q of the residual, plain iteration needs log(rtol/r)/log q more steps; as
    soon as that exceeds what is left of NEWTON_STEPS Newton steps' worth of products
    after the plain steps taken (near threshold q → 1), or the residual stops falling
    (q ≥ 1), Newton takes over. Far from threshold q is small and a few dozen products
    suffice.

    Parameters
    ----------
    K : numpy.ndarray
        The n × n kernel matrix of eq. 3.8, K ≥ 0, dimensionless.
    c : numpy.ndarray
        The rest scale c = I0 √(φP) at the n cell centres, in √(g/d).
    x0 : numpy.ndarray
        The starting shear rate, in √(g/d).
    rtol : float, optional
        Stop when max|x − g(Kx)| ≤ rtol · max|x|.

    Returns
    -------
    FixedPoint
        ``iterations`` counts the plain and the Newton steps; ``x`` in √(g/d).

    Raises
    ------
    ConvergenceError
        If the Newton stage does not reach ``rtol``.
    """
    newton_cost = NEWTON_STEPS * max(2.0, K.shape[0] / 3.0)
    x, previous = x0, np.inf
    for it in range(int(newton_cost) + 1):
        gx = rest_limited(K @ x, c)
        residual = _relative_residual(x, gx)
        if residual <= rtol:
            return FixedPoint(gx, residual, it)
        if it > 0:
            q = residual / previous
            if q >= 1.0 or np.log(rtol / residual) / np.log(q) > newton_cost - it:
                break
        x, previous = gx, residual
    fixed = solve_newton(K, c, x, rtol=rtol)
    return FixedPoint(fixed.x, fixed.residual, it + fixed.iterations)


def solve_plain(K, c, x0, rtol=RTOL, max_iter=1_000_000):
    """Plain fixed-point iteration x ← g(Kx) (the paper's 'iterative method'), kept as the
    reference that benchmarks/bench_model.py measures the accelerated solve against.

    Parameters
    ----------
    K : numpy.ndarray
        The n × n kernel matrix of eq. 3.8, K ≥ 0, dimensionless.
    c : numpy.ndarray
        The rest scale c = I0 √(φP) at the n cell centres, in √(g/d).
    x0 : numpy.ndarray
        The starting shear rate, in √(g/d).
    rtol : float, optional
        Stop when max|x − g(Kx)| ≤ rtol · max|x|.
    max_iter : int, optional
        Most steps.

    Returns
    -------
    FixedPoint
        ``x`` in √(g/d).

    Raises
    ------
    ConvergenceError
        If ``max_iter`` steps do not reach ``rtol``.
    """
    x = x0
    for it in range(max_iter + 1):
        gx = rest_limited(K @ x, c)
        residual = _relative_residual(x, gx)
        if residual <= rtol:
            return FixedPoint(gx, residual, it)
        x = gx
    raise ConvergenceError(f"plain iteration did not converge in {max_iter} iterations", residual)


@dataclass(frozen=True)
class SteadyShearRate:
    """γ̇ on a grid (√(g/d)) from a rheology, with ``flowing``, the solver's relative
    ``residual`` and ``iterations``, and ``mode``: the vector whose decay decides whether a
    semi-infinite domain is deep enough (γ̇ when flowing; else the shape of the least
    stable rest mode, or γ̇ = 0 itself for the local law, which has no spatial coupling)."""

    gamma_dot: np.ndarray
    flowing: bool
    residual: float
    iterations: int
    mode: np.ndarray


@dataclass(frozen=True)
class RestState:
    """Stability of the state at rest (γ̇ = 0) of a rheology on a domain: the rest state is
    unstable, and the domain flows, when ``value`` exceeds ``threshold`` (``margin`` > 0).

    ``value`` is the law's own measure: the Perron root of the zero-shear-rate kernel of
    eq. 3.8 (threshold 1) for the self-activated model, the largest eigenvalue of the
    linearised fluidity equation (threshold 0) for NGF, the largest stress ratio (threshold
    μs) for the local law. ``mode`` (non-negative) is the shape of the least stable
    perturbation, used to decide whether a semi-infinite bed is deep enough.
    """

    value: float
    threshold: float
    mode: np.ndarray

    @property
    def margin(self):
        """``value`` − ``threshold``: > 0 when the rest state is unstable."""
        return self.value - self.threshold
