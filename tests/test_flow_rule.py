"""The flow-rule test (validation/scoring/families/flow_rule.py) and the stopping heights it
divides by (families.hstop: P(arrest | h) fits), on synthetic 'DEM' data made by a known
law: steady layers of its own and arrest trials drawn from a logistic P(arrest | h) about
its own hstop. The law that made the data passes every metric, the DEM's x = h/hstop
recovers the law's own, the local law (no finite hstop) has no flow-rule line, a line
through exact points has no scatter, the Monte Carlo errors are reproducible and follow
the fits' intervals, an ensemble of seeds is one point with its realization term, an angle
without a resolved fit gives no point, and both thickness conventions are scored (the
measured one as the alternative) and captioned."""
from dataclasses import replace

import numpy as np
import pytest
from scipy.stats import norm, t as student

from rheo_model import InclinedPlane, LocalMuI, SelfActivated, solve
from rheo_model.thresholds import stopping_height
from validation.campaigns.dem_case import DemCase
from validation.scoring.families import flow_rule
from validation.scoring.families.hstop import reference_fits
from validation.scoring.realizations import Realizations
from support.synthetic import arrest_trial, arrest_trials, model_chute_profile, model_provenance

NONLOCAL = SelfActivated()
LOCAL = LocalMuI(mu_s=NONLOCAL.mu_s)
ANGLES = (23.0, 25.0)
UNIT = lambda mu=None: 1.0  # noqa: E731  (the paper's convention: phi = phi_u in every layer)


def steady(theta, h):
    provenance = model_provenance("chute", "finished", {"theta": theta, "h": h})
    provenance["parameters"]["u_init"] = 1.0
    return DemCase(f"chute_t{theta:g}_h{h:g}", provenance, model_chute_profile(theta, h, NONLOCAL))


def synthetic_series(seed=24):
    """Steady layers at 1.5-5 hstop at two angles and, at each, 20 arrest trials (5
    thicknesses x 4 seeds) drawn about the law's own hstop; the layers on whole bins
    (0.5 d), where the synthetic profile's thicknesses (phi = phi_u inside) are exact."""
    rng, cases = np.random.default_rng(seed), []
    for theta in ANGLES:
        hstop = float(stopping_height(theta, NONLOCAL).hstop[0])
        cases += arrest_trials(theta, hstop, rng)
        cases += [steady(theta, round(2 * k * hstop) / 2) for k in (1.5, 2.0, 3.5, 5.0)]
    return cases


def scored(cases, laws):
    return flow_rule.flow_rule_test(cases, laws, reference_fits(cases), UNIT)


def test_the_law_that_made_the_data_passes_and_the_local_law_has_no_line():
    """The law's own layers and trials: every metric of it passes, in both conventions (8
    layers' Fr and the collapse's scatter and beta, each nominal and measured: the
    measured ones marked as the alternative, so the verdict draws count each in half of the
    draws); the local law has no line. No tolerance of the test's own: the metrics' are
    the claim."""
    metrics, data = scored(synthetic_series(), {"nonlocal": NONLOCAL, "local": LOCAL})
    mine = [m for m in metrics if m.law == "nonlocal"]
    assert len(mine) == 2 * (2 * 4 + 2) and all(m.passed for m in mine), [m for m in mine if not m.passed]
    by_convention = {c: [m for m in mine if m.convention == c] for c in flow_rule.CONVENTIONS}
    assert [len(v) for v in by_convention.values()] == [10, 10]
    assert not any(m.alternative for m in by_convention["nominal"])
    assert all(m.alternative and m.quantity.endswith("_measured") for m in by_convention["measured"])
    local = {m.quantity: m for m in metrics if m.law == "local" and m.subject == "collapse"}
    assert local["scatter"].model is None and not local["scatter"].passed
    assert "no finite stopping height" in local["scatter"].missing
    assert set(data["lines"]) == {"dem", "nonlocal"} and data["left_out"] == []


