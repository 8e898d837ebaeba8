"""`rheo dem ...`: LAMMPS runs of the project's decks (`rheo dem run chute|shear-gravity`).

Options the decks do not see (--steady-window, --steady-tol, --max-steps, --cores, --out)
are checked here; the deck variables by dem_inputs.engine.checks, both before anything
is written or launched. After a run, what would make it useless for a profile is said in
one warning line each on stderr (grains not resting on the base, too few dump frames).
"""
import importlib.util
import json
import math
import shlex
import sys
from pathlib import Path

from dem_inputs import decks
from dem_inputs.engine import monitor
from dem_inputs.geometries import by_cli_name, geometry_of
from dem_inputs.geometries.simple_shear import SIMPLE_SHEAR_MIN_TIME, SIMPLE_SHEAR_TRANSIENT
from rheo_cli.output import BadInput, Unavailable, check_folder, check_number, emit
from rheo_model.units import PHI_UNITS, shear_rate

PROFILE_BLOCKS = 5
"""Frames the default `rheo dem profile` needs in the window (its --blocks)."""



def register(commands):
    """Add `dem` with its `run` sub-command; return the `dem` sub-parsers for others.

    Parameters
    ----------
    commands : argparse._SubParsersAction
        The sub-parsers of `rheo`.

    Returns
    -------
    argparse._SubParsersAction
        The sub-parsers of `rheo dem`.
    """
    dem = commands.add_parser("dem", help="DEM runs with LAMMPS")
    subcommands = dem.add_subparsers(dest="dem_command", required=True, metavar="DEM_COMMAND")
    run = subcommands.add_parser(
        "run", help="run a deck in a run directory (resumable)",
        description="Run the chute, plane-shear-under-gravity or homogeneous simple-shear "
                    "deck. Lengths in d, velocities in sqrt(g d), stresses in rho g d "
                    f"(rho = {PHI_UNITS:g} rho_p).")
    run.add_argument("deck", choices=sorted(by_cli_name()))
    _add_deck_options(run)
    _add_length_options(run)
    run.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                     help="any other deck variable (e.g. poly=0.2, dump_every=5000); one that "
                          "an option above sets (theta, h, steps, lx, ...) is refused")
    run.add_argument("--cores", type=int, default=1, help="MPI ranks (1: a bare lmp process; more: mpiexec, or srun inside a SLURM job)")
    run.add_argument("--out", required=True, help="run directory")
    again = run.add_mutually_exclusive_group()
    again.add_argument("--resume", action="store_true", help="continue an interrupted run")
    again.add_argument("--overwrite", action="store_true", help="replace a run in --out")
    run.add_argument("--json", action="store_true", help="print the provenance as JSON")
    run.set_defaults(func=run_command)
    return subcommands


def _add_deck_options(run):
    """The deck variables with an option of their own (units in each help), and the drive."""
    run.add_argument("--theta", type=float,
                     help=f"chute tilt, degrees (0 < theta < 90; {_deck_defaults('theta')})")
    run.add_argument("--h", type=float, help=f"layer thickness / bed depth, d ({_deck_defaults('h')})")
    run.add_argument("--p0", type=float,
                     help="plate pressure (shear-gravity) or sigma_yy (simple-shear), rho g d "
                          f"({_deck_defaults('p0')})")
    run.add_argument("--inertial-number", type=float,
                     help="simple-shear: requested I = gammadot d / sqrt(p0/rho_p), 0 < I <= 1 "
                          f"({_deck_defaults('inertial_number')})")
    run.add_argument("--contact", choices=sorted(decks.CONTACT_SETS),
                     help="named contact set (default project; see dem_inputs/README.md)")
    drive = run.add_mutually_exclusive_group()
    drive.add_argument("--us", type=float,
                       help=f"plate speed, sqrt(g d): velocity drive ({_deck_defaults('us')}, the default drive)")
    drive.add_argument("--mu0", type=float, help="tau0/p0 < 1: stress drive")
    run.add_argument("--initial", metavar="PATH",
                     help="chute: start from this configuration (MercuryDPM .data, e.g. "
                          "dem_inputs/ondem/H14.data.0, or a LAMMPS data file with the base "
                          "as atom type 2); sets the box and h, and --settle-steps defaults to 0")
    run.add_argument("--box", type=float, nargs=2, metavar=("LX", "LY"),
                     help=f"box size, d (lx {_deck_defaults('lx')})")
    run.add_argument("--seed", type=int, help=f"random seed ({_deck_defaults('seed')})")
    run.add_argument("--settle-steps", type=int,
                     help=f"settling before tilting/shearing ({_deck_defaults('settle_steps')})")


