"""The concave-profile test (the paper's fig. 7) and the surface-speed test: steady chute
layers at each angle, DEM against every law at the DEM thickness, the model's profile
averaged over the DEM bins.

- family "concave": the shape ratio u(h/2)/u_surface and the surface shear ratio
  (validation.post.chute_data.ChuteShape) per case, and the trend of the shape ratio with
  h at each angle with 3 thicknesses or more;
- family "flow": the surface speed u_surface (√(gd)) per case.

Tolerance: 2σ of the DEM value plus the model's change for h ± H_UNCERTAINTY. Both read
one model solve per (layer, law) (`model_flow`, memoised). θ in degrees, h in d.
"""
import math
from dataclasses import asdict
from functools import lru_cache

import numpy as np

from rheo_model import InclinedPlane, solve
from rheo_model.results import nan_array
from validation.post.chute_data import bin_average, dem_shape, shape_numbers
from validation.scoring.families.base import Family, scored_by
from validation.scoring.figures import MARKERS, STYLES, law_handles, legend, pyplot, save
from validation.scoring.metrics import H_UNCERTAINTY, compared, steady_flow, trend_metric
from validation.scoring.realizations import Realizations, ensembles as realizations_of

FALLBACK_ANGLE = 24.0
"""Degrees: the angle of the (empty) test when no steady chute case is scored."""


def steady_chute_angles(cases, family="concave"):
    """The inclinations (deg, ascending) that have at least one steady flowing case of a
    geometry the `family` scores: each gets its own test."""
    return sorted({case.theta for case in cases if scored_by(case, family) and steady_flow(case)})


@lru_cache(maxsize=1024)
def model_flow(incline, rheology):
    """The law's steady flow on `incline` (rheo_model.solve), solved once for both families."""
    return solve(incline, rheology)


def _model_shape(incline, rheology, profile):
    """The model's ChuteShape on ``incline`` read off the DEM profile's bins (bin_average),
    and its flow; None where the layer does not flow."""
    flow = model_flow(incline, rheology)
    if not flow.flowing:
        return None
    centres = np.asarray(profile["z"], float)
    binned = bin_average(flow.z, flow.u, flow.u_surface, incline.h, centres, profile["bin"])
    return shape_numbers(centres, binned, incline.h), flow


def _layers(cases, family):
    """The steady ensembles (validation.scoring.realizations: the realizations of one
    layer) of a geometry the `family` scores, at every angle, thinnest first: [(ensemble
    name, its steady cases, their DEM ChuteShapes)]."""
    flowing = [case for case in cases if scored_by(case, family) and steady_flow(case)]
    layers = [(name, members, [dem_shape(c.profile) for c in members])
              for name, members in realizations_of(flowing).items()]
    return sorted(layers, key=lambda layer: layer[1][0].h)


def _at(layers, theta):
    """The layers at `theta` (deg)."""
    return [layer for layer in layers if abs(layer[1][0].theta - theta) < 1e-6]


def _dem_values(layers, keys, realizations):
    """{key: {ensemble: RealizationValue}} of the ChuteShape fields `keys` over the layers'
    realizations, one spread model per key fitted on the ensembles of every angle
    (Realizations.values), and {key: that SpreadModel or None}."""
    groups = {name: members for name, members, _ in layers}
    shapes = {c.name: shape for _, members, found in layers for c, shape in zip(members, found)}
    found = {key: realizations.values(key, groups, lambda c, key=key: (getattr(shapes[c.name], key),
                                                                      getattr(shapes[c.name], f"{key}_err")))
             for key in keys}
    return {key: values for key, (values, _) in found.items()}, {key: model for key, (_, model) in found.items()}


def _shape_metrics(family, key, name, dem, h, law, shapes, theta):
    """The metric of `key` (a ChuteShape field) of one ensemble and law: the model at the
    ensemble's mean flowing thickness h (shapes[0]) within 2σ of the DEM value (its
    realizations, `compared`) plus half the model's change over h ± H_UNCERTAINTY."""
    values = [s[0] and getattr(s[0], key) for s in shapes] if all(shapes) else [None]
    change = 0.5 * abs(values[2] - values[1]) if None not in values else 0.0
    return compared(family, name, key, law, dem, values[0], change,
                    f"2 sigma of the DEM error + model change for h +- {H_UNCERTAINTY} d",
                    None if values[0] is not None else
                    f"the model's layer of h = {h:.3g} +- {H_UNCERTAINTY} d does not flow at {theta:g} deg")


