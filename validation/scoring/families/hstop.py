"""The stopping-height test (the paper's fig. 5): the DEM's arrest bracket at each angle
against each law's hstop(θ); beside it, for the figure and the caption, the hstart
brackets (a layer tilted from rest) and the box checks (bisections in another box).

Its DEM evidence, the arrest brackets (`hstop_brackets`), is read by the flow-rule family
(h/hstop) and by the calibration's held-out fit of a free length (law_sets.laws_used).
h in d (nominal thickness: grain volume/(φu × base area)), θ in degrees.
"""
import numpy as np

from dem_inputs.engine.monitor import STEADY_TOL, STEADY_WINDOW, drift
from rheo_model.errors import ModelValidityError
from rheo_model.thresholds import stopping_height
from validation.campaigns.bisection import REFERENCE_BOX
from validation.scoring.families.base import Family, scored_by
from validation.scoring.figures import MARKERS, STYLES, pyplot, save
from validation.scoring.metrics import H_UNCERTAINTY, Metric, metric_name, within

CURVE_ANGLES = np.arange(19.0, 27.01, 0.25)
"""Degrees: where each law's hstop(θ) curve is drawn."""


def hstop_metric_name(theta):
    """The name of the stopping-height metric at ``theta`` (deg), e.g. 'hstop/theta22'."""
    return metric_name("hstop", f"theta{theta:g}")


def arrest_brackets(cases):
    """{θ: {"arrested": [h], "flowing": [h], "protocol", "trials": [[name, h, outcome]]}} of
    the chute runs that flowed, or arrested after a flowing start (a layer at rest that does
    not start bounds hstart, not hstop), h the nominal thickness (an arrested run has no
    flowing profile). Where an angle has hstop-bisection trials in the reference box
    (validation.campaigns.bisection.REFERENCE_BOX) on both sides, its bracket is theirs
    alone, "bisection": one protocol, MercuryDPM's (elastic arrest; still moving at t_max:
    flowing). Elsewhere, "ladder": the thickest run that arrested and the thinnest that kept
    flowing to its end (steady, or not slowing down: the case's thermo series).

    Parameters
    ----------
    cases : list of DemCase
        The family's (chute runs).

    Returns
    -------
    dict
    """
    ladder, bisection = {}, {}
    for case in cases:
        if not scored_by(case, "hstop") or case.status not in ("finished", "arrested"):
            continue
        if case.status == "arrested" and not float(case.parameters.get("u_init", 0) or 0) > 0:
            continue  # a layer at rest that did not start bounds hstart, not hstop
        trial = case.bisection
        if trial is not None and (trial["box"] != REFERENCE_BOX or trial.get("start", "flowing") != "flowing"):
            continue  # a box-size check, or an hstart trial: not the hstop bracket
        if case.status == "arrested":
            outcome = "arrested"
        elif trial is not None or case.steady_reached or _not_slowing_down(case.thermo):
            outcome = "flowing"
        else:
            continue
        angle = (bisection if trial is not None else ladder).setdefault(
            case.theta, {"arrested": [], "flowing": [], "trials": [],
                         "protocol": "bisection" if trial is not None else "ladder"})
        angle[outcome].append(case.h)
        angle["trials"].append([case.name, case.h, outcome])
    complete = {theta: runs for theta, runs in bisection.items() if runs["arrested"] and runs["flowing"]}
    return {**ladder, **complete}  # a bisection under way leaves its angle to the ladder


def _not_slowing_down(thermo):
    """Whether a finished chute run that did not reach steady state still shows sustained
    flow: its KE over the last STEADY_WINDOW does not fall by more than STEADY_TOL beyond 2σ
    of the drift (monitor.drift); a larger fall is a layer on its way to arrest."""
    time, ke = np.asarray(thermo["time"], float), np.asarray(thermo["ke"], float)
    change, error = drift(ke[time >= time[-1] - STEADY_WINDOW])
    return change + 2 * error >= -STEADY_TOL


def hstop_brackets(cases):
    """The DEM's hstop at each angle with both sides: [{theta, arrested_h, flowing_h (the
    thickest arrested and the thinnest flowing, d), protocol, trials}], θ ascending
    (arrest_brackets).

    Parameters
    ----------
    cases : list of DemCase

    Returns
    -------
    list of dict
    """
    return [{"theta": theta, "arrested_h": max(runs["arrested"]), "flowing_h": min(runs["flowing"]),
             "protocol": runs["protocol"], "trials": runs["trials"]}
            for theta, runs in sorted(arrest_brackets(cases).items()) if runs["flowing"] and runs["arrested"]]


