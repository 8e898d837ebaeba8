"""Realizations (validation.scoring.realizations), verdict draws and calibration errors
(validation.scoring.uncertainty), the calibration's goodness of fit (calibration.Fit)."""
import numpy as np
import pytest
from scipy import stats

from validation.campaigns.dem_case import DemCase
from validation.scoring import realizations as rz
from validation.scoring import uncertainty as un
from validation.scoring.calibration import fit_law


def _case(name, seed=None, steps=100, **parameters):
    p = {"theta": 22.0, "h": 9.0, "u_init": 6.19, "steps": steps, **parameters}
    if seed is not None:
        p["seed"] = seed
    return DemCase(name, {"deck": "chute", "parameters": p})


def test_ensembles_group_realizations_and_only_them():
    """Seeds and run lengths do not make another flow; a time step or an angle does."""
    cases = [_case("chute_std_t22_h9_u6.19", 12345), _case("chute_std_t22_h9_u6.19_s2", 2, steps=200),
             _case("chute_std_t22_h9_u6.19_s3", 3), _case("chute_std_t22_h9_u6.19_dt5e-05", dt=5e-5),
             _case("chute_std_t24_h9", 12345, theta=24.0)]
    groups = rz.ensembles(cases)
    assert [c.name for c in groups["chute_std_t22_h9_u6.19"]] == [
        "chute_std_t22_h9_u6.19_s2", "chute_std_t22_h9_u6.19_s3", "chute_std_t22_h9_u6.19"]
    assert len(groups) == 3
    # Layers whose thickness is only in the provenance's geometry (model-made cases) are
    # other flows, while a measured geometry entry (the base's z) does not split an ensemble.
    made = [DemCase(f"layer_h{h}_{z}", {"deck": "chute", "parameters": {"seed": 1},
                                        "geometry": {"theta": 24.0, "h": h, "z_base": z}})
            for h, z in ((4.0, 0.70), (4.0, 0.75), (6.0, 0.70))]
    assert sorted(len(g) for g in rz.ensembles(made).values()) == [1, 2]


def test_combined_error_covers_the_truth_as_a_one_sigma_does():
    """mean +- err must hold the truth 68 % of the time: draw 4000 ensembles of n = 4 and
    of n = 2 realizations (a realization spread of 5 %, block errors of 1 %); the coverage
    must lie in [0.66, 0.76] (3 binomial sigmas of 4000 below 68.3 %, and above it the
    block term's at most sqrt 2 conservatism; without the t factor n = 4 covers 60 %, n = 2
    50 %); the measured spread must recover 5 % on average within 10 % (the
    sqrt(max(., 0)) estimate's bias at n = 4)."""
    rng = np.random.default_rng(5)
    truth, spread, block = 2.0, 0.05, 0.01
    for n in (4, 2):
        covered, spreads = 0, []
        for _ in range(4000):
            values = truth * (1 + spread * rng.standard_normal(n)) + truth * block * rng.standard_normal(n)
            value = rz.combine(values, [truth * block] * n)
            covered += abs(value.mean - truth) <= value.err
            spreads.append(value.spread)
        assert 0.66 <= covered / 4000 <= 0.76, (n, covered)
        if n == 4:
            assert np.mean(spreads) == pytest.approx(spread, rel=0.1)


def test_spread_model_recovers_a_power_law_and_the_area_scaling():
    """Ensembles drawn from r = 0.06 (x/2)^-0.8 at 100 d^2 and its A^-1/2 at 400 d^2: the
    fitted exponent within 3 of its sigmas of 0.8, r0 within 3 sigmas of 0.06."""
    rng = np.random.default_rng(2)
    points = []
    for x in (1.5, 2.5, 4.0, 6.0, 2.0):
        for area in ((100.0, 400.0) if x == 2.0 else (100.0,)):
            r = 0.06 * (x / 2) ** -0.8 * (100 / area) ** 0.5
            n = 8
            sample = rng.standard_normal(n) * r
            points.append(rz.SpreadPoint(f"x{x}", x, area, n, float(sample.std(ddof=1)), 0.0))
    model = rz.fit_spread_model("u_surface", points)
    assert abs(model.a - 0.8) <= 3 * model.a_err
    assert abs(model.r0 - 0.06) <= 3 * model.r0_err
    assert model(2.0, 400.0) == pytest.approx(model(2.0) / 2)


