"""Calibration of the rheologies' homogeneous μ(I) on DEM data: the homogeneous simple
shear of the DEM material (`bulk.json`, validation.post.bulk) or, for the old sparse-base
series, the bulk of thick chute flows (away from base and surface).

Each case gives one point (I ± I_err, μ ± μ_err). Each law's homogeneous friction μ(I)
is fitted by scipy.optimize.curve_fit (trust-region reflective, within the search
bounds), with `absolute_sigma`: the errors are the DEM block errors, and the effective
variance σ² = μ_err² + (dμ/dI · I_err)² carries the error of I (dμ/dI from the previous
fit, iterated twice):
    local (Jop et al. 2006):  μ = μs + (μ2 − μs)/(I0/I + 1)             (μs, μ2, I0)
    non-local, eq. 3.9:       I/I0 = −1 + √(π/α)[e^{−(μ2−μ)}/√(μ2−μ) − …]  (μ2, I0, α)
    NGF (Kamrin & Koval 2012) homogeneous:  μ = μs + b I                  (μs, b)
NGF's length A, like the self-activated α where μ(I) does not pin it, only shows in
inhomogeneous flows. With no more points than parameters the errors are undefined.
Every point is fitted unless a range of I is asked for (`Calibration.within`: the
verdict's dependence on the calibration's range, validation.scoring.calibration_range).

How far to trust a fit (issue #29): its χ² has a p-value (scipy.stats.chi2.sf); a fit with
p < MISFIT_P is a *misfit*: the functional form misses the points beyond their errors.
Where χ²/dof > 1 the parameter covariance is scaled by χ²/dof (the Birge ratio squared),
which is the error the misfit's scatter implies if the form is right; a misfit says that
even that error is a lower bound. The covariance, so scaled, is what the model
predictions' calibration errors propagate (`Fit.sigma_points`).
A law whose fit finds no optimum on the points (curve_fit gives up: NotFitted) is left out
of the calibration's fits and named in its flags, with why; the other laws are fitted.
Units: I, μ and φ dimensionless; pressures in ρgd."""
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
from scipy.optimize import curve_fit
from scipy.stats import chi2 as chi2_distribution
from dem_inputs.engine.errors import BadInput
from dem_inputs.geometries import geometry_of

from rheo_model.law import LAWS
from rheo_model.units import PHI_UNITS
from validation.post.chute_data import bulk_point

CONTACT_KEYS = ("kn", "kt_kn", "gamman", "gammat_gamman", "mu", "contact", "damping", "poly",
                "dt", "phi")
"""Deck variables that must agree between the runs of one calibration."""

EFFECTIVE_VARIANCE_PASSES = 2
MISFIT_P = 0.01
"""A fit whose χ² has a p-value below this is a misfit (issue #29: χ²/dof = 3.9 on 9 dof
has p = 6e-5)."""


