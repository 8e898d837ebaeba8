"""The stopping-height test (the paper's fig. 5): the DEM's hstop(θ), the thickness at which
P(arrest | h) = 1/2 over every arrest trial at θ in the reference box (validation.scoring.
arrest_probability; validation.campaigns.bisection.REFERENCE_BOX), against each law's;
beside it, for the figure and the caption, the hstart brackets (a layer tilted from rest)
and the fits in other boxes (the box checks).

Thickness convention (one for the DEM and every law, issue #29 item 4): *equivalent
masses*. h is the nominal thickness, grain volume / (φu × base area) (φu = units.PHI_UNITS),
the trials' own (the grain count they are built with). A law's layer at θ has the density
φ̂ = φ/φu of the material flowing at tanθ (Scoring.density; 1 off the calibration's
material), so its hstop, a geometric thickness, holds the grains of a nominal thickness
φ̂ × hstop: that is the model value scored.

Its DEM evidence, {θ: HstopFit} in the reference box (`reference_fits`), is read by the
flow-rule family (h/hstop and its draws) and by the calibration's held-out fit of a free
length (law_sets.laws_used). h in d, θ in degrees.
"""
import numpy as np

from rheo_model.errors import ModelValidityError
from rheo_model.thresholds import stopping_height
from validation.campaigns.bisection import REFERENCE_BOX
from validation.scoring import arrest_probability
from validation.scoring.families.base import Family
from validation.scoring.figures import MARKERS, STYLES, pyplot, save
from validation.scoring.arrest_probability import GRID_MARGIN, GRID_STEP
from validation.scoring.metrics import compared, metric_name
from validation.scoring.realizations import RealizationValue

CURVE_ANGLES = np.arange(19.0, 27.01, 0.25)
"""Degrees: where each law's hstop(θ) curve is drawn."""


def hstop_metric_name(theta):
    """The name of the stopping-height metric at ``theta`` (deg), e.g. 'hstop/theta22'."""
    return metric_name("hstop", f"theta{theta:g}")


def reference_fits(cases):
    """{θ (deg, ascending): HstopFit} of the arrest trials among `cases` in the reference box
    (arrest_probability.fits; the other boxes are the box checks).

    Parameters
    ----------
    cases : list of DemCase

    Returns
    -------
    dict
    """
    return {theta: fit for (theta, box), fit in arrest_probability.fits(cases).items() if box == REFERENCE_BOX}


def unresolved_reason(fit):
    """Why a fit is not scored (None if it is resolved): no decided trial on one side, or a
    95 % interval reaching the end of the searched hstop range (arrest_probability)."""
    if fit.resolved:
        return None
    if fit.hstop is None:
        sides = {t.outcome for t in fit.decided}
        return (f"no decided bracket ({len(fit.decided)} decided trial(s), "
                f"{' and '.join(sorted(sides)) or 'none'} only; {len(fit.undecided)} undecided)")
    low, high = fit.intervals["95%"]
    return f"the 95 % interval [{low:.2f}, {high:.2f}] d is open (it reaches the searched range's end)"


def law_hstop(theta, rheology):
    """(hstop (d), why it is not finite or None) of a law at θ (deg), the layer's geometric
    thickness: inf where no layer flows (tanθ ≤ μs, or hstop beyond 200 d), nan where the law
    has no steady state at all (tanθ at or beyond its μ2: ModelValidityError)."""
    try:
        h = float(stopping_height(theta, rheology).hstop[0])
    except ModelValidityError as err:
        return float("nan"), f"the law has no steady state at {theta:g} deg ({err})"
    if np.isfinite(h):
        return h, None
    return h, (f"no layer flows at {theta:g} deg in the model (tan theta <= mu_s = "
               f"{rheology.mu_s:.3g}, or hstop > 200 d)")


def fit_value(fit):
    """The DEM hstop of a resolved fit as the scores take a DEM value (realizations.
    RealizationValue): mean = fit.hstop (d), err = half its 68 % profile-likelihood interval
    (d), n = the seeds its decided trials ran on, spread = the relative 1σ of one trial's
    threshold, π s/(√3 hstop) (s the logistic width, d: a logistic's standard deviation is
    π s/√3), source naming the fit."""
    seeds = tuple(sorted({t.seed for t in fit.decided}))
    return RealizationValue(fit.hstop, fit.error, len(seeds), float(np.pi * fit.width / (np.sqrt(3) * fit.hstop)),
                            f"P(arrest | h) = 1/2 of {len(fit.decided)} decided trials on {len(seeds)} seed(s) "
                            "(Firth-penalised logistic fit, profile-likelihood 68 % interval)", seeds, ())


