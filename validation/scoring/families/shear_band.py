"""The shear-band test (the paper's fig. 8): plane shear under a plate driven over a
gravity bed. Per case and law: the band width δ at the DEM plate speed, the creeping
tail's decay length, and the plate friction μ0 the model needs for that speed; at each P0
with 3 plate speeds or more, the slope dδ/dlog10 u_plate (a band that stays finite as
u_plate → 0 has a small slope; the local law's, which collapses, a large one). δ and the
tail length in d, μ0 dimensionless, P0 in ρgd, speeds in √(gd).
"""
from dataclasses import asdict

import numpy as np

from rheo_model.geometries import decay_length
from rheo_model.results import nan_array
from rheo_model.steady_flow import solve_plate_speed
from validation.post.shear_data import plate_speed, shear_band
from validation.scoring.families.base import Family, scored_by
from validation.scoring.figures import MARKERS, STYLES, law_handles, legend, plain_log_ticks, pyplot, save
from validation.scoring.metrics import Metric, compared, slope_metric, steady_flow, within
from validation.scoring.realizations import Realizations, ensembles as realizations_of

BAND_READING = 0.5
"""d: the reading error of a band width δ taken on 0.5 d bins, a quarter bin at each end of
the speed range (0.25 d + 0.25 d) on top of the DEM u errors at δ."""


def shear_band_test(cases, rheologies, density=1.0, realizations=None):
    """Plane shear under gravity: band width δ at the DEM plate speed, creeping-tail length,
    and the plate friction μ0 the model needs for that speed, per ensemble of realizations
    (validation.scoring.realizations) and law; the slope dδ/dlog10 u_plate at each P0 with
    3 or more speeds (a band that stays finite as u_plate → 0 has a small slope; the local
    law's, which collapses, a large one). ``cases``: DemCase of processed runs (the plate's
    speed is read off their thermo series); ``density`` the bed's φ/φu in the model
    (PlaneShearGravity); ``realizations``: Realizations (default: none known).

    With a velocity drive the plate speed is the input, so μ0, the friction that speed
    needs, is the speed-like quantity: δ and μ0 carry the realization term (measured on an
    ensemble, else the spread model fitted on the family's ensembles).

    Returns
    -------
    metrics : list of Metric
        δ and the tail length in d, μ0 dimensionless.
    data : dict
        {"density", "cases": per ensemble its p0 (ρgd), the first realization's DEM
        ShearBand and profile with the ensemble's δ and μ0, each law's model band}.
    """
    realizations = realizations or Realizations({})
    steady = [case for case in cases if scored_by(case, "shear") and steady_flow(case)]
    groups = realizations_of(steady)
    bands = {case.name: _dem_band(case) for case in steady}
    dem = {key: realizations.values(key, groups, lambda c, key=key: (getattr(bands[c.name][1], key),
                                                                    getattr(bands[c.name][1], f"{key}_err")))[0]
           for key in ("band_width", "mu0")}
    metrics, rows = [], []
    for name, members in groups.items():
        us, band = bands[members[0].name]
        profile, p0 = members[0].profile, members[0].geometry["p0"]
        row = {"case": name, "cases": [c.name for c in members], "p0": p0,
               "dem": {**asdict(band), **{k: dem[k][name].mean for k in dem},
                       **{f"{k}_err": dem[k][name].err for k in dem}},
               "z": profile["z"], "u": profile["u"], "u_err": profile["u_err"], "models": {}}
        for law, rheology in rheologies.items():
            row["models"][law] = _model_band(p0, us, rheology, density, band)
            metrics += _band_metrics(name, law, band, {k: dem[k][name] for k in dem}, row["models"][law])
        rows.append(row)
    metrics += _band_width_slopes(rows, rheologies)
    return metrics, {"density": density, "cases": rows}


def _dem_band(case):
    """(plate speed √(gd), ShearBand) of one steady realization; a stress-driven plate
    (geometry us None, mu0 set) is scored at its measured speed."""
    p0, start = case.geometry["p0"], case.steady["from_step"] or 0
    us = case.geometry["us"] or plate_speed(case.thermo, start)[0]
    return us, shear_band(case.profile, case.thermo, us, p0, from_step=start)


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


