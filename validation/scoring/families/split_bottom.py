"""The split-bottom test (issue #31): the linear split-bottom cell's wide shear zones, the
flow that separates local from non-local laws. Per steady split-bottom case (deck
"split_bottom", its field.json: validation.post.split_field.SplitField) and law, solved on
the same cell (rheo_model SplitBottomCell of the DEM's depth H, ly, v and the material's
density; H is the measured free surface z_surface, where φ falls through half its largest
value above the base's top layer, as the chutes are scored at their measured thickness, and
the deck's fill height h only where z_surface is not finite):

- ``W_surface``: the zone width W at the surface (d), per ensemble of realizations (seeds,
  validation.scoring.realizations): the mean over its seeds, each seed's error the larger
  of the erf fit's and the spread of the per-block fits, combined with the spread over
  seeds (or, for one seed, the spread model's, where one is fitted); tolerance 2σ + half a
  bin;
- ``W_z_chi2``: χ²/n of W(z) over the DEM's fitted heights inside the layer (the model's
  W(z) interpolated to them), each height's σ² = W_z_err² + (bin/2)²;
- ``field_chi2``: χ²/n of the whole u_x(y', z) field, the model read at the DEM bin centres
  (velocity_at, y = ly/4 + y'), each bin's σ² = u_err² + (the model's change over half a
  bin)², over the bins with 0 < z ≤ H;
- per speed v with 3 depths or more, ``W_exponent``: the slope of log W against log H at
  the surface (DEM by least squares weighted by W_err/W, metrics.slope_metric), one point
  per ensemble;
- per depth h run at two speeds or more, ``W_rate_ratio``: W at the fastest over W at the
  slowest speed (the quasi-static check of issue #31: 1 for a rate-independent zone, the
  DEM's within its errors; a regularised local law's zone narrows with V toward the grid,
  rheo_model.antiplane: W ∝ V^(1/3), 1.24 for V doubled at H = 4 d, NGF's 1.01), its error
  from the two W's (each with its realization term), tolerance 2σ: the bins and the fit
  are the same at both speeds, so their reading cancels in the ratio.

The two χ² metrics compare the law with the field of the ensemble's first seed (its field
alone; the bins of two realizations need not coincide), and say so.

A χ²/n metric passes when χ²/n ≤ 1 + 2 sqrt(2/n) (2σ of χ²/n for n independent Gaussian
terms): ``dem`` is its expectation 1 and ``dem_err`` sqrt(2/n). A law without a 2D form
(rheo_model.antiplane GeometryNotDefined: the self-activated model) gets every metric with
model None and ``missing`` "not defined for this geometry: <why>"; a law whose solve fails
(e.g. its zone is too wide for the cell) the same with the solver's sentence.

Units: lengths in d, u in √(gd).
"""
from dataclasses import replace
from functools import lru_cache

import numpy as np

from rheo_model import GeometryNotDefined, SplitBottomCell, solve
from rheo_model.errors import ConvergenceError, ModelValidityError
from validation.scoring.families.base import Family, scored_by
from validation.scoring.figures import MARKERS, STYLES, legend, plain_log_ticks, pyplot, save
from validation.scoring.metrics import Metric, compared, slope_metric
from validation.scoring.realizations import RealizationValue, Realizations, ensembles, seed_of

RESOLUTION = 4.0
"""Grid points per d of the model solves: NGF's W at 4 is within 0.4 % of 8 points per d, the
local law's within 3 % (rheo_model.antiplane.MIN_RESOLUTION), well inside the half-bin
(0.25 d) allowance of W; it halves the cost of a solve against 8 per d."""
CONTOURS = (0.1, 0.5, 0.9)
"""u/(V/2) levels of the figure's contours."""
GUIDE_EXPONENT = 2.0 / 3.0
"""W ∝ H^(2/3): Fenistein & van Hecke's (2003) cylindrical cell, the figure's guide line."""


def steady_field(case):
    """Only finished split-bottom runs that reached steady state, with a field.json, are scored."""
    return (scored_by(case, "split_bottom") and case.status == "finished" and case.steady_reached
            and case.field is not None)


