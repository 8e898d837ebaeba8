"""The flow rule (the paper's fig. 6; Pouliquen 1999): the Froude number of steady chute
layers against their thickness over the stopping height at their angle, DEM and every law.

Fr = ū/√(gh cosθ), ū the layer's depth-mean speed (√(gd); the DEM's over its measured
thickness, a law's over its own layer): Pouliquen's rule is the collapse of every (θ, h)
onto one line Fr = β h/hstop(θ) + c. The paper notes that its self-activated model does
not collapse the points onto one line; the DEM decides on this material.

Thickness conventions (issue #29 item 4), the same for the DEM and every law:
- *nominal* (scored): equivalent masses. h is the nominal thickness, grain volume /
  (φu × base area), of the flowing layer (the case's h) and of hstop (the arrest trials',
  families.hstop). A law's layer holds the same grains: its geometric thickness is h/φ̂,
  φ̂ = φ/φu of the material flowing at tanθ (Scoring.density), so its pressure at the base
  is the DEM's; its Fr is ū/√(h cosθ) with the same nominal h, and its x = h/hstop is its
  layer's thickness over its own hstop (both at the same φ̂: the ratio of its masses).
- *measured* (shown, not scored): Pouliquen's own. h is the flowing layer's measured
  thickness ∫φdz/φ_bulk (chute_data.flowing_thickness), hstop the deposit's thickness: the
  fit's nominal hstop × φu/φ_rest, φ_rest the material's packing at rest (Scoring.density()
  with no stress ratio: the calibration's slowest point; φu off its material). A law's
  layer is the DEM's measured thickness, its x that over its own hstop.
At 24° the flowing layers' φ_bulk is about 0.49, so the two conventions' h differ by 20 %.

Metrics (family "flowrule", nominal convention):
- per steady case, ``flowrule/<case>/froude``: the law's Fr at the DEM's (θ, h) against the
  DEM's, tolerance 2σ + the model's change for its layer's thickness ± H_UNCERTAINTY (the
  law's layer is as thick as the DEM's only through φ̂, which differs from the chute's
  measured φ_bulk by up to a bin's worth of thickness);
- ``flowrule/collapse/scatter``: the relative rms scatter of the points about their own
  line, rms(Fr − βx − c)/mean(Fr), x = h/hstop(θ) (the DEM's x from its P(arrest | h) fits,
  each law's from its own hstop(θ)). A law that collapses the points better or worse than
  the DEM does misses it;
- ``flowrule/collapse/beta``: the line's slope β.
Only angles whose fit is resolved (families.hstop.unresolved_reason) give points; the other
steady cases are listed with why. DEM errors on the collapse come from a Monte Carlo over
hstop (HstopFit.draws: its profile likelihood) and the Fr errors (normal), MC_DRAWS draws
from MC_SEED: reproducible. The fits are the stopping-height family's evidence
(families.hstop.reference_fits), handed in by the pipeline.
"""
from dataclasses import asdict, dataclass

import numpy as np

from rheo_model import InclinedPlane, solve
from rheo_model.units import PHI_UNITS
from validation.post.chute_data import bin_average, depth_mean_speed, flowing_thickness
from validation.scoring.families.base import Family, scored_by
from validation.scoring.families.hstop import law_hstop, unresolved_reason
from validation.scoring.figures import MARKERS, STYLES, law_handles, legend, pyplot, save
from validation.scoring.metrics import H_UNCERTAINTY, Metric, steady_flow, within

FAMILY = "flowrule"
MC_DRAWS = 4000
MC_SEED = 20091
"""Draws and seed of the DEM collapse's Monte Carlo errors (a fixed seed: the same data
give the same error bars)."""
MIN_ANGLES, MIN_POINTS = 2, 4
"""A collapse needs points at two angles or more, four points or more in all (a line
through two points has no scatter)."""
CONVENTIONS = {"nominal": "equivalent masses: nominal h (grain volume / (phi_u A)) over the trials' nominal hstop",
               "measured": "Pouliquen (1999): measured h (int phi dz / phi_bulk) over the deposit's hstop "
                           "(nominal hstop x phi_u / phi_rest)"}
"""The thickness conventions (module docstring): the first is scored, the second shown."""


@dataclass(frozen=True)
class Collapse:
    """The least-squares line Fr = ``beta`` x + ``offset`` through flow-rule points
    (x = h/hstop) and ``scatter`` = rms(Fr − beta x − offset)/mean(Fr); all three
    dimensionless."""
    beta: float
    offset: float
    scatter: float


