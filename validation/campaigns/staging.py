"""An output folder that is replaced whole or not at all: `rheo validate` writes its report
into a stage beside `--out` and swaps it in only when complete.

The swap moves each file the new report holds into the folder (replacing its old
version), and removes the files that the previous report wrote (listed in the folder's
MANIFEST) and the new one does not. A file the user put in the folder, even among the
figures, is never touched; an interrupted or failed report leaves the previous one whole.
Every destination is checked before the first file moves (:func:`check_destinations`: a
user's file where the report needs a folder, or a folder where it writes a file, refuses
the swap whole). A stage is named after its host and process; one whose process is gone
(killed with SIGKILL, or a crash of the machine) is removed by the next stage beside it.

    with StagedFolder("validation_output") as stage:
        (stage / "report.md").write_text(...)
"""
import contextlib
import glob
import json
import os
import shutil
import signal
import socket
import sys
import tempfile
from pathlib import Path

MANIFEST = ".rheo-manifest.json"
"""The files (paths relative to the folder) the last complete report wrote."""


@contextlib.contextmanager
def _signals_held():
    """Ctrl-C, SIGTERM and SIGUSR2 wait until the block ends (a stage made or removed, the
    swap's few renames)."""
    held = {signal.SIGINT, signal.SIGTERM, signal.SIGUSR2}
    old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def check_destinations(target, names, folders=(), flag=None):
    """Refuse, before anything is written into `target`, a destination that cannot take
    its file: a file (a user's) where a folder of `names` (or one of `folders`) must be, a
    folder where a file of `names` goes, a file where a file of `names` goes that the
    folder's manifest does not list (`written_before`: a user's, which the swap would
    replace), or a file standing for `target` itself.

    Parameters
    ----------
    target : str or pathlib.Path
        The output folder (it need not exist).
    names : iterable of str
        Paths relative to `target` of the files to be written.
    folders : iterable of str, optional
        Paths relative to `target` of folders to be made.
    flag : str, optional
        The option `target` was given with, for the message (e.g. "--out").

    Raises
    ------
    NotADirectoryError, IsADirectoryError, FileExistsError
        Naming the path in the way (the CLI adds the option it comes from).
    """
    target = Path(target)
    where = f"{flag} {target}" if flag else str(target)
    if target.exists() and not target.is_dir():
        raise NotADirectoryError(f"{where}: is a file, not a folder")
    names = sorted(names)
    needed = sorted({*folders, *(str(f) for name in names for f in Path(name).parents[:-1])},
                    key=lambda f: len(Path(f).parts))  # outermost first, target itself excluded
    for folder in needed:
        if (target / folder).exists() and not (target / folder).is_dir():
            raise NotADirectoryError(f"{where}: {folder} is a file of yours where the output's folder "
                                     f"{folder}/ goes: move or rename it (nothing was written)")
    mine = written_before(target)
    for name in names:
        if (target / name).is_dir():
            raise IsADirectoryError(f"{where}: {name} is a folder where the output's file {name} "
                                    "goes: move or rename it (nothing was written)")
        if (target / name).exists() and name not in mine:  # a user's file, or an older report's
            raise FileExistsError(f"{where}: {name} is a file of yours where the output's file {name} "
                                  f"goes ({MANIFEST} does not list it as one the last report wrote): "
                                  "move or rename it (nothing was written)")


def _stage_prefix(target):
    return f".{Path(target).name}.staging-"


def _owner_gone(stage, prefix):
    """Whether the process that made `stage` (named prefix + host-pid-random) is gone: on
    this host and no such process. A stage of another host, or of an older name, is None
    (unknown)."""
    host, sep, pid = stage.name[len(prefix):].rpartition("-")[0].rpartition("-")
    if not sep or not pid.isdigit() or host != socket.gethostname():
        return None
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return True
    except PermissionError:  # alive, another user's
        return False
    return int(pid) == os.getpid()  # our own pid on a stage we did not make: a left-over


