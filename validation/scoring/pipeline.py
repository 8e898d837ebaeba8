"""`rheo validate`, one way through: the DEM cases are loaded once (DemCase), the material
is calibrated and the law sets chosen (law_sets), every registered test family scores
every law with the paper's and the calibrated parameters (validation.scoring.families),
the verdict and the leaderboard are summed (verdict), and the report is written from the
data (report). No stage reads back into an earlier one: what a later stage needs (the
families' cases and DEM evidence, the law sets) is handed forward.

Outputs in OUT/: ``results.json`` ({"metrics": one entry per metric: name, family,
subject, quantity, law, parameters, dem, dem_err, model, tolerance, passed, reason,
missing, held_out, n_realizations, realization_spread, spread_source, sigmas, allowance,
model_err (the calibrated parameters' 1σ, None for the paper's, which are given), one_realization
(Metric's); "summary";
"verdicts": each verdict's class over the draws, uncertainty.verdict_probabilities, and on
one realization, one_realization}), ``comparison.json`` (all numbers the figures are drawn
from: per family its data, then the calibration, the convergence study and the cases),
``calibration.json``, ``leaderboard.md``, ``leaderboard.json``, ``leaderboard.png``,
``report.md``, ``figures/*.png`` and ``model/`` (the paper's figures). Units as in the
data: lengths in d, velocities in √(gd), stresses in ρgd, angles in degrees, times in
√(d/g)."""
import json
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

from dem_inputs.engine.monitor import STEADY_TOL
from dem_inputs.geometries import geometry_of
from rheo_model import SelfActivated
from rheo_model.results import to_jsonable
from validation.campaigns import convergence, dataset
from validation.campaigns.dem_case import DemCase
from validation.campaigns.staging import StagedFolder
from validation.post import MEASUREMENTS
from validation.scoring import calibration_range, law_sets, report, uncertainty, verdict
from validation.scoring.calibration import chute_bulks_against_homogeneous
from validation.scoring.families import FAMILIES, Dataset, Scoring, load_installed_families
from validation.scoring.realizations import Realizations