@dataclass(frozen=True)
class Fit:
    """A fitted law: ``parameters`` and their 1σ ``errors`` (None if underdetermined),
    ``chi2`` of the weighted residuals, ``dof`` = points − fitted parameters, ``mu_s`` of
    the fitted law (dimensionless), ``at_bound``: parameters that ended on the edge of the
    search range (the data do not pin them), ``fixed``: parameters held, not fitted (no
    error; e.g. a length fitted on an inhomogeneous flow).

    Attributes
    ----------
    law : str
        A key of rheo_model.law.LAWS.
    parameters, errors : dict
        {name: value} of the law's HOMOGENEOUS parameters (μs, μ2, I0, α, b: all
        dimensionless); errors for the fitted ones only.
    """

    law: str
    parameters: dict
    errors: dict | None
    chi2: float
    dof: int
    mu_s: float
    at_bound: list
    fixed: tuple = ()
    covariance: list | None = None
    """The fitted parameters' covariance (curve_fit's, absolute σ: not scaled), rows and
    columns in the order of ``fitted``; None where errors are."""
    fitted: tuple = ()
    """The names of the fitted parameters (HOMOGENEOUS order, ``fixed`` left out)."""

    @property
    def p_value(self):
        """P(χ² ≥ the fit's χ² | the form is right and the errors are), dof degrees of
        freedom; None without dof."""
        return float(chi2_distribution.sf(self.chi2, self.dof)) if self.dof > 0 else None

    @property
    def misfit(self):
        """Whether p_value < MISFIT_P."""
        return self.p_value is not None and self.p_value < MISFIT_P

    @property
    def birge_ratio(self):
        """√(χ²/dof) when above 1, else 1: the factor the parameter errors are scaled by."""
        return max(1.0, (self.chi2 / self.dof) ** 0.5) if self.dof > 0 else 1.0

    @property
    def scaled_errors(self):
        """{name: 1σ} of the fitted parameters scaled by the Birge ratio; None as errors."""
        return None if self.errors is None else {n: e * self.birge_ratio for n, e in self.errors.items()}

    def sigma_points(self):
        """The parameter sets one scaled standard deviation along each principal axis of the
        scaled covariance, both ways: [(axis, sign, {name: value})] (2 per fitted parameter),
        from which a prediction's calibration error is propagated (validation.scoring.
        uncertainty.model_errors: the half-difference of the pair, summed in quadrature over
        the axes, is the linearised error). Empty when the errors are undefined.

        Returns
        -------
        list of tuple
        """
        if self.covariance is None:
            return []
        values, vectors = np.linalg.eigh(np.asarray(self.covariance, float) * self.birge_ratio ** 2)
        points = []
        for axis, (value, vector) in enumerate(zip(values, vectors.T)):
            for sign in (1, -1):
                shifted = dict(self.parameters)
                for name, component in zip(self.fitted, vector):
                    shifted[name] += sign * np.sqrt(max(value, 0.0)) * component
                points.append((axis, sign, shifted))
        return points

    @property
    def undetermined(self):
        """Parameters the data do not pin: at the edge of the search range, or with a 1σ
        error above half the value (not 2σ from zero). A 1σ below the value alone let a
        degenerate fit through: over I = 0.15-0.4 it gave I0 = 0.15 ± 0.12 for a truth of 2."""
        loose = list(self.at_bound)
        fitted = {n: v for n, v in self.parameters.items() if n not in self.fixed and n not in loose}
        if self.errors is None:
            return loose + list(fitted)
        return loose + [n for n, v in fitted.items() if not self.errors[n] < abs(v) / 2]

    @property
    def constrained(self):
        """True when the data determine the parameters: more points than parameters and
        none undetermined."""
        return self.dof > 0 and not self.undetermined

    def rheology(self, phi=PHI_UNITS):
        """The fitted law as a rheology (rheo_model.law), its stress unit at ``phi``.

        Parameters
        ----------
        phi : float, optional
            The stress unit's φu (default PHI_UNITS).

        Returns
        -------
        rheology
            LAWS[law] with the fitted parameters (the others at their defaults).
        """
        return LAWS[self.law](**self.parameters, phi=phi)


