"""Starting LAMMPS on a deck as a child process: `lmp` on one core, `mpiexec -n N lmp`
from this virtual environment on several, `srun -n N lmp` inside a SLURM job; and the
`lammps` module for small queries (version, the step of a restart file).

The PyPI wheel's liblammps needs the MPICH wheel's libmpi, which lives in the venv's
lib/ and is not on the loader path: the module path preloads it, the process path sets
LD_LIBRARY_PATH. A launched job exposes `poll()` (None while running, else an error
message or ""), `wait(timeout)` (the same, after waiting up to `timeout` s for the end,
or for ever), `pid`, and `killed_by`: the name of the signal from outside that ended
lmp (SIGTERM, SIGUSR2, ...: a job's steps signalled, a kill; the run can resume), or None.
"""
import ctypes
import importlib.util
import os
import shutil
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from dem_inputs.engine.errors import Unavailable

VENV_LIB = Path(sys.prefix) / "lib"


def lammps_module():
    """The `lammps` Python module, with libmpi preloaded so that it imports.

    Returns
    -------
    module
        ``lammps``; libmpi.so.12 from VENV_LIB is loaded first (RTLD_GLOBAL) if it is there.

    Raises
    ------
    ImportError
        The lammps package is not installed.
    """
    libmpi = VENV_LIB / "libmpi.so.12"
    if libmpi.exists():
        ctypes.CDLL(str(libmpi), mode=ctypes.RTLD_GLOBAL)
    import lammps
    return lammps


def lmp_binary():
    """The lmp executable shipped inside the lammps wheel.

    Returns
    -------
    pathlib.Path
        ``lmp`` in the lammps package's folder (not checked to exist).

    Raises
    ------
    Unavailable
        The lammps package is not installed.
    """
    spec = importlib.util.find_spec("lammps")
    if spec is None:
        raise Unavailable("the lammps package is not installed: pip install -e '.[dem]'")
    return Path(spec.submodule_search_locations[0]) / "lmp"


def lammps_version():
    """The version of the installed LAMMPS library, as ``lammps.lammps().version()`` gives it.

    Returns
    -------
    int
        The version date as YYYYMMDD (e.g. 20250722).

    Raises
    ------
    ImportError
        The lammps package is not installed.
    """
    lmp = lammps_module().lammps(cmdargs=["-screen", "none", "-log", "none", "-nocite"])
    try:
        return lmp.version()
    finally:
        lmp.close()


class UnreadableRestart(Exception):
    """LAMMPS cannot read a restart file (cut short by a crash, or not one)."""


LAMMPS_ERRORS = ("Exception", "MPIAbortException")
"""The classes the lammps module raises a LAMMPS error as (lammps.core._lammps_exception):
the bare Exception, or MPIAbortException. Any other exception is not LAMMPS's verdict on
the file (a broken module, a bug) and is not taken for an unreadable restart."""


def restart_step(path):
    """Time step stored in a LAMMPS restart file (UnreadableRestart with LAMMPS's reason
    if LAMMPS cannot read it).

    Parameters
    ----------
    path : str or pathlib.Path
        The restart file.

    Returns
    -------
    int
        Its step (``ntimestep``), LAMMPS timesteps.

    Raises
    ------
    UnreadableRestart
        LAMMPS raised one of LAMMPS_ERRORS reading it; any other exception propagates.
    """
    lmp = lammps_module().lammps(cmdargs=["-screen", "none", "-log", "none", "-nocite"])
    try:
        lmp.command(f"read_restart {path}")
    except Exception as err:
        if type(err).__name__ not in LAMMPS_ERRORS:
            raise
        raise UnreadableRestart(str(err) or "LAMMPS cannot read it") from None
    else:
        return int(lmp.extract_global("ntimestep"))
    finally:
        lmp.close()


def _var_args(variables):
    args = []
    for name, value in variables.items():
        args += ["-var", name, str(value)]
    return args


_PRCTL = ctypes.CDLL(None, use_errno=True).prctl if sys.platform.startswith("linux") else None
"""libc's prctl, looked up here: a child forked from a threaded runner must not dlopen."""


