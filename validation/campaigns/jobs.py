"""Running and processing DEM cases (validation/campaigns/cases.py) into a dataset (validation/campaigns/dataset.py).

Each case runs with the project's decks and runner into ``RUNS/<name>/`` (raw outputs,
not committed), then is processed into ``DATA/<name>/``: ``provenance.json`` (the
runner's, plus the processing parameters and CPU time), ``thermo.csv`` (the KE / plate
series thinned), and for flowing runs their measurement (validation.post.MEASUREMENTS, by
the geometry's): ``profile.json`` (the steady-window depth profile of `rheo dem profile`,
with block-average error bars), ``bulk.json`` (simple shear) or ``field.json`` (the
split-bottom cell's u_x(y, z), `rheo dem field`). Arrested runs keep their series:
the arrest is the result. Processing runs where the campaign was submitted, after the
case's run (one submitit job, local or SLURM: `executor`) has ended. A case that a
job's time limit stopped (the runner's clean stop on SLURM's warning, or SLURM's
TIMEOUT) is submitted again and resumes from its restart, as long as each job advances it.

Nothing processed is lost: a case is processed into a folder beside its old data and the
two are swapped only once every file is written (and flushed), so a processing that fails
(a truncated dump) leaves the old profile, thermo and provenance as they were.

Units as everywhere: lengths in d, velocities in √(gd), stresses in ρgd (ρ = φu ρp, rheo_model.units).
"""
import csv
import io
import json
import math
import os
import re
import shlex
import shutil
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from dem_inputs.engine import monitor, provenance, rundir
from dem_inputs.engine.errors import BadInput, Unavailable, deliberate
from dem_inputs.engine.monitor import STEADY_TOL
from dem_inputs.engine.runner import DONE, TIME_LIMIT, RunInUse
from dem_inputs.geometries import geometry_of
from validation.campaigns.dataset import FLOWING_KE, LAST_ROWS, THERMO_STRIDE, write_index
from validation.dataset.schemas import check_case_files


JOBS = ".submitit"
"""Folder under RUNS for the engine's job files (pickled calls, job logs), one per job id."""


@dataclass(frozen=True)
class Engine:
    """Where the cases' jobs run (submitit). executor: "local" (processes on this machine)
    or "slurm" (one array task per case, each on one node); max_parallel: jobs at once (a
    local cap; on SLURM the array's %N); cores: MPI ranks per case; time_min: wall-time
    limit per job, minutes; poll_s: s between looks at the jobs (SLURM: a sacct call);
    progress_s: s between the lines that show each running case's last progress line;
    signal_s: s before the time limit at which SLURM warns the job (SIGUSR2 to the batch
    shell, `--signal=B:USR2@signal_s`), for its runner to stop LAMMPS at a restart.
    SLURM's own: partition, account, qos, constraint, mem (sbatch's --mem, e.g. "64G"),
    exclusive (a node to itself), setup (shell lines run in the job before the runner:
    module loads, environment activation), sbatch_args ((name, value) pairs, any further
    sbatch option: ("mail-type", "END"); value None for a flag)."""
    executor: str = "local"
    max_parallel: int = 1
    cores: int = 1
    time_min: int = 7 * 24 * 60
    partition: str | None = None
    account: str | None = None
    qos: str | None = None
    constraint: str | None = None
    mem: str | None = None
    exclusive: bool = False
    setup: tuple = ()
    sbatch_args: tuple = ()
    signal_s: int = 120
    poll_s: float = 2.0
    progress_s: float = 60.0


def previous_run(case, runs):
    """The provenance of the case's run directory RUNS/<name>, or None.

    Parameters
    ----------
    case : dict
        A loaded case (validation.campaigns.cases).
    runs : str or pathlib.Path
        The runs folder, RUNS.

    Returns
    -------
    dict or None
        None when the case has no run (no provenance.json).

    Raises
    ------
    BadInput
        A provenance.json that is not one (dem_inputs.engine.provenance.read).
    """
    return provenance.read(Path(runs) / case["name"] / rundir.PROVENANCE)


def needs_run(case, record):
    """Whether a case with this provenance (None: never run) must be run: never run,
    interrupted, or finished short of the case's steps (raised after it was found not
    steady: it is extended from its last restart). A failed or arrested run is never run
    again.

    Parameters
    ----------
    case : dict
    record : dict or None
        The provenance of its run (`previous_run`).

    Returns
    -------
    bool
    """
    if record is None:
        return True
    if record["status"] == "finished":
        return (record["last_step"] or 0) < case["overrides"]["steps"]
    return record["status"] == "running"


