"""`rheo validate`: the model on the paper's cases, calibration on DEM, the concave-profile,
surface-speed, stopping-height, flow-rule and shear-band comparisons, the numerical
convergence study and the ON-DEM outcomes, and a Markdown report with its figures.

Outputs in OUT/: ``results.json`` ({"metrics": one entry per metric: name, family,
subject, quantity, law, parameters, dem, dem_err, model, tolerance, passed, reason,
missing, held_out; "summary"}), ``comparison.json`` (all numbers the figures are drawn
from), ``calibration.json``, ``leaderboard.md``, ``leaderboard.json``,
``leaderboard.png``, ``report.md``, ``figures/*.png`` and ``model/`` (the paper's
figures). Units as in the data: lengths in d, velocities in √(gd), stresses in ρgd,
angles in degrees, times in √(d/g)."""
import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from dem_inputs.geometries import geometry_of
from rheo_model import SelfActivated
from rheo_model.results import to_jsonable
from rheo_model.units import PHI_UNITS
from validation.campaigns import convergence, dataset
from validation.campaigns.bisection import REFERENCE_BOX
from validation.campaigns.dem_case import DemCase
from validation.scoring import verdict
from validation.scoring.figures import draw_figures, draw_leaderboard
from validation.scoring.calibration import calibrate, chute_bulks_against_homogeneous, load_run
from validation.scoring.comparison import (H_UNCERTAINTY, concave_profile_test, format_metrics, hstop_test, shear_band_test,
                                   steady_chute_angles)
from validation.scoring.flow_rule import flow_rule_test
from validation.scoring.ondem import OndemOutcome, ondem_outcomes, outcome_lines
from validation.campaigns.staging import StagedFolder

RIGID_LIMIT = 5e3
"""Smallest stiffness number kn/(P d) of a simple-shear case that calibrates: the chute and
plate flows run at 1e4 and above; a softer packing is denser (seen: phi 0.597 at 1e3 against
0.590 at 1e4, I = 0.014)."""
CALIBRATION_MIN_H = 10.0
"""Thinnest chute run (nominal h, d) whose bulk enters the calibration."""


def load_cases(runs=None):
    """Every case, with its provenance, profile (or None) and thermo series: the committed
    reference data, or the finished and arrested run directories under ``runs`` (running
    and failed ones are left out).

    Returns
    -------
    list of DemCase
        Thermo series read in full, {column: list}.

    Raises
    ------
    ValueError
        A provenance.json under ``runs`` that is not a DEM run's, or a finished run's that
        does not record whether it reached steady state.
    """
    if runs is None:
        return [dataset.load_case(name) for name in dataset.processed_cases()]
    from dem_inputs.engine.rundir import read_thermo
    from validation.post.dumps import read_provenance

    cases = []
    for run_dir in sorted(p for p in Path(runs).iterdir() if (p / "provenance.json").exists()):
        path = run_dir / "provenance.json"
        provenance = read_provenance(path)  # ValueError naming the file: not JSON, not an object
        for key in ("status", "deck"):
            if not isinstance(provenance.get(key), str):
                raise ValueError(f"{path}: '{key}' should be a string, got "
                                 f"{provenance.get(key)!r:.60}: not a DEM run's provenance")
        if provenance["status"] == "finished" and "reached" not in (provenance.get("steady") or {}):
            raise ValueError(f"{path}: a finished run's provenance records whether it reached "
                             "steady state ('steady': {\"reached\": ...}), this one does not")
        if provenance["status"] not in ("finished", "arrested") or not (run_dir / "thermo.csv").exists():
            continue  # still running, failed, or never reached its production stage
        profile = None
        if provenance["status"] == "finished":
            profile = load_run(run_dir)[1] if provenance["steady"]["reached"] else None
        thermo = {k: v.tolist() for k, v in read_thermo(run_dir / "thermo.csv").items()}
        cases.append(DemCase(run_dir.name, provenance, profile, thermo))
    return cases


