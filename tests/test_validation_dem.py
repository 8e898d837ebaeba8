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
    # bracketed angle). The DEM's brackets must each miss 0 by more than the metric's
    # tolerance (half-width + H_UNCERTAINTY) at every angle. The committed dataset holds
    # the bisections (20-26 deg): an empty result is lost data, not a skip.
    metrics, data = hstop_test(CASES, LAWS)
    assert len(data["angles"]) >= 2, "the committed hstop bisections are missing"
    local = [m for m in metrics if m.law == "local"]
    assert len(local) == len(data["angles"]) and all(m.model == 0.0 for m in local)
    assert not any(m.passed for m in local)


def test_shear_band_is_wider_than_the_local_law_predicts():
    # Paper §2c: the local law's band shrinks towards the plate; DEM bands are 5-10 d.
    metrics, data = shear_band_test(CASES, LAWS)
    assert data["cases"], "the committed steady plane-shear cases are missing"
    for row in data["cases"]:
        dem, local = row["dem"], row["models"]["local"]
        assert dem["band_width"] - local["band_width"] > 2 * dem["band_width_err"]


@pytest.mark.parametrize("theta", steady_chute_angles(CASES) or [24.0])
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
    """Fig. 5: hstop(theta) decreases, resolved by the brackets: at each angle the thinnest
    layer that kept flowing is no thicker than the thickest that stopped one degree
    gentler (the brackets do not overlap; 22-23 deg are the closest, [3.5, 3.75] and
    [3, 3.25] d). Overlapping brackets, or a rising hstop, fail."""
    _, data = hstop_test(CASES, {})
    rows = sorted(data["angles"], key=lambda r: r["theta"])
    assert len(rows) >= 2, "the committed hstop bisections are missing"
    for gentle, steep in zip(rows, rows[1:]):
        assert steep["flowing_h"] <= gentle["arrested_h"], (gentle, steep)


def test_dem_flow_rule_rises_with_thickness_and_has_a_resolved_slope():
    """Fig. 6: at each angle Fr = u_mean/sqrt(g h cos theta) grows with h beyond 2 sigma, and
    the line through Fr against h/hstop has a slope beta resolved beyond 2 sigma of the
    Monte Carlo over the hstop brackets."""
    from validation.scoring.families.flow_rule import flow_rule_test

    _, hstop = hstop_test(CASES, {})
    _, data = flow_rule_test(CASES, {}, hstop["angles"], lambda mu: 1.0)
    assert data["lines"], f"{len(data['points'])} flow-rule point(s): the collapse needs 2 angles, 4 points"
    for theta in sorted({p["theta"] for p in data["points"]}):
        at = sorted((p for p in data["points"] if p["theta"] == theta), key=lambda p: p["h"])
        for thin, thick in zip(at, at[1:]):
            if thick["h"] - thin["h"] < 1.0:  # a box-size twin at the same h
                continue
            assert thick["froude"] - thin["froude"] > 2 * np.hypot(thick["froude_err"], thin["froude_err"])
    line = data["lines"]["dem"]
    assert line["beta"] > 2 * line["beta_err"]
