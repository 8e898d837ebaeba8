"""The report of `rheo validate` (validation.scoring.pipeline), formatted from its data
files alone: report.md (the verdict and the leaderboard, the calibration, the convergence
study, each test family's section with its figures, every metric with its tolerance), the
figures and the leaderboard's bars. Units as in the data: lengths in d, velocities in
√(gd), stresses in ρgd, angles in degrees, times in √(d/g)."""
import math
from pathlib import Path

from dem_inputs.geometries import geometry_of
from rheo_model.units import PHI_UNITS
from validation.campaigns import convergence
from validation.scoring import calibration_range, law_sets, verdict
from validation.scoring.families import FAMILIES, Drawing
from validation.scoring.figures import calibration_figure, draw_leaderboard, save
from validation.scoring.metrics import format_metrics


def _fits_text(fit):
    """The quality column of a law that is no misfit: its χ² p-value."""
    p_value = fit.get("p_value")
    return ("fits the DEM points" + (f" (p = {p_value:.2g} >= {law_sets.MISFIT_P:g})" if p_value is not None else ""))


def _calibration_notes(calibration, data):
    """Report lines: the free lengths (from μ(I) or the held-out
    observable) and the layers' densities the scoring used."""
    lines = []
    for law, fit in calibration["laws"].items():
        if "length_from_mu_I" in fit and fit["length_from_mu_I"]:
            lines.append(f"- {law}: mu(I) alone determined its length (the fit above).")
        if fit.get("free_length"):
            f = fit["free_length"]
            lines.append(f"- {law}: {f['parameter']} = {fit['parameters'][f['parameter']]:.4g} fitted on the held-out "
                         f"{f['observable']} (DEM hstop {f['dem_hstop']:.3g} d)"
                         + (": mu(I) alone did not determine it" if fit.get("length_from_mu_I") is False else ""))
    lines += _gap_lines(CHUTE_BULK_HEADING, data.get("chute_bulks", []),
                        lambda r: f"{r['theta']:g} deg, h = {r['h']:.1f} d, I = {r['I']:.3f} +- {r['I_err']:.3f}")
    densities = [(f"chutes at {c['theta']:g} deg", c["density"]) for c in data.get("concave", []) if c["cases"]]
    densities += [("the plate's bed", data["shear"]["density"])] if data.get("shear", {}).get("cases") else []
    if densities:
        lines += ["", f"- Layer weight in the model: phi/{PHI_UNITS:g} = " + ", ".join(f"{v:.3f} ({k})" for k, v in densities)
                  + " (the DEM material's phi(I); 1 when the scored series is not the calibration's material).", ""]
    return lines


CHUTE_BULK_HEADING = ("- Steady chutes' bulk (3 d from base and surface) against the simple shear at "
                      "the bulk's own I: mu = tau/sigma_zz (tan theta by the force balance) and phi, "
                      "chute vs simple shear (difference, in units of the combined 1 sigma):")


def spread_model_lines(layers):
    """The report's realization section: the spread model that every one-seed case's error
    takes (validation.scoring.realizations, fitted by the flow family on the surface-speed
    ensembles of n ≥ MIN_ENSEMBLE), with the points it was fitted on; the ensembles
    themselves are listed in the thresholds section. Empty without a model.

    Parameters
    ----------
    layers : list of dict
        comparison.json's "flow" (per angle: its cases' rows and the spread model).

    Returns
    -------
    list of str
    """
    model = next((layer["spread_model"] for layer in layers if layer.get("spread_model")), None)
    if model is None:
        return []
    x = lambda point: "h/hstop unknown" if point["x"] is None else f"h/hstop = {point['x']:.2f}"
    points = "; ".join(f"{p['name']} ({x(p)}, {p['area']:g} d², n = {p['n']}): {100 * p['spread']:.1f} "
                       f"± {100 * p['spread_err']:.1f} %" for p in model["points"])
    return ["## Realization spread", "",
            f"The {model['source']}: every one-seed case's realization term. Fitted on {points} "
            "(the ensembles and their unsteady seeds: the thresholds section).", ""]


def convergence_lines(rows):
    """The report's convergence section: one table row per knob varied (validation.campaigns.convergence).

    Parameters
    ----------
    rows : list of dict
        `convergence_table`'s rows.

    Returns
    -------
    list of str
        Empty without rows.
    """
    if not rows:
        return []
    chutes = [r for r in rows if r["knob"].startswith("chute")]
    rows = [r for r in rows if r not in chutes]
    lines = ["## Numerical convergence", "", "The simple shear (the calibration):", "",
             "Each numerical knob varied alone at one I, against the ladder's settings (box updated "
             "every step, dt = 1e-4, 1300 grains, seed 12345, sigma_yy held at p0). Converged: "
             f"|d mu| <= {convergence.MU_CONVERGED} + 2 sigma and |d phi| <= {convergence.PHI_CONVERGED} "
             "+ 2 sigma (validation/campaigns/convergence.py says why).", "",
             "| case | knob | value (reference) | I | mu | d mu | phi | d phi | core-h | converged |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['name']} | {r['knob']} | {r['value']} ({r['reference']}) | {r['I']:.3g} | "
                     f"{r['mu']:.4f} ± {r['mu_err']:.4f} | {r['d_mu']:+.4f} ± {r['d_mu_err']:.4f} | "
                     f"{r['phi']:.4f} ± {r['phi_err']:.4f} | {r['d_phi']:+.4f} ± {r['d_phi_err']:.4f} | "
                     f"{r['core_h']:.2f} | {'yes' if r['converged'] else '**no**'} |")
    lines += chute_convergence_lines(chutes)
    lines += ["", "Knobs of the chute and plate decks not varied by a run:", ""]
    lines += [f"- {knob}: {why}." for knob, why in convergence.UNVARIED.items()]
    return lines + [""]