def calibration_sources(cases, runs=None):
    """The cases the laws are calibrated on: the simple-shear ladder (validation.campaigns.convergence:
    every numerical knob at the deck's converged default; the other cases are convergence
    rows) with a bulk result at its p0 (pressure_reached) in the rigid-grain limit
    (kn/(P d) >= RIGID_LIMIT), or, without any, the steady flowing chute runs of nominal
    h ≥ CALIBRATION_MIN_H (their bulk).

    Parameters
    ----------
    cases : list of DemCase
        `load_cases`'s.
    runs : str or pathlib.Path, optional
        The run directories' folder (default: the committed dataset, dataset.DATA_DIR).

    Returns
    -------
    list of pathlib.Path
        The cases' folders.
    """
    base = Path(runs) if runs else dataset.DATA_DIR
    simple = [case for case, bulk in _simple_shear_bulks(cases, base)
              if bulk.get("stiffness", math.inf) >= RIGID_LIMIT and bulk.get("pressure_reached", True)
              and not convergence.varied_knobs(case.parameters)]
    if simple:
        return [base / case.name for case in simple]
    return [base / case.name for case in cases
            if geometry_of(case.deck).angle and case.status == "finished" and case.profile is not None
            and case.steady_reached and case.h >= CALIBRATION_MIN_H]


def _simple_shear_bulks(cases, base):
    """(case, bulk dict) of the simple-shear cases with a bulk.json."""
    return [(case, json.loads((base / case.name / "bulk.json").read_text())) for case in cases
            if geometry_of(case.deck).homogeneous and (base / case.name / "bulk.json").exists()]


def convergence_table(cases, runs=None):
    """The convergence rows (validation.campaigns.convergence): the simple shear's knobs varied
    by the cases, the thermo cadence of its committed series, then the chutes' dt and base
    pairs.

    Returns
    -------
    list of dict
        Rows of convergence.COLUMNS.
    """
    bulks = _simple_shear_bulks(cases, Path(runs) if runs else dataset.DATA_DIR)
    return (convergence.convergence_rows(bulks)
            + convergence.thermo_cadence_rows(bulks, dataset.THERMO_STRIDE)
            + convergence.chute_rows(cases))


def _calibration(cases, runs):
    """(Calibration or None, note) on calibration_sources."""
    sources = calibration_sources(cases, runs)
    if len(sources) < 2:
        return None, f"only {len(sources)} calibration case(s): at least 2 are needed"
    try:
        calibration = calibrate(sources)
        return calibration, f"fitted on {len(calibration.points)} of {len(sources)} cases"
    except ValueError as err:
        return None, f"calibration failed: {err}"


def select_rheologies(cases, runs=None):
    """({law: rheology}, Calibration or None, note): each law calibrated on the DEM material
    where the calibration determines it (validation.scoring.verdict.laws_used) and the scored
    cases (`load_cases`'s) are of that material, else with the paper's parameters; the note
    says which."""
    setup = verdict_setup(cases, runs)
    return setup.rheologies, setup.calibration, setup.note


@dataclass(frozen=True)
class VerdictSetup:
    """Everything the scoring needs (verdict_setup)."""

    cases: list
    """The scored cases, one series: DemCase."""
    paper: dict
    """{law: rheology} with the paper's parameters."""
    calibrated: dict
    """{law: rheology} calibrated on the DEM material, for the laws where it is used."""
    rheologies: dict
    """{law: rheology}: calibrated where used, else the paper's."""
    records: dict
    """{law: calibration record} for calibration.json (used, why, held_out, ...)."""
    held_out: list
    """Names of the metrics that fitted a parameter (not counted)."""
    calibration: object
    """The Calibration, or None."""
    note: str
    """Which parameters are used, and on what series."""
    density: Callable
    """density(μ) = φ/φu of the material's layers at stress ratio μ (1 off its material)."""


