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
from validation.scoring.metrics import H_UNCERTAINTY, Metric, steady_flow, trend_metric, within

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


def _layer(cases, theta, family):
    """The steady cases of a geometry the `family` scores at `theta`, thinnest first, with
    their DEM ChuteShape."""
    flowing = sorted((case for case in cases if scored_by(case, family) and steady_flow(case)
                      and abs(case.theta - theta) < 1e-6),
                     key=lambda case: case.h)
    return [(case, dem_shape(case.profile)) for case in flowing]


def _shape_metrics(family, keys, case, dem, law, shapes, theta):
    """The metrics of `keys` (ChuteShape fields) of one case and law: the model at h
    (shapes[0]) within 2σ of the DEM plus half its change over h ± H_UNCERTAINTY."""
    metrics = []
    for key in keys:
        values = [s[0] and getattr(s[0], key) for s in shapes] if all(shapes) else [None]
        spread = 0.5 * abs(values[2] - values[1]) if None not in values else 0.0
        tolerance = 2 * getattr(dem, f"{key}_err") + spread
        metrics.append(Metric(
            family, case.name, key, law, getattr(dem, key), getattr(dem, f"{key}_err"),
            values[0], tolerance, within(getattr(dem, key), values[0], tolerance),
            f"2 sigma of DEM block errors + model change for h +- {H_UNCERTAINTY} d",
            None if values[0] is not None else
            f"the model's layer of h = {dem.h:.3g} +- {H_UNCERTAINTY} d does not flow at {theta:g} deg"))
    return metrics


def _shapes(dem, theta, density, rheology, profile):
    """The model's shape at h, h − H_UNCERTAINTY and h + H_UNCERTAINTY."""
    return [_model_shape(InclinedPlane(theta, dem.h + dh, density), rheology, profile)
            for dh in (0.0, -H_UNCERTAINTY, H_UNCERTAINTY)]


def concave_profile_test(cases, rheologies, theta=24.0, density=1.0):
    """Metrics and figure data for the flowing chute cases at ``theta`` (deg).

    cases: list of DemCase of processed runs; rheologies: {law: rheology};
    density: the layer's φ/φu in the model (InclinedPlane), the DEM material's at θ.
    Shape ratio u(h/2)/u_surface and surface shear ratio (see ChuteShape), DEM vs model at
    the DEM thickness, the model averaged over the DEM bins, and at 3 thicknesses or more
    the trend of the shape ratio with h.
    """
    metrics, rows = [], []
    for case, dem in _layer(cases, theta, "concave"):
        profile = case.profile
        row = {"case": case.name, "dem": asdict(dem), "z": profile["z"], "u": profile["u"],
               "u_err": profile["u_err"], "models": {}}
        for law, rheology in rheologies.items():
            shapes = _shapes(dem, theta, density, rheology, profile)
            row["models"][law] = shapes[0] and asdict(shapes[0][0])
            if shapes[0]:
                row["models"][law]["z"], row["models"][law]["u"] = shapes[0][1].z.tolist(), shapes[0][1].u.tolist()
            metrics += _shape_metrics("concave", ("shape_ratio", "surface_shear_ratio"), case, dem, law, shapes, theta)
        rows.append(row)
    if len(rows) >= 3:
        h = [r["dem"]["h"] for r in rows]
        for law in rheologies:
            model = [r["models"][law] and r["models"][law]["shape_ratio"] for r in rows]
            metrics.append(trend_metric("concave", f"theta{theta:g}", "shape_ratio_vs_h", law, h,
                                        [r["dem"]["shape_ratio"] for r in rows],
                                        [r["dem"]["shape_ratio_err"] for r in rows], model, "shape ratio)/dh"))
    return metrics, {"theta": theta, "density": density, "bagnold_shape_ratio": 1 - 0.5 ** 1.5, "cases": rows}


def surface_speed_test(cases, rheologies, theta=24.0, density=1.0):
    """The surface speed u_surface (√(gd)) of the flowing chute cases at ``theta`` (deg),
    DEM against each law (as concave_profile_test); data {theta, cases: [{case, h (d),
    u_surface, u_surface_err, models: {law: u_surface or None}}]}."""
    metrics, rows = [], []
    for case, dem in _layer(cases, theta, "flow"):
        row = {"case": case.name, "h": dem.h, "u_surface": dem.u_surface, "u_surface_err": dem.u_surface_err,
               "models": {}}
        for law, rheology in rheologies.items():
            shapes = _shapes(dem, theta, density, rheology, case.profile)
            row["models"][law] = shapes[0] and shapes[0][0].u_surface
            metrics += _shape_metrics("flow", ("u_surface",), case, dem, law, shapes, theta)
        rows.append(row)
    return metrics, {"theta": theta, "cases": rows}


def _per_angle(test, family, cases, rheologies, scoring):
    """(metrics, [data per angle]) of `test` at every steady angle (FALLBACK_ANGLE without
    one), the layer weighing the material's φ/φu at μ = tanθ."""
    metrics, data = [], []
    for theta in steady_chute_angles(cases, family) or [FALLBACK_ANGLE]:
        found, figure_data = test(cases, rheologies, theta=theta,
                                  density=scoring.density(math.tan(math.radians(theta))))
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


