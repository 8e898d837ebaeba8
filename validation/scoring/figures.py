"""The report's figures (`rheo validate`), drawn from its data file comparison.json and its
leaderboard: the concave-profile test per angle, hstop(θ), the flow rule, the shear band,
the calibration's μ(I) and the leaderboard. Units as in the data: lengths in d,
velocities in √(gd), stresses in ρgd, angles in degrees.

Every figure names the parameter set of its model curves, has every curve in a legend
(line style = law, colour = DEM case), and draws DEM error bars at 2σ."""
import numpy as np

from rheo_model.results import nan_array
from validation.scoring import verdict
from validation.scoring.comparison import hstop_metric_name

STYLES = {"local": ":", "nonlocal": "--", "ngf": "-."}
"""One line style per law, the same in every figure (a law missing here gets '-')."""
MARKERS = {"local": "v", "nonlocal": "s", "ngf": "D"}
"""One open marker per law where a law's values are points (a law missing here gets 'o')."""
DPI = 110


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _law_handles(laws, marker=None):
    """Legend proxies: one black line per law in its style (and `marker`, if given; "own":
    the law's own hollow marker, MARKERS)."""
    from matplotlib.lines import Line2D
    return [Line2D([], [], color="k", ls=STYLES.get(law, "-"), mfc="w", label=law,
                   marker=MARKERS.get(law, "o") if marker == "own" else marker) for law in laws]


def _legend(ax, **kwargs):
    """A legend with handles long enough to tell the laws' line styles apart."""
    ax.legend(fontsize=6, handlelength=3.5, **kwargs)


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    _pyplot().close(fig)


def draw_leaderboard(summary, path):
    """Bars of the fraction of metrics passed per test, one group per test, one bar per
    (parameters, law), each law in its colour, paper parameters hatched; every bar
    labelled passed/scored, a bar at 0 drawn as an outline on the axis.

    Parameters
    ----------
    summary : dict
        verdict.summarize's {parameters: {law: {test: cell}}}; nothing is drawn without a
        test.
    path : str or pathlib.Path
        The PNG to write.
    """
    plt = _pyplot()
    rows = [(label, law, cells) for label, laws in summary.items() for law, cells in laws.items()]
    tests = sorted({t for _, _, cells in rows for t in cells})
    if not rows or not tests:
        return
    laws = sorted({law for _, law, _ in rows})
    fig, ax = plt.subplots(figsize=(2.0 + 2.2 * len(tests), 4.0))
    width = 0.8 / len(rows)
    for k, (label, law, cells) in enumerate(rows):
        x = np.arange(len(tests)) + (k - (len(rows) - 1) / 2) * width
        frac = [cells[t]["passed"] / cells[t]["scored"] if t in cells and cells[t]["scored"] else 0 for t in tests]
        ax.bar(x, np.maximum(frac, 0.01), width, color=f"C{laws.index(law)}",
               hatch="//" if label == "paper" else None, edgecolor="k", label=f"{law} ({label})")
        for xi, t in zip(x, tests):
            if t in cells:
                ax.annotate(f"{cells[t]['passed']}/{cells[t]['scored']}",
                            (xi, max(frac[tests.index(t)], 0.01)), ha="center", va="bottom", fontsize=6,
                            rotation=90)
    ax.set(xticks=np.arange(len(tests)), xticklabels=[verdict.FAMILIES.get(t, t) for t in tests], ylim=(0, 1.3),
           ylabel="fraction of metrics within tolerance", title="leaderboard (hatched: paper parameters)")
    ax.tick_params(axis="x", labelsize=7)
    ax.legend(fontsize=6, ncol=2, loc="upper left")
    _save(fig, path)