def chute_convergence_lines(rows):
    """The chute pairs' table (convergence.chute_rows): the time step and the base's
    realization, judged on the bulk I and φ (μ = tanθ by force balance), with the surface
    speeds (√(gd)) that the base's slip moves; none without rows."""
    if not rows:
        return []
    lines = ["", "Chutes: pairs of steady layers of the same physics that differ in dt, in the base's "
             f"realization, or both. Converged: |d I| <= {convergence.CHUTE_I_CONVERGED} + 2 sigma and "
             f"|d phi| <= {convergence.PHI_CONVERGED} + 2 sigma; u_s is shown, not judged.", "",
             "| case | knob | value | against | I | d I | phi | d phi | u_s | d u_s | core-h | converged |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['name']} | {r['knob']} | {r['value']} | {r['reference']} | {r['I']:.3f} | "
                     f"{r['d_I']:+.3f} ± {r['d_I_err']:.3f} | {r['phi']:.4f} | {r['d_phi']:+.4f} ± "
                     f"{r['d_phi_err']:.4f} | {r['u_surface']:.3f} | {r['d_u_surface']:+.3f} ± "
                     f"{r['d_u_surface_err']:.3f} | {r['core_h']:.2f} | {'yes' if r['converged'] else '**no**'} |")
    return lines


def _gap_lines(heading, rows, label):
    """Report lines: `heading`, then per row of calibration.against_homogeneous its
    label(row) and its mu and phi gaps; none without rows."""
    return ["", heading, ""] + [f"  - {label(r)}: {_gaps(r)}" for r in rows] if rows else []


def _gaps(r):
    """'mu a +- b vs c (+d, +s sigma); phi ...' of a row of calibration.against_homogeneous."""
    def gap(key, digits):
        value, err, hom, hom_err = r[key], r[f"{key}_err"], r[f"{key}_hom"], r[f"{key}_hom_err"]
        return (f"{key} {value:.{digits}f} +- {err:.{digits}f} vs {hom:.{digits}f} ({value - hom:+.{digits}f}, "
                f"{(value - hom) / math.hypot(err, hom_err):+.1f} sigma)")
    return f"{gap('mu', 3)}; {gap('phi', 4)}"


def case_state_lines(cases):
    """Report lines naming the scored DEM cases that are finished but unsteady (neither a
    steady flow nor an arrest): they enter the scores only as arrest trials.

    Parameters
    ----------
    cases : list of dict
        comparison.json's case entries (name, deck, status, steady).

    Returns
    -------
    list of str
    """
    unsteady = [c["name"] for c in cases if c["status"] == "finished" and not (c["steady"] or {}).get("reached")
                and not geometry_of(c["deck"]).homogeneous]
    if not unsteady:
        return []
    return [f"Unsteady at their end ({len(unsteady)}; no steady layer, so scored only as arrest trials of the "
            "P(arrest | h) fits: flowing, or undecided while their KE still falls): "
            + ", ".join(unsteady) + ".", ""]


def draw_figures(data, folder):
    """Every family's figures and the calibration's, into `folder`, from comparison.json's
    content `data`; {family (or "calibration"): {title: path}}.

    Parameters
    ----------
    data : dict
    folder : pathlib.Path
        It must exist.

    Returns
    -------
    dict
    """
    drawing = Drawing(list(data["rheologies"]), data["figure_parameters"],
                      (data.get("calibration") or {}).get("held_out", []))
    made = {name: family.figure(data[name], folder, drawing) for name, family in FAMILIES.items() if name in data}
    if data["calibration"]:
        save(calibration_figure(data["calibration"], data.get("chute_bulks", [])), folder / "calibration.png")
        made["calibration"] = {"Calibration": folder / "calibration.png"}
    return made


