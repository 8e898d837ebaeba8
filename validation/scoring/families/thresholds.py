"""The DEM's own uncertainty, shown beside the scores (issue #29): hstop(θ) as the thickness
at which P(arrest | h) = 1/2 over every trial (validation.scoring.arrest_probability), the
t_max check, and the spread of the surface speed over realizations (validation.scoring.
realizations). A report section, no metric: it shows every (θ, box) fit with its trials
(the stopping-height and flow-rule families score the reference box's, families.hstop),
and the speeds' spread over realizations beside the scores' block errors.

h in d (nominal thickness), θ in degrees, speeds in √(gd), times in √(d/g)."""
import numpy as np

from validation.campaigns.bisection import REFERENCE_BOX, T_MAX
from validation.post.chute_data import dem_shape
from validation.scoring import arrest_probability, realizations
from validation.scoring.families.base import Family
from validation.scoring.figures import pyplot, save
from validation.scoring.metrics import steady_flow

T_MAX_CHECK = T_MAX
"""√(d/g): the trials run beyond it are judged again as if they had stopped there."""


def ensemble_rows(cases):
    """The surface speed over the realizations of each steady chute ensemble with two or
    more members: name, θ, h, n, u_s mean and its error, the relative spread, each
    realization's u_s (√(gd)).

    Parameters
    ----------
    cases : list of DemCase

    Returns
    -------
    list of dict
    """
    rows = []
    for name, members in realizations.ensembles([c for c in cases if arrest_probability.inclined(c)]).items():
        steady = [c for c in members if steady_flow(c)]
        if len(members) < 2 or not steady:
            continue  # (arrest trials and ladder runs that stopped are P(arrest | h)'s)
        shapes = [dem_shape(c.profile) for c in steady]
        value = realizations.combine([s.u_surface for s in shapes], [s.u_surface_err for s in shapes]) if shapes else None
        rows.append({"name": name, "theta": members[0].theta, "h": members[0].h, "n": len(members),
                     "n_steady": len(steady), "box": float(members[0].parameters.get("lx", 10.0)),
                     "seeds": [realizations.seed_of(c) for c in steady],
                     "u_surface": [s.u_surface for s in shapes], "u_surface_err": [s.u_surface_err for s in shapes],
                     "mean": value and value.mean, "err": value and value.err,
                     "spread": value and value.spread})
    return rows


def t_max_check(cases):
    """{theta: {"t_max": T_MAX_CHECK, "at_end", "at_t_max"}} of the angles with a trial run
    beyond T_MAX_CHECK: the fit (hstop and 95 % interval, d) from every trial at its end
    and from every trial judged at T_MAX_CHECK."""
    long = {t.theta for t in arrest_probability.trials(cases) if t.end_time > T_MAX_CHECK + 1}
    full, cut = arrest_probability.fits(cases), arrest_probability.fits(cases, t_max=T_MAX_CHECK)
    summary = lambda fit: {"hstop": fit.hstop, "interval": fit.intervals.get("95%"), "resolved": fit.resolved}
    return {theta: {"t_max": T_MAX_CHECK, "at_end": summary(full[(theta, REFERENCE_BOX)]),
                    "at_t_max": summary(cut[(theta, REFERENCE_BOX)])}
            for theta in sorted(long) if (theta, REFERENCE_BOX) in full}


class Thresholds(Family):
    """The DEM's thresholds and realizations (module docstring): data and a figure, no
    metric."""

    name = "thresholds"
    title = "DEM thresholds and realizations (issue #29)"

    def cases(self, dataset):
        return [case for case in dataset.series if arrest_probability.inclined(case)]

    def score(self, cases, rheologies, scoring):
        fits = [fit.to_dict() for fit in arrest_probability.fits(cases).values()]
        return [], {"fits": fits, "t_max_check": {f"{k:g}": v for k, v in t_max_check(cases).items()},
                    "ensembles": ensemble_rows(cases)}

    def figure(self, data, folder, drawing):
        fits = [f for f in data["fits"] if f["hstop"] is not None]
        if not fits:
            return {}
        save(arrest_figure(fits), folder / "arrest_probability.png")
        return {"P(arrest | h)": folder / "arrest_probability.png"}

    def captions(self, data):
        if not data["fits"]:
            return {}
        absent = [f"{f['theta']:g} deg ({f['box']:g} d box)" for f in data["fits"] if f["hstop"] is None]
        return {"P(arrest | h)": threshold_lines(data) + (
            [f"No panel for {', '.join(absent)}: every decided trial there has one outcome, no threshold.", ""]
            if absent else [])}