def changed_since_run(case, record):
    """The case's deck variables that differ from those its run used ("" if none, or no
    run): only `steps` may change (to extend a run); `initial` is the run's own copy.
    Numbers agree to a relative 1e-9; other values as text.

    Parameters
    ----------
    case : dict
    record : dict or None
        The provenance of its run.

    Returns
    -------
    str
        "key = value, the run's value" per variable, joined by "; ".
    """
    if record is None:
        return ""
    used = record.get("parameters") or {}
    differ = [f"{k} = {v!r}, the run's {used.get(k)!r}" for k, v in case["overrides"].items()
              if k not in ("steps", "initial") and not _same(v, used.get(k))]
    return "; ".join(differ)


def _same(a, b):
    numbers = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in (a, b))
    return abs(a - b) <= 1e-9 * max(abs(a), abs(b), 1) if numbers else str(a) == str(b)


def run_case(case, runs, cores=1, progress=sys.stderr, launcher=None, command_line=None,
             stop_since=None):
    """Run (or resume, or extend) one case in RUNS/<name>; returns its provenance. This is
    what a job runs: it does not process the case. command_line: what its provenance
    records as the command that reruns it (default cases.rerun_command; the campaign
    passes it, so that a job does not import the case tables' modules, scipy among them:
    seconds of a job's start on a loaded node). stop_since: the job's submission (epoch
    s); a STOP made since then stops it even before its run starts (Watch.stop_since).

    Parameters
    ----------
    case : dict
        A loaded case (its ``overrides``, ``steady_window`` in √(d/g), ``arrest``).
    runs : str or pathlib.Path
    cores : int, optional
        MPI ranks.
    progress : file, optional
        Where the runner's progress lines go besides progress.log.
    launcher : dem_inputs.engine.launch.Launcher, optional
        How LAMMPS starts (default: the runner's for ``cores``).

    Returns
    -------
    dict
        The run's provenance (the previous one, unchanged, when it needs no run).
    """
    from dem_inputs.engine.runner import Watch, run

    if command_line is None:
        from validation.campaigns.cases import rerun_command

        command_line = rerun_command(case, runs)

    run_dir = Path(runs) / case["name"]
    old = previous_run(case, runs)
    if not needs_run(case, old):
        return old
    watch = Watch(window=case["steady_window"], tol=STEADY_TOL, arrest=case.get("arrest", "ke"),
                  stop_since=stop_since)
    if threading.current_thread() is threading.main_thread():
        # a job's time-limit warning is the runner's to handle while LAMMPS runs (it stops it
        # at a restart); before and after that it is ignored (WARNING_IGNORED)
        signal.signal(signal.SIGUSR2, signal.SIG_IGN)
    return run(case["deck"], run_dir, _overrides(case, run_dir, old), cores=cores, watch=watch,
               resume=old is not None, progress=progress, command_line=command_line, launcher=launcher)


def _overrides(case, run_dir, old):
    """A case's deck variables for its run in `run_dir`: an ON-DEM case's `initial` file sets
    the box and h, placed once and kept on resume (`old`: the run's previous provenance)."""
    from dem_inputs.engine.initial import INITIAL_DATA, chute_overrides

    overrides = dict(case["overrides"])
    if "initial" in case:
        overrides.update(chute_overrides(case["initial"]) if old is None else
                         {"initial": str((run_dir / INITIAL_DATA).resolve())})
    return overrides


SLURM_PROGRAMS = ("sbatch", "sacct", "srun")
"""What the SLURM engine calls: sbatch to submit, sacct to follow the jobs (submitit),
and, inside each job, srun to start LAMMPS on its tasks."""


def check_slurm():
    """Unavailable (exit status 4) naming the SLURM programs not on PATH.

    Raises
    ------
    Unavailable
        Any of SLURM_PROGRAMS missing.
    """
    missing = [name for name in SLURM_PROGRAMS if shutil.which(name) is None]
    if missing:
        raise Unavailable(f"--executor slurm needs {', '.join(SLURM_PROGRAMS)} on PATH; not found: "
                          f"{', '.join(missing)} (run on the cluster's login node, or --executor local)")


