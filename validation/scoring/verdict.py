"""The verdict: which laws, with which parameters, are scored on which DEM cases, and the
per-law, per-test summary that ranks them.

- A law is used *calibrated* when the homogeneous μ(I) of the DEM material determines its
  parameters (calibration.Fit.constrained) and a length the homogeneous flow leaves free
  (NGF's A) has been fitted on the held-out observable; otherwise it is scored with the
  paper's (glass-bead) parameters, and calibration.json says why.
- A calibration applies only to DEM cases of its own material (calibration.CONTACT_KEYS:
  contact law, polydispersity, time step): the scored cases are one series (one material,
  one base), never a mix.
- The held-out observable (HELD_OUT) is left out of every score: it fitted a parameter.
- Summary per law and test (the metric's family, FAMILIES: concave, flow, flowrule, hstop,
  shear): passed over scored, and χ²/dof = mean of ((model − DEM)/DEM error)² over the
  scored metrics with a value and an error (trend metrics count in passed/scored only)."""
import math
from dataclasses import replace
from functools import lru_cache

import numpy as np
from scipy.optimize import brentq
from dem_inputs.geometries import geometry_of

from rheo_model.law import LAWS as RHEOLOGIES
from rheo_model.thresholds import stopping_height
from validation.scoring.calibration import CONTACT_KEYS
from validation.scoring.comparison import hstop_metric_name

HELD_OUT = "hstop"
"""The observable every law's free length is fitted on: the DEM stopping height at the
angle with the tightest arrest bracket (metric hstop/theta<angle>), the same for every law."""
POOR_FIT = 5.0
"""chi2/dof of a μ(I) fit above which the record says the law does not describe the
material (the 99.9 % point of chi2/dof is below 4.7 for 3 or more dof)."""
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


def hstop_bracket(hstop_rows):
    """(theta, DEM hstop) of the tightest arrest bracket (comparison.hstop_test rows), or
    None without one; ties go to the smaller angle.

    Parameters
    ----------
    hstop_rows : list of dict

    Returns
    -------
    tuple of float or None
        θ in degrees, hstop (the bracket's midpoint) in d.
    """
    if not hstop_rows:
        return None
    row = min(hstop_rows, key=lambda r: (abs(r["flowing_h"] - r["arrested_h"]), r["theta"]))
    return row["theta"], 0.5 * (row["flowing_h"] + row["arrested_h"])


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
        (θ in degrees, DEM hstop in d), hstop_bracket's.

    Returns
    -------
    tuple of (Fit, rheology)
    """
    name = RHEOLOGIES[law].FREE_LENGTH
    low, high = RHEOLOGIES[law].search_range(name)
    theta, hstop = target
    fit_at = (lru_cache(lambda value: calibration.refit(law, {name: value})) if name in fit.parameters
              else (lambda value: fit))
    build = lambda value: replace(fit_at(value).rheology(), **{name: value})
    # no flow at all (hstop = inf) counts as a stopping height beyond any bracket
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


def laws_used(calibration, hstop_rows):
    """({law: rheology} calibrated where possible, {law: record for calibration.json}).

    record: used, parameters, errors (1σ), fitted_on (the runs' paths), held_out (metric
    names), mu_s, chi2, dof, undetermined, why (when not used), and where they apply
    fit_quality, length_from_mu_I and free_length. ``calibration``: a Calibration or None
    (no laws, no records); ``hstop_rows``: comparison.hstop_test's rows of the scored series."""
    used, records = {}, {}
    target = hstop_bracket(hstop_rows)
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
                                     "dem_hstop": target[1]}
        if not fit.constrained:
            record["why"] = f"mu(I) does not determine {', '.join(fit.undetermined) or 'it'} (dof {fit.dof})"
        elif needs_length and not held:
            record["why"] = (f"its length {length} needs the held-out {HELD_OUT} bracket, and the "
                             "scored series has none")
        else:
            used[law] = rheology
            record["used"] = True
    return used, records


def _record(fit, calibration):
    """calibration.json's entry for a fit (not yet used; laws_used completes it)."""
    record = {"used": False, "parameters": fit.parameters, "errors": fit.errors,
              "fitted_on": calibration.fitted_on, "held_out": [], "mu_s": fit.mu_s,
              "chi2": fit.chi2, "dof": fit.dof, "undetermined": fit.undetermined}
    if fit.dof > 0 and fit.chi2 / fit.dof > POOR_FIT:
        record["fit_quality"] = (f"poor: chi2/dof = {fit.chi2 / fit.dof:.3g} > {POOR_FIT:g}: the law's "
                                 "homogeneous mu(I) misses the DEM points beyond their error bars")
    return record


def summarize(metrics):
    """{parameters label: {law: {test: {passed, scored, chi2_dof, n_chi2}}}} of metric dicts,
    leaving out held-out metrics.

    Parameters
    ----------
    metrics : list of dict
        Metric dicts with ``parameters`` and ``held_out`` (`mark`).

    Returns
    -------
    dict
        chi2_dof None where no metric had a value and an error.
    """
    out = {}
    for m in metrics:
        if m["held_out"]:
            continue
        cell = out.setdefault(m["parameters"], {}).setdefault(m["law"], {}).setdefault(
            m["family"], {"passed": 0, "scored": 0, "chi2": 0.0, "n_chi2": 0})
        cell["scored"] += 1
        cell["passed"] += bool(m["passed"])
        if m["tolerance"] is not None and m["model"] is not None and m["dem_err"]:
            cell["chi2"] += ((m["model"] - m["dem"]) / m["dem_err"]) ** 2
            cell["n_chi2"] += 1
    for laws in out.values():
        for tests in laws.values():
            for cell in tests.values():
                cell["chi2_dof"] = cell["chi2"] / cell["n_chi2"] if cell["n_chi2"] else None
                del cell["chi2"]
    return out


