"""The comparison machinery on synthetic 'DEM' data made by a known model.

When the DEM stand-in is the non-local model's own steady state, every non-local metric
must pass and the numbers must match what the model says; the local law, which cannot
make a thin layer concave, must fail the thin-layer shape metrics. This checks the
metric definitions, the thickness and band-width extraction and the tolerances' plumbing
without any DEM noise.
"""
from dataclasses import replace

import numpy as np
import pytest

from rheo_model import InclinedPlane, LocalMuI, SelfActivated, solve
from rheo_model.thresholds import stopping_height
from validation.scoring.calibration import check_matching, fit_law
from validation.post.chute_data import bulk_point, dem_shape
from validation.campaigns.dem_case import DemCase
from validation.scoring.families import FAMILIES
from validation.scoring.families.concave import concave_profile_test
from validation.scoring.families.hstop import hstop_test
from validation.scoring.families.shear_band import shear_band_test
from support.synthetic import (CONTACT, TRIAL_SEEDS, arrest_trial, arrest_trials, model_chute_profile,
                               model_provenance, model_shear_case)

NONLOCAL = SelfActivated()
LOCAL = LocalMuI(mu_s=NONLOCAL.mu_s)


def chute_case(theta, h):
    provenance = model_provenance("chute", "finished", {"theta": theta, "h": h})
    return DemCase(f"chute_t{theta}_h{h}", provenance, model_chute_profile(theta, h, NONLOCAL))


def arrested_case(theta, h, u_init=1.0):
    provenance = model_provenance("chute", "arrested", {"theta": theta, "h": h})
    provenance["parameters"]["u_init"] = u_init
    return DemCase(f"chute_t{theta}_h{h}_u{u_init}", provenance)


def shear_case(p0, us):
    profile, thermo = model_shear_case(p0, us, NONLOCAL)
    provenance = model_provenance("shear_gravity", "finished", {"p0": p0, "us": us})
    return DemCase(f"shear_p{p0}_u{us}", provenance, profile, thermo)


def test_thickness_and_shape_of_a_known_profile():
    shape = dem_shape(chute_case(24.0, 10.0).profile)
    assert shape.h == pytest.approx(10.0, abs=0.01)  # ∫φ dz/φ_bulk on exact bins
    # Read off 0.5 d bins, u(h) is averaged over the top bin: the shape ratio exceeds the
    # model's point value by about 1 % at h = 10 (bin_average), within 0.015.
    assert shape.shape_ratio == pytest.approx(solve(InclinedPlane(24.0, 10.0)).shape_ratio, abs=0.015)


def test_concave_test_passes_for_the_model_that_made_the_data():
    cases = [chute_case(24.0, h) for h in (4.0, 6.0, 10.0, 20.0)]
    metrics, data = concave_profile_test(cases, {"local": LOCAL, "nonlocal": NONLOCAL})
    nonlocal_ = [m for m in metrics if m.law == "nonlocal"]
    assert all(m.passed for m in nonlocal_), [m for m in nonlocal_ if not m.passed]
    thin_local = [m for m in metrics if m.law == "local" and "h4.0/shape_ratio" in m.name]
    assert thin_local and not thin_local[0].passed  # Bagnold 0.646 vs a concave profile
    trend = {m.law: m for m in metrics if "vs_h" in m.name}
    assert trend["nonlocal"].dem > 0 and trend["nonlocal"].passed
    # The local law's shape does not depend on h: its slope is round-off and must not pass.
    assert abs(trend["local"].model) < trend["local"].dem_err and not trend["local"].passed
    assert len(data["cases"]) == 4


def test_the_hstop_score_passes_the_true_hstop_and_fails_one_three_widths_away():
    """Arrest trials drawn from a logistic P(arrest | h) about the law's own hstop(24 deg):
    the law passes. The metric is the fit's: its hstop, half its 68 % interval as the
    error, the 4 seeds of the trials as its realizations and the fit named as the source,
    the tolerance 2 sigma + the grid's 0.01 d (exact: they are the same numbers). The same
    trials 3 widths of the 95 % interval thinner (a translation: the fit and its interval
    move with it) put the law 3 such widths above the DEM's hstop: it fails, as the local
    law (hstop = 0) does. A layer at rest that never started is no trial: beside flowing
    trials only, it leaves the angle without a bracket and without a metric."""
    hstop = float(stopping_height(24.0, NONLOCAL).hstop[0])
    trials = arrest_trials(24.0, hstop, np.random.default_rng(24))
    metrics, data = hstop_test(trials, {"local": LOCAL, "nonlocal": NONLOCAL}, curve_angles=[24.0])
    by_law = {m.law: m for m in metrics}
    assert by_law["nonlocal"].passed and not by_law["local"].passed  # local hstop = 0
    row, mine = data["angles"][0], by_law["nonlocal"]
    (low68, high68), (low, high) = row["intervals"]["68%"], row["intervals"]["95%"]
    assert (mine.dem, mine.dem_err) == (row["hstop"], (high68 - low68) / 2)
    assert mine.tolerance == 2 * mine.dem_err + 0.01 and mine.n_realizations == len(TRIAL_SEEDS)
    assert "P(arrest | h) = 1/2 of 20 decided trials on 4 seed(s)" in mine.spread_source
    shift = 3 * (high - low) / 2
    moved = [replace(t, provenance={**t.provenance, "geometry": {**t.geometry, "h": t.h - shift}}) for t in trials]
    assert not hstop_test(moved, {"nonlocal": NONLOCAL}, curve_angles=[24.0])[0][0].passed
    from_rest = [arrested_case(24.0, hstop - 0.4, u_init=0.0)] + [t for t in trials if t.status == "finished"]
    assert hstop_test(from_rest, {"nonlocal": NONLOCAL})[0] == []