def _metric(**fields):
    return {"family": "flow", "subject": "c", "quantity": "u_surface", "law": "local",
            "parameters": "calibrated", "held_out": False, "sigmas": 2.0, "allowance": 0.0, **fields}


def test_draws_leave_a_clear_verdict_decided_and_a_marginal_one_undecided():
    """Metrics far inside their tolerance pass in every draw (decided, predicts); metrics
    whose model sits on the tolerance's edge pass in about half the draws (undecided)."""
    clear = [_metric(subject=f"c{i}", dem=1.0, dem_err=0.01, model=1.0, model_err=0.0,
                     tolerance=0.1, passed=True) for i in range(6)]
    edge = [_metric(law="nonlocal", subject=f"c{i}", dem=1.0, dem_err=0.05, model=1.1, model_err=0.0,
                    tolerance=0.1, passed=True) for i in range(6)]
    result = un.verdict_probabilities(clear + edge, {}, 2 / 3, 1 / 3)
    assert result[("local", "calibrated", "flow")]["class"] == "predicts"
    assert result[("nonlocal", "calibrated", "flow")]["class"] == "undecided"


def test_convention_draws_count_each_convention_about_half_the_time():
    """Two conventions of one family: the primary passes, the alternative fails; the draws
    give the family 'predicts' and 'misses' about half the time each (2000 draws: 3 binomial
    sigmas = 3.4 %), so the verdict is undecided."""
    primary = [_metric(family="flowrule", subject=f"c{i}", dem=1.0, dem_err=0.001, model=1.0, tolerance=0.1,
                       passed=True, convention="mass") for i in range(4)]
    other = [_metric(family="flowrule", subject=f"c{i}", dem=1.0, dem_err=0.001, model=2.0, tolerance=0.1,
                     passed=False, convention="thickness", alternative=True) for i in range(4)]
    result = un.verdict_probabilities(primary + other, {}, 2 / 3, 1 / 3)[("local", "calibrated", "flowrule")]
    assert result["nominal"] == "predicts" and result["class"] == "undecided"
    assert result["shares"]["predicts"] == pytest.approx(0.5, abs=0.034)


def test_model_error_propagation_matches_the_covariance_of_a_linear_prediction():
    """For a prediction linear in the parameters, y = g . p, the sigma-point error must be
    sqrt(g C g) exactly (to round-off)."""
    covariance = np.array([[0.04, 0.01], [0.01, 0.09]])
    values, vectors = np.linalg.eigh(covariance)
    points = [(axis, sign, {"a": 1 + sign * np.sqrt(v) * vec[0], "b": 2 + sign * np.sqrt(v) * vec[1]})
              for axis, (v, vec) in enumerate(zip(values, vectors.T)) for sign in (1, -1)]
    g = np.array([3.0, -1.0])
    predictions = [g @ np.array([p["a"], p["b"]]) for _, _, p in points]
    assert un.model_errors(predictions, points) == pytest.approx(np.sqrt(g @ covariance @ g), rel=1e-12)
    assert un.model_errors(predictions[:-1] + [None], points) is None


def test_fit_p_value_flags_a_misfit_and_scales_errors_by_the_birge_ratio():
    """Points from the local law with 1 % noise but quoted errors of 0.5 %: chi2/dof near 4,
    p below 0.01 (a misfit), errors scaled by sqrt(chi2/dof); with honest errors the p-value
    is uniform: over 40 noise draws its mean is 0.5 within 3 sigmas (1/sqrt(12*40))."""
    rng = np.random.default_rng(4)
    I = np.geomspace(0.002, 0.8, 12)
    truth = 0.37 + (0.6 - 0.37) / (0.3 / I + 1)
    noisy = truth + 0.01 * rng.standard_normal(12)
    fit = fit_law("local", I, 0.02 * I, noisy, np.full(12, 0.005))
    assert fit.misfit and fit.p_value < 0.01
    assert fit.birge_ratio == pytest.approx(np.sqrt(fit.chi2 / fit.dof))
    assert fit.scaled_errors["mu_s"] == pytest.approx(fit.errors["mu_s"] * fit.birge_ratio)
    p_values = [fit_law("local", I, 0.02 * I, truth + 0.01 * rng.standard_normal(12), np.full(12, 0.01)).p_value
                for _ in range(40)]
    assert abs(np.mean(p_values) - 0.5) <= 3 / np.sqrt(12 * 40)
    assert stats.chi2.sf(fit.chi2, fit.dof) == pytest.approx(fit.p_value)