def draw_figures(data, folder):
    """PNG figures from the comparison data; returns {title: path}.

    Parameters
    ----------
    data : dict
        comparison.json's content.
    folder : pathlib.Path
        Where the PNGs go (it must exist).

    Returns
    -------
    dict
        {figure title: pathlib.Path}, only the figures with data to draw.
    """
    made = {}
    parameters = data["figure_parameters"]
    laws = list(data["rheologies"])
    for test in data["concave"]:
        if test["cases"]:
            name = f"concave_profiles_{test['theta']:g}deg.png"
            _save(concave_figure(test, laws, parameters), folder / name)
            made[f"Concave-profile test, {test['theta']:g} deg"] = folder / name
    held_out = (data.get("calibration") or {}).get("held_out", [])
    if data["hstop"]["angles"]:
        _save(hstop_figure(data["hstop"], laws, parameters, held_out), folder / "hstop.png")
        made["Stopping height"] = folder / "hstop.png"
    if data.get("flowrule", {}).get("points"):
        _save(flow_rule_figure(data["flowrule"], laws, parameters), folder / "flow_rule.png")
        made["Flow rule"] = folder / "flow_rule.png"
    if data["shear"]["cases"]:
        _save(shear_figure(data["shear"]["cases"], laws, parameters), folder / "shear_band.png")
        made["Shear-band test"] = folder / "shear_band.png"
    if data["calibration"]:
        _save(calibration_figure(data["calibration"], data.get("chute_bulks", [])), folder / "calibration.png")
        made["Calibration"] = folder / "calibration.png"
    return made