WARNING_IGNORED = "trap '' USR2  # the time-limit warning is the runner's (the job's Python inherits this until then)"
"""The batch script's first line: SIGUSR2 ignored until the runner watches LAMMPS, so that
a warning that comes while the job starts (setup lines, Python importing the harness) is
neither fatal to the shell nor taken by submitit's own handler (which would end the job as
failed, its run unrecorded); SLURM's TIMEOUT then requeues the case."""


def sbatch_options(engine):
    """The sbatch options of a case's job beyond submitit's own: `cores` tasks on one node
    (one Python, use_srun=False, which starts `srun -n cores lmp` on them), the time-limit
    warning to the batch shell (B:), and the user's options; wckey left to the site.

    Parameters
    ----------
    engine : Engine

    Returns
    -------
    dict
        {sbatch option: value}; a flag (value None in sbatch_args) as True.
    """
    options = {"ntasks": engine.cores, "signal": f"B:USR2@{engine.signal_s}"}
    for name, value in engine.sbatch_args:
        options[name] = True if value is None else value
    return options


def check_cores(cases, cores):
    """BadInput naming the case and its file for a case that `cores` MPI ranks cannot run
    (a box they cannot split into sub-domains of at least 2 d: an ON-DEM 20 x 10 d box
    takes at most 50): refused before anything is queued, not in a job.

    Parameters
    ----------
    cases : list of dict
    cores : int
        MPI ranks per case.

    Raises
    ------
    BadInput
        The first case the deck's checks refuse at ``cores`` ranks.
    """
    from dem_inputs import decks
    from dem_inputs.engine.initial import chute_overrides
    from dem_inputs.engine.checks import check

    for case in cases:
        variables = {**decks.defaults(case["deck"]), **case["overrides"],
                     **(chute_overrides(case["initial"]) if "initial" in case else {})}
        try:
            check(case["deck"], variables, cores)
        except ValueError as err:
            if not deliberate(err):
                raise
            raise BadInput(f"--cases {case.get('cases_file')}: case {case['name']}: {err}") from None


def executor(engine, runs):
    """The submitit executor of `engine`, its job files under RUNS/.submitit/<job id>.

    On SLURM the job's Python is exec'd by the batch script, so that it is the batch shell
    that `--signal=B:USR2@...` warns (a shell running it as a child would die of the
    signal and end the job); its runner then stops LAMMPS cleanly at a restart.

    Returns
    -------
    submitit.LocalExecutor or submitit.SlurmExecutor

    Raises
    ------
    Unavailable
        executor "slurm" without SLURM's programs (check_slurm).
    """
    import submitit

    folder = Path(runs).resolve() / JOBS / "%j"
    if engine.executor == "local":
        local = submitit.LocalExecutor(folder=folder)
        local.update_parameters(timeout_min=engine.time_min, tasks_per_node=1,
                                signal_delay_s=engine.signal_s)
        return local
    check_slurm()
    slurm = submitit.SlurmExecutor(folder=folder, max_num_timeout=0,
                                   python=f"exec {shlex.quote(sys.executable)}")
    chosen = {"partition": engine.partition, "account": engine.account, "qos": engine.qos,
              "constraint": engine.constraint, "mem": engine.mem,
              "exclusive": True if engine.exclusive else None}
    slurm.update_parameters(job_name="rheo-dem", nodes=1, cpus_per_task=1, time=engine.time_min,
                            use_srun=False, array_parallelism=engine.max_parallel, wckey=None,
                            setup=[WARNING_IGNORED, *engine.setup], additional_parameters=sbatch_options(engine),
                            **{k: v for k, v in chosen.items() if v is not None})
    return slurm


def submit(engine, jobs_of, todo, runs):
    """Submit cases from `todo` (emptied as they go): on SLURM all at once as one array
    (the engine caps it at max_parallel); locally, as many as free slots allow.

    Parameters
    ----------
    engine : Engine
    jobs_of : dict
        The jobs running, {name: (case, job, progress mark)}: locally they take slots.
    todo : list of dict
        Cases to run; the submitted ones are removed from it.
    runs : str or pathlib.Path

    Returns
    -------
    list of (dict, submitit.Job)
    """
    from validation.campaigns.cases import rerun_command

    if not todo:
        return []
    runner = executor(engine, runs)

    def job(case):
        return runner.submit(run_case, case, runs, engine.cores, command_line=rerun_command(case, runs),
                             stop_since=time.time())

    if engine.executor == "slurm":
        with runner.batch():
            started = [(case, job(case)) for case in todo]
        todo.clear()
        return started
    free = engine.max_parallel - len(jobs_of)
    started = [(case, job(case)) for case in todo[:free]]
    del todo[:free]
    return started


