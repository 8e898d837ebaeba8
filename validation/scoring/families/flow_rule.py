"""The flow rule (the paper's fig. 6; Pouliquen 1999): the Froude number of steady chute
layers against their thickness over the stopping height at their angle, DEM and every law.

Fr = ū/√(gh cosθ) with ū = (1/h)∫₀ʰ u dz (√(gd), h in d): Pouliquen's rule is the collapse
of every (θ, h) onto one line Fr = β h/hstop(θ) + c. The paper notes that its self-activated
model does not collapse the points onto one line; the DEM decides on this material.

Metrics (family "flowrule"):
- per steady case, ``flowrule/<case>/froude``: the law's Fr at the DEM's (θ, h) against the
  DEM's, tolerance 2σ + the model's change for h ± H_UNCERTAINTY;
- ``flowrule/collapse/scatter``: the relative rms scatter of the points about their own
  line, rms(Fr − βx − c)/mean(Fr), x = h/hstop(θ) (the DEM's x from its arrest brackets,
  each law's from its own hstop(θ)). A law that collapses the points better or worse than
  the DEM does misses it;
- ``flowrule/collapse/beta``: the line's slope β.
DEM errors on the collapse come from a Monte Carlo over the hstop brackets (hstop uniform
between the arrested and flowing thickness) and the Fr errors (normal), MC_DRAWS draws
from MC_SEED: reproducible. The brackets are the stopping-height family's evidence
(families.hstop.hstop_brackets), handed in by the pipeline.
"""
from dataclasses import asdict, dataclass

import numpy as np

from rheo_model import InclinedPlane, solve
from validation.post.chute_data import bin_average, depth_mean_speed, flowing_thickness
from validation.scoring.families.base import Family, scored_by
from validation.scoring.families.hstop import law_hstop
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


def dem_point(profile, theta):
    """(h, Fr, Fr_err) of a steady DEM chute profile (h: flowing_thickness).

    Parameters
    ----------
    profile : dict
        A profile.json's fields (z in d, u and u_err in √(gd)).
    theta : float
        Degrees.

    Returns
    -------
    tuple of float
        h in d; Fr and its 1σ error (from the depth-mean speed's), dimensionless.
    """
    h, _ = flowing_thickness(profile)
    z, u, u_err = (np.asarray(profile[k], float) for k in ("z", "u", "u_err"))
    mean, err = depth_mean_speed(z, u, h, u_err)
    return h, float(froude(mean, h, theta)), float(froude(err, h, theta))


def model_froude(theta, h, rheology, density, profile):
    """The law's Fr at (θ, h), its profile averaged over the DEM bins (bin_average) and
    depth-averaged as the DEM's is; None where the layer does not flow in the model.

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

    Returns
    -------
    float or None
    """
    flow = solve(InclinedPlane(theta, h, density), rheology)
    if not flow.flowing:
        return None
    centres = np.asarray(profile["z"], float)
    binned = bin_average(flow.z, flow.u, flow.u_surface, h, centres, profile["bin"])
    return float(froude(depth_mean_speed(centres, binned, h)[0], h, theta))


def flow_rule_test(cases, rheologies, brackets, density):
    """(metrics, figure data) of the steady chute cases at the angles with a DEM arrest
    bracket, for the laws ``rheologies`` (each divides by its own hstop, law_hstop);
    ``density(tanθ)``: the layer's φ/φu in the model.

    Parameters
    ----------
    cases : list of DemCase
        Processed runs.
    brackets : list of dict
        The DEM's arrest brackets (families.hstop.hstop_brackets: theta in deg,
        arrested_h and flowing_h in d).

    Returns
    -------
    metrics : list of Metric
        froude per case and law; the collapse's scatter and beta only with MIN_ANGLES
        angles and MIN_POINTS points.
    data : dict
        {"points": per case (h in d, Fr, x = h/hstop and each law's), "lines": {"dem" or
        law: Collapse fields}}.
    """
    brackets = {row["theta"]: row for row in brackets}
    hstops = {theta: {law: law_hstop(theta, rheology)[0] for law, rheology in rheologies.items()}
              for theta in brackets}
    points, metrics = [], []
    steady = [case for case in cases if scored_by(case, FAMILY) and steady_flow(case) and case.theta in brackets]
    for case in sorted(steady, key=lambda case: (case.theta, case.h)):
        theta = case.theta
        point = _point(case.name, case.profile, theta, brackets[theta], hstops[theta], rheologies,
                       density(np.tan(np.radians(theta))))
        metrics += _froude_metrics(point)
        points.append(point)
    lines = {}
    if len({pt["theta"] for pt in points}) >= MIN_ANGLES and len(points) >= MIN_POINTS:
        found, lines = _collapse_metrics(points, brackets, rheologies)
        metrics += found
    return metrics, {"points": points, "lines": lines}


