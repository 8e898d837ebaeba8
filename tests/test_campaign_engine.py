"""Campaigns through the job engine (validation/campaigns/jobs.py, submitit): a user's case file
runs on the local backend two jobs at a time and is processed, a killed case resumes, a
re-submission skips finished cases; the SLURM path submits one array task per case (a
stub sbatch runs the script as SLURM would, a stub srun stands for the cluster's);
the launch command of a case; two runs in threads of one process keep to their folders."""
import json
import os
import signal
import stat
import subprocess
import sys
import threading
import time
from datetime import datetime
from pathlib import Path

import pytest

pytest.importorskip("lammps")  # needs the [dem] extra
pytest.importorskip("submitit")

from dem_inputs.engine import launch, rundir, runner  # noqa: E402
from validation.campaigns import jobs, cases  # noqa: E402

pytestmark = pytest.mark.dem

RHEO = Path(sys.executable).parent / "rheo"
TINY = dict(theta=24, h=8, lx=14, ly=14, base="sparse", poly=0, settle_steps=1000, steps=8000,
            u_init=1.0, thermo_every=100, restart_every=1000, dump_every=4000, profile_every=1000,
            profile_sample=100)
"""A 1800-grain chute, ~5 s of one core: long enough for two jobs to overlap whatever the
start-up jitter, short enough for a test. Its grains still fall (settle_steps = 1000):
KE stays above dataset.FLOWING_KE, so the processing keeps it as a flowing chute."""


def case_file(path, *groups):
    """A user's case file: one [[case]] of kind `deck` per (names, steps) in `groups`,
    chutes named `names` (a sweep) and `steps` long."""
    tables = []
    for names, steps in groups:
        overrides = ", ".join(f"{k} = {json.dumps(v)}" for k, v in dict(TINY, steps=steps).items())
        tables.append(f'[[case]]\nkind = "deck"\nname = {json.dumps(names)}\ndeck = "chute"\n'
                      f'purpose = "engine test {{name}}"\noverrides = {{{overrides}}}\n')
    path.write_text("\n".join(tables))
    return path