def arrest_figure(fits):
    """One panel per (θ, box) with a fit: each trial's outcome (1 arrested, 0 flowing, open
    circles undecided at 0.5), the fitted P(arrest | h) and hstop with its 68 and 95 %
    intervals (bands); the title of an unresolved fit says it is not scored."""
    plt = pyplot()
    n = len(fits)
    cols = min(4, n)
    fig, axes = plt.subplots((n + cols - 1) // cols, cols, figsize=(3.2 * cols, 2.6 * ((n + cols - 1) // cols)),
                             squeeze=False, sharey=True)
    for ax, fit in zip(axes.flat, fits):
        h = np.array([t["h"] for t in fit["trials"]])
        outcome = np.array([1.0 if t["outcome"] == "arrested" else 0.0 if t["outcome"] == "flowing" else 0.5
                            for t in fit["trials"]])
        jitter = 0.04 * (np.arange(len(h)) % 5 - 2)
        decided = outcome != 0.5
        ax.plot(h[decided], outcome[decided] + jitter[decided], "o", color="k", ms=4, label="trial")
        if (~decided).any():
            ax.plot(h[~decided], outcome[~decided], "o", mfc="none", color="tab:red", ms=5, label="undecided")
        grid = np.linspace(h.min() - 0.5, h.max() + 0.5, 200)
        ax.plot(grid, 1 / (1 + np.exp((grid - fit["hstop"]) / fit["width"])), color="tab:blue", label="fit")
        for level, alpha in (("95%", 0.15), ("68%", 0.3)):
            ax.axvspan(*fit["intervals"][level], color="tab:blue", alpha=alpha, lw=0, label=f"hstop {level}")
        ax.set_title(f"{fit['theta']:g} deg, {fit['box']:g} d box: hstop {fit['hstop']:.2f} d"
                     + ("" if fit["resolved"] else "\nunresolved: not scored"), fontsize=8,
                     color="k" if fit["resolved"] else "tab:red")
        ax.set_xlabel("h (d)")
        ax.set_ylim(-0.15, 1.15)
    for ax in axes.flat[n:]:
        ax.axis("off")
    axes[0, 0].set_ylabel("P(arrest | h)")
    axes[0, 0].legend(fontsize=6, loc="upper right")
    fig.tight_layout()
    return fig


def threshold_lines(data):
    """The section's lines: each angle's hstop with its intervals and trials, the t_max
    check, and the ensembles' surface speeds."""
    lines = ["hstop(theta) from P(arrest | h) = 1/2 over every trial (Firth-penalised logistic fit, "
             "profile-likelihood intervals: validation/scoring/arrest_probability.py); undecided trials "
             "(KE still falling at their end) are left out and listed:", ""]
    for fit in data["fits"]:
        seeds = len({t["seed"] for t in fit["trials"]})
        head = f"- {fit['theta']:g} deg, {fit['box']:g} d box: {fit['n_trials']} trials ({fit['n_arrested']} arrested), {seeds} seed(s)"
        if fit["hstop"] is None:
            lines.append(head + ": not both outcomes, no threshold (not scored)")
            continue
        (l68, h68), (l95, h95) = fit["intervals"]["68%"], fit["intervals"]["95%"]
        lines.append(head + f": hstop = {fit['hstop']:.2f} d, 68 % [{l68:.2f}, {h68:.2f}], 95 % [{l95:.2f}, {h95:.2f}]"
                     + ("" if fit["resolved"] else " (95 % interval open: not resolved)")
                     + (f"; undecided: {', '.join(t['name'] for t in fit['trials'] if t['outcome'] == 'undecided')}"
                        if fit["n_undecided"] else ""))
    lines += [""] if data["t_max_check"] else []
    for theta, check in data["t_max_check"].items():
        a, b = check["at_end"], check["at_t_max"]
        text = lambda f: ("no threshold" if f["hstop"] is None else
                          f"{f['hstop']:.2f} d [{f['interval'][0]:.2f}, {f['interval'][1]:.2f}]")
        lines.append(f"- t_max check at {theta} deg: hstop {text(b)} judged at t = {check['t_max']:g}, "
                     f"{text(a)} at the trials' ends (a trial run past t = {check['t_max']:g} arrested or decided later)")
    if data["ensembles"]:
        lines += ["", "Realizations (seeds: base, packing, diameters) of steady chutes, u_s in sqrt(g d); "
                  "the spread is one realization's relative 1 sigma beyond its time noise, +- its own 1 sigma "
                  "(s/sqrt(2(n - 1))). A seed that never passed the steadiness test is left out of the mean "
                  "and the spread: near the threshold that keeps the realizations that settled, and the "
                  "spread there is a lower bound.", ""]
        for row in data["ensembles"]:
            values = ", ".join(f"{u:.3f} +- {e:.3f}" for u, e in zip(row["u_surface"], row["u_surface_err"]))
            spread = row["spread"] or 0.0
            summary = ("" if row["mean"] is None or row["n_steady"] < 2 else
                       f": mean {row['mean']:.3f} +- {row['err']:.3f}, spread {100 * spread:.1f} +- "
                       f"{100 * spread / np.sqrt(2 * (row['n_steady'] - 1)):.1f} % per realization")
            lines.append(f"- {row['name']} ({row['box']:g} d box): {row['n_steady']} of {row['n']} realizations "
                         f"steady ({values or 'none yet'}){summary}")
    return lines