def test_an_unresolved_angle_is_reported_and_not_scored():
    """Arrests only (no flowing side): no decided bracket, a row saying why, no metric."""
    only_arrests = [arrest_trial(24.0, h, 2, True) for h in (2.0, 2.5)]
    metrics, data = hstop_test(only_arrests, {"nonlocal": NONLOCAL})
    assert metrics == [] and "no decided bracket" in data["angles"][0]["unresolved"]
    caption = "\n".join(FAMILIES["hstop"].captions(data)["Stopping height"])
    assert "24 deg: no threshold" in caption and "not scored" in caption


def test_shear_band_test_passes_for_the_model_that_made_the_data():
    cases = [shear_case(20.0, us) for us in (0.01, 0.1, 1.0)]
    metrics, data = shear_band_test(cases, {"nonlocal": NONLOCAL})
    assert {m.name.split("/")[-1] for m in metrics} >= {"band_width", "plate_friction", "tail_length",
                                                       "band_width_vs_log_u_plate"}
    assert all(m.passed for m in metrics), [m for m in metrics if not m.passed]
    row = data["cases"][0]["dem"]
    assert row["tail_decades"] == pytest.approx(np.log10(0.05 / 1e-4))  # no noise floor above 1e-4 u_plate


def test_the_local_law_fails_the_band_trend_on_a_band_that_stays_finite():
    # The non-local model's band at P0 = 20 narrows only slowly as u_plate falls from 1 to
    # 0.01: 5.7 to 4.6 d, 0.55 d per decade. The local law's collapses (3.6 to 0.42 d,
    # 1.6 d per decade): the same sign, so a sign test cannot tell them apart, but the
    # slope metric (2 sigma + 0.25 d per decade here) must fail it and pass the model
    # that made the data.
    cases = [shear_case(20.0, us) for us in (0.01, 0.1, 1.0)]
    metrics, _ = shear_band_test(cases, {"local": LOCAL, "nonlocal": NONLOCAL})
    trend = {m.law: m for m in metrics if m.name.endswith("band_width_vs_log_u_plate")}
    assert trend["nonlocal"].passed and not trend["local"].passed


def test_a_stress_driven_plate_is_scored_at_its_measured_speed():
    # The same model-made band at u_plate = 0.1, recorded as a stress-driven run: no set
    # speed, plate_vx fluctuating +-5 % about 0.1. Scored at the measured mean speed
    # (0.1 to 0.5 %: 100 rows of 5 % noise), every metric must pass as for the velocity drive.
    case = shear_case(20.0, 0.1)
    rng = np.random.default_rng(3)
    thermo = {**case.thermo, "plate_vx": (0.1 * (1 + 0.05 * rng.standard_normal(len(case.thermo["step"])))).tolist()}
    case.provenance["geometry"] = {"p0": 20.0, "us": None, "mu0": thermo["plate_fx"][0]}
    metrics, data = shear_band_test([replace(case, thermo=thermo)], {"nonlocal": NONLOCAL})
    assert data["cases"][0]["dem"]["u_plate"] == pytest.approx(0.1, rel=0.02)
    assert metrics and all(m.passed for m in metrics), [m for m in metrics if not m.passed]


def test_local_fit_recovers_its_parameters():
    # Points drawn from a known local law with 2 % noise in I: the fit must recover the
    # parameters within 3 of its own standard errors (a 99.7 % band for Gaussian errors).
    truth = LocalMuI(mu_s=0.38, mu2=0.64, i0=0.28)
    rng = np.random.default_rng(1)
    mu = np.tan(np.radians(np.linspace(21.5, 30, 8)))
    I_true = truth.inertial_number(mu)
    I = I_true * (1 + 0.02 * rng.standard_normal(len(mu)))
    fit = fit_law("local", I, 0.02 * I_true, mu, np.full_like(mu, 1e-5))
    for key in ("mu_s", "mu2", "i0"):
        assert abs(fit.parameters[key] - getattr(truth, key)) < 3 * fit.errors[key]
    assert fit.dof == 5
    assert fit.constrained and fit.undetermined == []


def test_fit_over_a_narrow_range_leaves_parameters_undetermined():
    # Five points over I = 0.15-0.4 on an almost straight mu(I) (as the DEM chutes at
    # 21-23 deg give) cannot pin the saturation of mu(I): I0's error exceeds its value
    # (for this and other noise draws), and the fit must say so rather than be used.
    truth = LocalMuI(mu_s=0.34, mu2=0.9, i0=2.0)
    mu = np.tan(np.radians(np.linspace(20.7, 23.3, 5)))
    I_true = truth.inertial_number(mu)
    I = I_true * (1 + 0.05 * np.random.default_rng(2).standard_normal(len(mu)))  # DEM-like 5 %
    fit = fit_law("local", I, 0.05 * I_true, mu, np.full_like(mu, 1e-5))
    assert fit.dof == 2 and not fit.constrained
    assert "i0" in fit.undetermined


def test_bulk_point_and_mismatched_runs():
    case = chute_case(24.0, 12.0)
    provenance, profile = case.provenance, case.profile
    point = bulk_point(profile, 24.0)
    assert point.mu == pytest.approx(np.tan(np.radians(24.0)))
    with pytest.raises(ValueError, match="too thin"):
        bulk_point(chute_case(24.0, 5.0).profile, 24.0)
    other = dict(provenance, parameters=dict(CONTACT, mu=0.3))
    with pytest.raises(ValueError, match="mismatched runs: mu"):
        check_matching([("a", (provenance, profile)), ("b", (other, profile))])
