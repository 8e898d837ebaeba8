"""The committed DEM reference dataset (validation/data/dem): every case's provenance,
steady window and error bars. These tests read committed files only (no LAMMPS)."""
import numpy as np
import pytest

from validation import campaign

CASES = campaign.processed_cases()
KE_BLOCK_TOL = 0.05
"""Block means of KE over the steady window within 5 % of the window mean: the runner's
own steady criterion (STEADY_TOL), re-checked here on the committed, thinned series."""


@pytest.fixture(params=CASES)
def case(request):
    return (request.param,) + campaign.load_case(request.param)


def test_dataset_lists_every_case():
    readme = (campaign.DATA_DIR / "README.md").read_text() if CASES else ""
    for name in CASES:
        assert f"| {name} |" in readme


def test_provenance_is_complete(case):
    name, record, _, _ = case
    for key in ("parameters", "seed", "lammps_version", "deck_sha256", "cores", "wall_time_s", "dt"):
        assert key in record, key
    assert record["status"] in ("finished", "arrested"), f"{name}: {record['status']}"
    assert record["campaign"]["cpu_time_s"] > 0


def test_steady_window_is_flat(case):
    name, record, profile, thermo = case
    if record["status"] == "arrested":
        pytest.skip("arrested: no steady window")
    assert record["steady"]["reached"], f"{name} never reached steady state"
    steps = np.array(thermo["step"])
    window = steps >= record["steady"]["from_step"]
    duration = (steps[window][-1] - steps[window][0]) * record["dt"]
    assert duration >= campaign.STEADY_WINDOW * 0.95
    blocks = np.array([b.mean() for b in np.array_split(np.array(thermo["ke"])[window], 4)])
    assert np.all(np.abs(blocks / blocks.mean() - 1) <= KE_BLOCK_TOL), blocks


def test_arrested_runs_stopped(case):
    name, record, _, thermo = case
    if record["status"] != "arrested":
        pytest.skip("flowing")
    # The runner's arrest rule: KE per grain below 1e-5 m g d after t >= 10 sqrt(d/g).
    assert thermo["ke"][-1] < 1e-5 or record["message"]
    assert thermo["time"][-1] >= 10


def test_profile_error_bars(case):
    name, record, profile, _ = case
    if record["status"] == "arrested":
        pytest.skip("arrested: no profile")
    assert profile["n_frames"] >= 5 and not profile["flags"]
    u, err = (np.array([np.nan if v is None else v for v in profile[k]], float) for k in ("u", "u_err"))
    phi = np.array(profile["phi"])
    dense = phi > 0.3
    assert np.all(np.isfinite(err[dense])) and np.all(err[dense] > 0)
    # The profile must resolve the flow where it matters: in the flowing part (u above a
    # tenth of its maximum) the block error is below 10 % of the local velocity.
    moving = dense & (np.abs(u) > 0.1 * np.nanmax(np.abs(u)))
    assert np.all(err[moving] < 0.1 * np.abs(u[moving])), name
