"""Realizations: a DEM number is one sample. Ensembles of cases that differ only in their
seed, their mean and spread, and the spread model for the cases run on one seed.

A case's *realization* is its seed: the base (seed + 2), the packing and the diameters
(dem_inputs/in.build, in.base_standard). Two cases are realizations of one *ensemble*
when every deck variable but the seed and the run's length and output cadences
(NOT_IDENTITY) is equal (`ensemble_key`). An ensemble's DEM value is the mean over its
realizations, and its error (`combine`) is

    err = t(n − 1) √((s² + ē²)/n),

s the sample standard deviation of the n realizations' values, ē the root mean square of
their block errors (one realization's time noise), t(n − 1) the 84.13 % quantile of
Student's t with n − 1 degrees of freedom (1.84 for n = 2, 1.20 for n = 4): s from a few
realizations is itself uncertain, and t makes mean ± err hold the truth 68 % of the time,
as a 1σ does (the test draws it). The ē term keeps the error from collapsing when the
values happen to agree (it already sits in s, so the rule is conservative by at most √2). Its *realization spread* is the
relative 1σ spread of one realization beyond its time noise, √max(s² − ē², 0)/|mean|.

The spread model (`SpreadModel`) is fitted on the ensembles with at least MIN_ENSEMBLE
realizations: relative spread r = r0 (x/2)^(−a) (100/A)^(1/2), x = h/hstop at the case's
angle (hstop from arrest_probability), A the base's area in d² (a layer's realization
noise averages over independent patches of its base, whence A^(−1/2), which the 20 × 20
d ensemble tests). It is used for every case with fewer realizations; each metric says
which (`spread_source`)."""
from dataclasses import dataclass
import re

import numpy as np
from scipy.stats import norm, t as student

from validation.campaigns.cases import DEFAULT_SEED

NOT_IDENTITY = ("seed", "steps", "thermo_every", "dump_every", "profile_every", "profile_sample",
                "restart_every", "restart_from", "append", "thermo_file", "px", "py", "inc")
"""Deck variables that do not make a case another flow: the realization, the run's length,
output cadences and the runner's own."""
GEOMETRY_INPUTS = ("theta", "h", "p0", "us", "mu0", "inertial_number", "lx", "ly", "v")
"""Provenance geometry entries that are a flow's inputs (a run's deck variables may not
repeat them); its measured entries (z_base, z_plate) differ between realizations."""
MIN_ENSEMBLE = 3
"""Realizations below which an ensemble's spread is not used to fit the model (with n = 3
the sample standard deviation is known to ±50 %, 1σ)."""
REFERENCE_AREA = 100.0
"""d²: the reference base area (10 × 10 d) of the spread model's r0."""
REFERENCE_RATIO = 2.0
"""h/hstop at which the spread model's r0 is quoted."""
_TAG = re.compile(r"_s\d+$")


def ensemble_key(case):
    """The ensemble a case belongs to: its deck, every deck variable but NOT_IDENTITY and
    the geometry's inputs (GEOMETRY_INPUTS), as a hashable tuple.

    Parameters
    ----------
    case : DemCase

    Returns
    -------
    tuple
    """
    parameters = case.parameters
    inputs = {f"geometry.{k}": v for k, v in (case.provenance.get("geometry") or {}).items() if k in GEOMETRY_INPUTS and v is not None}
    return (case.deck,) + tuple(sorted((k, str(v)) for k, v in {**parameters, **inputs}.items()
                                       if k not in NOT_IDENTITY))


def ensemble_name(case):
    """The ensemble's name: the case name without its realization tag (_s{seed})."""
    return _TAG.sub("", case.name)


def seed_of(case):
    """The case's seed (the decks' default where the provenance has none)."""
    return int(case.parameters.get("seed", DEFAULT_SEED))


