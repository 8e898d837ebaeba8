"""Time limits that resume (issue 22, item 1), through the stub scheduler of
tests/test_cluster_stub.py: a case whose job hits its --time is warned (SIGUSR2), stops
at a restart, is submitted again and resumes, until it ends with the series of an
uninterrupted run. With the warning sent to the batch shell (B:, the campaign's), the
runner stops LAMMPS cleanly; sent to the job's steps (no B:, SLURM's default), lmp dies
of it and the case resumes from its last periodic restart."""
import json

import numpy as np
import pytest

pytest.importorskip("lammps")
pytest.importorskip("submitit")

from dem_inputs.engine import rundir, runner  # noqa: E402
from test_cluster_stub import events, install  # noqa: E402
from validation.campaigns import jobs, cases  # noqa: E402

pytestmark = pytest.mark.dem

CHUTE = dict(theta=24, h=4, lx=8, ly=8, base="sparse", poly=0, settle_steps=500, u_init=1.0,
             thermo_every=100, restart_every=500, dump_every=5000, profile_every=500,
             profile_sample=100, steps=160_000)
"""A 300-grain chute (10-25 thousand steps/s of one core here, by the other core's load)."""
TIME_MIN, SIGNAL_S, STEPS_PER_S = 1, 20, 1000
"""The stub's jobs ask --time=1 and are warned SIGNAL_S = 20 s before it, on a clock of
STEPS_PER_S steps of the case's thermo rows per s: each job is warned once it has run
40 000 steps and timed out at 60 000, whatever the load (a wall clock sized from a measured
rate let a case finish in one job when the load dropped). 160 000 steps take 4 jobs: the
warning is seen within 0.05 s and LAMMPS halts at its next thermo row (every 100 steps), so
a job's own overshoot past 40 000 is ~1 000 steps and would need to be 40 000 (2-4 s) for
the case to end in two."""


def case_file(path, chute):
    overrides = ", ".join(f"{k} = {json.dumps(v)}" for k, v in chute.items())
    path.write_text(f'[[case]]\nkind = "deck"\nname = "limited"\ndeck = "chute"\n'
                    f'purpose = "time-limit test"\noverrides = {{{overrides}}}\n')
    return path


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The thermo series of the case run uninterrupted."""
    folder = tmp_path_factory.mktemp("reference") / "run"
    runner.run("chute", folder, CHUTE, progress=None)
    return rundir.read_thermo(folder / rundir.THERMO)


@pytest.mark.parametrize("batch_only", [True, False], ids=["B:USR2", "USR2 to the steps"])
def test_a_case_stopped_by_its_time_limit_resumes_to_the_uninterrupted_series(
        tmp_path, monkeypatch, reference, batch_only):
    run = tmp_path / "runs" / "limited"
    env = install(tmp_path / "bin", tmp_path / "slurm", 0.2,  # (KillWait: 6 s)
                  clock_files=[run / rundir.THERMO, run / rundir.THERMO_RESUMED], steps_per_s=STEPS_PER_S)
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    monkeypatch.setenv("PATH", f"{tmp_path / 'bin'}:{__import__('os').environ['PATH']}")
    if not batch_only:  # SLURM's default: the warning goes to the job's steps (srun lmp)
        options = jobs.sbatch_options
        monkeypatch.setattr(jobs, "sbatch_options", lambda e: {
            **options(e), "signal": options(e)["signal"].removeprefix("B:")})
    table = cases.load(case_file(tmp_path / "cases.toml", CHUTE))
    engine = jobs.Engine(executor="slurm", cores=1, time_min=TIME_MIN, signal_s=SIGNAL_S, poll_s=0.2)
    lines = []
    outcomes = jobs.run_campaign(table, tmp_path / "runs", tmp_path / "data", engine, say=lines.append)
    assert outcomes == {"limited": "processed"}, lines

    record = json.loads((run / rundir.PROVENANCE).read_text())
    segments = record["segments"]
    stopped = [s["stopped_by"] for s in segments]
    limit = runner.TIME_LIMIT if batch_only else "lmp killed by SIGUSR2"
    # stopped by the warning in each job but the last, which ran to the end
    assert len(segments) >= 3 and set(stopped[:-1]) == {limit}, stopped
    assert sum("stopped by its time limit" in l for l in lines) >= len(segments) - 1, lines
    warned = [what for _, _, what in events(tmp_path / "slurm") if what.startswith("signal")]
    assert len(warned) >= len(segments) - 1  # the last job may end before its warning
    assert set(warned) == {f"signal SIGUSR2 {'batch' if batch_only else 'steps'}"}
    reached = [s for s in segments if s["to_step"] is not None]  # (a job warned before
    for before, after in zip(reached, reached[1:]):  # LAMMPS's first row has none)
        # each resumed where the last stopped: from a periodic restart, restart.last, or
        # the settled state when stopped before the first periodic restart
        assert after["from_step"] <= before["to_step"]
        assert after["restart"] in rundir.RESTARTS + (rundir.SETTLED,)
        assert after["from_step"] >= before["from_step"]  # (equal after a job that stalled)
    assert record["status"] == "finished" and record["last_step"] == CHUTE["steps"]

    rows = rundir.read_thermo(run / rundir.THERMO)
    assert np.array_equal(rows["step"], reference["step"])  # every row once, none missing
    # the same series: identical up to the first resume; positions and velocities restart
    # exactly, but the forces recomputed there add one increment to sliding contacts'
    # tangential history (dem_inputs/README.md), which this thin, chaotic layer amplifies:
    # KE off by <= 7e-7 100-300 steps after a resume, <= 1.1e-6 after 500, 8e-6 after 1000
    # and up to 1e-4 there (10 resume steps, 40 000-100 000, and 3 of 20 runs of this test),
    # 5e-3 after 5000 (a few % after 3e4 steps, as two seeds differ); so the rows up to
    # 300 steps after the resume are compared, to 14 times the largest seen
    first = segments[1]["from_step"]
    ke, ref, step = rows["ke"], reference["ke"], rows["step"]
    assert np.array_equal(ke[step <= first], ref[step <= first])
    near = (step > first) & (step <= first + 300)
    assert near.sum() == 3 and np.allclose(ke[near], ref[near], rtol=1e-5, atol=0), \
        np.max(abs(ke[near] / ref[near] - 1))
