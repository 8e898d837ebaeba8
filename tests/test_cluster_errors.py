"""Exit statuses by error type (issue 22, item 2), case files checked before anything is
queued (item 4), and the SLURM options of a campaign (item 5)."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from dem_inputs.engine import provenance
from dem_inputs.engine.errors import BadInput, RunFailed, Unavailable, deliberate
from rheo_cli.main import classify, main
from validation.campaigns import jobs, cases

RHEO = Path(sys.executable).parent / "rheo"


def rheo(*args, env=None, cwd=None):
    """(exit status, stderr) of the rheo command in a process of its own."""
    done = subprocess.run([str(RHEO), *map(str, args)], capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, cwd=cwd, timeout=120)
    return done.returncode, done.stderr


def bug():
    return int("x")  # a ValueError no one meant


def refusal():
    raise ValueError("h = -1 is outside the allowed range")  # the project's own, on purpose


def raised(function):
    try:
        function()
    except Exception as err:
        return err


def test_exit_status_by_type_not_by_builtin_class():
    assert classify(BadInput("--x = 1 is outside"))[0] == 2
    assert classify(RunFailed("DEM run failed"))[0] == 3
    assert classify(Unavailable("no srun"))[0] == 4
    assert classify(raised(refusal))[0] == 2  # a module still raising ValueError on purpose
    assert not deliberate(raised(bug))
    code, message = classify(raised(bug))
    assert code == 1 and "a bug: please report it" in message and "RHEO_TRACEBACK=1" in message
    code, message = classify(raised(lambda: __import__("numpy").zeros(3).reshape(2)))
    assert code == 1  # numpy's ValueError: a bug, not bad input
    assert classify(raised(lambda: (_ for _ in ()).throw(RuntimeError("library"))))[0] == 1


def test_processing_does_not_hide_a_bug(tmp_path, monkeypatch):
    """jobs.process reports a deliberate failure as the case's outcome and lets a bug
    through (exit status 1 at the boundary), never 'processing failed' for it."""
    case = {"name": "x"}
    monkeypatch.setattr(jobs, "process_case", lambda *a: bug())
    with pytest.raises(ValueError, match="invalid literal"):
        jobs.process(case, tmp_path, tmp_path / "data", [case])

    def truncated(*args):
        raise ValueError("dump.lammpstrj: frame at step 4000 is cut short")

    monkeypatch.setattr(jobs, "process_case", truncated)
    assert jobs.process(case, tmp_path, tmp_path / "data", [case]).startswith("processing failed")


@pytest.mark.dem
def test_a_slurm_job_id_without_srun_is_exit_4_and_writes_nothing(tmp_path):
    pytest.importorskip("lammps")
    bin_dir = tmp_path / "bin"  # a PATH with the venv's programs but no srun
    bin_dir.mkdir()
    status, err = rheo("dem", "run", "chute", "--theta", "24", "--h", "4", "--box", "8", "8",
                       "--steps", "100", "--out", tmp_path / "run",
                       env={"SLURM_JOB_ID": "123", "PATH": f"{bin_dir}:/usr/bin:/bin"})
    assert status == 4 and "srun is not on PATH" in err, err
    assert not (tmp_path / "run").exists()  # no "running" provenance without a segment


def write_stub(folder, *names):
    folder.mkdir(exist_ok=True)
    for name in names:
        (folder / name).write_text("#!/bin/sh\nexit 0\n")
        (folder / name).chmod(0o755)
    return folder


CASE = '[[case]]\nkind = "chute"\ntheta = 24\nh = 5\nsteps = 1000\npurpose = "p"\n'


@pytest.mark.parametrize("present", [(), ("srun",), ("sbatch", "sacct")],
                         ids=["no SLURM", "srun only", "no srun"])
def test_missing_slurm_programs_are_exit_4_before_anything_is_queued(tmp_path, present):
    pytest.importorskip("submitit")
    (tmp_path / "c.toml").write_text(CASE)
    bin_dir = write_stub(tmp_path / "bin", *present)
    status, err = rheo("dem", "campaign", "--cases", tmp_path / "c.toml", "--executor", "slurm",
                       "--time", "10", "--runs", tmp_path / "runs",
                       env={"PATH": f"{bin_dir}:{Path(sys.executable).parent}:/usr/bin:/bin"})
    assert status == 4, err
    missing = [n for n in jobs.SLURM_PROGRAMS if n not in present]
    assert f"not found: {', '.join(missing)}" in err, err
    assert not (tmp_path / "runs" / jobs.JOBS).exists()


@pytest.mark.parametrize("line, fragment", [
    ('arrest = "foo"', "arrest = 'foo' is not allowed: one of 'ke', 'elastic'"),
    ("steady_window = -5", "steady_window = -5 is outside the allowed range: a finite number > 0"),
    ('steady_window = "long"', "steady_window = 'long' is outside the allowed range"),
    ('deck = "chutes"', "deck = 'chutes' is not allowed: one of 'chute'"),
    ("purpose = 3", "purpose = 3 is not allowed: a text"),
    ('overrides = "theta"', "overrides = 'theta' is not allowed: a table"),
])
def test_a_bad_case_field_is_refused_before_queueing_naming_the_file(tmp_path, capfd, line, fragment):
    fields = {"kind": '"deck"', "name": '"d"', "deck": '"chute"', "purpose": '"p"',
              "overrides": "{theta = 24, h = 5, steps = 1000}"}
    key = line.split(" = ")[0]
    fields[key] = line.split(" = ", 1)[1]
    path = tmp_path / "bad.toml"
    path.write_text("[[case]]\n" + "".join(f"{k} = {v}\n" for k, v in fields.items()))
    for extra in ([], ["--list"]):
        assert main(["dem", "campaign", "--cases", str(path), "--runs", str(tmp_path / "runs"), *extra]) == 2
        err = capfd.readouterr().err
        assert f"--cases {path}: case 1: {fragment}" in err, err
    assert not (tmp_path / "runs").exists()  # nothing run, nothing queued


@pytest.mark.parametrize("line, fragment", [
    ('u_init = "fast"', "u_init = 'fast' is outside the allowed range: a finite speed >= 0"),
    ("steps = 1e3", "steps = 1000.0 is outside the allowed range: an integer > 0"),
    ('base = "rough"', "base = 'rough' is not allowed: one of 'sparse', 'standard'"),
])
def test_a_bad_chute_field_names_the_file(tmp_path, line, fragment):
    path = tmp_path / "bad.toml"
    key = line.split(" = ")[0]
    path.write_text("\n".join(l for l in CASE.splitlines() if not l.startswith(key + " ")) + "\n" + line + "\n")
    with pytest.raises(BadInput) as refused:
        cases.load(path)
    assert f"--cases {path}: case 1: {fragment}" in str(refused.value)


def test_a_non_utf8_case_file_and_a_list_provenance_are_named(tmp_path, capfd):
    path = tmp_path / "latin1.toml"
    path.write_bytes(CASE.replace('"p"', '"déjà"').encode("latin-1"))
    assert main(["dem", "campaign", "--cases", str(path), "--list"]) == 2
    assert f"--cases {path}: not a text file" in capfd.readouterr().err
    (tmp_path / "c.toml").write_text(CASE)
    run = tmp_path / "runs" / "chute_std_t24_h5"
    run.mkdir(parents=True)
    (run / "provenance.json").write_text("[1, 2]")
    assert main(["dem", "campaign", "--cases", str(tmp_path / "c.toml"), "--runs", str(tmp_path / "runs"),
                 "--process-only"]) == 2
    assert f"{run / 'provenance.json'}: not a provenance file (a JSON list" in capfd.readouterr().err


def test_slurm_options_reach_the_batch_script(tmp_path, monkeypatch):
    """--mem, --qos, --constraint, --exclusive, --setup lines and free sbatch options are
    written into the job's script; no wckey is forced; the warning goes to the batch
    shell (B:) and the job's Python is exec'd so that it is that shell."""
    pytest.importorskip("submitit")
    write_stub(tmp_path / "bin", "srun", "sacct")
    (tmp_path / "bin" / "sbatch").write_text(f'#!/bin/sh\ncp "$1" {tmp_path}/job.sh\necho "Submitted batch job 7"\n')
    (tmp_path / "bin" / "sbatch").chmod(0o755)
    monkeypatch.setenv("PATH", f"{tmp_path / 'bin'}:{os.environ['PATH']}")
    engine = jobs.Engine(executor="slurm", cores=64, time_min=1440, partition="p", qos="long",
                         constraint="skylake", mem="64G", exclusive=True,
                         setup=("module load gcc/12", "source /opt/venv/bin/activate"),
                         sbatch_args=(("mail-type", "END"), ("requeue", None)))
    (tmp_path / "c.toml").write_text(CASE)
    table = cases.load(tmp_path / "c.toml")
    submitted = jobs.submit(engine, {}, list(table), tmp_path / "runs")
    assert [job.job_id for _, job in submitted] == ["7"]
    script = (tmp_path / "job.sh").read_text()
    for line in ("#SBATCH --mem=64G", "#SBATCH --qos=long", "#SBATCH --constraint=skylake",
                 "#SBATCH --exclusive", "#SBATCH --mail-type=END", "#SBATCH --requeue",
                 "#SBATCH --ntasks=64", "#SBATCH --time=1440", "#SBATCH --signal=B:USR2@120",
                 "module load gcc/12", "source /opt/venv/bin/activate", jobs.WARNING_IGNORED):
        assert line in script.splitlines(), (line, script)
    assert "wckey" not in script
    (command,) = [l for l in script.splitlines() if "submitit.core._submit" in l]
    assert command.startswith(f"exec {sys.executable} ")


@pytest.mark.parametrize("options, fragment", [
    (["--mem", "lots"], "--mem 'lots': a whole number of megabytes"),
    (["--sbatch-arg", "ntasks=4"], "the campaign sets --ntasks itself; use --cores"),
    (["--sbatch-arg", "Mail Type"], "expected NAME or NAME=VALUE"),
    (["--setup", " "], "one non-empty shell line"),
])
def test_bad_cluster_options_are_refused(tmp_path, capfd, options, fragment):
    (tmp_path / "c.toml").write_text(CASE)
    assert main(["dem", "campaign", "--cases", str(tmp_path / "c.toml"), "--executor", "slurm",
                 "--time", "10", "--runs", str(tmp_path / "runs"), *options]) == 2
    assert fragment in capfd.readouterr().err


def test_cluster_options_need_the_slurm_executor(tmp_path, capfd):
    (tmp_path / "c.toml").write_text(CASE)
    assert main(["dem", "campaign", "--cases", str(tmp_path / "c.toml"), "--qos", "q",
                 "--runs", str(tmp_path / "runs")]) == 2
    assert "--qos applies to --executor slurm only" in capfd.readouterr().err


def test_every_provenance_records_the_harness_revision():
    revision = provenance.harness_revision()
    head = subprocess.run(["git", "-C", str(provenance.HARNESS), "rev-parse", "HEAD"],
                          capture_output=True, text=True).stdout.strip()
    assert revision["revision"] == head and isinstance(revision["dirty"], bool)
    record = provenance.record("chute", {"seed": 1, "dt": 1e-4}, 1, 20250722, "x", "rheo")
    assert record["harness"] == revision


def test_a_case_the_cores_cannot_split_is_refused_before_queueing(tmp_path, capfd):
    """The ON-DEM boxes are 20 x 10 d: 64 ranks cannot split them into sub-domains of 2 d."""
    assert main(["dem", "campaign", "--cases", str(cases.CLUSTER_CASES), "--cores", "64",
                 "--runs", str(tmp_path / "runs")]) == 2
    err = capfd.readouterr().err
    assert f"--cases {cases.CLUSTER_CASES}: case ondem_H40_t18: cores = 64 cannot split" in err, err
    assert not (tmp_path / "runs").exists()