def seeded(theta, h, seed, factor):
    """A realization of the law's layer on ``seed``, its speeds (and their block errors)
    scaled by ``factor``: a stand-in for another seed's flow."""
    case = steady(theta, h)
    case.provenance["parameters"]["seed"] = seed
    profile = {**case.profile, "u": [factor * u for u in case.profile["u"]],
               "u_err": [factor * e for e in case.profile["u_err"]]}
    return replace(case, name=f"{case.name}_s{seed}", profile=profile)


def test_an_ensemble_of_seeds_is_one_point_with_the_realization_term():
    """Three seeds of one layer (speeds x 0.95, 1, 1.05) are one flow-rule point: Fr is
    linear in the speed, so the DEM's Fr is the mean factor (1) times one seed's Fr (to
    round-off, 1e-9), and its error is the ensemble's t-corrected standard error,
    t_0.84(2) sqrt((s^2 + e^2)/3), s the seeds' standard deviation and e their block error,
    recomputed here (1e-9); a layer run on one seed at the other angle takes the spread
    model fitted on that ensemble, and says so."""
    cases = [c for c in synthetic_series() if c.name.startswith("hstop_")]
    hstop = float(stopping_height(23.0, NONLOCAL).hstop[0])
    h = round(4 * hstop) / 2
    cases += [seeded(23.0, h, seed, f) for seed, f in ((2, 0.95), (3, 1.0), (4, 1.05))]
    cases += [steady(theta, round(2 * k * hstop) / 2) for theta in ANGLES for k in (1.5, 3.5)]
    metrics, data = flow_rule.flow_rule_test(cases, {"nonlocal": NONLOCAL}, reference_fits(cases), UNIT,
                                             Realizations.of(cases))
    point = next(pt for pt in data["points"] if pt["n_realizations"] == 3)
    _, fr, fr_err = flow_rule.dem_point(seeded(23.0, h, 3, 1.0).profile, 23.0, h=h)
    values = fr * np.array([0.95, 1.0, 1.05])
    expected = student.ppf(norm.cdf(1.0), 2) * np.sqrt((values.std(ddof=1) ** 2 + np.mean((fr_err * values / fr) ** 2)) / 3)
    assert point["froude"] == pytest.approx(fr, rel=1e-9) and point["froude_err"] == pytest.approx(expected, rel=1e-9)
    metric = next(m for m in metrics if m.subject == point["case"] and m.quantity == "froude")
    assert metric.n_realizations == 3 and "measured on this ensemble" in metric.spread_source
    single = [m for m in metrics if m.quantity == "froude" and m.n_realizations == 1]
    assert single and all(m.spread_source.startswith("spread model") for m in single)


def test_the_dem_x_recovers_the_law_s_own_hstop_within_the_fit_s_interval():
    """x = h/hstop of model-made data is the law's own x where the fit's hstop is the law's:
    the ratio x_law/x_DEM = hstop_fit/hstop_law must lie within the fit's 95 % interval over
    hstop_law (the interval is the fit's own statement of how far it may be)."""
    cases = synthetic_series()
    fits = reference_fits(cases)
    _, data = scored(cases, {"nonlocal": NONLOCAL})
    for pt in data["points"]:
        low, high = fits[pt["theta"]].intervals["95%"]
        law = pt["models"]["nonlocal"]
        assert low / law["hstop"] <= law["x"] / pt["x"] <= high / law["hstop"], pt["case"]


def test_the_dem_froude_is_the_depth_mean_speed_over_root_h_cos_theta():
    """The DEM's Fr of the law's own layer, read off its 0.5 d bins, is the model's own Fr
    within 1 % (the binning's bias in u_mean at h = 10); its error is the 1e-3 relative
    block error of the synthetic profile carried through u_mean (1e-6: round-off of the
    depth average)."""
    h, fr, fr_err = flow_rule.dem_point(steady(24.0, 10.0).profile, 24.0)
    flow = solve(InclinedPlane(24.0, 10.0), NONLOCAL)
    assert fr == pytest.approx(flow.froude, rel=0.01)
    assert fr_err == pytest.approx(1e-3 * flow.u_surface / np.sqrt(10 * np.cos(np.radians(24))), rel=1e-6)