def collapse(x, froude):
    """Collapse of the points (x, Fr).

    Parameters
    ----------
    x, froude : array_like
        h/hstop(θ) and Fr of each point, dimensionless (two points or more).

    Returns
    -------
    Collapse
    """
    x, froude = np.asarray(x, float), np.asarray(froude, float)
    beta, offset = np.polyfit(x, froude, 1)
    residual = froude - (beta * x + offset)
    return Collapse(float(beta), float(offset), float(np.sqrt(np.mean(residual ** 2)) / np.mean(froude)))


def froude(u_mean, h, theta):
    """Fr = ū/√(h cosθ) (ū in √(gd), h in d, θ in degrees): dimensionless; array_like
    arguments broadcast."""
    return u_mean / np.sqrt(h * np.cos(np.radians(theta)))


def dem_point(profile, theta, h=None):
    """(h, Fr, Fr_err) of a steady DEM chute profile: ū over its measured thickness
    (flowing_thickness), Fr with the thickness ``h`` (d; default that measured one).

    Parameters
    ----------
    profile : dict
        A profile.json's fields (z in d, u and u_err in √(gd)).
    theta : float
        Degrees.
    h : float, optional
        d: the thickness Fr is taken with (the nominal one, in the nominal convention).

    Returns
    -------
    tuple of float
        h in d; Fr and its 1σ error (from the depth-mean speed's), dimensionless.
    """
    measured, _ = flowing_thickness(profile)
    z, u, u_err = (np.asarray(profile[k], float) for k in ("z", "u", "u_err"))
    mean, err = depth_mean_speed(z, u, measured, u_err)
    h = measured if h is None else h
    return h, float(froude(mean, h, theta)), float(froude(err, h, theta))


def model_froude(theta, h, rheology, density, profile, thickness=None):
    """The law's Fr in its layer of geometric thickness ``h`` (d) at θ (deg), its profile
    averaged over the DEM bins (bin_average) and depth-averaged as the DEM's is, Fr taken
    with ``thickness`` (d; default h: the measured convention; φ̂ h in the nominal one);
    None where the layer does not flow in the model.

    Parameters
    ----------
    theta, h : float
        Degrees; d.
    rheology
        A law's rheology.
    density : float
        The layer's φ/φu in the model (InclinedPlane).
    profile : dict
        The DEM profile whose bins (z, bin in d) the model is read on.
    thickness : float, optional
        d.

    Returns
    -------
    float or None
    """
    flow = solve(InclinedPlane(theta, h, density), rheology)
    if not flow.flowing:
        return None
    centres = np.asarray(profile["z"], float)
    binned = bin_average(flow.z, flow.u, flow.u_surface, h, centres, profile["bin"])
    return float(froude(depth_mean_speed(centres, binned, h)[0], h if thickness is None else thickness, theta))


def flow_rule_test(cases, rheologies, fits, density):
    """(metrics, figure data) of the steady chute cases at the angles with a resolved DEM
    fit, for the laws ``rheologies`` (each divides by its own hstop, law_hstop);
    ``density(tanθ)``: the layer's φ/φu in the model, ``density()`` the material's at rest.

    Parameters
    ----------
    cases : list of DemCase
        Processed runs.
    fits : dict
        {θ (deg): HstopFit} of the reference box (families.hstop.reference_fits).
    density : callable

    Returns
    -------
    metrics : list of Metric
        froude per case and law; the collapse's scatter and beta only with MIN_ANGLES
        angles and MIN_POINTS points (nominal convention).
    data : dict
        {"points": per case (nominal h in d, Fr, x = h/hstop and each law's; "measured":
        the same in the measured convention), "lines": {"dem" or law: Collapse fields},
        "measured": {"lines": the same in the measured convention}, "conventions":
        CONVENTIONS, "left_out": [{case, theta, why}] (steady cases at angles without a
        resolved fit)}.
    """
    resolved = {theta: fit for theta, fit in fits.items() if fit.resolved}
    hstops = {theta: {law: law_hstop(theta, rheology)[0] for law, rheology in rheologies.items()}
              for theta in resolved}
    steady = sorted((case for case in cases if scored_by(case, FAMILY) and steady_flow(case)),
                    key=lambda case: (case.theta, case.h))
    left_out = [{"case": case.name, "theta": case.theta,
                 "why": unresolved_reason(fits[case.theta]) if case.theta in fits else "no arrest trial at this angle"}
                for case in steady if case.theta not in resolved]
    points, metrics = [], []
    for case in (case for case in steady if case.theta in resolved):
        point = _point(case, resolved[case.theta], hstops[case.theta], rheologies, density)
        metrics += _froude_metrics(point)
        points.append(point)
    lines, measured = {}, {}
    if len({pt["theta"] for pt in points}) >= MIN_ANGLES and len(points) >= MIN_POINTS:
        found, lines = _collapse_metrics(points, resolved, rheologies)
        metrics += found
        measured = _lines(convention_view(points, "measured"), resolved, rheologies, 1 / density())
    return metrics, {"points": points, "lines": lines, "measured": {"lines": measured},
                     "conventions": CONVENTIONS, "left_out": left_out}


