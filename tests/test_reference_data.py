"""The committed DEM reference dataset (validation/data/dem): every case's provenance,
steady window and error bars. These tests read committed files only (no LAMMPS)."""
import json
from dataclasses import asdict

import numpy as np
import pytest

from dem_inputs.engine import monitor
from dem_inputs.geometries import geometry_of
from rheo_model.results import nan_array
from validation.campaigns import dataset
from validation.scoring.calibration import Calibration, against_homogeneous
from validation.post.chute_data import dem_shape
from validation.scoring.law_sets import calibration_sources
from validation.post.shear_data import shear_band

CASES = dataset.processed_cases()
LOADED = {name: dataset.load_case(name) for name in CASES}


def cases_where(keep):
    """The loaded cases (DemCase) for which keep(case) holds: each test runs on the cases
    it applies to, so that a skip never hides one."""
    return [pytest.param(c, id=c.name) for c in LOADED.values() if keep(c)]


ALL = cases_where(lambda c: True)
ARRESTED = cases_where(lambda c: c.status == "arrested")
UNSTEADY = cases_where(lambda c: c.status == "finished" and not c.steady_reached and c.deck != "simple_shear")
STEADY = cases_where(lambda c: c.status == "finished" and c.steady_reached)
WITH_PROFILE = cases_where(lambda c: c.profile is not None)


def test_dataset_lists_every_case():
    readme = (dataset.DATA_DIR / "README.md").read_text() if CASES else ""
    for name in CASES:
        assert f"| {name} |" in readme


@pytest.mark.parametrize("case", ALL)
def test_provenance_is_complete(case):
    name, record = case.name, case.provenance
    for key in ("parameters", "seed", "lammps_version", "deck_sha256", "cores", "wall_time_s", "dt"):
        assert key in record, key
    assert case.status in ("finished", "arrested"), f"{name}: {case.status}"
    assert record["campaign"]["cpu_time_s"] > 0


@pytest.mark.parametrize("case", UNSTEADY)
def test_unsteady_runs_kept_flowing_and_have_no_profile(case):
    record, thermo = case.provenance, case.thermo
    assert case.profile is None  # no profile may be derived from a run that is not steady
    if "bisection" in record["campaign"]:
        # a bisection trial flowed by its protocol: not stopped by the elastic test at t_max
        rows = {k: np.array(v) for k, v in thermo.items()}
        assert not monitor.arrested(rows, "elastic")
        assert record["last_step"] * record["dt"] == pytest.approx(record["campaign"]["bisection"]["t_max"])
    elif case.deck == "chute":
        # Kept only as an arrest trial of the P(arrest | h) fits (flowing, or undecided while
        # its KE still falls): it must really still move.
        assert min(thermo["ke"][-2:]) > dataset.FLOWING_KE


@pytest.mark.parametrize("case", STEADY)
def test_steady_window_is_flat(case):
    # The runner's criterion (monitor.drift) as the campaign recorded it on the full series
    # (a row every 100 steps): over the steady window, at least the case's window long, each
    # watched series changes by at most STEADY_TOL, known to within STEADY_TOL/2 (a fluctuating
    # geometry, the split-bottom: no drift beyond STEADY_TOL at 2 sigma). The
    # committed series, thinned to every 1000 steps, must show the same drift within 2σ of
    # its own error, for the smooth series (chute KE, simple-shear friction and sigma_yy).
    # Not for the plate's shear force: sampled every 1000 steps, a spiky force's drift
    # depends on the sampling phase (shear_std_p5_u1: -0.25 to +0.15 for offsets 0-700
    # steps, each with a stated 1-sigma of ~0.045, against -0.045 +- 0.019 on all rows).
    record, thermo, steady = case.provenance, case.thermo, case.steady
    steps = np.array(thermo["step"])
    window = steps >= steady["from_step"]
    duration = (steps[window][-1] - steps[window][0]) * record["dt"]
    assert duration >= record["campaign"]["steady_window"] * 0.95
    fluctuating = geometry_of(case.deck).fluctuating   # the split-bottom: not drifting beyond the tolerance at 2 sigma
    for change, error in zip(steady["drift"], steady["drift_err"]):
        if fluctuating:
            assert abs(change) - 2 * error <= monitor.STEADY_TOL
        else:
            assert abs(change) <= monitor.STEADY_TOL and error <= monitor.STEADY_TOL / 2
    if case.deck == "shear_gravity":
        return
    # Within 2 sigma of the larger of the two stated errors: each is a block estimate from 8
    # blocks (itself uncertain by ~1/sqrt(14) ~ 27 %), and where a series is spiky the
    # thinned one's own error is the smaller and wrong. Seen at I = 0.75 (simple_p17.45_I1,
    # collisional): sigma_yy's drift on all rows -0.034 +- 0.021; thinned at phases 0-900
    # steps -0.071 to +0.004, each stated +-0.012 to 0.038.
    rows = {k: np.array(v) for k, v in thermo.items()}
    for series, recorded, recorded_error in zip(
            monitor.watched_series(case.deck, case.parameters, rows), steady["drift"],
            steady["drift_err"]):
        change, error = monitor.drift(series[window])
        assert abs(change - recorded) <= 2 * max(error, recorded_error), (change, error, recorded)