def fit_row(fit):
    """A fit for comparison.json: arrest_probability's HstopFit.to_dict without the trial
    list (the thresholds section has it), with why it is not scored and its seeds."""
    row = {k: v for k, v in fit.to_dict().items() if k != "trials"}
    return {**row, "unresolved": unresolved_reason(fit), "n_seeds": len({t.seed for t in fit.decided})}


def hstop_metrics(fit, rheologies, density):
    """(metrics, {law: model hstop, d}) at one resolved fit's angle (hstop_test)."""
    theta, metrics, models, dem = fit.theta, [], {}, fit_value(fit)
    weight = density(np.tan(np.radians(theta)))
    for law, rheology in rheologies.items():
        h_model, why = law_hstop(theta, rheology)
        models[law] = weight * h_model
        metrics.append(compared(
            "hstop", f"theta{theta:g}", None, law, dem, models[law] if np.isfinite(h_model) else None, GRID_STEP,
            f"2 sigma of the DEM's P(arrest | h) = 1/2 thickness + the interval's {GRID_STEP:g} d reading; nominal "
            f"thicknesses on both sides (the law's hstop times its layer's phi/phi_u = {weight:.3g}), so no "
            "thickness widening", why))
    return metrics, models


def hstop_test(cases, rheologies, curve_angles=None, fits=None, density=None):
    """The DEM's hstop per angle (reference_fits) against each law's: a metric per law at
    each resolved angle (hstop_metrics, metrics.compared: the DEM value and its error from
    the fit, fit_value; tolerance 2σ of it plus the hstop grid's step, arrest_probability.
    GRID_STEP, as its reading error). The profile likelihood may be asymmetric: the
    verdict draws take the DEM hstop from it (HstopFit.draws), the 2σ tolerance is its
    symmetric summary, and the caption quotes the 68 and 95 % intervals. No widening for
    thickness: the DEM's h is the trials' grain count and the law's is the same count
    (module docstring), so neither carries the measured thickness's bin uncertainty
    (metrics.H_UNCERTAINTY). An unresolved angle is in the data, with why, and gives no
    metric. The rows also hold each law's nominal hstop(θ) on ``curve_angles`` (deg;
    default CURVE_ANGLES) for the figure.

    Parameters
    ----------
    cases : list of DemCase
        Processed runs (the trials' thermo series are read).
    rheologies : dict
        {law: rheology}.
    curve_angles : array_like, optional
        Degrees.
    fits : dict, optional
        reference_fits(cases), when already read.
    density : callable, optional
        density(tanθ) = φ̂ of a law's layer (Scoring.density); default 1.

    Returns
    -------
    metrics : list of Metric
    data : dict
        {"angles": per angle with a fit, fit_row's fields and models: {law: hstop, d} where
        resolved; "curves": {law: {theta, hstop}} (none without a resolved angle);
        "hstart": start_brackets(cases); "box_checks": box_checks(cases)}.
    """
    density = density or (lambda mu=None: 1.0)
    metrics, rows = [], []
    for fit in (reference_fits(cases) if fits is None else fits).values():
        row = {**fit_row(fit), "models": {}}
        if fit.resolved:
            found, row["models"] = hstop_metrics(fit, rheologies, density)
            metrics += found
        rows.append(row)
    grid = CURVE_ANGLES if curve_angles is None else np.asarray(curve_angles, float)
    weights = [density(np.tan(np.radians(t))) for t in grid]
    curves = ({law: {"theta": grid.tolist(), "hstop": [w * law_hstop(t, rheology)[0] for t, w in zip(grid, weights)]}
               for law, rheology in rheologies.items()} if any(r["resolved"] for r in rows) else {})
    return metrics, {"angles": rows, "curves": curves, "hstart": start_brackets(cases),
                     "box_checks": box_checks(cases)}


def start_brackets(cases):
    """[{theta, resting_h, started_h}] of the hstart bisections' trials in the reference box
    (a layer tilted from rest: the thickest that did not start and the thinnest that did,
    d), by angle; an angle needs both. A threshold from rest is hysteresis's other branch,
    shown beside hstop, not fitted.

    Parameters
    ----------
    cases : list of DemCase
        Processed runs.

    Returns
    -------
    list of dict
        θ in degrees, ascending.
    """
    sides = {}
    for case in cases:
        trial = case.bisection
        if (trial is None or case.status not in ("finished", "arrested") or trial.get("start") != "rest"
                or trial["box"] != REFERENCE_BOX):
            continue
        resting, started = sides.setdefault(case.theta, ([], []))
        (resting if case.status == "arrested" else started).append(case.h)
    return [{"theta": theta, "resting_h": max(resting), "started_h": min(started)}
            for theta, (resting, started) in sorted(sides.items()) if resting and started]


