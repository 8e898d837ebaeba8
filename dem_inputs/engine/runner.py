"""Run a deck in a run directory and watch it: fresh start or resume from the last
restart, progress on stderr and in progress.log, stop on failure, arrest or (on request)
steady state, and a provenance.json that says which of these happened.

A run is one object (Run) that goes through prepare, launch, watch and finish; how
LAMMPS is started is injected (dem_inputs.engine.launch: bare lmp, mpiexec, srun in a SLURM
job). A broken run ends with status "failed" in provenance.json and a RunFailed: it
is never reported as a result.

Signals to the runner (main thread only): SIGINT and SIGTERM stop the run cleanly at its
next thermo row (it stays "running": `--resume` continues it); so does SIGUSR2, the
warning a SLURM job gets before its time limit (`--signal=B:USR2@120`), and the segment
then records that the time limit stopped it (a campaign requeues such a case).

Steps are LAMMPS timesteps, simulated times and steady windows in sqrt(d/g), wall times
and polling intervals in s, the KE in m g d per flowing grain.
"""
import contextlib
import errno
import signal
import sys
import threading
import time
from dataclasses import dataclass, replace
from datetime import datetime, timezone
from pathlib import Path

import filelock
import numpy as np

from dem_inputs import decks
from dem_inputs.engine import launch, monitor, provenance, rundir
from dem_inputs.engine.checks import check, processor_grid
from dem_inputs.engine.errors import BadInput, RunFailed
from dem_inputs.engine.initial import INITIAL_DATA, place_initial
from dem_inputs.geometries import geometry_of

DONE = ("finished", "arrested")  # ended runs: not resumed, bar extending a finished one
TIME_LIMIT = "time limit"
"""A segment's `stopped_by` when the job's time-limit warning (SIGUSR2) stopped it."""
LOCK = "run.lock"            # the flock lock file (exclusive)
SOFT_LOCK = "run.softlock"   # the soft lock's file, where the filesystem has no flock


def _previous_run(run_dir, resume, overwrite, steps=None):
    """The provenance of the run to resume, or None for a fresh start. A finished run is
    resumed only to extend it (``steps`` beyond its last step), e.g. one that did not
    reach steady state."""
    old = provenance.read(run_dir / rundir.PROVENANCE)
    if overwrite:
        return None  # the outputs go once the run directory is locked (Run.prepare)
    if old is None:
        if resume:
            raise FileNotFoundError(f"nothing to resume in {run_dir}: no {rundir.PROVENANCE}")
        leftovers = [n for n in rundir.OUTPUTS if n != rundir.STOP and (run_dir / n).exists()]
        if leftovers:
            raise FileExistsError(f"{run_dir} holds DEM outputs ({', '.join(leftovers)}) but no "
                                  "provenance: delete the folder, or replace them (rheo dem run --overwrite)")
        return None
    extend = (resume and old["status"] == "finished" and steps is not None
              and old.get("last_step") is not None and int(steps) > old["last_step"])
    if old["status"] in DONE and not extend:
        raise FileExistsError(f"{run_dir} holds a {old['status']} run: use --overwrite to replace it"
                              + (", or --resume with more --steps to extend it" if old["status"] == "finished" else ""))
    if old["status"] == "failed":
        raise RunFailed(f"the run in {run_dir} failed ({old['message']}); it cannot be "
                        "resumed: change its input and use --overwrite")
    if not resume:
        raise FileExistsError(f"{run_dir} holds an unfinished run: use --resume to continue "
                              "it or --overwrite to start again")
    return old


