"""Calibration of the local μ(I) and of the self-activated model on DEM μ(I) data taken
from the bulk of thick chute flows (away from base and surface).

Each run gives one point (I, μ) (:func:`validation.chute_data.bulk_point`). Both laws are
fitted in the explicit direction I(μ) — μ = τ/P is fixed by the slope to a precision far
better than I is measured — by weighted least squares (scipy.optimize.least_squares):
    local (Jop et al. 2006):  I = I0 (μ − μs)/(μ2 − μ)                   (μs, μ2, I0)
    non-local, eq. 3.9:       I = I0 (−1 + √(π/α)[e^{−(μ2−μ)}/√(μ2−μ) − …])  (μ2, I0, α)
Parameter errors are the square roots of the covariance (JᵀJ)⁻¹ scaled by χ²/dof; with
no more points than parameters they are not defined (None, and flagged).
"""
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from rheo_model import LocalMuI, SelfActivated
from validation.chute_data import bulk_point

CONTACT_KEYS = ("kn", "kt_kn", "gamman", "gammat_gamman", "mu", "contact", "damping", "poly",
                "dt", "phi")
"""Deck variables that must agree between the runs of one calibration."""

LAWS = {
    "local": (LocalMuI, ("mu_s", "mu2", "i0"), (0.38, 0.64, 0.28), ([0.05, 0.1, 1e-3], [1.0, 1.5, 5.0])),
    "nonlocal": (SelfActivated, ("mu2", "i0", "alpha"), (0.62, 0.26, 3.3), ([0.2, 1e-3, 0.1], [1.5, 5.0, 30.0])),
}


@dataclass(frozen=True)
class Fit:
    """A fitted law: ``parameters`` and their 1σ ``errors`` (None if underdetermined),
    ``chi2`` of the weighted residuals, ``dof`` = points − parameters, ``mu_s`` of the
    fitted law (dimensionless), ``at_bound``: parameters that ended on the edge of the
    search range (the data do not pin them)."""

    law: str
    parameters: dict
    errors: dict | None
    chi2: float
    dof: int
    mu_s: float
    at_bound: list

    @property
    def undetermined(self):
        """Parameters the data do not pin: at the edge of the search range, or with a 1σ
        error as large as the value itself (the fit could put them anywhere from 0 to 2×)."""
        loose = list(self.at_bound)
        if self.errors is None:
            return loose + [n for n in self.parameters if n not in loose]
        return loose + [n for n, v in self.parameters.items()
                        if n not in loose and not self.errors[n] < abs(v)]

    @property
    def constrained(self):
        """True when the data determine the parameters: more points than parameters and
        none undetermined."""
        return self.dof > 0 and not self.undetermined

    def rheology(self, phi=0.6):
        return LAWS[self.law][0](**self.parameters, phi=phi)


@dataclass(frozen=True)
class Calibration:
    """Both fits on the same ``points`` (list of BulkPoint dicts) from ``runs`` (paths);
    ``contact``: the shared contact parameters; ``flags``: caveats (e.g. underdetermined)."""

    points: list
    local: Fit
    nonlocal_: Fit
    runs: list
    contact: dict
    flags: tuple

    @property
    def constrained(self):
        """True when both fits determine their parameters (Fit.constrained)."""
        return self.local.constrained and self.nonlocal_.constrained

    def to_dict(self):
        out = asdict(self)
        out["nonlocal"] = out.pop("nonlocal_")
        return out


def load_run(source):
    """(provenance, profile dict) of a processed case folder (profile.json) or a run
    directory (profiled here from its dump)."""
    source = Path(source)
    if not (source / "provenance.json").exists():
        raise FileNotFoundError(f"{source}: no provenance.json (not a run or processed case)")
    provenance = json.loads((source / "provenance.json").read_text())
    if (source / "profile.json").exists():
        return provenance, json.loads((source / "profile.json").read_text())
    from validation.profiles import profile_run

    return provenance, profile_run(source).to_dict()


def check_matching(runs):
    """Raise ValueError unless all runs are chute runs with the same contact parameters."""
    for path, (provenance, _) in runs:
        if provenance["deck"] != "chute":
            raise ValueError(f"{path}: a {provenance['deck']} run; calibration uses chute runs only")
    reference_path, (reference, _) = runs[0]
    for path, (provenance, _) in runs[1:]:
        for key in CONTACT_KEYS:
            a, b = reference["parameters"].get(key), provenance["parameters"].get(key)
            if a != b:
                raise ValueError(f"mismatched runs: {key} = {a} in {reference_path} but {b} in {path}")
    return {key: reference["parameters"].get(key) for key in CONTACT_KEYS}


def _predicted_I(law, values, mu):
    cls, names = LAWS[law][:2]
    try:
        rheology = cls(**dict(zip(names, values)))
        return rheology.inertial_number(mu)
    except ValueError:  # parameters outside the law's range, or μ ≥ μ2
        return np.full_like(mu, 1e3)


def fit_law(law, I, I_err, mu):
    """Weighted least-squares Fit of ``law`` ('local' | 'nonlocal') to points (I ± I_err, μ)."""
    names, start, bounds = LAWS[law][1:]
    result = least_squares(lambda p: (_predicted_I(law, p, mu) - I) / I_err, start, bounds=bounds,
                           x_scale="jac")
    dof = len(I) - len(names)
    chi2 = float(np.sum(result.fun ** 2))
    errors = None
    if dof > 0:
        covariance = np.linalg.pinv(result.jac.T @ result.jac) * chi2 / dof
        errors = dict(zip(names, np.sqrt(np.diag(covariance)).tolist()))
    parameters = dict(zip(names, result.x.tolist()))
    lower, upper = bounds
    at_bound = [n for n, v, lo, hi in zip(names, result.x, lower, upper) if np.isclose(v, lo) or np.isclose(v, hi)]
    return Fit(law, parameters, errors, chi2, dof, float(LAWS[law][0](**parameters).mu_s), at_bound)


def calibrate(sources):
    """Calibration of both laws on the chute runs (or processed cases) ``sources``."""
    runs = [(str(s), load_run(s)) for s in sources]
    if not runs:
        raise ValueError("no runs to calibrate on")
    contact = check_matching(runs)
    points = []
    for path, (provenance, profile) in runs:
        if provenance["status"] != "finished" or not provenance["steady"]["reached"]:
            raise ValueError(f"{path}: status {provenance['status']}, steady "
                             f"{provenance['steady']['reached']}: only steady flowing runs calibrate")
        points.append(bulk_point(profile, provenance["geometry"]["theta"]))
    I = np.array([p.I for p in points])
    I_err = np.array([p.I_err for p in points])
    mu = np.array([p.mu for p in points])
    flags = tuple(f"{law}: {len(points)} points for 3 parameters: errors undefined"
                  for law in LAWS if len(points) <= 3)
    return Calibration([asdict(p) for p in points], fit_law("local", I, I_err, mu),
                       fit_law("nonlocal", I, I_err, mu), [path for path, _ in runs], contact, flags)
