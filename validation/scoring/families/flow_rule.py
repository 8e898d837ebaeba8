"""The flow rule (the paper's fig. 6; Pouliquen 1999): the Froude number of steady chute
layers against their thickness over the stopping height at their angle, DEM and every law.

Fr = ū/√(gh cosθ), ū the layer's depth-mean speed (√(gd); the DEM's over its measured
thickness, a law's over its own layer): Pouliquen's rule is the collapse of every (θ, h)
onto one line Fr = β h/hstop(θ) + c. The paper notes that its self-activated model does
not collapse the points onto one line; the DEM decides on this material.

Thickness conventions (issue #29 item 4), the same for the DEM and every law:
- *nominal* (the primary): equivalent masses. h is the nominal thickness, grain volume /
  (φu × base area), of the flowing layer (the case's h) and of hstop (the arrest trials',
  families.hstop). A law's layer holds the same grains: its geometric thickness is h/φ̂,
  φ̂ = φ/φu of the material flowing at tanθ (Scoring.density), so its pressure at the base
  is the DEM's; its Fr is ū/√(h cosθ) with the same nominal h, and its x = h/hstop is its
  layer's thickness over its own hstop (both at the same φ̂: the ratio of its masses).
- *measured* (the alternative): Pouliquen's own. h is the flowing layer's measured
  thickness ∫φdz/φ_bulk (chute_data.flowing_thickness), hstop the deposit's thickness: the
  fit's nominal hstop × φu/φ_rest, φ_rest the material's packing at rest (Scoring.density()
  with no stress ratio: the calibration's slowest point; φu off its material). A law's
  layer is the DEM's measured thickness, its x that over its own hstop.
At 24° the flowing layers' φ_bulk is about 0.49, so the two conventions' h differ by 20 %.
Every metric carries its ``convention``, the measured ones ``alternative``: the nominal
verdict counts the primary convention, the verdict draws each in half of the draws
(validation.scoring.uncertainty).

Metrics (family "flowrule"; quantity names with the suffix "_measured" in the alternative
convention), on each steady *ensemble* (its realizations: the same layer on other seeds,
validation.scoring.realizations), the DEM's Fr their mean with the realization term (the
ensemble's own spread, or the spread model's for fewer than MIN_ENSEMBLE realizations):
- per ensemble, ``flowrule/<ensemble>/froude``: the law's Fr at the DEM's (θ, h) against
  the DEM's (metrics.compared), tolerance 2σ + half the model's change for its layer's
  thickness ± THICKNESS_UNCERTAINTY of the convention: nominal 0 (the layer's mass is
  exact, and the law's layer holds it at the law's own density φ̂, part of what is tested;
  φ̂'s calibration error, about 0.1 %, moves Fr by less than that, against the DEM's 2σ of
  3 % or more), measured H_UNCERTAINTY (the bin uncertainty of ∫φdz/φ_bulk itself);
- ``flowrule/collapse/scatter``: the relative rms scatter of the points about their own
  line, rms(Fr − βx − c)/mean(Fr), x = h/hstop(θ) (the DEM's x from its P(arrest | h) fits,
  each law's from its own hstop(θ)). A law that collapses the points better or worse than
  the DEM does misses it;
- ``flowrule/collapse/beta``: the line's slope β.
Only angles whose fit is resolved (families.hstop.unresolved_reason) give points; the other
steady ensembles are listed with why. DEM errors on the collapse come from a Monte Carlo
over hstop (HstopFit.draws: its profile likelihood) and the Fr errors (normal, with their
realization terms), MC_DRAWS draws from MC_SEED: reproducible. The fits are the
stopping-height family's evidence (families.hstop.reference_fits), handed in by the
pipeline.
"""
from dataclasses import asdict, dataclass, replace

import numpy as np

from rheo_model import InclinedPlane
from validation.post.chute_data import bin_average, depth_mean_speed, flowing_thickness
from validation.scoring.families.base import Family, scored_by
from validation.scoring.families.concave import model_flow
from validation.scoring.families.hstop import law_hstop, unresolved_reason
from validation.scoring.figures import MARKERS, STYLES, law_handles, legend, pyplot, save
from validation.scoring.metrics import H_UNCERTAINTY, TOLERANCE_SIGMAS, Metric, compared, steady_flow, within
from validation.scoring.realizations import Realizations, ensembles

FAMILY = "flowrule"
MC_DRAWS = 4000
MC_SEED = 20091
"""Draws and seed of the DEM collapse's Monte Carlo errors (a fixed seed: the same data
give the same error bars)."""
MIN_ANGLES, MIN_POINTS = 2, 4
"""A collapse needs points at two angles or more, four points or more in all (a line
through two points has no scatter)."""
PRIMARY = "nominal"
CONVENTIONS = {"nominal": "equivalent masses: nominal h (grain volume / (phi_u A)) over the trials' nominal hstop",
               "measured": "Pouliquen (1999): measured h (int phi dz / phi_bulk) over the deposit's hstop "
                           "(nominal hstop x phi_u / phi_rest)"}