def _resume_point(run_dir, profile_every):
    """(restart file, its step) to continue from: the latest readable restart at a
    multiple of `profile_every` (steps) if it is at most one profile block behind the
    latest readable one, else that latest one. LAMMPS's fix ave/chunk restarted inside a
    profile block skips that block (the segment then records it, `profile_block_lost`):
    redoing at most one block's steps keeps every block. (None, None) when the run never
    got as far as a restart nor a thermo row (it starts again: nothing is lost). RunFailed
    naming each file when the run has outputs but no readable restart: a fresh start would
    overwrite them."""
    found, unreadable = [], []
    for name in rundir.RESTARTS + (rundir.SETTLED,):
        if (run_dir / name).exists():
            try:
                found.append((launch.restart_step(run_dir / name), name))
            except launch.UnreadableRestart as err:  # cut short by a crash: use another
                unreadable.append(f"{name}: {err}")
    if not found:
        if unreadable or (run_dir / rundir.THERMO).exists():
            raise RunFailed(f"cannot resume {run_dir}: no readable restart file ("
                            + "; ".join(unreadable or [f"none of {', '.join(rundir.RESTARTS + (rundir.SETTLED,))}"])
                            + f"), and starting again would overwrite its {rundir.THERMO}: "
                            "use --overwrite to start again")
        return None, None
    latest = max(found)
    aligned = [(step, name) for step, name in found
               if step % profile_every == 0 and latest[0] - step <= profile_every]
    step, name = max(aligned or [latest])
    return name, step


class _Series:
    """The production thermo series so far: the run's rows, then the running segment's."""

    def __init__(self, run_dir, resumed):
        names = (rundir.THERMO, rundir.THERMO_RESUMED) if resumed else (rundir.THERMO,)
        self._files = [rundir.ThermoFollower(run_dir / name) for name in names]

    def read(self):
        rows = None
        for follower in self._files:
            part = follower.read()
            if part is None:  # not created, or header not written yet
                continue
            if rows is None:
                rows = part
            else:
                new = part["step"] > rows["step"][-1] if len(rows["step"]) else slice(None)
                rows = {k: np.concatenate([rows[k], part[k][new]]) for k in rows}
        return rows


class _Progress:
    """Progress lines (step, simulated time, KE, steps/s, time left) every `every` s."""

    def __init__(self, stream, log_path, total, every):
        self.stream, self.log_path, self.total, self.every = stream, log_path, total, every
        self.last = self.shown_at = None

    def report(self, rows, force=False):
        if rows is None or not len(rows["step"]):
            return
        now, step = time.monotonic(), int(rows["step"][-1])
        if self.last is None:  # the first row: the production stage has started
            self.last = (now, step)
            self.write(f"step {step}/{self.total}  t = {rows['time'][-1]:.2f} sqrt(d/g)  "
                        f"KE = {rows['ke'][-1]:.4g} m g d/grain  (production stage started)")
            return
        if not force and now - self.last[0] < self.every:
            return
        rate = (step - self.last[1]) / max(now - self.last[0], 1e-9)
        left = (self.total - step) / rate if rate > 0 else float("inf")
        self.last = (now, step)
        self.write(f"step {step}/{self.total}  t = {rows['time'][-1]:.2f} sqrt(d/g)  "
                    f"KE = {rows['ke'][-1]:.4g} m g d/grain  {rate:.0f} steps/s  "
                    f"left ~ {left:.0f} s")

    def settling(self, lammps_log):
        """While no thermo row exists (building and settling): every `every` s, LAMMPS's
        last thermo line in its log, labelled by its header (e.g. Step 60400, Atoms 487,
        v_ke 0.000818)."""
        now = time.monotonic()
        if self.last is not None or (self.shown_at is not None and now - self.shown_at < self.every):
            return
        line = last_thermo_line(lammps_log)
        if line is not None:
            self.shown_at = now
            self.write("building and settling: " + ", ".join(f"{k} {v}" for k, v in line))

    def write(self, line):
        with open(self.log_path, "a") as f:
            f.write(line + "\n")
        if self.stream is not None:
            print(line, file=self.stream, flush=True)


def last_thermo_line(lammps_log):
    """[(column, value)] of the last thermo line in a LAMMPS log, named by the header above
    it; None if there is none yet. (Read whole: called only before the production stage,
    while the log is short.)

    Parameters
    ----------
    lammps_log : str or pathlib.Path
        A LAMMPS log (it need not exist yet).

    Returns
    -------
    list of (str, str) or None
        The last all-numeric line's values, as written, each named by the field of the
        nearest ``Step ...`` header above it with as many fields.
    """
    try:
        lines = Path(lammps_log).read_bytes().decode("utf-8", "replace").splitlines()
    except FileNotFoundError:
        return None
    values = None
    for line in reversed(lines):
        fields = line.split()
        if values is None and fields and all(_is_number(x) for x in fields):
            values = fields
        elif values is not None and fields and fields[0] == "Step" and len(fields) == len(values):
            return list(zip(fields, values))
    return None