def verdict_setup(cases, runs=None):
    """The VerdictSetup of `cases`: the calibration, the scored series, the law sets.

    Parameters
    ----------
    cases : list of DemCase
    runs : str or pathlib.Path, optional
        As for `calibration_sources`.

    Returns
    -------
    VerdictSetup
    """
    calibration, why = _calibration(cases, runs)
    scored, series_note = verdict.series(cases, calibration)
    paper = verdict.paper_rheologies()
    own_material = calibration is not None and series_note.startswith("the calibration's")
    if own_material:
        hstop_rows = hstop_test(scored, {})[1]["angles"]
        calibrated, records = verdict.laws_used(calibration, hstop_rows)
    else:
        calibrated, records = {}, verdict.laws_used(calibration, [])[1] if calibration else {}
        for record in records.values():
            record.update(used=False, why=f"not applied: the scored cases are {series_note}, "
                                          "not the calibration's material")
    rheologies = {law: calibrated.get(law, r) for law, r in paper.items()}
    loose = {law: r.get("why") for law, r in records.items() if not r["used"]}
    if calibrated:
        note = (f"calibrated on the DEM material ({why}): {', '.join(calibrated)}"
                + "".join(f"; {law} NOT calibrated, its paper parameters are used: {text}" for law, text in loose.items())
                + f"; scored on {series_note}; every law is also scored with its paper parameters")
    else:
        reasons = "".join(f"; {law}: {text}" for law, text in loose.items())
        note = (f"NOT calibrated ({why}{reasons}): every law is scored with its "
                f"paper parameters only; scored on {series_note}")
    held_out = sorted({name for r in records.values() if r["used"] for name in r["held_out"]})
    density = calibration.density if own_material else (lambda mu=None: 1.0)
    return VerdictSetup(cases=scored, paper=paper, calibrated=calibrated, rheologies=rheologies,
                        records=records, held_out=held_out, calibration=calibration, note=note,
                        density=density)


def _score(cases, rheologies, density):
    """(metric dicts, figure data) of every test on `cases` for the laws `rheologies`; the
    layers weigh density(μ) = φ/φu of the material (verdict_setup: the DEM's φ(I) on its
    own material, else 1: the paper's convention)."""
    metrics, data = [], {"concave": []}
    for theta in steady_chute_angles(cases) or [24.0]:
        found, figure_data = concave_profile_test(cases, rheologies, theta=theta,
                                                  density=density(math.tan(math.radians(theta))))
        metrics += [m.to_dict() for m in found]
        data["concave"].append(figure_data)
    for key, (found, figure_data) in {
            "hstop": hstop_test(cases, rheologies),
            "shear": shear_band_test(cases, rheologies, density=density())}.items():
        metrics += [m.to_dict() for m in found]
        data[key] = figure_data
    found, data["flowrule"] = flow_rule_test(cases, rheologies, data["hstop"]["angles"], density)
    metrics += [m.to_dict() for m in found]
    return metrics, data


def validate(out, runs=None, with_model_figures=True):
    """Run everything; return the list of metric dicts (also written to OUT/results.json as
    {"metrics": [...], "summary": {parameters: {law: {test: ...}}}}). The report is written
    into a stage beside OUT and swapped in only when complete (validation.campaigns.staging): an
    interrupted run leaves the previous report whole, and no file of the user's is removed.

    Parameters
    ----------
    out : str or pathlib.Path
        OUT.
    runs : str or pathlib.Path, optional
        Run directories to score (default: the committed dataset).
    with_model_figures : bool, optional
        Also draw the paper's model figures into OUT/model.

    Returns
    -------
    list of dict
    """
    with StagedFolder(out) as stage:
        return _write_validation(stage, runs, with_model_figures)


def _stage_printer():
    """A function printing one progress line on stderr (stdout stays clean for --json),
    with the seconds since it was made."""
    start = time.monotonic()
    return lambda text: print(f"validate: {text} ({time.monotonic() - start:.0f} s so far)",
                              file=sys.stderr, flush=True)