def _band_metrics(name, law, band, dem, model):
    """Band width and plate friction of one ensemble (``dem``: their RealizationValues) and,
    where the first realization's DEM resolves it, its tail length."""
    why = lambda key, text=None: None if model.get(key) is not None else model.get("error", text)
    metrics = [
        compared("shear", name, "band_width", law, dem["band_width"], model.get("band_width"), 0.5,
                 "2 sigma of the DEM delta (u errors at delta) + half a bin (0.25 d) each side",
                 why("band_width", "the model's u never falls to 0.1 u_plate in the bed")),
        compared("shear", name, "plate_friction", law, dem["mu0"], model.get("mu0"), 0.005,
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
            "the model fitted on the same u window; the first realization's",
            why("tail_length", f"the model's u has fewer than 3 points in the DEM's fit window "
                               f"{band.tail_lower:.2g}-{band.tail_upper:.2g} (a local law's "
                               "flow stops at a finite depth: no creeping tail)"),
            1, None, "the first realization's (a decay length's realization spread is not measured)"))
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
            metrics.append(slope_metric("shear", f"p0_{p0:g}", "band_width_vs_log_u_plate", law, x,
                                        [r["dem"]["band_width"] for r in group],
                                        [r["dem"]["band_width_err"] for r in group], model,
                                        "delta)/dlog10 u_plate", BAND_READING))
    return metrics


class ShearBand(Family):
    """The shear band under a plate (fig. 8)."""

    name = "shear"
    title = "shear band under a plate (fig. 8)"
    headline = ("band_width", "band width")

    def score(self, cases, rheologies, scoring):
        return shear_band_test(cases, rheologies, density=scoring.density(), realizations=scoring.realizations)

    def figure(self, data, folder, drawing):
        if not data["cases"]:
            return {}
        save(shear_figure(data["cases"], drawing.laws, drawing.parameters), folder / "shear_band.png")
        return {"Shear-band test": folder / "shear_band.png"}

    def captions(self, data):
        if not data["cases"]:
            return {}
        return {"Shear-band test": [
            "DEM bars: 2 sigma. In the creeping-tail panel (log axis) a DEM bin whose 2 sigma bar reaches "
            f"below 1/{TAIL_BAR_FLOOR:g} of its speed is drawn as a hollow marker without its bar (it "
            "would run off the axis and swamp the tail); the dotted vertical lines are each run's DEM "
            "noise floor. Model values are markers joined by lines (one marker: a single plate speed "
            "with a value).", *_absent_lines(data["cases"]), ""]}


def _absent_lines(cases):
    """One caption line per law and reason where the law has no value at some case (e.g. a
    plate speed above the model's largest at that P0), naming the cases."""
    absent = {}
    for case in cases:
        for law, model in case["models"].items():
            if "error" in model:
                absent.setdefault((law, model["error"]), []).append(case["case"])
    return [f"- {law}: not drawn at {', '.join(names)}: {why}" for (law, why), names in sorted(absent.items())]


TAIL_BAR_FLOOR = 3.0
"""The creeping-tail panel masks the bar of a DEM bin whose lower 2σ end is below
u / TAIL_BAR_FLOOR (relative error above 1/3: on a log axis the bar runs decades down)."""


def shear_figure(cases, laws, parameters):
    """Plane shear under a plate: velocity profiles (linear and log) and the band width δ
    (d) against plate speed (√(gd)), on a 2 x 2 grid; the fourth panel is the plate
    friction. ``cases``: comparison.json's shear cases; ``laws``, ``parameters`` (its
    label): as the other figures'. Returns the matplotlib Figure."""
    plt = pyplot()
    fig, ((ax, ax_log), (ax_d, ax_mu)) = plt.subplots(2, 2, figsize=(11, 8.5))
    _profile_panels(ax, ax_log, cases, laws, parameters)
    _plate_speed_panels(ax_d, ax_mu, cases, laws, parameters)
    return fig


