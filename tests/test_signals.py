"""Every long command stops on SIGTERM (a `kill`, a session ending: background jobs ignore
Ctrl-C) and on SIGUSR2 (a SLURM job's time-limit warning) as it does on Ctrl-C: exit
status 3, one error line naming the signal, the previous output whole, no stage left
beside --out. The signal comes from outside, to a real `python -m rheo_cli.main` process,
at a random moment (seeded): before the work starts, in it, or while its output is swapped
in; a signal once the output is in is too late to stop anything, and the command exits 0. These are process tests: RHEO_SIGNAL_REPEAT=20 repeats each (the project's rule for
process tests is 20 passes in a row)."""
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from validation.campaigns.staging import MANIFEST, StagedFolder

ROOT = Path(__file__).resolve().parents[1]
REPEAT = int(os.environ.get("RHEO_SIGNAL_REPEAT", "1"))
SIGNALS = (signal.SIGTERM, signal.SIGUSR2)


def start(argv, cwd):
    """`python -m rheo_cli.main ARGV` in `cwd`, this checkout first on the path."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    return subprocess.Popen([sys.executable, "-m", "rheo_cli.main", *argv], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # a job it starts, and its signals, in its own group


def catches(pid, signum):
    """Whether process `pid` has a handler for `signum` (/proc: its SigCgt mask). Before
    main() sets them, in the interpreter's start-up, a signal has its default action, as
    for any program."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    mask = int(next(line for line in status.splitlines() if line.startswith("SigCgt:")).split()[1], 16)
    return bool(mask >> (signum - 1) & 1)


def signalled(proc, signum, when):
    """Send `signum` to `proc` once it handles it and `when()` is true (or it has ended);
    (status, stderr, True when the signal reached it while it ran)."""
    deadline = time.monotonic() + 600
    while proc.poll() is None and not catches(proc.pid, signum):
        assert time.monotonic() < deadline, "the command never set its signal handlers"
        time.sleep(0.005)
    while proc.poll() is None and not when():
        assert time.monotonic() < deadline, "the command never reached the moment to signal"
        time.sleep(0.02)
    running = proc.poll() is None
    if running:
        proc.send_signal(signum)
    _, err = proc.communicate(timeout=600)
    return proc.returncode, err, running


def assert_stopped(status, err, signum):
    errors = [line for line in err.splitlines() if line.startswith("rheo: error:")]
    assert status == 3 and errors == [f"rheo: error: interrupted ({signal.Signals(signum).name})"], err
    assert "Traceback" not in err, err


def snapshot(folder):
    return {str(p.relative_to(folder)): p.read_bytes() for p in Path(folder).rglob("*") if p.is_file()}


def stages(parent):
    return sorted(p.name for p in Path(parent).iterdir() if ".staging-" in p.name)


def after(seconds):
    """A moment: `seconds` after the first look."""
    t0 = []
    return lambda: time.monotonic() - (t0 or t0.append(time.monotonic()) or t0)[0] > seconds


@pytest.fixture(scope="module")
def validated(tmp_path_factory, validated_report):
    """A complete `rheo validate` report on the model-made runs, and how long it took (s):
    a copy (parent/out) of the suite's one (conftest.py: validated_report, the same command
    as a `python -m rheo_cli.main` process, with --json), which this module's runs replace."""
    assert validated_report.status == 0, validated_report.stderr
    parent = tmp_path_factory.mktemp("validated")
    shutil.copytree(validated_report.out, parent / "out")
    return parent, validated_report.took


@pytest.mark.parametrize("k", range(REPEAT))
@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: signal.Signals(s).name)
def test_validate_stops_on_a_signal_and_keeps_the_previous_report(validated, model_made_runs, signum, k):
    parent, took = validated
    before = snapshot(parent / "out")
    proc = start(["validate", "--runs", str(model_made_runs), "--out", "out", "--no-model-figures"], parent)
    status, err, running = signalled(proc, signum, after(random.Random(k).uniform(0.2, min(1.1 * took, 30.0))))
    after_ = snapshot(parent / "out")
    if running and status == 3:
        assert_stopped(status, err, signum)
        assert after_ == before          # the previous report, byte for byte
    else:                                # ended (or swapped in) before the signal: a whole new report
        assert status in (0, 3) and set(after_) == set(before), err
    assert stages(parent) == []


@pytest.mark.parametrize("k", range(REPEAT))
@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: signal.Signals(s).name)
def test_figures_stop_on_a_signal_and_keep_the_previous_figures(tmp_path, signum, k):
    out = tmp_path / "figs"
    out.mkdir()
    (out / "figure4.png").write_bytes(b"the previous figure")
    (out / MANIFEST).write_text(json.dumps(["figure4.png"]))
    before = snapshot(out)
    proc = start(["figures", "--out", "figs", "--resolution", "8"], tmp_path)
    status, err, running = signalled(proc, signum, after(random.Random(k).uniform(0.2, 3.0)))
    if not running or status == 0:  # the figures were in before the signal (their work takes 2-5 s
        # after the handlers are set): too late to stop anything, a clean exit 0 and the new figures
        assert status == 0 and "Traceback" not in err and "rheo: error" not in err, err
        assert len(json.loads((out / MANIFEST).read_text())) > 1 and stages(tmp_path) == []
        return
    assert_stopped(status, err, signum)
    assert snapshot(out) == before and stages(tmp_path) == []


