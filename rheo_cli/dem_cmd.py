"""`rheo dem ...`: LAMMPS runs of the project's decks (`rheo dem run chute|shear-gravity`)."""
import argparse
import shlex
import sys

from rheo_cli.output import emit

DECK_NAMES = {"chute": "chute", "shear-gravity": "shear_gravity"}


def register(commands):
    """Add `dem` with its `run` sub-command; return the `dem` sub-parsers for others."""
    dem = commands.add_parser("dem", help="DEM runs with LAMMPS")
    subcommands = dem.add_subparsers(dest="dem_command", required=True, metavar="DEM_COMMAND")
    run = subcommands.add_parser(
        "run", help="run a deck in a run directory (resumable)",
        description="Run the chute or plane-shear-under-gravity deck. Lengths in d, "
                    "velocities in sqrt(g d), stresses in rho g d (rho = 0.6 rho_p).")
    run.add_argument("deck", choices=sorted(DECK_NAMES))
    run.add_argument("--theta", type=float, help="chute tilt, degrees (0 < theta < 90)")
    run.add_argument("--h", type=float, help="layer thickness / bed depth, d")
    run.add_argument("--p0", type=float, help="plate pressure, rho g d (shear-gravity)")
    drive = run.add_mutually_exclusive_group()
    drive.add_argument("--us", type=float, help="plate speed, sqrt(g d): velocity drive")
    drive.add_argument("--mu0", type=float, help="tau0/p0 < 1: stress drive")
    run.add_argument("--box", type=float, nargs=2, metavar=("LX", "LY"), help="box size, d")
    run.add_argument("--seed", type=int)
    run.add_argument("--settle-steps", type=int, help="settling before tilting/shearing")
    length = run.add_mutually_exclusive_group()
    length.add_argument("--steps", type=int, help="steps of the tilted/sheared stage")
    length.add_argument("--until-steady", action="store_true",
                        help="stop at steady state (--max-steps caps the stage)")
    run.add_argument("--max-steps", type=int, default=2_000_000,
                     help="cap with --until-steady (default 2e6)")
    run.add_argument("--steady-window", type=float, default=20.0,
                     help="steady-state window, sqrt(d/g) (default 20)")
    run.add_argument("--steady-tol", type=float, default=0.05,
                     help="largest relative drift of the watched series over the window (default 0.05)")
    run.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                     help="any other deck variable (e.g. poly=0.2, dump_every=5000)")
    run.add_argument("--cores", type=int, default=1, help="MPI ranks (1: in-process)")
    run.add_argument("--out", required=True, help="run directory")
    run.add_argument("--resume", action="store_true", help="continue an interrupted run")
    run.add_argument("--overwrite", action="store_true", help="replace a run in --out")
    run.add_argument("--json", action="store_true", help="print the provenance as JSON")
    run.set_defaults(func=run_command)
    return subcommands


def _overrides(args):
    values = {"theta": args.theta, "h": args.h, "p0": args.p0, "us": args.us,
              "mu0": args.mu0, "seed": args.seed, "settle_steps": args.settle_steps,
              "steps": args.max_steps if args.until_steady else args.steps}
    if args.box:
        values["lx"], values["ly"] = args.box
    if args.mu0 is not None:
        values["drive"] = "stress"
    elif args.us is not None:
        values["drive"] = "velocity"
    for item in args.set:
        name, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--set expects NAME=VALUE, got {item!r}")
        values[name] = value
    return values


def run_command(args):
    from dem_inputs import decks, runner

    deck = DECK_NAMES[args.deck]
    overrides = _overrides(args)
    known = [n for n in decks.defaults(deck) if n not in decks.RUNNER_VARIABLES]
    unknown = [n for n, v in overrides.items() if v is not None and n not in known]
    if unknown:
        raise ValueError(f"{args.deck} has no variable {', '.join(unknown)}; "
                         f"its variables: {', '.join(known)}")
    record = runner.run(deck, args.out, overrides, cores=args.cores,
                        until_steady=args.until_steady, steady_window=args.steady_window,
                        steady_tol=args.steady_tol, resume=args.resume,
                        overwrite=args.overwrite, progress=sys.stderr,
                        command_line=shlex.join(["rheo"] + sys.argv[1:]))
    emit(record, args.json, summary=_summary)
    return 0 if record["status"] in ("finished", "arrested") else 3


def _summary(record):
    g = record["geometry"]
    return (f"{record['deck']}: {record['status']} ({record['message']}) at step "
            f"{record['last_step']}, {record['wall_time_s']:.0f} s on {record['cores']} core(s); "
            f"steady: {record['steady']['reached']} from step {record['steady']['from_step']}; "
            f"z_base = {g['z_base']}, z_plate = {g['z_plate']}; outputs in {record['run_dir']}")
