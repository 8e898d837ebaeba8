"""The realization term in the scored metrics (issue #29): a speed metric is judged on the
ensemble of a layer's realizations, and its error bar is honest.

The stand-in DEM is the non-local model's own steady layer, each realization's speed
scaled by 1 + r·N(0, 1) (a realization spread r = 5 %, with block errors of 0.1 %: the
regime of the project's chutes, where one seed's block error is 0.2-2 % and seeds differ
by 5-7 %). A law equal to the truth must then pass about as often as a 2σ test should,
and the same comparison on block errors alone must fail most of the time: that is the
bug the realization axis fixes.
"""
import numpy as np

from rheo_model import SelfActivated
from validation.campaigns.dem_case import DemCase
from validation.scoring.families.concave import surface_speed_test
from validation.scoring.realizations import Realizations
from support.synthetic import model_chute_profile, model_provenance

NONLOCAL = SelfActivated()
THETA, H, SPREAD = 24.0, 6.0, 0.05
PROFILE = model_chute_profile(THETA, H, NONLOCAL)


def realization(seed, factor, h=H, theta=THETA):
    """One stand-in realization: the model's profile with u scaled by `factor`."""
    provenance = model_provenance("chute", "finished", {"theta": theta, "h": h})
    provenance["parameters"]["seed"] = seed
    profile = PROFILE if h == H and theta == THETA else model_chute_profile(theta, h, NONLOCAL)
    profile = {**profile, "u": [factor * u for u in profile["u"]], "u_err": [factor * e for e in profile["u_err"]]}
    return DemCase(f"chute_t{theta:g}_h{h:g}_s{seed}", provenance, profile)


def test_the_speed_error_bar_covers_the_truth_over_realizations():
    """200 ensembles of 4 realizations: the truth (the law that made the data, at the DEM
    thickness) must lie within 2 dem_err of the metric's DEM value in at least 90 % (an
    honest 2σ bar covers 95 %; with n = 4 the t-factor makes it conservative; 200 trials
    know a rate to ±1.5 %), while the block error alone (what was scored before) covers
    it in fewer than 30 % (|mean − truth| is ~2.5 % of u against a 0.1 % error). The
    tolerance itself adds the model's change over h ± 0.5 d, which at h = 6 is larger still,
    so the law passes every time."""
    rng = np.random.default_rng(29)
    covered, covered_blocks, passed = 0, 0, 0
    for _ in range(200):
        cases = [realization(seed, 1 + SPREAD * rng.standard_normal()) for seed in (1, 2, 3, 4)]
        (metric,), data = surface_speed_test(cases, {"nonlocal": NONLOCAL}, theta=THETA)
        assert metric.n_realizations == 4 and "measured on this ensemble" in metric.spread_source
        covered += abs(metric.model - metric.dem) <= 2 * metric.dem_err
        covered_blocks += abs(metric.model - metric.dem) <= 2 * 1e-3 * metric.dem
        passed += metric.passed
    assert covered >= 180, covered
    assert covered_blocks < 60, covered_blocks
    assert passed == 200


def test_a_single_realization_takes_the_spread_model_of_the_measured_ensembles():
    """A thicker layer run on one seed, beside a measured ensemble of 4: its error is its
    block error and the spread model's term in quadrature, the source names the model, and
    the term is the ensemble's spread (the model's slope in h/hstop is not fitted from
    one ensemble, a = 0) within the spread's own sampling error at n = 4 (±40 %, 1σ, so
    the 5 % truth must come back within 0.5-2 x)."""
    rng = np.random.default_rng(3)
    ensemble = [realization(seed, 1 + SPREAD * rng.standard_normal()) for seed in (1, 2, 3, 4)]
    single = realization(1, 1.0, h=10.0)
    metrics, data = surface_speed_test(ensemble + [single], {"nonlocal": NONLOCAL}, theta=THETA,
                                       realizations=Realizations({THETA: 2.2}))
    one = next(m for m in metrics if m.n_realizations == 1)
    assert one.subject == "chute_t24_h10" and "spread model" in one.spread_source
    assert 0.5 * SPREAD <= one.realization_spread <= 2 * SPREAD
    assert one.dem_err > 10 * 1e-3 * one.dem   # the realization term dominates the 0.1 % block error
    assert data["spread_model"]["points"][0]["n"] == 4


def test_a_metric_keeps_its_reference_realization_judged_on_its_block_error_alone():
    """The survived / flipped count (issue #29's closing numbers) needs the verdict as the
    harness made it before the realization axis: seed 12345's value against its block error.
    Here the ensemble mean of four realizations is the truth (the law passes), and seed
    12345 sits 4 % off with a 0.1 % block error: on its own it fails, as the 22 deg h = 9
    twin did. The allowance (the model's change over h +- 0.5 d) is set to 0 to see it."""
    from validation.scoring import metrics
    from validation.scoring.realizations import RealizationValue

    dem = RealizationValue(1.0, 0.02, 4, 0.03, "measured", (2, 12345, 3, 4), (0.99, 1.04, 0.98, 0.99),
                           (1e-3, 1e-3, 1e-3, 1e-3))
    metric = metrics.compared("flow", "c", "u_surface", "nonlocal", dem, 1.0, 0.0, "2 sigma")
    assert metric.passed
    assert metric.one_realization == {"seed": 12345, "dem": 1.04, "dem_err": 1e-3, "passed": False}
    no_reference = RealizationValue(1.0, 0.02, 2, 0.03, "measured", (2, 3), (1.0, 1.1), (1e-3, 1e-3))
    assert metrics.compared("flow", "c", "u_surface", "nonlocal", no_reference, 1.0, 0.0, "")\
        .one_realization["seed"] == 2      # no seed 12345: the first realization
    hstop = RealizationValue(3.7, 0.1, 3, 0.05, "the fit", (12345, 2, 3), ())
    assert metrics.compared("hstop", "theta22", None, "nonlocal", hstop, 3.7, 0.0, "").one_realization is None


