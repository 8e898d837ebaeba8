"""Which laws, with which parameters, are scored on which DEM cases: the calibration of
the DEM material, the scored series, and the paper's and calibrated law sets.

- A law is used *calibrated* when the homogeneous μ(I) of the DEM material determines its
  parameters (calibration.Fit.constrained) and a length the homogeneous flow leaves free
  (NGF's A) has been fitted on the held-out observable; otherwise it is scored with the
  paper's (glass-bead) parameters, and calibration.json says why.
- A calibration applies only to DEM cases of its own material (calibration.CONTACT_KEYS:
  contact law, polydispersity, time step): the scored cases are one series (one material,
  one base), never a mix.
- The held-out observable (HELD_OUT) is left out of every score: it fitted a parameter.
  Its DEM side (the stopping-height family's evidence) is handed in, read once."""
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
from scipy.optimize import brentq

from dem_inputs.geometries import geometry_of
from rheo_model.law import LAWS as RHEOLOGIES
from rheo_model.thresholds import stopping_height
from validation.campaigns import convergence
from validation.scoring.calibration import (CONTACT_KEYS, MISFIT_P, calibrate, chute_bulks_against_homogeneous,
                                           minimum_points)
from validation.scoring.calibration_range import TESTS, RangeCalibration, tests_i_range
from validation.scoring.families.hstop import hstop_metric_name

HELD_OUT = "hstop"
"""The observable every law's free length is fitted on: the DEM stopping height at the
resolved angle with the narrowest 68 % interval (metric hstop/theta<angle>), the same for
every law."""

LENGTH_SCAN = 16
"""Trial lengths, evenly in log over the search range, between which held_out_fit looks
for the roots of hstop(length) − DEM hstop."""


def paper_rheologies():
    """Every registered law with its paper (glass-bead) defaults.

    Returns
    -------
    dict
        {law: rheology}.
    """
    return {law: cls() for law, cls in RHEOLOGIES.items()}


def material(provenance):
    """The material of a case: its contact parameters (calibration.CONTACT_KEYS).

    Parameters
    ----------
    provenance : dict

    Returns
    -------
    tuple of (str, object)
        (key, value) pairs in CONTACT_KEYS order (None where not recorded): hashable.
    """
    return tuple((k, provenance["parameters"].get(k)) for k in CONTACT_KEYS)


def base_name(provenance):
    """The base of a chute or plate case: its recorded name, or 'sparse' for the runs made
    before bases were named.

    Parameters
    ----------
    provenance : dict

    Returns
    -------
    str
    """
    return (provenance.get("base") or {}).get("name") or provenance["parameters"].get("base", "sparse")


def series(cases, calibration):
    """(cases to score, label): the chute and plate cases of the calibration's material
    (one base) when they hold a steady flowing case (_scorable), else those of the largest
    series (material, base) with a note that the calibration does not apply.

    Parameters
    ----------
    cases : list of DemCase
        Cases of decks without a profile (the simple shear) are never scored.
    calibration : Calibration or None

    Returns
    -------
    cases : list of DemCase
    label : str
        "the calibration's material on the <base> base", "the <base>-base series (n
        cases)", or "no chute or plate case".
    """
    scored = [case for case in cases if geometry_of(case.deck).profile is not None]
    groups = {}
    for case in scored:
        groups.setdefault((material(case.provenance), base_name(case.provenance)), []).append(case)
    if not groups:
        return [], "no chute or plate case"
    if calibration is not None:
        own = {key: group for key, group in groups.items()
               if dict(key[0]) == {k: v for k, v in calibration.contact.items()} and _scorable(group)}
        if own:
            key = max(own, key=lambda k: len(own[k]))
            return own[key], f"the calibration's material on the {key[1]} base"
    key = max(groups, key=lambda k: len(groups[k]))
    return groups[key], f"the {key[1]}-base series ({len(groups[key])} cases)"


def _scorable(group):
    """Whether a series holds a steady flowing case (a profile or band to score; arrest
    brackets alone need one too, on their flowing side, to be more than a bound)."""
    return any(case.status == "finished" and case.steady_reached for case in group)