def law_hstop(theta, rheology):
    """(hstop (d), why it is not finite or None) of a law at θ (deg): inf where no layer
    flows (tanθ ≤ μs, or hstop beyond 200 d), nan where the law has no steady state at all
    (tanθ at or beyond its μ2: ModelValidityError)."""
    try:
        h = float(stopping_height(theta, rheology).hstop[0])
    except ModelValidityError as err:
        return float("nan"), f"the law has no steady state at {theta:g} deg ({err})"
    if np.isfinite(h):
        return h, None
    return h, (f"no layer flows at {theta:g} deg in the model (tan theta <= mu_s = "
               f"{rheology.mu_s:.3g}, or hstop > 200 d)")


def hstop_test(cases, rheologies, curve_angles=None, brackets=None):
    """DEM arrest bracket per angle against each law's hstop. Tolerance: the bracket's
    half-width plus H_UNCERTAINTY. The rows also hold each law's hstop(θ) on
    ``curve_angles`` (deg; default CURVE_ANGLES) for the figure.

    Parameters
    ----------
    cases : list of DemCase
        Processed runs (an unsteady chute's thermo series is read).
    rheologies : dict
        {law: rheology}.
    curve_angles : array_like, optional
        Degrees.
    brackets : list of dict, optional
        hstop_brackets(cases), when already read.

    Returns
    -------
    metrics : list of Metric
    data : dict
        {"angles": per angle with both sides, {theta (deg), arrested_h, flowing_h (d),
        protocol, trials, models: {law: hstop, d}}; "curves": {law: {theta, hstop}} (none
        without an angle); "hstart": start_brackets(cases); "box_checks": box_checks(cases)}.
    """
    metrics, rows = [], []
    for bracket in hstop_brackets(cases) if brackets is None else brackets:
        theta, lo, hi = bracket["theta"], bracket["arrested_h"], bracket["flowing_h"]
        row = {**bracket, "models": {}}
        for law, rheology in rheologies.items():
            h_model, why = law_hstop(theta, rheology)
            row["models"][law] = h_model
            tolerance = abs(hi - lo) / 2 + H_UNCERTAINTY
            metrics.append(Metric(
                "hstop", f"theta{theta:g}", None, law, (lo + hi) / 2, abs(hi - lo) / 2,
                h_model if np.isfinite(h_model) else None, tolerance,
                within((lo + hi) / 2, h_model if np.isfinite(h_model) else None, tolerance),
                f"DEM bracket half-width + {H_UNCERTAINTY} d thickness uncertainty", why))
        rows.append(row)
    grid = CURVE_ANGLES if curve_angles is None else np.asarray(curve_angles, float)
    curves = {law: {"theta": grid.tolist(), "hstop": [law_hstop(t, rheology)[0] for t in grid]}
              for law, rheology in rheologies.items()} if rows else {}
    return metrics, {"angles": rows, "curves": curves, "hstart": start_brackets(cases),
                     "box_checks": box_checks(cases)}


def _trial_sides(cases, keep):
    """{(θ in deg, box in d): ([h arrested], [h still moving at t_max])} of the processed
    bisection trials (validation.campaigns.bisection) whose record ``keep(trial)`` accepts."""
    sides = {}
    for case in cases:
        trial = case.bisection
        if trial is None or case.status not in ("finished", "arrested") or not keep(trial):
            continue
        stopped, moving = sides.setdefault((case.theta, trial["box"]), ([], []))
        (stopped if case.status == "arrested" else moving).append(case.h)
    return sides


def start_brackets(cases):
    """[{theta, resting_h, started_h}] of the hstart bisections' trials (a layer tilted from
    rest: the thickest that did not start and the thinnest that did, d), by angle; an angle
    needs both. Only trials in the reference box (bisection.REFERENCE_BOX) count.

    Parameters
    ----------
    cases : list of DemCase
        Processed runs.

    Returns
    -------
    list of dict
        θ in degrees, ascending.
    """
    sides = _trial_sides(cases, lambda trial: trial.get("start") == "rest" and trial["box"] == REFERENCE_BOX)
    return [{"theta": theta, "resting_h": max(resting), "started_h": min(started)}
            for (theta, _), (resting, started) in sorted(sides.items()) if resting and started]