STALLED_JOBS = 2
"""Jobs in a row that a case may end at their time limit without advancing its run (a
node slow to start the job, a restart redone) before it is reported, not resubmitted:
then its --time is too short to reach a restart."""


def progress_mark(case, runs):
    """(segments recorded, last step or -1) of a case's run: what a job advances.

    Returns
    -------
    tuple of int
        (0, -1) for a case never run; steps are LAMMPS timesteps.
    """
    record = previous_run(case, runs)
    if record is None:
        return 0, -1
    return len(record["segments"]), -1 if record["last_step"] is None else record["last_step"]


def time_limit_advance(case, job, runs, before):
    """The steps by which a case's job advanced its run (>= 0) if the job ended at its time
    limit with the run resumable: the runner stopped on SLURM's warning (a segment of this
    job stopped by runner.TIME_LIMIT, or lmp killed by SIGUSR2 where the warning reached
    the job's steps), or SLURM ended the job (TIMEOUT); else None. `before`: the run's
    progress_mark when the job was submitted.

    Returns
    -------
    int or None
        LAMMPS timesteps.
    """
    record = previous_run(case, runs)
    if record is not None and record["status"] != "running":
        return None
    segments, step = progress_mark(case, runs)
    stopped = record["segments"][-1].get("stopped_by") if segments > before[0] else None
    if not (stopped in (TIME_LIMIT, "lmp killed by SIGUSR2") or final_state(job) == "TIMEOUT"):
        return None
    return max(step - before[1], 0)


FINAL_STATE_WAIT_S = 90.0
"""s to wait for SLURM to record how a job ended once its result is written: the job's
Python may finish (its runner stopped by SIGTERM at the limit) before SLURM, which then
still shows RUNNING for up to its KillWait (30 s by default), marks it TIMEOUT."""


def final_state(job):
    """The state a job ended in (SLURM: asked again until it is no longer RUNNING or
    COMPLETING, up to FINAL_STATE_WAIT_S; a local job's state as it is).

    Parameters
    ----------
    job : submitit.Job

    Returns
    -------
    str
        submitit's state, e.g. "COMPLETED", "FAILED", "TIMEOUT".
    """
    from submitit.slurm.slurm import SlurmJob

    deadline = time.monotonic() + FINAL_STATE_WAIT_S
    state = job.state
    while state in ("RUNNING", "COMPLETING") and isinstance(job, SlurmJob) and time.monotonic() < deadline:
        time.sleep(1.0)
        state = job.get_info(mode="force").get("State", state)
    return state


def plan(cases, runs):
    """(todo, outcomes, done): the cases to run, the outcomes known without running one
    (changed since its run, failed) and the cases whose runs are over (to be processed).

    Parameters
    ----------
    cases : list of dict
    runs : pathlib.Path
        The runs folder (a Path: the outcome lines join it with the case's name).

    Returns
    -------
    todo : list of dict
    outcomes : dict
        {name: outcome line}.
    done : list of dict
    """
    todo, outcomes, done = [], {}, []
    for case in cases:
        record = previous_run(case, runs)
        changed = changed_since_run(case, record)
        if changed:
            outcomes[case["name"]] = (f"changed since its run ({changed}): remove "
                                      f"{runs / case['name']} to run it again")
        elif record is not None and record["status"] == "failed":
            outcomes[case["name"]] = failure(case, runs, record["message"])
        elif needs_run(case, record):
            todo.append(case)
        else:
            done.append(case)
    return todo, outcomes, done