def campaign_cli(tmp_path, file, *options, on_start=None):
    """Run `rheo dem campaign --cases file --runs tmp_path/runs ...`; (exit status, stderr).
    `on_start(process)` is called once it has started (to kill a case)."""
    command = [str(RHEO), "dem", "campaign", "--cases", str(file), "--runs", str(tmp_path / "runs"),
               *options]
    proc = subprocess.Popen(command, cwd=tmp_path, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # its jobs in its process group
    try:
        if on_start:
            on_start(proc)
        _, err = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:  # the test failed: end the campaign and its jobs
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return proc.returncode, err


def provenance(tmp_path, name):
    return json.loads((tmp_path / "runs" / name / "provenance.json").read_text())


def interval(record):
    """(start, end) of a run's only segment, s since the epoch."""
    (segment,) = record["segments"]
    start = datetime.fromisoformat(segment["started"]).timestamp()
    return start, start + segment["wall_time_s"]


def pause_and_kill(run_dir, after_step=1500):
    """Once the run's thermo passes `after_step`, SIGSTOP its lmp and SIGKILL the job
    process running it (lmp's parent), then lmp; returns the step it was paused at."""
    thermo, deadline = run_dir / rundir.THERMO, time.monotonic() + 300
    while time.monotonic() < deadline:
        rows = rundir.read_thermo(thermo) if thermo.exists() else None
        if rows is not None and len(rows["step"]) and rows["step"][-1] >= after_step:
            break
        time.sleep(0.002)
    else:
        raise AssertionError(f"{run_dir} never reached step {after_step}")
    line = next(l for l in (run_dir / rundir.PROGRESS).read_text().splitlines() if "(pid " in l)
    lmp = int(line.split("(pid ")[1].split(")")[0])
    os.kill(lmp, signal.SIGSTOP)
    paused_at = int(rundir.read_thermo(thermo)["step"][-1])
    parent = int(Path(f"/proc/{lmp}/stat").read_text().rsplit(")", 1)[1].split()[1])
    os.kill(parent, signal.SIGKILL)
    os.kill(lmp, signal.SIGKILL)
    return paused_at


def test_local_campaign_two_slots_processes_resumes_and_skips(tmp_path):
    file = case_file(tmp_path / "my_cases.toml", (["a", "b", "c"], TINY["steps"]))
    status, err = campaign_cli(tmp_path, file, "--max-parallel", "2")
    assert status == 0, err
    data = tmp_path / "runs_data"  # the default --data beside --runs
    for name in "abc":
        record = json.loads((data / name / "provenance.json").read_text())
        assert record["status"] == "finished" and record["campaign"]["purpose"] == f"engine test {name}"
        assert f"== {name}: processed" in err
    assert "| a |" in (data / "README.md").read_text()
    (a0, a1), (b0, b1), (c0, c1) = (interval(provenance(tmp_path, n)) for n in "abc")
    # both slots used: a and b ran side by side for most of the shorter run (submitted
    # together; the jobs' start-up differs by well under a second)
    assert min(a1, b1) - max(a0, b0) > 0.5 * min(a1 - a0, b1 - b0)
    # never a third: c started after a or b had ended (0.5 s: the runner's own start-up
    # precedes its segment's clock, never follows it)
    assert c0 > min(a1, b1) - 0.5

    # a killed case resumes; the finished ones are skipped, not run again
    killed = {}
    file = case_file(tmp_path / "more.toml", (["a", "b", "c"], TINY["steps"]), (["d"], 1_000_000))
    status, err = campaign_cli(tmp_path, file, "--max-parallel", "2", on_start=lambda p: killed.update(
        step=pause_and_kill(tmp_path / "runs" / "d")))
    assert status == 3 and "== d: interrupted" in err, err
    assert provenance(tmp_path, "d")["status"] == "running"
    assert err.count("submitted as job") == 1  # d only: a, b, c are finished

    file = case_file(tmp_path / "more.toml", (["a", "b", "c"], TINY["steps"]), (["d"], 4000))
    status, err = campaign_cli(tmp_path, file, "--max-parallel", "2")
    assert status == 0 and "== d: processed" in err, err
    record = provenance(tmp_path, "d")
    assert record["status"] == "finished" and record["last_step"] == 4000
    (segment,) = record["segments"]  # the killed segment never finished, so never recorded
    assert 1000 <= segment["from_step"] <= killed["step"] and segment["restart"] in rundir.RESTARTS
    assert [len(provenance(tmp_path, n)["segments"]) for n in "abc"] == [1, 1, 1]


def test_a_failing_case_is_reported_with_its_log_and_the_others_go_on(tmp_path):
    file = case_file(tmp_path / "cases.toml", (["good"], 2000))
    missing = tmp_path / "missing.data"
    with open(file, "a") as f:  # an initial file that is not there: the job fails before LAMMPS
        f.write('\n' + file.read_text().replace('"good"', '"bad"').replace(
            "theta = 24", f"theta = 24, initial = {json.dumps(str(missing))}"))
    status, err = campaign_cli(tmp_path, file)
    assert status == 3, err
    assert "== good: processed" in err
    line = [l for l in err.splitlines() if l.startswith("== bad: failed")][-1]  # the summary's
    assert f"initial configuration {missing}: no such file" in line
    log = line.split("(see ")[1].rstrip(")")
    assert Path(log).is_file() and "no such file" in Path(log).read_text()  # the job's own log


def test_a_case_another_runner_holds_is_skipped_and_runs_next_time(tmp_path):
    file = case_file(tmp_path / "cases.toml", (["held", "free"], 2000))
    held = tmp_path / "runs" / "held"
    held.mkdir(parents=True)
    with runner.exclusive(held):  # as a runner started by hand (rheo dem run --out) holds it
        status, err = campaign_cli(tmp_path, file, "--max-parallel", "2")
    assert status == 0, err  # run elsewhere is not a failure of this campaign
    assert "== free: processed" in err
    line = [l for l in err.splitlines() if l.startswith("== held: ")][-1]  # the summary's
    assert line == f"== held: skipped: {held.resolve()} is being run by another process", err
    assert not (held / "provenance.json").exists()  # the skipped job wrote nothing
    status, err = campaign_cli(tmp_path, file)
    assert status == 0 and "== held: processed" in err and "== free: processed" not in err, err


STUBS = {
    "sbatch": """#!/bin/bash
# Records the submission, answers as sbatch does, and runs the array's tasks one after
# the other in the background with the environment SLURM gives a task.
script="${@: -1}"
cp "$script" "$CAPTURE/job.sh"
last=$(sed -n 's/^#SBATCH --array=0-\\([0-9]*\\)%.*/\\1/p' "$script")
ntasks=$(sed -n 's/^#SBATCH --ntasks=//p' "$script")
(for i in $(seq 0 "$last"); do
    if SLURM_JOB_ID=$((5000 + i)) SLURM_ARRAY_JOB_ID=4242 SLURM_ARRAY_TASK_ID=$i \\
       SLURM_NTASKS=$ntasks SLURM_JOB_NUM_NODES=1 SLURM_NODEID=0 SLURM_PROCID=0 \\
       SLURM_LOCALID=0 SLURM_JOB_NODELIST=stub bash "$script"; then state=COMPLETED; else state=FAILED; fi
    echo "4242_$i|$state|stub" >> "$CAPTURE/states"
done) > "$CAPTURE/jobs.out" 2>&1 < /dev/null &
echo "Submitted batch job 4242"
""",
    "sacct": """#!/bin/bash
echo "JobID|State|NodeList"
cat "$CAPTURE/states" 2>/dev/null || true
""",
    "squeue": "#!/bin/bash\nexit 0\n",
    "scancel": "#!/bin/bash\nexit 0\n",
    "srun": """#!/bin/bash
# The cluster's srun: record the step, run its ranks with this machine's mpiexec.
printf "%s\n" "$*" >> "$CAPTURE/srun.log"
[ "$1" = "-n" ] || exit 9
exec "$MPIEXEC" -n "$2" "${@:3}"
""",
}


def test_slurm_submission_through_a_stub_scheduler(tmp_path, monkeypatch):
    capture, stubs = tmp_path / "capture", tmp_path / "bin"
    capture.mkdir()
    stubs.mkdir()
    for name, text in STUBS.items():
        (stubs / name).write_text(text)
        (stubs / name).chmod((stubs / name).stat().st_mode | stat.S_IXUSR)
    monkeypatch.setenv("PATH", f"{stubs}{os.pathsep}{os.environ['PATH']}")
    monkeypatch.setenv("CAPTURE", str(capture))
    monkeypatch.setenv("MPIEXEC", str(Path(sys.prefix) / "bin" / "mpiexec"))
    table = cases.load(case_file(tmp_path / "cluster.toml", (["s0", "s1"], 2000)))
    runs, data = tmp_path / "runs", tmp_path / "data"
    engine = jobs.Engine(executor="slurm", max_parallel=1, cores=2, time_min=30,
                         partition="debug", account="granular", poll_s=0.5)
    lines = []
    outcomes = jobs.run_campaign(table, runs, data, engine, say=lines.append)
    assert outcomes == {"s0": "processed", "s1": "processed"}, (outcomes, (capture / "jobs.out").read_text())

    script = (capture / "job.sh").read_text().splitlines()
    sbatch = {l.split("=", 1)[0][len("#SBATCH "):]: l.split("=", 1)[1] for l in script
              if l.startswith("#SBATCH ") and "=" in l}
    assert sbatch["--ntasks"] == "2" and sbatch["--nodes"] == "1"
    assert sbatch["--cpus-per-task"] == "1"
    assert sbatch["--time"] == "30" and sbatch["--partition"] == "debug"
    assert sbatch["--account"] == "granular"
    assert sbatch["--array"] == "0-1%1"  # one task per case, at most max_parallel at once
    job_dir = runs.resolve() / jobs.JOBS
    assert sbatch["--output"] == f"{job_dir}/%A_%a/%A_%a_0_log.out"
    assert sbatch["--error"] == f"{job_dir}/%A_%a/%A_%a_0_log.err"
    command = [l for l in script if "submitit.core._submit" in l]
    assert len(command) == 1 and not command[0].startswith("srun")  # one Python per job
    # inside the job the runner started LAMMPS through srun on the job's 2 tasks
    steps = (capture / "srun.log").read_text().splitlines()
    assert len(steps) == 2
    for name, step in zip(("s0", "s1"), steps):
        deck = runs.resolve() / name / rundir.DECKS / "in.chute"
        assert step.startswith(f"-n 2 {launch.lmp_binary()} -in {deck} ")
        assert provenance(tmp_path, name)["segments"][0]["launcher"] == ["srun", "-n", "2"]
    assert any("submitted as job 4242_0" in l for l in lines)


def test_launch_command_of_a_case(tmp_path):
    deck, variables = tmp_path / "decks" / "in.chute", {"theta": 24, "h": 10}
    tail = [str(launch.lmp_binary()), "-in", str(deck), "-screen", "none", "-log", "log.lammps",
            "-nocite", "-var", "theta", "24", "-var", "h", "10"]
    (tmp_path / "srun").write_text("#!/bin/sh\n")
    (tmp_path / "srun").chmod(0o755)
    inside_job = launch.launcher_for(4, {"SLURM_JOB_ID": "77", "PATH": str(tmp_path)})
    assert inside_job.command(deck, variables, "log.lammps") == ["srun", "-n", "4", *tail]
    local = launch.launcher_for(2, {})
    assert local.command(deck, variables, "log.lammps") == [
        str(Path(sys.prefix) / "bin" / "mpiexec"), "-n", "2", *tail]
    assert launch.launcher_for(1, {}).command(deck, variables, "log.lammps") == tail
    with pytest.raises(launch.Unavailable, match="srun is not on PATH"):  # exit status 4
        launch.launcher_for(4, {"SLURM_JOB_ID": "77", "PATH": str(tmp_path / "none")})


def test_two_runs_in_threads_keep_to_their_folders(tmp_path, monkeypatch):
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    steps = {"x": 3000, "y": 5000}
    records, errors = {}, []

    def run(name, resume=False):
        try:
            records[name] = runner.run("chute", tmp_path / name, dict(TINY, steps=steps[name]),
                                       resume=resume, progress=None)
        except Exception as err:  # reported below, in the main thread
            errors.append(err)

    threads = [threading.Thread(target=run, args=(n,)) for n in steps]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    (x0, x1), (y0, y1) = interval(records["x"]), interval(records["y"])
    assert min(x1, y1) > max(x0, y0)  # they did run side by side
    for name, n in steps.items():
        assert records[name]["run_dir"] == str((tmp_path / name).resolve())
        rows = rundir.read_thermo(tmp_path / name / rundir.THERMO)
        assert rows["step"][-1] == n and len(rows["step"]) == n // 100 + 1  # its own rows only
    assert list(cwd.iterdir()) == []  # nothing written where the process stands

    # a runner in another thread is refused a folder this thread holds
    with runner.exclusive(tmp_path / "x"):
        extend = threading.Thread(target=run, args=("x", True))
        steps["x"] = 4000
        extend.start()
        extend.join()
    assert len(errors) == 1 and isinstance(errors[0], runner.RunInUse), errors
    assert rundir.read_thermo(tmp_path / "x" / rundir.THERMO)["step"][-1] == 3000  # untouched


def test_soft_lock_where_the_filesystem_has_no_flock(tmp_path, monkeypatch):
    """flock failing as on Lustre without -o flock (ENOSYS): the soft lock on run.softlock
    excludes a second runner, says how to clear it, and is released; a run.lock left by an
    earlier runner does not block (filelock's own fallback would lock on it for ever)."""
    import errno
    import fcntl

    def no_flock(*args):
        raise OSError(errno.ENOSYS, "Function not implemented")

    monkeypatch.setattr(fcntl, "flock", no_flock)
    (tmp_path / runner.LOCK).touch()
    refused = []

    def second():
        try:
            with runner.exclusive(tmp_path):
                pass
        except runner.RunInUse as err:
            refused.append(str(err))

    with runner.exclusive(tmp_path):
        assert (tmp_path / runner.SOFT_LOCK).exists()
        other = threading.Thread(target=second)
        other.start()
        other.join()
    assert len(refused) == 1 and runner.SOFT_LOCK in refused[0] and "remove it" in refused[0]
    assert not (tmp_path / runner.SOFT_LOCK).exists()  # released
    with runner.exclusive(tmp_path):  # and free again
        pass


def test_sigterm_stops_a_local_campaign_cleanly(tmp_path):
    """SIGTERM to the campaign (a session or an allocation ending): each running job gets
    STOP, LAMMPS ends at its next thermo row and the runner records the segment, so the
    case is 'interrupted' with its steps kept, not killed mid-segment; it then resumes."""
    file = case_file(tmp_path / "c.toml", (["e"], 1_000_000))

    def terminate_once_running(proc):
        thermo, deadline = tmp_path / "runs" / "e" / rundir.THERMO, time.monotonic() + 300
        # (read_thermo is None while the file exists without its header line yet)
        while not (thermo.exists() and len((rundir.read_thermo(thermo) or {"step": []})["step"]) > 10):
            assert time.monotonic() < deadline, "the case never started"
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)

    status, err = campaign_cli(tmp_path, file, on_start=terminate_once_running)
    assert status == 3 and "== e: interrupted" in err, err
    record = provenance(tmp_path, "e")
    assert record["status"] == "running" and "interrupted" in record["message"]
    (segment,) = record["segments"]  # the stopped segment is recorded
    assert 0 < segment["to_step"] == record["last_step"] < 1_000_000