def _shapes(h, theta, density, rheology, profile):
    """The model's shape at h, h − H_UNCERTAINTY and h + H_UNCERTAINTY (d)."""
    return [_model_shape(InclinedPlane(theta, h + dh, density), rheology, profile)
            for dh in (0.0, -H_UNCERTAINTY, H_UNCERTAINTY)]


def _mean_h(found):
    """The mean flowing thickness (d) of an ensemble's realizations' ChuteShapes."""
    return float(np.mean([shape.h for shape in found]))


CONCAVE_KEYS = ("shape_ratio", "surface_shear_ratio")


def concave_profile_test(cases, rheologies, theta=24.0, density=1.0, realizations=None):
    """Metrics and figure data for the flowing chute cases at ``theta`` (deg).

    cases: list of DemCase of processed runs; rheologies: {law: rheology};
    density: the layer's φ/φu in the model (InclinedPlane), the DEM material's at θ;
    realizations: validation.scoring.realizations.Realizations (default: no hstop known).
    Shape ratio u(h/2)/u_surface and surface shear ratio (see ChuteShape) per ensemble of
    realizations, DEM (their mean) vs model at the mean DEM thickness, the model averaged
    over the first realization's DEM bins, and at 3 thicknesses or more the trend of the
    shape ratio with h.
    """
    realizations = realizations or Realizations({})
    layers = _layers(cases, "concave")
    dem, _ = _dem_values(layers, CONCAVE_KEYS, realizations)
    metrics, rows = [], []
    for name, members, found in _at(layers, theta):
        profile, h = members[0].profile, _mean_h(found)
        row = {"case": name, "cases": [c.name for c in members],
               "dem": {**asdict(found[0]), "h": h, **{k: dem[k][name].mean for k in CONCAVE_KEYS},
                       **{f"{k}_err": dem[k][name].err for k in CONCAVE_KEYS}},
               "z": profile["z"], "u": profile["u"], "u_err": profile["u_err"], "models": {}}
        for law, rheology in rheologies.items():
            shapes = _shapes(h, theta, density, rheology, profile)
            row["models"][law] = shapes[0] and asdict(shapes[0][0])
            if shapes[0]:
                row["models"][law]["z"], row["models"][law]["u"] = shapes[0][1].z.tolist(), shapes[0][1].u.tolist()
            metrics += [_shape_metrics("concave", k, name, dem[k][name], h, law, shapes, theta) for k in CONCAVE_KEYS]
        rows.append(row)
    if len(rows) >= 3:
        h = [r["dem"]["h"] for r in rows]
        for law in rheologies:
            model = [r["models"][law] and r["models"][law]["shape_ratio"] for r in rows]
            metrics.append(trend_metric("concave", f"theta{theta:g}", "shape_ratio_vs_h", law, h,
                                        [r["dem"]["shape_ratio"] for r in rows],
                                        [r["dem"]["shape_ratio_err"] for r in rows], model, "shape ratio)/dh"))
    return metrics, {"theta": theta, "density": density, "bagnold_shape_ratio": 1 - 0.5 ** 1.5, "cases": rows}


def surface_speed_test(cases, rheologies, theta=24.0, density=1.0, realizations=None):
    """The surface speed u_surface (√(gd)) of the flowing chute ensembles at ``theta``
    (deg), DEM (the mean over realizations, with the realization term) against each law
    (as concave_profile_test); data {theta, cases: [{case (the ensemble), cases, h (d),
    u_surface, u_surface_err, n_realizations, realization_spread, spread_source, models:
    {law: u_surface or None}}], spread_model}."""
    realizations = realizations or Realizations({})
    layers = _layers(cases, "flow")
    dem, model = _dem_values(layers, ("u_surface",), realizations)
    dem, model = dem["u_surface"], model["u_surface"]
    metrics, rows = [], []
    for name, members, found in _at(layers, theta):
        value, h = dem[name], _mean_h(found)
        row = {"case": name, "cases": [c.name for c in members], "h": h, "u_surface": value.mean,
               "u_surface_err": value.err, "n_realizations": value.n, "realization_spread": value.spread,
               "spread_source": value.source, "models": {}}
        for law, rheology in rheologies.items():
            found_shapes = _shapes(h, theta, density, rheology, members[0].profile)
            row["models"][law] = found_shapes[0] and found_shapes[0][0].u_surface
            metrics.append(_shape_metrics("flow", "u_surface", name, value, h, law, found_shapes, theta))
        rows.append(row)
    return metrics, {"theta": theta, "cases": rows, "spread_model": model and model.to_dict()}