def box_checks(cases):
    """The arrest trials in a box other than the reference one, fitted at their own (θ, box)
    (arrest_probability.fits): [fit_row], θ ascending.

    Parameters
    ----------
    cases : list of DemCase

    Returns
    -------
    list of dict
    """
    return [fit_row(fit) for (theta, box), fit in arrest_probability.fits(cases).items() if box != REFERENCE_BOX]


class StoppingHeight(Family):
    """The stopping height hstop(θ) (fig. 5); its evidence: the DEM's P(arrest | h) fits in
    the reference box (reference_fits)."""

    name = "hstop"
    title = "stopping height (fig. 5)"
    headline = (None, "hstop")
    needs = ("hstop",)

    def evidence(self, cases):
        return reference_fits(cases)

    def score(self, cases, rheologies, scoring):
        return hstop_test(cases, rheologies, fits=scoring.evidence["hstop"], density=scoring.density)

    def figure(self, data, folder, drawing):
        if not any(r["hstop"] is not None for r in data["angles"]):
            return {}
        save(hstop_figure(data, drawing.laws, drawing.parameters, drawing.held_out), folder / "hstop.png")
        return {"Stopping height": folder / "hstop.png"}

    def captions(self, data):
        return {"Stopping height": stopping_height_caption(data)} if data["angles"] else {}


def fit_text(row):
    """'hstop = 3.56 d, 68 % [2.79, 3.98], 95 % [2.50, 4.75]' of a fit_row, or why there is
    no threshold."""
    if row["hstop"] is None:
        return "no threshold"
    (l68, h68), (l95, h95) = row["intervals"]["68%"], row["intervals"]["95%"]
    return f"hstop = {row['hstop']:.2f} d, 68 % [{l68:.2f}, {h68:.2f}], 95 % [{l95:.2f}, {h95:.2f}]"


def stopping_height_caption(hstop):
    """The lines under the stopping-height figure: each angle's fit (scored or why not), the
    hstart brackets and the box checks (d).

    Parameters
    ----------
    hstop : dict
        comparison.json's "hstop" (hstop_test's data).

    Returns
    -------
    list of str
    """
    angles = hstop["angles"]
    lines = [f"DEM hstop: P(arrest | h) = 1/2 over every trial in the {REFERENCE_BOX:g} x {REFERENCE_BOX:g} d box "
             "(ladder, bisection, ensemble; Firth-penalised logistic fit, profile-likelihood intervals: "
             "validation/scoring/arrest_probability.py); h is the nominal thickness (grain volume / "
             "(phi_u x base area)), the laws' hstop times their layer's phi/phi_u. A law passes within 2 sigma "
             f"(sigma: half the 68 % interval) + {GRID_STEP:g} d; the verdict draws take hstop from the profile "
             "likelihood itself. An angle is scored only when its 95 % interval closes within "
             f"{GRID_MARGIN:g} d of its thickest arrested and thinnest flowing trial; unresolved angles are "
             "shown, not scored. Where a law's free length is fitted on the resolved angle with the narrowest "
             "68 % interval (the held-out observable, marked on the figure), that angle is counted for no law "
             "and no parameter set:", ""]
    lines += [f"- {r['theta']:g} deg: {fit_text(r)} ({r['n_trials']} decided trials, {r['n_arrested']} arrested, "
              f"{r['n_seeds']} seed(s)" + (f", {r['n_undecided']} undecided" if r["n_undecided"] else "") + ")"
              + ("" if r["resolved"] else f": not scored, {r['unresolved']}") for r in angles] + [""]
    lines += [f"- hstart at {r['theta']:g} deg (a layer tilted from rest that starts): [{r['resting_h']:g}, "
              f"{r['started_h']:g}] d" for r in hstop.get("hstart", [])] + ([""] if hstop.get("hstart") else [])
    checks = hstop.get("box_checks", [])
    lines += [box_check_line(c, next((r for r in angles if r["theta"] == c["theta"]), None))
              for c in checks] + ([""] if checks else [])
    return lines


