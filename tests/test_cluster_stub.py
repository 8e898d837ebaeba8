"""A stand-in SLURM for the tests: sbatch, srun, squeue, sacct, scancel, as one script
(`python slurm_stub.py sbatch ...`), its state in the folder $STUB_DIR. Time runs
$STUB_SCALE times as fast as SLURM's (0.05: a --time=2 job gets 6 s). With
$STUB_CLOCK_FILES (paths joined by os.pathsep) a job's clock is instead the progress of
the step numbers in those files' last lines (a LAMMPS run's thermo files): $STUB_STEPS_PER_S
steps since the job started are one second, whatever the machine's load, and a job that
makes no progress for $STUB_WALL_CAP_S wall seconds (600) times out.

What it does as SLURM does (sbatch(1), srun(1), slurm.conf KillWait):
- sbatch reads the script's #SBATCH lines, answers "Submitted batch job N", and runs the
  job (each task of --array=0-K%M, at most M at once; the others PENDING) as
  `bash script` in a session of its own, with SLURM_JOB_ID (one per task),
  SLURM_ARRAY_JOB_ID, SLURM_ARRAY_TASK_ID, SLURM_NTASKS, ... set.
- --time: at the limit every process of the job (the batch shell and each step) gets
  SIGTERM, then SIGKILL after KillWait (30 s); the task ends TIMEOUT.
- --signal=[B:]SIG@T: SIG T s before the limit; with B: to the batch shell only,
  without B: to the job's steps (the processes srun started), not the batch shell.
- srun -n N CMD runs CMD as a step of the job (CMD itself for one rank, else this
  machine's $MPIEXEC -n N CMD), in a process group of its own, signalled as a step.
- sacct -o JobID,State,NodeList --parsable2 -j N: PENDING, RUNNING, COMPLETED, FAILED,
  TIMEOUT or CANCELLED per task; squeue, scancel as expected.
"""
import json
import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

STATE = Path(os.environ.get("STUB_DIR", "."))
SCALE = float(os.environ.get("STUB_SCALE", "1"))
CLOCK_FILES = [Path(p) for p in os.environ.get("STUB_CLOCK_FILES", "").split(os.pathsep) if p]
STEPS_PER_S = float(os.environ.get("STUB_STEPS_PER_S", "1"))
WALL_CAP_S = float(os.environ.get("STUB_WALL_CAP_S", "600"))
KILL_WAIT_S = 30.0


def last_step(paths):
    """The largest step among the last lines of `paths` that start with an integer (the
    first field, comma- or space-separated); None where there is none yet."""
    found = []
    for path in paths:
        try:
            with open(path, "rb") as f:
                f.seek(max(0, f.seek(0, os.SEEK_END) - 4096))
                tail = f.read()
        except OSError:
            continue
        lines = tail.decode("utf-8", "replace").splitlines()
        if not tail.endswith(b"\n"):
            lines = lines[:-1]  # being written
        for line in reversed(lines[1:] if len(lines) > 1 else lines):  # (the first may be cut)
            field = re.split(r"[,\s]+", line.strip())[0]
            if field.isdigit():
                found.append(int(field))
                break
    return max(found, default=None)


def _options(script):
    """The #SBATCH options of a batch script: {name: value or True}."""
    options = {}
    for line in Path(script).read_text().splitlines():
        if not line.startswith("#SBATCH "):
            continue
        word = shlex.split(line[len("#SBATCH "):])[0]
        name, sep, value = word.lstrip("-").partition("=")
        options[name] = value if sep else True
    return options