@lru_cache(maxsize=256)
def model_field(cell, rheology):
    """The law's SplitBottomField on `cell`, or the sentence why it has none (str): 'not
    defined for this geometry: ...' for a law without a 2D form."""
    try:
        return solve(cell, rheology, resolution=RESOLUTION)
    except GeometryNotDefined as err:
        return f"not defined for this geometry: {err.reason}"
    except (ModelValidityError, ConvergenceError, ValueError) as err:
        return str(err)


def dem_width(field):
    """(W, σ) at the surface, d: σ the larger of the fit's error and the block spread."""
    errors = [e for e in (field["W_surface_err"], field["W_surface_blocks_err"]) if e is not None and np.isfinite(e)]
    return float(field["W_surface"]), float(max(errors))


def layer_depth(field):
    """H of the model's cell, d: the DEM's free surface z_surface, else the deck's fill h."""
    depth = field.get("z_surface")
    return float(depth) if depth is not None and np.isfinite(depth) else float(field["h"])


def chi2_metric(name, quantity, law, n, residuals, what, missing=None):
    """χ²/n of the n normalised `residuals` (None: the law has none, `missing` says why) as a
    Metric (module doc's pass rule)."""
    if n == 0:
        return Metric("split_bottom", name, quantity, law, 1.0, None, None, None, False,
                      f"chi2/n of {what}", missing or "no DEM point to compare")
    spread = float(np.sqrt(2.0 / n))
    value = None if residuals is None else float(np.mean(np.square(residuals)))
    return Metric("split_bottom", name, quantity, law, 1.0, spread, value, 2 * spread,
                  value is not None and bool(value <= 1 + 2 * spread),
                  f"chi2/n of {what} over {n} points: passes at <= 1 + 2 sqrt(2/n) (2 sigma of chi2/n)", missing)


def _grid(field, key):
    return np.array([[np.nan if v is None else v for v in row] for row in field[key]], float)


def _height_points(field):
    """The DEM's fitted heights 0 < z ≤ H (a mask over field z)."""
    z, w, err = (np.array([np.nan if v is None else v for v in field[k]], float) for k in ("z", "W_z", "W_z_err"))
    return np.isfinite(w) & np.isfinite(err) & (z > 0) & (z <= layer_depth(field))


def _field_points(field):
    """The DEM bins with a velocity and an error, 0 < z ≤ H (a mask over (n_y, n_z))."""
    u, err = _grid(field, "u"), _grid(field, "u_err")
    zz = np.broadcast_to(np.asarray(field["z"], float), u.shape)
    return np.isfinite(u) & np.isfinite(err) & (err > 0) & (zz > 0) & (zz <= layer_depth(field))


def _height_residuals(field, model):
    """(W_model − W_dem)/σ at the DEM's fitted heights (_height_points)."""
    z, w, err = (np.array([np.nan if v is None else v for v in field[k]], float) for k in ("z", "W_z", "W_z_err"))
    use = _height_points(field)
    model_w = np.interp(z[use], model.profile.heights, model.profile.widths)
    return (model_w - w[use]) / np.sqrt(err[use] ** 2 + (field["bin"] / 2) ** 2)


def _field_residuals(field, model):
    """(u_model − u_dem)/σ over the DEM bins with 0 < z ≤ H (model by velocity_at at the
    bin centres, y = ly/4 + y')."""
    ly, half = field["ly"], field["bin"] / 2
    yy, zz = np.meshgrid(np.asarray(field["y"], float), np.asarray(field["z"], float), indexing="ij")
    u, err = _grid(field, "u"), _grid(field, "u_err")
    use = _field_points(field)
    y, z = yy[use] + ly / 4, zz[use]
    at = model.velocity_at(y, z)
    reading = 0.5 * np.abs(model.velocity_at(y + half, z) - model.velocity_at(y - half, z))
    return (at - u[use]) / np.sqrt(err[use] ** 2 + reading ** 2)