def run_campaign(cases, runs, data_dir, engine=Engine(), table=None, say=print):
    """Run the cases that need it as jobs through `engine` and process each on this
    machine once its job ends (into `data_dir`, indexed against `table`, default `cases`);
    a failing case is reported with its log and the others go on. Cases already over are
    processed once the first jobs are out, and only when their run is newer than their
    data (`--process-only` re-processes all); `say` prints each progress line.

    Returns
    -------
    dict
        {name: outcome}: "processed", "up to date", "interrupted ...", "skipped: ...",
        "changed since its run ...", "processing failed: ...", "not processed: ..." or
        "failed: ..." (with the log's path).
    """
    runs = Path(runs).resolve()
    table = cases if table is None else table
    todo, outcomes, done = plan(cases, runs)
    jobs_of, stalled = {}, {}  # stalled: jobs in a row that ended at their limit, not advanced
    shown = {}
    try:
        _start(engine, jobs_of, todo, runs, say)
        for case in done:
            outcomes[case["name"]] = (process(case, runs, data_dir, table)
                                      if stale(case, runs, data_dir) else "up to date")
        while todo or jobs_of:
            time.sleep(engine.poll_s)
            show_progress(jobs_of, runs, engine.progress_s, shown, say)
            for name, (case, job, before) in list(jobs_of.items()):
                if job.done():  # submitit's cached state: one sacct per poll on SLURM
                    del jobs_of[name]
                    advance = time_limit_advance(case, job, runs, before)
                    stalled[name] = 0 if advance else stalled.get(name, 0) + 1
                    if advance is not None and stalled[name] <= STALLED_JOBS:
                        todo.append(case)
                        say(f"== {name}: stopped by its time limit at step {progress_mark(case, runs)[1]}"
                            f" (+{advance}): submitted again, to resume")
                        continue
                    outcomes[name] = collect(case, job, runs, data_dir, table)
                    say(f"== {name}: {outcomes[name]}")
            _start(engine, jobs_of, todo, runs, say)
    except BaseException:  # Ctrl-C, SIGTERM: local runs stop cleanly (resumable)
        stop(engine, jobs_of, runs, say)
        if engine.executor == "local":
            for name, (case, job, _) in jobs_of.items():
                say(f"== {name}: {collect(case, job, runs, data_dir, table)}")
        raise
    return outcomes


def show_progress(jobs_of, runs, every, shown, say):
    """Each running case's last progress line (RUNS/<name>/progress.log: the step, time,
    KE, rate and time left, or the settling stage's LAMMPS line), once it is new and at most
    every `every` s per case; `shown`: {name: (time shown, line)}, kept between calls.

    Parameters
    ----------
    jobs_of : dict
        {name: (case, job, progress mark)} of the jobs running.
    runs : str or pathlib.Path
    every : float
        Seconds.
    shown : dict
        Updated in place.
    say : callable
        Prints one line.
    """
    now = time.monotonic()
    for name in jobs_of:
        last_time, last_line = shown.get(name, (-math.inf, None))
        if now - last_time < every:
            continue
        line = _last_line(Path(runs) / name / rundir.PROGRESS)
        if line and line != last_line:
            shown[name] = (now, line)
            say(f"== {name}: {line}")


def _last_line(path):
    try:
        lines = path.read_text().splitlines()
    except FileNotFoundError:
        return None
    return lines[-1] if lines else None


def _start(engine, jobs_of, todo, runs, say):
    marks = {case["name"]: progress_mark(case, runs) for case in todo}
    for case, job in submit(engine, jobs_of, todo, runs):
        jobs_of[case["name"]] = (case, job, marks[case["name"]])
        say(f"== {case['name']}: submitted as job {job.job_id} (log {job.paths.stderr})")


def stale(case, runs, data_dir):
    """Whether a case's processed data is missing or older than its run's provenance.

    Returns
    -------
    bool
    """
    run, data = Path(runs) / case["name"] / "provenance.json", Path(data_dir) / case["name"] / "provenance.json"
    return not data.exists() or data.stat().st_mtime < run.stat().st_mtime


STOP_GRACE_S = 120.0
"""s a stopping local job is given to end by itself: LAMMPS checks STOP every thermo row
(100 steps, well under a second) and then writes restart.last and the provenance."""