def sbatch(args):
    script = Path(args[-1]).resolve()
    options = _options(script)
    number_file = STATE / "next_job"
    # job ids never repeat (submitit caches the states of ended jobs by id, per process)
    number = int(number_file.read_text()) if number_file.exists() else int(time.time() * 100) % 10**9
    number_file.write_text(str(number + 1))
    tasks, parallel = [None], 1
    if "array" in options:
        first, last, parallel = map(int, re.fullmatch(r"(\d+)-(\d+)%(\d+)", options["array"]).groups())
        tasks = list(range(first, last + 1))
    job = {"id": number, "script": str(script), "options": options, "tasks": tasks,
           "parallel": parallel if "array" in options else 1}
    (STATE / f"job_{number}.json").write_text(json.dumps(job))
    for task in tasks:
        _set_state(_task_id(number, task), "PENDING")
    subprocess.Popen([sys.executable, __file__, "_schedule", str(number)], start_new_session=True,
                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    print(f"Submitted batch job {number}")


def _task_id(number, task):
    return str(number) if task is None else f"{number}_{task}"


def _set_state(task_id, state):
    path = STATE / f"state_{task_id}"
    path.with_suffix(".tmp").write_text(state)
    os.replace(path.with_suffix(".tmp"), path)
    with open(STATE / "events.log", "a") as f:
        f.write(f"{time.time():.3f} {task_id} {state}\n")


def _state(task_id):
    path = STATE / f"state_{task_id}"
    return path.read_text() if path.exists() else None


def _log_path(pattern, number, task):
    return (pattern.replace("%A", str(number)).replace("%a", str(task))
            .replace("%j", str(number if task is None else f"{number}{task:03d}")))


class Task:
    """One running task of a job: its batch shell, its time limit and warning."""

    def __init__(self, job, task):
        options, number = job["options"], job["id"]
        self.id = _task_id(number, task)
        self.slurm_job_id = str(number) if task is None else f"{number}{task:03d}"
        env = dict(os.environ, SLURM_JOB_ID=self.slurm_job_id, SLURM_NTASKS=str(options.get("ntasks", 1)),
                   SLURM_JOB_NUM_NODES="1", SLURM_NODEID="0", SLURM_PROCID="0", SLURM_LOCALID="0",
                   SLURM_JOB_NODELIST="stub", SLURM_SUBMIT_DIR=os.getcwd())
        if task is not None:
            env.update(SLURM_ARRAY_JOB_ID=str(number), SLURM_ARRAY_TASK_ID=str(task))
        out = _log_path(options.get("output", "slurm-%j.out"), number, task)
        err = _log_path(options.get("error", out), number, task)
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        self.shell = subprocess.Popen(["bash", job["script"]], env=env, start_new_session=True,
                                      stdin=subprocess.DEVNULL, stdout=open(out, "a"),
                                      stderr=open(err, "a"))
        self.started = time.monotonic()
        self.first_step = last_step(CLOCK_FILES) or 0
        self.limit_s = float(options["time"]) * 60 if "time" in options else float("inf")
        warning = re.fullmatch(r"(B:)?(\w+)@(\d+)", str(options.get("signal", "")))
        self.warning = None if warning is None else (
            bool(warning.group(1)), getattr(signal, "SIG" + warning.group(2)), float(warning.group(3)))
        self.warned = self.timed_out = self.cancelled = False
        self.kill_at = None
        _set_state(self.id, "RUNNING")

    def steps(self):
        """Process groups of the job's steps (srun registers each)."""
        path = STATE / f"steps_{self.slurm_job_id}"
        return [int(p) for p in path.read_text().split()] if path.exists() else []

    def ours(self, group):
        """Whether process group `group` is still this job's: its leader lives and has the
        job's SLURM_JOB_ID (a group that ended may have its number reused by anyone's)."""
        try:
            environ = Path(f"/proc/{group}/environ").read_bytes().split(b"\0")
        except OSError:
            return False
        return f"SLURM_JOB_ID={self.slurm_job_id}".encode() in environ

    def signal_group(self, group, signum):
        if self.ours(group):
            try:
                os.killpg(group, signum)
            except ProcessLookupError:
                pass

    def signal_steps(self, signum):
        for group in self.steps():
            self.signal_group(group, signum)

    def signal_all(self, signum):
        """Every process of the job still alive: the batch shell's session and each step."""
        if self.shell.poll() is None:
            self.signal_group(self.shell.pid, signum)
        self.signal_steps(signum)

    def elapsed_s(self):
        """The job's time so far, SLURM s: wall s / STUB_SCALE, or with STUB_CLOCK_FILES the
        steps its run advanced / STUB_STEPS_PER_S (infinite after STUB_WALL_CAP_S of wall)."""
        wall = time.monotonic() - self.started
        if not CLOCK_FILES:
            return wall / SCALE
        if wall > WALL_CAP_S:
            return float("inf")
        return max(0, (last_step(CLOCK_FILES) or 0) - self.first_step) / STEPS_PER_S

    def tick(self):
        """Advance the task's clock; True once it has ended (its state then written)."""
        elapsed = self.elapsed_s()
        if self.warning and not self.warned and elapsed >= self.limit_s - self.warning[2]:
            self.warned = True
            batch_only, signum, _ = self.warning
            if batch_only:
                if self.shell.poll() is None:
                    os.kill(self.shell.pid, signum)
            else:
                self.signal_steps(signum)
            with open(STATE / "events.log", "a") as f:
                f.write(f"{time.time():.3f} {self.id} signal {signal.Signals(signum).name} "
                        f"{'batch' if batch_only else 'steps'}\n")
        if (STATE / f"cancel_{self.id}").exists() and self.kill_at is None:
            self.cancelled, self.kill_at = True, time.monotonic() + KILL_WAIT_S * SCALE
            self.signal_all(signal.SIGTERM)
        if elapsed >= self.limit_s and self.kill_at is None:
            self.timed_out, self.kill_at = True, time.monotonic() + KILL_WAIT_S * SCALE
            self.signal_all(signal.SIGTERM)
        if self.kill_at is not None and time.monotonic() >= self.kill_at:
            self.signal_all(signal.SIGKILL)
        code = self.shell.poll()
        if code is None:
            return False
        self.signal_all(signal.SIGKILL)  # the job ends with its batch shell: nothing outlives it
        _set_state(self.id, "CANCELLED" if self.cancelled else "TIMEOUT" if self.timed_out
                   else "COMPLETED" if code == 0 else "FAILED")
        return True


def _schedule(number):
    job = json.loads((STATE / f"job_{number}.json").read_text())
    waiting, running = list(job["tasks"]), []
    while waiting or running:
        while waiting and len(running) < job["parallel"]:
            task = waiting.pop(0)
            if (STATE / f"cancel_{_task_id(number, task)}").exists():
                _set_state(_task_id(number, task), "CANCELLED")
                continue
            running.append(Task(job, task))
        running = [t for t in running if not t.tick()]
        time.sleep(0.05)


def srun(args):
    """`srun -n N CMD...` inside a job: a step, in a process group of its own."""
    job_id = os.environ.get("SLURM_JOB_ID")
    if job_id is None or args[:1] != ["-n"]:
        sys.exit("srun: error: this stub runs `srun -n N CMD` inside a job only")
    with open(STATE / "srun.log", "a") as f:
        f.write(" ".join(args) + "\n")
    for signum in (signal.SIGUSR1, signal.SIGUSR2):  # slurmstepd starts tasks with the
        signal.signal(signum, signal.SIG_DFL)        # default dispositions, not the caller's
    ranks = int(args[1])  # one rank: the command itself, as slurmstepd starts a task
    command = args[2:] if ranks == 1 else [os.environ["MPIEXEC"], "-n", str(ranks), *args[2:]]
    step = subprocess.Popen(command, start_new_session=True)
    with open(STATE / f"steps_{job_id}", "a") as f:
        f.write(f"{step.pid}\n")
    # srun forwards SIGINT/SIGTERM to its step; the warning without B: reaches the step
    # through the scheduler, not through srun
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda s, _: step.send_signal(s))
    code = step.wait()
    sys.exit(128 - code if code < 0 else code)


