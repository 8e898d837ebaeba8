"""Fixtures shared by the test files (pytest finds this file; tests/support holds the
code that builds their inputs)."""
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

# One BLAS thread per process, set before numpy is first imported (here, and inherited by
# every `rheo` child and notebook kernel): the suite runs two pytest-xdist workers on CI's
# two cores, and OpenBLAS's own threads on top of them (dense LU in the non-local solver)
# only contend and spin: a `rheo validate` on the model-made runs took 13.6 CPU s with two
# threads, 6.6 with one, for the same results to round-off (1e-15 relative). Set
# OPENBLAS_NUM_THREADS to override.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

pytest_plugins = ("support.cpu_time",)   # opt-in: pytest --cpu-time=FILE (tests/support/cpu_time.py)


@pytest.hookimpl(tryfirst=True)   # before pytest-xdist < 3.9 reads the marks in its own
def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (--dist loadgroup, pyproject.toml), the tests that share a
    module- or class-scoped fixture of their module (a LAMMPS run, a venv) go to one worker,
    so that the fixture is built once: each such test is marked xdist_group(the fixture)."""
    if not config.pluginmanager.hasplugin("xdist"):
        return
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        for name in info.names_closure if info else ():
            definitions = info.name2fixturedefs.get(name) or ()
            if definitions and definitions[-1].scope in ("module", "class"):
                item.add_marker(pytest.mark.xdist_group(f"{definitions[-1].baseid}::{name}"))


def shared_folder(tmp_path_factory, name, build):
    """``build(folder)`` run once per pytest run, however many pytest-xdist workers ask:
    the first to take the lock builds into the run's shared base folder (the workers'
    base folders' parent), the others wait and read it. Without xdist, this session's
    base folder. Returns the folder."""
    from filelock import FileLock

    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent
    folder = base / name
    with FileLock(str(base / f"{name}.lock")):
        if not (base / f"{name}.done").exists():
            shutil.rmtree(folder, ignore_errors=True)   # a worker's build that failed: again
            folder.mkdir()
            build(folder)
            (base / f"{name}.done").touch()
    return folder


@pytest.fixture(scope="session")
def model_made_runs(tmp_path_factory):
    """A folder of run directories made by the paper's non-local model (support.synthetic:
    chute profiles, arrest trials about its hstop(24 deg), plate shear and simple-shear
    points), written once per pytest run (shared by the xdist workers): solving them takes
    tens of seconds. Read it; a test that changes run directories copies them first."""
    from rheo_model import SelfActivated
    from support.synthetic import write_model_made_runs

    return shared_folder(tmp_path_factory, "model_made_runs",
                         lambda folder: write_model_made_runs(folder, SelfActivated()))


class ValidatedReport:
    """What one `rheo validate` run wrote and said: ``out`` its report folder, ``status``
    its exit status, ``stdout`` and ``stderr`` its output (text), ``took`` its wall time (s)."""

    def __init__(self, folder):
        record = json.loads((folder / "run.json").read_text())
        self.out = folder / "out"
        self.status, self.stdout, self.stderr, self.took = (record[k] for k in ("status", "stdout", "stderr",
                                                                                 "took"))


@pytest.fixture(scope="session")
def validated_report(tmp_path_factory, model_made_runs):
    """One complete `python -m rheo_cli.main validate --runs MODEL_MADE_RUNS --out out
    --no-model-figures --json` (this checkout first on the path), run once per pytest run
    (shared by the xdist workers) into an out folder that already held a file of the
    user's, figures/my_plot.png (b"user"): a ValidatedReport. tests/test_validate.py reads
    the report, tests/test_staging.py that the user's file is still there, and
    tests/test_signals.py starts from a copy of it. Read it; a test that runs again into
    it copies the folder first (shutil.copytree keeps the hidden manifest)."""

    def build(folder):
        (folder / "out" / "figures").mkdir(parents=True)
        (folder / "out" / "figures" / "my_plot.png").write_bytes(b"user")
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
        t0 = time.monotonic()
        done = subprocess.run([sys.executable, "-m", "rheo_cli.main", "validate", "--runs", str(model_made_runs),
                               "--out", "out", "--no-model-figures", "--json"], cwd=folder, env=env,
                              capture_output=True, text=True, timeout=900)
        (folder / "run.json").write_text(json.dumps({"status": done.returncode, "stdout": done.stdout,
                                                     "stderr": done.stderr, "took": time.monotonic() - t0}))

    return ValidatedReport(shared_folder(tmp_path_factory, "validated_report", build))