def box_checks(cases):
    """The hstop bisections of the processed runs `cases` in a box other than the reference
    one: [{theta (deg, ascending), box (its side, d), arrested_h, flowing_h}], the thickest
    trial that arrested and the thinnest that flowed (d; None for a side without a trial
    yet)."""
    sides = _trial_sides(cases, lambda trial: trial.get("start", "flowing") == "flowing"
                         and trial["box"] != REFERENCE_BOX)
    return [{"theta": theta, "box": box, "arrested_h": max(stopped, default=None),
             "flowing_h": min(flowed, default=None)} for (theta, box), (stopped, flowed) in sorted(sides.items())]


class StoppingHeight(Family):
    """The stopping height hstop(θ) (fig. 5); its evidence: the DEM's arrest brackets."""

    name = "hstop"
    title = "stopping height (fig. 5)"
    headline = (None, "hstop")
    needs = ("hstop",)

    def evidence(self, cases):
        return hstop_brackets(cases)

    def score(self, cases, rheologies, scoring):
        return hstop_test(cases, rheologies, brackets=scoring.evidence["hstop"])

    def figure(self, data, folder, drawing):
        if not data["angles"]:
            return {}
        save(hstop_figure(data, drawing.laws, drawing.parameters, drawing.held_out), folder / "hstop.png")
        return {"Stopping height": folder / "hstop.png"}

    def captions(self, data):
        return {"Stopping height": stopping_height_caption(data)} if data["angles"] else {}