def sacct(args):
    ids = [args[i + 1] for i, a in enumerate(args) if a == "-j"]
    print("JobID|State|NodeList")
    for path in sorted(STATE.glob("state_*")):
        task_id = path.name[len("state_"):]
        if task_id.split("_")[0] in ids:
            print(f"{task_id}|{path.read_text()}|stub")


def squeue(args):
    print("JOBID STATE")
    for path in sorted(STATE.glob("state_*")):
        if path.read_text() in ("PENDING", "RUNNING"):
            print(f"{path.name[len('state_'):]} {path.read_text()}")


def scancel(args):
    for job in (a for a in args if not a.startswith("-")):
        for path in STATE.glob("state_*"):
            task_id = path.name[len("state_"):]
            if task_id == job or task_id.split("_")[0] == job:
                (STATE / f"cancel_{task_id}").touch()


def install(folder, state, scale, clock_files=(), steps_per_s=1.0):
    """Write the commands sbatch, srun, squeue, sacct, scancel into `folder` (to put
    first on PATH) and return the environment variables they read: the clock runs `scale`
    times as fast as SLURM's, or, given `clock_files`, at `steps_per_s` of their steps."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("sbatch", "srun", "squeue", "sacct", "scancel"):
        command = folder / name
        command.write_text(f"#!/bin/sh\nexec {shlex.quote(sys.executable)} {shlex.quote(__file__)} {name} \"$@\"\n")
        command.chmod(0o755)
    state.mkdir(parents=True, exist_ok=True)
    return {"STUB_DIR": str(state), "STUB_SCALE": str(scale),
            "STUB_CLOCK_FILES": os.pathsep.join(map(str, clock_files)), "STUB_STEPS_PER_S": str(steps_per_s),
            "MPIEXEC": str(Path(sys.prefix) / "bin" / "mpiexec")}


def events(state):
    """The scheduler's log lines: (time, task id, what)."""
    path = Path(state) / "events.log"
    lines = path.read_text().splitlines() if path.exists() else []
    return [(float(t), task, what) for t, task, what in (l.split(" ", 2) for l in lines)]