@dataclass(frozen=True)
class Calibration:
    """The fits of every registered law (``fits``: law -> Fit; none for a law whose fit
    found no optimum, NotFitted) on the same ``points`` (dicts with I, I_err, mu, mu_err,
    phi, phi_err, and the case ``run``) from ``runs`` (paths); ``contact``: the runs'
    shared contact parameters (the material, CONTACT_KEYS); ``flags``: caveats (tuple of
    str: a law not fitted and why, parameters the points do not determine); ``i_range``:
    (low, high) of the inertial numbers the fits are made on (`within`), None for every
    point. The material's density φ(I) is interpolated over every point whatever the
    range: it is measured, not fitted."""

    points: list
    fits: dict
    runs: list
    contact: dict
    flags: tuple
    i_range: tuple | None = None

    @property
    def fitted_points(self):
        """The points the fits are made on: I within ``i_range`` (every point without one)."""
        if self.i_range is None:
            return list(self.points)
        low, high = self.i_range
        return [p for p in self.points if low <= p["I"] <= high]

    def within(self, i_range):
        """The calibration refitted on the points with low ≤ I ≤ high, ``i_range`` = (low,
        high) (dimensionless): every law's fit and the flags, on the same runs and density
        (fit_every_law: a law whose fit finds no optimum is left out, and flagged).

        Raises
        ------
        ValueError
            No more points in the range than the most parameters a law fits (one line
            naming the range and the count), or no law fits (NotFitted).
        """
        chosen = replace(self, i_range=tuple(float(v) for v in i_range))
        fits, flags = fit_every_law(chosen.fitted_points)
        return replace(chosen, fits=fits, flags=flags)

    def refit(self, law, fixed):
        """The fit of ``law`` on the same points with the parameters ``fixed`` ({name:
        value}) held, e.g. a length fitted on an inhomogeneous flow.

        Returns
        -------
        Fit

        Raises
        ------
        NotFitted
            The fit finds no optimum (fit_law).
        """
        return fit_law(law, *_columns(self.fitted_points), fixed=fixed)

    def density(self, mu=None):
        """φ/φu (φu = PHI_UNITS, the stress unit's) of the material: flowing steadily at stress
        ratio ``mu`` (φ(I) interpolated in log I at the I where the measured μ(I), made
        monotone, equals mu, clamped to the measured range), or at rest or creeping (mu None
        or below the slowest point's μ: that point's φ). The weight of a layer is φ̂ times
        the unit convention's (geometries.InclinedPlane, PlaneShearGravity).

        Parameters
        ----------
        mu : float, optional
            The stress ratio τ/P (tanθ on a chute).

        Returns
        -------
        float
            φ/φu, dimensionless.
        """
        points = self.sorted_points
        mus = np.maximum.accumulate([p["mu"] for p in points])
        log_i = np.log([p["I"] for p in points])
        if mu is None or mu < mus[0]:
            return points[0]["phi"] / PHI_UNITS
        return float(np.interp(np.interp(mu, mus, log_i), log_i, [p["phi"] for p in points])) / PHI_UNITS

    @property
    def sorted_points(self):
        """The points in increasing I."""
        return sorted(self.points, key=lambda p: p["I"])

    def homogeneous_at(self, I):
        """{mu, mu_err, phi, phi_err} of the material's homogeneous flow at inertial number
        I, interpolated in log I over the points; None outside their range.

        Parameters
        ----------
        I : float
            The inertial number.

        Returns
        -------
        dict or None
        """
        points = self.sorted_points
        log_i = np.log([p["I"] for p in points])
        if not log_i[0] <= np.log(I) <= log_i[-1]:
            return None
        return {k: float(np.interp(np.log(I), log_i, [p[k] for p in points]))
                for k in ("mu", "mu_err", "phi", "phi_err")}

    @property
    def fitted_on(self):
        """The runs whose points entered the fits."""
        return [p["run"] for p in self.fitted_points]

    def to_dict(self):
        """The calibration for calibration.json: points, per law the Fit's fields with
        ``undetermined`` and ``constrained``, runs, contact and flags.

        Returns
        -------
        dict
        """
        return {"points": self.points,
                "laws": {law: asdict(fit) | {"undetermined": fit.undetermined, "constrained": fit.constrained,
                                             "p_value": fit.p_value, "misfit": fit.misfit,
                                             "birge_ratio": fit.birge_ratio, "scaled_errors": fit.scaled_errors}
                         for law, fit in self.fits.items()},
                "runs": self.runs, "contact": self.contact, "flags": list(self.flags),
                "i_range": self.i_range}


def _case_folder(source):
    """`source` as a Path, once it is a folder holding provenance.json (load_run's Raises)."""
    source = Path(source)
    if source.is_file():
        folder = (f": give its folder, {source.parent}" if (source.parent / "provenance.json").is_file()
                  else "")
        raise BadInput(f"{source}: a file, not a case folder (a run directory or processed case, "
                       f"holding provenance.json){folder}")
    if not (source / "provenance.json").exists():
        raise FileNotFoundError(f"{source}: no provenance.json (not a run or processed case)")
    return source


def load_run(source):
    """(provenance, data) of a processed case folder or a run directory: a simple-shear
    case's bulk.json (None if it has none), or a chute's depth profile (profile.json, or
    profiled here from a run's dump).

    Parameters
    ----------
    source : str or pathlib.Path

    Returns
    -------
    provenance : dict
    data : dict or None
        bulk.json (read_bulk_point) or a DepthProfile's fields (z in d, u in √(gd),
        stresses in ρgd).

    Raises
    ------
    BadInput
        ``source`` is a file (a case's bulk.json given for its folder).
    FileNotFoundError
        No provenance.json in ``source``.
    ValueError
        A provenance.json, profile.json or bulk.json that is not a JSON object (the file
        named), a provenance without deck or parameters, a bulk.json out of range, or a
        chute run to profile that did not finish steady.
    """
    from validation.post.dumps import read_json_object, read_provenance

    source = _case_folder(source)
    provenance = read_provenance(source / "provenance.json")
    if not isinstance(provenance.get("parameters"), dict) or "deck" not in provenance:
        raise ValueError(f"{source}/provenance.json: no deck or parameters: not a DEM run's provenance")
    if geometry_of(provenance["deck"]).homogeneous:
        bulk = source / "bulk.json"
        return provenance, read_bulk_point(bulk) if bulk.exists() else None
    if (source / "profile.json").exists():
        return provenance, read_json_object(source / "profile.json", "profile")
    steady = provenance.get("steady") or {}
    if provenance.get("status") != "finished" or not steady.get("reached"):
        raise ValueError(f"{source}: status {provenance.get('status')}, steady {steady.get('reached')}: "
                         "only steady flowing runs calibrate")
    from validation.post.profiles import profile_run

    return provenance, profile_run(source).to_dict()


