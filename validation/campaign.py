"""Running and processing DEM cases (validation/cases.py) into a dataset (validation/dataset.py).

Each case runs with the project's decks and runner into ``RUNS/<name>/`` (raw outputs,
not committed), then is processed into ``DATA/<name>/``: ``provenance.json`` (the
runner's, plus the processing parameters and CPU time), ``thermo.csv`` (the KE / plate
series thinned), and for flowing runs ``profile.json`` (the steady-window depth profile
of `rheo dem profile`, with block-average error bars). Arrested runs keep their series:
the arrest is the result. Processing runs where the campaign was submitted, after the
case's run (one submitit job, local or SLURM: `executor`) has ended.

Units as everywhere: lengths in d, velocities in √(gd), stresses in ρgd (ρ = 0.6 ρp).
"""
import csv
import json
import re
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path


from dem_inputs import monitor
from dem_inputs.monitor import STEADY_TOL
from dem_inputs.runner import DONE
from rheo_model.results import to_jsonable
from validation.dataset import FLOWING_KE, LAST_ROWS, THERMO_STRIDE, write_index


JOBS = ".submitit"
"""Folder under RUNS for the engine's job files (pickled calls, job logs), one per job id."""


@dataclass(frozen=True)
class Engine:
    """Where the cases' jobs run (submitit). executor: "local" (processes on this machine)
    or "slurm" (one array task per case, each on one node); max_parallel: jobs at once (a
    local cap; on SLURM the array's %N); cores: MPI ranks per case; time_min: wall-time
    limit per job, minutes; partition, account: SLURM's; poll_s: s between looks at the
    jobs (SLURM: a sacct call)."""
    executor: str = "local"
    max_parallel: int = 1
    cores: int = 1
    time_min: int = 7 * 24 * 60
    partition: str | None = None
    account: str | None = None
    poll_s: float = 2.0


def previous_run(case, runs):
    """The provenance of the case's run directory RUNS/<name>, or None."""
    path = Path(runs) / case["name"] / "provenance.json"
    return json.loads(path.read_text()) if path.exists() else None


def needs_run(case, record):
    """Whether a case with this provenance (None: never run) must be run: never run,
    interrupted, or finished short of the case's steps (raised after it was found not
    steady: it is extended from its last restart). A failed run is never run again."""
    if record is None:
        return True
    if record["status"] == "finished":
        return (record["last_step"] or 0) < case["overrides"]["steps"]
    return record["status"] == "running"


def changed_since_run(case, record):
    """The case's deck variables that differ from those its run used ("" if none, or no
    run): only `steps` may change (to extend a run); `initial` is the run's own copy."""
    if record is None:
        return ""
    used = record.get("parameters") or {}
    differ = [f"{k} = {v!r}, the run's {used.get(k)!r}" for k, v in case["overrides"].items()
              if k not in ("steps", "initial") and not _same(v, used.get(k))]
    return "; ".join(differ)


def _same(a, b):
    numbers = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in (a, b))
    return abs(a - b) <= 1e-9 * max(abs(a), abs(b), 1) if numbers else str(a) == str(b)


def run_case(case, runs, cores=1, progress=sys.stderr, launcher=None):
    """Run (or resume, or extend) one case in RUNS/<name>; returns its provenance. This is
    what a job runs: it does not process the case."""
    from dem_inputs.initial import INITIAL_DATA, chute_overrides
    from dem_inputs.runner import Watch, run
    from validation.cases import rerun_command

    run_dir = Path(runs) / case["name"]
    old = previous_run(case, runs)
    if not needs_run(case, old):
        return old
    overrides = dict(case["overrides"])
    if "initial" in case:  # ON-DEM: the file sets the box and h (placed once, kept on resume)
        overrides.update(chute_overrides(case["initial"]) if old is None else
                         {"initial": str((run_dir / INITIAL_DATA).resolve())})
    watch = Watch(window=case["steady_window"], tol=STEADY_TOL, arrest=case.get("arrest", "ke"))
    return run(case["deck"], run_dir, overrides, cores=cores, watch=watch, resume=old is not None,
               progress=progress, command_line=rerun_command(case, runs),
               launcher=launcher)


