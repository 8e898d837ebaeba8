"""The report's figures (`rheo validate`), drawn from its data file comparison.json and its
leaderboard: the concave-profile test per angle, hstop(θ), the shear band, the
calibration's μ(I) and the leaderboard. Units as in the data: lengths in d, velocities in
√(gd), stresses in ρgd."""
import numpy as np

from rheo_model.results import nan_array
from validation import verdict

STYLES = {"local": ":", "nonlocal": "--", "ngf": "-."}
"""One line style per law, the same in every figure (a law missing here gets '-')."""


def draw_leaderboard(summary, path):
    """Bars of the fraction of metrics passed per test, one group per test, one bar per
    (parameters, law), each law in its colour, paper parameters hatched; labelled
    passed/scored."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [(label, law, cells) for label, laws in summary.items() for law, cells in laws.items()]
    tests = sorted({t for _, _, cells in rows for t in cells})
    if not rows or not tests:
        return
    laws = sorted({law for _, law, _ in rows})
    fig, ax = plt.subplots(figsize=(1.6 + 1.8 * len(tests), 3.6))
    width = 0.8 / len(rows)
    for k, (label, law, cells) in enumerate(rows):
        x = np.arange(len(tests)) + (k - (len(rows) - 1) / 2) * width
        frac = [cells[t]["passed"] / cells[t]["scored"] if t in cells and cells[t]["scored"] else 0 for t in tests]
        bars = ax.bar(x, frac, width, color=f"C{laws.index(law)}", hatch="//" if label == "paper" else None,
                      edgecolor="k", label=f"{law} ({label})")
        for bar, t in zip(bars, tests):
            if t in cells:
                ax.annotate(f"{cells[t]['passed']}/{cells[t]['scored']}", (bar.get_x() + width / 2, bar.get_height()),
                            ha="center", va="bottom", fontsize=6)
    ax.set(xticks=np.arange(len(tests)), xticklabels=tests, ylim=(0, 1.15),
           ylabel="fraction of metrics passed", title="leaderboard (hatched: paper parameters)")
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def draw_figures(data, folder):
    """PNG figures from the comparison data; returns {title: path}."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    made = {}

    def save(fig, name, title):
        fig.tight_layout()
        fig.savefig(folder / name, dpi=110)
        plt.close(fig)
        made[title] = folder / name

    styles = {law: STYLES.get(law, "-") for law in data["rheologies"]}
    for test in data["concave"]:
        if test["cases"]:
            save(_concave_figure(test, styles), f"concave_profiles_{test['theta']:g}deg.png",
                 f"Concave-profile test, {test['theta']:g} deg")
    if data["hstop"]["angles"]:
        fig, ax = plt.subplots(figsize=(5, 4))
        for row in data["hstop"]["angles"]:
            ax.plot([row["theta"]] * 2, [row["arrested_h"], row["flowing_h"]], "k-", lw=3)
            ax.plot(row["theta"], row["arrested_h"], "rx")
            ax.plot(row["theta"], row["flowing_h"], "go")
        theta = [r["theta"] for r in data["hstop"]["angles"]]
        for law in styles:
            ax.plot(theta, [r["models"][law] for r in data["hstop"]["angles"]], styles[law] + "s", label=law)
        ax.set(xlabel="theta (deg)", ylabel="h / d", title="hstop: DEM bracket (x stopped, o flowing)")
        ax.legend(fontsize=7)
        save(fig, "hstop.png", "Stopping height")
    shear = data["shear"]["cases"]
    if shear:
        fig, (ax, ax_log, ax_d) = plt.subplots(1, 3, figsize=(14, 4.2))
        for i, row in enumerate(shear):
            u_p = row["dem"]["u_plate"]
            label = f"P0 = {row['p0']:g}, u = {u_p:g}"
            for a in (ax, ax_log):
                a.errorbar(nan_array(row["u"]) / u_p, nan_array(row["z"]), xerr=nan_array(row["u_err"]) / u_p,
                           fmt="o", ms=2, color=f"C{i}", label=label)
                for law, model in row["models"].items():
                    if "u" in model:
                        a.plot(np.array(model["u"]) / u_p, model["z"], styles[law], color=f"C{i}")
            floor = row["dem"]["noise_floor"]
            if floor:
                ax_log.axvline(floor / u_p, color=f"C{i}", lw=0.5)
        ax.set(xlabel="u / u_plate", ylabel="depth below plate / d", ylim=(16, 0), title="shear band")
        ax_log.set(xscale="log", xlim=(1e-5, 2), xlabel="u / u_plate (thin lines: DEM noise floor)",
                   ylim=(16, 0), title="creeping tail")
        ax.legend(fontsize=6)
        for j, p0 in enumerate(sorted({r["p0"] for r in shear})):
            group = sorted((r for r in shear if r["p0"] == p0), key=lambda r: r["dem"]["u_plate"])
            u = [r["dem"]["u_plate"] for r in group]
            ax_d.errorbar(u, [r["dem"]["band_width"] for r in group],
                          yerr=[2 * r["dem"]["band_width_err"] for r in group], fmt="o", color=f"C{j}",
                          label=f"DEM P0 = {p0:g}")
            for law in styles:
                ax_d.plot(u, [r["models"][law].get("band_width", np.nan) for r in group], styles[law],
                          color=f"C{j}", label=f"{law} P0 = {p0:g}")
        ax_d.set(xscale="log", xlabel="u_plate / sqrt(gd)", ylabel="delta / d", title="band width")
        ax_d.legend(fontsize=6)
        save(fig, "shear_band.png", "Shear-band test")
    if data["calibration"]:
        from validation.calibration import LAWS
        points = data["calibration"]["points"]
        fig, ax = plt.subplots(figsize=(5.5, 4))
        ax.errorbar([p["I"] for p in points], [p["mu"] for p in points],
                    xerr=[p["I_err"] for p in points], yerr=[p["mu_err"] for p in points], fmt="ko",
                    ms=3, label="DEM, fitted")
        left = data["calibration"].get("excluded") or []
        if left:
            ax.errorbar([p["I"] for p in left], [p["mu"] for p in left], xerr=[p["I_err"] for p in left],
                        yerr=[p["mu_err"] for p in left], fmt="o", mfc="none", color="0.4", ms=3,
                        label="DEM, left out (below the mu(I) minimum)")
        I = np.logspace(-3.5, 0, 100)
        paper = verdict.paper_rheologies()
        for law, fit in data["calibration"]["laws"].items():
            fitted = {k: v for k, v in fit["parameters"].items() if k in LAWS[law][1]}
            rheology = LAWS[law][0](**fitted)
            ax.semilogx(I, rheology.friction(I), STYLES.get(law, "-"), color="k",
                        label=f"{law} fit ({'used' if fit['used'] else 'not used'}): mu_s = {fit['mu_s']:.3f}")
            if not fit["used"]:  # the curve the metrics used instead
                ax.semilogx(I, paper[law].friction(I), STYLES.get(law, "-"), color="tab:red", lw=0.8,
                            label=f"{law}, paper parameters (used): mu_s = {paper[law].mu_s:.3f}")
        mus = [p["mu"] for p in points + left]
        ax.set_ylim(min(mus) - 0.05, max(mus) + 0.15)  # the DEM's range, not the paper's NGF at I = 1
        ax.set(xlabel="I", ylabel="mu = tau/P", title="calibration: homogeneous mu(I) of the DEM material")
        ax.legend(fontsize=6)
        save(fig, "calibration.png", "Calibration")
    return made