POINT_RANGES = {"I": (0.0, False), "I_err": (0.0, True), "mu": (0.0, False), "mu_err": (0.0, False),
                "phi": (0.0, False), "phi_err": (0.0, True)}
"""bulk.json fields a calibration point needs: (lower bound, bound allowed); each finite."""


def read_bulk_point(path):
    """A simple-shear bulk.json as a dict, each field a calibration point needs
    (POINT_RANGES) checked finite and in range: ValueError naming the file and the field.

    Parameters
    ----------
    path : str or pathlib.Path

    Returns
    -------
    dict
        The whole bulk.json (I, μ, φ dimensionless; pressure in ρgd).

    Raises
    ------
    ValueError
        Not a JSON object, or a field of POINT_RANGES missing, not finite or out of range.
    """
    from validation.post.dumps import read_json_object

    path = Path(path)
    bulk = read_json_object(path, "bulk")
    missing = [key for key in POINT_RANGES if key not in bulk]
    if missing:
        raise ValueError(f"{path}: no {', '.join(missing)} (a calibration point needs "
                         f"{', '.join(POINT_RANGES)}): not a bulk.json of `rheo dem run simple-shear`?")
    for key, (low, closed) in POINT_RANGES.items():
        value = bulk.get(key)
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not (number and np.isfinite(value) and (value >= low if closed else value > low)):
            raise ValueError(f"{path}: {key} = {value!r} is outside the allowed range: a finite "
                             f"number {'>=' if closed else '>'} {low:g}")
    return bulk


def _calibrates(geometry):
    """A geometry whose runs give μ(I) points: a homogeneous shear's bulk, or the bulk of a
    layer tilted by an angle (μ = tan θ)."""
    return geometry.homogeneous or bool(geometry.angle)


def check_matching(runs):
    """The shared contact parameters of `runs`; ValueError unless they are all chute runs
    or all simple-shear runs (one deck), no run given twice (as the same folder, however
    its path is written: `case`, `case/`, `./case`), with the same contact parameters.

    Parameters
    ----------
    runs : list of (str, (dict, dict or None))
        (path, (provenance, data)) per run, as `load_run` gives them.

    Returns
    -------
    dict
        {key of CONTACT_KEYS: the first run's value}.

    Raises
    ------
    ValueError
    """
    kinds = {provenance["deck"] for _, (provenance, _) in runs}
    if len(kinds) > 1 or not all(_calibrates(geometry_of(deck)) for deck in kinds):
        raise ValueError(f"calibration takes simple-shear cases or chute runs, one kind at a "
                         f"time; got {', '.join(sorted(kinds))}")
    given = {}  # folder -> the path it was first given as
    for path, _ in runs:
        folder = Path(path).resolve()
        if folder in given:
            raise ValueError(f"the same run is given more than once ({given[folder]} and {path}): "
                             "each case is one point")
        given[folder] = path
    reference_path, (reference, _) = runs[0]
    for path, (provenance, _) in runs[1:]:
        for key in CONTACT_KEYS:
            a, b = reference["parameters"].get(key), provenance["parameters"].get(key)
            if a != b:
                raise ValueError(f"mismatched runs: {key} = {a} in {reference_path} but {b} in {path}")
    return {key: reference["parameters"].get(key) for key in CONTACT_KEYS}


def _friction(law, I, *values):
    """μ(I) of ``law`` with the fitted ``values`` (large where they leave its range)."""
    try:
        return LAWS[law](**dict(zip(LAWS[law].HOMOGENEOUS, values))).friction(I)
    except ValueError:  # parameters outside the law's range
        return np.full_like(np.asarray(I, float), 1e3)


