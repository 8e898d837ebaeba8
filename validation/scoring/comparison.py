"""Model against DEM: the concave-profile test, the stopping height, and the shear-band
test, each registered law (rheo_model.law.LAWS, calibrated on the same DEM data) in turn.

Every comparison is a :class:`Metric`: the DEM value with its error, the model's value,
a tolerance with its reason, and whether the model is within it. Quantitative gaps are
recorded, not hidden: the paper itself expects only qualitative agreement for the
thinnest flows, and the report says so with the numbers. Trend metrics check the sign of
a dependence (profile shape vs thickness, band width vs plate speed).
"""
from dataclasses import asdict, dataclass

import numpy as np

from dem_inputs.engine.monitor import STEADY_TOL, STEADY_WINDOW, drift
from dem_inputs.geometries import geometry_of
from rheo_model import InclinedPlane, solve
from rheo_model.steady_flow import solve_plate_speed
from rheo_model.errors import ModelValidityError
from rheo_model.thresholds import stopping_height
from rheo_model.geometries import decay_length
from validation.campaigns.bisection import REFERENCE_BOX
from validation.post.chute_data import bin_average, dem_shape, shape_numbers
from validation.post.shear_data import plate_speed, shear_band

BAND_READING = 0.5
"""d: the reading error of a band width δ taken on 0.5 d bins, a quarter bin at each end of
the speed range (0.25 d + 0.25 d) on top of the DEM u errors at δ."""
H_UNCERTAINTY = 0.5
"""d: the DEM flowing thickness ∫φdz/φ_bulk is uncertain by about one bin (0.5 d) through
the base and surface bins; model values are taken at h ± H_UNCERTAINTY to fold it in."""


def scored_by(case, family):
    """Whether the metric family is measured on the geometry of a run (its deck).

    Parameters
    ----------
    case : DemCase
        A run (validation.campaigns.dem_case).
    family : str
        A metric family (verdict.FAMILIES).

    Returns
    -------
    bool
    """
    return geometry_of(case.deck).scored_by(family)


def metric_name(family, subject, quantity=None):
    """"family/subject[/quantity]": how a metric is named in the report and results.json.

    Parameters
    ----------
    family, subject : str
    quantity : str, optional
        Left out when None or empty.

    Returns
    -------
    str
    """
    return "/".join(part for part in (family, subject, quantity) if part)


def hstop_metric_name(theta):
    """The name of the stopping-height metric at ``theta`` (deg), e.g. 'hstop/theta22'."""
    return metric_name("hstop", f"theta{theta:g}")


@dataclass(frozen=True)
class Metric:
    """One comparison. ``family``: the test it belongs to (concave, flow, hstop, shear:
    verdict.FAMILIES); ``subject``: what it is measured on (a case, an angle, a series);
    ``quantity``: the compared quantity (None when the family has one, hstop); ``law`` (a
    key of rheo_model.law.LAWS); ``dem`` ± ``dem_err``, ``model``, ``tolerance`` (None for a
    trend), ``passed``, ``reason`` (of the tolerance), ``missing``: why ``model`` is None
    (e.g. the speed is beyond the model's largest steady speed), else None. Its ``name`` is
    metric_name(family, subject, quantity)."""

    family: str
    subject: str
    quantity: str | None
    law: str
    dem: float | None
    dem_err: float | None
    model: float | None
    tolerance: float | None
    passed: bool
    reason: str
    missing: str | None = None

    @property
    def name(self):
        """metric_name(family, subject, quantity)."""
        return metric_name(self.family, self.subject, self.quantity)

    def to_dict(self):
        """The fields and ``name``, for results.json.

        Returns
        -------
        dict
        """
        return {"name": self.name, **asdict(self)}