def stopping_height_caption(hstop):
    """The lines under the stopping-height figure: the DEM brackets and their protocol, the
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
    lines = ["DEM hstop brackets (d; bisection: MercuryDPM's protocol, "
             "validation/campaigns/bisection.py; ladder: the coarse runs):", ""] + [
        f"- {r['theta']:g} deg: [{r['arrested_h']:g}, {r['flowing_h']:g}] ({r.get('protocol', 'ladder')}, "
        f"{len(r.get('trials', []))} runs)" for r in angles] + [""]
    lines += [f"- hstart at {r['theta']:g} deg (a layer tilted from rest that starts): [{r['resting_h']:g}, "
              f"{r['started_h']:g}] d" for r in hstop.get("hstart", [])] + ([""] if hstop.get("hstart") else [])
    checks = hstop.get("box_checks", [])
    lines += [box_check_line(c, next((r for r in angles if r["theta"] == c["theta"]), None))
              for c in checks] + ([""] if checks else [])
    return lines


def box_check_line(check, reference):
    """A caption line: an hstop bisection in another box (box_checks) against the
    reference box's bracket at its angle (a hstop_test row, or None). The same (the brackets
    overlap); moved by one bracket width (they touch: one trial thickness went opposite ways,
    which the box or that trial's chaotic arrest may do, not told apart by one trial each);
    moved farther (the box changes hstop); or under way.

    Parameters
    ----------
    check : dict
        theta (deg), box (d), arrested_h and flowing_h (d, or None).
    reference : dict or None
        theta, arrested_h, flowing_h (d) in the reference box.

    Returns
    -------
    str
    """
    side = lambda h: "?" if h is None else f"{h:g}"
    low, high = check["arrested_h"], check["flowing_h"]
    line = (f"- box check at {check['theta']:g} deg: hstop in [{side(low)}, {side(high)}] d in a "
            f"{check['box']:g} x {check['box']:g} d box")
    if reference is None:
        return line
    ref_low, ref_high = reference["arrested_h"], reference["flowing_h"]
    line += f", [{ref_low:g}, {ref_high:g}] in {REFERENCE_BOX:g} x {REFERENCE_BOX:g} d"
    below, above = high is not None and high <= ref_low, low is not None and low >= ref_high
    if None in (low, high):
        return line + (": under way" + (f", h = {high:g} flowed where the smaller box arrested it" if below else
                                        f", h = {low:g} arrested where the smaller box let it flow" if above else ""))
    if not (below or above):
        return line + ": the same bracket (the box does not change hstop at this resolution)"
    if high == ref_low or low == ref_high:
        width, trial = high - low, high if below else low
        return line + (f": one bracket width {'lower' if below else 'higher'} ({width:g} d): the trial at "
                       f"h = {trial:g} went opposite ways, the box's effect or that trial's chaotic arrest "
                       "(one trial each)" + (f", within the hstop scores' {H_UNCERTAINTY:g} d thickness tolerance"
                                             if width <= H_UNCERTAINTY else ""))
    return line + (f": {'lower' if below else 'higher'} by more than a bracket width, so the {REFERENCE_BOX:g} d "
                   "brackets (and the hstop scores) depend on the box")


def hstop_figure(hstop, laws, parameters, held_out):
    """Fig. 5b: the DEM arrest brackets (stopped and flowing thicknesses; bisection or
    ladder) and each law's hstop(θ) curve; the angle whose bracket fitted a free length is
    marked. A law with hstop = 0 wherever it flows (the local law) is said in the legend.
    The matplotlib Figure of ``hstop`` (comparison.json's "hstop": angles, curves, hstart,
    box_checks; h in d) for the ``laws`` drawn, their set's label ``parameters`` and the
    ``held_out`` metric names."""
    plt = pyplot()
    angles, curves = hstop["angles"], hstop.get("curves", {})
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for k, row in enumerate(angles):
        ax.plot([row["theta"]] * 2, [row["arrested_h"], row["flowing_h"]], "-", color="0.5", lw=4,
                label="DEM bracket" if k == 0 else None)
        ax.plot(row["theta"], row["arrested_h"], "rx", label="DEM stopped" if k == 0 else None)
        ax.plot(row["theta"], row["flowing_h"], "go", mfc="none", label="DEM flowing" if k == 0 else None)
        if hstop_metric_name(row["theta"]) in held_out:
            ax.annotate("fitted (held out)", (row["theta"], row["flowing_h"]), textcoords="offset points",
                        xytext=(4, 6), fontsize=7)
    beside = _draw_hstart_and_box_checks(ax, hstop.get("hstart", []), hstop.get("box_checks", []))
    theta = [r["theta"] for r in angles]
    top = 1.8 * max([r["flowing_h"] for r in angles] + beside)
    for law in laws:
        curve = curves.get(law) or {"theta": theta, "hstop": [r["models"][law] for r in angles]}
        values = np.array(curve["hstop"], float)
        if np.all((values == 0) | ~np.isfinite(values)):
            ax.plot([], [], STYLES.get(law, "-"), color="k", label=f"{law}: hstop = 0 (no finite-size arrest)")
            continue
        ax.plot(curve["theta"], np.where(values <= top, values, np.nan), STYLES.get(law, "-"), color="k",
                label=f"{law} ({parameters})")
        ax.plot(theta, [r["models"][law] for r in angles], MARKERS.get(law, "o"), color="k", mfc="w", ms=4)
    protocols = sorted({r.get("protocol", "ladder") for r in angles})
    ax.set(xlabel="theta (deg)", ylabel="h / d", ylim=(0, top),
           title=f"stopping height, {parameters} parameters (DEM: {', '.join(protocols)})",
           xlim=(min(theta) - 1, max(theta) + 1))
    ax.legend(fontsize=7, handlelength=3)
    return fig


def _draw_hstart_and_box_checks(ax, hstart, checks):
    """The brackets shown beside the scored ones: hstart from rest (start_brackets,
    blue) and the box checks (box_checks, purple; one side so far is a triangle
    pointing to where hstop is). Returns their thicknesses (d), for the axis' range."""
    for k, row in enumerate(hstart):
        ax.plot([row["theta"]] * 2, [row["resting_h"], row["started_h"]], "-", color="tab:blue", lw=4,
                alpha=0.5, label="DEM hstart bracket (from rest)" if k == 0 else None)
    heights = [row["started_h"] for row in hstart]
    for k, row in enumerate(checks):
        sides = [h for h in (row["arrested_h"], row["flowing_h"]) if h is not None]
        marker = "s" if len(sides) == 2 else "v" if row["arrested_h"] is None else "^"
        ax.plot([row["theta"] + 0.15] * len(sides), sides, marker + "-", color="tab:purple", ms=5, mfc="none",
                label=f"DEM, {row['box']:g} x {row['box']:g} d box" if k == 0 else None)
        heights += sides
    return heights