"""The thickness conventions (module docstring): PRIMARY first, then the alternative."""
SUFFIX = {"nominal": "", "measured": "_measured"}
"""The metric quantities' suffix per convention (froude, froude_measured, ...)."""
THICKNESS_UNCERTAINTY = {"nominal": 0.0, "measured": H_UNCERTAINTY}
"""d: how far the law's layer may be from the DEM's in each convention (module docstring):
none for the nominal (the mass is exact), a bin's reading for the measured thickness."""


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
    (concave.model_flow: one solve per layer and law for every family) averaged over the DEM
    bins (bin_average) and depth-averaged as the DEM's is, Fr taken with ``thickness`` (d;
    default h: the measured convention; φ̂ h in the nominal one); None where the layer does
    not flow in the model.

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
    flow = model_flow(InclinedPlane(theta, h, density), rheology)
    if not flow.flowing:
        return None
    centres = np.asarray(profile["z"], float)
    binned = bin_average(flow.z, flow.u, flow.u_surface, h, centres, profile["bin"])
    return float(froude(depth_mean_speed(centres, binned, h)[0], h if thickness is None else thickness, theta))


def flow_rule_test(cases, rheologies, fits, density, realizations=None):
    """(metrics, figure data) of the steady chute ensembles at the angles with a resolved
    DEM fit, for the laws ``rheologies`` (each divides by its own hstop, law_hstop), in
    both thickness conventions (module docstring).

    Parameters
    ----------
    cases : list of DemCase
        Processed runs.
    rheologies : dict
        {law: rheology}.
    fits : dict
        {θ (deg): HstopFit} of the reference box (families.hstop.reference_fits).
    density : callable
        density(tanθ): the layer's φ/φu in the model; density(): the material's at rest.
    realizations : Realizations, optional
        The realization axis (Scoring.realizations; default: no hstop known).

    Returns
    -------
    metrics : list of Metric
        froude per ensemble and law; the collapse's scatter and beta only with MIN_ANGLES
        angles and MIN_POINTS points; each in both conventions.
    data : dict
        {"points": per ensemble (case: its name, cases, theta; the nominal convention's h in
        d, froude, froude_err, n_realizations, realization_spread, spread_source, x =
        h/hstop, x_err and models {law: froude, froude_minus, froude_plus, hstop, layer (d),
        x}; "measured": the same in the measured convention), "lines": {"dem" or law:
        Collapse fields} (nominal), "measured": {"lines": the same}, "conventions":
        CONVENTIONS, "left_out": [{case, theta, why}] (ensembles at angles without a
        resolved fit)}.
    """
    resolved = {theta: fit for theta, fit in fits.items() if fit.resolved}
    groups = dict(sorted(ensembles([c for c in cases if scored_by(c, FAMILY) and steady_flow(c)]).items(),
                         key=lambda item: (item[1][0].theta, item[1][0].h)))
    left_out = [{"case": name, "theta": members[0].theta,
                 "why": unresolved_reason(fits[members[0].theta]) if members[0].theta in fits
                 else "no arrest trial at this angle"}
                for name, members in groups.items() if members[0].theta not in resolved]
    points, metrics = _points(groups, resolved, rheologies, density, realizations or Realizations({}))
    lines = {}
    if len({pt["theta"] for pt in points}) >= MIN_ANGLES and len(points) >= MIN_POINTS:
        for convention in CONVENTIONS:
            view = convention_view(points, convention)
            lines[convention] = _lines(view, resolved, rheologies, hstop_scale(convention, density))
            metrics += _collapse_metrics(view, lines[convention], rheologies, convention)
    return metrics, {"points": points, "lines": lines.get(PRIMARY, {}), "measured": {"lines": lines.get("measured", {})},
                     "conventions": CONVENTIONS, "left_out": left_out}


def _points(groups, resolved, rheologies, density, realizations):
    """(points, their Fr metrics in both conventions) of the ensembles ``groups`` ({name:
    [DemCase]}) at the angles of the ``resolved`` fits ({θ: HstopFit})."""
    dem = _dem_values(groups, realizations)
    hstops = {theta: {law: law_hstop(theta, rheology)[0] for law, rheology in rheologies.items()}
              for theta in resolved}
    points, metrics = [], []
    for name, members in ((n, m) for n, m in groups.items() if m[0].theta in resolved):
        theta = members[0].theta
        point = _point(name, members, resolved[theta], {c: dem[c][name] for c in CONVENTIONS}, hstops[theta],
                       rheologies, density)
        metrics += [m for c in CONVENTIONS
                    for m in _froude_metrics(name, convention_view([point], c)[0], dem[c][name][1], c)]
        points.append(point)
    return points, metrics