def _add_length_options(run):
    """How long the run's stage is, and the steady-state and arrest tests that may end it."""
    length = run.add_mutually_exclusive_group()
    length.add_argument("--steps", type=int,
                        help=f"steps of the tilted/sheared stage ({_deck_defaults('steps')})")
    length.add_argument("--strain", type=float,
                        help="simple-shear: shear strain of the sheared stage (sets --steps; at least "
                             "40 sqrt(d/g) of shear and beyond the start-up transient, strain 2)")
    length.add_argument("--until-steady", action="store_true",
                        help="stop at steady state (--max-steps caps the stage)")
    run.add_argument("--max-steps", type=int,
                     help=f"cap of the stage with --until-steady (only with it; default {MAX_STEPS})")
    run.add_argument("--steady-window", type=float, default=monitor.STEADY_WINDOW,
                     help="steady-state window, sqrt(d/g) (default 60: a chute's KE needs 60 "
                          "to bound a drift to +-1-2.5 %%, dem_inputs.engine.monitor.STEADY_WINDOW)")
    run.add_argument("--steady-tol", type=float, default=monitor.STEADY_TOL,
                     help="largest relative drift of the watched series over the window (default 0.05)")
    run.add_argument("--arrest", choices=("ke", "elastic"), default="ke",
                     help="arrest test after t = 10: ke (KE per grain < 1e-5 m g d, default) or "
                          "elastic (E_kin/E_elastic < 1e-5, MercuryDPM's; chute only)")


MAX_STEPS = 2_000_000
"""--until-steady's default cap on the stage's steps (--max-steps)."""

NAMED = {"theta": "--theta", "h": "--h", "p0": "--p0", "us": "--us", "mu0": "--mu0",
         "drive": "--us or --mu0", "inertial_number": "--inertial-number", "seed": "--seed",
         "settle_steps": "--settle-steps", "steps": "--steps (or --strain, or --until-steady --max-steps)",
         "lx": "--box LX LY", "ly": "--box LX LY", "initial": "--initial"}
"""The deck variables a named option sets: `--set` may not set them (the option would be
recorded in the command line and silently lose)."""

DEFAULTED = {"theta": "--theta", "h": "--h", "p0": "--p0", "us": "--us",
             "inertial_number": "--inertial-number", "lx": "--box", "seed": "--seed",
             "settle_steps": "--settle-steps", "steps": "--steps"}
"""The named options whose deck default a run records when they are not given."""


def _deck_defaults(name):
    """'default: chute 24, ...': a deck variable's default in each deck that has it."""
    from dem_inputs.geometries import by_cli_name as geometries

    found = [f"{cli} {decks.defaults(g.deck)[name]}" for cli, g in geometries().items()
             if decks.defaults(g.deck).get(name) is not None]
    return "default: " + ", ".join(found) if found else "no default"