def ensembles(cases):
    """{ensemble name: [cases]} of the cases, grouped by ensemble_key, each list ordered by
    seed; a case alone is an ensemble of one.

    Parameters
    ----------
    cases : list of DemCase

    Returns
    -------
    dict
    """
    groups, names = {}, {}
    for case in cases:
        key = ensemble_key(case)
        groups.setdefault(key, []).append(case)
        names.setdefault(key, ensemble_name(case))
    return {names[key]: sorted(group, key=seed_of) for key, group in groups.items()}


@dataclass(frozen=True)
class EnsembleValue:
    """A DEM value over n realizations: ``mean``, its 1σ ``err`` (module docstring),
    ``n``, ``spread`` (relative 1σ of one realization beyond its time noise; None with n
    = 1), ``values`` and ``errors`` (each realization's value and block error)."""

    mean: float
    err: float
    n: int
    spread: float | None
    values: tuple
    errors: tuple


def combine(values, errors):
    """The EnsembleValue of per-realization values and their block errors (1σ).

    Parameters
    ----------
    values, errors : sequence of float

    Returns
    -------
    EnsembleValue
    """
    values, errors = np.asarray(values, float), np.asarray(errors, float)
    n = len(values)
    mean = float(values.mean())
    block = float(np.sqrt(np.mean(errors ** 2)))
    if n == 1:
        return EnsembleValue(mean, float(errors[0]), 1, None, tuple(values), tuple(errors))
    s = float(values.std(ddof=1))
    spread = float(np.sqrt(max(s ** 2 - block ** 2, 0.0)) / abs(mean)) if mean else None
    t_factor = float(student.ppf(norm.cdf(1.0), n - 1))
    return EnsembleValue(mean, t_factor * float(np.sqrt((s ** 2 + block ** 2) / n)), n, spread,
                         tuple(values), tuple(errors))


@dataclass(frozen=True)
class SpreadPoint:
    """One ensemble's measured spread: its name, x = h/hstop (None: hstop unresolved at its
    angle; such a point enters a constant model only), base ``area`` (d²), ``n``
    realizations, the relative ``spread`` and its 1σ (a sample standard deviation's,
    spread/√(2(n − 1)))."""

    name: str
    x: float | None
    area: float
    n: int
    spread: float
    spread_err: float


@dataclass(frozen=True)
class SpreadModel:
    """r(x, A) = r0 (x/REFERENCE_RATIO)^(−a) (REFERENCE_AREA/A)^(1/2): the relative 1σ
    realization spread of a quantity at h/hstop = x on a base of A d² (module docstring).

    Attributes
    ----------
    quantity : str
        The quantity it is for (e.g. "u_surface").
    r0, r0_err, a, a_err : float
        Fitted by weighted least squares in log r (weights from each point's spread_err);
        a = 0 and its error None when the points span too little x to fit a slope.
    points : tuple of SpreadPoint
    """

    quantity: str
    r0: float
    r0_err: float
    a: float
    a_err: float | None
    points: tuple

    def __call__(self, x, area=REFERENCE_AREA):
        """The relative spread at h/hstop = x (None: x unknown, the model's r0 at its
        reference ratio) and base area ``area`` (d²)."""
        ratio = 1.0 if x is None else x / REFERENCE_RATIO
        return float(self.r0 * ratio ** (-self.a) * (REFERENCE_AREA / area) ** 0.5)

    @property
    def source(self):
        """The model as a metric's spread source names it."""
        slope = f"{self.a:.2f} +- {self.a_err:.2f}" if self.a_err is not None else "0 (fixed)"
        return (f"spread model r = {self.r0:.3f} +- {self.r0_err:.3f} (h/hstop / {REFERENCE_RATIO:g})^-a, "
                f"a = {slope}, x (100 d^2 / area)^1/2, from {len(self.points)} ensembles")

    def to_dict(self):
        """The model for results: its parameters, source text and points."""
        return {"quantity": self.quantity, "r0": self.r0, "r0_err": self.r0_err, "a": self.a,
                "a_err": self.a_err, "source": self.source,
                "points": [vars(p) for p in self.points]}


