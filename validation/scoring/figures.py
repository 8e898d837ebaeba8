"""The figures' shared look (one line style and marker per law, legends, saving) and the
report's figures that belong to no test family: the calibration's μ(I) and the
leaderboard. Each test family draws its own figure (validation.scoring.families) with
these helpers. Units as in the data: lengths in d, velocities in √(gd), stresses in ρgd,
angles in degrees.

Every figure names the parameter set of its model curves, has every curve in a legend
(line style = law, colour = DEM case), and draws DEM error bars at 2σ."""
import numpy as np


STYLES = {"local": ":", "nonlocal": "--", "ngf": "-."}
"""One line style per law, the same in every figure (a law missing here gets '-')."""
MARKERS = {"local": "v", "nonlocal": "s", "ngf": "D"}
"""One open marker per law where a law's values are points (a law missing here gets 'o')."""
DPI = 110
SAME_CURVE = 5e-3
"""Two μ(I) curves closer than this everywhere (I = 3e-4 to 1) overlap on the calibration
figure (its μ axis spans ~0.2 over ~350 px: 5e-3 is ~8 px, the calibrated local and
non-local fits differ by 2.7e-3 at most)."""


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def law_handles(laws, marker=None):
    """Legend proxies: one black line per law in its style (and `marker`, if given; "own":
    the law's own hollow marker, MARKERS)."""
    from matplotlib.lines import Line2D
    return [Line2D([], [], color="k", ls=STYLES.get(law, "-"), mfc="w", label=law,
                   marker=MARKERS.get(law, "o") if marker == "own" else marker) for law in laws]


def legend(ax, **kwargs):
    """A legend with handles long enough to tell the laws' line styles apart."""
    ax.legend(fontsize=6, handlelength=3.5, **kwargs)


def save(fig, path):
    """Write `fig` to the PNG `path` (DPI) and close it."""
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    pyplot().close(fig)


def draw_leaderboard(summary, path, titles):
    """Bars of the fraction of metrics passed per test, one group per test, one bar per
    (parameters, law), each law in its colour, paper parameters hatched; every bar
    labelled passed/scored, a bar at 0 drawn as an outline on the axis; a test where the
    law has no value (the cell's "none": verdict.summarize) gets no bar and the label "none".

    Parameters
    ----------
    summary : dict
        verdict.summarize's {parameters: {law: {test: cell}}}; nothing is drawn without a
        test.
    path : str or pathlib.Path
        The PNG to write.
    titles : dict
        {test: its name on the axis} (Family.title); a test not in it is named by its key.
    """
    plt = pyplot()
    rows = [(label, law, cells) for label, laws in summary.items() for law, cells in laws.items()]
    tests = sorted({t for _, _, cells in rows for t in cells})
    if not rows or not tests:
        return
    laws = sorted({law for _, law, _ in rows})
    fig, ax = plt.subplots(figsize=(3.0 + 2.6 * len(tests), 5.0))
    width = 0.8 / len(rows)
    for k, (label, law, cells) in enumerate(rows):
        x = np.arange(len(tests)) + (k - (len(rows) - 1) / 2) * width
        has = [t in cells and cells[t]["scored"] and not cells[t].get("none") for t in tests]
        frac = [cells[t]["passed"] / cells[t]["scored"] if ok else 0 for t, ok in zip(tests, has)]
        ax.bar(x, np.where(has, np.maximum(frac, 0.01), 0), width, color=f"C{laws.index(law)}",
               hatch="//" if label == "paper" else None, edgecolor="k", label=f"{law} ({label})")
        for xi, t in zip(x, tests):
            if t in cells:   # inside the bar's foot, so that a full bar's label stays on the axes
                text = "none" if cells[t].get("none") else f"{cells[t]['passed']}/{cells[t]['scored']}"
                ax.annotate(text, (xi, 0.02), ha="center", va="bottom",
                            fontsize=8, rotation=90, bbox={"boxstyle": "square,pad=0.1", "fc": "w", "lw": 0})
    ax.set(xticks=np.arange(len(tests)), xticklabels=[titles.get(t, t).replace(" (", "\n(") for t in tests],
           ylim=(0, 1), ylabel="fraction of metrics within tolerance", title="leaderboard (hatched: paper parameters)")
    ax.tick_params(labelsize=9)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1))
    save(fig, path)


def plain_log_ticks(axis, values):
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
    plt = pyplot()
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
    drawn = {}
    for law, fit in calibration["laws"].items():
        rheology = LAWS[law](**{k: v for k, v in fit["parameters"].items() if k in LAWS[law].HOMOGENEOUS})
        status = "used" if fit["used"] else "not used: " + (fit.get("why") or "")[:40]
        if fit.get("fit_quality"):  # e.g. poor: chi2/dof = 40.6 > 5
            status += f"; {fit['fit_quality'].split(':')[0]} fit, chi2/dof {fit['chi2'] / max(fit['dof'], 1):.3g}"
        mu = rheology.friction(I)
        under = [other for other, curve in drawn.items() if np.max(np.abs(curve - mu)) < SAME_CURVE]
        drawn[law] = mu
        # a curve that another hides is drawn wide and grey behind it, and says so
        ax.semilogx(I, mu, STYLES.get(law, "-"), color="0.6" if under else "k", zorder=0 if under else 2,
                    lw=(3.5 if under else 1.5) if fit["used"] else 0.7,
                    label=f"{law} fit, mu_s = {fit['mu_s']:.3f} ({status})"
                    + (f"; the same mu(I) as {', '.join(under)}, drawn wide behind it" if under else ""))
    mus = [p["mu"] for p in points] + [r["mu"] for r in chute_bulks]
    ax.set_ylim(min(mus) - 0.04, max(mus) + 0.06)
    ax.set(xlabel="I", ylabel="mu = tau / P",
           title="calibration: the DEM material's homogeneous mu(I)")
    legend(ax, loc="upper left")
    return fig