def stop(engine, jobs_of, runs, say):
    """Stop the local jobs still running: STOP in each run directory, made if the job has
    not yet made it (LAMMPS ends at its next thermo row, or at once while it settles; a
    job whose runner has not started stops as it starts, run_case's stop_since; the runner
    records the segment as interrupted and the case resumes next time), then, after
    STOP_GRACE_S, cancel what is left (submitit sends SIGINT and kills the job a second
    later: the run resumes from its last restart file, its last segment unrecorded).
    SLURM jobs run on, and are said to.

    Parameters
    ----------
    engine : Engine
    jobs_of : dict
        {name: (case, job, progress mark)} of the jobs running.
    runs : str or pathlib.Path
    say : callable
        Prints one line.
    """
    if engine.executor != "local":
        for name, (_, job, _) in jobs_of.items():
            say(f"== {name}: job {job.job_id} still queued or running (scancel it to stop it)")
        return
    for name in jobs_of:
        (Path(runs) / name).mkdir(parents=True, exist_ok=True)
        (Path(runs) / name / rundir.STOP).touch()
    deadline = time.monotonic() + STOP_GRACE_S
    while time.monotonic() < deadline and not all(job.done() for _, job, _ in jobs_of.values()):
        time.sleep(0.5)
    for name, (_, job, _) in jobs_of.items():
        if not job.done():
            say(f"== {name}: did not stop within {STOP_GRACE_S:g} s: cancelled")
            job.cancel(check=False)
            job.wait()


def failure(case, runs, message, log=None):
    """The outcome line of a failed case, naming its logs.

    Parameters
    ----------
    case : dict
    runs : str or pathlib.Path
    message : str
    log : str or pathlib.Path, optional
        The job's log, named first when it exists (then RUNS/<name>/log.lammps).

    Returns
    -------
    str
        "failed: <message> (see <logs>)".
    """
    logs = [str(p) for p in (log, Path(runs) / case["name"] / "log.lammps") if p and Path(p).exists()]
    return f"failed: {message} (see {', '.join(logs) or Path(runs) / case['name']})"


def collect(case, job, runs, data_dir, table):
    """The outcome of a case whose job has ended: processed (`process`'s outcome),
    interrupted, skipped (another runner holds the run) or failed.

    Returns
    -------
    str
    """
    if final_state(job) == "TIMEOUT":  # and STALLED_JOBS before it did not advance the run either
        return (f"interrupted: its jobs reached their time limit without advancing the run "
                f"(raise --time; log {job.paths.stderr})")
    error = job.exception()
    if error is not None:
        raised = raised_line(error)
        if raised.startswith(f"{RunInUse.__module__}.{RunInUse.__qualname__}: "):  # another runner holds it
            return f"skipped: {raised.split(': ', 1)[1]}"
        record = previous_run(case, runs)
        if was_stopped(error, raised) and record is None:
            return f"interrupted before its run started (runs when the campaign runs again; log {job.paths.stderr})"
        if was_stopped(error, raised) and record["status"] == "running":
            return f"interrupted (resumes when the campaign runs again; log {job.paths.stderr})"
        return failure(case, runs, raised, job.paths.stderr)
    if job.result()["status"] not in DONE:
        return f"interrupted (resumes when the campaign runs again; log {job.paths.stderr})"
    return process(case, runs, data_dir, table)


def was_stopped(error, raised):
    """Whether a job's error means it was stopped (Ctrl-C, a signal, killed from outside:
    submitit's UncompletedJobError, not its FailedJobError subclass, which carries the
    job's traceback) rather than failed: a ValueError or a full disk is a failure,
    reported with its line, even though the run stays resumable.

    Parameters
    ----------
    error : Exception
        The job's exception (submitit).
    raised : str
        Its `raised_line`.

    Returns
    -------
    bool
    """
    from submitit.core.utils import FailedJobError, UncompletedJobError

    killed = isinstance(error, UncompletedJobError) and not isinstance(error, FailedJobError)
    return killed or raised.startswith("KeyboardInterrupt")


def raised_line(error):
    """The exception's own line ("ValueError: ...") in the traceback a failed job's error
    (submitit) carries, or its last line when there is none (a job killed from outside).

    Parameters
    ----------
    error : Exception

    Returns
    -------
    str
    """
    lines = [l for l in str(error).splitlines() if l.strip()]
    raised = [l for l in lines if re.match(r"[\w.]+: ", l)]
    return (raised or lines or [type(error).__name__])[-1]