def defaults_used(deck, overrides):
    """The named options left at their deck defaults, as options ('--h 10 --box 10 10'),
    for the recorded command line: what the run used that the user did not type.

    Parameters
    ----------
    deck : str
        The deck's name.
    overrides : dict
        The deck variables given (None: the deck's default).

    Returns
    -------
    str
    """
    defaults = decks.defaults(deck)
    words = []
    for name, option in DEFAULTED.items():
        if defaults.get(name) is None or overrides.get(name) is not None:
            continue
        if name == "us" and (overrides.get("drive") or defaults.get("drive")) != "velocity":
            continue
        words += [option, str(defaults[name])] + ([str(defaults["ly"])] if name == "lx" else [])
    return shlex.join(words)


def _shadowing(item, name, args):
    """Why `--set item` (name=value) is refused, or None: a named option sets `name`."""
    if name in NAMED:
        return f"--set {item}: {name} has its own option: use {NAMED[name]} instead"
    if args.contact and name in decks.contact_set(args.contact):
        return (f"--set {item}: --contact {args.contact} sets {name} too: drop --contact "
                f"{args.contact} to set it with --set")
    return None


def _those(fact):
    """The command-line names of the geometries with `fact` (a Geometry attribute)."""
    return " and ".join(name for name, g in by_cli_name().items() if getattr(g, fact))


def _overrides(args):
    values = {"theta": args.theta, "h": args.h, "p0": args.p0, "us": args.us,
              "mu0": args.mu0, "inertial_number": args.inertial_number, "seed": args.seed,
              "settle_steps": args.settle_steps,
              "steps": (args.max_steps or MAX_STEPS) if args.until_steady else args.steps}
    if args.contact:
        values.update(decks.contact_set(args.contact))
    if args.box:
        values["lx"], values["ly"] = args.box
    if args.mu0 is not None:
        values["drive"] = "stress"
    elif args.us is not None:
        values["drive"] = "velocity"
    given = {}
    for item in args.set:
        name, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--set expects NAME=VALUE, got {item!r}")
        shadowed = _shadowing(item, name, args)
        if shadowed is not None:
            raise BadInput(shadowed)
        if name in given:
            raise BadInput(f"--set {name} given twice (--set {given[name]}, then --set {item}): give it once")
        given[name], values[name] = item, value
    return values


def initial_overrides(deck, args):
    """The deck variables of a chute started from --initial (the runner writes its data
    file into --out once every input is checked); --h and --box are set by the file and
    refused beside it.

    Parameters
    ----------
    deck : str
        The deck's name.
    args : argparse.Namespace

    Returns
    -------
    dict
        Deck variables: ``initial`` (the file), ``lx``, ``ly`` and ``h`` (d), and
        ``settle_steps`` = 0 unless given; {} with --resume.

    Raises
    ------
    ValueError
        For a deck that reads no initial configuration, or --h or --box beside --initial;
        BadInput (a ValueError) for a file that is not a configuration.
    """
    from dem_inputs.engine.initial import chute_overrides

    if not geometry_of(deck).reads_initial:
        raise ValueError(f"--initial applies to {_those('reads_initial')} only")
    if args.h is not None or args.box is not None:
        raise ValueError("--initial sets the box and h from the file: drop --h and --box")
    if args.resume:
        return {}  # the run directory already holds its initial.data
    values = chute_overrides(args.initial)
    if args.settle_steps is None:
        values["settle_steps"] = 0   # ON-DEM protocol: tilted from the initial state at t = 0
    return values