def _concave_figure(test, styles):
    """Normalised DEM and model profiles, and the shape ratio against thickness, at one angle."""
    import matplotlib.pyplot as plt

    concave = test["cases"]
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 4.2))
    for i, row in enumerate(concave):
        h, u_s = row["dem"]["h"], row["dem"]["u_surface"]
        ax.errorbar(nan_array(row["u"]) / u_s, nan_array(row["z"]) / h, xerr=nan_array(row["u_err"]) / u_s,
                    fmt="o", ms=2, color=f"C{i}", label=f"DEM h = {h:.1f}")
        for law, model in row["models"].items():
            if model:
                ax.plot(np.array(model["u"]) / model["u_surface"], np.array(model["z"]) / h,
                        styles[law], color=f"C{i}")
    zeta = np.linspace(0, 1, 50)
    ax.plot(1 - (1 - zeta) ** 1.5, zeta, "k-", lw=2, alpha=0.4, label="Bagnold")
    ax.set(xlim=(0, 1.3), ylim=(0, 1.2), xlabel="u / u_surface", ylabel="z / h",
           title=f"{test['theta']:g} deg: DEM (o), local (:), non-local (--)")
    ax.legend(fontsize=7)
    h = [r["dem"]["h"] for r in concave]
    ax2.errorbar(h, [r["dem"]["shape_ratio"] for r in concave],
                 yerr=[2 * r["dem"]["shape_ratio_err"] for r in concave], fmt="ko", label="DEM (2 sigma)")
    for law in styles:
        ax2.plot(h, [r["models"][law]["shape_ratio"] if r["models"].get(law) else np.nan for r in concave],
                 styles[law] + "s", label=law)
    ax2.axhline(test["bagnold_shape_ratio"], color="0.5", label="Bagnold")
    ax2.axhline(0.5, color="0.8", label="linear")
    ax2.set(xlabel="h / d", ylabel="u(h/2) / u_surface", title="profile shape vs thickness")
    ax2.legend(fontsize=7)
    return fig
