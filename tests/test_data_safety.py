"""Nothing is lost (issue 22, item 3): a failed re-processing keeps the old data whole,
data-folder writes are atomic and flushed, a resume without a readable restart refuses
instead of starting again, restart_step does not take a bug for an unreadable file, the
index creates its folder, and a resume keeps every profile block."""
import json
import os

import numpy as np
import pytest

from dem_inputs.engine import launch, rundir, runner
from dem_inputs.engine.errors import RunFailed
from rheo_cli.main import main
from validation.campaigns import jobs, dataset
from support.synthetic import simple_cubic, write_run

CASE = {"name": "synthetic", "purpose": "test", "overrides": {}, "steady_window": 30.0}


def synthetic_chute(run_dir):
    """A processable steady chute: 10 dump frames of a sheared lattice, a flat KE series
    longer than the steady window, a LAMMPS log (as tests/test_campaign.py's)."""
    positions = simple_cubic(6, 6, 8, z0=0.5)
    velocities = np.column_stack([0.1 * positions[:, 2], np.zeros((len(positions), 2))])
    box = np.array([[0, 6], [0, 6], [0, 9]], float)
    frames = [dict(step=1000 * k, box=box, positions=positions, velocities=velocities,
                   virial=np.zeros((len(positions), 6))) for k in range(10)]
    run_dir = write_run(run_dir, frames)
    record = json.loads((run_dir / "provenance.json").read_text())
    record.update(parameters={}, seed=1, lammps_version="20250722", deck_sha256="x", cores=1,
                  wall_time_s=1.0, segments=[], last_step=400000)
    (run_dir / "provenance.json").write_text(json.dumps(record))
    (run_dir / "log.lammps").write_text("Loop time of 7.5 on 1 procs for 100 steps with 10 atoms\n")
    rows = "\n".join(f"{s},{s * 1e-4},{0.5},0,0,-1" for s in range(0, 400001, 100))
    (run_dir / "thermo.csv").write_text("step,time,ke,base_fx,base_fy,base_fz\n" + rows + "\n")
    return run_dir


def folder_bytes(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_a_failed_reprocessing_keeps_the_old_results_whole(tmp_path):
    runs, data = tmp_path / "runs", tmp_path / "data"
    run_dir = synthetic_chute(runs / CASE["name"])
    assert jobs.process(CASE, runs, data, [CASE]) == "processed"
    before = folder_bytes(data / CASE["name"])
    assert {"profile.json", "thermo.csv", "provenance.json"} <= set(before)
    # the run grows a row (the thermo to thin changes) and its dump is cut mid-frame
    with open(run_dir / "thermo.csv", "a") as f:
        f.write("400100,40.01,0.5,0,0,-1\n")
    dump = run_dir / rundir.DUMP
    dump.write_bytes(dump.read_bytes()[: int(dump.stat().st_size * 0.55)])
    outcome = jobs.process(CASE, runs, data, [CASE])
    assert outcome.startswith("processing failed"), outcome
    assert folder_bytes(data / CASE["name"]) == before  # profile, thermo, provenance as they were
    assert sorted(p.name for p in data.iterdir()) == ["README.md", CASE["name"]]  # no stage left


def test_an_interrupted_swap_is_recovered(tmp_path):
    """A crash between replace_folder's two renames leaves the old data beside the case's
    place: the next processing puts it back before anything else."""
    data = tmp_path / "data"
    jobs.replace_folder(data / "x", {"a.txt": "old"})
    os.rename(data / "x", data / ".x.old")  # as if the crash came after the first rename
    (data / ".x.new").mkdir()
    jobs.recover(data / "x")
    assert (data / "x" / "a.txt").read_text() == "old"
    assert sorted(p.name for p in data.iterdir()) == ["x"]
    assert dataset.processed_cases(data, []) == []  # (no provenance.json: not a case)


def test_data_folder_writes_are_flushed_before_they_replace(tmp_path, monkeypatch):
    runs, data = tmp_path / "runs", tmp_path / "data"
    synthetic_chute(runs / CASE["name"])
    flushed, real = [], os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (flushed.append(os.readlink(f"/proc/self/fd/{fd}")), real(fd)))
    assert jobs.process(CASE, runs, data, [CASE]) == "processed"
    names = {os.path.basename(p) for p in flushed}
    # every file of the case (through its temporary name) and the index, and the folders
    assert {"profile.json.tmp", "thermo.csv.tmp", "provenance.json.tmp", "README.md.tmp"} <= names
    assert str(data.resolve()) in flushed


def test_a_failed_atomic_write_leaves_no_tmp_and_the_old_file(tmp_path, monkeypatch):
    (tmp_path / "folder").mkdir()
    with pytest.raises(IsADirectoryError):  # the rename onto a folder fails
        rundir.write_atomic(tmp_path / "folder", "new")
    old = tmp_path / "old.txt"
    old.write_text("old")

    def full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OSError, match="No space"):
        rundir.write_atomic(old, "new")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder", "old.txt"]
    assert old.read_text() == "old" and list((tmp_path / "folder").iterdir()) == []


