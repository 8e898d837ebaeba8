"""The committed DEM reference dataset (validation/data/dem): every case's provenance,
steady window and error bars. These tests read committed files only (no LAMMPS)."""
import numpy as np
import pytest

from dem_inputs import monitor
from rheo_model.results import nan_array
from validation import campaign
from validation.chute_data import dem_shape
from validation.shear_data import shear_band

CASES = campaign.processed_cases()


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


def test_unsteady_runs_kept_flowing_and_have_no_profile(case):
    name, record, profile, thermo = case
    if record["status"] != "finished" or record["steady"]["reached"]:
        pytest.skip("steady or arrested")
    assert profile is None  # no profile may be derived from a run that is not steady
    if record["deck"] == "chute":
        # Kept only as the flowing side of an hstop bracket: it must really still flow.
        assert min(thermo["ke"][-2:]) > campaign.FLOWING_KE


def test_steady_window_is_flat(case):
    # The runner's criterion (monitor.drift) as the campaign recorded it on the full series
    # (a row every 100 steps): over the steady window, at least the case's window long, each
    # watched series changes by at most STEADY_TOL, known to within STEADY_TOL/2. The
    # committed series, thinned to every 1000 steps, must show the same drift within 2σ of
    # its own (larger: plate friction is sampled, not averaged) error.
    name, record, profile, thermo = case
    steady = record["steady"]
    if record["status"] == "arrested" or not steady["reached"]:
        pytest.skip("arrested or not steady: no steady window")
    steps = np.array(thermo["step"])
    window = steps >= steady["from_step"]
    duration = (steps[window][-1] - steps[window][0]) * record["dt"]
    assert duration >= record["campaign"]["steady_window"] * 0.95
    for change, error in zip(steady["drift"], steady["drift_err"]):
        assert abs(change) <= campaign.STEADY_TOL and error <= campaign.STEADY_TOL / 2
    rows = {k: np.array(v) for k, v in thermo.items()}
    for series, recorded in zip(monitor.watched_series(record["deck"], record["parameters"], rows),
                                steady["drift"]):
        change, error = monitor.drift(series[window])
        assert abs(change - recorded) <= 2 * error, (change, error, recorded)


def test_arrested_runs_stopped(case):
    name, record, _, thermo = case
    if record["status"] != "arrested":
        pytest.skip("flowing")
    # The runner's arrest rule: KE per grain below 1e-5 m g d after t >= 10 sqrt(d/g).
    assert thermo["ke"][-1] < 1e-5 or record["message"]
    assert thermo["time"][-1] >= 10


SHAPE_RATIO_RESOLUTION = 0.02
"""Largest acceptable 1σ error of u(h/2)/u_surface: Bagnold (0.646) and linear (0.5)
profiles differ by 0.146, so 0.02 resolves the fig. 7 trend in about seven steps."""
BAND_WIDTH_RESOLUTION = 0.5
"""Largest acceptable 1σ error of the band width δ (d): one profile bin."""


def test_profile_error_bars(case):
    name, record, profile, thermo = case
    if profile is None:
        pytest.skip("arrested or not steady: no profile")
    assert profile["n_frames"] >= 5 and not profile["flags"]
    err = nan_array(profile["u_err"])
    dense = np.array(profile["phi"]) > 0.3
    assert np.all(np.isfinite(err[dense])) and np.all(err[dense] > 0)
    # The error bars must be small enough for the comparison's metrics to discriminate.
    if record["deck"] == "chute":
        assert dem_shape(profile).shape_ratio_err < SHAPE_RATIO_RESOLUTION
    else:
        geometry = record["geometry"]
        band = shear_band(profile, thermo, geometry["us"], geometry["p0"], from_step=record["steady"]["from_step"])
        assert band.band_width_err < BAND_WIDTH_RESOLUTION