def _point(name, profile, theta, bracket, hstops, rheologies, density):
    """One steady case: the DEM's (h, Fr ± err, x = h/hstop ± half the bracket's spread)
    and each law's Fr at h and h ± H_UNCERTAINTY, and its own x (``hstops``: {law: hstop at
    θ, d})."""
    h, fr, fr_err = dem_point(profile, theta)
    mid = 0.5 * (bracket["arrested_h"] + bracket["flowing_h"])
    point = {"case": name, "theta": theta, "h": h, "froude": fr, "froude_err": fr_err,
             "x": h / mid, "x_err": h / mid * 0.5 * (bracket["flowing_h"] - bracket["arrested_h"]) / mid,
             "models": {}}
    for law, rheology in rheologies.items():
        values = [model_froude(theta, h + dh, rheology, density, profile) for dh in (0.0, -H_UNCERTAINTY, H_UNCERTAINTY)]
        hstop = hstops[law]
        finite = hstop is not None and np.isfinite(hstop) and hstop > 0
        point["models"][law] = {"froude": values[0], "froude_minus": values[1], "froude_plus": values[2],
                                "hstop": hstop, "x": h / hstop if finite else None}
    return point


def _froude_metrics(point):
    metrics = []
    for law, model in point["models"].items():
        values = (model["froude"], model["froude_minus"], model["froude_plus"])
        spread = 0.5 * abs(values[2] - values[1]) if None not in values else 0.0
        tolerance = 2 * point["froude_err"] + spread
        metrics.append(Metric(
            FAMILY, point["case"], "froude", law, point["froude"], point["froude_err"], values[0],
            tolerance, within(point["froude"], values[0], tolerance),
            f"2 sigma of the DEM depth-mean speed + model change for h +- {H_UNCERTAINTY} d",
            None if values[0] is not None else
            f"the model's layer of h = {point['h']:.3g} d does not flow at {point['theta']:g} deg"))
    return metrics


