"""The comparison on the committed DEM reference data (validation/data/dem).

What is asserted here is what the DEM data establish with their own error bars; how far
each model is from them is recorded by `rheo validate` in results.json and the report,
not hidden behind a tolerance chosen to pass. A check that needs cases the dataset does
not hold fails with the reason: the dataset is committed, so a missing case is lost data.
"""
import numpy as np
import pytest

pytest.importorskip("MDAnalysis")  # needs the [dem] extra

from rheo_model import LocalMuI, SelfActivated
from validation.post.chute_data import BULK_MARGIN, bulk_point, flowing_thickness
from validation.scoring.families.concave import concave_profile_test, steady_chute_angles
from validation.scoring.families.hstop import hstop_test
from validation.scoring.families.shear_band import shear_band_test
from validation.scoring.pipeline import load_cases

CASES = load_cases()
STEADY_CHUTES = [case for case in CASES if case.deck == "chute" and case.profile is not None]
BULK_CHUTES = [c for c in STEADY_CHUTES if flowing_thickness(c.profile)[0] >= 2 * BULK_MARGIN + 1.5]
"""Steady chutes with a bulk: at least three 0.5 d bins farther than BULK_MARGIN from base
and surface (24 deg h = 6, 7.0 d thick, has none)."""
LAWS = {"local": LocalMuI(mu_s=SelfActivated().mu_s), "nonlocal": SelfActivated()}


@pytest.mark.parametrize("case", BULK_CHUTES, ids=[c.name for c in BULK_CHUTES])
def test_chute_bulk_obeys_force_balance(case):
    # Steady uniform flow: τ/σzz = tanθ at every depth (eq. 2.2). The DEM stresses (virial +
    # kinetic, binned) must give it back within 2σ of the bulk point's error.
    point = bulk_point(case.profile, case.theta)
    assert abs(point.mu - np.tan(np.radians(point.theta))) < 2 * point.mu_err


def test_dem_has_a_thickness_dependent_stopping_height_that_local_law_misses():
    # The local law has one critical angle: hstop = 0 above it (tanθ > μs at every
    # angle tried). The DEM's P(arrest | h) fits must exclude hstop = 0 from their 95 %
    # interval at two angles or more (the committed bisections, ladders and ensembles,
    # 19-26 deg: fewer is lost data), resolved or not (an interval open on one side still
    # bounds hstop on the other); every resolved angle's local-law metric fails.
    metrics, data = hstop_test(CASES, LAWS, curve_angles=[22.0])
    finite = [r for r in data["angles"] if r["hstop"] is not None and r["intervals"]["95%"][0] > 0]
    assert len(finite) >= 2, "the committed hstop trials are missing"
    local = [m for m in metrics if m.law == "local"]
    assert len(local) == sum(r["resolved"] for r in data["angles"]) and all(m.model == 0.0 for m in local)
    assert not any(m.passed for m in local)


def test_shear_band_is_wider_than_the_local_law_predicts():
    # Paper §2c: the local law's band shrinks towards the plate; DEM bands are 5-10 d.
    metrics, data = shear_band_test(CASES, LAWS)
    assert data["cases"], "the committed steady plane-shear cases are missing"
    for row in data["cases"]:
        dem, local = row["dem"], row["models"]["local"]
        assert dem["band_width"] - local["band_width"] > 2 * dem["band_width_err"]


TREND_ANGLES = [theta for theta in steady_chute_angles(CASES)
                if len({c.h for c in STEADY_CHUTES if c.theta == theta}) >= 3]
"""The angles with steady layers of three thicknesses or more (a trend needs three; 25 deg has
one, an hstop trial at h = 2.5 that settled)."""


@pytest.mark.parametrize("theta", TREND_ANGLES or [24.0])
def test_dem_profile_shape_trend_with_thickness(theta):
    metrics, data = concave_profile_test(CASES, LAWS, theta=theta)
    assert len(data["cases"]) >= 3, f"{len(data['cases'])} steady chute case(s) at {theta:g} deg: the trend needs 3"
    trend = [m for m in metrics if m.name.endswith("shape_ratio_vs_h") and m.law == "nonlocal"][0]
    # Thinner layers are less Bagnold-like (fig. 7): a positive slope of the shape ratio in
    # h, beyond its 1-sigma error (from the block error bars and the scatter, see _trend).
    assert trend.dem > trend.dem_err


CONTACT_CHUTES = [c for c in STEADY_CHUTES if str(c.profile.get("stress_method", "")).startswith("contacts")]