def format_metrics(metrics, markdown=False):
    """The metrics (Metric objects or their dicts) as a table: plain text, or Markdown with
    the parameter set of each row ('paper' | 'calibrated', when marked), held-out rows
    marked as such (they fitted a parameter and are not counted) and why a value is '-'.

    Parameters
    ----------
    metrics : list of Metric or dict
    markdown : bool, optional
        False: fixed-width text ending with each law's count within tolerance.

    Returns
    -------
    str
        A sentence saying there are none when ``metrics`` is empty.
    """
    rows = [m.to_dict() if isinstance(m, Metric) else m for m in metrics]
    if not rows:
        return "No metrics: the tests need DEM cases."
    f = lambda v, digits=4: "-" if v is None else f"{v:.{digits}g}"
    passed = lambda m: ("held out" if m.get("held_out") else
                        "yes" if m["passed"] else ("**no**" if markdown else "NO"))
    cells = [(m["name"], m["law"], m.get("parameters", "-"), f(m["dem"]), f(m["dem_err"], 2), f(m["model"]),
              "trend" if m["tolerance"] is None else f(m["tolerance"], 2), passed(m)) for m in rows]
    header = ("metric", "law", "parameters", "DEM", "+-", "model", "tolerance", "passed")
    if markdown:
        header += ("why '-' / note",)
        cells = [c + (_why_dash(m),) for c, m in zip(cells, rows)]
        return "\n".join(["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
                         + ["| " + " | ".join(c) + " |" for c in cells])
    lines = [f"{header[0]:50s} {header[1]:8s} {header[2]:10s} " + " ".join(f"{h:>9s}" for h in header[3:])]
    lines += [f"{c[0]:50s} {c[1]:8s} {c[2]:10s} " + " ".join(f"{v:>9s}" for v in c[3:]) for c in cells]
    for law in sorted({m["law"] for m in rows}):
        mine = [m for m in rows if m["law"] == law and not m.get("held_out")]
        lines.append(f"{law}: {sum(m['passed'] for m in mine)} of {len(mine)} within tolerance")
    return "\n".join(lines)


def _why_dash(m):
    """Why a metric row shows '-' (or that it is held out), for the Markdown table."""
    notes = [m["missing"]] if m.get("missing") else []
    if m["dem_err"] is None and m["dem"] is not None:
        notes.append("+-: a trend's DEM slope has no error bar of its own here")
    if m.get("held_out"):
        notes.append("held out: it fitted the law's free length, so it is not a test")
    return "; ".join(notes)


def steady_flow(case):
    """Only finished runs that reached steady state, with a profile, enter a comparison.

    Parameters
    ----------
    case : DemCase

    Returns
    -------
    bool
    """
    return case.status == "finished" and case.steady_reached and case.profile is not None


def within(dem, model, tolerance):
    """Whether |model − dem| ≤ tolerance; False when either value is None.

    Returns
    -------
    bool
    """
    return model is not None and dem is not None and bool(abs(model - dem) <= tolerance)


def _dem_slope(x, y, sigma):
    """(slope, 1σ) of the DEM's y(x) by least squares with weights 1/σ: the error is the
    larger of the one from the error bars and (with more than 3 points) the one from the
    scatter about the line."""
    x, y, sigma = (np.asarray(v, float) for v in (x, y, sigma))
    (slope, _), cov = np.polyfit(x, y, 1, w=1 / sigma, cov="unscaled")
    slope_err = float(np.sqrt(cov[0, 0]))
    if len(x) > 3:
        slope_err = max(slope_err, float(np.sqrt(np.polyfit(x, y, 1, w=1 / sigma, cov=True)[1][0, 0])))
    return float(slope), slope_err


def _model_slope(x, model_y):
    return float(np.polyfit(np.asarray(x, float), model_y, 1)[0]) if None not in model_y else None


def _missing(model_y):
    n = sum(v is None for v in model_y)
    return f"the model has no value at {n} of the {len(model_y)} points" if n else None


def _trend(family, subject, quantity, law, x, dem_y, dem_err, model_y, what):
    """Sign of the least-squares slope of y(x), DEM vs model. Passes when the DEM slope
    is resolved (beyond its error, _dem_slope), the model's slope has the same sign, and
    the model's slope is itself beyond that error: a model whose y does not depend on x
    (the local law's profile shape) must not pass on the sign of its round-off."""
    dem_slope, slope_err = _dem_slope(x, dem_y, dem_err)
    model_slope = _model_slope(x, model_y)
    passed = (model_slope is not None and abs(dem_slope) > slope_err
              and np.sign(model_slope) == np.sign(dem_slope) and abs(model_slope) > slope_err)
    return Metric(family, subject, quantity, law, dem_slope, slope_err, model_slope, None, bool(passed),
                  f"trend: sign of d({what}) must agree, both slopes beyond the DEM slope's 1 sigma",
                  _missing(model_y))


def _slope(family, subject, quantity, law, x, dem_y, dem_err, model_y, what, reading):
    """The least-squares slope of y(x), DEM (_dem_slope) vs model, within 2σ of the DEM
    slope plus ``reading`` (the y reading error, e.g. half a bin, over the span of x)."""
    dem_slope, slope_err = _dem_slope(x, dem_y, dem_err)
    model_slope = _model_slope(x, model_y)
    tolerance = 2 * slope_err + reading / float(np.ptp(x))
    return Metric(family, subject, quantity, law, dem_slope, slope_err, model_slope, tolerance,
                  within(dem_slope, model_slope, tolerance),
                  f"slope d({what}): 2 sigma of the DEM slope + {reading:g} d over the span of x",
                  _missing(model_y))


def concave_profile_test(cases, rheologies, theta=24.0, density=1.0):
    """Metrics and figure data for the flowing chute cases at ``theta`` (deg).

    cases: list of DemCase of processed runs; rheologies: {law: rheology};
    density: the layer's φ/φu in the model (InclinedPlane), the DEM material's at θ.
    Shape ratio u(h/2)/u_surface and surface shear ratio (see ChuteShape), DEM vs model at
    the DEM thickness, the model averaged over the DEM bins; and the flow rule's surface speed
    u_surface (√(gd), metrics flow/…). Tolerance: 2σ of the DEM value plus the model's
    change for h ± H_UNCERTAINTY.
    """
    flowing = [case for case in cases
               if scored_by(case, "concave") and steady_flow(case) and abs(case.theta - theta) < 1e-6]
    flowing.sort(key=lambda case: case.h)
    metrics, rows = [], []
    for case in flowing:
        name, profile = case.name, case.profile
        dem = dem_shape(profile)
        row = {"case": name, "dem": asdict(dem), "z": profile["z"], "u": profile["u"],
               "u_err": profile["u_err"], "models": {}}
        for law, rheology in rheologies.items():
            shapes = [_model_shape(InclinedPlane(theta, dem.h + dh, density), rheology, profile)
                      for dh in (0.0, -H_UNCERTAINTY, H_UNCERTAINTY)]
            row["models"][law] = shapes[0] and asdict(shapes[0][0])
            if shapes[0]:
                row["models"][law]["z"], row["models"][law]["u"] = shapes[0][1].z.tolist(), shapes[0][1].u.tolist()
            for test, key in (("concave", "shape_ratio"), ("concave", "surface_shear_ratio"),
                              ("flow", "u_surface")):
                values = [s[0] and getattr(s[0], key) for s in shapes] if all(shapes) else [None]
                spread = 0.5 * abs(values[2] - values[1]) if None not in values else 0.0
                tolerance = 2 * getattr(dem, f"{key}_err") + spread
                metrics.append(Metric(
                    test, name, key, law, getattr(dem, key), getattr(dem, f"{key}_err"),
                    values[0], tolerance, within(getattr(dem, key), values[0], tolerance),
                    f"2 sigma of DEM block errors + model change for h +- {H_UNCERTAINTY} d",
                    None if values[0] is not None else
                    f"the model's layer of h = {dem.h:.3g} +- {H_UNCERTAINTY} d does not flow at {theta:g} deg"))
        rows.append(row)
    if len(rows) >= 3:
        h = [r["dem"]["h"] for r in rows]
        for law in rheologies:
            model = [r["models"][law] and r["models"][law]["shape_ratio"] for r in rows]
            metrics.append(_trend("concave", f"theta{theta:g}", "shape_ratio_vs_h", law, h,
                                  [r["dem"]["shape_ratio"] for r in rows],
                                  [r["dem"]["shape_ratio_err"] for r in rows], model, "shape ratio)/dh"))
    return metrics, {"theta": theta, "density": density, "bagnold_shape_ratio": 1 - 0.5 ** 1.5, "cases": rows}


def steady_chute_angles(cases):
    """The inclinations (deg, ascending) that have at least one steady flowing chute case:
    each gets its own concave-profile test."""
    return sorted({case.theta for case in cases if scored_by(case, "concave") and steady_flow(case)})


def _model_shape(incline, rheology, profile):
    """The model's ChuteShape on ``incline`` read off the DEM profile's bins (bin_average),
    and its flow."""
    flow = solve(incline, rheology)
    if not flow.flowing:
        return None
    centres = np.asarray(profile["z"], float)
    binned = bin_average(flow.z, flow.u, flow.u_surface, incline.h, centres, profile["bin"])
    return shape_numbers(centres, binned, incline.h), flow


def hstop_test(cases, rheologies, curve_angles=None):
    """DEM arrest bracket per angle (arrest_brackets) against each law's hstop. Tolerance:
    the bracket's half-width plus H_UNCERTAINTY. The rows also hold each law's hstop(θ) on
    ``curve_angles`` (deg; default 19-27 in steps of 0.25) for the figure.

    Parameters
    ----------
    cases : list of DemCase
        Processed runs (an unsteady chute's thermo series is read).
    rheologies : dict
        {law: rheology}.
    curve_angles : array_like, optional
        Degrees.

    Returns
    -------
    metrics : list of Metric
    data : dict
        {"angles": per angle with both sides, {theta (deg), arrested_h, flowing_h (d),
        protocol, trials, models: {law: hstop, d}}; "curves": {law: {theta, hstop}} (none
        without an angle); "hstart": start_brackets(cases); "box_checks": box_checks(cases)}.
    """
    metrics, rows = [], []
    for theta, runs in sorted(arrest_brackets(cases).items()):
        if not runs["flowing"] or not runs["arrested"]:
            continue
        lo, hi = max(runs["arrested"]), min(runs["flowing"])
        row = {"theta": theta, "arrested_h": lo, "flowing_h": hi, "protocol": runs["protocol"],
               "trials": runs["trials"], "models": {}}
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
    grid = np.arange(19.0, 27.01, 0.25) if curve_angles is None else np.asarray(curve_angles, float)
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
    """[{theta, box, arrested_h, flowing_h}] of the hstop bisections in a box other than the
    reference one: the thickest trial that arrested and the thinnest that flowed (d; None
    for a side without a trial yet), by angle and box side (d).

    Parameters
    ----------
    cases : list of DemCase
        Processed runs.

    Returns
    -------
    list of dict
        θ in degrees, ascending.
    """
    sides = _trial_sides(cases, lambda trial: trial.get("start", "flowing") == "flowing"
                         and trial["box"] != REFERENCE_BOX)
    return [{"theta": theta, "box": box, "arrested_h": max(stopped, default=None),
             "flowing_h": min(flowed, default=None)} for (theta, box), (stopped, flowed) in sorted(sides.items())]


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


def arrest_brackets(cases):
    """{θ: {"arrested": [h], "flowing": [h], "protocol", "trials": [[name, h, outcome]]}} of
    the chute runs that flowed, or arrested after a flowing start (a layer at rest that does
    not start bounds hstart, not hstop), h the nominal thickness (grain volume/(φu × base area); an arrested run has no
    flowing profile). Where an angle has hstop-bisection trials in the reference box
    (validation.campaigns.bisection.REFERENCE_BOX) on both sides, its bracket is theirs alone, "bisection": one protocol,
    MercuryDPM's (elastic arrest; still moving at t_max: flowing). Elsewhere, "ladder": the
    thickest run that arrested and the thinnest that kept flowing to its end (steady, or not
    slowing down: the case's thermo series)."""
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


def shear_band_test(cases, rheologies, density=1.0):
    """Plane shear under gravity: band width δ at the DEM plate speed, creeping-tail length,
    and the plate friction μ0 the model needs for that speed, per case and law; the slope
    dδ/dlog10 u_plate at each P0 with 3 or more speeds (a band that stays finite as
    u_plate → 0 has a small slope; the local law's, which collapses, a large one).
    ``cases``: DemCase of processed runs (the plate's speed is read off their thermo
    series); ``density`` the bed's φ/φu in the model (PlaneShearGravity).

    Returns
    -------
    metrics : list of Metric
        δ and the tail length in d, μ0 dimensionless.
    data : dict
        {"density", "cases": per case its p0 (ρgd), DEM ShearBand, profile and each law's
        model band}.
    """
    metrics, rows = [], []
    for case in cases:
        if not scored_by(case, "shear") or not steady_flow(case):
            continue
        name, profile = case.name, case.profile
        p0, start = case.geometry["p0"], case.steady["from_step"] or 0
        # a stress-driven plate (geometry us None, mu0 set) is scored at its measured speed
        us = case.geometry["us"] or plate_speed(case.thermo, start)[0]
        band = shear_band(profile, case.thermo, us, p0, from_step=start)
        row = {"case": name, "p0": p0, "dem": asdict(band), "z": profile["z"], "u": profile["u"],
               "u_err": profile["u_err"], "models": {}}
        for law, rheology in rheologies.items():
            row["models"][law] = _model_band(p0, us, rheology, density, band)
            metrics += _band_metrics(name, law, band, row["models"][law])
        rows.append(row)
    metrics += _band_width_slopes(rows, rheologies)
    return metrics, {"density": density, "cases": rows}


def _model_band(p0, us, rheology, density, band):
    """The model's plate shear at the DEM's p0 and plate speed: {mu0, band_width,
    tail_length (on the DEM's fit window), z, u}, or {error} where it has no such flow."""
    try:
        flow = solve_plate_speed(p0, us, rheology, density=density)
    except ValueError as err:
        return {"error": str(err)}
    tail = decay_length(flow.z, flow.u, band.tail_lower, band.tail_upper)
    return {"mu0": flow.parameters["mu0"], "band_width": flow.band_width,
            "tail_length": tail, "z": flow.z.tolist(), "u": flow.u.tolist()}


def _band_metrics(name, law, band, model):
    """Band width, plate friction and (where the DEM resolves it) tail length of one case."""
    why = lambda key, text=None: None if model.get(key) is not None else model.get("error", text)
    metrics = [
        Metric("shear", name, "band_width", law, band.band_width, band.band_width_err,
               model.get("band_width"), 2 * band.band_width_err + 0.5,
               within(band.band_width, model.get("band_width"), 2 * band.band_width_err + 0.5),
               "2 sigma of the DEM delta (u errors at delta) + half a bin (0.25 d) each side",
               why("band_width", "the model's u never falls to 0.1 u_plate in the bed")),
        Metric("shear", name, "plate_friction", law, band.mu0, band.mu0_err, model.get("mu0"),
               2 * band.mu0_err + 0.005,
               within(band.mu0, model.get("mu0"), 2 * band.mu0_err + 0.005),
               "2 sigma of the DEM plate friction + 0.005 (the model's mu0 for 1 % in u_plate)",
               why("mu0")),
    ]
    if band.tail_length is not None and band.tail_length_err is not None:
        tolerance = 2 * band.tail_length_err
        metrics.append(Metric(
            "shear", name, "tail_length", law, band.tail_length, band.tail_length_err,
            model.get("tail_length"), tolerance,
            within(band.tail_length, model.get("tail_length"), tolerance),
            "2 x the DEM decay length's sensitivity to the fit window (upper vs lower half); "
            "the model fitted on the same u window",
            why("tail_length", f"the model's u has fewer than 3 points in the DEM's fit window "
                               f"{band.tail_lower:.2g}-{band.tail_upper:.2g} (a local law's "
                               "flow stops at a finite depth: no creeping tail)")))
    return metrics


def _band_width_slopes(rows, rheologies):
    """dδ/dlog10 u_plate, DEM against each law, at each p0 with 3 or more plate speeds."""
    metrics = []
    for p0 in sorted({r["p0"] for r in rows}):
        group = sorted((r for r in rows if r["p0"] == p0), key=lambda r: r["dem"]["u_plate"])
        if len(group) < 3:
            continue
        x = np.log10([r["dem"]["u_plate"] for r in group])
        for law in rheologies:
            model = [r["models"][law].get("band_width") for r in group]
            metrics.append(_slope("shear", f"p0_{p0:g}", "band_width_vs_log_u_plate", law, x,
                                  [r["dem"]["band_width"] for r in group],
                                  [r["dem"]["band_width_err"] for r in group], model,
                                  "delta)/dlog10 u_plate", BAND_READING))
    return metrics