def _end_with_parent():
    """In the child: receive SIGTERM when the runner dies, even by SIGKILL (Linux prctl
    PR_SET_PDEATHSIG), so that no orphaned LAMMPS goes on writing a run directory. The
    signal comes when the thread that started the child ends: a run's thread waits for its
    LAMMPS to the end, so it never ends first. Only this call runs between fork and exec."""
    if _PRCTL is not None:
        _PRCTL(1, signal.SIGTERM)


@dataclass(frozen=True)
class Launcher:
    """How lmp is started: ``prefix`` + lmp and its arguments. () runs a bare `lmp` (one
    core), ("mpiexec", "-n", "4") the venv's MPICH, ("srun", "-n", "4") the ranks of a
    SLURM job's allocation (launcher_for picks one).

    Attributes
    ----------
    prefix : tuple of str
        The words before the lmp executable.
    """
    prefix: tuple = ()

    def command(self, deck, variables, log):
        """The command line (list of str) that runs `deck` with these deck variables.

        Parameters
        ----------
        deck : str or pathlib.Path
            The deck file.
        variables : dict
            Deck variables, each passed as ``-var name value``.
        log : str or pathlib.Path
            LAMMPS's log file (``-log``); the screen output goes nowhere.

        Returns
        -------
        list of str
        """
        return [*self.prefix, str(lmp_binary()), "-in", str(deck), "-screen", "none",
                "-log", str(log), "-nocite", *_var_args(variables)]

    def start(self, deck, variables, run_dir, log):
        """Start lmp on `deck` in `run_dir`.

        Parameters
        ----------
        deck : str or pathlib.Path
            The deck file.
        variables : dict
            Deck variables.
        run_dir : str or pathlib.Path
            The run directory: lmp's working directory.
        log : str
            LAMMPS's log file, relative to `run_dir`.

        Returns
        -------
        Process
            The running job.

        Raises
        ------
        Unavailable
            The lammps package is not installed.
        """
        return Process(self.command(deck, variables, log), run_dir, log)


def launcher_for(cores, environ=None):
    """The launcher of a run on `cores` MPI ranks: `srun -n cores` inside a SLURM job
    (SLURM_JOB_ID set), else the venv's `mpiexec -n cores` for cores > 1, else bare lmp.
    Unavailable (exit status 4) when its program is not there, before anything is written.

    Parameters
    ----------
    cores : int
        MPI ranks.
    environ : mapping, optional
        The environment to read (SLURM_JOB_ID, PATH); os.environ by default.

    Returns
    -------
    Launcher

    Raises
    ------
    Unavailable
        srun is not on PATH inside a SLURM job, or the venv has no mpiexec for cores > 1.
    """
    environ = os.environ if environ is None else environ
    if "SLURM_JOB_ID" in environ:
        if shutil.which("srun", path=environ.get("PATH", os.defpath)) is None:
            raise Unavailable(f"SLURM_JOB_ID = {environ['SLURM_JOB_ID']} says this is a SLURM job, "
                              "but srun is not on PATH: run inside the job's environment, or unset "
                              "SLURM_JOB_ID to run here without srun")
        return Launcher(("srun", "-n", str(cores)))
    if cores > 1:
        mpiexec = Path(sys.prefix) / "bin" / "mpiexec"
        if not mpiexec.is_file():
            raise Unavailable(f"--cores {cores} needs the mpich wheel's {mpiexec}: pip install -e '.[dem]'")
        return Launcher((str(mpiexec), "-n", str(cores)))
    return Launcher()


OUTSIDE_SIGNALS = (signal.SIGTERM, signal.SIGKILL, signal.SIGINT, signal.SIGHUP, signal.SIGUSR1,
                   signal.SIGUSR2, signal.SIGXCPU)
"""Signals that end lmp from outside (a kill, a job's steps signalled by SLURM, a limit):
the run stopped, it did not fail. SIGSEGV, SIGABRT, SIGFPE, SIGBUS are LAMMPS failing."""