def held_out_target(fits, density):
    """(θ, the law's hstop, the DEM's hstop) the free length is fitted on: of the resolved
    DEM fits (families.hstop.reference_fits; an unresolved one is not scored, so it fits
    nothing either), the one with the narrowest 68 % interval, ties to the smaller angle;
    None without one. The law's hstop is the geometric thickness holding the fit's nominal
    hstop at the layer's density: nominal hstop / density(tanθ) (the stopping-height
    family's thickness convention).

    Parameters
    ----------
    fits : dict
        {θ (deg): HstopFit}.
    density : callable
        density(tanθ) = φ/φu of the material's layers (Calibration.density).

    Returns
    -------
    tuple of float or None
        θ in degrees, hstop in d (geometric), and the DEM's nominal hstop in d.
    """
    resolved = [fit for fit in fits.values() if fit.resolved]
    if not resolved:
        return None
    fit = min(resolved, key=lambda f: (f.error, f.theta))
    return fit.theta, fit.hstop / density(np.tan(np.radians(fit.theta))), fit.hstop


def held_out_fit(law, fit, calibration, target):
    """(Fit, rheology) of `law` with its free length (the law's FREE_LENGTH, within its
    search range) set so that its stopping
    height at target = (theta, hstop) is the DEM's. A length that enters μ(I) (α) is held
    at each trial value while the other parameters are refitted on μ(I), so that the root
    satisfies both; hstop(α) then need not be monotonic (for the paper's law at 24° it has
    a minimum near α = 5), so the range is scanned (LENGTH_SCAN) and, of several roots,
    the one whose μ(I) fit has the smallest χ² is kept. ValueError if there is none.

    Parameters
    ----------
    law : str
    fit : Fit
        The law's fit on μ(I).
    calibration : Calibration
    target : tuple of float
        (θ in degrees, the law's geometric hstop in d), held_out_target's first two.

    Returns
    -------
    tuple of (Fit, rheology)
    """
    name = RHEOLOGIES[law].FREE_LENGTH
    low, high = RHEOLOGIES[law].search_range(name)
    theta, hstop = target[:2]
    fit_at = (lru_cache(lambda value: calibration.refit(law, {name: value})) if name in fit.parameters
              else (lambda value: fit))
    build = lambda value: replace(fit_at(value).rheology(), **{name: value})
    # no flow at all (hstop = inf) counts as a stopping height beyond any DEM one
    gap = lambda value: min(float(stopping_height(theta, build(value)).hstop[0]), 1e3) - hstop
    grid = np.geomspace(low, high, LENGTH_SCAN)
    gaps = [gap(value) for value in grid]
    roots = [brentq(gap, a, b, xtol=1e-4) for a, b, ga, gb in zip(grid, grid[1:], gaps, gaps[1:])
             if np.sign(ga) != np.sign(gb)]
    if not roots:
        raise ValueError(f"{law}: no {name} in [{low}, {high}] gives hstop = {hstop:g} d at "
                         f"{theta:g} deg (the model's hstop spans {min(gaps) + hstop:.3g}-"
                         f"{max(gaps) + hstop:.3g} d there)")
    value = min(roots, key=lambda root: fit_at(root).chi2)
    return fit_at(value), build(value)


def laws_used(calibration, hstop_fits):
    """({law: rheology} calibrated where possible, {law: record for calibration.json},
    {law: the Fit behind each used rheology}: its sigma points carry the calibration's
    uncertainty into the predictions).

    record: used, parameters, errors (1σ), fitted_on (the runs' paths), held_out (metric
    names), mu_s, chi2, dof, undetermined, why (when not used), and where they apply
    fit_quality, length_from_mu_I and free_length. ``calibration``: a Calibration or None
    (no laws, no records); ``hstop_fits``: the scored series' DEM P(arrest | h) fits
    ({θ: HstopFit}, families.hstop.reference_fits)."""
    used, records, fits = {}, {}, {}
    target = held_out_target(hstop_fits, calibration.density) if calibration else None
    for law, fit in (calibration.fits.items() if calibration else []):
        length = RHEOLOGIES[law].FREE_LENGTH
        needs_length = length is not None and (length not in fit.parameters or length in fit.undetermined)
        held = needs_length and target is not None and set(fit.undetermined) <= {length}
        try:
            fit, rheology = held_out_fit(law, fit, calibration, target) if held else (fit, fit.rheology())
        except ValueError as err:
            records[law] = {**_record(fit, calibration), "why": str(err)}
            continue
        records[law] = record = _record(fit, calibration)
        if length is not None and length in fit.parameters:
            record["length_from_mu_I"] = not needs_length
        if held:
            record["parameters"] = {**fit.parameters, length: getattr(rheology, length)}
            record["held_out"] = [hstop_metric_name(target[0])]
            record["free_length"] = {"parameter": length, "observable": record["held_out"][0],
                                     "dem_hstop": target[2], "model_hstop": target[1]}
        if not fit.constrained:
            record["why"] = f"mu(I) does not determine {', '.join(fit.undetermined) or 'it'} (dof {fit.dof})"
        elif needs_length and not held:
            record["why"] = (f"its length {length} needs the held-out {HELD_OUT}, and the "
                             "scored series has no resolved P(arrest | h) fit")
        else:
            used[law], fits[law] = rheology, fit
            record["used"] = True
    return used, records, fits