def _slope(law, I, values):
    """dμ/dI at the points, by a relative central difference."""
    step = 1e-3 * I
    return (_friction(law, I + step, *values) - _friction(law, I - step, *values)) / (2 * step)


class NotFitted(BadInput):
    """A law's μ(I) fit that found no optimum on the points (fit_law): the message names the
    law, its parameters, the points' count and range of I, and what to do."""


def _not_fitted(law, names, I, err):
    """The NotFitted of `law`'s fit of `names` on the points at inertial numbers `I`, from
    curve_fit's RuntimeError `err` (its reason kept)."""
    why = str(err).removeprefix("Optimal parameters not found: ").rstrip(".")
    return NotFitted(f"{law}: mu(I) not fitted: curve_fit found no optimum of its {', '.join(names)} "
                     f"on {len(I)} points (I = {np.min(I):.3g}-{np.max(I):.3g}; {why[:1].lower() + why[1:]}): "
                     "add cases over a wider range of I")


def fit_law(law, I, I_err, mu, mu_err, fixed=None):
    """Fit of ``law`` (a key of rheo_model.law.LAWS) to points (I ± I_err, μ ± μ_err): its
    HOMOGENEOUS parameters, from their defaults, within their search ranges, by curve_fit
    with absolute sigma and the effective variance of the errors of I; the parameters in
    ``fixed`` ({name: value}) are held and carry no error.

    Parameters
    ----------
    law : str
    I, I_err, mu, mu_err : numpy.ndarray
        One value per point, dimensionless (errors 1σ; mu_err > 0).
    fixed : dict, optional

    Returns
    -------
    Fit
        errors None when dof ≤ 0 or the covariance is not finite.

    Raises
    ------
    NotFitted
        curve_fit found no optimum (its evaluation limit reached): `_not_fitted`.
    """
    fixed, cls = fixed or {}, LAWS[law]
    all_names = cls.HOMOGENEOUS
    names = [n for n in all_names if n not in fixed]
    start = [cls.default(n) for n in names]
    bounds = ([cls.search_range(n)[0] for n in names], [cls.search_range(n)[1] for n in names])

    def full(values):  # every fitted parameter of the law, in HOMOGENEOUS order
        return [fixed[n] if n in fixed else values[names.index(n)] for n in all_names]

    values, sigma = np.array(start, float), np.asarray(mu_err, float)
    for _ in range(EFFECTIVE_VARIANCE_PASSES):
        try:
            values, covariance = curve_fit(lambda x, *p: _friction(law, x, *full(p)), I, mu, p0=values,
                                           sigma=sigma, absolute_sigma=True, bounds=bounds)
        except RuntimeError as err:  # scipy's "Optimal parameters not found: <why>"
            raise _not_fitted(law, names, I, err) from None
        sigma = np.hypot(mu_err, _slope(law, I, full(values)) * I_err)
    residuals = (mu - _friction(law, I, *full(values))) / sigma
    dof = len(I) - len(names)
    errors = (dict(zip(names, np.sqrt(np.diag(covariance)).tolist()))
              if dof > 0 and np.all(np.isfinite(covariance)) else None)
    parameters = dict(zip(all_names, [float(v) for v in full(values)]))
    at_bound = [n for n, v, lo, hi in zip(names, values, *bounds)
                if np.isclose(v, lo, rtol=1e-6) or np.isclose(v, hi, rtol=1e-6)]
    return Fit(law, parameters, errors, float(np.sum(residuals ** 2)), dof,
               float(cls(**parameters).mu_s), at_bound, tuple(fixed),
               covariance.tolist() if errors is not None else None, tuple(names))


def _columns(points):
    return tuple(np.array([p[k] for p in points]) for k in ("I", "I_err", "mu", "mu_err"))


def _point(path, provenance, data):
    """(I, I_err, μ, μ_err, φ) of a processed simple-shear case (bulk.json) or a chute's bulk."""
    if geometry_of(provenance["deck"]).homogeneous:
        return {k: data[k] for k in ("I", "I_err", "mu", "mu_err", "phi", "phi_err", "pressure")}
    return asdict(bulk_point(data, provenance["geometry"]["theta"]))