@pytest.mark.parametrize("k", range(REPEAT))
@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: signal.Signals(s).name)
def test_dem_run_stops_on_a_signal_resumably(tmp_path, signum, k):
    pytest.importorskip("lammps")
    run = tmp_path / "run"
    proc = start(["dem", "run", "chute", "--h", "3", "--settle-steps", "5000", "--steps", "400000",
                  "--set", "thermo_every=50", "--set", "restart_every=1000", "--out", "run"], tmp_path)
    status, err, running = signalled(proc, signum, after(random.Random(k).uniform(0.2, 10.0)))
    assert running, err
    record = run / "provenance.json"
    if record.exists() and json.loads(record.read_text()).get("segments"):  # LAMMPS had started
        assert status == 3 and "Traceback" not in err, err
        assert json.loads(record.read_text())["status"] == "running"
        assert "continue with --resume" in err
    else:  # stopped before LAMMPS ran: the error line, and nothing to resume or refuse later
        assert_stopped(status, err, signum)
        assert not run.exists() or not any(run.iterdir()) or record.exists(), sorted(p.name for p in run.iterdir())


def thermo_rows(path):
    return max(0, len(path.read_text().splitlines()) - 1) if path.exists() else 0


@pytest.mark.parametrize("k", range(REPEAT))
@pytest.mark.parametrize("moment, signum", [("before its job", signal.SIGUSR2), ("before its job", signal.SIGTERM),
                                            ("while its job runs", signal.SIGUSR2)],
                         ids=["before-SIGUSR2", "before-SIGTERM", "running-SIGUSR2"])
def test_campaign_stops_on_sigusr2_as_on_sigterm(tmp_path, moment, signum, k):
    """SIGTERM while the case runs is tests/test_campaign_engine.py::test_sigterm_stops_a_local_campaign_cleanly;
    here SIGUSR2 and SIGTERM while the campaign starts (the case table, the imports), and
    SIGUSR2 while its case runs (then the case is interrupted, resumable). A signal in the first seconds
    (before its job, or while the job has not yet made its run folder or is building and
    settling) used to leave the job running to its end, 400000 steps, before the campaign
    said "interrupted": the run must be stopped, not finished."""
    pytest.importorskip("lammps")
    file = tmp_path / "c.toml"
    file.write_text('[[case]]\nkind = "deck"\nname = "e"\ndeck = "chute"\npurpose = "signal test"\n'
                    'overrides = {h = 3, settle_steps = 5000, steps = 400000, thermo_every = 50}\n')
    proc = start(["dem", "campaign", "--cases", str(file), "--runs", "runs", "--executor", "local"], tmp_path)
    thermo = tmp_path / "runs" / "e" / "thermo.csv"
    when = after(random.Random(k).uniform(0.0, 4.0)) if moment == "before its job" else lambda: thermo_rows(thermo) > 10
    status, err, running = signalled(proc, signum, when)
    assert running and status == 3 and "Traceback" not in err, err
    if moment == "before its job":
        assert_stopped(status, err, signum)
        # a signal during an import is delivered once none is under way (rheo_cli.main
        # _interrupt): the campaign may have started its job by then, which is then stopped
        assert not (tmp_path / "runs" / "e").exists() or "== e: interrupted" in err, err
        record = tmp_path / "runs" / "e" / "provenance.json"
        assert not record.exists() or json.loads(record.read_text())["status"] == "running", err
    else:
        assert "== e: interrupted" in err
        record = json.loads((tmp_path / "runs" / "e" / "provenance.json").read_text())
        assert record["status"] == "running"


def test_a_stage_left_by_a_killed_run_is_removed_by_the_next(tmp_path):
    """SIGKILL cannot be caught: its stage stays until the next report beside it, which
    removes it (its process is gone) and keeps another live process's stage."""
    out = tmp_path / "out"
    killed = start(["figures", "--out", "out", "--resolution", "4"], tmp_path)
    while not stages(tmp_path):
        assert killed.poll() is None, killed.communicate()
        time.sleep(0.02)
    killed.kill()
    killed.communicate()
    (left,) = stages(tmp_path)
    with StagedFolder(out) as stage:
        assert stages(tmp_path) == [stage.name]  # the killed run's stage is gone
        (stage / "report.md").write_text("new")
    assert stages(tmp_path) == [] and (out / "report.md").read_text() == "new"


def test_a_stage_of_unknown_owner_is_named_not_removed(tmp_path, capsys):
    old = tmp_path / ".out.staging-abc123"  # an older version's name: no host, no pid
    old.mkdir()
    with StagedFolder(tmp_path / "out") as stage:
        (stage / "a").write_text("a")
    assert old.exists() and str(old) in capsys.readouterr().err
