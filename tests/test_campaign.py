"""The campaign's bookkeeping: processing of a finished run into the committed form, and
the dataset index (on a synthetic run directory)."""
import json

import numpy as np
import pytest

from rheo_model.results import nan_array
from validation.campaigns import jobs, dataset
from support.synthetic import simple_cubic, write_run


def test_process_case(tmp_path):
    # A 10-frame synthetic chute: grains on a cubic lattice sheared linearly, u = 0.1 z.
    positions = simple_cubic(6, 6, 8, z0=0.5)
    velocities = np.column_stack([0.1 * positions[:, 2], np.zeros((len(positions), 2))])
    box = np.array([[0, 6], [0, 6], [0, 9]], float)
    frames = [dict(step=1000 * k, box=box, positions=positions, velocities=velocities,
                   virial=np.zeros((len(positions), 6))) for k in range(10)]
    run_dir = write_run(tmp_path / "run", frames)
    record = json.loads((run_dir / "provenance.json").read_text())
    record.update(parameters={}, seed=1, lammps_version="20250722", deck_sha256="x", cores=1,
                  wall_time_s=1.0)
    (run_dir / "provenance.json").write_text(json.dumps(record))
    (run_dir / "log.lammps").write_text("Loop time of 7.5 on 1 procs for 100 steps with 10 atoms\n"
                                        "Loop time of 2.25 on 2 procs for 100 steps with 10 atoms\n")
    # A flat KE series longer than the steady window (t = 40 > 30): steady from step 0.
    rows = "\n".join(f"{s},{s * 1e-4},{0.5},0,0,-1" for s in range(0, 400001, 100))
    (run_dir / "thermo.csv").write_text("step,time,ke,base_fx,base_fy,base_fz\n" + rows + "\n")
    case = {"name": "synthetic", "purpose": "test", "overrides": {}, "steady_window": 30.0}
    jobs.process_case(case, run_dir, tmp_path / "data")
    dataset.write_index(tmp_path / "data", [case])
    stored = dataset.load_case("synthetic", tmp_path / "data")
    profile, thermo = stored.profile, stored.thermo
    assert thermo["step"] == [float(s) for s in range(0, 400001, dataset.THERMO_STRIDE)]
    assert stored.steady_reached and stored.steady["from_step"] == 0
    assert stored.provenance["campaign"]["cpu_time_s"] == 7.5 + 2 * 2.25  # core-seconds
    assert profile["n_frames"] == 10
    inside = (np.array(profile["z"]) > 1) & (np.array(profile["z"]) < 7)
    # u is sampled at grain centres on the lattice layers; bins are 0.5 d, so u matches
    # 0.1 z to within half a bin's velocity change (0.025) wherever grains sit.
    u = nan_array(profile["u"])
    sampled = inside & np.isfinite(u)
    assert np.allclose(u[sampled], 0.1 * (np.array(profile["z"])[sampled]), atol=0.026)
    assert "| synthetic |" in (tmp_path / "data" / "README.md").read_text()


def test_thinned_thermo_keeps_the_last_two_rows(tmp_path):
    # an arrested run stops between strides: the row where the arrest test held and the next
    # (where LAMMPS read the STOP) stay; rows between strides before them do not
    source = tmp_path / "thermo.csv"
    source.write_text("step,time,ke\n" + "".join(f"{s},{s * 1e-4},1\n" for s in range(0, 2501, 100)))
    steps = [line.split(",")[0] for line in jobs._thin_thermo(source).splitlines()[1:]]
    assert steps == ["0", "1000", "2000", "2400", "2500"]


def test_a_job_error_is_a_failure_unless_the_job_was_stopped(tmp_path):
    """A job that raised (here the runner refusing changed variables) is a failure with its
    line, even though its run dir still says "running" (it resumes once fixed); only a
    stopped job (submitit's UncompletedJobError, Ctrl-C) is "interrupted"."""
    from types import SimpleNamespace
    from submitit.core.utils import FailedJobError, UncompletedJobError

    case = {"name": "x"}
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "provenance.json").write_text(json.dumps({"status": "running"}))

    def job(error):
        return SimpleNamespace(exception=lambda: error, state="FAILED",
                               paths=SimpleNamespace(stderr=tmp_path / "x.err"))

    raised = FailedJobError("Traceback (most recent call last):\n  File ...\n"
                            "ValueError: --resume: these differ from the run's: h")
    outcome = jobs.collect(case, job(raised), tmp_path, tmp_path / "data", [case])
    assert outcome.startswith("failed: ValueError: --resume: these differ"), outcome
    stopped = jobs.collect(case, job(UncompletedJobError("job 7 has not produced any output")),
                           tmp_path, tmp_path / "data", [case])
    assert stopped.startswith("interrupted"), stopped


def test_a_case_edited_since_its_run_is_not_run_or_processed_as_it():
    """Only steps may change (an extension); any other deck variable that differs from the
    run's is named, so the run is neither resumed under nor recorded with values it never
    used. Numbers compare as numbers (21 and 21.0 are the same tilt)."""
    case = {"name": "x", "overrides": {"theta": 21, "h": 12, "steps": 8_000_000}}
    run = {"parameters": {"theta": 21.0, "h": 12.0, "steps": 4_000_000}}
    assert jobs.changed_since_run(case, run) == ""
    assert jobs.changed_since_run(case, None) == ""
    case["overrides"]["h"] = 14
    assert jobs.changed_since_run(case, run) == "h = 14, the run's 12.0"