def _is_number(text):
    try:
        float(text)
    except ValueError:
        return False
    return True


def _interrupt(signum, frame):
    raise KeyboardInterrupt(signal.Signals(signum).name)


STOPPING_SIGNALS = (signal.SIGTERM, signal.SIGUSR2)
"""Handled by the watcher as Ctrl-C is (SIGINT): a clean stop. SIGTERM: `kill`, a job
cancelled or a session ending (background jobs started from a non-interactive shell
ignore SIGINT); SIGUSR2: a SLURM job's time-limit warning."""


def _hold_stopping_signals(held):
    """In the main thread, route STOPPING_SIGNALS to `_interrupt` while LAMMPS runs (SIGINT
    raises KeyboardInterrupt already), `held` (an ExitStack) putting the caller's handlers,
    SIGINT's too, back when it closes; whether this is the main thread (elsewhere signals
    are the main thread's to handle)."""
    main = threading.current_thread() is threading.main_thread()
    if main:
        held.callback(signal.signal, signal.SIGINT, signal.getsignal(signal.SIGINT))
        for signum in STOPPING_SIGNALS:
            held.callback(signal.signal, signum, signal.signal(signum, _interrupt))
    return main


def _ignore_stopping_signals(main):
    """From the first stop on (or LAMMPS's end) until the run is recorded, SIGINT and the
    STOPPING_SIGNALS are ignored (the caller's handlers come back when the run ends)."""
    if main:
        for signum in (signal.SIGINT, *STOPPING_SIGNALS):
            signal.signal(signum, signal.SIG_IGN)


@dataclass(frozen=True)
class Watch:
    """What the watcher stops a run on, and how often it looks. until_steady: stop once the
    last `window` (sqrt(d/g)) is steady (relative drift tolerance `tol`, dem_inputs.engine.monitor);
    `arrest`: the arrest criterion (monitor.ARREST_CRITERIA).

    Attributes
    ----------
    until_steady : bool
        Stop the run once its thermo series end in a steady window (monitor.steady_state).
    window : float
        The shortest steady window, sqrt(d/g).
    tol : float
        The largest relative drift of a watched series over the window.
    arrest : str
        The arrest criterion, "ke" or "elastic" (monitor.ARREST_CRITERIA); a run of a
        geometry that can arrest stops on it.
    poll : float
        Seconds between looks at the thermo file.
    progress_every : float
        Seconds between progress lines.
    stop_since : float or None
        Epoch seconds (time.time()): a STOP file in the run directory at least this new is
        a stop asked of this run before it started (a campaign stopping a job it had just
        submitted) and stops it at once; an older one is stale and is removed. None: every
        STOP found at the start is stale (`rheo dem run`). "At least this new" allows
        STOP_CLOCK_SLACK_S: a file's time is the kernel's coarse clock, which lags
        time.time() by up to a tick, so a STOP made just after the submission can carry an
        earlier time.
    """
    until_steady: bool = False
    window: float = monitor.STEADY_WINDOW
    tol: float = monitor.STEADY_TOL
    arrest: str = "ke"
    poll: float = 0.5            # s between looks at the thermo file
    progress_every: float = 10.0  # s between progress lines
    stop_since: float | None = None


STOP_CLOCK_SLACK_S = 1.0
"""s a STOP's file time may lie before the submission it follows (Watch.stop_since): the
kernel's file times trail time.time() by a clock tick (1-10 ms), a network file system's
by its clock skew; a stale STOP is a campaign's of minutes before."""


class RunInUse(BadInput):
    """The run directory is locked by another live runner (exit status 2: pick another
    --out, or wait)."""


