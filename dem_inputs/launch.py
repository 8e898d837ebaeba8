"""Starting LAMMPS on a deck: in this process through the `lammps` module (one core), or
as `mpiexec -n N lmp` from this virtual environment (several cores).

The PyPI wheel's liblammps needs the MPICH wheel's libmpi, which lives in the venv's
lib/ and is not on the loader path: the module path preloads it, the mpiexec path sets
LD_LIBRARY_PATH. Both launchers run in the run directory and expose the same interface:
`poll()` (None while running, else an error message or ""), `wait(timeout)` (the same,
after waiting up to `timeout` s for the end, or for ever), `pid`.
"""
import ctypes
import importlib.util
import os
import subprocess
import sys
import threading
from pathlib import Path

VENV_LIB = Path(sys.prefix) / "lib"


def lammps_module():
    """The `lammps` Python module, with libmpi preloaded so that it imports."""
    libmpi = VENV_LIB / "libmpi.so.12"
    if libmpi.exists():
        ctypes.CDLL(str(libmpi), mode=ctypes.RTLD_GLOBAL)
    import lammps
    return lammps


def lmp_binary():
    """The lmp executable shipped inside the lammps wheel."""
    spec = importlib.util.find_spec("lammps")
    if spec is None:
        raise RuntimeError("the lammps package is not installed: pip install -e '.[dem]'")
    return Path(spec.submodule_search_locations[0]) / "lmp"


def lammps_version():
    lmp = lammps_module().lammps(cmdargs=["-screen", "none", "-log", "none", "-nocite"])
    try:
        return lmp.version()
    finally:
        lmp.close()


def restart_step(path):
    """Time step stored in a LAMMPS restart file (RuntimeError if it cannot be read)."""
    lmp = lammps_module().lammps(cmdargs=["-screen", "none", "-log", "none", "-nocite"])
    try:
        lmp.command(f"read_restart {path}")
        return int(lmp.extract_global("ntimestep"))
    except Exception as err:
        raise RuntimeError(f"unreadable restart file {path}: {err}") from None
    finally:
        lmp.close()


def _var_args(variables):
    args = []
    for name, value in variables.items():
        args += ["-var", name, str(value)]
    return args


class InProcess:
    """LAMMPS through the Python module in a worker thread (the main thread stays free
    to watch the outputs and to catch Ctrl-C)."""

    def __init__(self, deck, variables, run_dir, log):
        self.pid = os.getpid()
        self._error = None
        cmdargs = ["-screen", "none", "-log", str(Path(run_dir) / log), "-nocite"]
        self._lmp = lammps_module().lammps(cmdargs=cmdargs + _var_args(variables))
        self._thread = threading.Thread(target=self._run, args=(str(deck), run_dir), daemon=True)
        self._thread.start()

    def _run(self, deck, run_dir):
        cwd = os.getcwd()
        try:
            os.chdir(run_dir)          # the decks write their outputs in the working directory
            self._lmp.file(deck)
        except Exception as err:  # LAMMPS reports its errors as plain Exception
            self._error = str(err).strip()
        finally:
            self._lmp.close()
            os.chdir(cwd)

    def poll(self):
        return None if self._thread.is_alive() else (self._error or "")

    def wait(self, timeout=None):
        self._thread.join(timeout)
        return self.poll()


class Mpi:
    """LAMMPS as `mpiexec -n cores lmp -in deck ...`, with the venv's MPICH."""

    def __init__(self, deck, variables, run_dir, log, cores):
        mpiexec = Path(sys.prefix) / "bin" / "mpiexec"
        env = dict(os.environ, LD_LIBRARY_PATH=f"{VENV_LIB}:{os.environ.get('LD_LIBRARY_PATH', '')}",
                   OMP_NUM_THREADS="1")
        cmd = [str(mpiexec), "-n", str(cores), str(lmp_binary()), "-in", str(deck),
               "-screen", "none", "-log", log, "-nocite"] + _var_args(variables)
        self._stderr = open(Path(run_dir) / "mpiexec.err", "a")
        self._proc = subprocess.Popen(cmd, cwd=run_dir, env=env, stdout=subprocess.DEVNULL,
                                      stderr=self._stderr)
        self.pid = self._proc.pid
        self._log = Path(run_dir) / log

    def poll(self):
        code = self._proc.poll()
        if code is None:
            return None
        self._stderr.close()
        if code == 0:
            return ""
        errors = [l for l in self._log.read_text().splitlines() if "ERROR" in l] if self._log.exists() else []
        return errors[-1] if errors else f"mpiexec exited with status {code}"

    def wait(self, timeout=None):
        try:
            self._proc.wait(timeout)
        except subprocess.TimeoutExpired:
            pass
        return self.poll()