def executor(engine, runs):
    """The submitit executor of `engine`, its job files under RUNS/.submitit/<job id>."""
    import submitit

    folder = Path(runs).resolve() / JOBS / "%j"
    if engine.executor == "local":
        local = submitit.LocalExecutor(folder=folder)
        local.update_parameters(timeout_min=engine.time_min, tasks_per_node=1)
        return local
    slurm = submitit.SlurmExecutor(folder=folder, max_num_timeout=0)
    # `cores` tasks on one node, one Python (use_srun=False, and submitit follows one task),
    # which starts `srun -n cores lmp` on them (launch.launcher_for)
    slurm.update_parameters(job_name="rheo-dem", nodes=1, cpus_per_task=1, time=engine.time_min,
                            use_srun=False, array_parallelism=engine.max_parallel,
                            signal_delay_s=120, additional_parameters={"ntasks": engine.cores},
                            **{k: v for k, v in (("partition", engine.partition),
                                                 ("account", engine.account)) if v})
    return slurm


def submit(engine, jobs_of, todo, runs):
    """Submit cases from `todo` (emptied as they go): on SLURM all at once as one array
    (the engine caps it at max_parallel); locally, as many as free slots allow."""
    if not todo:
        return []
    runner = executor(engine, runs)
    if engine.executor == "slurm":
        with runner.batch():
            started = [(case, runner.submit(run_case, case, runs, engine.cores)) for case in todo]
        todo.clear()
        return started
    free = engine.max_parallel - len(jobs_of)
    started = [(case, runner.submit(run_case, case, runs, engine.cores)) for case in todo[:free]]
    del todo[:free]
    return started