def case_metrics(name, members, width, law, model):
    """W at the surface (the ensemble's `width`, a RealizationValue), W(z)'s χ² and the
    field's χ² (on the first seed's field) of one ensemble `name` of cases `members` and
    law (`model`: a SplitBottomField or the reason it has none)."""
    field = members[0].field
    on = f" (seed {seed_of(members[0])}'s field)" if len(members) > 1 else ""
    missing = model if isinstance(model, str) else None
    solved = lambda residuals: None if missing else residuals(field, model)
    return [compared("split_bottom", name, "W_surface", law, width, None if missing else model.zone_width,
                     field["bin"] / 2, "2 sigma of the DEM W (each seed's: the larger of fit and block "
                     "errors) + half a bin (the bin width's reading)", missing),
            chi2_metric(name, "W_z_chi2", law, int(_height_points(field).sum()), solved(_height_residuals),
                        f"W(z) at the DEM heights{on}, sigma^2 = W_z_err^2 + (bin/2)^2", missing),
            chi2_metric(name, "field_chi2", law, int(_field_points(field).sum()), solved(_field_residuals),
                        f"u_x(y, z){on}, the model at the DEM bin centres, sigma^2 = u_err^2 + (model change "
                        "over half a bin)^2", missing)]


def exponent_metrics(rows, laws):
    """The exponent of W(H) at the surface per speed v with 3 depths or more, DEM vs each law."""
    metrics = []
    for v in sorted({r["v"] for r in rows}):
        group = sorted((r for r in rows if r["v"] == v), key=lambda r: r["H"])
        if len({r["H"] for r in group}) < 3:
            continue
        x = np.log([r["H"] for r in group])
        y = np.log([r["W"] for r in group])
        sigma = [r["W_err"] / r["W"] for r in group]
        reading = group[0]["bin"] / 2 / float(np.median([r["W"] for r in group]))
        for law in laws:
            model = [r["models"][law].get("W") for r in group]
            metric = slope_metric("split_bottom", f"v_{v:g}", "W_exponent", law, x, y, sigma,
                                  [None if m is None else float(np.log(m)) for m in model],
                                  "log W)/dlog H", reading)
            reasons = {r["models"][law]["missing"] for r in group if "missing" in r["models"][law]}
            metrics.append(replace(metric, missing="; ".join(sorted(reasons))) if reasons else metric)
    return metrics


def rate_metrics(rows, laws):
    """W at the fastest over W at the slowest speed per deck depth h run at two speeds or
    more, DEM vs each law (module doc)."""
    metrics = []
    for h in sorted({r["h"] for r in rows}):
        group = sorted((r for r in rows if r["h"] == h), key=lambda r: r["v"])
        if len({r["v"] for r in group}) < 2:
            continue
        slow, fast = group[0], group[-1]
        ratio = fast["W"] / slow["W"]
        err = ratio * float(np.hypot(fast["W_err"] / fast["W"], slow["W_err"] / slow["W"]))
        dem = RealizationValue(ratio, err, min(fast["n_realizations"], slow["n_realizations"]), None,
                               f"W of {fast['case']} over W of {slow['case']}, each with its realization "
                               f"term ({fast['spread_source']}; {slow['spread_source']})", (), ())
        for law in laws:
            w_fast, w_slow = fast["models"][law].get("W"), slow["models"][law].get("W")
            missing = "; ".join(sorted({m["missing"] for m in (fast["models"][law], slow["models"][law])
                                        if "missing" in m})) or None
            model = None if missing else w_fast / w_slow
            metrics.append(compared("split_bottom", f"h{h:g}_v{fast['v']:g}_over_v{slow['v']:g}", "W_rate_ratio",
                                    law, dem, model, 0.0, "2 sigma of the ratio (the same bins and fit at "
                                    "both speeds: no reading term)", missing))
    return metrics


def _model_record(model):
    """The figure's record of a law's field: y' (d, from the split), z, u, W, W(z); or its reason."""
    if isinstance(model, str):
        return {"missing": model}
    return {"y": (model.y - model.parameters["ly"] / 4).tolist(), "z": model.z.tolist(), "u": model.u.tolist(),
            "W": model.zone_width, "heights": model.profile.heights.tolist(),
            "widths": model.profile.widths.tolist()}