class ScriptedChute:
    """A launcher that runs no LAMMPS: its job writes a chute's thermo rows (steady KE,
    1000 rows of 100 steps per look, dt 1e-4) until the watcher asks it to stop (STOP) or
    its steps run out, as the deck's fix halt would."""
    prefix = ("scripted",)

    def start(self, deck, variables, run_dir, log):
        return ScriptedJob(Path(run_dir), int(variables["steps"]), variables["thermo_file"])


class ScriptedJob:
    pid = 0

    def __init__(self, run_dir, steps, thermo_file):
        self.run_dir, self.steps, self.step = run_dir, steps, 0
        self.file = run_dir / thermo_file
        self.file.write_text("step,time,ke,base_fx,base_fy,base_fz,elastic\n")

    def wait(self, timeout=None):
        if (self.run_dir / rundir.STOP).exists() or self.step >= self.steps:
            return ""
        with open(self.file, "a") as f:
            for _ in range(1000):
                self.step += 100
                f.write(f"{self.step},{self.step * 1e-4:g},1.0,0.4,0,-1,1e-3\n")
        return None

    poll = wait


def test_a_run_folder_with_a_space_reaches_lammps_by_relative_names(tmp_path):
    """--out "runs/my run ü": LAMMPS's include and read_data split a path at a space, so the
    runner gives lmp (whose working directory is the run folder) its files by their names
    there, not by absolute paths (an `include /.../my run ü/decks/in.build` failed)."""
    from dem_inputs.engine.initial import chute_overrides

    seen = {}

    class Recording(ScriptedChute):
        def start(self, deck, variables, run_dir, log):
            seen.update(variables=dict(variables), run_dir=Path(run_dir))
            return super().start(deck, variables, run_dir, log)

    initial = chute_overrides(Path(__file__).resolve().parents[1] / "dem_inputs" / "ondem" / "H14.data.0")
    record = runner.run("chute", tmp_path / "my run ü", {"steps": 1000, "settle_steps": 0, **initial},
                        progress=None, launcher=Recording())
    variables, run_dir = seen["variables"], seen["run_dir"]
    assert record["status"] == "finished" and run_dir == tmp_path / "my run ü"
    assert variables["inc"] == rundir.DECKS and (run_dir / variables["inc"] / "in.chute").is_file()
    assert variables["initial"] == "initial.data" and (run_dir / variables["initial"]).is_file()
    assert not [name for name, value in variables.items() if " " in str(value)]