def _point(case, fit, hstops, rheologies, density):
    """One steady case in both conventions (module docstring): the DEM's (h, Fr ± err, x =
    h/hstop ± the fit's 68 % half-width) and each law's Fr and its own x (``hstops``: {law:
    geometric hstop at θ, d}); in the nominal one also each law's Fr for its layer ± H_UNCERTAINTY."""
    theta, profile, weight = case.theta, case.profile, density(np.tan(np.radians(case.theta)))
    h, fr, fr_err = dem_point(profile, theta, h=case.h)
    measured_h, measured_fr, measured_err = dem_point(profile, theta)
    deposit = fit.hstop / density()
    point = {"case": case.name, "theta": theta, "h": h, "froude": fr, "froude_err": fr_err,
             "x": h / fit.hstop, "x_err": h / fit.hstop * fit.error / fit.hstop,
             "h_profile": float(np.nansum(np.asarray(profile["phi"], float)) * profile["bin"] / PHI_UNITS),
             "models": {}, "measured": {"h": measured_h, "froude": measured_fr, "froude_err": measured_err,
                                        "x": measured_h / deposit, "x_err": measured_h / deposit * fit.error / fit.hstop,
                                        "models": {}}}
    for law, rheology in rheologies.items():
        hstop = hstops[law]
        finite = hstop is not None and np.isfinite(hstop) and hstop > 0
        layer = h / weight
        values = [model_froude(theta, layer + dh, rheology, weight, profile, weight * (layer + dh))
                  for dh in (0.0, -H_UNCERTAINTY, H_UNCERTAINTY)]
        point["models"][law] = {"froude": values[0], "froude_minus": values[1], "froude_plus": values[2],
                                "hstop": hstop, "layer": layer, "x": layer / hstop if finite else None}
        point["measured"]["models"][law] = {"froude": model_froude(theta, measured_h, rheology, weight, profile),
                                            "hstop": hstop, "x": measured_h / hstop if finite else None}
    return point


def convention_view(points, convention):
    """The points as one convention sees them: [{theta, h, froude, froude_err, x, models}]
    (the top-level fields for "nominal", the "measured" ones otherwise)."""
    return points if convention == "nominal" else [{"theta": pt["theta"], **pt["measured"]} for pt in points]


def _froude_metrics(point):
    metrics = []
    for law, model in point["models"].items():
        values = (model["froude"], model["froude_minus"], model["froude_plus"])
        spread = 0.5 * abs(values[2] - values[1]) if None not in values else 0.0
        tolerance = 2 * point["froude_err"] + spread
        metrics.append(Metric(
            FAMILY, point["case"], "froude", law, point["froude"], point["froude_err"], values[0],
            tolerance, within(point["froude"], values[0], tolerance),
            f"2 sigma of the DEM depth-mean speed + model change for its layer +- {H_UNCERTAINTY} d "
            "(nominal thickness: the DEM's grains)",
            None if values[0] is not None else
            f"the model's layer of h = {point['h']:.3g} d does not flow at {point['theta']:g} deg"))
    return metrics


def dem_collapse_draws(points, fits, draws=MC_DRAWS, seed=MC_SEED, scale=1.0):
    """Collapses of the DEM points with hstop(θ) drawn from each angle's fit (HstopFit.draws:
    its profile likelihood) times ``scale`` (the convention's hstop per nominal hstop: 1, or
    φu/φ_rest for the deposit's) and Fr drawn normally about each point (its error): (beta
    array, scatter array).

    Parameters
    ----------
    points : list of dict
        One convention's points (convention_view: theta, h, froude, froude_err).
    fits : dict
        {θ: HstopFit}, resolved at every point's θ.
    draws : int, optional
    seed : int, optional
        The generator's seed (numpy.random.default_rng).
    scale : float, optional

    Returns
    -------
    betas, scatters : numpy.ndarray
        Shape (draws,), dimensionless.
    """
    rng = np.random.default_rng(seed)
    angles = sorted({pt["theta"] for pt in points})
    h = np.array([pt["h"] for pt in points])
    fr = np.array([pt["froude"] for pt in points])
    fr_err = np.array([pt["froude_err"] for pt in points])
    which = np.array([angles.index(pt["theta"]) for pt in points])
    hstop = scale * np.array([fits[theta].draws(draws, rng) for theta in angles])
    betas, scatters = np.empty(draws), np.empty(draws)
    for k in range(draws):
        line = collapse(h / hstop[which, k], fr + fr_err * rng.standard_normal(len(fr)))
        betas[k], scatters[k] = line.beta, line.scatter
    return betas, scatters