def outside_signal(code):
    """The signal from outside (OUTSIDE_SIGNALS) that an exit status says ended lmp: a
    negative status (the child itself killed), or 128 + n (reported by srun or mpiexec
    for a rank killed by signal n); else None.

    Parameters
    ----------
    code : int
        lmp's (or srun's, mpiexec's) exit status, as subprocess reports it.

    Returns
    -------
    str or None
        The signal's name, e.g. "SIGTERM".
    """
    number = -code if code < 0 else code - 128 if code > 128 else None
    return signal.Signals(number).name if number in OUTSIDE_SIGNALS else None


class Process:
    """LAMMPS as a child process running `command` (Launcher.command). Its working
    directory is the run directory (the decks write their outputs there); the caller's
    is untouched, so that runs in threads of one process never share a directory.

    One core used to run through the `lammps` module in a worker thread of this process.
    There a second thread of the process burned as much CPU as the LAMMPS thread (seen:
    198 % CPU use for one serial run; two such runs on 2 cores went at 1/4 of the speed
    of a bare `lmp`), which a LAMMPS run in the main thread or in its own process does not.

    The child runs in a new session (a Ctrl-C reaches the runner only), with
    LD_LIBRARY_PATH led by VENV_LIB and OMP_NUM_THREADS=1, its stdout discarded and its
    stderr appended to ``mpiexec.err`` in the run directory; it gets SIGTERM if the
    runner's thread that started it ends.

    Parameters
    ----------
    command : list of str
        The command line (Launcher.command).
    run_dir : str or pathlib.Path
        The run directory: the child's working directory.
    log : str
        LAMMPS's log file, relative to `run_dir` (poll reads its last ERROR line).

    Attributes
    ----------
    pid : int
        The child's process id.
    killed_by : str or None
        Once it has ended: the name of the signal from outside that ended it
        (outside_signal), else None.
    """

    def __init__(self, command, run_dir, log):
        env = dict(os.environ, LD_LIBRARY_PATH=f"{VENV_LIB}:{os.environ.get('LD_LIBRARY_PATH', '')}",
                   OMP_NUM_THREADS="1")
        self._stderr = open(Path(run_dir) / "mpiexec.err", "a")
        self._proc = subprocess.Popen(command, cwd=run_dir, env=env,
                                      stdout=subprocess.DEVNULL, stderr=self._stderr,
                                      start_new_session=True,  # Ctrl-C reaches the runner only
                                      preexec_fn=_end_with_parent)
        self.pid = self._proc.pid
        self._log = Path(run_dir) / log
        self.killed_by = None

    def poll(self):
        """Whether lmp has ended, and how.

        Returns
        -------
        str or None
            None while it runs; "" when it ended with status 0 or from a signal from
            outside (then `killed_by` names it); else the last line of the log holding
            "ERROR", or "lmp exited with status N".
        """
        code = self._proc.poll()
        if code is None:
            return None
        self._stderr.close()
        if code == 0:
            return ""
        self.killed_by = outside_signal(code)
        if self.killed_by:
            return ""
        errors = [l for l in self._log.read_text().splitlines() if "ERROR" in l] if self._log.exists() else []
        return errors[-1] if errors else f"lmp exited with status {code}"

    def terminate(self):
        """End lmp now with SIGTERM to its session (mpiexec and its ranks too): for a run
        stopped before its production stage, where the decks' STOP check (in.output) is
        not yet active and there is nothing to save; `killed_by` then says SIGTERM."""
        try:
            os.killpg(self.pid, signal.SIGTERM)
        except ProcessLookupError:  # it has ended already
            pass

    def wait(self, timeout=None):
        """Wait up to `timeout` s for lmp to end (for ever when None), then poll.

        Parameters
        ----------
        timeout : float or None, optional
            Seconds.

        Returns
        -------
        str or None
            As poll.
        """
        try:
            self._proc.wait(timeout)
        except subprocess.TimeoutExpired:
            pass
        return self.poll()