@pytest.mark.parametrize("case", ARRESTED)
def test_arrested_runs_stopped(case):
    record, thermo = case.provenance, case.thermo
    # The runner's arrest rule (its criterion, KE per grain < 1e-5 m g d by default) holds
    # on the committed series at t >= 10 sqrt(d/g): its last row is at most one thinning
    # stride (0.1 sqrt(d/g)) before the arrest, where the KE is already below the threshold.
    rows = {k: np.array(v) for k, v in thermo.items()}
    # the runner stops LAMMPS at the thermo row after the one where the rule held (LAMMPS
    # reads STOP there): an oscillating E_kin/E_elastic may be back above 1e-5 at the last row
    criterion = record.get("arrest_criterion", "ke")
    assert monitor.arrested(rows, criterion) or monitor.arrested({k: v[:-1] for k, v in rows.items()}, criterion)
    assert record["last_step"] - rows["step"][-1] < dataset.THERMO_STRIDE


SHAPE_RATIO_RESOLUTION = 0.02
"""Largest acceptable 1σ error of u(h/2)/u_surface: Bagnold (0.646) and linear (0.5)
profiles differ by 0.146, so 0.02 resolves the fig. 7 trend in about seven steps."""
BAND_WIDTH_RESOLUTION = 0.5
"""Largest acceptable 1σ error of the band width δ (d): one profile bin."""


@pytest.mark.parametrize("case", WITH_PROFILE)
def test_profile_error_bars(case):
    profile = case.profile
    assert profile["n_frames"] >= 5 and not profile["flags"]
    err = nan_array(profile["u_err"])
    dense = np.array(profile["phi"]) > 0.3
    assert np.all(np.isfinite(err[dense])) and np.all(err[dense] > 0)
    # The error bars must be small enough for the comparison's metrics to discriminate.
    if case.deck == "chute":
        assert dem_shape(profile).shape_ratio_err < SHAPE_RATIO_RESOLUTION
    else:
        geometry = case.geometry
        band = shear_band(profile, case.thermo, geometry["us"], geometry["p0"], from_step=case.steady["from_step"])
        assert band.band_width_err < BAND_WIDTH_RESOLUTION


def _same_material(a, b):
    from validation.scoring.calibration import CONTACT_KEYS
    return all(a.parameters.get(k) == b.parameters.get(k) for k in CONTACT_KEYS)


SIMPLE = [LOADED[folder.name] for folder in calibration_sources(list(LOADED.values()))
          if LOADED[folder.name].deck == "simple_shear"]
"""The material's simple-shear ladder the report calibrates on (validation.campaigns.convergence: every
numerical knob at its converged default, sigma_yy at p0)."""
THICK_CHUTES = cases_where(lambda c: c.deck == "chute" and c.profile is not None and SIMPLE
                           and _same_material(c, SIMPLE[0]) and c.h >= 14)
MU_TOLERANCE = 0.01
"""Allowed gap between a thick chute's tan theta and the simple-shear mu at the chute's bulk
I, beyond 2 sigma. The bulk is a band 3 d from base and surface over which I varies by
~±20 % (P grows with depth, the shear rate less fast), i.e. mu by about ±0.005 at
dmu/dlnI ~ 0.02-0.03 of the ladder at I = 0.15-0.35; 0.01 is that spread twice, and a
quarter of the 0.04 that the box-update artefact (deform_every = 10) made."""


HOMOGENEOUS = Calibration([json.loads((dataset.DATA_DIR / c.name / "bulk.json").read_text()) for c in SIMPLE],
                          {}, [], {}, ())
"""The simple-shear points, for Calibration.homogeneous_at (no fit needed)."""


def _against_simple_shear(case):
    """calibration.against_homogeneous's row (mu, phi and the simple shear's mu_hom,
    phi_hom at the bulk's I, with errors) of a chute case's bulk, as the report lists it."""
    from validation.post.chute_data import bulk_point
    row = against_homogeneous(HOMOGENEOUS, case.name, asdict(bulk_point(case.profile, case.theta)))
    assert row is not None, "the chute's I lies outside the simple-shear range"
    return row


def _mu_slope(I):
    """dmu/dI of the simple-shear ladder at I (log-I interpolation, central difference)."""
    step = 0.05 * I
    return (HOMOGENEOUS.homogeneous_at(I + step)["mu"] - HOMOGENEOUS.homogeneous_at(I - step)["mu"]) / (2 * step)