def _write_validation(out, runs, with_model_figures):
    """Everything `validate` writes, into the folder `out` (its stage); the metric dicts."""
    _stage = _stage_printer()
    (out / "figures").mkdir(parents=True, exist_ok=True)
    if with_model_figures:
        from rheo_model.figures.pouliquen_forterre_2009 import make_all

        _stage("the paper's model figures")
        make_all(out / "model", SelfActivated(), resolution=8.0, progress=sys.stderr)
    _stage("reading the DEM cases")
    cases = load_cases(runs)
    _stage(f"calibrating on the DEM material, then scoring {len(cases)} cases with the paper's parameters")
    setup = verdict_setup(cases, runs)
    metrics, data = _score(setup.cases, setup.paper, setup.density)
    metrics = verdict.mark(metrics, "paper", setup.held_out)
    if setup.calibrated:
        _stage(f"scoring with the calibrated parameters of {', '.join(setup.calibrated)}")
        calibrated, data = _score(setup.cases, setup.calibrated, setup.density)
        metrics += verdict.mark(calibrated, "calibrated", setup.held_out)
    calibration = setup.calibration
    record = {"laws": setup.records, "note": setup.note, "held_out": setup.held_out,
              **({k: v for k, v in calibration.to_dict().items() if k != "laws"} if calibration else {})}
    (out / "calibration.json").write_text(json.dumps(to_jsonable(record), indent=1))
    data["calibration"] = record if calibration else None
    data["chute_bulks"] = (chute_bulks_against_homogeneous(calibration, setup.cases)
                           if setup.calibrated else [])
    data["convergence"] = convergence_table(cases, runs)
    data["figure_parameters"] = "calibrated" if setup.calibrated else "paper"
    data["rheologies"] = {law: r.parameters() for law, r in
                          (setup.calibrated or setup.paper).items()}
    data["cases"] = [{"name": case.name, "deck": case.deck, "status": case.status, "steady": case.steady,
                      "geometry": case.geometry} for case in cases]
    data["scored"] = [case.name for case in setup.cases]
    data["notes"] = [setup.note]
    data["ondem"] = [r.to_dict() for r in ondem_outcomes(cases)]
    summary = verdict.summarize(metrics)
    (out / "results.json").write_text(json.dumps({"metrics": metrics, "summary": summary}, indent=1))
    (out / "comparison.json").write_text(json.dumps(to_jsonable(data)))
    (out / "leaderboard.md").write_text("\n".join(["# Leaderboard", ""] + verdict.leaderboard_lines(summary)) + "\n")
    (out / "leaderboard.json").write_text(json.dumps(summary, indent=1))
    draw_leaderboard(json.loads((out / "leaderboard.json").read_text()), out / "leaderboard.png")
    data = json.loads((out / "comparison.json").read_text())  # figures are drawn from the data file
    _stage("drawing the figures and writing the report")
    write_report(out, metrics, summary, data, draw_figures(data, out / "figures"))
    return metrics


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


def case_state_lines(cases, ondem):
    """Report lines naming the DEM cases that are not a finished steady flow or an arrest:
    finished but unsteady, and ON-DEM cases run to a shorter horizon than the benchmark's.

    Parameters
    ----------
    cases : list of dict
        comparison.json's case entries (name, deck, status, steady).
    ondem : list of dict
        OndemOutcome dicts.

    Returns
    -------
    list of str
    """
    unsteady = [c["name"] for c in cases if c["status"] == "finished" and not (c["steady"] or {}).get("reached")
                and not geometry_of(c["deck"]).homogeneous]
    short = [f"{r['case']} (flowing at t = {r['t_end']:.0f}, the benchmark runs to {r['t_benchmark']:.0f})"
             for r in ondem if r["outcome"] == "flowing, cut short"]
    lines = []
    if unsteady:
        lines += [f"Unsteady at their end ({len(unsteady)}; scored only as flowing sides of hstop brackets): "
                  + ", ".join(unsteady) + ".", ""]
    if short:
        lines += [f"Cut short: {', '.join(short)}.", ""]
    return lines


