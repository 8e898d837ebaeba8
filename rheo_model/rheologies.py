"""Rheologies and their registry :data:`LAWS`.

Units (project convention): stresses in ρgd with ρ = φρp the bulk density, shear
rates in √(g/d), so the inertial number is I = γ̇d/√(P/ρp) = γ̇/√(φP).

- :class:`LocalMuI`: the local μ(I) law of GDR MiDi (2004) in the form of Jop et al.
  (2006), μ(I) = μs + (μ2 − μs)/(I0/I + 1).
- :class:`SelfActivated`: the non-local model of Pouliquen & Forterre (2009), eq. 3.8;
  its homogeneous law is eq. 3.9 and its kernel is built in :mod:`rheo_model.kernel`.
- :class:`~rheo_model.ngf.NGF`: the nonlocal granular fluidity of Kamrin & Koval (2012)
  and Henann & Kamrin (2013), in :mod:`rheo_model.ngf`.

What a law provides (a frozen dataclass whose fields are its parameters, subclassing
:class:`~rheo_model.law.Law`, which registers it in :data:`LAWS`):

- ``name`` (its key in :data:`LAWS`) and ``PARAMETERS``, a tuple of
  :class:`~rheo_model.parameters.Parameter` with their ranges and search ranges (for the
  CLI and calibration); ``HOMOGENEOUS`` (what calibration fits on μ(I)) and
  ``FREE_LENGTH``; ``parameters()``, the dict recorded with every result;
- its homogeneous law: ``friction(I)``, ``inertial_number(mu)``, ``mu_s`` (no layer flows
  below it) and ``stress_ratio_limit`` (the |τ|/P beyond which it has no steady state, μ2
  or inf);
- ``steady_shear_rate(domain, rtol)`` → :class:`~rheo_model.solvers.SteadyShearRate`, its
  steady solve on a :class:`~rheo_model.domain.Domain`;
- ``rest_state(domain)`` → :class:`~rheo_model.solvers.RestState`, the stability of the
  state at rest, from which :mod:`rheo_model.thresholds` finds hstop and the yield threshold.

A new law is one module with such a class: defining it registers it.
"""
from dataclasses import asdict, dataclass
from functools import cached_property

import numpy as np
from scipy.optimize import brentq

from rheo_model import kernel
from rheo_model.errors import ModelValidityError
from rheo_model.law import Law
from rheo_model.parameters import PHI, Parameter, check_parameters
from rheo_model.solvers import RTOL, RestState, SteadyShearRate, perron_root
from rheo_model.units import PHI_UNITS, shear_rate


def _require(condition, message):
    if not condition:
        raise ValueError(message)


@dataclass(frozen=True)
class LocalMuI(Law):
    """Local μ(I) rheology, μ(I) = μs + (μ2 − μs)/(I0/I + 1) (Jop et al. 2006).

    Parameters (dimensionless): ``mu_s`` static friction, ``mu2`` limiting friction at
    large I, ``i0`` the inertial number where μ is half-way, ``phi`` the volume fraction
    used to convert stresses in ρgd to I (I = γ̇/√(φP)). The defaults share μ2, I0 and φ
    with :class:`SelfActivated` and take the paper's μs = 0.34.

    Raises
    ------
    ValueError
        If a parameter is outside its declared range, or μs ≥ μ2.
    """

    mu_s: float = 0.34
    mu2: float = 0.62
    i0: float = 0.26
    phi: float = PHI_UNITS

    name = "local"
    PARAMETERS = (
        Parameter("mu_s", "static friction mu_s, the yield stress ratio (local: below mu2)", low=0.0,
                  search=(0.05, 1.0)),
        Parameter("mu2", "limiting friction at large I", low=0.0, search=(0.1, 1.5)),
        Parameter("i0", "inertial number I0 where mu is half-way from mu_s to mu2", low=0.0,
                  search=(1e-3, 5.0)),
        PHI,
    )
    HOMOGENEOUS = ("mu_s", "mu2", "i0")

    def __post_init__(self):
        check_parameters(self)
        _require(self.mu_s < self.mu2, f"mu_s must lie in (0, mu2={self.mu2}), got {self.mu_s}")

    @property
    def stress_ratio_limit(self):
        """μ2: I(μ) diverges there."""
        return self.mu2

    def friction(self, inertial_number):
        """μ(I) for I ≥ 0 (array or scalar).

        Parameters
        ----------
        inertial_number : float or array_like
            I ≥ 0, dimensionless (not checked).

        Returns
        -------
        float or numpy.ndarray
            μ = τ/P, dimensionless.
        """
        I = np.asarray(inertial_number, dtype=float)
        return self.mu_s + (self.mu2 - self.mu_s) * I / (self.i0 + I)

    def inertial_number(self, mu):
        """Inverse law I(|μ|): 0 for |μ| ≤ μs, I0(|μ| − μs)/(μ2 − |μ|) for μs < |μ| < μ2.

        Parameters
        ----------
        mu : float or array_like
            Stress ratio τ/P, dimensionless.

        Returns
        -------
        float or numpy.ndarray
            I, dimensionless.

        Raises
        ------
        ModelValidityError
            If max |μ| ≥ μ2.
        """
        mu = np.asarray(mu, dtype=float)
        check_stress_ratio(self, np.max(np.abs(mu), initial=0.0))
        excess = np.clip(np.abs(mu) - self.mu_s, 0.0, None)
        return self.i0 * excess / (self.mu2 - np.abs(mu))

    def parameters(self):
        """The dict recorded with every result: ``rheology`` (the law's name) and each field.

        Returns
        -------
        dict
        """
        return {"rheology": self.name, **asdict(self)}

    def steady_shear_rate(self, domain, rtol=None):
        """γ̇ = I(τ/P) √(φP) pointwise (eq. 2.1); zero where τ/P ≤ μs.

        Parameters
        ----------
        domain : Domain
            The discretised geometry.
        rtol : float, optional
            Unused: the solve is explicit (its residual is 0).

        Returns
        -------
        SteadyShearRate
            γ̇ in √(g/d) at the cell centres, which is also its ``mode``.

        Raises
        ------
        ModelValidityError
            If |τ|/P ≥ μ2 at a cell centre.
        """
        gamma_dot = shear_rate(self.inertial_number(domain.stress_ratio), domain.pressure, self.phi)
        return SteadyShearRate(gamma_dot, bool(np.any(gamma_dot > 0)), 0.0, 0, gamma_dot)

    def rest_state(self, domain):
        """No spatial coupling: the rest state gives way wherever |τ|/P exceeds μs, so its
        measure is the geometry's largest stress ratio against the threshold μs.

        Parameters
        ----------
        domain : Domain
            The discretised geometry.

        Returns
        -------
        RestState
            ``value`` max |τ|/P, ``threshold`` μs, ``mode`` max(|τ|/P − μs, 0) per cell.
        """
        mode = np.clip(domain.stress_ratio - self.mu_s, 0.0, None)
        return RestState(domain.max_stress_ratio, self.mu_s, mode)