def test_points_on_a_line_have_no_scatter_and_the_slope_is_recovered():
    """Exact points on Pouliquen's glass-bead line: its slope and offset back to round-off
    (pytest's 1e-6 relative default is far above it) and no scatter (1e-12 absolute)."""
    x = np.array([1.5, 2.0, 3.0, 5.0])
    line = flow_rule.collapse(x, 0.136 * x - 0.05)
    assert line.beta == pytest.approx(0.136) and line.offset == pytest.approx(-0.05)
    assert line.scatter == pytest.approx(0.0, abs=1e-12)


def test_the_monte_carlo_errors_are_reproducible_and_grow_with_the_fits_intervals():
    """The same seed gives the same draws; trials spread twice as wide in h (the fit's
    interval twice as wide about the same hstop, the logistic being scale-free) give a
    wider beta: more than 1.5 times the spread (2 expected, less the Fr errors' share)."""
    cases = synthetic_series()
    fits = reference_fits(cases)
    _, data = scored(cases, {})
    first = flow_rule.dem_collapse_draws(data["points"], fits, draws=500)
    again = flow_rule.dem_collapse_draws(data["points"], fits, draws=500)
    assert np.array_equal(first[0], again[0])
    stretched = [replace(t, provenance={**t.provenance, "geometry": {**t.geometry, "h": f.hstop + 2 * (t.h - f.hstop)}})
                 for f in fits.values() for t in cases if t.name.startswith("hstop_") and t.theta == f.theta]
    wide = reference_fits(stretched)
    assert np.std(flow_rule.dem_collapse_draws(data["points"], wide, draws=500)[0]) > 1.5 * np.std(first[0])


def test_an_angle_without_a_resolved_fit_gives_no_point_and_says_why():
    """The arrested trials at 25 deg removed: that angle has no decided bracket, so its
    layers are left out, listed with why, and one angle is too few for a line."""
    cases = [c for c in synthetic_series() if not (c.theta == 25.0 and c.name.startswith("hstop_")
                                                    and c.status == "arrested")]
    _, data = scored(cases, {"nonlocal": NONLOCAL})
    assert {pt["theta"] for pt in data["points"]} == {23.0} and data["lines"] == {}
    assert {row["theta"] for row in data["left_out"]} == {25.0}
    assert all("no decided bracket" in row["why"] for row in data["left_out"])
    caption = flow_rule.FlowRule().captions(data)["Flow rule"]
    assert any("No flow-rule point at 25 deg" in line for line in caption)


def test_both_conventions_are_reported_and_agree_where_the_layer_is_at_phi_u():
    """Model-made layers have phi = phi_u inside and lie on whole bins, so the measured
    thickness is the nominal one to round-off, and density() = 1 (deposit = nominal
    hstop): the two conventions' lines must coincide to round-off (1e-9); the caption
    names both conventions and both lines."""
    _, data = scored(synthetic_series(), {"nonlocal": NONLOCAL})
    nominal, measured = data["lines"]["dem"], data["measured"]["lines"]["dem"]
    assert measured["beta"] == pytest.approx(nominal["beta"], rel=1e-9)
    caption = "\n".join(flow_rule.FlowRule().captions(data)["Flow rule"])
    assert "Pouliquen (1999)" in caption and "equivalent masses" in caption
    assert f"DEM beta = {nominal['beta']:.3g}" in caption and f"DEM beta = {measured['beta']:.3g}" in caption


def test_a_denser_rest_packing_makes_the_deposit_thinner_in_the_measured_convention():
    """phi_rest/phi_u = 1.05: the deposit is 1/1.05 of the nominal hstop, so every measured
    x is 1.05 times the nominal one (the profiles being at phi_u on whole bins, their
    measured thickness the nominal one to round-off: 1e-9)."""
    cases = synthetic_series()
    density = lambda mu=None: 1.05 if mu is None else 1.0  # noqa: E731
    _, data = flow_rule.flow_rule_test(cases, {}, reference_fits(cases), density)
    for pt in data["points"]:
        assert pt["measured"]["x"] == pytest.approx(1.05 * pt["x"], rel=1e-9)