def test_the_single_material_check_has_its_thick_chutes_and_ladder():
    # an empty parametrisation would skip the check silently: 21 deg h = 16, 22 deg h = 16
    # (10 x 10 and 20 x 20) and h = 24 are committed, on the ladder (9 points from
    # I = 0.0019 to 0.58 so far; 0.0037 and 0.001 are queued)
    assert len(THICK_CHUTES) >= 4 and len(SIMPLE) >= 9


@pytest.mark.parametrize("case", THICK_CHUTES)
def test_simple_shear_mu_matches_thick_chute_bulk(case):
    """One material: at each thick steady chute's bulk I (h >= 14 d, the simple-shear
    material), the simple-shear mu(I), interpolated in log I, equals the chute's tan theta
    (the force balance's bulk mu) within 2 sigma + MU_TOLERANCE; sigma holds the ladder's
    error there and the chute's I error through dmu/dI."""
    row = _against_simple_shear(case)
    tan_theta = np.tan(np.radians(case.theta))
    sigma = np.hypot(row["mu_hom_err"], _mu_slope(row["I"]) * row["I_err"])
    assert abs(row["mu_hom"] - tan_theta) <= 2 * sigma + MU_TOLERANCE, (
        f"{case.name}: simple shear mu = {row['mu_hom']:.4f} at I = {row['I']:.3f}, tan theta = {tan_theta:.4f}")


def _has_bulk(case):
    from validation.post.chute_data import bulk_point
    try:
        bulk_point(case.profile, case.theta)
    except ValueError:  # too thin for BULK_MARGIN on both sides
        return False
    return True


def _bulk_I(case):
    from validation.post.chute_data import bulk_point
    return bulk_point(case.profile, case.theta).I


LADDER_TOP = max(json.loads((dataset.DATA_DIR / c.name / "bulk.json").read_text())["I"] for c in SIMPLE)
BULK_CHUTES = cases_where(lambda c: c.deck == "chute" and c.profile is not None and SIMPLE
                          and _same_material(c, SIMPLE[0]) and _has_bulk(c))
"""The steady chutes of the material with a bulk; those whose bulk I lies above the
ladder's top (24 deg h = 8, above I = 0.58; the ladder point asked at I = 1 is queued)
have no simple shear to compare with and are counted, not tested, below."""
BULK_CHUTES_IN_RANGE = [c for c in BULK_CHUTES if _bulk_I(c.values[0]) <= LADDER_TOP]


def test_at_most_one_bulk_chute_lies_beyond_the_ladder():
    # the phi test must not lose its cases silently as the ladder changes
    assert len(BULK_CHUTES) - len(BULK_CHUTES_IN_RANGE) <= 1 and len(BULK_CHUTES_IN_RANGE) >= 6
PHI_TOLERANCE = 0.01
"""Allowed gap between a chute's bulk volume fraction and the simple-shear phi(I) at the
chute's measured I, beyond the error bars. The simple-shear phi falls by 0.011 from I = 0.21
to 0.28 and by 0.05 from 0.21 to 0.5, so 0.01 resolves I to a factor ~1.3; local size
segregation of the poly = 0.2 grains may shift a chute's packing by a few 1e-3."""


@pytest.mark.parametrize("case", BULK_CHUTES_IN_RANGE)
def test_simple_shear_phi_matches_chute_bulk(case):
    """One material, and the chute's I read right: the bulk phi of every steady chute of
    the simple-shear material with a bulk (BULK_MARGIN from base and surface) lies on the
    simple-shear phi(I) within 2 sigma plus PHI_TOLERANCE. If the chute's bulk friction
    gap (MU_TOLERANCE) came from a misread I, at the I its mu implies (~0.5 at 22 deg) the
    simple shear's phi is 0.04 lower than at the measured I, which this test would see."""
    row = _against_simple_shear(case)
    assert abs(row["phi"] - row["phi_hom"]) <= 2 * np.hypot(row["phi_err"], row["phi_hom_err"]) + PHI_TOLERANCE


def test_the_committed_bisection_table_is_the_one_the_data_give():
    """validation/data/dem/hstop_bisection.json is `rheo dem hstop --write` on the committed
    data and the project's case file: every bracket, state and trial as the runs say."""
    from validation.campaigns import bisection, cases

    found = bisection.bisections(cases.load(cases.PROJECT_CASES, bisection.outcome_in(dataset.DATA_DIR)))
    committed = json.loads((dataset.DATA_DIR / bisection.FILE).read_text())
    assert committed == json.loads(json.dumps(bisection.bisection_table(found, dataset.DATA_DIR))), \
        "regenerate: rheo dem hstop --write"