def steps_for_strain(deck, values, strain):
    """Steps of the sheared stage that shear a simple-shear box by `strain`: gammadot =
    I sqrt(phi p0) in sqrt(g/d) (I from p0 in rho g d, rho = phi rho_p).

    Parameters
    ----------
    deck : str
        The deck's name.
    values : dict
        The deck variables given (None: the deck's default).
    strain : float
        The shear strain.

    Returns
    -------
    int
        LAMMPS timesteps: ceil(strain / (gammadot dt)), dt in sqrt(d/g).

    Raises
    ------
    ValueError
        For a deck that is not a homogeneous shear, a strain that is not finite and > 0, or
        deck variables out of range (dem_inputs.engine.checks.check).
    BadInput
        For a strain shorter than the case files' shortest simple shear
        (SIMPLE_SHEAR_MIN_TIME, sqrt(d/g), at gammadot) or within the start-up transient
        (SIMPLE_SHEAR_TRANSIENT): no bulk value could come out of it.
    """
    if not geometry_of(deck).homogeneous:
        raise ValueError(f"--strain applies to {_those('homogeneous')} only; use --steps")
    if not (math.isfinite(strain) and strain > 0):
        raise ValueError(f"--strain = {strain} is outside the allowed range: a finite strain > 0")
    p = {**decks.defaults(deck), **{k: v for k, v in values.items() if v is not None}}
    from dem_inputs.engine.checks import check
    p = check(deck, {**p, "steps": 1})
    rate = shear_rate(p["inertial_number"], p["p0"], p["phi"])
    _check_strain(strain, rate)
    return math.ceil(strain / (rate * p["dt"]))


def _check_strain(strain, rate):
    """BadInput for a strain (dimensionless) sheared at `rate` (sqrt(g/d)) in less than
    SIMPLE_SHEAR_MIN_TIME (the floor the case files put on a simple shear) or not beyond the
    start-up transient; the least strain is said to 3 digits, and that is the bound."""
    least = float(f"{SIMPLE_SHEAR_MIN_TIME * rate:.3g}")
    if strain < least or strain <= SIMPLE_SHEAR_TRANSIENT:
        bound = f">= {least:g}" if least > SIMPLE_SHEAR_TRANSIENT else f"> {SIMPLE_SHEAR_TRANSIENT:g}"
        raise BadInput(f"--strain = {strain:g} is outside the allowed range: a strain {bound} here "
                       f"({SIMPLE_SHEAR_MIN_TIME:g} sqrt(d/g) of shear at gammadot = {rate:.3g} sqrt(g/d), "
                       "the case files' shortest simple shear, and beyond the start-up transient of "
                       f"strain {SIMPLE_SHEAR_TRANSIENT:g}, which no steady window holds)")


def check_options(args):
    """The options that are not deck variables: BadInput (a ValueError) naming the option.

    Raises
    ------
    BadInput
        For a number out of its range.
    NotADirectoryError, PermissionError
        If --out cannot be a writable folder.
    """
    check_number("--steady-window", args.steady_window, 0.0, unit="sqrt(d/g)")
    check_number("--steady-tol", args.steady_tol, 0.0, 1.0, unit="(a relative drift)")
    if args.max_steps is not None and not args.until_steady:
        raise BadInput("--max-steps caps --until-steady and does nothing without it: add "
                       "--until-steady, or give the stage's length with --steps")
    check_number("--max-steps", args.max_steps, 1, low_closed=True, integer=True)
    check_number("--steps", args.steps, 1, low_closed=True, integer=True)
    check_number("--cores", args.cores, 1, low_closed=True, integer=True)
    check_folder("--out", args.out)


def _check_arrest(args):
    """--arrest names a test the deck's thermo output can decide (Geometry.arrest_criteria)."""
    if args.arrest not in by_cli_name()[args.deck].arrest_criteria:
        those = " and ".join(n for n, g in by_cli_name().items() if args.arrest in g.arrest_criteria)
        raise BadInput(f"--arrest {args.arrest} applies to {those} only (the {args.deck} deck prints "
                       "no elastic energy): drop it, or use --arrest ke")


def check_lammps():
    """The [dem] extra is installed (exit status 4 otherwise).

    Raises
    ------
    Unavailable
        If the lammps module cannot be found.
    """
    if importlib.util.find_spec("lammps") is None:
        raise Unavailable("LAMMPS is not installed (the lammps wheel of the [dem] extra): "
                          "pip install -e '.[dem]'")