def dem_collapse_draws(points, brackets, draws=MC_DRAWS, seed=MC_SEED):
    """Collapses of the DEM points with hstop(θ) drawn uniformly in each bracket and Fr
    drawn normally about each point (its error): (beta array, scatter array).

    Parameters
    ----------
    points : list of dict
        flow_rule_test's points (theta, h, froude, froude_err).
    brackets : dict
        {θ: hstop_brackets row}, each with arrested_h and flowing_h (d).
    draws : int, optional
    seed : int, optional
        The generator's seed (numpy.random.default_rng).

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
    lo = np.array([brackets[t]["arrested_h"] for t in angles])
    hi = np.array([brackets[t]["flowing_h"] for t in angles])
    betas, scatters = np.empty(draws), np.empty(draws)
    for k in range(draws):
        hstop = rng.uniform(lo, hi)[which]
        line = collapse(h / hstop, fr + fr_err * rng.standard_normal(len(fr)))
        betas[k], scatters[k] = line.beta, line.scatter
    return betas, scatters


def _collapse_metrics(points, brackets, rheologies):
    """The collapse metrics (scatter and β) of each law against the DEM's, and the lines."""
    dem = collapse([pt["x"] for pt in points], [pt["froude"] for pt in points])
    betas, scatters = dem_collapse_draws(points, brackets)
    errors = {"beta": float(np.std(betas)), "scatter": float(np.std(scatters))}
    lines, metrics = {"dem": {**asdict(dem), "beta_err": errors["beta"], "scatter_err": errors["scatter"]}}, []
    for law in rheologies:
        models = [pt["models"][law] for pt in points]
        line, shifted, missing = None, [], _why_no_collapse(models)
        if missing is None:
            line = collapse([m["x"] for m in models], [m["froude"] for m in models])
            for key, dh in (("froude_minus", -H_UNCERTAINTY), ("froude_plus", H_UNCERTAINTY)):
                if all(m[key] is not None for m in models):
                    shifted.append(collapse([(pt["h"] + dh) / m["hstop"] for pt, m in zip(points, models)],
                                            [m[key] for m in models]))
            lines[law] = asdict(line)
        for quantity in ("scatter", "beta"):
            value = None if line is None else getattr(line, quantity)
            spread = 0.5 * abs(getattr(shifted[1], quantity) - getattr(shifted[0], quantity)) if len(shifted) == 2 else 0.0
            tolerance = 2 * errors[quantity] + spread
            metrics.append(Metric(
                FAMILY, "collapse", quantity, law, getattr(dem, quantity), errors[quantity], value, tolerance,
                within(getattr(dem, quantity), value, tolerance),
                f"2 sigma of the DEM's (Monte Carlo over the hstop brackets and Fr errors) + model "
                f"change for h +- {H_UNCERTAINTY} d", missing))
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
    DEM brackets."""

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
        lines = data["lines"]
        if not lines:
            return {}
        dem = lines["dem"]
        absent = undrawn_laws(data["points"], {law for pt in data["points"] for law in pt["models"]})
        return {"Flow rule": [
            f"Lines Fr = beta h/hstop + c through each set of points ({len(data['points'])} steady "
            f"layers): DEM beta = {dem['beta']:.3g} ± {dem['beta_err']:.2g}, scatter "
            f"{100 * dem['scatter']:.1f} ± {100 * dem['scatter_err']:.1f} % of the mean Fr; "
            + "; ".join(f"{law} beta = {line['beta']:.3g}, scatter {100 * line['scatter']:.1f} %"
                        for law, line in lines.items() if law != "dem") + "."
            + "".join(f" {law}: not drawn, it has no finite hstop at these angles (the local law has no "
                      "finite-size arrest), so no h/hstop." for law in sorted(absent)), ""]}


def undrawn_laws(points, laws):
    """The `laws` with no point (h/hstop and Fr) in any of the flow rule's `points`: their
    hstop is 0 or not finite, as the local law's."""
    return [law for law in laws if not any(pt["models"][law]["x"] is not None and pt["models"][law]["froude"]
                                           is not None for pt in points)]


def flow_rule_figure(flowrule, laws, parameters):
    """Fig. 6: Fr = ū/√(gh cosθ) against h/hstop(θ), the DEM's (error bars: 2σ of Fr, the
    bracket's spread in x) and each law's (its own hstop), with each one's line: the
    matplotlib Figure of ``flowrule`` (comparison.json's "flowrule": points, lines) for the
    ``laws`` drawn, with their set's label ``parameters``."""
    plt = pyplot()
    points, lines = flowrule["points"], flowrule["lines"]
    angles = sorted({pt["theta"] for pt in points})
    fig, ax = plt.subplots(figsize=(6.5, 4.8))
    for pt in points:
        colour = f"C{angles.index(pt['theta'])}"
        ax.errorbar(pt["x"], pt["froude"], xerr=pt["x_err"], yerr=2 * pt["froude_err"], fmt="o", capsize=2, color=colour,
                    label=f"DEM {pt['theta']:g} deg" if pt is next(q for q in points if q["theta"] == pt["theta"]) else None)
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
    absent = undrawn_laws(points, laws)
    legend(ax, handles=ax.get_legend_handles_labels()[0] + law_handles([law for law in laws if law not in absent],
                                                                        marker="own"))
    ax.set(xlabel="h / hstop(theta)", ylabel="Fr = u_mean / sqrt(g h cos theta)", xlim=(0, None), ylim=(0, None),
           title=f"flow rule, {parameters} parameters (laws: their own hstop)"
           + (f"\n{', '.join(absent)}: no finite hstop, not drawn" if absent else ""))
    return fig