def test_export_checks_both_destinations_before_writing(tmp_path):
    from validation.dataset.export import export

    (tmp_path / "t.csv").write_text("old")
    (tmp_path / "t.csv.schema.json").mkdir()
    for out in (tmp_path, tmp_path / "t.csv"):
        with pytest.raises(IsADirectoryError):
            export(tmp_path / "no data", out)  # refused before the dataset is even read
    assert (tmp_path / "t.csv").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv", "t.csv.schema.json"]


def test_the_index_creates_its_folder(tmp_path):
    dataset.write_index(tmp_path / "new" / "data", [CASE])
    assert "synthetic" in (tmp_path / "new" / "data" / "README.md").read_text()


@pytest.mark.dem
def test_restart_step_reads_a_step_and_tells_a_bad_file_from_a_bug(tmp_path, monkeypatch):
    pytest.importorskip("lammps")
    bad = tmp_path / "restart.a"
    bad.write_bytes(b"LammpS RestartT" + b"\0" * 40)  # cut short by a crash
    with pytest.raises(launch.UnreadableRestart):
        launch.restart_step(bad)

    def broken():
        raise ImportError("libmpi.so.12: cannot open shared object file")

    monkeypatch.setattr(launch, "lammps_module", broken)
    with pytest.raises(ImportError):  # not taken for an unreadable restart
        launch.restart_step(bad)


TINY = dict(theta=24, h=4, lx=8, ly=8, base="sparse", poly=0, settle_steps=500, thermo_every=100,
            restart_every=500, dump_every=1000, profile_every=1000, profile_sample=100)
"""A 300-grain chute, a second of one core for 2500 steps; restarts every 500 steps,
profile blocks every 1000."""


def profile_blocks(run_dir):
    return [int(line.split()[0]) for line in (run_dir / rundir.PROFILE).read_text().splitlines()
            if line and not line.startswith(("#", " "))]


@pytest.mark.dem
def test_a_resume_keeps_every_profile_block(tmp_path):
    """A run ended at step 2500 (restarts at 2000, 2500; blocks every 1000) and extended to
    5000 resumes from the restart at 2000, not 2500: LAMMPS's fix ave/chunk restarted
    inside a block skips it, and block 3000 would be lost."""
    pytest.importorskip("lammps")
    out = tmp_path / "run"
    runner.run("chute", out, dict(TINY, steps=2500), progress=None)
    assert profile_blocks(out) == [1000, 2000]
    record = runner.run("chute", out, {"steps": 5000}, resume=True, progress=None)
    assert record["status"] == "finished" and record["segments"][-1]["from_step"] == 2000
    assert "profile_block_lost" not in record["segments"][-1]
    assert profile_blocks(out) == [1000, 2000, 3000, 4000, 5000]
    steps = rundir.read_thermo(out / rundir.THERMO)["step"]
    assert np.array_equal(steps, np.arange(0, 5001, 100))  # each row once


@pytest.mark.dem
def test_a_resume_without_a_readable_restart_refuses(tmp_path, capfd):
    pytest.importorskip("lammps")
    out = tmp_path / "run"
    runner.run("chute", out, dict(TINY, steps=1000), progress=None)
    record = json.loads((out / rundir.PROVENANCE).read_text())
    rundir.write_json(out / rundir.PROVENANCE, dict(record, status="running"))  # as if killed
    for name in rundir.RESTARTS + (rundir.SETTLED,):
        if (out / name).exists():
            (out / name).write_bytes(b"cut short")
    thermo = (out / rundir.THERMO).read_bytes()
    with pytest.raises(RunFailed, match="no readable restart"):
        runner.run("chute", out, {}, resume=True, progress=None)
    assert main(["dem", "run", "chute", "--out", str(out), "--resume"]) == 3
    err = capfd.readouterr().err
    assert "restart.a:" in err and "restart.settled:" in err and "--overwrite" in err, err
    assert (out / rundir.THERMO).read_bytes() == thermo  # nothing overwritten
    assert json.loads((out / rundir.PROVENANCE).read_text())["status"] == "running"


def test_a_resumed_segment_without_a_thermo_file_becomes_it(tmp_path):
    """merge_thermo when thermo.csv is missing (removed, or never written before the first
    resume): the segment's rows become thermo.csv with their header, not a FileNotFoundError."""
    from dem_inputs.engine import rundir

    (tmp_path / rundir.THERMO_RESUMED).write_text("step,time,ke\n100,0.01,0.5\n200,0.02,0.4\n")
    rundir.merge_thermo(tmp_path)
    assert (tmp_path / rundir.THERMO).read_text() == "step,time,ke\n100,0.01,0.5\n200,0.02,0.4\n"
    assert not (tmp_path / rundir.THERMO_RESUMED).exists()