def test_the_record_names_the_contact_law_run(tmp_path):
    # --contact ondem --set kn=1000: the named set's gammat_gamman on another kn is "custom"
    from dem_inputs import decks

    for change, named in (({}, "ondem"), ({"kn": 1000}, "custom")):
        record = runner.run("chute", tmp_path / f"c{len(change)}",
                            {"steps": 1000, "settle_steps": 0, **decks.contact_set("ondem"), **change},
                            progress=None, launcher=ScriptedChute())
        assert record["contact_set"] == named


def test_injected_launcher_is_watched_and_stopped_once_steady(tmp_path):
    """The runner drives whatever job its launcher starts: with until_steady it stops the
    scripted chute (constant KE) once the last 60 sqrt(d/g) are steady, well before its
    10^6 steps, and records the launcher and the steady window. No LAMMPS runs."""
    record = runner.run("chute", tmp_path / "s", {"steps": 1_000_000, "settle_steps": 0},
                        watch=runner.Watch(until_steady=True, poll=0.01), progress=None,
                        launcher=ScriptedChute())
    assert record["status"] == "finished" and record["message"] == "steady state reached"
    assert record["steady"]["reached"] and record["segments"][0]["launcher"] == ["scripted"]
    # the first look with 60 units of rows (6e5 steps) is steady: it stops there
    assert 600_000 <= record["last_step"] < 1_000_000


