"""`rheo dem campaign`: run and process a table of DEM cases (validation.campaigns.cases), the
project's own (validation/campaigns/cases.toml, processed into validation/data/dem) or a user's
(--cases FILE, processed into --data, by default a folder beside --runs), each case one
job of an engine (validation.campaigns.jobs: submitit, local processes or SLURM)."""
import re
import sys
from pathlib import Path

from dem_inputs.engine.errors import BadInput
from dem_inputs.geometries import GEOMETRIES

MEMORY = re.compile(r"[1-9][0-9]*[KMGT]?")
"""sbatch's --mem: a whole number of megabytes, or with a unit K, M, G or T ("64G")."""
SBATCH_NAME = re.compile(r"[a-z][a-z0-9-]*")
SET_BY_CAMPAIGN = {"job-name": None, "nodes": None, "ntasks": "--cores", "cpus-per-task": None,
                   "time": "--time", "signal": None, "array": "--max-parallel", "output": None,
                   "error": None, "open-mode": None, "partition": "--partition",
                   "account": "--account", "qos": "--qos", "constraint": "--constraint",
                   "mem": "--mem", "exclusive": "--exclusive"}
"""sbatch options the campaign sets itself (and the option of its own that sets them):
not given again through --sbatch-arg."""
RUNS = "runs"
"""--runs when it is not given."""
SLURM_ONLY = ("--partition", "--account", "--qos", "--constraint", "--mem", "--time")


def register(dem_commands):
    """Add `campaign` (validation.campaigns.jobs) under `rheo dem`.

    Parameters
    ----------
    dem_commands : argparse._SubParsersAction
        The sub-parsers of `rheo dem`.
    """
    p = dem_commands.add_parser(
        "campaign", help="run and process a table of DEM cases (resumable)",
        description="Runs each case of a case file (default the project's, "
                    "validation/campaigns/cases.toml) in RUNS/<case> as one job (resuming an "
                    "interrupted one, extending one whose steps were raised, skipping "
                    "finished ones) and processes it on this machine when its job ends.")
    p.add_argument("--cases", metavar="FILE",
                   help="a case file (TOML, schema in validation/campaigns/cases.toml; default that file)")
    p.add_argument("--queue", choices=[*(g.queue for g in GEOMETRIES.values()), "all"], default="all",
                   help="the cases of one geometry (dem_inputs.geometries), or all")
    p.add_argument("--case", action="append", help="only this case, or the cases a shell pattern matches ('hstop_*'; repeatable)")
    p.add_argument("--runs", help=f"folder for the raw run directories (default {RUNS})")
    p.add_argument("--data", help="folder for processed data (default: validation/data/dem "
                                  "for the project's table, RUNS_data beside --runs for --cases)")
    p.add_argument("--executor", choices=["local", "slurm"], default="local",
                   help="where the jobs run: processes on this machine, or SLURM (sbatch)")
    p.add_argument("--max-parallel", type=int, default=1, metavar="N", help="jobs at once (default 1)")
    p.add_argument("--cores", type=int, default=1, metavar="N", help="MPI ranks per case (default 1)")
    p.add_argument("--time", type=int, default=None, metavar="MINUTES",
                   help="wall-time limit per job, minutes (SLURM, required there)")
    p.add_argument("--partition", help="SLURM partition")
    p.add_argument("--account", help="SLURM account")
    p.add_argument("--qos", help="SLURM quality of service")
    p.add_argument("--constraint", help="SLURM node features (sbatch --constraint, e.g. 'skylake')")
    p.add_argument("--mem", help="SLURM memory per node (sbatch --mem: megabytes, or 64G)")
    p.add_argument("--exclusive", action="store_true", help="SLURM: each job has its node to itself")
    p.add_argument("--setup", action="append", default=[], metavar="LINE",
                   help="SLURM: a shell line each job runs before the runner (repeatable: "
                        "'module load gcc', 'source ~/venv/bin/activate')")
    p.add_argument("--sbatch-arg", action="append", default=[], metavar="NAME[=VALUE]",
                   help="SLURM: any further sbatch option, without its dashes (repeatable: "
                        "mail-type=END, reservation=R, requeue)")
    p.add_argument("--process-only", action="store_true", help="re-process finished runs")
    p.add_argument("--list", action="store_true", help="list the cases and exit")
    p.set_defaults(func=campaign)