def write_report(out, metrics, summary, data, figures):
    """report.md in `out`: the verdict and leaderboard, the calibration, the convergence study,
    the ON-DEM outcomes, the figures and every metric with its tolerance.

    Parameters
    ----------
    out : str or pathlib.Path
    metrics : list of dict
        Marked metric dicts (verdict.mark).
    summary : dict
        verdict.summarize's.
    data : dict
        comparison.json's content.
    figures : dict
        {title: path} of the figures drawn (figures.draw_figures).
    """
    lines = ["# Validation report: rheologies vs DEM", "", "## Verdict", ""]
    scored = [m for m in metrics if not m["held_out"]]
    lines += verdict.verdict_lines(metrics) + [""]
    if scored:
        lines += ["Per test: **predicts** when at least 2/3 of the law's metrics are within tolerance, "
                  "**misses** below 1/3; the metrics within tolerance over those scored, and the model/DEM "
                  "ratio of the test's main quantity (median, range over the DEM cases).", ""]
    lines += case_state_lines([c for c in data["cases"] if c["name"] in data["scored"]], data.get("ondem", []))
    lines += [f"In all, {sum(m['passed'] for m in scored)} of {len(scored)} scored metrics are within "
              f"tolerance ({len(metrics) - len(scored)} held out: they fitted a parameter), on "
              f"{len(data['cases'])} DEM cases.", ""]
    for note in data["notes"]:
        lines += [f"> {note}", ""]
    lines += ["## Leaderboard", "", "Per law and test: metrics passed / scored, and chi2/dof against "
              "the DEM error bars (trend metrics count in passed/scored only).", ""]
    lines += verdict.leaderboard_lines(summary) + [""]
    if (Path(out) / "leaderboard.png").exists():   # drawn when a test was scored
        lines += ["![leaderboard](leaderboard.png)", ""]
    lines += calibration_section(data)
    lines += convergence_lines(data.get("convergence", []))
    if data.get("ondem"):
        lines += ["## ON-DEM benchmark (21 deg)", "", "What each case did, against the benchmark README's "
                  "statement and an UNVERIFIED recollection of Weinhart et al. 2012's stopping height "
                  "(validation/scoring/ondem.py; not checked against the paper); t in sqrt(d/g).", ""]
        lines += outcome_lines([OndemOutcome(**r) for r in data["ondem"]]) + [""]
    lines += [f"Figures show the {data['figure_parameters']} parameters' curves.", ""]
    captions = figure_captions(data)
    for title, path in figures.items():
        lines += [f"## {title}", "", f"![{title}](figures/{Path(path).name})", ""] + captions.get(title, [])
    lines += metric_section(metrics)
    lines += ["", "The paper's model figures (figs 4-8) are in [model/](model/).", ""]
    (Path(out) / "report.md").write_text("\n".join(lines))


def figure_captions(data):
    """{figure title: Markdown lines under it}: the DEM numbers the stopping-height and
    flow-rule figures show (brackets and their protocol, in d; the flow-rule lines).

    Parameters
    ----------
    data : dict
        comparison.json's content.

    Returns
    -------
    dict
    """
    captions = {}
    angles = data["hstop"]["angles"]
    if angles:
        captions["Stopping height"] = ["DEM hstop brackets (d; bisection: MercuryDPM's protocol, "
                                       "validation/campaigns/bisection.py; ladder: the coarse runs):", ""] + [
            f"- {r['theta']:g} deg: [{r['arrested_h']:g}, {r['flowing_h']:g}] ({r.get('protocol', 'ladder')}, "
            f"{len(r.get('trials', []))} runs)" for r in angles] + [""]
        captions["Stopping height"] += [
            f"- hstart at {r['theta']:g} deg (a layer tilted from rest that starts): [{r['resting_h']:g}, "
            f"{r['started_h']:g}] d" for r in data["hstop"].get("hstart", [])] + (
            [""] if data["hstop"].get("hstart") else [])
        checks = data["hstop"].get("box_checks", [])
        captions["Stopping height"] += [box_check_line(c, next((r for r in angles if r["theta"] == c["theta"]), None))
                                        for c in checks] + ([""] if checks else [])
    lines = data.get("flowrule", {}).get("lines", {})
    if lines:
        dem = lines["dem"]
        captions["Flow rule"] = [
            f"Lines Fr = beta h/hstop + c through each set of points ({len(data['flowrule']['points'])} steady "
            f"layers): DEM beta = {dem['beta']:.3g} ± {dem['beta_err']:.2g}, scatter "
            f"{100 * dem['scatter']:.1f} ± {100 * dem['scatter_err']:.1f} % of the mean Fr; "
            + "; ".join(f"{law} beta = {line['beta']:.3g}, scatter {100 * line['scatter']:.1f} %"
                        for law, line in lines.items() if law != "dem") + ".", ""]
    return captions