def _per_angle(test, family, cases, rheologies, scoring):
    """(metrics, [data per angle]) of `test` at every steady angle (FALLBACK_ANGLE without
    one), the layer weighing the material's φ/φu at μ = tanθ."""
    metrics, data = [], []
    for theta in steady_chute_angles(cases, family) or [FALLBACK_ANGLE]:
        found, figure_data = test(cases, rheologies, theta=theta,
                                  density=scoring.density(math.tan(math.radians(theta))),
                                  realizations=scoring.realizations)
        metrics += found
        data.append(figure_data)
    return metrics, data


class ChuteLayers(Family):
    """A test on the steady chute layers, one per angle (its ``test``: concave_profile_test
    or surface_speed_test); no name, so not a family itself."""

    test = None

    def score(self, cases, rheologies, scoring):
        return _per_angle(type(self).test, self.name, cases, rheologies, scoring)


class ConcaveProfile(ChuteLayers):
    """The concave-profile test (fig. 7)."""

    name, title, headline = "concave", "concave profiles (fig. 7)", ("shape_ratio", "u(h/2)/u_s")
    test = concave_profile_test

    def figure(self, data, folder, drawing):
        made = {}
        for test in data:
            if test["cases"]:
                path = folder / f"concave_profiles_{test['theta']:g}deg.png"
                save(concave_figure(test, drawing.laws, drawing.parameters), path)
                made[f"Concave-profile test, {test['theta']:g} deg"] = path
        return made


class SurfaceSpeed(ChuteLayers):
    """The surface speed of the steady layers (the flow rule's raw number)."""

    name, title, headline = "flow", "surface speeds", ("u_surface", "u_s")
    test = surface_speed_test


def concave_figure(test, laws, parameters):
    """Normalised DEM and model profiles inside the layer (z ≤ h), and the shape ratio
    u(h/2)/u_surface against thickness, at one angle: the matplotlib Figure of ``test``
    (one of comparison.json's "concave" entries, its theta and cases) for the ``laws``
    drawn, with their parameter set's label ``parameters`` ("calibrated" or "paper")."""
    plt = pyplot()
    concave = test["cases"]
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.6))
    for i, row in enumerate(concave):
        h, u_s = row["dem"]["h"], row["dem"]["u_surface"]
        z, u, u_err = nan_array(row["z"]), nan_array(row["u"]), nan_array(row["u_err"])
        inside = z <= h
        ax.errorbar(u[inside] / u_s, z[inside] / h, xerr=2 * u_err[inside] / u_s, fmt="o", ms=2.5,
                    capsize=2, elinewidth=0.8, color=f"C{i}", label=f"DEM h = {h:.1f} d (2 sigma bars)")
        for law, model in row["models"].items():
            if model:
                ax.plot(np.array(model["u"]) / model["u_surface"], np.array(model["z"]) / h,
                        STYLES.get(law, "-"), color=f"C{i}", lw=1.6 if law == "local" else 1.0, zorder=3)
    zeta = np.linspace(0, 1, 50)
    ax.plot(1 - (1 - zeta) ** 1.5, zeta, "-", color="0.75", lw=1.0, zorder=0,
            label="Bagnold (the local law's shape, drawn behind)")
    missing = sorted({law for row in concave for law in laws if not row["models"].get(law)})
    ax.set(xlim=(0, 1.1), ylim=(0, 1.02), xlabel="u / u_surface (DEM bins inside the layer, z <= h)",
           ylabel="z / h", title=f"{test['theta']:g} deg, {parameters} parameters"
           + (f" ({', '.join(missing)}: no steady flow for some h)" if missing else ""))
    handles, _ = ax.get_legend_handles_labels()
    legend(ax, handles=handles + law_handles(laws), loc="upper left")
    h = [r["dem"]["h"] for r in concave]
    ax2.errorbar(h, [r["dem"]["shape_ratio"] for r in concave],
                 yerr=[2 * r["dem"]["shape_ratio_err"] for r in concave], fmt="ko", capsize=3, label="DEM (2 sigma)")
    for law in laws:
        ax2.plot(h, [r["models"][law]["shape_ratio"] if r["models"].get(law) else np.nan for r in concave],
                 STYLES.get(law, "-"), marker=MARKERS.get(law, "o"), color="k", mfc="w", label=f"{law} ({parameters})")
    ax2.axhline(test["bagnold_shape_ratio"], color="0.75", lw=1.0, zorder=0, label="Bagnold (behind)")
    ax2.axhline(0.5, color="0.6", ls=(0, (6, 3)), lw=0.8, zorder=0, label="linear profile")
    ax2.set(xlabel="h / d", ylabel="u(h/2) / u_surface",
            title="profile shape vs thickness" + (" (one steady thickness)" if len(h) == 1 else ""))
    legend(ax2)
    return fig