def hstop_scale(convention, density):
    """The convention's hstop per nominal hstop of the fits: 1 (nominal), or φu/φ_rest =
    1/density() for the deposit's thickness (measured)."""
    return 1.0 if convention == PRIMARY else 1.0 / density()


def _dem_values(groups, realizations):
    """{convention: {ensemble: (its mean DEM thickness h (d), RealizationValue of Fr)}} of
    the steady ensembles ``groups`` ({name: [DemCase]}): each realization's dem_point in the
    convention (nominal: the case's h; measured: its profile's), Realizations.values over
    the ensembles of every angle (one spread model per convention)."""
    found = {c.name: {"nominal": dem_point(c.profile, c.theta, h=c.h), "measured": dem_point(c.profile, c.theta)}
             for members in groups.values() for c in members}
    out = {}
    for convention in CONVENTIONS:
        values, _ = realizations.values("froude" + SUFFIX[convention], groups,
                                        lambda c, convention=convention: found[c.name][convention][1:])
        out[convention] = {name: (float(np.mean([found[c.name][convention][0] for c in members])), values[name])
                           for name, members in groups.items()}
    return out


def _point(name, members, fit, dem, hstops, rheologies, density):
    """One steady ensemble in both conventions: the DEM's h and Fr (``dem``: {convention:
    (h in d, RealizationValue of Fr)}, with its realization term) and x = h/hstop ± the
    fit's 68 % half-width (hstop in the convention, hstop_scale), and each law's side
    (_model_side, on the first realization's bins; ``hstops``: {law: geometric hstop at θ,
    d})."""
    theta, profile = members[0].theta, members[0].profile
    weight = density(np.tan(np.radians(theta)))
    sides = {}
    for convention, (h, value) in dem.items():
        hstop = fit.hstop * hstop_scale(convention, density)
        layer, factor = (h / weight, weight) if convention == PRIMARY else (h, 1.0)
        sides[convention] = {"h": h, "froude": value.mean, "froude_err": value.err, "n_realizations": value.n,
                             "realization_spread": value.spread, "spread_source": value.source,
                             "x": h / hstop, "x_err": h / hstop * fit.error / fit.hstop,
                             "models": {law: _model_side(theta, layer, factor, rheology, weight, profile, hstops[law],
                                                         THICKNESS_UNCERTAINTY[convention])
                                        for law, rheology in rheologies.items()}}
    return {"case": name, "cases": [c.name for c in members], "theta": theta, **sides[PRIMARY],
            "measured": sides["measured"]}


def _model_side(theta, layer, factor, rheology, weight, profile, hstop, dh):
    """A law's side of a point at θ (deg): its Fr in its layer of geometric thickness
    ``layer`` (d) and in layer ∓ ``dh`` (froude_minus, froude_plus: the convention's
    THICKNESS_UNCERTAINTY, d; the same solve when it is 0), Fr taken with ``factor`` × that
    thickness (φ̂ = ``weight``: nominal; 1: measured); its geometric ``hstop`` (d) and
    x = layer/hstop (None where hstop is not finite)."""
    froude = lambda d: model_froude(theta, layer + d, rheology, weight, profile, factor * (layer + d))
    centre = froude(0.0)
    values = [centre, froude(-dh), froude(dh)] if dh else [centre] * 3
    finite = hstop is not None and np.isfinite(hstop) and hstop > 0
    return {"froude": values[0], "froude_minus": values[1], "froude_plus": values[2], "hstop": hstop,
            "layer": layer, "dh": dh, "x": layer / hstop if finite else None}


def convention_view(points, convention):
    """The points as one convention sees them: [{theta, h, froude, froude_err, x, x_err,
    models, ...}] (the top-level fields for PRIMARY, the "measured" ones otherwise)."""
    return points if convention == PRIMARY else [{"theta": pt["theta"], **pt["measured"]} for pt in points]


def _labelled(metric, convention):
    """The metric marked with its thickness convention (Metric.convention, alternative)."""
    return replace(metric, convention=convention, alternative=convention != PRIMARY)


def _froude_metrics(name, point, dem, convention):
    """The Fr metric of each law on one ensemble ``name`` in one convention (``point``: its
    view, convention_view; ``dem``: the DEM's Fr, a RealizationValue), metrics.compared."""
    metrics = []
    for law, model in point["models"].items():
        values = (model["froude"], model["froude_minus"], model["froude_plus"])
        change = 0.5 * abs(values[2] - values[1]) if None not in values else 0.0
        metrics.append(_labelled(compared(
            FAMILY, name, "froude" + SUFFIX[convention], law, dem, values[0], change,
            f"2 sigma of the DEM's Fr + half the model's change for its layer +- {model['dh']:g} d "
            f"({convention} thickness)",
            None if values[0] is not None else
            f"the model's layer of h = {model['layer']:.3g} d does not flow at {point['theta']:g} deg"), convention))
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


