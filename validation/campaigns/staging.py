"""An output folder that is replaced whole or not at all: `rheo validate` writes its report
into a stage beside `--out` and swaps it in only when complete.

The swap moves each file the new report holds into the folder (replacing its old
version), and removes the files that the previous report wrote (listed in the folder's
MANIFEST) and the new one does not. A file the user put in the folder, even among the
figures, is never touched; an interrupted or failed report leaves the previous one whole.

    with StagedFolder("validation_output") as stage:
        (stage / "report.md").write_text(...)
"""
import contextlib
import json
import os
import shutil
import signal
import tempfile
from pathlib import Path

MANIFEST = ".rheo-manifest.json"
"""The files (paths relative to the folder) the last complete report wrote."""


@contextlib.contextmanager
def _signals_held():
    """Ctrl-C and SIGTERM wait until the block ends (the swap's few renames)."""
    held = {signal.SIGINT, signal.SIGTERM}
    old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _written(folder):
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
        self.stage = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.staging-", dir=parent))
        return self.stage

    def __exit__(self, kind, value, traceback):
        try:
            if kind is None:
                self._swap()
        finally:
            shutil.rmtree(self.stage, ignore_errors=True)
        return False

    def _swap(self):
        new = sorted(str(p.relative_to(self.stage)) for p in self.stage.rglob("*") if p.is_file())
        with _signals_held():
            old = _written(self.target)
            self.target.mkdir(parents=True, exist_ok=True)
            for name in new:
                (self.target / name).parent.mkdir(parents=True, exist_ok=True)
                os.replace(self.stage / name, self.target / name)
            for name in sorted(old - set(new)):
                (self.target / name).unlink(missing_ok=True)
            (self.target / MANIFEST).write_text(json.dumps(new, indent=0))