def process(case, runs, data_dir, table):
    """Process a finished or arrested case into data_dir and re-index it (and rewrite the
    bisections' table after a bisection trial); the outcome. A processing that fails on
    purpose (a corrupt or truncated output, a file error) is that case's outcome and the
    others go on; a bug is not hidden as one: it propagates.

    Returns
    -------
    str
        "processed", "processing failed: ...", a `failure` line, or "not processed: the
        run is <status>".
    """
    try:
        record = process_case(case, Path(runs) / case["name"], data_dir)
        write_index(data_dir, table)
        if "bisection" in case:  # the bisections' table follows its trials
            write_bisection_table(table, data_dir)
    except (ValueError, RuntimeError, OSError) as err:
        if not (isinstance(err, OSError) or deliberate(err)):
            raise
        return f"processing failed: {type(err).__name__}: {err}"
    if record["status"] == "failed":
        return failure(case, runs, record["message"])
    return "processed" if record["status"] in DONE else f"not processed: the run is {record['status']}"


def write_bisection_table(table, data_dir):
    """data_dir/hstop_bisection.json (validation.campaigns.bisection) of the table's
    bisections, as the processed trials in data_dir decide them.

    Parameters
    ----------
    table : list of dict
        The loaded cases (the case table).
    data_dir : str or pathlib.Path
    """
    from validation.campaigns import bisection

    found = bisection.bisections(table)
    rundir.write_atomic(Path(data_dir) / bisection.FILE,  # (a reader never sees it half written)
                        json.dumps(bisection.bisection_table(found, data_dir), indent=1) + "\n")


def lammps_loop_time(log_path):
    """Sum of LAMMPS' 'Loop time of T on N procs' over a log, in core-seconds (T × N): the
    DEM cost of settling and production over all completed segments (a segment killed
    before its end writes no such line and is not counted).

    Parameters
    ----------
    log_path : str or pathlib.Path
        A log.lammps.

    Returns
    -------
    float
        Core-seconds.
    """
    total = 0.0
    for line in Path(log_path).read_text(errors="replace").splitlines():
        if line.startswith("Loop time of"):
            words = line.split()
            total += float(words[3]) * int(words[5])
    return total


THRESHOLD_RECORDS = ("bisection", "trial")
"""The case fields that make a run a threshold trial (an hstop or hstart bisection's, or
one of the hstop ensemble's: cases.hstop_trials), copied into its provenance's campaign
record."""


def threshold_trial(case):
    """Whether a loaded case is a threshold trial (THRESHOLD_RECORDS)."""
    return any(key in case for key in THRESHOLD_RECORDS)


def process_case(case, run_dir, data_dir):
    """Write the committed, small form of a finished or arrested run into
    ``data_dir/<name>/`` (the index, dataset.write_index, is the caller's). Only a run
    that reached steady state gets its measurement (validation.post.MEASUREMENTS, by the
    geometry's ``measurement``: profile.json, or field.json for the split-bottom cell; a
    finished simple shear: bulk.json, unless its window drifts): a finished run that did not is kept as evidence that the layer
    went on flowing (the flowing side of an hstop bracket), and is extended by raising its
    steps; one whose KE falls to FLOWING_KE within its last LAST_ROWS rows (undecided;
    not a bisection trial) is removed from data_dir. Returns the run's provenance (nothing is written for a
    running or failed run); BadInput when run_dir holds no provenance."""
    from rheo_model.results import to_jsonable
    from validation.post import MEASUREMENTS

    out = Path(data_dir) / case["name"]
    recover(out)
    record = provenance.read(Path(run_dir) / rundir.PROVENANCE)
    if record is None:
        raise BadInput(f"{run_dir}: no {rundir.PROVENANCE}, not a run directory")
    if record["status"] not in DONE:
        return record  # running or failed: nothing to commit
    rows = rundir.read_thermo(Path(run_dir) / rundir.THERMO)
    geometry = geometry_of(record["deck"])
    if record["status"] == "finished":  # judged again with the current criterion
        record["steady"] = monitor.steady_record(record["deck"], record["parameters"], rows,
                                                 case["steady_window"], STEADY_TOL)
    if (geometry.can_arrest(record["parameters"]) and record["status"] == "finished" and not record["steady"]["reached"]
            and min(rows["ke"][-LAST_ROWS:]) <= FLOWING_KE and not threshold_trial(case)):
        shutil.rmtree(out, ignore_errors=True)  # undecided: neither steady, stopped, nor clearly flowing
        return record  # (a threshold trial is kept whatever its end: the arrest statistics judge it)
    record["campaign"] = {"purpose": case["purpose"], "overrides": case["overrides"],
                          "steady_window": case["steady_window"], "steady_tol": STEADY_TOL,
                          "thermo_stride": THERMO_STRIDE,
                          "cpu_time_s": lammps_loop_time(Path(run_dir) / rundir.LOG),
                          "processed": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                          **{key: case[key] for key in THRESHOLD_RECORDS if key in case}}
    if geometry.can_arrest(record["parameters"]):
        record["arrest_times"] = arrest_times(rows)
    files = {"thermo.csv": _thin_thermo(Path(run_dir) / rundir.THERMO)}
    measured = MEASUREMENTS[geometry.measurement]
    content = measured.measure(run_dir, record, rows, STEADY_TOL)
    if content is not None:
        files[measured.file] = json.dumps(to_jsonable(content), indent=measured.indent)
        if measured.warning(content):   # e.g. a simple shear that missed its p0
            print(f"   {record.get('name', run_dir)}: warning: {measured.warning(content)}", file=sys.stderr)
    files["provenance.json"] = json.dumps(record, indent=1)
    check_case_files(files, record["deck"])  # BadInput naming a file its schema refuses (validation/dataset)
    replace_folder(out, files)
    return record