@contextlib.contextmanager
def exclusive(run_dir):
    """Hold the run directory's lock (a context manager): two runners (processes or
    threads) never write one run. filelock.FileLock takes flock on run.lock, the lock
    earlier runners took (a run they hold stays excluded) and one NFS clients share through
    the kernel's lock manager.
    Where the filesystem has no flock (Lustre mounted without -o flock) it is filelock's
    SoftFileLock on run.softlock: the file's existence is the lock. (filelock 4.5 and later,
    4.6.1 installed here, would otherwise fall back to a soft lock on run.lock itself, which
    any run.lock left by an earlier runner then holds for ever.)

    Parameters
    ----------
    run_dir : pathlib.Path
        The run directory (it must exist).

    Raises
    ------
    RunInUse
        Another runner holds the lock (not waited for).
    """
    if has_flock(run_dir / LOCK):
        lock, hint = filelock.FileLock(run_dir / LOCK), ""
    else:
        lock = filelock.SoftFileLock(run_dir / SOFT_LOCK)
        hint = f" (or {SOFT_LOCK} was left by a killed one: remove it if none runs)"
    try:
        lock.acquire(timeout=0)
    except filelock.Timeout:
        raise RunInUse(f"{run_dir} is being run by another process{hint}") from None
    try:
        yield
    finally:
        lock.release()


def has_flock(path):
    """Whether the filesystem of `path` (a lock file, created if missing) supports flock.

    Parameters
    ----------
    path : pathlib.Path
        The lock file.

    Returns
    -------
    bool
        False when flock fails with ENOSYS, EOPNOTSUPP or ENOLCK; True when it works, or
        the file is held by another runner.

    Raises
    ------
    OSError
        Any other failure of flock or of opening the file.
    """
    import fcntl

    with open(path, "a") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return True  # held exclusively by another runner: flock works
        except OSError as err:
            if err.errno in (errno.ENOSYS, errno.EOPNOTSUPP, errno.ENOLCK):
                return False
            raise
        fcntl.flock(f, fcntl.LOCK_UN)
    return True


def run(deck, out, overrides=None, cores=1, watch=Watch(), resume=False, overwrite=False,
        progress=sys.stderr, command_line=None, launcher=None):
    """Run `deck` (a geometry's deck name, dem_inputs.geometries) in `out`; return its provenance dict.

    Parameters
    ----------
    deck : str
    out : str or pathlib.Path
        The run directory (created if missing).
    overrides : dict, optional
        Deck variables to set (name -> value, in the deck's units; None values are left
        out), see dem_inputs/README.md; with watch.until_steady the variable `steps` is the
        maximum. A resume may change `steps` only.
    cores : int, optional
        MPI ranks.
    watch : Watch, optional
        What the run stops on, and how often it is looked at.
    resume, overwrite : bool, optional
        Continue the unfinished run in `out` (or extend a finished one to more `steps`);
        remove its outputs and start again.
    progress : file or None, optional
        Where progress lines go besides progress.log.
    command_line : str, optional
        Recorded in provenance.json (default: this process's sys.argv).
    launcher : launch.Launcher, optional
        How LAMMPS starts (default launch.launcher_for(cores)).

    Returns
    -------
    dict
        The provenance record: status "finished", "arrested", or "running" if interrupted.

    Raises
    ------
    BadInput
        An unknown arrest criterion or one the deck cannot decide (Geometry.arrest_criteria),
        or a provenance.json that cannot be read.
    ValueError
        A deck variable out of its range, or a resume that changes more than `steps`.
    FileExistsError, FileNotFoundError
        Outputs in the way of a fresh start, or nothing to resume.
    RunInUse, RunFailed, Unavailable
        The directory is in use; the run failed or cannot be resumed; srun, mpiexec or
        lammps is missing.
    """
    _check_arrest(deck, watch.arrest)
    return Run(deck, out, cores, watch, launcher, progress).execute(overrides, resume, overwrite,
                                                                    command_line)


def _check_arrest(deck, criterion):
    """BadInput for an unknown arrest criterion, or one that `deck`'s thermo output cannot
    decide (Geometry.arrest_criteria): before the launch, not at the first look."""
    if criterion not in monitor.ARREST_CRITERIA:
        raise BadInput(f"arrest = {criterion!r} is not a criterion: one of {', '.join(monitor.ARREST_CRITERIA)}")
    if criterion not in geometry_of(deck).arrest_criteria:
        raise BadInput(f"arrest = {criterion!r} needs a thermo column that the {deck} deck does not "
                       f"print: its criteria are {', '.join(geometry_of(deck).arrest_criteria)}")