def remove_stale_stages(target, warn=None):
    """Remove the stages beside `target` that a killed run left (their process is gone);
    name in `warn` those whose owner cannot be told (another host, an older name).

    Parameters
    ----------
    target : str or pathlib.Path
    warn : callable, optional
        line -> None; default: a `rheo: warning:` line on stderr.

    Returns
    -------
    list of pathlib.Path
        The stages removed.
    """
    warn = warn or (lambda line: print(f"rheo: warning: {line}", file=sys.stderr))
    prefix, parent = _stage_prefix(target), Path(target).resolve().parent
    removed, unknown = [], []
    for stage in sorted(parent.glob(glob.escape(prefix) + "*")) if parent.is_dir() else []:
        gone = _owner_gone(stage, prefix)
        if gone:
            shutil.rmtree(stage, ignore_errors=True)
            removed.append(stage)
        elif gone is None:
            unknown.append(stage)
    if unknown:
        warn(f"{', '.join(map(str, unknown))}: a stage of an earlier report that may still be "
             "running (another machine, or an older version): remove it if no report is being written")
    return removed


def written_before(folder):
    """The files (relative paths) the last complete report wrote into `folder` (its
    MANIFEST; unreadable: none), which the next one replaces or removes.

    Parameters
    ----------
    folder : str or pathlib.Path

    Returns
    -------
    set of str
    """
    manifest = Path(folder) / MANIFEST
    if not manifest.exists():
        return set()
    try:
        names = set(json.loads(manifest.read_text()))
    except (json.JSONDecodeError, TypeError, UnicodeDecodeError):
        return set()  # unreadable: forget what it listed rather than guess
    inside = lambda name: not Path(name).is_absolute() and ".." not in Path(name).parts
    return {n for n in names if isinstance(n, str) and inside(n)}


class StagedFolder:
    """Context manager: a stage folder (Path) beside `target`, swapped into `target` when
    the block ends without an exception, removed otherwise.

    Parameters
    ----------
    target : str or pathlib.Path
        The output folder (created with its parents if missing).

    Attributes
    ----------
    target : pathlib.Path
        As given.
    stage : pathlib.Path or None
        The stage, a hidden temporary folder ``.<target name>.staging-*`` in target's parent,
        while the block runs (what ``with`` binds); None before.
    """

    def __init__(self, target):
        self.target = Path(target)
        self.stage = None

    def __enter__(self):
        parent = self.target.resolve().parent
        parent.mkdir(parents=True, exist_ok=True)
        remove_stale_stages(self.target)
        prefix = f"{_stage_prefix(self.target)}{socket.gethostname()}-{os.getpid()}-"
        try:
            with _signals_held():  # a signal now would leave a stage no `with` removes
                self.stage = Path(tempfile.mkdtemp(prefix=prefix, dir=parent))
        except BaseException:  # the held signal, raised as the block ends
            self._remove()
            raise
        return self.stage

    def __exit__(self, kind, value, traceback):
        try:
            if kind is None:
                self._swap()
        finally:
            self._remove()
        return False

    def _remove(self):
        with _signals_held():  # a second Ctrl-C or SIGTERM must not cut the removal short
            if self.stage is not None:
                shutil.rmtree(self.stage, ignore_errors=True)

    def _swap(self):
        new = sorted(str(p.relative_to(self.stage)) for p in self.stage.rglob("*") if p.is_file())
        check_destinations(self.target, new)
        with _signals_held():
            old = written_before(self.target)
            self.target.mkdir(parents=True, exist_ok=True)
            for name in new:
                (self.target / name).parent.mkdir(parents=True, exist_ok=True)
                os.replace(self.stage / name, self.target / name)
            for name in sorted(old - set(new)):
                (self.target / name).unlink(missing_ok=True)
            (self.target / MANIFEST).write_text(json.dumps(new, indent=0))