def box_check_line(check, reference):
    """A caption line: the fit in another box (box_checks) against the reference box's at
    its angle (a hstop_test row, or None): whether their 95 % intervals overlap (the box
    does not move hstop beyond the DEM's uncertainty) or not (it does), or that either has
    no threshold yet.

    Parameters
    ----------
    check, reference : dict
        fit_row's fields (reference None: no fit at that angle in the reference box).

    Returns
    -------
    str
    """
    line = (f"- box check at {check['theta']:g} deg, {check['box']:g} x {check['box']:g} d box: {fit_text(check)} "
            f"({check['n_trials']} decided trials)")
    if reference is None:
        return line
    line += f"; {REFERENCE_BOX:g} x {REFERENCE_BOX:g} d: {fit_text(reference)}"
    if check["hstop"] is None or reference["hstop"] is None:
        return line + ": no comparison yet"
    (low, high), (ref_low, ref_high) = check["intervals"]["95%"], reference["intervals"]["95%"]
    if low <= ref_high and ref_low <= high:
        return line + ": the 95 % intervals overlap (no box effect resolved)"
    return line + f": the 95 % intervals are apart, the {REFERENCE_BOX:g} d hstop depends on the box"


def _draw_fit(ax, row, dx, colour, label, alpha=1.0):
    """One fit at θ + dx: hstop (filled if resolved, hollow if not; above the laws' markers)
    with its 95 % (thin) and 68 % (thick) intervals; returns the thicknesses drawn (d), for
    the axis' range."""
    if row["hstop"] is None:
        return []
    (l68, h68), (l95, h95) = row["intervals"]["68%"], row["intervals"]["95%"]
    theta = row["theta"] + dx
    ax.plot([theta] * 2, [l95, h95], "-", color=colour, lw=1, alpha=alpha)
    ax.plot([theta] * 2, [l68, h68], "-", color=colour, lw=4, alpha=0.5 * alpha)
    ax.plot(theta, row["hstop"], "o", color=colour, mfc=colour if row["resolved"] else "w", ms=5, label=label,
            zorder=3)
    return [row["hstop"], min(h68, 3 * row["hstop"])]


def hstop_figure(hstop, laws, parameters, held_out):
    """Fig. 5b: the DEM's hstop(θ) with its 68 % (thick) and 95 % (thin) intervals (filled:
    scored; hollow: unresolved), the box checks (purple) and hstart brackets (blue) beside
    them, and each law's nominal hstop(θ) curve; the angle that fitted a free length is
    marked. A law with hstop = 0 wherever it flows (the local law) is said in the legend.
    The matplotlib Figure of ``hstop`` (comparison.json's "hstop": angles, curves, hstart,
    box_checks; h in d) for the ``laws`` drawn, their set's label ``parameters`` and the
    ``held_out`` metric names."""
    plt = pyplot()
    angles, curves = hstop["angles"], hstop.get("curves", {})
    fig, ax = plt.subplots(figsize=(6, 4.5))
    heights, first = [], {True: "DEM hstop (68/95 %)", False: "DEM, unresolved (not scored)"}
    for row in angles:
        heights += _draw_fit(ax, row, 0.0, "k", first.pop(row["resolved"], None) if row["hstop"] is not None else None)
        if hstop_metric_name(row["theta"]) in held_out:
            ax.annotate("fitted (held out)", (row["theta"], row["hstop"]), textcoords="offset points",
                        xytext=(4, 6), fontsize=7)
    for k, row in enumerate(hstop.get("box_checks", [])):
        heights += _draw_fit(ax, row, 0.15, "tab:purple", f"DEM, {row['box']:g} x {row['box']:g} d box" if k == 0 else None)
    for k, row in enumerate(hstop.get("hstart", [])):
        ax.plot([row["theta"] - 0.15] * 2, [row["resting_h"], row["started_h"]], "-", color="tab:blue", lw=4,
                alpha=0.5, label="DEM hstart bracket (from rest)" if k == 0 else None)
        heights.append(row["started_h"])
    scored = [r for r in angles if r["resolved"]]
    theta = [r["theta"] for r in angles if r["hstop"] is not None]
    top = 1.5 * max(heights or [1.0])
    for law in laws:
        curve = curves.get(law) or {"theta": [r["theta"] for r in scored], "hstop": [r["models"][law] for r in scored]}
        values = np.array(curve["hstop"], float)
        if np.all((values == 0) | ~np.isfinite(values)):
            ax.plot([], [], STYLES.get(law, "-"), color="k", label=f"{law}: hstop = 0 (no finite-size arrest)")
            continue
        ax.plot(curve["theta"], np.where(values <= top, values, np.nan), STYLES.get(law, "-"), color="k",
                label=f"{law} ({parameters})")
        ax.plot([r["theta"] for r in scored], [r["models"][law] for r in scored], MARKERS.get(law, "o"),
                color="k", mfc="w", ms=4)
    ax.set(xlabel="theta (deg)", ylabel="h / d (nominal: grain volume / (phi_u A))", ylim=(0, top),
           title=f"stopping height, {parameters} parameters (DEM: P(arrest | h) = 1/2)",
           xlim=(min(theta) - 1, max(theta) + 1))
    ax.legend(fontsize=7, handlelength=3)
    return fig
