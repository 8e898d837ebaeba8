"""`rheo validate` (the main job) and `rheo calibrate`."""
from rheo_cli.output import emit


def cmd_validate(args):
    from validation.report import validate

    metrics = validate(args.out, runs=args.runs, with_model_figures=not args.no_model_figures)
    passed = sum(m["passed"] for m in metrics)
    summary = {"out": args.out, "metrics": len(metrics), "passed": passed,
               "failed": [f"{m['name']} [{m['law']}]" for m in metrics if not m["passed"]]}
    emit(summary, args.json, summary=lambda s: (
        f"validation written to {s['out']}/report.md and {s['out']}/results.json: "
        f"{s['passed']} of {s['metrics']} metrics within tolerance"
        + "".join(f"\n  outside: {name}" for name in s["failed"])))


def cmd_calibrate(args):
    from validation.calibration import calibrate

    emit(calibrate(args.runs).to_dict(), args.json)


def register(commands):
    p = commands.add_parser("validate", help="the main job: model, calibration, model-vs-DEM report")
    p.add_argument("--out", default="validation_output", help="output folder")
    p.add_argument("--runs", help="folder of your own run directories (default: the committed "
                                   "reference data in validation/data/dem)")
    p.add_argument("--no-model-figures", action="store_true", help="skip the paper's model figures")
    p.add_argument("--json", action="store_true", help="one JSON summary on stdout")
    p.set_defaults(func=cmd_validate)

    p = commands.add_parser("calibrate", help="fit local and non-local laws to bulk DEM mu(I)")
    p.add_argument("runs", nargs="+", metavar="RUN_DIR", help="steady chute run directories or processed cases")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_calibrate)