def mark(metrics, parameters, held_out=()):
    """Metric dicts with `parameters` ('calibrated' | 'paper') and `held_out` added.

    Parameters
    ----------
    metrics : list of dict
    parameters : str
    held_out : collection of str, optional
        Metric names.

    Returns
    -------
    list of dict
    """
    return [{**m, "parameters": parameters, "held_out": m["name"] in held_out} for m in metrics]


NOTHING_SCORED = ("No test was scored: the cases hold no steady flowing chute or plate run "
                  "and no hstop bracket.")


def leaderboard_lines(summary):
    """Markdown table: one row per (parameters, law), passed/scored and χ²/dof per test
    (NOTHING_SCORED when no test was).

    Parameters
    ----------
    summary : dict
        A `summarize`.

    Returns
    -------
    list of str
    """
    tests = sorted({t for laws in summary.values() for tests in laws.values() for t in tests})
    if not tests:
        return [NOTHING_SCORED]
    lines = ["| parameters | law | " + " | ".join(f"{t}: passed/scored, chi2/dof" for t in tests) + " |",
             "|---|---|" + "---|" * len(tests)]
    for label, laws in summary.items():
        for law, cells in laws.items():
            row = []
            for t in tests:
                c = cells.get(t)
                chi = "-" if not c or c["chi2_dof"] is None else (
                    f"{c['chi2_dof']:.3g}" if math.isfinite(c["chi2_dof"]) else "inf")
                row.append("-" if not c else f"{c['passed']}/{c['scored']}, {chi}")
            lines.append(f"| {label} | {law} | " + " | ".join(row) + " |")
    return lines


FAMILIES = {"concave": "concave profiles (fig. 7)", "flow": "surface speeds",
            "flowrule": "flow rule Fr vs h/hstop (fig. 6)",
            "hstop": "stopping height (fig. 5)", "shear": "shear band under a plate (fig. 8)"}
"""The tests, by the metric family (Metric.family), as the report names them."""
HEADLINE = {"concave": ("shape_ratio", "u(h/2)/u_s"), "flow": ("u_surface", "u_s"), "flowrule": ("froude", "Fr"),
            "hstop": (None, "hstop"), "shear": ("band_width", "band width")}
"""Per family, the quantity (Metric.quantity; None: every non-trend metric) whose
model/DEM ratio the verdict quotes, and its short name."""
PREDICTS, MISSES = 2 / 3, 1 / 3
"""A law predicts a test when at least PREDICTS of its scored metrics are within tolerance,
misses it below MISSES, and gets it in part in between."""


def _ratio_text(family, metrics):
    """'<quantity> model/DEM median (range)' of the family's headline quantity, or ''."""
    quantity, label = HEADLINE.get(family, (None, family))
    ratios = [m["model"] / m["dem"] for m in metrics if m["tolerance"] is not None and m["model"] is not None
              and m["dem"] and (quantity is None or m["quantity"] == quantity)]
    if not ratios:
        return ""
    lo, mid, hi = np.percentile(ratios, [0, 50, 100])
    return f"{label} model/DEM {mid:.2f}" + (f" ({lo:.2f}-{hi:.2f})" if len(ratios) > 1 else "")


def verdict_lines(metrics):
    """The report's opening verdict, a Markdown table: one row per law and parameter set,
    one column per test (FAMILIES): predicts / in part / misses, the metrics within
    tolerance over those scored, and the model/DEM ratio of the test's headline quantity
    (HEADLINE). Held-out metrics are not counted.

    Parameters
    ----------
    metrics : list of dict
        Marked metric dicts (`mark`).

    Returns
    -------
    list of str
        [NOTHING_SCORED] when no test was scored.
    """
    summary = summarize(metrics)
    families = [f for f in FAMILIES if any(f in tests for laws in summary.values() for tests in laws.values())]
    if not families:
        return [NOTHING_SCORED]
    lines = ["| law, parameters | " + " | ".join(FAMILIES[f] for f in families) + " |",
             "|---|" + "---|" * len(families)]
    for parameters, laws in summary.items():
        for law, tests in laws.items():
            cells = []
            for family in families:
                cell = tests.get(family)
                if cell is None:
                    cells.append("not scored")
                    continue
                share = cell["passed"] / cell["scored"]
                word = "predicts" if share >= PREDICTS else "misses" if share < MISSES else "in part"
                mine = [m for m in metrics if m["law"] == law and m["parameters"] == parameters
                        and not m["held_out"] and m["family"] == family]
                ratio = _ratio_text(family, mine)
                cells.append(f"**{word}** {cell['passed']}/{cell['scored']}" + (f"; {ratio}" if ratio else ""))
            lines.append(f"| {law}, {parameters} | " + " | ".join(cells) + " |")
    return lines