def split_bottom_test(cases, rheologies, density=1.0, realizations=None):
    """Every law on every ensemble of steady split-bottom cases (module doc).

    Parameters
    ----------
    cases : list of DemCase
    rheologies : dict
        {law: rheology}.
    density : float, optional
        φ/φu of the layer in the model.
    realizations : Realizations, optional
        The scoring's (default: no spread model).

    Returns
    -------
    metrics : list of Metric
    data : dict
        {"density", "laws", "cases": per ensemble its name, its cases, H (the mean over its
        seeds), v, ly, bin, the first seed's DEM field (y', z, u, u_err as (n_y, n_z)) and
        W(z), W ± W_err with n_realizations, realization_spread and spread_source, and each
        law's record ("missing": why)}.
    """
    groups = ensembles([c for c in cases if steady_field(c)])
    widths, _ = (realizations or Realizations({})).values("W_surface", groups, lambda c: dem_width(c.field))
    metrics, rows = [], []
    for name, members in sorted(groups.items(), key=lambda g: (g[1][0].field["v"], layer_depth(g[1][0].field))):
        field, width = members[0].field, widths[name]
        depth = float(np.mean([layer_depth(c.field) for c in members]))
        cell = SplitBottomCell(depth, float(field["ly"]), float(field["v"]), density)
        row = {"case": name, "cases": [c.name for c in members], "H": cell.H, "h": field["h"], "v": field["v"],
               "ly": field["ly"],
               "bin": field["bin"], "y": field["y"], "z": field["z"], "u": field["u"], "u_err": field["u_err"],
               "W": width.mean, "W_err": width.err, "n_realizations": width.n,
               "realization_spread": width.spread, "spread_source": width.source,
               "W_z": field["W_z"], "W_z_err": field["W_z_err"], "models": {}}
        for law, rheology in rheologies.items():
            model = model_field(cell, rheology)
            row["models"][law] = _model_record(model)
            metrics += case_metrics(name, members, width, law, model)
        rows.append(row)
    metrics += exponent_metrics(rows, list(rheologies)) + rate_metrics(rows, list(rheologies))
    return metrics, {"density": density, "laws": list(rheologies), "cases": rows}


class SplitBottom(Family):
    """The split-bottom shear zones (issue #31)."""

    name = "split_bottom"
    title = "split-bottom shear zones"
    headline = ("W_surface", "W")

    def cases(self, dataset):
        return [case for case in dataset.every if steady_field(case)]

    def score(self, cases, rheologies, scoring):
        return split_bottom_test(cases, rheologies, density=scoring.density(), realizations=scoring.realizations)

    def figure(self, data, folder, drawing):
        if not data["cases"]:
            return {}
        save(split_bottom_figure(data["cases"], drawing.laws, drawing.parameters), folder / "split_bottom.png")
        return {"Split-bottom shear zones": folder / "split_bottom.png"}

    def captions(self, data):
        absent = sorted({(law, m["missing"]) for row in data["cases"] for law, m in row["models"].items()
                         if "missing" in m})
        lines = ["Fields u/(V/2) on the (y', z) plane (y' the distance from the split), contours at "
                 + ", ".join(f"{c:g}" for c in CONTOURS) + "; left column the DEM (the ensemble's first "
                 "seed's field), then each law on the same cell; the rows are the depth series' "
                 "shallowest and deepest ensembles. Last panel: the surface width W against H (DEM with 2 sigma bars, the "
                 f"laws' lines with markers), the dashed line H^({GUIDE_EXPONENT:.3g})."]
        lines += [f"- {law}: not drawn, {why}" for law, why in absent]
        return {"Split-bottom shear zones": lines}


def _mirrored(record):
    """(y', z, u) of a law's half-cell field mirrored to both sides of the split (u odd)."""
    y, u = np.asarray(record["y"]), np.asarray(record["u"])
    return np.concatenate([-y[:0:-1], y]), np.asarray(record["z"]), np.concatenate([-u[:, :0:-1], u], axis=1)