def test_the_verdict_counts_what_survived_flipped_and_became_undecided_against_one_realization():
    """Three (law, test) verdicts: one whose metrics pass on one realization and on the
    ensemble (survived), one that fails on one realization and passes now (flipped: the
    block errors were too small), one the draws leave undecided; hstop (no reference
    realization: its fit pools the seeds) and the alternative convention are left out."""
    from validation.scoring import uncertainty, verdict

    def metric(law, family, passed, one, alternative=False):
        return {"name": f"{family}/{law}", "family": family, "law": law, "parameters": "calibrated",
                "held_out": False, "passed": passed, "alternative": alternative,
                "one_realization": None if one is None else {"passed": one}}

    ms = [metric("a", "flow", True, True), metric("b", "flow", True, False), metric("b", "flow", True, False, True),
          metric("c", "flow", True, False), metric("a", "hstop", True, None)]
    classes = uncertainty.one_realization_classes(ms, verdict.PREDICTS, verdict.MISSES)
    assert classes == {("a", "calibrated", "flow"): "predicts", ("b", "calibrated", "flow"): "misses",
                       ("c", "calibrated", "flow"): "misses"}
    draw = lambda law, family, cls: {"law": law, "parameters": "calibrated", "family": family, "nominal": "predicts",
                                     "class": cls, "decided": cls != "undecided",
                                     "shares": {"predicts": 0.5 if cls == "undecided" else 1.0, "in part": 0.5,
                                                "misses": 0.0},
                                     "one_realization": classes.get((law, "calibrated", family))}
    draws = {(d["law"], d["parameters"], d["family"]): d for d in
             (draw("a", "flow", "predicts"), draw("b", "flow", "predicts"), draw("c", "flow", "undecided"),
              draw("a", "hstop", "predicts"))}
    (line, _) = verdict.against_one_realization(draws)
    assert "1 of 3 verdicts survived" in line
    assert "1 flipped (b-calibrated flow (misses on one realization, predicts now))" in line
    assert "1 became undecided (c-calibrated flow (misses on one realization, undecided now))" in line


def test_the_report_lists_every_ensemble_and_the_spread_model_it_fitted():
    """A referee reads the spreads in the report, not only in results.json: the thresholds
    section gives each ensemble's steady seeds out of those run (an unsteady seed is left
    out, and the text says so), their u_s, the mean and the spread with its own error
    (0.035 / sqrt(2 (3 - 1)) = 0.0175); the realization section gives the spread model with
    the points it was fitted on, and is empty without one."""
    from validation.scoring import report
    from validation.scoring.families.thresholds import threshold_lines

    ensemble = {"name": "a", "box": 10.0, "n": 4, "n_steady": 3, "u_surface": [2.5, 2.6, 2.4],
                "u_surface_err": [0.01, 0.01, 0.01], "mean": 2.5, "err": 0.07, "spread": 0.035}
    lines = threshold_lines({"fits": [], "t_max_check": {}, "ensembles": [ensemble]})
    assert ("- a (10 d box): 3 of 4 realizations steady (2.500 +- 0.010, 2.600 +- 0.010, 2.400 +- 0.010): "
            "mean 2.500 +- 0.070, spread 3.5 +- 1.8 % per realization") in lines
    assert any("left out of the mean and the spread" in line for line in lines)
    model = {"source": "spread model r = 0.021 +- 0.005 (h/hstop / 2)^-a", "points": [
        {"name": "a", "x": 1.88, "area": 100.0, "n": 3, "spread": 0.035, "spread_err": 0.0175},
        {"name": "b", "x": None, "area": 100.0, "n": 4, "spread": 0.01, "spread_err": 0.004}]}
    (heading, _, text, _) = report.spread_model_lines([{"theta": 24, "cases": [], "spread_model": None},
                                                       {"theta": 22, "cases": [], "spread_model": model}])
    assert heading == "## Realization spread"
    assert text.startswith("The spread model r = 0.021 +- 0.005 (h/hstop / 2)^-a: every one-seed case's realization term.")
    assert "a (h/hstop = 1.88, 100 d², n = 3): 3.5 ± 1.8 %; b (h/hstop unknown, 100 d², n = 4): 1.0 ± 0.4 %" in text
    assert report.spread_model_lines([{"theta": 24, "cases": [], "spread_model": None}]) == []