@pytest.mark.parametrize("record, runs", [
    (None, True),                                              # never run
    ({"status": "running", "last_step": 300}, True),           # interrupted: resumed
    ({"status": "finished", "last_step": 1000}, False),        # done
    ({"status": "finished", "last_step": 600}, True),          # steps raised: extended
    ({"status": "arrested", "last_step": 600}, False),         # an arrest is a result
    ({"status": "failed", "last_step": 600}, False),           # never run again
])
def test_which_runs_need_running(record, runs):
    assert jobs.needs_run({"overrides": {"steps": 1000}}, record) is runs


def test_an_undecided_chute_leaves_no_data(tmp_path):
    """A chute that neither reached steady state nor stopped and whose KE fell below
    dataset.FLOWING_KE at its end is undecided: its data folder (from an earlier, flowing
    processing) is removed rather than kept as the flowing side of an hstop bracket."""
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "provenance.json").write_text(json.dumps(
        {"deck": "chute", "status": "finished", "parameters": {}, "steady": {}}))
    # slowing to a crawl over its last 3 sqrt(d/g), shorter than the 5 of its steady window
    ke = np.r_[np.full(500, 0.5), np.full(300, 0.1 * dataset.FLOWING_KE)]
    rows = "\n".join(f"{100 * k},{100 * k * 1e-4},{e},0,0,-1" for k, e in enumerate(ke))
    (run_dir / "thermo.csv").write_text("step,time,ke,base_fx,base_fy,base_fz\n" + rows + "\n")
    stale = tmp_path / "data" / "undecided"
    stale.mkdir(parents=True)
    (stale / "provenance.json").write_text("{}")
    record = jobs.process_case({"name": "undecided", "steady_window": 5.0}, run_dir, tmp_path / "data")
    assert not record["steady"]["reached"] and not stale.exists()


def test_an_undefined_drift_is_a_word_in_the_index(tmp_path):
    """A finished chute that kept flowing (KE rising 5 % a row, never steady) whose steady window,
    0.05 sqrt(d/g), holds only 6 thermo rows, fewer than monitor.STEADY_BLOCKS: the drift
    over its last window has empty blocks, so processing records NaN (json.dumps writes
    NaN), and the index must say so in words, not print "+nan ± nan"."""
    import warnings

    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "provenance.json").write_text(json.dumps(
        {"deck": "chute", "status": "finished", "parameters": {}, "steady": {}, "dt": 1e-4}))
    (run_dir / "log.lammps").write_text("Loop time of 1.5 on 1 procs for 100 steps with 10 atoms\n")
    rows = "\n".join(f"{100 * k},{100 * k * 1e-4},{0.5 * np.exp(0.05 * k)},0,0,-1" for k in range(200))
    (run_dir / "thermo.csv").write_text("step,time,ke,base_fx,base_fy,base_fz\n" + rows + "\n")
    case = {"name": "short_window", "purpose": "test", "overrides": {}, "steady_window": 0.05}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # monitor.drift's "Mean of empty slice"
        record = jobs.process_case(case, run_dir, tmp_path / "data")
    assert not record["steady"]["reached"] and np.isnan(record["steady"]["ke_drift"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the index itself computes nothing: no numpy warning
        dataset.write_index(tmp_path / "data", [case])
    (line,) = [l for l in (tmp_path / "data" / "README.md").read_text().splitlines()
               if l.startswith("| short_window |")]
    assert "nan" not in line.lower() and line.count(dataset.UNDEFINED_DRIFT) == 2, line  # drift, KE drift
    # ...and a drift that is a number, or relative to a zero mean, is printed as such
    assert dataset.drift_text(0.0123, 0.0041) == "+0.012 ± 0.004"
    assert dataset.drift_text(float("inf"), float("inf")) == dataset.ZERO_MEAN_DRIFT
    assert dataset.drift_text(None, 0.01) == dataset.UNDEFINED_DRIFT


def test_a_running_cases_progress_is_shown_when_new_and_at_most_once_an_interval(tmp_path):
    """The campaign's live state: each running case's last progress.log line, prefixed by
    its name, once per interval and only when it changed."""
    (tmp_path / "a").mkdir()
    progress = tmp_path / "a" / "progress.log"
    progress.write_text("launched chute\nbuilding and settling: Step 60100, Atoms 487\n")
    said, shown = [], {}
    jobs.show_progress({"a": None, "b": None}, tmp_path, 0.0, shown, said.append)  # b: no folder yet
    jobs.show_progress({"a": None}, tmp_path, 0.0, shown, said.append)             # unchanged
    progress.write_text(progress.read_text() + "step 100/5000  t = 0.01 sqrt(d/g)\n")
    jobs.show_progress({"a": None}, tmp_path, 3600.0, shown, said.append)          # too soon
    jobs.show_progress({"a": None}, tmp_path, 0.0, shown, said.append)
    assert said == ["== a: building and settling: Step 60100, Atoms 487",
                    "== a: step 100/5000  t = 0.01 sqrt(d/g)"]