def _sibling(folder, tag):
    """A hidden folder beside `folder` (not a case: dataset.processed_cases skips it)."""
    return folder.with_name(f".{folder.name}.{tag}")


def replace_folder(folder, files):
    """Make `folder` hold exactly `files` ({name: text}): written and flushed into a new
    folder beside it, which then takes its place (two renames; `recover` finishes a swap a
    crash cut in between). Until then the old folder is whole.

    Parameters
    ----------
    folder : str or pathlib.Path
    files : dict of str
        {file name: text}.
    """
    folder = Path(folder)
    new, old = _sibling(folder, "new"), _sibling(folder, "old")
    shutil.rmtree(new, ignore_errors=True)
    new.mkdir(parents=True)
    for name, text in files.items():
        rundir.write_atomic(new / name, text)
    shutil.rmtree(old, ignore_errors=True)
    if folder.exists():
        os.rename(folder, old)
    os.rename(new, folder)
    rundir.fsync_folder(folder.parent)
    shutil.rmtree(old, ignore_errors=True)


def recover(folder):
    """After a crash inside replace_folder: the old data back if the new never took its
    place, and no half-written new folder left.

    Parameters
    ----------
    folder : str or pathlib.Path
    """
    folder = Path(folder)
    old = _sibling(folder, "old")
    if old.exists() and not folder.exists():
        os.rename(old, folder)
    shutil.rmtree(_sibling(folder, "new"), ignore_errors=True)


def arrest_times(rows):
    """{criterion: first time (√(d/g)) at or after monitor.ARREST_AFTER at which the series
    meets it, or None}: the project's KE test and MercuryDPM's E_kin/E_elastic test, judged
    on the same run (a run stops at the one it was watched by).

    Parameters
    ----------
    rows : dict of numpy.ndarray
        The run's thermo columns (rundir.read_thermo): ``time`` in √(d/g), ``ke`` per grain
        in m g d, ``elastic`` when recorded (None for "elastic" without it).

    Returns
    -------
    dict
        {criterion of monitor.ARREST_CRITERIA: float or None}.
    """

    times = {}
    for criterion in monitor.ARREST_CRITERIA:
        if criterion == "elastic" and "elastic" not in rows:
            times[criterion] = None
            continue
        series, threshold = monitor.arrest_measure(rows, criterion)
        hit = (rows["time"] >= monitor.ARREST_AFTER) & (series < threshold)
        times[criterion] = float(rows["time"][hit][0]) if hit.any() else None
    return times


def _thin_thermo(source):
    """The thermo rows at multiples of THERMO_STRIDE steps, and the last two rows (an
    arrested run's: the row where the arrest test held, and the next, where LAMMPS read the
    STOP; an oscillating E_kin/E_elastic may be back above its threshold there), as CSV text."""
    g = io.StringIO(newline="")
    with open(source) as f:
        rows = csv.reader(f)
        writer = csv.writer(g)
        writer.writerow(next(rows))
        tail = []  # the rows after the last one kept, at most two
        for row in rows:
            if int(float(row[0])) % THERMO_STRIDE == 0:
                writer.writerow(row)
                tail = []
            else:
                tail = (tail + [row])[-2:]
        writer.writerows(tail)
    return g.getvalue()