MC_SOURCE = (f"Monte Carlo ({MC_DRAWS} draws) over the P(arrest | h) fits' hstop (profile likelihood) and the "
             "points' Fr errors, each with its realization term")
"""The collapse metrics' spread source."""


def _shifted_lines(models):
    """The law's collapse lines for its layers ∓ their dh (its own hstop kept), [] where a
    layer does not flow there."""
    return [asdict(collapse([(m["layer"] + sign * m["dh"]) / m["hstop"] for m in models], [m[key] for m in models]))
            for key, sign in (("froude_minus", -1), ("froude_plus", 1))
            if all(m[key] is not None for m in models)]


def _collapse_metrics(points, lines, rheologies, convention):
    """The collapse metrics (scatter and β) of each law against the DEM's in one convention
    (``points``: its view; ``lines``: its _lines): tolerance 2σ of the DEM's Monte Carlo
    error + half the law's change for its layers ± the convention's THICKNESS_UNCERTAINTY."""
    dem, metrics = lines["dem"], []
    n = sum(pt["n_realizations"] for pt in points)
    for law in rheologies:
        models = [pt["models"][law] for pt in points]
        missing = _why_no_collapse(models)
        shifted = _shifted_lines(models) if missing is None else []
        for quantity in ("scatter", "beta"):
            value = lines[law][quantity] if law in lines else None
            change = 0.5 * abs(shifted[1][quantity] - shifted[0][quantity]) if len(shifted) == 2 else 0.0
            error = dem[f"{quantity}_err"]
            tolerance = TOLERANCE_SIGMAS * error + change
            metrics.append(Metric(
                FAMILY, "collapse", quantity + SUFFIX[convention], law, dem[quantity], error, value, tolerance,
                within(dem[quantity], value, tolerance),
                f"2 sigma of the DEM's (Monte Carlo over the fits' hstop and the Fr errors) + half the model's "
                f"change for its layers +- {THICKNESS_UNCERTAINTY[convention]:g} d ({convention} thickness)", missing,
                n_realizations=n, spread_source=MC_SOURCE, sigmas=TOLERANCE_SIGMAS, allowance=change,
                convention=convention, alternative=convention != PRIMARY))
    return metrics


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
        return flow_rule_test(cases, rheologies, scoring.evidence["hstop"], scoring.density, scoring.realizations)

    def figure(self, data, folder, drawing):
        if not data["points"]:
            return {}
        save(flow_rule_figure(data, drawing.laws, drawing.parameters), folder / "flow_rule.png")
        return {"Flow rule": folder / "flow_rule.png"}

    def captions(self, data):
        points, lines, left_out = data["points"], data["lines"], data.get("left_out", [])
        if not points and not left_out:
            return {}
        text = [f"Thickness conventions: {PRIMARY}, {CONVENTIONS[PRIMARY]} (the primary: the nominal verdict); "
                f"measured, {CONVENTIONS['measured']} (the alternative: not in the nominal verdict, each "
                "convention counted in half of the verdict draws). The DEM's Fr per ensemble of realizations "
                "(mean over seeds; error with the realization spread, measured or the spread model's).", ""]
        if lines:
            absent = undrawn_laws(points, {law for pt in points for law in pt["models"]})
            text.append(f"Lines Fr = beta h/hstop + c through each set of points ({len(points)} steady ensembles; "
                        f"{PRIMARY} thickness): " + line_summary(lines) + "."
                        + "".join(f" {law}: not drawn, it has no finite hstop at these angles (the local law has no "
                                  "finite-size arrest), so no h/hstop." for law in sorted(absent)))
            measured = data.get("measured", {}).get("lines")
            if measured:
                text += ["", "The same in the measured thickness: " + line_summary(measured) + "."]
        elif points:
            text.append(f"{len(points)} flow-rule point(s) at {', '.join(f'{t:g}' for t in sorted({p['theta'] for p in points}))}"
                        f" deg: no collapse line (it needs {MIN_POINTS} points at {MIN_ANGLES} angles or more).")
        if left_out:
            angles = sorted({row["theta"] for row in left_out})
            text += ["", f"No flow-rule point at {', '.join(f'{t:g}' for t in angles)} deg "
                     f"({len(left_out)} steady ensembles): its hstop is not resolved ("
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
    each one's line; the DEM's points and line in the measured convention (the
    alternative) in crosses of their angle's colour and a dotted line. The matplotlib
    Figure of ``flowrule``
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
            ax.plot(pt["measured"]["x"], pt["measured"]["froude"], "x", color=colour, alpha=0.6, ms=4,
                    label="DEM, measured h (alternative)" if pt is points[0] else None)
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