class Run:
    """One launch of `deck` in `run_dir` on `cores` MPI ranks, stopped as `watch` says
    (a Watch): prepare (check the input, lock the folder, set up a fresh start or the
    resume point), launch (the launcher starts LAMMPS), watch (new thermo rows, progress,
    a stop on failure, arrest or steady state), finish (merge the outputs, judge the
    series, write provenance.json).

    Parameters
    ----------
    deck : str
        A geometry's deck name.
    run_dir : str or pathlib.Path
        The run directory (resolved).
    cores : int, optional
        MPI ranks.
    watch : Watch, optional
        Kept as `settings`.
    launcher : launch.Launcher, optional
        Default launch.launcher_for(cores) (Unavailable when its program is missing).
    progress : file or None, optional
        Where progress lines go besides progress.log.
    """

    def __init__(self, deck, run_dir, cores=1, watch=Watch(), launcher=None, progress=sys.stderr):
        self.deck, self.run_dir, self.cores, self.settings = deck, Path(run_dir).resolve(), cores, watch
        self.launcher = launcher or launch.launcher_for(cores)
        self.progress = progress

    def execute(self, overrides=None, resume=False, overwrite=False, command_line=None):
        """prepare, launch, watch, finish; returns the provenance dict.

        Parameters
        ----------
        overrides, resume, overwrite, command_line
            As for `run`.

        Returns
        -------
        dict
            The provenance record.

        Raises
        ------
        BadInput, ValueError, FileExistsError, FileNotFoundError, RunInUse, RunFailed
            As for `run`; when the launch itself fails (e.g. Unavailable), provenance.json
            is put back as it was.
        """
        with contextlib.ExitStack() as held:
            variables = self.prepare(overrides, resume, overwrite, command_line, held)
            started = time.monotonic()
            try:
                job = self.launch(variables)
            except BaseException:  # nothing ran: the provenance is put back as it was
                rundir.restore(self.run_dir / rundir.PROVENANCE, self.previous_provenance)
                raise
            error, verdict, interrupted = self.watch(job, held)
            return self.finish(error, verdict, interrupted, time.monotonic() - started)

    def prepare(self, overrides, resume, overwrite, command_line, held):
        """Check the input, lock the run directory (held until `held` closes), set up the
        outputs and provenance; returns the deck variables of the launch.

        Parameters
        ----------
        overrides, resume, overwrite, command_line
            As for `run`.
        held : contextlib.ExitStack
            Holds the run directory's lock.

        Returns
        -------
        dict
            The checked deck variables with the runner's own: ``inc`` (the decks' copy),
            ``px``, ``py``, ``restart_from``, ``append``, ``thermo_file``.
        """
        overrides = {k: v for k, v in (overrides or {}).items() if v is not None}
        old = _previous_run(self.run_dir, resume, overwrite, overrides.get("steps"))
        self.params = self._parameters(old, overrides)
        grid = (processor_grid(self.params["lx"], self.params["ly"], self.cores)
                if geometry_of(self.deck).with_base else ("*", "*"))
        self.run_dir.mkdir(parents=True, exist_ok=True)
        held.enter_context(exclusive(self.run_dir))  # before anything is written or removed
        if overwrite:  # after the lock: a live run's outputs are never deleted under it
            rundir.remove_outputs(self.run_dir)
        if self.params.get("initial", "none") != "none":  # the run reads its own copy
            self.params["initial"] = place_initial(self.params["initial"], self.run_dir)
        self.record = old or provenance.record(self.deck, self.params, self.cores, launch.lammps_version(),
                                               decks.sha256(self.deck), command_line)
        self.record.update(parameters=self.params, cores=self.cores, status="running", message="",
                           run_dir=str(self.run_dir), harness=provenance.harness_revision())
        self.restart, self.start = (_resume_point(self.run_dir, int(self.params["profile_every"]))
                                    if old else (None, None))
        self.resumed = bool(self.restart) and self.start > 0
        self._reset_outputs()
        self.log = rundir.LOG_RESUMED if old and (self.run_dir / rundir.LOG).exists() else rundir.LOG
        self.deck_file = decks.snapshot(self.deck, self.run_dir / rundir.DECKS)
        self.previous_provenance = rundir.read_bytes(self.run_dir / rundir.PROVENANCE)
        rundir.write_json(self.run_dir / rundir.PROVENANCE, self.record)
        return self._launch_variables(grid)

    def _launch_variables(self, grid):
        """The deck variables with the runner's own. lmp runs in the run directory, so its
        files go by their names there: LAMMPS's include and read_data split a path at a
        space (an --out "runs/my run" would fail inside LAMMPS)."""
        relative = {"inc": rundir.DECKS}
        if self.params.get("initial", "none") != "none":
            relative["initial"] = INITIAL_DATA  # place_initial's copy (the record keeps its path)
        return {**self.params, **relative, "px": grid[0], "py": grid[1],
                "restart_from": self.restart or "none", "append": "yes" if self.resumed else "no",
                "thermo_file": rundir.THERMO_RESUMED if self.resumed else rundir.THERMO}

    def _parameters(self, old, overrides):
        """The checked deck variables: the defaults with `overrides`, or, on a resume, the
        run's own, of which only `steps` may change."""
        deck, cores = self.deck, self.cores
        if old is None:
            params = check(deck, {**decks.defaults(deck), **overrides}, cores)
        else:
            if old["deck"] != deck:
                raise ValueError(f"{self.run_dir} holds a {old['deck']} run, not {deck}")
            # a variable added to the deck since the run started counts with its default
            before = check(deck, {**decks.defaults(deck), **old["parameters"]}, cores)
            changed = {k: v for k, v in check(deck, {**before, **overrides}, cores).items()
                       if k != "steps" and v != before[k]}
            if changed:
                raise ValueError(f"--resume continues the run as it was set up; these differ: {changed}")
            params = check(deck, {**old["parameters"], **overrides}, cores)
        return {k: v for k, v in params.items() if k not in decks.RUNNER_VARIABLES}

    def _reset_outputs(self):
        """Cut the outputs back to the resume point (or drop the production stage's when
        only the settled state is kept), and remove a stale STOP (Watch.stop_since)."""
        run_dir = self.run_dir
        if self.resumed:
            rundir.merge_thermo(run_dir)
            rundir.merge_log(run_dir)
            rundir.cut_outputs(run_dir, self.start)
        elif self.restart:  # only the settled state: the production stage starts again at step 0
            for name in (rundir.THERMO, rundir.THERMO_RESUMED, rundir.DUMP, rundir.PAIRS,
                         rundir.FORCES, rundir.PROFILE):
                (run_dir / name).unlink(missing_ok=True)
        stop, since = run_dir / rundir.STOP, self.settings.stop_since
        if stop.exists() and (since is None or stop.stat().st_mtime < since - STOP_CLOCK_SLACK_S):
            stop.unlink(missing_ok=True)

    def launch(self, variables):
        """Start LAMMPS through the launcher; returns the job (poll, wait, pid).

        Parameters
        ----------
        variables : dict
            The deck variables (prepare).

        Returns
        -------
        launch.Process
            Or what the launcher's start returns.
        """
        self.started = datetime.now(timezone.utc).isoformat(timespec="milliseconds")
        job = self.launcher.start(self.deck_file, variables, self.run_dir, self.log)
        self.shown = _Progress(self.progress, self.run_dir / rundir.PROGRESS, self.params["steps"],
                               self.settings.progress_every)
        if not self.resumed:
            self.shown.write(f"launched {self.deck} (pid {job.pid}): building and settling (LAMMPS's "
                             "own thermo lines until the production stage)")
        return job

    def watch(self, job, held):
        """Follow the job's new thermo rows until it ends, touching STOP once the series calls
        for a stop. A STOP made from outside (a campaign stopping its jobs) is an interruption too.

        Parameters
        ----------
        job : launch.Process
        held : contextlib.ExitStack
            Puts the caller's signal handlers back when it closes.

        Returns
        -------
        tuple
            (LAMMPS error or "", the verdict or None, interrupted: bool)."""
        main = _hold_stopping_signals(held)
        verdict, stop, self.stopped_by = None, self.run_dir / rundir.STOP, None
        settling = True  # no production row yet: the decks' STOP check is not active
        try:
            series = _Series(self.run_dir, self.resumed)
            while (error := job.wait(self.settings.poll)) is None:
                rows = series.read()
                settling = rows is None or not len(rows["step"])
                if settling:
                    if stop.exists():  # a stop asked while it builds and settles
                        self.stopped_by = rundir.STOP
                        self._end_settling(job, main)
                        return "", verdict, True
                    self.shown.settling(self.run_dir / self.log)
                    continue
                if verdict:
                    continue
                self.shown.report(rows)
                verdict = _verdict(self.deck, self.params, rows, self.settings)
                if verdict:
                    stop.touch()
            _ignore_stopping_signals(main)  # LAMMPS has ended: nothing may cut the record short
        except KeyboardInterrupt as signalled:
            self.stopped_by = TIME_LIMIT if str(signalled) == "SIGUSR2" else str(signalled) or "SIGINT"
            if settling:
                self._end_settling(job, main)
                return "", verdict, True
            stop.touch()
            _ignore_stopping_signals(main)  # a second one (SLURM's SIGTERM at the limit, after
            return job.wait(), verdict, True  # its warning) must not cut the record short
        except BaseException:  # the watcher failed: stop LAMMPS before unwinding, or it runs on
            stop.touch()
            job.wait()
            raise
        return self._ended(job, error, verdict, stop)

    def _ended(self, job, error, verdict, stop):
        """`watch`'s outcome once lmp has ended by itself: killed by a signal from outside
        (a job's steps signalled) or stopped by an outside STOP (a campaign stopping) is a
        pause, recorded in stopped_by."""
        killed_by = getattr(job, "killed_by", None)
        if killed_by:
            self.stopped_by = f"lmp killed by {killed_by}"
            return "", verdict, True
        if verdict is None and stop.exists():
            self.stopped_by = rundir.STOP
        return error, verdict, self.stopped_by is not None

    def _end_settling(self, job, main):
        """Stop a run that has not reached its production stage: LAMMPS is ended at once
        (its STOP check starts with production, which a settle of 1e5 steps of a deep
        layer delays by minutes), losing at most the settling, which the next start redoes;
        a restart.settled cut short by the kill is removed (else `_resume_point` would
        refuse the run)."""
        _ignore_stopping_signals(main)
        job.terminate()
        job.wait()
        settled = self.run_dir / rundir.SETTLED
        if settled.exists():
            try:
                launch.restart_step(settled)
            except launch.UnreadableRestart:
                settled.unlink()

    def finish(self, error, verdict, interrupted, wall):
        """Merge the segment's outputs, judge the whole series, write provenance.json;
        RunFailed (a RuntimeError) for a failed run. Returns the provenance dict.

        Parameters
        ----------
        error : str
            LAMMPS's error, or "" (watch).
        verdict : tuple or None
            The watcher's ('failed'|'arrested'|'steady', text), or None.
        interrupted : bool
            The run was stopped before its end.
        wall : float
            The segment's wall time, s.

        Returns
        -------
        dict
            The provenance record.

        Raises
        ------
        RunFailed
            The run failed (after provenance.json records it).
        """
        run_dir = self.run_dir
        rundir.merge_thermo(run_dir)
        rundir.merge_log(run_dir)
        rundir.cut_profile(run_dir / rundir.PROFILE, np.iinfo(np.int64).max)  # repeated headers
        (run_dir / rundir.STOP).unlink(missing_ok=True)
        rows = rundir.read_thermo(run_dir / rundir.THERMO) if (run_dir / rundir.THERMO).exists() else None
        stopped_on_failure_or_arrest = verdict is not None and verdict[0] != "steady"
        if not error and rows is not None and len(rows["step"]) and not stopped_on_failure_or_arrest:
            # failure or arrest over the whole series; else the watcher's steady stop stands
            verdict = _verdict(self.deck, self.params, rows,
                               replace(self.settings, until_steady=False)) or verdict
        if interrupted and not error and rows is not None and len(rows["step"]) and \
                rows["step"][-1] >= self.params["steps"]:
            interrupted = False  # stopped as it ended: it ran all its steps
        status, message = _status(error, verdict, interrupted, self.stopped_by)
        self._record_segment(rows, status, message, wall)
        rundir.write_json(run_dir / rundir.PROVENANCE, self.record)
        if status == "failed":
            raise RunFailed(f"DEM run failed: {message} (see {run_dir / rundir.LOG})")
        if interrupted:
            where = (f"at step {self.record['last_step']}" if self.record["last_step"] is not None
                     else "before its production stage (its settling is redone)")
            print(f"interrupted {where}: continue with --resume", file=sys.stderr)
        return self.record

    def _record_segment(self, rows, status, message, wall):
        """The provenance of the segment that ended: status, wall time, steps, steady
        state, and what the final dump and series say of the geometry."""
        record, has_rows = self.record, rows is not None and len(rows["step"])
        record.update(status=status, message=message, arrest_criterion=self.settings.arrest)
        record["wall_time_s"] = record["wall_time_s"] + wall
        record["last_step"] = int(rows["step"][-1]) if has_rows else None
        segment = {"from_step": self.start or 0,  # stopped while settling: no step advanced
                   "to_step": record["last_step"] if has_rows else self.start or 0,
                   "restart": self.restart, "cores": self.cores, "wall_time_s": wall,
                   "started": self.started, "launcher": list(self.launcher.prefix),
                   "stopped_by": self.stopped_by, "harness": record["harness"]}
        every = int(self.params["profile_every"])
        if self.resumed and self.start % every:
            segment["profile_block_lost"] = (self.start // every + 1) * every
        record["segments"].append(segment)
        window = self.settings.window
        record["steady"] = steady = (monitor.steady_record(self.deck, self.params, rows, window,
                                                           self.settings.tol) if has_rows else
                                     {"reached": False, "from_step": None, "window": window,
                                      "criterion": monitor.criterion_text(window, self.settings.tol,
                                                                          geometry_of(self.deck).fluctuating)})
        self._record_census()
        geometry = geometry_of(self.deck)
        if geometry.origin_series and has_rows:  # a moving wall: its mean over the window
            first = (steady["from_step"] if steady["reached"]
                     else rows["step"][rows["time"] >= rows["time"][-1] - window][0])
            key = geometry.profile[0]
            record["geometry"][key] = float(rows[geometry.origin_series][rows["step"] >= first].mean())
            record["geometry"][f"{key}_from_step"] = int(first)

    def _record_census(self):
        """Base height, base roughness and atom counts from the dump's first frame."""
        dump = self.run_dir / rundir.DUMP
        census = provenance.dump_census(dump) if dump.exists() else None
        if census:
            self.record["geometry"]["z_base"] = census.pop("z_base")
            self.record["base"] = {"name": "initial file" if self.params.get("initial", "none") != "none"
                                   else self.params.get("base"), **census.pop("base_roughness")}
            self.record["atoms"] = census


def _verdict(deck, params, rows, watch):
    """('failed'|'arrested'|'steady', text) once the series calls for a stop, else None."""
    reason = monitor.failure(rows, params["kn"])
    if reason:
        return "failed", reason
    if geometry_of(deck).can_arrest(params) and monitor.arrested(rows, watch.arrest):
        return "arrested", monitor.arrest_text(rows, watch.arrest)
    if watch.until_steady:
        reached, _ = monitor.steady_state(rows["step"], rows["time"],
                                          monitor.watched_series(deck, params, rows),
                                          watch.window, watch.tol,
                                          accept_noisy=geometry_of(deck).fluctuating)
        if reached:
            return "steady", "steady state reached"
    return None


def _status(error, verdict, interrupted, stopped_by=None):
    if error:
        return "failed", f"LAMMPS stopped with an error: {error}"
    if verdict and verdict[0] in ("failed", "arrested"):
        return verdict
    if interrupted:
        return "running", f"interrupted ({stopped_by or 'stopped'}): resume with --resume"
    return "finished", verdict[1] if verdict else "ran all steps"