def fit_spread_model(quantity, points):
    """The SpreadModel of ``quantity`` from measured ensembles' spreads (SpreadPoint), each
    brought to the reference area by (A/REFERENCE_AREA)^(1/2); None without any point.

    Parameters
    ----------
    quantity : str
    points : list of SpreadPoint
        Ensembles with n ≥ MIN_ENSEMBLE.

    Returns
    -------
    SpreadModel or None
    """
    usable = [p for p in points if p.n >= MIN_ENSEMBLE]
    if not usable:
        return None
    placed = [p for p in usable if p.x is not None]
    if len(placed) >= 3 and np.ptp(np.log([p.x for p in placed])) > 0.3:
        usable = placed   # the slope in x is fitted on the ensembles whose hstop is resolved
    floor = 1e-3      # a spread measured as 0 (within the block noise) is below 0.1 %, not 0
    r = np.array([max(p.spread, floor) * (p.area / REFERENCE_AREA) ** 0.5 for p in usable])
    log_err = np.array([1 / np.sqrt(2 * (p.n - 1)) for p in usable])   # σ(log s) ≈ σ(s)/s
    if usable is placed:
        log_x = np.log(np.array([p.x for p in usable]) / REFERENCE_RATIO)
        (slope, intercept), cov = np.polyfit(log_x, np.log(r), 1, w=1 / log_err, cov="unscaled")
        scale = max(1.0, float(np.sum(((np.log(r) - intercept - slope * log_x) / log_err) ** 2)
                               / (len(r) - 2)) ** 0.5) if len(r) > 2 else 1.0
        a, a_err = -float(slope), float(np.sqrt(cov[0, 0])) * scale
        r0, r0_err = float(np.exp(intercept)), float(np.exp(intercept) * np.sqrt(cov[1, 1]) * scale)
    else:
        weights = 1 / log_err ** 2
        log_r0 = float(np.sum(weights * np.log(r)) / weights.sum())
        a, a_err = 0.0, None
        r0, r0_err = float(np.exp(log_r0)), float(np.exp(log_r0) / np.sqrt(weights.sum()))
    return SpreadModel(quantity, r0, r0_err, a, a_err, tuple(usable))


@dataclass(frozen=True)
class RealizationValue:
    """A scored DEM value with its realization term: ``mean``, ``err`` (1σ), ``n``
    realizations, ``spread`` (the relative 1σ realization spread used: measured on the
    ensemble when n ≥ 2, else the spread model's at this case's h/hstop and base area,
    None when neither exists), ``source`` (where ``spread`` came from, the metric's
    spread_source), ``seeds``, ``values`` and ``errors`` (each realization's, the last its
    block error, 1σ; empty where the value is not a mean over realizations, as an hstop fit).

    With n = 1, err = √(e² + (spread·mean)²), e the block error; with n ≥ 2, `combine`'s."""

    mean: float
    err: float
    n: int
    spread: float | None
    source: str
    seeds: tuple
    values: tuple
    errors: tuple = ()

    def reference(self):
        """(seed, value, block error) of the one realization a harness without the
        realization axis scored: the reference seed's (cases.DEFAULT_SEED) where it is
        among the seeds, else the first; None without per-realization errors."""
        if not self.errors:
            return None
        k = self.seeds.index(DEFAULT_SEED) if DEFAULT_SEED in self.seeds else 0
        return self.seeds[k], self.values[k], self.errors[k]


NO_SPREAD = "no ensemble of this quantity is measured: block error only (understates the DEM's uncertainty)"
"""The spread source of a one-realization value without a spread model."""


def base_area(case):
    """The base's area lx · ly (d²) of a case (deck defaults 10 × 10 d)."""
    lx = float(case.parameters.get("lx", 10.0))
    return lx * float(case.parameters.get("ly", lx))