def run_command(args):
    """`rheo dem run`: check the options, run the deck, print the provenance.

    Returns
    -------
    int
        The exit status: 3 if the run did not finish or arrest; else that of
        :func:`write_measurement` (0 for a run whose measurement the run does not write).
    """
    check_options(args)
    from dem_inputs.engine import runner
    from dem_inputs.engine.checks import check

    deck = by_cli_name()[args.deck].deck
    overrides = _overrides(args)
    if args.strain is not None:
        overrides["steps"] = steps_for_strain(deck, overrides, args.strain)
    if args.initial is not None:
        overrides.update(initial_overrides(deck, args))
    known = [n for n in decks.defaults(deck) if n not in decks.RUNNER_VARIABLES]
    unknown = [n for n, v in overrides.items() if v is not None and n not in known]
    options = list(dict.fromkeys(NAMED[n].split()[0] for n in unknown if n in NAMED and n != "drive"))
    if options:  # an option of another deck (--p0 on a chute): named as typed, not as its variable
        raise BadInput(f"{', '.join(options)} {'does' if len(options) == 1 else 'do'} not apply to "
                       f"{args.deck} (see rheo dem run --help: each option's decks and defaults)")
    if unknown:
        raise ValueError(f"{args.deck} has no variable {', '.join(unknown)}; "
                         f"its variables: {', '.join(known)}")
    _check_arrest(args)
    if not args.resume:  # bad input first, whatever the environment (the runner checks again)
        check(deck, {**decks.defaults(deck), **{k: v for k, v in overrides.items() if v is not None}},
              args.cores)
    check_lammps()
    watch = runner.Watch(until_steady=args.until_steady, window=args.steady_window,
                         tol=args.steady_tol, arrest=args.arrest)
    record = runner.run(deck, args.out, overrides, cores=args.cores, watch=watch,
                        resume=args.resume, overwrite=args.overwrite, progress=sys.stderr,
                        command_line=recorded_command_line(deck, overrides, args.resume))
    emit(record, args.json, summary=_summary)
    for line in run_warnings(record):
        print(f"rheo: warning: {line}", file=sys.stderr)
    if record["status"] not in ("finished", "arrested"):
        return 3
    return write_measurement(record, args.steady_tol)


def recorded_command_line(deck, overrides, resume):
    """The command line a run records: as typed, then (a shell comment) the named options
    it left at their deck defaults, so that the record says every value the run used.

    Parameters
    ----------
    deck : str
    overrides : dict
        The deck variables given.
    resume : bool
        A resumed run takes its values from its folder: nothing is added.

    Returns
    -------
    str
    """
    typed = shlex.join(["rheo"] + sys.argv[1:])
    used = "" if resume else defaults_used(deck, overrides)
    return f"{typed}  # deck defaults: {used}" if used else typed


def write_measurement(record, tol):
    """The file of a finished run's measurement that `rheo dem run` writes
    (validation.post.MEASUREMENTS, Measurement.written_by_run: a simple shear's bulk.json, a
    split-bottom field.json) in its folder, and its one-line summary on stderr; a run
    without one (not steady, a drifting window, a window too short to average) gets a
    warning and no file.

    Parameters
    ----------
    record : dict
        The run's provenance.
    tol : float
        The largest relative drift (--steady-tol; the runner has judged the window).

    Returns
    -------
    int
        The exit status: 0, or 3 where the measurement says so (Measurement.missing: a
        simple shear without a bulk value, also when its window cannot be averaged;
        Measurement.warning: a box that missed its p0, whose bulk.json says
        pressure_reached: false); 0 for a measurement the run does not write (a depth
        profile: `rheo dem profile`).
    """
    from dem_inputs.engine import rundir
    from dem_inputs.engine.errors import deliberate
    from validation.post import MEASUREMENTS

    measured = MEASUREMENTS[geometry_of(record["deck"]).measurement]
    if not measured.written_by_run:
        return 0
    run_dir = Path(record["run_dir"])
    rows = rundir.read_thermo(run_dir / rundir.THERMO)
    try:
        result = measured.measure(run_dir, record, rows, tol)
    except ValueError as err:   # the steady window cannot be averaged (too few frames, ...)
        if not deliberate(err):
            raise
        why, status = f"no {measured.file}: {err}", measured.missing(run_dir, record, rows)[1]
    else:
        if result is not None:
            return _write_measured(measured, run_dir, result)
        why, status = measured.missing(run_dir, record, rows)
    print(f"rheo: warning: {why}", file=sys.stderr)
    return status


