"""P(arrest | h): the Firth-penalised logistic fit and its profile-likelihood interval,
checked against trials drawn from a known threshold (validation.scoring.arrest_probability)."""
import numpy as np
import pytest

from validation.campaigns.dem_case import DemCase
from validation.scoring import arrest_probability as ap


def _trials(h, arrested):
    return [ap.Trial(f"t{i}", 22.0, float(x), 10.0, i, ap.ARRESTED if a else ap.FLOWING, 100.0, "ensemble")
            for i, (x, a) in enumerate(zip(h, arrested))]


def _draw(rng, hstop, width, heights, per_height):
    h = np.repeat(heights, per_height)
    p_arrest = 1 / (1 + np.exp((h - hstop) / width))
    return _trials(h, rng.random(len(h)) < p_arrest)


def test_interval_covers_the_true_threshold_at_its_nominal_rate():
    """Coverage, the property an interval must have: over 150 synthetic ensembles drawn
    from hstop = 3 d, s = 0.15 d (5 thicknesses x 4 realizations, as the project's
    ensembles), the 68 % profile interval must hold the truth in 68 % of them and the 95 %
    one in 95 %. Tolerance: 3 binomial sigmas of 150 trials (11 % and 5.3 %); a fit whose
    interval were the bracket's half-width (the old tolerance) or the Wald one fails this
    when the outcomes separate."""
    rng = np.random.default_rng(7)
    covered = {"68%": 0, "95%": 0}
    n = 150
    for _ in range(n):
        fit = ap.fit_arrest(22.0, 10.0, _draw(rng, 3.0, 0.15, np.array([2.6, 2.8, 3.0, 3.2, 3.4]), 4))
        for level in covered:
            low, high = fit.intervals[level]
            covered[level] += low <= 3.0 <= high
    for level, rate in (("68%", 0.683), ("95%", 0.954)):
        assert abs(covered[level] / n - rate) <= 3 * np.sqrt(rate * (1 - rate) / n), (level, covered)


def test_separated_outcomes_give_a_finite_threshold_inside_the_gap():
    """Every arrest thinner than every flow (the usual few-trial case): plain maximum
    likelihood has no finite width; the penalised fit puts hstop between the thickest
    arrest and the thinnest flow, with a closed interval."""
    fit = ap.fit_arrest(22.0, 10.0, _trials([3.0, 3.25, 3.5, 3.75, 4.0, 3.5, 3.75],
                                            [True, True, True, False, False, True, False]))
    assert 3.5 < fit.hstop < 3.75
    assert fit.resolved and fit.intervals["95%"][0] < 3.5 and fit.intervals["95%"][1] > 3.75


def test_one_sided_outcomes_are_not_resolved():
    fit = ap.fit_arrest(20.0, 10.0, _trials([9.0, 11.0], [True, True]))
    assert fit.hstop is None and not fit.resolved and fit.error is None
    assert len(fit.draws(10, np.random.default_rng(0))) == 0


def test_draws_follow_the_profile_likelihood():
    """The draws' 16-84 % range must match the 68 % profile interval (a flat prior on
    hstop makes them the same, up to the profile's asymmetry and the grid: 0.05 d)."""
    rng = np.random.default_rng(3)
    fit = ap.fit_arrest(22.0, 10.0, _draw(rng, 3.0, 0.2, np.linspace(2.4, 3.6, 7), 6))
    draws = fit.draws(20000, np.random.default_rng(1))
    low, high = fit.intervals["68%"]
    assert np.percentile(draws, 16) == pytest.approx(low, abs=0.05)
    assert np.percentile(draws, 84) == pytest.approx(high, abs=0.05)


def _case(status, ke, steady=False):
    time = np.arange(len(ke), dtype=float)
    return DemCase("c", {"deck": "chute", "status": status, "steady": {"reached": steady}},
                   thermo={"time": time.tolist(), "ke": list(ke)})


def test_a_trial_still_decaying_at_its_end_is_undecided():
    """KE falling by 60 % over the last 100 time units (20 deg h = 13 fell 57 +- 18 %): not
    flowing; a noisy flat KE is flowing; an arrest is an arrest."""
    rng = np.random.default_rng(0)
    falling = np.exp(-np.arange(300) / 110.0) * (1 + 0.05 * rng.standard_normal(300))
    flat = 1 + 0.05 * rng.standard_normal(300)
    assert ap.trial_outcome(_case("finished", falling)) == ap.UNDECIDED
    assert ap.trial_outcome(_case("finished", flat)) == ap.FLOWING
    assert ap.trial_outcome(_case("arrested", falling)) == ap.ARRESTED


def test_judged_at_an_earlier_t_max_a_late_arrest_is_not_an_arrest():
    """A trial that arrested at t = 700 was still flowing at t = 500 (the t_max check)."""
    ke = np.concatenate([np.ones(700), np.zeros(10)])
    case = DemCase("c", {"deck": "chute", "status": "arrested", "steady": {"reached": False},
                         "arrest_times": {"elastic": 700.0}},
                   thermo={"time": np.arange(710.0).tolist(), "ke": ke.tolist()})
    assert ap.trial_outcome(case) == ap.ARRESTED
    assert ap.trial_outcome(case, t_max=500.0) == ap.FLOWING
    assert ap.trial_outcome(case, t_max=800.0) == ap.ARRESTED