def concave_figure(test, laws, parameters):
    """Normalised DEM and model profiles inside the layer (z ≤ h), and the shape ratio
    u(h/2)/u_surface against thickness, at one angle.

    Parameters
    ----------
    test : dict
        One of comparison.json's "concave" entries (its theta, cases).
    laws : list of str
        The laws whose curves are drawn.
    parameters : str
        Their parameter set's label, "calibrated" or "paper".

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    concave = test["cases"]
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.6))
    for i, row in enumerate(concave):
        h, u_s = row["dem"]["h"], row["dem"]["u_surface"]
        z, u, u_err = nan_array(row["z"]), nan_array(row["u"]), nan_array(row["u_err"])
        inside = z <= h
        ax.errorbar(u[inside] / u_s, z[inside] / h, xerr=2 * u_err[inside] / u_s, fmt="o", ms=2.5,
                    color=f"C{i}", label=f"DEM h = {h:.1f} d")
        for law, model in row["models"].items():
            if model:
                ax.plot(np.array(model["u"]) / model["u_surface"], np.array(model["z"]) / h,
                        STYLES.get(law, "-"), color=f"C{i}")
    zeta = np.linspace(0, 1, 50)
    ax.plot(1 - (1 - zeta) ** 1.5, zeta, "-", color="0.6", lw=3, alpha=0.5, label="Bagnold (local law)")
    missing = sorted({law for row in concave for law in laws if not row["models"].get(law)})
    ax.set(xlim=(0, 1.1), ylim=(0, 1.02), xlabel="u / u_surface (DEM bins inside the layer, z <= h)",
           ylabel="z / h", title=f"{test['theta']:g} deg, {parameters} parameters"
           + (f" ({', '.join(missing)}: no steady flow for some h)" if missing else ""))
    handles, _ = ax.get_legend_handles_labels()
    _legend(ax, handles=handles + _law_handles(laws), loc="upper left")
    h = [r["dem"]["h"] for r in concave]
    ax2.errorbar(h, [r["dem"]["shape_ratio"] for r in concave],
                 yerr=[2 * r["dem"]["shape_ratio_err"] for r in concave], fmt="ko", label="DEM (2 sigma)")
    for law in laws:
        ax2.plot(h, [r["models"][law]["shape_ratio"] if r["models"].get(law) else np.nan for r in concave],
                 STYLES.get(law, "-"), marker=MARKERS.get(law, "o"), color="k", mfc="w", label=f"{law} ({parameters})")
    ax2.axhline(test["bagnold_shape_ratio"], color="0.6", lw=3, alpha=0.5, label="Bagnold")
    ax2.axhline(0.5, color="0.8", label="linear profile")
    ax2.set(xlabel="h / d", ylabel="u(h/2) / u_surface",
            title="profile shape vs thickness" + (" (one steady thickness)" if len(h) == 1 else ""))
    _legend(ax2)
    return fig


def hstop_figure(hstop, laws, parameters, held_out):
    """Fig. 5b: the DEM arrest brackets (stopped and flowing thicknesses; bisection or
    ladder) and each law's hstop(θ) curve; the angle whose bracket fitted a free length is
    marked. A law with hstop = 0 wherever it flows (the local law) is said in the legend.

    Parameters
    ----------
    hstop : dict
        comparison.json's "hstop" (angles, curves, hstart, box_checks; h in d).
    laws : list of str
        The laws whose curves are drawn.
    parameters : str
        Their parameter set's label, "calibrated" or "paper".

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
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
    """The brackets shown beside the scored ones: hstart from rest (comparison.start_brackets,
    blue) and the box checks (comparison.box_checks, purple; one side so far is a triangle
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


def flow_rule_figure(flowrule, laws, parameters):
    """Fig. 6: Fr = ū/√(gh cosθ) against h/hstop(θ), the DEM's (error bars: 2σ of Fr, the
    bracket's spread in x) and each law's (its own hstop), with each one's line.

    Parameters
    ----------
    flowrule : dict
        comparison.json's "flowrule" (points, lines).
    laws : list of str
        The laws whose curves are drawn.
    parameters : str
        Their parameter set's label, "calibrated" or "paper".

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    points, lines = flowrule["points"], flowrule["lines"]
    angles = sorted({pt["theta"] for pt in points})
    fig, ax = plt.subplots(figsize=(6.5, 4.8))
    for pt in points:
        colour = f"C{angles.index(pt['theta'])}"
        ax.errorbar(pt["x"], pt["froude"], xerr=pt["x_err"], yerr=2 * pt["froude_err"], fmt="o", color=colour,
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
    _legend(ax, handles=ax.get_legend_handles_labels()[0] + _law_handles(laws, marker="own"))
    ax.set(xlabel="h / hstop(theta)", ylabel="Fr = u_mean / sqrt(g h cos theta)", xlim=(0, None), ylim=(0, None),
           title=f"flow rule, {parameters} parameters (laws: their own hstop)")
    return fig


def shear_figure(cases, laws, parameters):
    """Plane shear under a plate: velocity profiles (linear and log) and the band width δ
    (d) against plate speed (√(gd)), on a 2 x 2 grid; the fourth panel is the plate
    friction. ``cases``: comparison.json's shear cases; ``laws``, ``parameters`` (its
    label): as the other figures'. Returns the matplotlib Figure."""
    plt = _pyplot()
    from matplotlib.ticker import LogLocator, NullFormatter

    fig, ((ax, ax_log), (ax_d, ax_mu)) = plt.subplots(2, 2, figsize=(11, 8.5))
    for i, row in enumerate(cases):
        u_p = row["dem"]["u_plate"]
        for a in (ax, ax_log):
            a.errorbar(nan_array(row["u"]) / u_p, nan_array(row["z"]), xerr=2 * nan_array(row["u_err"]) / u_p,
                       fmt="o", ms=2, color=f"C{i}", label=f"DEM P0 = {row['p0']:g}, u_plate = {u_p:g}")
            for law, model in row["models"].items():
                if "u" in model:
                    a.plot(np.array(model["u"]) / u_p, model["z"], STYLES.get(law, "-"), color=f"C{i}")
        if row["dem"]["noise_floor"]:
            ax_log.axvline(row["dem"]["noise_floor"] / u_p, color=f"C{i}", lw=0.5)
    ax.set(xlabel="u / u_plate", ylabel="depth below plate / d", ylim=(16, 0),
           title=f"shear band, {parameters} parameters")
    ax_log.set(xscale="log", xlim=(1e-5, 2), xlabel="u / u_plate (thin lines: DEM noise floor)", ylim=(16, 0),
               title="creeping tail")
    ax_log.xaxis.set_major_locator(LogLocator(numticks=7))
    ax_log.xaxis.set_minor_formatter(NullFormatter())
    handles, _ = ax.get_legend_handles_labels()
    _legend(ax, handles=handles + _law_handles(laws), loc="lower right")
    for j, p0 in enumerate(sorted({r["p0"] for r in cases})):
        group = sorted((r for r in cases if r["p0"] == p0), key=lambda r: r["dem"]["u_plate"])
        u = [r["dem"]["u_plate"] for r in group]
        ax_d.errorbar(u, [r["dem"]["band_width"] for r in group], yerr=[2 * r["dem"]["band_width_err"] for r in group],
                      fmt="o", color=f"C{j}", label=f"DEM P0 = {p0:g}")
        ax_mu.errorbar(u, [r["dem"]["mu0"] for r in group], yerr=[2 * r["dem"]["mu0_err"] for r in group],
                       fmt="o", color=f"C{j}", label=f"DEM P0 = {p0:g}")
        for law in laws:
            ax_d.plot(u, [r["models"][law].get("band_width", np.nan) for r in group], STYLES.get(law, "-"), color=f"C{j}")
            ax_mu.plot(u, [r["models"][law].get("mu0", np.nan) for r in group], STYLES.get(law, "-"), color=f"C{j}")
    for a, label, title in ((ax_d, "band width delta / d (u = 10 % of u_plate)", "band width"),
                            (ax_mu, "plate friction tau0 / P0", "plate friction")):
        a.set(xscale="log", xlabel="u_plate / sqrt(g d)", ylabel=label, title=f"{title}, {parameters} parameters")
        _plain_log_ticks(a.xaxis, sorted({r["dem"]["u_plate"] for r in cases}))
        handles, _ = a.get_legend_handles_labels()
        _legend(a, handles=handles + _law_handles(laws))
    return fig


def _plain_log_ticks(axis, values):
    """Ticks of a log axis at ``values`` only, written as plain numbers (matplotlib's minor
    labels over less than a decade overlap, '3x10^-1 4x10^-1')."""
    from matplotlib.ticker import FixedLocator, NullLocator

    axis.set_major_locator(FixedLocator(values))
    axis.set_minor_locator(NullLocator())
    axis.set_major_formatter(lambda value, _: f"{value:g}")


def calibration_figure(calibration, chute_bulks):
    """The material's homogeneous μ(I): the simple-shear points (all fitted), the
    steady chutes' bulk (tan θ at their bulk I), and each law's fit, drawn solid when the
    scoring used it and thin when it did not (with why).

    Parameters
    ----------
    calibration : dict
        calibration.json's record (points, laws).
    chute_bulks : list of dict
        calibration.chute_bulks_against_homogeneous's rows (may be empty).

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    from rheo_model.law import LAWS

    fig, ax = plt.subplots(figsize=(7, 5))
    points = calibration["points"]
    ax.errorbar([p["I"] for p in points], [p["mu"] for p in points], xerr=[2 * p["I_err"] for p in points],
                yerr=[2 * p["mu_err"] for p in points], fmt="ko", ms=4, capsize=2,
                label="DEM simple shear, fitted (2 sigma bars)")
    if chute_bulks:
        ax.errorbar([r["I"] for r in chute_bulks], [r["mu"] for r in chute_bulks],
                    xerr=[2 * r["I_err"] for r in chute_bulks], yerr=[2 * r["mu_err"] for r in chute_bulks],
                    fmt="^", color="tab:blue", ms=4, capsize=2, label="DEM steady chutes' bulk (not fitted)")
    I = np.logspace(-3.5, 0, 100)
    for law, fit in calibration["laws"].items():
        rheology = LAWS[law](**{k: v for k, v in fit["parameters"].items() if k in LAWS[law].HOMOGENEOUS})
        status = "used" if fit["used"] else "not used: " + (fit.get("why") or "")[:40]
        if fit.get("fit_quality"):  # e.g. poor: chi2/dof = 40.6 > 5
            status += f"; {fit['fit_quality'].split(':')[0]} fit, chi2/dof {fit['chi2'] / max(fit['dof'], 1):.3g}"
        ax.semilogx(I, rheology.friction(I), STYLES.get(law, "-"), color="k", lw=1.5 if fit["used"] else 0.7,
                    label=f"{law} fit, mu_s = {fit['mu_s']:.3f} ({status})")
    mus = [p["mu"] for p in points] + [r["mu"] for r in chute_bulks]
    ax.set_ylim(min(mus) - 0.04, max(mus) + 0.06)
    ax.set(xlabel="I", ylabel="mu = tau / P",
           title="calibration: the DEM material's homogeneous mu(I)")
    _legend(ax, loc="upper left")
    return fig