if __name__ == "__main__":
    command, args = sys.argv[1], sys.argv[2:]
    if command == "_schedule":
        _schedule(int(args[0]))
    else:
        {"sbatch": sbatch, "srun": srun, "sacct": sacct, "squeue": squeue, "scancel": scancel}[command](args)


# --- the stub's own tests: it behaves as SLURM does (no LAMMPS) ---------------------------

def _stub(tmp_path, monkeypatch, scale, **clock):
    env = install(tmp_path / "bin", tmp_path / "slurm", scale, **clock)
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    monkeypatch.setenv("PATH", f"{tmp_path / 'bin'}{os.pathsep}{os.environ['PATH']}")
    return Path(env["STUB_DIR"])


def _submit(tmp_path, body, *options):
    script = tmp_path / "job.sh"
    script.write_text("#!/bin/bash\n" + "".join(f"#SBATCH {o}\n" for o in options) +
                      f"#SBATCH --output={tmp_path}/%A_%a.out\n" + body)
    answer = subprocess.run(["sbatch", str(script)], capture_output=True, text=True, check=True).stdout
    return re.fullmatch(r"Submitted batch job (\d+)\n", answer).group(1)


def _wait_states(number, final=("COMPLETED", "FAILED", "TIMEOUT", "CANCELLED"), timeout=60):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        lines = subprocess.run(["sacct", "-o", "JobID,State,NodeList", "--parsable2", "-j", number],
                               capture_output=True, text=True).stdout.splitlines()[1:]
        states = {l.split("|")[0]: l.split("|")[1] for l in lines}
        if states and all(s in final for s in states.values()):
            return states
        time.sleep(0.1)
    raise AssertionError(f"job {number} did not end: {states}")