def box_check_line(check, reference):
    """A caption line: an hstop bisection in another box (comparison.box_checks) against the
    reference box's bracket at its angle (a hstop_test row, or None). The same (the brackets
    overlap); moved by one bracket width (they touch: one trial thickness went opposite ways,
    which the box or that trial's chaotic arrest may do, not told apart by one trial each);
    moved farther (the box changes hstop); or under way.

    Parameters
    ----------
    check : dict
        theta (deg), box (d), arrested_h and flowing_h (d, or None).
    reference : dict or None
        theta, arrested_h, flowing_h (d) in the reference box.

    Returns
    -------
    str
    """
    side = lambda h: "?" if h is None else f"{h:g}"
    low, high = check["arrested_h"], check["flowing_h"]
    line = (f"- box check at {check['theta']:g} deg: hstop in [{side(low)}, {side(high)}] d in a "
            f"{check['box']:g} x {check['box']:g} d box")
    if reference is None:
        return line
    ref_low, ref_high = reference["arrested_h"], reference["flowing_h"]
    line += f", [{ref_low:g}, {ref_high:g}] in {REFERENCE_BOX:g} x {REFERENCE_BOX:g} d"
    below, above = high is not None and high <= ref_low, low is not None and low >= ref_high
    if None in (low, high):
        return line + (": under way" + (f", h = {high:g} flowed where the smaller box arrested it" if below else
                                        f", h = {low:g} arrested where the smaller box let it flow" if above else ""))
    if not (below or above):
        return line + ": the same bracket (the box does not change hstop at this resolution)"
    if high == ref_low or low == ref_high:
        width, trial = high - low, high if below else low
        return line + (f": one bracket width {'lower' if below else 'higher'} ({width:g} d): the trial at "
                       f"h = {trial:g} went opposite ways, the box's effect or that trial's chaotic arrest "
                       "(one trial each)" + (f", within the hstop scores' {H_UNCERTAINTY:g} d thickness tolerance"
                                             if width <= H_UNCERTAINTY else ""))
    return line + (f": {'lower' if below else 'higher'} by more than a bracket width, so the {REFERENCE_BOX:g} d "
                   "brackets (and the hstop scores) depend on the box")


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
                  "| law | status | fitted parameters (± 1σ) | paper parameters | μs | χ² / dof | held out | fit quality |",
                  "|---|---|---|---|---|---|---|---|"]
        paper = verdict.paper_rheologies()
        for law, fit in calibration["laws"].items():
            errors = fit["errors"] or {}
            text = ", ".join(f"{k} = {v:.4g}" + (f" ± {errors[k]:.2g}" if k in errors else "")
                             for k, v in fit["parameters"].items())
            ref = ", ".join(f"{k} = {getattr(paper[law], k):.4g}" for k in fit["parameters"])
            status = "used, calibrated" if fit["used"] else f"not used (paper parameters scored): {fit.get('why', '')}"
            lines.append(f"| {law} | {status} | {text} | {ref} | {fit['mu_s']:.3f} | "
                         f"{fit['chi2']:.2f} / {fit['dof']} | {', '.join(fit['held_out']) or '-'} | "
                         f"{fit.get('fit_quality') or f'fits the DEM points (chi2/dof <= {verdict.POOR_FIT:g})'} |")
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
