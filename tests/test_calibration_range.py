"""The calibration over a range of I (calibration.Calibration.within) and the verdict's
dependence on it (validation/scoring/calibration_range.py), on synthetic ladders whose
truth is known: a local mu(I) law above I = 0.09 with a creep branch below it, which no
single law of the form fits over the whole ladder."""
import numpy as np
import pytest

from rheo_model import LocalMuI
from validation.scoring import calibration_range
from validation.scoring.calibration import Calibration, fit_every_law

TRUTH = LocalMuI(mu_s=0.32, mu2=0.62, i0=0.3)
LADDER = np.array([0.001, 0.0019, 0.0037, 0.0071, 0.0141, 0.0257, 0.0505, 0.0969, 0.1847, 0.3345,
                   0.5785, 0.7499])     # the committed ladder's I: 5 points above CREEP_FROM
MU_ERR = 0.003                          # the simple-shear cases' block errors
CREEP_FROM = 0.09


def ladder(seed=1):
    """A Calibration of every law on 12 points: the local law TRUTH above CREEP_FROM and
    0.03 log10(CREEP_FROM/I) above it below (10 MU_ERR per decade: a creep branch), mu to
    MU_ERR and I to 1 %, phi falling linearly in log I."""
    rng = np.random.default_rng(seed)
    creep = 0.03 * np.log10(np.maximum(CREEP_FROM / LADDER, 1.0))
    mu = TRUTH.friction(LADDER) + creep + MU_ERR * rng.standard_normal(len(LADDER))
    points = [{"I": float(i), "I_err": 0.01 * float(i), "mu": float(m), "mu_err": MU_ERR,
               "phi": 0.6 - 0.02 * np.log10(i / 1e-3), "phi_err": 0.001, "run": f"I{i:.3g}"}
              for i, m in zip(LADDER, mu)]
    fits, flags = fit_every_law(points)
    return Calibration(points, fits, [p["run"] for p in points], {}, flags)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_range_s_fit_recovers_the_law_its_range_follows_where_the_ladder_s_misfits(seed):
    """Over the whole ladder the local form cannot follow the creep branch: p < 0.01 (the
    branch is 10 error bars per decade over two decades). Over I >= CREEP_FROM it is the
    truth: each parameter within 3 sigma of TRUTH (a 0.3 % chance per parameter for
    Gaussian errors; over seeds 1-40, one fit has a parameter at 3.1 sigma: 5 points for 3
    parameters, the linearised errors are about right) and no misfit. The density is measured, not fitted: the same at any
    stress ratio whatever the range."""
    whole = ladder(seed)
    assert whole.fits["local"].misfit
    narrow = whole.within((CREEP_FROM, 1.0))
    fit = narrow.fits["local"]
    assert len(narrow.fitted_points) == int(np.sum(LADDER >= CREEP_FROM)) and not fit.misfit
    for name in ("mu_s", "mu2", "i0"):
        assert abs(fit.parameters[name] - getattr(TRUTH, name)) < 3 * fit.errors[name], name
    assert narrow.fitted_on == [p["run"] for p in whole.points if p["I"] >= CREEP_FROM]
    for mu in (None, 0.35, 0.5):
        assert narrow.density(mu) == whole.density(mu)


def test_a_range_with_too_few_points_is_refused_in_one_line():
    with pytest.raises(ValueError, match=r"^2 point\(s\) to fit: at least 4 are needed"):
        ladder().within((0.5, 1.0))


def test_the_tests_range_encloses_every_bulk_with_the_nearest_ladder_points():
    """Bulks at I = 0.12 +- 0.01 and 0.62 +- 0.02 (the committed chutes' span): the range's
    ends are ladder points, hold every bulk's I +- I_err, and the next ladder point inward
    at either end lies inside the bulks' span (so no tighter ladder range encloses them)."""
    points = ladder().points
    bulks = [{"I": 0.12, "I_err": 0.01}, {"I": 0.3, "I_err": 0.01}, {"I": 0.62, "I_err": 0.02}]
    low, high = calibration_range.tests_i_range(points, bulks)
    assert low in LADDER and high in LADDER and low <= 0.11 and high >= 0.64
    inside = LADDER[(LADDER > low) & (LADDER < high)]
    assert inside[0] > 0.11 and inside[-1] < 0.64
    assert calibration_range.tests_i_range(points, []) is None


def verdict(law, cls, share):
    shares = {"predicts": 0.0, "in part": 0.0, "misses": 0.0}
    shares[cls if cls != "undecided" else "in part"] = share
    return {"law": law, "parameters": "calibrated", "family": "flow", "nominal": "predicts", "class": cls,
            "decided": cls != "undecided", "shares": shares}


def test_the_section_counts_the_verdicts_that_change_with_the_range():
    whole = ladder()
    narrow = whole.within((CREEP_FROM, 1.0))
    records = [calibration_range.range_record(calibration_range.WHOLE, whole,
                                              [verdict("local", "predicts", 0.97), verdict("nonlocal", "predicts", 0.9)]),
               calibration_range.range_record(calibration_range.TESTS, narrow,
                                              [verdict("local", "predicts", 0.95), verdict("nonlocal", "undecided", 0.6)])]
    lines = calibration_range.range_lines(records)
    assert "| nonlocal-calibrated | flow | predicts (90 %) | undecided (in part 60 %) |" in lines
    assert "**1 of 2 calibrated verdicts change with the calibration's range.**" in lines
    assert any(line.startswith("- tests' range (I = 0.09-1, 5 points): local χ²/dof") for line in lines)
    refused = calibration_range.range_lines(records[:1] + [{"range": calibration_range.TESTS, "i_range": (0.5, 1.0),
                                                           "why": "2 point(s) to fit: at least 4 are needed"}])
    assert any("not calibrated, 2 point(s) to fit" in line for line in refused)