@dataclass(frozen=True)
class Realizations:
    """The realization axis as the families score it: groups their cases into ensembles,
    and gives each ensemble's value of a quantity with its realization term
    (`RealizationValue`), from the ensemble itself or from a spread model fitted on the
    family's own ensembles of n ≥ MIN_ENSEMBLE.

    Attributes
    ----------
    hstop : dict
        {θ (deg): hstop (d)} at the resolved angles (arrest_probability's fits in the
        reference box): the spread model's x = h/hstop. At another angle x is unknown and
        the model's value at its reference ratio is used (say so: it is in the source).
    fits : dict
        {θ: arrest_probability.HstopFit} of those angles: the verdict draws' hstop draws.
    """

    hstop: dict
    fits: dict = None

    @classmethod
    def of(cls, cases):
        """From the scored cases (every trial among them enters the hstop fits)."""
        from validation.campaigns.bisection import REFERENCE_BOX
        from validation.scoring import arrest_probability

        resolved = {theta: fit for (theta, box), fit in arrest_probability.fits(cases).items()
                    if box == REFERENCE_BOX and fit.resolved and fit.hstop is not None}
        return cls({theta: fit.hstop for theta, fit in resolved.items()}, resolved)

    def hstop_draws(self, n, seed):
        """{hstop metric subject ("theta22"): n draws of hstop (d)} from each resolved
        angle's profile likelihood (HstopFit.draws), seeded."""
        rng = np.random.default_rng(seed)
        return {f"theta{theta:g}": fit.draws(n, rng) for theta, fit in sorted((self.fits or {}).items())}

    def ratio(self, case):
        """x = h/hstop(θ) of a chute case (nominal h, d), None where hstop is not resolved
        or the case has no angle."""
        theta = (case.provenance.get("geometry") or {}).get("theta")
        hstop = self.hstop.get(theta)
        return case.h / hstop if hstop else None

    def values(self, quantity, groups, measure):
        """({ensemble: RealizationValue}, SpreadModel or None) of `quantity` over `groups`.

        Parameters
        ----------
        quantity : str
            Its name (the spread model's).
        groups : dict
            {ensemble name: [DemCase]} (`ensembles`).
        measure : callable
            measure(case) → (value, block error 1σ) of one realization.

        Returns
        -------
        tuple
        """
        measured = {name: [measure(c) for c in members] for name, members in groups.items()}
        points = []
        for name, members in groups.items():
            value = combine(*zip(*measured[name]))
            if value.n >= MIN_ENSEMBLE and value.spread is not None:
                points.append(SpreadPoint(name, self.ratio(members[0]),
                                          base_area(members[0]), value.n, value.spread,
                                          value.spread / np.sqrt(2 * (value.n - 1))))
        model = fit_spread_model(quantity, points)
        return {name: self._value(members, measured[name], model) for name, members in groups.items()}, model

    def _value(self, members, measured, model):
        """The RealizationValue of one ensemble (RealizationValue's rules)."""
        values, errors = zip(*measured)
        seeds = tuple(seed_of(c) for c in members)
        value = combine(values, errors)
        if value.n >= 2:
            return RealizationValue(value.mean, value.err, value.n, value.spread,
                                    f"measured on this ensemble ({value.n} realizations)", seeds, values, errors)
        if model is None:
            return RealizationValue(value.mean, value.err, 1, None, NO_SPREAD, seeds, values, errors)
        x = self.ratio(members[0])
        spread = model(x, base_area(members[0]))
        where = f"h/hstop = {x:.2g}" if x is not None else "hstop unresolved: its value at h/hstop = 2"
        return RealizationValue(value.mean, float(np.hypot(value.err, spread * value.mean)), 1, spread,
                                f"{model.source} ({where}, base {base_area(members[0]):g} d^2)", seeds, values,
                                errors)