def sbatch_args(items):
    """(name, value or None) pairs of --sbatch-arg NAME[=VALUE]; BadInput for a name that
    is not an option's, or one the campaign sets itself.

    Parameters
    ----------
    items : list of str
        The --sbatch-arg values (leading dashes dropped).

    Returns
    -------
    tuple of (str, str or None)

    Raises
    ------
    BadInput
        For a malformed item, or an option in SET_BY_CAMPAIGN.
    """
    pairs = []
    for item in items:
        name, sep, value = item.partition("=")
        name = name.lstrip("-")
        if not SBATCH_NAME.fullmatch(name) or (sep and not value):
            raise BadInput(f"--sbatch-arg {item!r}: expected NAME or NAME=VALUE with an sbatch "
                           "option's name (lower-case letters, digits, -), e.g. mail-type=END")
        if name in SET_BY_CAMPAIGN:
            own = SET_BY_CAMPAIGN[name]
            raise BadInput(f"--sbatch-arg {item!r}: the campaign sets --{name} itself"
                           + (f"; use {own}" if own else ""))
        pairs.append((name, value if sep else None))
    return tuple(pairs)


def check_options(args):
    """The campaign's own options: BadInput naming the option.

    Raises
    ------
    BadInput
        For a number out of its range, a SLURM option without --executor slurm, --executor
        slurm without --time, a running option with --list (which runs nothing), or a
        malformed --mem, --setup or --sbatch-arg.
    FileNotFoundError, IsADirectoryError
        If --cases is not a file.
    NotADirectoryError, PermissionError
        If --runs or --data cannot be a writable folder.
    """
    from rheo_cli.output import check_folder, check_number

    for flag, value in (("--max-parallel", args.max_parallel), ("--cores", args.cores),
                        ("--time", args.time)):
        check_number(flag, value, 1, low_closed=True, integer=True)
    if args.list:
        refuse_running_options(args)
    if args.executor != "slurm":
        given = [flag for flag in SLURM_ONLY if getattr(args, flag[2:]) is not None]
        given += [flag for flag in ("--exclusive", "--setup", "--sbatch-arg")
                  if getattr(args, flag[2:].replace("-", "_"))]
        if given:
            raise BadInput(f"{given[0]} applies to --executor slurm only")
    if args.mem is not None and not MEMORY.fullmatch(args.mem):
        raise BadInput(f"--mem {args.mem!r}: a whole number of megabytes, or with a unit K, M, G "
                       "or T (sbatch's --mem, e.g. 64G)")
    for line in args.setup:
        if "\n" in line or not line.strip():
            raise BadInput(f"--setup {line!r}: one non-empty shell line per --setup")
    sbatch_args(args.sbatch_arg)
    _check_case_file(args.cases)
    if args.executor == "slurm" and args.time is None and not args.process_only:
        raise BadInput("--time MINUTES is needed with --executor slurm: a job asking for more "
                         "than its partition's MaxTime stays pending for ever")
    if args.list:
        check_listed_folders(args)
        return
    check_folder("--runs", runs_folder(args))
    if args.data is not None:
        check_folder("--data", args.data)


def _check_case_file(cases):
    """--cases, if given, is a regular file: FileNotFoundError, IsADirectoryError, or
    BadInput for something else (a device such as /dev/null, a pipe)."""
    import errno

    if cases is None or Path(cases).is_file():
        return
    if not Path(cases).exists():
        raise FileNotFoundError(errno.ENOENT, "not a case file", cases)
    if Path(cases).is_dir():
        raise IsADirectoryError(errno.EISDIR, "not a case file", cases)
    raise BadInput(f"--cases {cases}: not a regular file (a case file is a TOML text file)")


def runs_folder(args):
    """--runs, or RUNS when it is not given.

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    str
    """
    return RUNS if args.runs is None else args.runs


def check_listed_folders(args):
    """The folders --list reads: --data, if given, must be an existing folder (the hstop
    bisections' later trials follow from the outcomes in it: a mistyped one silently listed
    fewer cases); --runs, given, is refused where --list does not read it (the project's
    table, or --data given: it only locates a case file's default RUNS_data).

    Parameters
    ----------
    args : argparse.Namespace

    Raises
    ------
    BadInput
        For --runs that --list would ignore.
    FileNotFoundError, NotADirectoryError
        For a --data that is not an existing folder.
    """
    if args.runs is not None and (args.cases is None or args.data is not None):
        raise BadInput("--runs: --list only lists the cases and reads no run folder, so --runs "
                       "would be ignored; drop one of the two")
    if args.data is not None and not Path(args.data).is_dir():
        what = "no such folder" if not Path(args.data).exists() else "not a folder"
        raise (NotADirectoryError if Path(args.data).exists() else FileNotFoundError)(
            f"--data {args.data}: {what} (--list reads the bisections' outcomes from it)")


