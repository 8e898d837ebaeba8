"""What went wrong, as a type: the errors the project raises on purpose, one per exit
status of the `rheo` command (README.md, "Exit status"), and how any other exception
is told apart from them.

    BadInput      2  a parameter, option, case or file given is wrong (named, with its range)
    RunFailed     3  a DEM run or the processing of one failed, or cannot go on as asked
    Unavailable   4  the environment lacks something (LAMMPS, sbatch, srun, mpiexec)

BadInput and RunFailed derive from ValueError and RuntimeError so that callers which
catch those keep working. An exception of no project type is a bug (exit status 1),
except a ValueError or RuntimeError raised by a `raise` statement of the project's own
code (modules that still raise the builtin types for bad input or a failed
computation): `deliberate` tells the two apart by where the exception was raised, never
by its builtin type alone.
"""
import linecache
from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("rheo_model", "dem_inputs", "validation", "rheo_cli", "benchmarks", "tests")
"""The project's source folders (tests: their stand-ins for the project's functions raise
as these do)."""


class BadInput(ValueError):
    """Input the project refuses: the message names the parameter or file and its range."""


class RunFailed(RuntimeError):
    """A DEM run or its processing failed, or a run cannot be continued as asked."""


class Unavailable(Exception):
    """Something the command needs is not installed or not usable here."""


def _raise_site(err):
    """(file, line text) of the innermost frame of the exception's traceback, or None."""
    tb = err.__traceback__
    if tb is None:
        return None
    while tb.tb_next is not None:
        tb = tb.tb_next
    filename = tb.tb_frame.f_code.co_filename
    return filename, linecache.getline(filename, tb.tb_lineno).strip()


def _in_project(filename):
    path = Path(filename).resolve()
    return (PROJECT_ROOT in path.parents and ".venv" not in path.parts
            and path.relative_to(PROJECT_ROOT).parts[0] in PACKAGES)


def deliberate(err):
    """Whether `err` was raised on purpose: a project type, or a builtin ValueError or
    RuntimeError raised by a `raise` statement in the project's own modules. A ValueError
    from int("x"), numpy or json, or a RuntimeError from a library, is not: it is a bug
    (or an unchecked input, which is a bug too).

    Parameters
    ----------
    err : BaseException
        A caught exception, with its traceback.

    Returns
    -------
    bool
        True for BadInput, RunFailed and Unavailable, and for a ValueError or RuntimeError
        whose innermost traceback frame is a line starting with ``raise`` in a file of
        PACKAGES under PROJECT_ROOT (not in .venv); False otherwise.
    """
    if isinstance(err, (BadInput, RunFailed, Unavailable)):
        return True
    if not isinstance(err, (ValueError, RuntimeError)):
        return False
    site = _raise_site(err)
    return site is not None and _in_project(site[0]) and site[1].startswith("raise")
