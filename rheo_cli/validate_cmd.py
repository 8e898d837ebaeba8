"""`rheo validate` (the main job) and `rheo calibrate`."""
import sys

from rheo_cli.output import emit


REPORT_FOLDERS = ("figures",)
MODEL_FOLDERS = ("model",)
"""The folders the report makes in --out (validation.scoring.report: its figures, and the
paper's model figures unless --no-model-figures): a user's file of that name refuses the
run before it starts, as the stage's swap would refuse it at its end (with what the last
report wrote, the MANIFEST's files)."""


def cmd_validate(args):
    """`rheo validate`: the model, the calibration and the model-vs-DEM report in --out.

    Returns
    -------
    None
        Exit status 0; errors raise (FileNotFoundError, NotADirectoryError, ValueError,
        BadInput) and the CLI's boundary turns them into theirs.
    """
    import json
    from pathlib import Path

    from rheo_cli.output import check_folder
    from validation.campaigns.staging import check_destinations, written_before
    from validation.scoring.pipeline import RESULT_FILES, load_cases, validate
    from validation.scoring.verdict import leaderboard_lines

    check_folder("--out", args.out)
    check_destinations(args.out, written_before(args.out) | set(RESULT_FILES),
                       folders=REPORT_FOLDERS + (() if args.no_model_figures else MODEL_FOLDERS), flag="--out")
    load_laws(args.law)
    if args.runs is not None and not Path(args.runs).exists():
        raise FileNotFoundError(f"--runs {args.runs}: no such file or folder")
    if args.runs is not None and not Path(args.runs).is_dir():
        raise NotADirectoryError(f"--runs {args.runs}: not a folder (a file; give a folder of run directories)")
    if args.runs is not None and not load_cases(args.runs):
        raise ValueError(f"--runs {args.runs}: no usable run in it (a run directory with a provenance.json "
                         "of status finished or arrested and a thermo.csv)")
    if not args.no_verify:  # a corrupt package is refused (BadInput naming its file); an unpackaged --runs noted
        from validation.campaigns.dataset import DATA_DIR
        from validation.dataset.verify import check_before_scoring

        note = check_before_scoring(DATA_DIR if args.runs is None else args.runs)
        if note:
            print(f"rheo: {note}", file=sys.stderr)
    metrics = validate(args.out, runs=args.runs, with_model_figures=not args.no_model_figures)
    if not metrics:
        raise ValueError(f"nothing to score: the cases{f' in {args.runs}' if args.runs else ''} hold no steady "
                         f"flowing chute or plate run and no hstop bracket ({args.out}/report.md lists them)")
    scored = [m for m in metrics if not m["held_out"] and not m.get("alternative")]
    alternative = sum(bool(m.get("alternative")) and not m["held_out"] for m in metrics)
    results = json.loads((Path(args.out) / "results.json").read_text())
    summary = {"out": args.out, "metrics": len(metrics), "scored": len(scored), "alternative": alternative,
               "passed": sum(m["passed"] for m in scored), "summary": results["summary"],
               "failed": [f"{m['name']} [{m['law']}, {m['parameters']}]" for m in scored if not m["passed"]]}
    emit(summary, args.json, summary=lambda s: "\n".join(
        [f"validation written to {s['out']}/report.md, results.json and leaderboard.md: "
         f"{s['passed']} of {s['scored']} scored metrics within tolerance "
         f"({s['metrics'] - s['scored'] - s['alternative']} held out, {s['alternative']} in an alternative "
         "thickness convention)"] + leaderboard_lines(s["summary"])))


def cmd_calibrate(args):
    """`rheo calibrate`: every law's homogeneous μ(I) fitted to the DEM points of RUN_DIR.
    """
    from pathlib import Path

    from validation.scoring.calibration import calibrate

    load_laws(args.law)   # a law file that fails to import is named first, whatever the runs
    for run in args.runs:
        if not Path(run).exists():
            raise FileNotFoundError(f"RUN_DIR {run}: no such folder (give run directories or "
                                    "processed cases, e.g. validation/data/dem/simple_p17.45_I0.098)")
    emit(calibrate(args.runs).to_dict(), args.json, summary=calibration_text)


def calibration_text(result):
    """A calibration (Calibration.to_dict) as lines: one per law, then the flags.

    Parameters
    ----------
    result : dict
        Calibration.to_dict(): ``points``, ``laws``, ``flags``.

    Returns
    -------
    str
    """
    lines = [f"calibrated on {len(result['points'])} point(s), I = "
             f"{min(p['I'] for p in result['points']):.3g}-{max(p['I'] for p in result['points']):.3g}"]
    for law, fit in result["laws"].items():
        errors = fit["errors"] or {}
        values = ", ".join(f"{k} = {v:.4g}" + (f" +- {errors[k]:.2g}" if k in errors else "")
                           for k, v in fit["parameters"].items())
        chi = f"{fit['chi2'] / fit['dof']:.3g}" if fit["dof"] > 0 else "undefined"
        lines.append(f"{law}: {values}; mu_s = {fit['mu_s']:.4f}; chi2/dof = {chi}"
                     + ("" if fit["constrained"] else f"; not determined: {', '.join(fit['undetermined'])}"))
    return "\n".join(lines + [f"flag: {flag}" for flag in result["flags"]])


def load_laws(specs):
    """Register the laws given as --law package.module:Class (or path/to/file.py:Class).

    Parameters
    ----------
    specs : list of str
    """
    from rheo_model.law import load_law

    for spec in specs:
        load_law(spec)


LAW_HELP = ("a law of your own, scored beside the built-in ones: package.module:Class or "
            "path/to/file.py:Class, a rheo_model.law.Law subclass (repeatable; installed "
            "packages' laws come in through the entry-point group rheo.laws)")


def register(commands):
    """Add `validate` and `calibrate` to the sub-commands of `rheo`.

    Parameters
    ----------
    commands : argparse._SubParsersAction
        The sub-parsers of `rheo`.
    """
    p = commands.add_parser("validate", help="the main job: model, calibration, model-vs-DEM report")
    p.add_argument("--out", default="validation_output", help="output folder")
    p.add_argument("--runs", help="folder of your own run directories (default: the committed "
                                   "reference data in validation/data/dem)")
    p.add_argument("--no-model-figures", action="store_true", help="skip the paper's model figures")
    p.add_argument("--no-verify", action="store_true", help="score the dataset without checking it against its "
                                                            "datapackage.json first (for edits on purpose)")
    p.add_argument("--law", action="append", default=[], metavar="MODULE:CLASS", help=LAW_HELP)
    p.add_argument("--json", action="store_true", help="one JSON summary on stdout")
    p.set_defaults(func=cmd_validate)

    p = commands.add_parser("calibrate", help="fit every law's homogeneous mu(I) to DEM points")
    p.add_argument("runs", nargs="+", metavar="RUN_DIR",
                   help="processed simple-shear cases (bulk.json), or steady chute run directories or processed cases")
    p.add_argument("--law", action="append", default=[], metavar="MODULE:CLASS", help=LAW_HELP)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_calibrate)