@pytest.mark.parametrize("case", CONTACT_CHUTES, ids=[c.name for c in CONTACT_CHUTES])
def test_contact_stress_holds_the_momentum_balance_next_to_the_base(case):
    # With each contact's force along its branch vector (and the base grains' support), the
    # bin stresses are the tractions on horizontal planes: in a steady uniform chute
    # τ/σzz = tanθ (eq. 2.2) holds in the first d above the base too, where the per-atom
    # virial was 4-5 % off. The mean ratio of the bins in [0, 1) d must lie within 3σ of
    # tanθ, σ from their block errors (τ and σzz combined as if independent: they
    # fluctuate together, so this is wider than the ratio's own error). Not bin by bin over
    # the layer: with 5 blocks a bin's error is itself uncertain (Student t, 4 dof), and
    # one of 32 bins beyond 3σ is what chance gives (22° h = 16: one bin at 3.0σ).
    profile = case.profile
    z = np.asarray(profile["z"], float)
    tau, sigma = (np.asarray(profile[k], float) for k in ("shear_stress", "normal_stress"))
    tau_err, sigma_err = (np.asarray(profile[k], float) for k in ("shear_stress_err", "normal_stress_err"))
    near = z < 1
    ratio = tau[near] / sigma[near]
    err = np.abs(ratio) * np.hypot(tau_err[near] / tau[near], sigma_err[near] / sigma[near])
    tan = np.tan(np.radians(case.theta))
    mean, mean_err = ratio.mean(), np.sqrt(np.sum(err**2)) / len(err)
    assert abs(mean - tan) < 3 * mean_err, (mean, mean_err, tan)


def test_dem_stopping_height_falls_with_the_angle():
    """Fig. 5: hstop(theta) decreases: the fits' hstop falls from each angle to the next
    steeper one; and each fit's 95 % interval meets its angle's bisection bracket (the
    thickest arrested and the thinnest flowing bisection trial of seed 12345, a one-seed
    estimate the fit over every seed must not contradict; 22 deg: [3.5, 3.75] d). Not the
    bracket's midpoint inside the 68 % interval: a 68 % interval misses the truth one time
    in three, and at 23 deg the other seeds did move the fit below the bracket (h = 3 flowed
    on seed 2), as realizations should."""
    _, data = hstop_test(CASES, {})
    rows = sorted((r for r in data["angles"] if r["hstop"] is not None), key=lambda r: r["theta"])
    assert len(rows) >= 2, "the committed hstop trials are missing"
    for gentle, steep in zip(rows, rows[1:]):
        assert steep["hstop"] < gentle["hstop"], (gentle, steep)
    for row in rows:
        trials = [c for c in CASES if c.bisection and c.theta == row["theta"] and c.bisection["box"] == 10.0
                  and c.bisection.get("start", "flowing") == "flowing" and c.status in ("finished", "arrested")]
        stopped = [c.h for c in trials if c.status == "arrested"]
        flowed = [c.h for c in trials if c.status == "finished"]
        if stopped and flowed:
            low, high = row["intervals"]["95%"]
            assert low <= min(flowed) and max(stopped) <= high, row


def test_dem_flow_rule_rises_with_thickness():
    """Fig. 6: at each angle with three thicknesses or more, Fr = u_mean/sqrt(g h cos theta)
    (nominal h, the primary convention) of the steady ensembles rises with h: the weighted
    least-squares slope dFr/dh is positive beyond 2 sigma (metrics.dem_slope: the larger of
    the error from the bars and from the scatter), each point's error with its realization
    term (the seeds' spread, or the spread model's for one seed: what the flow-rule metrics
    carry); independent of hstop, which only rescales x at one angle. (Neighbours 2 d apart
    were compared pairwise while the errors were one realization's; with the spread model's
    6-8 % at h/hstop ~ 2.5 a 2 d step at 21 deg, 0.13 in Fr, is no longer resolved on its
    own, while the slope over the series is.)"""
    from validation.scoring.families.flow_rule import dem_point
    from validation.scoring.metrics import dem_slope, steady_flow
    from validation.scoring.realizations import Realizations, ensembles

    groups = ensembles([c for c in STEADY_CHUTES if steady_flow(c)])
    assert len(groups) >= 4, "the committed steady chutes are missing"
    values, _ = Realizations.of(CASES).values("froude", groups, lambda c: dem_point(c.profile, c.theta, h=c.h)[1:])
    series = 0
    for theta in sorted({members[0].theta for members in groups.values()}):
        at = [(members[0].h, values[name]) for name, members in groups.items() if members[0].theta == theta]
        if len({round(h) for h, _ in at}) < 3:
            continue
        slope, err = dem_slope([h for h, _ in at], [v.mean for _, v in at], [v.err for _, v in at])
        assert slope > 2 * err, (theta, slope, err)
        series += 1
    assert series >= 2, "fewer than two angles with three thicknesses"