class SettlingChute(ScriptedChute):
    """A launcher whose job builds and settles (no thermo row) until it is terminated, as
    LAMMPS does for minutes in a deep layer's settle, where the decks' STOP check (in.output)
    is not yet active; its kill leaves a restart.settled cut short (a few bytes). Unkilled,
    it ends by itself after SETTLE_S (a watcher that waits out the settle fails its test
    instead of hanging it)."""
    terminated = 0
    SETTLE_S = 10.0

    def start(self, deck, variables, run_dir, log):
        launcher, end = self, time.monotonic() + self.SETTLE_S

        class Job:
            pid = 0

            def wait(self, timeout=None):
                if launcher.terminated:
                    return "killed"
                time.sleep(timeout or 0)
                return "" if time.monotonic() > end else None

            poll = wait

            def terminate(self):
                (Path(run_dir) / rundir.SETTLED).write_bytes(b"cut")
                launcher.terminated += 1

        return Job()


def test_a_stop_asked_while_it_settles_ends_it_at_once_and_it_resumes(tmp_path):
    """A campaign stopping a job it has just submitted (STOP made after the job's stop_since)
    ends the run at its first look, by terminating LAMMPS: before, the watcher waited for
    production rows, so a stop in the settle stage waited out the settle (minutes) and a
    campaign's grace period ran out first. The run is resumable: its cut restart.settled is
    removed, and the resume settles again and runs to its end."""
    run_dir, since = tmp_path / "s", time.time()
    run_dir.mkdir()
    (run_dir / rundir.STOP).touch()  # asked after the submission: a stop for this run
    settling, t0 = SettlingChute(), time.monotonic()
    record = runner.run("chute", run_dir, {"steps": 100_000, "settle_steps": 0},
                        watch=runner.Watch(poll=0.01, stop_since=since), progress=None, launcher=settling)
    assert time.monotonic() - t0 < 5.0  # its first look (0.01 s) and a record; a settle is minutes
    assert settling.terminated == 1 and not (run_dir / rundir.SETTLED).exists()
    assert record["status"] == "running" and record["last_step"] is None
    (segment,) = record["segments"]
    assert segment["stopped_by"] == rundir.STOP and segment["from_step"] == segment["to_step"] == 0
    resumed = runner.run("chute", run_dir, {"steps": 100_000, "settle_steps": 0}, resume=True,
                         watch=runner.Watch(poll=0.01), progress=None, launcher=ScriptedChute())
    assert resumed["status"] == "finished" and resumed["last_step"] == 100_000


@pytest.mark.parametrize("stop_since", [None, "after the STOP"])
def test_a_stale_stop_is_removed_and_the_run_goes_on(tmp_path, stop_since):
    """A STOP older than the job's submission (a campaign stopped earlier; `rheo dem run`,
    stop_since None: any STOP found at the start) is no stop for this run: removed, and
    the run goes to its end. Before, a folder holding only a STOP was refused as one with
    DEM outputs but no provenance."""
    run_dir = tmp_path / "s"
    run_dir.mkdir()
    (run_dir / rundir.STOP).touch()
    os.utime(run_dir / rundir.STOP, (time.time() - 60, time.time() - 60))
    since = None if stop_since is None else time.time()
    record = runner.run("chute", run_dir, {"steps": 100_000, "settle_steps": 0},
                        watch=runner.Watch(poll=0.01, stop_since=since), progress=None, launcher=ScriptedChute())
    assert record["status"] == "finished" and record["last_step"] == 100_000
    assert not (run_dir / rundir.STOP).exists()