@dataclass(frozen=True)
class SelfActivated(Law):
    """Self-activated non-local model of Pouliquen & Forterre (2009), eq. 3.8.

    Parameters (dimensionless): ``mu2`` the microscopic (local yield) friction, ``i0``
    the inertial number of the rest probability F = 1/(1 + I/I0) (eq. 3.3), ``alpha``
    the spatial extent of the stress fluctuations, δσ ∝ 1/(1 + α(z − z')²/d²) (eq. 3.5),
    ``phi`` the volume fraction converting stresses in ρgd to I. Paper's best fit:
    μ2 = 0.62, I0 = 0.26, α = 3.3, giving μs ≈ 0.34.

    Raises
    ------
    ValueError
        If a parameter is outside its declared range.
    """

    mu2: float = 0.62
    i0: float = 0.26
    alpha: float = 3.3
    phi: float = PHI_UNITS

    name = "nonlocal"
    PARAMETERS = (
        Parameter("mu2", "microscopic (local yield) friction coefficient", low=0.0, search=(0.2, 1.5)),
        Parameter("i0", "inertial number of the rest probability F = 1/(1 + I/I0), eq. 3.3", low=0.0,
                  search=(1e-3, 5.0)),
        Parameter("alpha", "spatial extent of the stress fluctuations, eq. 3.5", low=0.0,
                  search=(0.1, 30.0)),
        PHI,
    )
    HOMOGENEOUS = ("mu2", "i0", "alpha")
    FREE_LENGTH = "alpha"
    """α enters μ(I) (eq. 3.9), and is fitted on the held-out observable only where μ(I)
    leaves it undetermined (over two decades of I it does not: tests/test_calibration.py)."""

    def __post_init__(self):
        check_parameters(self)

    @property
    def stress_ratio_limit(self):
        """μ2: the stress barrier μ2P − |τ| of eq. 3.4 vanishes there."""
        return self.mu2

    def inertial_number(self, mu):
        """Eq. 3.9: I/I0 = −1 + √(π/α)[e^{−(μ2−μ)}/√(μ2−μ) − e^{−(μ2+μ)}/√(μ2+μ)].

        Clipped at 0 below μs (no homogeneous flow there). Needs |μ| < μ2.

        Parameters
        ----------
        mu : float or array_like
            Stress ratio τ/P, dimensionless; its sign is ignored.

        Returns
        -------
        float or numpy.ndarray
            I, dimensionless.

        Raises
        ------
        ModelValidityError
            If max |μ| ≥ μ2.
        """
        mu = np.abs(np.asarray(mu, dtype=float))
        check_stress_ratio(self, np.max(mu, initial=0.0))
        lo, hi = self.mu2 - mu, self.mu2 + mu
        ratio = -1.0 + np.sqrt(np.pi / self.alpha) * (np.exp(-lo) / np.sqrt(lo) - np.exp(-hi) / np.sqrt(hi))
        return self.i0 * np.clip(ratio, 0.0, None)

    @cached_property
    def mu_s(self):
        """Static friction: the root of eq. 3.9 at I = 0 (≈ 0.34 for the defaults).

        Raises
        ------
        ModelValidityError
            If eq. 3.9 has no root in (0, μ2): it flows at zero stress, or not below μ2.
        """
        def excess(mu):
            lo, hi = self.mu2 - mu, self.mu2 + mu
            return np.sqrt(np.pi / self.alpha) * (np.exp(-lo) / np.sqrt(lo) - np.exp(-hi) / np.sqrt(hi)) - 1.0

        top = self.mu2 * (1 - 1e-12)
        if excess(1e-12) >= 0:
            raise ModelValidityError(
                f"alpha={self.alpha}, mu2={self.mu2}: eq. 3.9 gives flow at zero stress (mu_s = 0); "
                "increase alpha or mu2")
        if excess(top) <= 0:
            raise ModelValidityError(
                f"alpha={self.alpha}, mu2={self.mu2}: eq. 3.9 gives no flow below mu2 (the fluctuations "
                "are too narrow to activate any rearrangement); decrease alpha")
        return brentq(excess, 1e-12, top, xtol=1e-14)

    def friction(self, inertial_number):
        """μ(I) from eq. 3.9, inverted numerically; μ → μs at I = 0 and → μ2 as I → ∞.

        Parameters
        ----------
        inertial_number : float or array_like
            I ≥ 0, dimensionless.

        Returns
        -------
        float or numpy.ndarray
            μ = τ/P, dimensionless: a float for a scalar I, else an array.

        Raises
        ------
        ValueError
            If any I < 0.
        ModelValidityError
            If any I exceeds the largest I that eq. 3.9 reaches at μ = μ2(1 − 1e-15).
        """
        I = np.atleast_1d(np.asarray(inertial_number, dtype=float))
        _require(np.all(I >= 0), "inertial number must be >= 0")
        top = self.mu2 * (1 - 1e-15)
        reach = self.inertial_number(top)
        if np.any(I > reach):
            raise ModelValidityError(
                f"I = {np.max(I):.4g} is beyond the largest inertial number eq. 3.9 reaches below mu2 "
                f"({reach:.3g} with i0 = {self.i0:g}, alpha = {self.alpha:g}): ask for I <= {reach:.3g} "
                "or a larger i0")
        mu = [self.mu_s if i == 0 else brentq(lambda m: self.inertial_number(m) - i, self.mu_s, top, xtol=1e-14)
              for i in I]
        mu = np.array(mu)
        return mu if np.ndim(inertial_number) else float(mu[0])

    def parameters(self):
        """The dict recorded with every result: ``rheology`` (the law's name) and each field.

        Returns
        -------
        dict
        """
        return {"rheology": self.name, **asdict(self)}

    def steady_shear_rate(self, domain, rtol=RTOL):
        """γ̇ from the discretised integral equation 3.8 (:mod:`rheo_model.kernel`).

        Parameters
        ----------
        domain : Domain
            The discretised geometry.
        rtol : float, optional
            Relative tolerance of the solve (:data:`~rheo_model.solvers.RTOL`).

        Returns
        -------
        SteadyShearRate
            γ̇ in √(g/d) at the cell centres.

        Raises
        ------
        ConvergenceError
            If the solve does not reach ``rtol``.
        ModelValidityError
            If the layer flows and |τ|/P ≥ μ2 at a cell centre.
        """
        return kernel.steady_shear_rate(self, domain.grid, domain.pressure, domain.shear_stress, rtol)

    def rest_state(self, domain):
        """Eq. 3.8 linearised about γ̇ = 0 is γ̇ = Kγ̇: unstable when the Perron root ρ(K) > 1.

        Parameters
        ----------
        domain : Domain
            The discretised geometry.

        Returns
        -------
        RestState
            ``value`` ρ(K), ``threshold`` 1, ``mode`` the Perron vector (max 1; 0 when K = 0).
        """
        K = kernel.self_activated_kernel(self, domain.grid, domain.pressure, domain.shear_stress)
        root = perron_root(K)
        return RestState(root.value, 1.0, root.vector)


def check_stress_ratio(rheology, ratio_max):
    """Raise ModelValidityError if max |τ|/P reaches the law's ``stress_ratio_limit`` (μ2
    for the local and self-activated laws; NGF has none): no steady state there.

    For the self-activated model the stress barrier μ2P − |τ| of eq. 3.4 vanishes; for
    the local law I(μ) diverges.

    Parameters
    ----------
    rheology : Law
        The law, through its ``stress_ratio_limit`` and ``name``.
    ratio_max : float
        The largest |τ|/P, dimensionless.

    Raises
    ------
    ModelValidityError
        If ``ratio_max`` ≥ ``rheology.stress_ratio_limit``.
    """
    limit = rheology.stress_ratio_limit
    if ratio_max >= limit:
        raise ModelValidityError(
            f"|tau|/P = {ratio_max:.4g} reaches mu2 = {limit}: the {rheology.name} model has no "
            f"steady state there; |tau|/P must stay below mu2 everywhere")


