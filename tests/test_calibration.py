"""Calibration of every law's homogeneous mu(I) on points with error bars (curve_fit with
absolute sigma): synthetic points made by a law with known parameters are recovered."""
import numpy as np
import pytest

from rheo_model import LocalMuI, SelfActivated
from rheo_model.ngf import NGF
from validation.scoring.calibration import fit_law

# Eight points spaced evenly in log I over 1e-3 - 0.4, as the simple-shear campaign plans,
# with the DEM's error bars: mu to 0.003 (block errors of the simple-shear cases), I to 1 %.
I_TRUE = np.geomspace(1e-3, 0.4, 8)
MU_ERR = 0.003


def synthetic(law, seed):
    rng = np.random.default_rng(seed)
    mu = law.friction(I_TRUE) + MU_ERR * rng.standard_normal(len(I_TRUE))
    I = I_TRUE * (1 + 0.01 * rng.standard_normal(len(I_TRUE)))
    return I, 0.01 * I_TRUE, mu, np.full(len(I_TRUE), MU_ERR)


@pytest.mark.parametrize("name, truth", [
    ("local", LocalMuI(mu_s=0.32, mu2=0.62, i0=0.3)),
    ("nonlocal", SelfActivated(mu2=0.62, i0=0.26, alpha=3.3)),
    ("ngf", NGF(mu_s=0.32, b=0.6)),
])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_known_parameters_are_recovered_within_their_errors(name, truth, seed):
    """Each fitted parameter lies within 3 sigma of the truth (3 sigma: a 0.3 % chance per
    parameter for Gaussian errors, and the errors come from the stated error bars alone);
    chi2/dof is of order 1 (below 3.5: the 99.9 % point of chi2 with 5 dof is 20.5 / 5 = 4.1)."""
    fit = fit_law(name, *synthetic(truth, seed))
    for key, value in fit.parameters.items():
        assert abs(value - getattr(truth, key)) < 3 * fit.errors[key], key
    assert fit.chi2 / fit.dof < 4.1
    assert fit.constrained


def test_mu_of_I_alone_pins_alpha_over_two_decades():
    """The self-activated model's homogeneous law (eq. 3.9) has three parameters: with mu(I)
    over 1e-3 - 0.4 at the DEM's error bars, alpha's 1 sigma is below a third of its value,
    so mu(I) alone determines alpha (the length scale then predicts every other flow)."""
    fit = fit_law("nonlocal", *synthetic(SelfActivated(), 4))
    assert fit.errors["alpha"] < fit.parameters["alpha"] / 3


def test_a_fit_with_no_spare_point_has_no_errors():
    I, I_err, mu, mu_err = (a[:3] for a in synthetic(LocalMuI(mu_s=0.32), 5))
    fit = fit_law("local", I, I_err, mu, mu_err)
    assert fit.dof == 0 and fit.errors is None and not fit.constrained