def refuse_running_options(args):
    """BadInput naming the first option --list would ignore (it runs nothing): --executor
    slurm, --max-parallel, --cores or --process-only."""
    ignored = [flag for flag, given in (("--executor slurm", args.executor != "local"),
                                        ("--max-parallel", args.max_parallel != 1),
                                        ("--cores", args.cores != 1),
                                        ("--process-only", args.process_only)) if given]
    if ignored:
        raise BadInput(f"{ignored[0]}: --list only lists the cases and runs nothing, so "
                       f"{ignored[0].split()[0]} would be ignored; drop one of the two")


def progress_line(text):
    """One progress line on stderr, in one write with its newline (a signal between print's
    text and its end would glue the error line that reports it to this one)."""
    sys.stderr.write(f"{text}\n")
    sys.stderr.flush()


def data_folder(args, table_file):
    """--data, or the default: the committed dataset for the project's table only.

    For a user's --cases, the default is RUNS_data beside --runs.

    Parameters
    ----------
    args : argparse.Namespace
    table_file : pathlib.Path
        The case file, resolved.

    Returns
    -------
    pathlib.Path
    """
    from validation.campaigns.cases import PROJECT_CASES
    from validation.campaigns.dataset import DATA_DIR

    if args.data is not None:
        return Path(args.data)
    if table_file == PROJECT_CASES:
        return DATA_DIR
    runs = Path(runs_folder(args)).resolve()
    return runs.parent / f"{runs.name}_data"


def campaign(args):
    """`rheo dem campaign` (args: the parsed options): exit status 0, or 3 when a case failed
    (its run or its processing), was interrupted or changed since its run."""
    from validation.campaigns import jobs
    from validation.campaigns.bisection import outcome_in
    from validation.campaigns.cases import PROJECT_CASES, load, select

    check_options(args)
    runs, table_file = runs_folder(args), Path(args.cases).resolve() if args.cases else PROJECT_CASES
    data = data_folder(args, table_file)
    outcome_of = outcome_in(data)

    def table():  # a workflow's cases (an hstop bisection) follow from the data so far
        return load(args.cases or PROJECT_CASES, outcome_of)  # named as given in its errors

    selected = select(table(), args.queue, args.case)
    if args.list:
        for case in selected:
            print(f"{case['name']:22s} {case['purpose']}  {case['overrides']}")
        return 0
    if not args.process_only:  # before anything is queued
        jobs.check_cores(selected, args.cores)
        if args.executor == "slurm":
            jobs.check_slurm()
    say = progress_line
    if args.process_only:
        whole = table()
        outcomes = {c["name"]: jobs.process(c, runs, data, whole) if jobs.previous_run(c, runs)
                    else "not run yet" for c in selected}
    else:
        engine = jobs.Engine(executor=args.executor, max_parallel=args.max_parallel,
                             cores=args.cores, time_min=args.time or jobs.Engine.time_min,
                             partition=args.partition, account=args.account, qos=args.qos,
                             constraint=args.constraint, mem=args.mem, exclusive=args.exclusive,
                             setup=tuple(args.setup), sbatch_args=sbatch_args(args.sbatch_arg),
                             poll_s=30.0 if args.executor == "slurm" else 2.0,
                             progress_s=300.0 if args.executor == "slurm" else 60.0)
        outcomes = {}
        while selected:  # rounds: each workflow's next cases once the last round's are processed
            # SIGTERM and SIGUSR2 stop it as Ctrl-C does (rheo_cli.main): its local jobs stop cleanly
            outcomes.update(jobs.run_campaign(selected, runs, data, engine, table(), say))
            if any(_unfinished(o) for o in outcomes.values()):
                break
            selected = [c for c in select(table(), args.queue, args.case) if c["name"] not in outcomes]
    if outcomes:  # the campaign's outcomes together, after its progress lines
        say(f"== the campaign's {len(outcomes)} case(s):")
    for name, outcome in outcomes.items():
        say(f"== {name}: {outcome}")
    return 3 if any(_unfinished(o) for o in outcomes.values()) else 0


def _unfinished(outcome):
    """Whether a case's outcome leaves the campaign unfinished (exit 3). A case run elsewhere
    (skipped) or not run yet is not a failure."""
    return outcome.startswith(("failed", "interrupted", "processing failed", "changed since"))