def test_stub_runs_an_array_at_most_n_at_once_and_reports_pending(tmp_path, monkeypatch):
    state = _stub(tmp_path, monkeypatch, scale=1.0)
    number = _submit(tmp_path, "sleep 0.5\n", "--array=0-2%1", "--time=5")
    assert _wait_states(number) == {f"{number}_{i}": "COMPLETED" for i in range(3)}
    seen = [(task, what) for _, task, what in events(state)]
    started = [task for task, what in seen if what == "RUNNING"]
    assert started == [f"{number}_{i}" for i in range(3)]
    for i in (1, 2):  # each waited, PENDING, until the one before had ended
        assert seen.index((f"{number}_{i}", "RUNNING")) > seen.index((f"{number}_{i - 1}", "COMPLETED"))


def test_stub_enforces_the_time_limit(tmp_path, monkeypatch):
    _stub(tmp_path, monkeypatch, scale=0.02)  # --time=1: 1.2 s
    number = _submit(tmp_path, f"trap 'echo TERM > {tmp_path}/term; exit 1' TERM\nsleep 60 & wait\n",
                     "--time=1")
    assert _wait_states(number) == {number: "TIMEOUT"}
    assert (tmp_path / "term").read_text() == "TERM\n"  # SIGTERM first, as SLURM does


def test_stub_warns_the_batch_shell_with_B_and_the_steps_without(tmp_path, monkeypatch):
    """--signal=B:USR2@T reaches the batch shell only; --signal=USR2@T the job's steps
    only (sbatch(1)); a step that does not handle USR2 dies of it."""
    _stub(tmp_path, monkeypatch, scale=0.02)  # --time=2: 2.4 s; warning 60 s = 1.2 s before
    body = (f"trap 'echo batch >> {tmp_path}/got; exit 0' USR2\n"
            f"srun -n 1 bash -c 'trap \"echo step >> {tmp_path}/got; exit 0\" USR2; sleep 60 & wait' &\n"
            "wait\n")
    with_b = _submit(tmp_path, body, "--time=2", "--signal=B:USR2@60")
    assert _wait_states(with_b) == {with_b: "COMPLETED"}  # the shell's trap ended the job
    assert (tmp_path / "got").read_text() == "batch\n"
    (tmp_path / "got").unlink()
    without_b = _submit(tmp_path, body.replace("exit 0' USR2\nsrun", "exit 0' USR2\nsrun"),
                        "--time=2", "--signal=USR2@60")
    _wait_states(without_b)
    assert (tmp_path / "got").read_text() == "step\n"


def test_stub_clock_runs_on_the_steps_of_the_clock_files(tmp_path, monkeypatch):
    """With clock files, a --time=1 job warned 20 s before its limit at 10 steps per s is
    warned once its run has advanced 400 steps past the step it started from, however
    long that takes in wall time; one that never advances is not warned at all."""
    progress = tmp_path / "thermo.csv"
    progress.write_text("step,ke\n1000,0.5\n")  # where the job starts: a resumed run's last row
    _stub(tmp_path, monkeypatch, 1.0, clock_files=[progress], steps_per_s=10)
    # 10 steps per row, a row every 0.02 s: 400 steps take 0.8 s of wall against 40 s of SLURM's
    body = (f"trap 'echo $step > {tmp_path}/warned; exit 0' USR2\nstep=1000\n"
            f"while [ $step -lt 3000 ]; do step=$((step + 10)); echo $step,0.5 >> {progress}; sleep 0.02; done\n")
    number = _submit(tmp_path, body, "--time=1", "--signal=B:USR2@20")
    assert _wait_states(number) == {number: "COMPLETED"}
    warned = int((tmp_path / "warned").read_text())
    # the stub looks every 0.05 s: 2-3 rows late; 20 allowed for a loaded machine, and a
    # wall clock would have warned at none of them (40 s)
    assert 1400 <= warned <= 1600, warned
    idle = _submit(tmp_path, f"sleep 2\necho done > {tmp_path}/idle\n", "--time=1", "--signal=B:USR2@59")
    assert _wait_states(idle) == {idle: "COMPLETED"}  # 2 s of wall without a step: no warning
    assert (tmp_path / "idle").read_text() == "done\n"