def _lines(points, fits, rheologies, scale):
    """{"dem": Collapse fields with beta_err and scatter_err (dem_collapse_draws), law:
    Collapse fields of those with a line} of one convention's points."""
    dem = collapse([pt["x"] for pt in points], [pt["froude"] for pt in points])
    betas, scatters = dem_collapse_draws(points, fits, scale=scale)
    lines = {"dem": {**asdict(dem), "beta_err": float(np.std(betas)), "scatter_err": float(np.std(scatters))}}
    for law in rheologies:
        models = [pt["models"][law] for pt in points]
        if _why_no_collapse(models) is None:
            lines[law] = asdict(collapse([m["x"] for m in models], [m["froude"] for m in models]))
    return lines


def _collapse_metrics(points, fits, rheologies):
    """The collapse metrics (scatter and β) of each law against the DEM's, and the lines
    (nominal convention)."""
    lines, metrics = _lines(points, fits, rheologies, 1.0), []
    dem = lines["dem"]
    for law in rheologies:
        models = [pt["models"][law] for pt in points]
        line, shifted, missing = lines.get(law), [], _why_no_collapse(models)
        if missing is None:
            for key, dh in (("froude_minus", -H_UNCERTAINTY), ("froude_plus", H_UNCERTAINTY)):
                if all(m[key] is not None for m in models):
                    shifted.append(asdict(collapse([(m["layer"] + dh) / m["hstop"] for m in models],
                                                   [m[key] for m in models])))
        for quantity in ("scatter", "beta"):
            value = None if line is None else line[quantity]
            spread = 0.5 * abs(shifted[1][quantity] - shifted[0][quantity]) if len(shifted) == 2 else 0.0
            error = dem[f"{quantity}_err"]
            tolerance = 2 * error + spread
            metrics.append(Metric(
                FAMILY, "collapse", quantity, law, dem[quantity], error, value, tolerance,
                within(dem[quantity], value, tolerance),
                f"2 sigma of the DEM's (Monte Carlo over the P(arrest | h) fits' hstop and the Fr errors) "
                f"+ model change for its layers +- {H_UNCERTAINTY} d", missing))
    return metrics, lines


def _why_no_collapse(models):
    """Why a law has no flow-rule line (None if it has one)."""
    if any(m["x"] is None for m in models):
        return "the law has no finite stopping height at some angle (h/hstop undefined)"
    if any(m["froude"] is None for m in models):
        return "the law's layer does not flow at some (theta, h)"
    return None


class FlowRule(Family):
    """The flow rule Fr against h/hstop (fig. 6); it reads the stopping-height family's
    P(arrest | h) fits."""

    name = FAMILY
    title = "flow rule Fr vs h/hstop (fig. 6)"
    headline = ("froude", "Fr")
    needs = ("hstop",)

    def score(self, cases, rheologies, scoring):
        return flow_rule_test(cases, rheologies, scoring.evidence["hstop"], scoring.density)

    def figure(self, data, folder, drawing):
        if not data["points"]:
            return {}
        save(flow_rule_figure(data, drawing.laws, drawing.parameters), folder / "flow_rule.png")
        return {"Flow rule": folder / "flow_rule.png"}

    def captions(self, data):
        lines, left_out = data["lines"], data.get("left_out", [])
        if not lines and not left_out:
            return {}
        text = []
        if lines:
            absent = undrawn_laws(data["points"], {law for pt in data["points"] for law in pt["models"]})
            text.append(f"Lines Fr = beta h/hstop + c through each set of points ({len(data['points'])} steady "
                        f"layers; {CONVENTIONS['nominal']}, scored): " + line_summary(lines) + "."
                        + "".join(f" {law}: not drawn, it has no finite hstop at these angles (the local law has no "
                                  "finite-size arrest), so no h/hstop." for law in sorted(absent)))
            measured = data.get("measured", {}).get("lines")
            if measured:
                text += ["", f"The same under {CONVENTIONS['measured']} (shown, not scored): "
                         + line_summary(measured) + "."]
        if left_out:
            angles = sorted({row["theta"] for row in left_out})
            text += ["", f"No flow-rule point at {', '.join(f'{t:g}' for t in angles)} deg "
                     f"({len(left_out)} steady layers): its hstop is not resolved ("
                     + "; ".join(f"{t:g} deg: {next(r['why'] for r in left_out if r['theta'] == t)}" for t in angles)
                     + ")."]
        return {"Flow rule": text + [""]}