def _write_measured(measured, run_dir, result):
    """Write `result` into its file of `run_dir` and say so on stderr with its summary (and
    its warning): the exit status, 3 with a warning (Measurement.warning), else 0."""
    from dem_inputs.engine import rundir
    from rheo_model.results import to_jsonable

    rundir.write_atomic(run_dir / measured.file, json.dumps(to_jsonable(result), indent=measured.indent))
    print(f"{measured.kind}: {measured.summary(result)} -> {run_dir / measured.file}", file=sys.stderr)
    warning = measured.warning(result)
    if warning:
        print(f"rheo: warning: {warning}", file=sys.stderr)
        return 3
    return 0


def run_warnings(record):
    """What makes a finished run of a layer deck (chute, shear under gravity) useless for
    a depth profile, one sentence each: grains not resting on the base at the end of the
    run (base_fz = 0: still falling, the settling too short) or at the start of the tilted
    stage, and fewer dump frames in the window than the profile's blocks.

    Parameters
    ----------
    record : dict
        The run's provenance.

    Returns
    -------
    list of str
        Empty for a run that did not finish or has no depth profile.
    """
    from dem_inputs.engine import rundir

    if record.get("status") != "finished" or geometry_of(record.get("deck")).profile is None:
        return []
    run_dir = Path(record["run_dir"])
    warnings = []
    thermo = run_dir / rundir.THERMO
    rows = rundir.read_thermo(thermo) if thermo.exists() else None
    if rows is not None and len(rows["step"]) and "base_fz" in rows:
        idle = rows["base_fz"] == 0
        if idle[-1]:
            warnings.append(f"base_fz = 0 at the last step {int(rows['step'][-1])}: no grain rests "
                            "on the base, the grains are still falling; raise --settle-steps "
                            "(a layer h thick needs about (2 sqrt(h) + 4)/dt) or run longer")
        elif idle[0]:
            until = int(rows["step"][list(idle).index(False) - 1])  # the first rows' run
            warnings.append(f"base_fz = 0 from step 0 to step {until}: the grains were still "
                            "falling when the stage began; raise --settle-steps")
    every = (record.get("parameters") or {}).get("dump_every")
    last = record.get("last_step")
    if every and last is not None:
        first = (record.get("steady") or {}).get("from_step") or 0
        frames = last // every - (first + every - 1) // every + 1 if last >= first else 0
        if frames < PROFILE_BLOCKS:
            window = f"from step {first} " if first else ""
            warnings.append(f"the dump has {frames} frame(s) {window}to step {last} (dump_every "
                            f"= {every}), fewer than the {PROFILE_BLOCKS} blocks `rheo dem profile` "
                            "needs: run longer or lower --set dump_every")
    return warnings


def _summary(record):
    """One line: the deck, how it ended, where, its steady window and its geometry's
    reference heights (those the deck has)."""
    steady = record["steady"]
    window = (f"steady from step {steady['from_step']}" if steady.get("reached")
              else "not steady (no window met the criterion)")
    g = {k: v for k, v in (record.get("geometry") or {}).items() if k in ("z_base", "z_plate") and v is not None}
    where = "".join(f"; {k} = {v:.4g} d" for k, v in g.items())
    step = (f"at step {record['last_step']}" if record["last_step"] is not None
            else "before its production stage")
    return (f"{record['deck']}: {record['status']} ({record['message']}) {step}, "
            f"{record['wall_time_s']:.0f} s on {record['cores']} core(s); "
            f"{window}{where}; outputs in {record['run_dir']}")