def calibrate(sources):
    """Calibration of every registered law on the simple-shear cases or on the chute runs (or
    processed chute cases) ``sources`` (one kind per calibration).

    Parameters
    ----------
    sources : list of str or pathlib.Path
        Processed case folders or run directories.

    Returns
    -------
    Calibration

    Raises
    ------
    ValueError
        No more runs than the most parameters a law fits, mismatched runs
        (check_matching), or a run that is not a steady flow (a simple shear without bulk).
    """
    runs = [(str(s), load_run(s)) for s in sources]
    _enough(len(runs), "run(s) to calibrate on")
    contact = check_matching(runs)
    points = []
    for path, (provenance, data) in runs:
        usable = provenance["status"] == "finished" and (
            provenance["steady"]["reached"] if geometry_of(provenance["deck"]).angle else data is not None)
        if not usable:
            raise ValueError(f"{path}: status {provenance['status']}, steady "
                             f"{provenance['steady']['reached']}: only steady flowing runs calibrate")
        points.append({**_point(path, provenance, data), "run": path})
    fits, flags = fit_every_law(points)
    return Calibration(points, fits, [path for path, _ in runs], contact, flags)


def minimum_points():
    """The fewest calibration points (cases) a calibration takes: one more than the most
    homogeneous parameters a registered law fits (3 for the built-in laws: 4), so that
    every fit has a degree of freedom left for its errors."""
    return max(len(cls.HOMOGENEOUS) for cls in LAWS.values()) + 1


def _enough(count, what):
    """Raise ValueError unless ``count`` points reach `minimum_points`."""
    least = minimum_points()
    if count < least:
        raise ValueError(f"{count} {what}: at least {least} are needed (the laws fit up to "
                         f"{least - 1} parameters, and errors need more points than that)")


def fit_every_law(points):
    """({law: Fit}, flags) of every registered law on ``points``; a law whose fit finds no
    optimum (NotFitted) has no Fit, and a flag says why; the other flags name the
    parameters the points do not determine.

    Raises
    ------
    ValueError
        Too few points (`_enough`).
    NotFitted
        No law fits (each one's reason, in one line).
    """
    _enough(len(points), "point(s) to fit")
    fits, not_fitted = {}, []
    for law in LAWS:
        try:
            fits[law] = fit_law(law, *_columns(points))
        except NotFitted as err:
            not_fitted.append(str(err))
    if not fits:
        raise NotFitted("; ".join(not_fitted))
    flags = tuple(not_fitted) + tuple(
        f"{law}: {name} = {fit.parameters[name]:.4g} "
        + ("ended at its search bound" if name in fit.at_bound else "has a 1 sigma error above half its value")
        + ": the points do not determine it" for law, fit in fits.items() for name in fit.undetermined)
    return fits, flags


def chute_bulks_against_homogeneous(calibration, cases):
    """For each steady chute of `cases` (DemCase) with a bulk
    (chute_data.bulk_point) at an I the calibration covers: {name, theta, h, and the bulk's
    I, mu, phi with errors, and mu_hom, phi_hom (with errors): the homogeneous flow's at
    the bulk's I}. A chute whose bulk mu exceeds mu_hom while its phi matches phi_hom flows
    with more friction at the same I and phi than the simple shear (fig. 4's mu(I) is then
    not the chute's). θ in degrees, h in d.

    Returns
    -------
    list of dict
    """
    rows = []
    for case in cases:
        if not geometry_of(case.deck).angle or case.profile is None:
            continue
        try:
            point = bulk_point(case.profile, case.theta)
        except ValueError:  # too thin for a bulk
            continue
        rows.append(against_homogeneous(calibration, case.name, asdict(point)))
    return [row for row in rows if row is not None]


def against_homogeneous(calibration, name, values):
    """`values` (with I) and the calibration's homogeneous mu and phi at that I (mu_hom,
    mu_hom_err, phi_hom, phi_hom_err), as one row named `name`; None outside its I range.

    Parameters
    ----------
    calibration : Calibration
    name : str
    values : dict
        A point's fields, I among them.

    Returns
    -------
    dict or None
    """
    hom = calibration.homogeneous_at(values["I"])
    if hom is None:
        return None
    return {"name": name, **values, "mu_hom": hom["mu"], "mu_hom_err": hom["mu_err"],
            "phi_hom": hom["phi"], "phi_hom_err": hom["phi_err"]}