def _record(fit, calibration):
    """calibration.json's entry for a fit (not yet used; laws_used completes it)."""
    record = {"used": False, "parameters": fit.parameters, "errors": fit.errors,
              "scaled_errors": fit.scaled_errors, "birge_ratio": fit.birge_ratio,
              "fitted_on": calibration.fitted_on, "held_out": [], "mu_s": fit.mu_s,
              "chi2": fit.chi2, "dof": fit.dof, "p_value": fit.p_value, "misfit": fit.misfit,
              "undetermined": fit.undetermined}
    if fit.misfit:
        record["fit_quality"] = (f"misfit: p = {fit.p_value:.2g} < {MISFIT_P:g} (chi2/dof = "
                                 f"{fit.chi2 / fit.dof:.3g} on {fit.dof} dof): the law's homogeneous mu(I) "
                                 "misses the DEM points beyond their error bars; its parameter errors "
                                 f"are scaled by the Birge ratio {fit.birge_ratio:.2f} (scaled_errors)")
    return record


RIGID_LIMIT = 5e3
"""Smallest stiffness number kn/(P d) of a simple-shear case that calibrates: the chute and
plate flows run at 1e4 and above; a softer packing is denser (seen: phi 0.597 at 1e3 against
0.590 at 1e4, I = 0.014)."""
CALIBRATION_MIN_H = 10.0
"""Thinnest chute run (nominal h, d) whose bulk enters the calibration."""


def calibration_sources(cases):
    """The cases the laws are calibrated on: the simple-shear ladder (validation.campaigns.convergence:
    every numerical knob at the deck's converged default; the other cases are convergence
    rows) with a bulk result at its p0 (pressure_reached) in the rigid-grain limit
    (kn/(P d) >= RIGID_LIMIT), or, without any, the steady flowing chute runs of nominal
    h ≥ CALIBRATION_MIN_H (their bulk).

    Parameters
    ----------
    cases : list of DemCase
        validation.scoring.pipeline.load_cases's (each with its folder).

    Returns
    -------
    list of pathlib.Path
        The cases' folders.
    """
    simple = [case for case in cases if case.bulk is not None
              and case.bulk.get("stiffness", math.inf) >= RIGID_LIMIT and case.bulk.get("pressure_reached", True)
              and not convergence.varied_knobs(case.parameters)]
    if simple:
        return [case.folder for case in simple]
    return [case.folder for case in cases
            if geometry_of(case.deck).angle and case.status == "finished" and case.profile is not None
            and case.steady_reached and case.h >= CALIBRATION_MIN_H]


def calibrate_material(cases):
    """(Calibration or None, note): every law's μ(I) fitted on calibration_sources(cases)
    (validation.scoring.calibration.calibrate), or why there is none.

    Parameters
    ----------
    cases : list of DemCase

    Returns
    -------
    tuple
    """
    sources = calibration_sources(cases)
    if len(sources) < minimum_points():
        return None, f"only {len(sources)} calibration case(s): at least {minimum_points()} are needed"
    try:
        calibration = calibrate(sources)
        return calibration, f"fitted on {len(calibration.points)} of {len(sources)} cases"
    except ValueError as err:
        return None, f"calibration failed: {err}"