def load_cases(runs=None):
    """Every case, with its provenance, thermo series, folder and measurements (None where
    it has none; a run directory's own measurement is taken from its dump where it has no
    file of it, `run_measured`): the committed reference data, or the finished and
    arrested run directories under ``runs`` (running and failed ones are left out).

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
        rows = read_thermo(run_dir / "thermo.csv")
        cases.append(DemCase(run_dir.name, provenance, thermo={k: v.tolist() for k, v in rows.items()},
                             folder=run_dir, measured=run_measured(run_dir, provenance, rows)))
    return cases


def run_measured(run_dir, provenance, rows):
    """{kind: content} of a run directory: each kind's file where the run has one
    (dataset.read_measured), and its geometry's own measurement taken from its dump where
    it has none and finished steady (Measurement.measure: a chute's depth profile, a
    split-bottom cell's field; a field was profiled as a chute, and refused, before)."""
    measured = dataset.read_measured(run_dir)
    kind = geometry_of(provenance["deck"]).measurement
    if measured.get(kind) is None and provenance["status"] == "finished" and provenance["steady"]["reached"]:
        measured[kind] = MEASUREMENTS[kind].measure(run_dir, provenance, rows, STEADY_TOL)
    return measured


def convergence_table(cases):
    """The convergence rows (validation.campaigns.convergence): the simple shear's knobs varied
    by the cases, then the chutes' dt and base pairs. (No thermo-cadence row: bulk.json is
    computed from the committed series itself, issue #33, so the two would be one number.)

    Returns
    -------
    list of dict
        Rows of convergence.COLUMNS.
    """
    bulks = [(case, case.bulk) for case in cases if case.bulk is not None and geometry_of(case.deck).homogeneous]
    return convergence.convergence_rows(bulks) + convergence.chute_rows(cases)


@dataclass(frozen=True)
class Selection:
    """What is scored, chosen once after loading: the ``series`` (DemCases of one material
    and one base, law_sets.series), ``cases`` ({family: its DemCases}) and ``evidence``
    ({family: its DEM evidence, Family.evidence})."""

    series: list
    cases: dict
    evidence: dict
    realizations: Realizations


def select(cases, calibration):
    """(Selection, the scored series' label) of the loaded `cases`: the scored series
    (law_sets.series, by the calibration's material), each family's cases and evidence.

    Parameters
    ----------
    cases : list of DemCase
    calibration : Calibration or None

    Returns
    -------
    tuple
    """
    series, note = law_sets.series(cases, calibration)
    chosen = {name: family.cases(Dataset(cases, series)) for name, family in FAMILIES.items()}
    return Selection(series, chosen, {name: FAMILIES[name].evidence(chosen[name]) for name in FAMILIES},
                     Realizations.of(series)), note


def prepare(cases):
    """The stages before scoring, on the loaded `cases`: the material's calibration, the
    scored series with each family's cases and evidence, and the law sets (the held-out
    fit reads the HELD_OUT family's evidence), with those calibrated again on the tests'
    range of I (LawSets.tests_range).

    Parameters
    ----------
    cases : list of DemCase
        load_cases'.

    Returns
    -------
    laws : law_sets.LawSets
    selection : Selection
    """
    calibration, why = law_sets.calibrate_material(cases)
    selection, series_note = select(cases, calibration)
    evidence = selection.evidence.get(law_sets.HELD_OUT)
    laws = law_sets.law_sets(calibration, why, series_note, evidence)
    return replace(laws, tests_range=law_sets.tests_range_sets(laws, selection.series, series_note, evidence)), selection


def score(selection, rheologies, density):
    """(metric dicts, {family: data}) of every family on its cases for the laws
    `rheologies`, each handed the evidence it declares it needs (Family.needs).

    Parameters
    ----------
    selection : Selection
    rheologies : dict
        {law: rheology}.
    density : callable
        LawSets.density.

    Returns
    -------
    tuple
    """
    metrics, data = [], {}
    for name, family in FAMILIES.items():
        scoring = Scoring(density, {need: selection.evidence[need] for need in family.needs},
                          selection.realizations)
        found, data[name] = family.score(selection.cases[name], rheologies, scoring)
        metrics += [m.to_dict() for m in found]
    return metrics, data


def verdict_draws(metrics, realizations):
    """[{law, parameters, family, nominal, shares, class, decided, one_realization}] of
    every verdict over uncertainty.N_DRAWS draws (uncertainty.verdict_probabilities), hstop
    drawn from its profile likelihood (Realizations.hstop_draws); one_realization: its class
    on one realization's values and block errors (uncertainty.one_realization_classes). Where
    the law has no value in the test (verdict.summarize's "none"), class "none" and ``none``
    the reason: no verdict, whatever its counts.

    Returns
    -------
    list of dict
    """
    draws = realizations.hstop_draws(uncertainty.N_DRAWS, uncertainty.DRAW_SEED)
    found = uncertainty.verdict_probabilities(metrics, draws, verdict.PREDICTS, verdict.MISSES)
    one = uncertainty.one_realization_classes(metrics, verdict.PREDICTS, verdict.MISSES)
    summary = verdict.summarize(metrics)
    none = {(law, parameters, family): cell["none"] for parameters, laws in summary.items()
            for law, tests in laws.items() for family, cell in tests.items() if cell["none"]}
    return [{"law": law, "parameters": parameters, "family": family, **record,
             "one_realization": one.get((law, parameters, family)),
             **({"class": "none", "decided": True, "none": none[law, parameters, family]}
                if (law, parameters, family) in none else {})}
            for (law, parameters, family), record in sorted(found.items())]


def calibration_errors(selection, laws, metrics):
    """{(law, metric name): model_err} of the calibrated laws' `metrics`: each law scored
    again at its fit's sigma points (LawSets.sigma_points) and the model values' spread
    propagated (uncertainty.model_errors: linearised, 1σ); None where a point has no value.

    Returns
    -------
    dict
    """
    errors = {}
    for law, points in laws.sigma_points.items():
        at = [{m["name"]: m["model"] for m in score(selection, {law: rheology}, laws.density)[0]}
              for _, _, rheology in points]
        for name in {m["name"] for m in metrics if m["law"] == law}:
            errors[(law, name)] = uncertainty.model_errors([values.get(name) for values in at], points)
    return errors


def calibrated_metrics(selection, laws):
    """(marked metric dicts, {family: data}) of the calibrated laws of `laws` (LawSets),
    each model value with its calibration error (`calibration_errors`)."""
    calibrated, data = score(selection, laws.calibrated, laws.density)
    calibrated = uncertainty.with_model_errors(calibrated, calibration_errors(selection, laws, calibrated))
    return verdict.mark(calibrated, "calibrated", laws.held_out), data


def range_study(selection, laws, verdicts):
    """[calibration_range.range_record] of the whole ladder (this run's `verdicts`) and of
    the tests' range of I (LawSets.tests_range: its laws scored with their calibration
    errors and drawn as the verdicts are); the second entry holds ``why`` instead where
    that range has too few points.

    Returns
    -------
    list of dict
    """
    records = [calibration_range.range_record(calibration_range.WHOLE, laws.calibration, verdicts)]
    other = laws.tests_range
    if other is None:
        return records
    if other.laws is None:
        return records + [{"range": other.name, "i_range": other.i_range, "why": other.why}]
    metrics = calibrated_metrics(selection, other.laws)[0]
    return records + [calibration_range.range_record(other.name, other.laws.calibration,
                                                     verdict_draws(metrics, selection.realizations))]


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

    Raises
    ------
    ValueError
        An installed family plug-in that does not load (one line naming it).
    """
    load_installed_families()
    with StagedFolder(out) as stage:
        return _write_validation(stage, runs, with_model_figures)


def _stage_printer():
    """A function printing one progress line on stderr (stdout stays clean for --json),
    with the seconds since it was made: one write with its newline in it, since a signal
    between print's text and its end would glue the error line that reports it to this one."""
    start = time.monotonic()

    def say(text):
        sys.stderr.write(f"validate: {text} ({time.monotonic() - start:.0f} s so far)\n")
        sys.stderr.flush()
    return say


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
    laws, selection = prepare(cases)
    metrics, data = score(selection, laws.paper, laws.density)
    metrics = verdict.mark(metrics, "paper")   # nothing of this material was fitted with them
    if laws.calibrated:
        _stage(f"scoring with the calibrated parameters of {', '.join(laws.calibrated)}, then at "
               f"{sum(map(len, laws.sigma_points.values()))} sigma points (the calibration's errors)")
        calibrated, data = calibrated_metrics(selection, laws)
        metrics += calibrated
    summary = verdict.summarize(metrics)
    _stage(f"the verdicts over {uncertainty.N_DRAWS} draws of the DEM and calibration errors")
    verdicts = verdict_draws(metrics, selection.realizations)
    if laws.calibrated:
        _stage("scoring and drawing the laws calibrated on the tests' range of I")
    data.update(_context(cases, laws, selection), verdicts=verdicts,
                calibration_ranges=range_study(selection, laws, verdicts) if laws.calibrated else [])
    (out / "calibration.json").write_text(json.dumps(to_jsonable(_calibration_record(laws)), indent=1))
    (out / "results.json").write_text(json.dumps(to_jsonable({"metrics": metrics, "summary": summary,
                                                              "verdicts": verdicts}), indent=1))
    (out / "comparison.json").write_text(json.dumps(to_jsonable(data)))
    (out / "leaderboard.md").write_text("\n".join(["# Leaderboard", ""] + verdict.leaderboard_lines(summary)) + "\n")
    (out / "leaderboard.json").write_text(json.dumps(summary, indent=1))
    _stage("drawing the figures and writing the report")
    report.write_report(out, metrics, json.loads((out / "leaderboard.json").read_text()),
                        json.loads((out / "comparison.json").read_text()))  # drawn from the data files
    return metrics


RESULT_FILES = ("calibration.json", "results.json", "comparison.json", "leaderboard.md", "leaderboard.json",
                "report.md")
"""The files every report writes into OUT/ (`validate`'s last lines and report.write_report;
the figures vary with what was scored): checked before the run starts, so that a user's
file of one of these names refuses it then (rheo_cli.validate_cmd), not at its end."""


def _calibration_record(laws):
    """calibration.json: the law records, the note, the held-out metrics and the
    calibration's points and flags."""
    calibration = laws.calibration
    return {"laws": laws.records, "note": laws.note, "held_out": laws.held_out,
            **({k: v for k, v in calibration.to_dict().items() if k != "laws"} if calibration else {})}


def _context(cases, laws, selection):
    """comparison.json's entries beside the families': the calibration, the chutes' bulk
    against it, the convergence study, the figures' parameter set and laws, the cases."""
    return {"calibration": _calibration_record(laws) if laws.calibration else None,
            "chute_bulks": chute_bulks_against_homogeneous(laws.calibration, selection.series) if laws.calibrated else [],
            "convergence": convergence_table(cases),
            "figure_parameters": "calibrated" if laws.calibrated else "paper",
            "rheologies": {law: r.parameters() for law, r in (laws.calibrated or laws.paper).items()},
            "cases": [{"name": case.name, "deck": case.deck, "status": case.status, "steady": case.steady,
                       "geometry": case.geometry} for case in cases],
            "scored": [case.name for case in selection.series],
            "notes": [laws.note]}