def split_bottom_figure(cases, laws, parameters):
    """Two depths of the depth series (the speed with the most depths: its shallowest and
    deepest ensemble) as rows of fields u/(V/2), DEM then each law, and W(H) of every speed
    on log-log axes with the H^(2/3) guide. Returns the matplotlib Figure."""
    plt = pyplot()
    series_v = max({r["v"] for r in cases}, key=lambda v: sum(r["v"] == v for r in cases))
    series = sorted((r for r in cases if r["v"] == series_v), key=lambda r: r["H"])
    shown = [series[0]] + ([series[-1]] if len(series) > 1 else [])
    columns = 1 + len(laws)
    fig, axes = plt.subplots(len(shown), columns + 1, figsize=(3.2 * (columns + 1), 2.8 * len(shown)), squeeze=False)
    for i, row in enumerate(shown):
        _field_row(axes[i, :columns], row, laws)
        axes[i, columns].axis("off")
    axes[0, columns].axis("on")
    _width_panel(axes[0, columns], cases, laws, parameters)
    fig.tight_layout()
    return fig


def _field_row(axes, row, laws):
    """One ensemble's fields u/(V/2): the DEM's (its first seed's), then each law's or 'not defined'."""
    half = row["v"] / 2
    u = np.array([[np.nan if v is None else v for v in r] for r in row["u"]], float).T / half
    panels = [("DEM", np.asarray(row["y"]), np.asarray(row["z"]), u)]
    for law in laws:
        record = row["models"][law]
        panels.append((law, *(_mirrored(record)[:2]), _mirrored(record)[2] / half) if "u" in record
                      else (law, None, None, None))
    for ax, (label, y, z, values) in zip(axes, panels):
        ax.set(title=f"{label}, H = {row['H']:.3g} d, V = {row['v']:g}", xlabel="y' / d", ylabel="z / d")
        if values is None:
            ax.text(0.5, 0.5, "not defined\n(see caption)", ha="center", va="center", transform=ax.transAxes)
            ax.set(xticks=[], yticks=[])
            continue
        ax.pcolormesh(y, z, values, vmin=-1, vmax=1, cmap="RdBu_r", shading="nearest")
        ax.contour(y, z, np.abs(values), levels=CONTOURS, colors="k", linewidths=0.7)
        ax.set_ylim(0, row["H"] + row["bin"])


def _width_panel(ax, cases, laws, parameters):
    """W at the surface against H: the DEM per speed (filled: the slowest; 2σ bars), each
    law in one colour per law (hollow markers at the faster speeds), the H^(2/3) guide."""
    for k, v in enumerate(sorted({r["v"] for r in cases})):
        group = [r for r in cases if r["v"] == v]
        ax.errorbar([r["H"] for r in group], [r["W"] for r in group], yerr=[2 * r["W_err"] for r in group],
                    fmt="o", mfc="k" if k == 0 else "w", mec="k", ecolor="k", capsize=3,
                    label=f"DEM, V = {v:g} (2 sigma)")
        for law in laws:
            w = [r["models"][law].get("W", np.nan) for r in group]
            if np.isfinite(w).any():
                ax.plot([r["H"] for r in group], w, STYLES.get(law, "-"), marker=MARKERS.get(law, "s"),
                        color=f"C{laws.index(law)}", mfc=None if k == 0 else "w", label=f"{law}, V = {v:g}")
    h = np.array(sorted({r["H"] for r in cases}))
    h = np.linspace(0.8 * h.min(), 1.25 * h.max(), 20)
    anchor = cases[0]
    ax.plot(h, anchor["W"] * (h / anchor["H"]) ** GUIDE_EXPONENT, "k--", lw=0.7, label="H^(2/3)")
    ax.set(xscale="log", yscale="log", xlabel="H / d", ylabel="W at the surface / d",
           title=f"W(H), {parameters} parameters")
    plain_log_ticks(ax.xaxis, sorted({round(float(r["h"])) for r in cases}))   # the decks' depths: the
    # measured surfaces of two speeds at one depth (4.27, 4.29 d) overprint
    plain_log_ticks(ax.yaxis, [0.5, 1, 2, 3, 5, 8])
    legend(ax, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)   # beside: the local law's points lie low