def write_report(out, metrics, summary, data):
    """The figures (draw_figures), the leaderboard's bars and report.md in `out`: the
    verdict and leaderboard, the calibration, the convergence study, each family's section,
    and every metric with its tolerance.

    Parameters
    ----------
    out : pathlib.Path
    metrics : list of dict
        Marked metric dicts (verdict.mark).
    summary : dict
        leaderboard.json's content (verdict.summarize's).
    data : dict
        comparison.json's content.
    """
    draw_leaderboard(summary, out / "leaderboard.png", {name: family.title for name, family in FAMILIES.items()})
    figures = draw_figures(data, out / "figures")
    lines = verdict_section(metrics, data) + ["## Leaderboard", "", "Per law and test: metrics passed / scored, "
                                              "and chi2/dof against the DEM error bars (trend metrics count in "
                                              "passed/scored only).", ""]
    lines += verdict.leaderboard_lines(summary) + [""]
    if (out / "leaderboard.png").exists():   # drawn when a test was scored
        lines += ["![leaderboard](leaderboard.png)", ""]
    lines += calibration_section(data)
    lines += calibration_range.range_lines(data.get("calibration_ranges", []))
    lines += spread_model_lines(data.get("flow", []))
    lines += convergence_lines(data.get("convergence", []))
    lines += [f"Figures show the {data['figure_parameters']} parameters' curves.", ""]
    for name, family in FAMILIES.items():
        if name in data:
            lines += family.section(data[name], figures.get(name, {}))
    for title, path in figures.get("calibration", {}).items():
        lines += [f"## {title}", "", f"![{title}](figures/{Path(path).name})", ""]
    lines += metric_section(metrics)
    lines += ["", "The paper's model figures (figs 4-8) are in [model/](model/).", ""]
    (out / "report.md").write_text("\n".join(lines))


def verdict_section(metrics, data):
    """The report's title and verdict: the per-law table, how to read it, the unsteady
    cases, the count within tolerance and the notes on the parameters used."""
    lines = ["# Validation report: rheologies vs DEM", "", "## Verdict", ""]
    scored = [m for m in metrics if not m["held_out"] and not m.get("alternative")]
    alternative = sum(bool(m.get("alternative")) and not m["held_out"] for m in metrics)
    lines += verdict.verdict_lines(metrics, data.get("calibration"), data.get("verdicts")) + [""]
    if scored:
        lines += ["Per test: **predicts** when at least 2/3 of the law's metrics are within tolerance, "
                  "**misses** below 1/3; the metrics within tolerance over those scored, and the model/DEM "
                  "ratio of the test's main quantity (median, range over the DEM cases).", ""]
    lines += case_state_lines([c for c in data["cases"] if c["name"] in data["scored"]])
    lines += [f"In all, {sum(m['passed'] for m in scored)} of {len(scored)} scored metrics are within "
              f"tolerance ({len(metrics) - len(scored) - alternative} held out: they fitted a parameter"
              + (f"; {alternative} more in an alternative thickness convention, counted in half of the verdict "
                 "draws" if alternative else "") + f"), on {len(data['cases'])} DEM cases.", ""]
    for note in data["notes"]:
        lines += [f"> {note}", ""]
    return lines


def calibration_section(data):
    """The report's calibration table, notes and flags (none without a calibration).

    Parameters
    ----------
    data : dict
        comparison.json's content (its "calibration", None without one).

    Returns
    -------
    list of str
    """
    lines = []
    calibration = data["calibration"]
    if calibration:
        lines += ["## Calibration on the DEM material", "",
                  "| law | status | fitted parameters (± 1σ, × √(χ²/dof) where above 1) | paper parameters | μs | "
                  "χ² / dof | held out | fit quality |",
                  "|---|---|---|---|---|---|---|---|"]
        paper = law_sets.paper_rheologies()
        for law, fit in calibration["laws"].items():
            errors = fit.get("scaled_errors") or fit["errors"] or {}   # the errors the sigma points propagate
            text = ", ".join(f"{k} = {v:.4g}" + (f" ± {errors[k]:.2g}" if k in errors else "")
                             for k, v in fit["parameters"].items())
            ref = ", ".join(f"{k} = {getattr(paper[law], k):.4g}" for k in fit["parameters"])
            status = "used, calibrated" if fit["used"] else f"not used (paper parameters scored): {fit.get('why', '')}"
            lines.append(f"| {law} | {status} | {text} | {ref} | {fit['mu_s']:.3f} | "
                         f"{fit['chi2']:.2f} / {fit['dof']} | {', '.join(fit['held_out']) or '-'} | "
                         f"{fit.get('fit_quality') or _fits_text(fit)} |")
        lines.append("")
        lines += _calibration_notes(calibration, data)
        for flag in calibration.get("flags", []):
            lines += [f"> {flag}", ""]
    return lines


def metric_section(metrics):
    """The report's metric table and the tolerance of each metric family and quantity.

    Parameters
    ----------
    metrics : list of dict

    Returns
    -------
    list of str
    """
    lines = []
    lines += ["## Metrics", "", format_metrics(metrics, markdown=True), "", "Tolerances:", ""]
    for reason in sorted({m["reason"] for m in metrics}):
        names = sorted({m["family"] + "/…/" + (m["quantity"] or m["subject"])
                        for m in metrics if m["reason"] == reason})
        lines.append(f"- {', '.join(names)}: {reason}")
    return lines