def _profile_panels(ax, ax_log, cases, laws, parameters):
    """u/u_plate against depth below the plate (d), linear (`ax`) and log (`ax_log`, the
    creeping tail, bars masked past TAIL_BAR_FLOOR), DEM bars 2σ, models as lines."""
    from matplotlib.ticker import LogLocator, NullFormatter

    for i, row in enumerate(cases):
        u_p = row["dem"]["u_plate"]
        u, z, u_err = nan_array(row["u"]) / u_p, nan_array(row["z"]), 2 * nan_array(row["u_err"]) / u_p
        ax.errorbar(u, z, xerr=u_err, fmt="o", ms=2, capsize=1.5, color=f"C{i}",
                    label=f"DEM P0 = {row['p0']:g}, u_plate = {u_p:g}")
        resolved = u - u_err >= u / TAIL_BAR_FLOOR
        ax_log.errorbar(u[resolved], z[resolved], xerr=u_err[resolved], fmt="o", ms=2, capsize=1.5, color=f"C{i}")
        ax_log.plot(u[~resolved], z[~resolved], "o", ms=2.5, mfc="w", color=f"C{i}")
        for a in (ax, ax_log):
            for law, model in row["models"].items():
                if "u" in model:
                    a.plot(np.array(model["u"]) / u_p, model["z"], STYLES.get(law, "-"), color=f"C{i}")
        if row["dem"]["noise_floor"]:
            ax_log.axvline(row["dem"]["noise_floor"] / u_p, color=f"C{i}", lw=0.6, ls=":",
                           label=f"DEM noise floor, P0 = {row['p0']:g}, u_plate = {u_p:g}")
    ax.set(xlabel="u / u_plate", ylabel="depth below plate / d", ylim=(16, 0),
           title=f"shear band, {parameters} parameters")
    ax_log.set(xscale="log", xlim=(1e-5, 2), xlabel="u / u_plate (dotted: DEM noise floor)", ylim=(16, 0),
               title="creeping tail (hollow: DEM bars > u/3, masked)")
    ax_log.xaxis.set_major_locator(LogLocator(numticks=7))
    ax_log.xaxis.set_minor_formatter(NullFormatter())
    handles, _ = ax.get_legend_handles_labels()
    legend(ax, handles=handles + law_handles(laws), loc="lower right")
    legend(ax_log, loc="lower left")


def _plate_speed_panels(ax_d, ax_mu, cases, laws, parameters):
    """The band width δ (d) and the plate friction τ0/P0 against u_plate (√(gd)), one colour
    per confining pressure P0; DEM bars 2σ, models as open markers joined by lines."""
    for j, p0 in enumerate(sorted({r["p0"] for r in cases})):
        group = sorted((r for r in cases if r["p0"] == p0), key=lambda r: r["dem"]["u_plate"])
        u = [r["dem"]["u_plate"] for r in group]
        ax_d.errorbar(u, [r["dem"]["band_width"] for r in group], yerr=[2 * r["dem"]["band_width_err"] for r in group],
                      fmt="o", capsize=2, color=f"C{j}", label=f"DEM P0 = {p0:g}")
        ax_mu.errorbar(u, [r["dem"]["mu0"] for r in group], yerr=[2 * r["dem"]["mu0_err"] for r in group],
                       fmt="o", capsize=2, color=f"C{j}", label=f"DEM P0 = {p0:g}")
        for law in laws:
            for a, key in ((ax_d, "band_width"), (ax_mu, "mu0")):
                a.plot(u, [r["models"][law].get(key, np.nan) for r in group], STYLES.get(law, "-"),
                       marker=MARKERS.get(law, "o"), mfc="w", ms=5, color=f"C{j}")
    for a, label, title in ((ax_d, "band width delta / d (u = 10 % of u_plate)", "band width"),
                            (ax_mu, "plate friction tau0 / P0", "plate friction")):
        a.set(xscale="log", xlabel="u_plate / sqrt(g d)", ylabel=label, title=f"{title}, {parameters} parameters")
        plain_log_ticks(a.xaxis, sorted({r["dem"]["u_plate"] for r in cases}))
        handles, _ = a.get_legend_handles_labels()
        legend(a, handles=handles + law_handles(laws, marker="own"))