def plan(cases, runs):
    """(todo, outcomes, done): the cases to run, the outcomes known without running one
    (changed since its run, failed) and the cases whose runs are over (to be processed)."""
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
    data (`--process-only` re-processes all). Returns {name: outcome} with outcome
    "processed", "up to date", "interrupted" or "failed: ..." (with the log's path)."""
    runs = Path(runs).resolve()
    table = cases if table is None else table
    todo, outcomes, done = plan(cases, runs)
    jobs_of = {}
    try:
        _start(engine, jobs_of, todo, runs, say)
        for case in done:
            outcomes[case["name"]] = (process(case, runs, data_dir, table)
                                      if stale(case, runs, data_dir) else "up to date")
        while todo or jobs_of:
            time.sleep(engine.poll_s)
            for name, (case, job) in list(jobs_of.items()):
                if job.done():  # submitit's cached state: one sacct per poll on SLURM
                    del jobs_of[name]
                    outcomes[name] = collect(case, job, runs, data_dir, table)
                    say(f"== {name}: {outcomes[name]}")
            _start(engine, jobs_of, todo, runs, say)
    except BaseException:  # Ctrl-C, SIGTERM: local runs stop cleanly (resumable)
        stop(engine, jobs_of, runs, say)
        if engine.executor == "local":
            for name, (case, job) in jobs_of.items():
                say(f"== {name}: {collect(case, job, runs, data_dir, table)}")
        raise
    return outcomes


def _start(engine, jobs_of, todo, runs, say):
    for case, job in submit(engine, jobs_of, todo, runs):
        jobs_of[case["name"]] = (case, job)
        say(f"== {case['name']}: submitted as job {job.job_id} (log {job.paths.stderr})")


def stale(case, runs, data_dir):
    """Whether a case's processed data is missing or older than its run's provenance."""
    run, data = Path(runs) / case["name"] / "provenance.json", Path(data_dir) / case["name"] / "provenance.json"
    return not data.exists() or data.stat().st_mtime < run.stat().st_mtime


STOP_GRACE_S = 120.0
"""s a stopping local job is given to end by itself: LAMMPS checks STOP every thermo row
(100 steps, well under a second) and then writes restart.last and the provenance."""


def stop(engine, jobs_of, runs, say):
    """Stop the local jobs still running: STOP in each run directory (LAMMPS ends at its
    next thermo row, the runner records the segment as interrupted and the case resumes
    next time), then, after STOP_GRACE_S, cancel what is left (submitit sends SIGINT and
    kills the job a second later: the run resumes from its last restart file, its last
    segment unrecorded). SLURM jobs run on, and are said to."""
    if engine.executor != "local":
        for name, (_, job) in jobs_of.items():
            say(f"== {name}: job {job.job_id} still queued or running (scancel it to stop it)")
        return
    for name in jobs_of:
        if (Path(runs) / name).is_dir():
            (Path(runs) / name / "STOP").touch()
    deadline = time.monotonic() + STOP_GRACE_S
    while time.monotonic() < deadline and not all(job.done() for _, job in jobs_of.values()):
        time.sleep(0.5)
    for name, (_, job) in jobs_of.items():
        if not job.done():
            say(f"== {name}: did not stop within {STOP_GRACE_S:g} s: cancelled")
            job.cancel(check=False)
            job.wait()


def failure(case, runs, message, log=None):
    """The outcome line of a failed case, naming its logs."""
    logs = [str(p) for p in (log, Path(runs) / case["name"] / "log.lammps") if p and Path(p).exists()]
    return f"failed: {message} (see {', '.join(logs) or Path(runs) / case['name']})"


def collect(case, job, runs, data_dir, table):
    """The outcome of a case whose job has ended: processed, interrupted or failed."""
    error = job.exception()
    if error is not None:
        raised = raised_line(error)
        if raised.startswith("dem_inputs.runner.RunInUse: "):  # another runner holds the folder
            return f"skipped: {raised.split(': ', 1)[1]}"
        record = previous_run(case, runs)
        if was_stopped(error, raised) and record is not None and record["status"] == "running":
            return f"interrupted (resumes when the campaign runs again; log {job.paths.stderr})"
        return failure(case, runs, raised, job.paths.stderr)
    if job.result()["status"] not in DONE:
        return f"interrupted (resumes when the campaign runs again; log {job.paths.stderr})"
    return process(case, runs, data_dir, table)


def was_stopped(error, raised):
    """Whether a job's error means it was stopped (Ctrl-C, a signal, killed from outside:
    submitit's UncompletedJobError, not its FailedJobError subclass, which carries the
    job's traceback) rather than failed: a ValueError or a full disk is a failure,
    reported with its line, even though the run stays resumable."""
    from submitit.core.utils import FailedJobError, UncompletedJobError

    killed = isinstance(error, UncompletedJobError) and not isinstance(error, FailedJobError)
    return killed or raised.startswith("KeyboardInterrupt")


def raised_line(error):
    """The exception's own line ("ValueError: ...") in the traceback a failed job's error
    (submitit) carries, or its last line when there is none (a job killed from outside)."""
    lines = [l for l in str(error).splitlines() if l.strip()]
    raised = [l for l in lines if re.match(r"[\w.]+: ", l)]
    return (raised or lines or [type(error).__name__])[-1]


def process(case, runs, data_dir, table):
    """Process a finished or arrested case into data_dir and re-index it; the outcome."""
    try:
        record = process_case(case, Path(runs) / case["name"], data_dir)
        write_index(data_dir, table)
    except Exception as err:  # one case's processing never stops the others
        return f"processing failed: {type(err).__name__}: {err}"
    if record["status"] == "failed":
        return failure(case, runs, record["message"])
    return "processed" if record["status"] in DONE else f"not processed: the run is {record['status']}"


def lammps_loop_time(log_path):
    """Sum of LAMMPS' 'Loop time of T on N procs' over a log, in core-seconds (T × N): the
    DEM cost of settling and production over all completed segments (a segment killed
    before its end writes no such line and is not counted)."""
    total = 0.0
    for line in Path(log_path).read_text().splitlines():
        if line.startswith("Loop time of"):
            words = line.split()
            total += float(words[3]) * int(words[5])
    return total


def process_case(case, run_dir, data_dir):
    """Write the committed, small form of a finished or arrested run into
    ``data_dir/<name>/`` (the index, dataset.write_index, is the caller's). Only a run
    that reached steady state gets a profile: a finished run that did not is kept as
    evidence that the layer went on flowing (the flowing side of an hstop bracket), and
    is extended by raising its steps."""
    from dem_inputs import rundir
    from validation.profiles import profile_run

    out = Path(data_dir) / case["name"]
    record = json.loads((Path(run_dir) / "provenance.json").read_text())
    if record["status"] not in DONE:
        return record  # running or failed: nothing to commit
    rows = rundir.read_thermo(Path(run_dir) / "thermo.csv")
    if record["status"] == "finished":  # judged again with the current criterion
        record["steady"] = monitor.steady_record(record["deck"], record["parameters"], rows,
                                                 case["steady_window"], STEADY_TOL)
    if (record["deck"] == "chute" and record["status"] == "finished" and not record["steady"]["reached"]
            and min(rows["ke"][-LAST_ROWS:]) <= FLOWING_KE):
        shutil.rmtree(out, ignore_errors=True)  # undecided: neither steady, stopped, nor clearly flowing
        return record
    out.mkdir(parents=True, exist_ok=True)
    (out / "profile.json").unlink(missing_ok=True)
    (out / "bulk.json").unlink(missing_ok=True)
    record["campaign"] = {"purpose": case["purpose"], "overrides": case["overrides"],
                          "steady_window": case["steady_window"], "steady_tol": STEADY_TOL,
                          "thermo_stride": THERMO_STRIDE,
                          "cpu_time_s": lammps_loop_time(Path(run_dir) / "log.lammps"),
                          "processed": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    if record["deck"] == "chute":
        record["arrest_times"] = arrest_times(rows)
    _thin_thermo(Path(run_dir) / "thermo.csv", out / "thermo.csv")
    if record["deck"] == "simple_shear" and record["status"] == "finished":
        _write_bulk(record, rows, run_dir, out)
    elif record["status"] == "finished" and record["steady"]["reached"]:
        profile = profile_run(run_dir, from_step=record["steady"]["from_step"]).to_dict()
        (out / "profile.json").write_text(json.dumps(to_jsonable(profile)))
    (out / "provenance.json").write_text(json.dumps(record, indent=1))
    return record


def arrest_times(rows):
    """{criterion: first time (√(d/g)) at or after monitor.ARREST_AFTER at which the series
    meets it, or None}: the project's KE test and MercuryDPM's E_kin/E_elastic test, judged
    on the same run (a run stops at the one it was watched by)."""

    times = {}
    for criterion in monitor.ARREST_CRITERIA:
        if criterion == "elastic" and "elastic" not in rows:
            times[criterion] = None
            continue
        series, threshold = monitor.arrest_measure(rows, criterion)
        hit = (rows["time"] >= monitor.ARREST_AFTER) & (series < threshold)
        times[criterion] = float(rows["time"][hit][0]) if hit.any() else None
    return times


def _write_bulk(record, rows, run_dir, out):
    """bulk.json of a simple-shear run (validation.bulk.steady_bulk; none for a drifting
    run), its window verdict in the provenance. Each case's drifts are in its provenance."""
    from validation.bulk import pressure_warning, steady_bulk

    verdict, result = steady_bulk(run_dir, record, rows, STEADY_TOL)
    record["steady"]["window_verdict"] = verdict
    if result is None:
        return
    if pressure_warning(result):
        print(f"   {record.get('name', run_dir)}: warning: {pressure_warning(result)}", file=sys.stderr)
    (out / "bulk.json").write_text(json.dumps(to_jsonable({**result.to_dict(), "window_verdict": verdict}), indent=1))


def _thin_thermo(source, target):
    """Copy the thermo rows at multiples of THERMO_STRIDE steps, and the last row (where an
    arrested run stopped: the arrest test holds there, not always a stride before)."""
    with open(source) as f, open(target, "w", newline="") as g:
        rows = csv.reader(f)
        writer = csv.writer(g)
        writer.writerow(next(rows))
        last = None
        for row in rows:
            last = row
            if int(float(row[0])) % THERMO_STRIDE == 0:
                writer.writerow(row)
                last = None
        if last is not None:
            writer.writerow(last)