def line_summary(lines):
    """'DEM beta = ... ± ..., scatter ... ± ... % of the mean Fr; law beta = ..., scatter ... %'
    of one convention's lines."""
    dem = lines["dem"]
    return (f"DEM beta = {dem['beta']:.3g} ± {dem['beta_err']:.2g}, scatter {100 * dem['scatter']:.1f} ± "
            f"{100 * dem['scatter_err']:.1f} % of the mean Fr; "
            + "; ".join(f"{law} beta = {line['beta']:.3g}, scatter {100 * line['scatter']:.1f} %"
                        for law, line in lines.items() if law != "dem"))


def undrawn_laws(points, laws):
    """The `laws` with no point (h/hstop and Fr) in any of the flow rule's `points`: their
    hstop is 0 or not finite, as the local law's."""
    return [law for law in laws if not any(pt["models"][law]["x"] is not None and pt["models"][law]["froude"]
                                           is not None for pt in points)]


def flow_rule_figure(flowrule, laws, parameters):
    """Fig. 6: Fr = ū/√(gh cosθ) against h/hstop(θ), nominal convention: the DEM's (error
    bars: 2σ of Fr, the fit's 68 % half-width in x) and each law's (its own hstop), with
    each one's line; the DEM's points and line in the measured convention in grey crosses
    and a dotted line (shown, not scored). The matplotlib Figure of ``flowrule``
    (comparison.json's "flowrule": points, lines, measured) for the ``laws`` drawn, with
    their set's label ``parameters``."""
    plt = pyplot()
    points, lines = flowrule["points"], flowrule["lines"]
    angles = sorted({pt["theta"] for pt in points})
    fig, ax = plt.subplots(figsize=(6.5, 4.8))
    for pt in points:
        colour = f"C{angles.index(pt['theta'])}"
        ax.errorbar(pt["x"], pt["froude"], xerr=pt["x_err"], yerr=2 * pt["froude_err"], fmt="o", capsize=2, color=colour,
                    label=f"DEM {pt['theta']:g} deg" if pt is next(q for q in points if q["theta"] == pt["theta"]) else None)
        if "measured" in pt:
            ax.plot(pt["measured"]["x"], pt["measured"]["froude"], "x", color=colour, alpha=0.6, ms=4)
        for law in laws:
            model = pt["models"][law]
            if model["x"] is not None and model["froude"] is not None:
                ax.plot(model["x"], model["froude"], MARKERS.get(law, "o"), color=colour, mfc="w", ms=5)
    span = np.linspace(0, 1.1 * max(max(pt["x"] for pt in points),
                                     *[pt["models"][law]["x"] or 0 for pt in points for law in laws]), 20)
    for name, line in lines.items():
        style = "-" if name == "dem" else STYLES.get(name, "-")
        ax.plot(span, line["beta"] * span + line["offset"], style, color="k" if name != "dem" else "0.4",
                label=f"{'DEM' if name == 'dem' else name}: beta = {line['beta']:.3g}, scatter {100 * line['scatter']:.1f} %")
    measured = flowrule.get("measured", {}).get("lines", {}).get("dem")
    if measured:
        ax.plot(span, measured["beta"] * span + measured["offset"], ":", color="0.4",
                label=f"DEM, measured h (x): beta = {measured['beta']:.3g}, scatter {100 * measured['scatter']:.1f} %")
    absent = undrawn_laws(points, laws)
    legend(ax, handles=ax.get_legend_handles_labels()[0] + law_handles([law for law in laws if law not in absent],
                                                                        marker="own"))
    ax.set(xlabel="h / hstop(theta) (nominal h)", ylabel="Fr = u_mean / sqrt(g h cos theta)", xlim=(0, None),
           ylim=(0, None), title=f"flow rule, {parameters} parameters (laws: their own hstop)"
           + (f"\n{', '.join(absent)}: no finite hstop, not drawn" if absent else ""))
    return fig