@dataclass(frozen=True)
class LawSets:
    """The laws the families score, with which parameters (law_sets)."""

    paper: dict
    """{law: rheology} with the paper's parameters."""
    calibrated: dict
    """{law: rheology} calibrated on the DEM material, for the laws where it is used."""
    rheologies: dict
    """{law: rheology}: calibrated where used, else the paper's."""
    records: dict
    """{law: calibration record} for calibration.json (used, why, held_out, ...)."""
    held_out: list
    """Names of the metrics that fitted a parameter (not counted)."""
    calibration: object
    """The Calibration, or None."""
    note: str
    """Which parameters are used, and on what series."""
    density: Callable
    """density(μ) = φ/φu of the material's layers at stress ratio μ (1 off its material)."""
    sigma_points: dict
    """{law: [(axis, sign, rheology)]} of each calibrated law: its rheology one scaled σ
    along each principal axis of its fit's covariance (`sigma_rheologies`)."""
    tests_range: object = None
    """calibration_range.RangeCalibration: every law calibrated again on the tests' range
    of I (`tests_range_sets`), or None (no calibration, or no chute bulk to set a range)."""


def sigma_rheologies(fit, rheology):
    """[(axis, sign, rheology)] at the fit's sigma points (calibration.Fit.sigma_points):
    the used `rheology` with its fitted parameters shifted, everything else (a held-out
    length, φu) as used; empty where the fit has no errors.

    Parameters
    ----------
    fit : calibration.Fit
    rheology : rheology
        The law as scored with the calibrated parameters.

    Returns
    -------
    list of tuple
    """
    return [(axis, sign, replace(rheology, **{name: point[name] for name in fit.fitted}))
            for axis, sign, point in fit.sigma_points()]


def law_sets(calibration, why, series_note, held_out_evidence):
    """The LawSets: the paper's, and the calibrated where the calibration applies to the
    scored series (its own material) and determines the law.

    Parameters
    ----------
    calibration : Calibration or None
    why : str
        calibrate_material's note.
    series_note : str
        series' label of the scored series.
    held_out_evidence : dict
        The DEM evidence of the HELD_OUT family on the scored series (families.hstop.
        reference_fits: {θ: HstopFit}), or None.

    Returns
    -------
    LawSets
    """
    paper = paper_rheologies()
    own_material = calibration is not None and series_note.startswith("the calibration's")
    if own_material:
        calibrated, records, fits = laws_used(calibration, held_out_evidence or {})
    else:
        calibrated, fits, records = {}, {}, laws_used(calibration, {})[1] if calibration else {}
        for record in records.values():
            record.update(used=False, why=f"not applied: the scored cases are {series_note}, "
                                          "not the calibration's material")
    rheologies = {law: calibrated.get(law, r) for law, r in paper.items()}
    loose = {law: r.get("why") for law, r in records.items() if not r["used"]}
    if calibrated:
        note = (f"calibrated on the DEM material ({why}): {', '.join(calibrated)}"
                + "".join(f"; {law} NOT calibrated, its paper parameters are used: {text}" for law, text in loose.items())
                + f"; scored on {series_note}; every law is also scored with its paper parameters")
    else:
        reasons = "".join(f"; {law}: {text}" for law, text in loose.items())
        note = (f"NOT calibrated ({why}{reasons}): every law is scored with its "
                f"paper parameters only; scored on {series_note}")
    held_out = sorted({name for r in records.values() if r["used"] for name in r["held_out"]})
    density = calibration.density if own_material else (lambda mu=None: 1.0)
    return LawSets(paper=paper, calibrated=calibrated, rheologies=rheologies, records=records,
                   held_out=held_out, calibration=calibration, note=note, density=density,
                   sigma_points={law: sigma_rheologies(fits[law], r) for law, r in calibrated.items()})


def tests_range_sets(laws, series, series_note, held_out_evidence):
    """The RangeCalibration of the tests' range of I (calibration_range.tests_i_range of the
    scored `series`' chute bulks): the LawSets of every law calibrated again on the points
    in it (Calibration.within) with the same series and held-out evidence, or why there are
    none (too few points); None without a calibration or without a bulk.

    Parameters
    ----------
    laws : LawSets
        The whole ladder's.
    series : list of DemCase
        The scored series.
    series_note, held_out_evidence
        As law_sets'.

    Returns
    -------
    calibration_range.RangeCalibration or None
    """
    calibration = laws.calibration
    if not laws.calibrated:
        return None
    i_range = tests_i_range(calibration.points, chute_bulks_against_homogeneous(calibration, series))
    if i_range is None:
        return None
    try:
        narrow = calibration.within(i_range)
    except ValueError as err:
        return RangeCalibration(TESTS, i_range, None, str(err))
    note = f"fitted on {len(narrow.fitted_points)} points with I in [{i_range[0]:.2g}, {i_range[1]:.2g}]"
    return RangeCalibration(TESTS, i_range, law_sets(narrow, note, series_note, held_out_evidence))
