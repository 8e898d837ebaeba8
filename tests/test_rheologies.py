"""Homogeneous friction laws (eq. 3.9 of the self-activated model, the local μ(I)) and the
registry of laws that the thresholds and the CLI loop over."""
import json
from dataclasses import asdict, dataclass

import numpy as np
import pytest
from scipy.integrate import quad

from rheo_cli.main import main
from rheo_model import LAWS, InclinedPlane, LocalMuI, PlaneShear, SelfActivated, solve
from rheo_model.grid import Grid
from rheo_model.kernel import self_activated_kernel
from rheo_model.kernel import steady_shear_rate as self_activated_steady_shear_rate
from rheo_model.parameters import PHI, Parameter, check_parameters
from rheo_model.solvers import RestState, SteadyShearRate
from rheo_model.thresholds import critical_friction, stopping_height


def test_mu_s_matches_paper():
    # The paper quotes μs = 0.34 for μ2 = 0.62, I0 = 0.26, α = 3.3, to two decimals:
    # so the root must round to 0.34, i.e. lie within 0.005.
    assert SelfActivated().mu_s == pytest.approx(0.34, abs=0.005)


def test_mu_s_is_where_homogeneous_eq_3_8_balances():
    # Independent of eq. 3.9's closed form: at μs, the infinite-medium integral of the
    # kernel of eq. 3.8 (uniform P) equals 1, the rest-state balance. quad is accurate
    # to ~1e-10 on this Gaussian integrand.
    r = SelfActivated()
    kernel = lambda x, mu: np.exp(-(r.mu2 - mu) * (1 + r.alpha * x * x)) - np.exp(-(r.mu2 + mu) * (1 + r.alpha * x * x))
    total, _ = quad(kernel, -np.inf, np.inf, args=(r.mu_s,))
    assert total == pytest.approx(1.0, abs=1e-8)


def test_friction_rises_from_mu_s_to_mu2():
    r = SelfActivated()
    I = np.logspace(-5, 3, 40)
    assert np.all(np.diff(r.friction(I)) > 0)


def test_friction_leaves_mu_s_with_the_slope_of_eq_3_9():
    # The reference is eq. 3.9 differentiated by hand at μs, x± = μ2 ∓ μs:
    # dI/dμ = I0 √(π/α) [e^{−x−}/√x− (1 + 1/2x−) + e^{−x+}/√x+ (1 + 1/2x+)].
    # friction() inverts eq. 3.9 by brentq: (μ − μs)/I must reach 1/(dI/dμ) with an O(I)
    # error (measured −1.8 I), so the deviation falls tenfold per decade of I (within
    # 5 %; brentq's 1e-14 in μ is 1e-9 of μ − μs at I = 1e-4).
    r = SelfActivated()
    lo, hi = r.mu2 - r.mu_s, r.mu2 + r.mu_s
    slope = r.i0 * np.sqrt(np.pi / r.alpha) * (np.exp(-lo) / np.sqrt(lo) * (1 + 0.5 / lo)
                                               + np.exp(-hi) / np.sqrt(hi) * (1 + 0.5 / hi))
    I = np.array([1e-3, 1e-4])
    deviation = (r.friction(I) - r.mu_s) * slope / I - 1
    assert abs(deviation[0]) < 5e-3
    assert deviation[0] / deviation[1] == pytest.approx(10.0, rel=0.05)


def test_friction_approaches_mu2_as_the_asymptote_of_eq_3_9():
    # At large I, x = μ2 − μ → 0 in eq. 3.9: I/I0 + 1 + E = √(π/α) e^{−x}/√x with
    # E = √(π/α) e^{−2μ2}/√(2μ2), so x = (π/α)(I0/I)² [1 − 2(1 + E) I0/I + O((I0/I)²)].
    # The relative deviation from (π/α)(I0/I)², over I0/I, must be −2(1 + E) within 1 %
    # (the next order is ~I0/I: 0.3 % at I = 100, 0.03 % at 1000; brentq's 1e-14 in μ
    # is 2e-7 of x there).
    r = SelfActivated()
    E = np.sqrt(np.pi / r.alpha) * np.exp(-2 * r.mu2) / np.sqrt(2 * r.mu2)
    for I in (100.0, 1000.0):
        x = r.mu2 - r.friction(I)
        deviation = x / (np.pi / r.alpha * (r.i0 / I) ** 2) - 1
        assert deviation / (r.i0 / I) == pytest.approx(-2 * (1 + E), rel=0.01)


def test_friction_inverts_eq_3_9():
    r = SelfActivated(mu2=0.7, i0=0.3, alpha=2.0)
    I = np.array([1e-3, 0.05, 0.4, 2.0])
    # brentq is run to xtol 1e-14 in μ; the round trip in I is then accurate to ~1e-10.
    assert r.inertial_number(r.friction(I)) == pytest.approx(I, rel=1e-8)


def test_discrete_kernel_reproduces_eq_3_9_in_the_bulk():
    # Row sum of the discretised kernel far from the ends of a long uniform layer equals
    # the bracket of eq. 3.9 (1 + I/I0): the midpoint rule on a Gaussian decaying over
    # ~1 d is accurate to far better than 1e-8 at 8 points per d.
    r = SelfActivated()
    mu = 0.45
    grid = Grid.with_resolution(40.0, 8)
    pressure = np.full(grid.n, 3.0)
    K = self_activated_kernel(r, grid, pressure, mu * pressure)
    middle = grid.n // 2
    assert K[middle].sum() == pytest.approx(1 + r.inertial_number(mu) / r.i0, rel=1e-8)


def test_local_law_and_its_inverse():
    law = LocalMuI(mu_s=0.38, mu2=0.64, i0=0.279)
    assert law.friction(0.279) == pytest.approx(0.51)  # half-way at I = I0, exactly
    assert law.inertial_number([0.3, 0.38]) == pytest.approx([0.0, 0.0])
    assert law.inertial_number(law.friction(0.1)) == pytest.approx(0.1, rel=1e-12)


@pytest.mark.parametrize("mu", [0.4, 0.45, 0.55])
def test_homogeneous_plane_shear_is_the_bulk_of_a_long_layer(mu):
    # PlaneShear uses eq. 3.9's closed form; the reference is eq. 3.8 itself, solved on a
    # 40 d layer of uniform P and τ: away from the ends (where the integral is cut) γ̇ is
    # the homogeneous one. The end effect decays exponentially (1.5e-3 at the middle of
    # 20 d, 2e-6 at the middle of 40 d, measured), the solve stops at 1e-10 and the
    # midpoint rule on the ~1 d Gaussian is exact to < 1e-8: 2e-5 bounds them.
    r = SelfActivated()
    flow = solve(PlaneShear(pressure=4.0, mu=mu))
    grid = Grid.with_resolution(40.0, 8)
    pressure = np.full(grid.n, 4.0)
    layer = self_activated_steady_shear_rate(r, grid, pressure, mu * pressure)
    assert flow.flowing and layer.flowing
    assert flow.gamma_dot == pytest.approx(layer.gamma_dot[grid.n // 2], rel=2e-5)


def test_no_homogeneous_flow_below_mu_s():
    assert not solve(PlaneShear(pressure=4.0, mu=0.3)).flowing


@pytest.mark.parametrize("kwargs, name", [
    ({"alpha": 0.0}, "alpha"), ({"i0": -1.0}, "i0"), ({"mu2": 0.0}, "mu2"), ({"phi": 1.5}, "phi")])
def test_bad_nonlocal_parameters(kwargs, name):
    with pytest.raises(ValueError, match=name):
        SelfActivated(**kwargs)


def test_bad_local_parameters():
    with pytest.raises(ValueError, match="mu_s"):
        LocalMuI(mu_s=0.7, mu2=0.6)


@dataclass(frozen=True)
class ToyLaw:
    """A fourth law in one class: μ = μs + kI pointwise, no spatial coupling."""

    mu_s: float = 0.4
    k: float = 2.0
    phi: float = 0.6

    name = "toy"
    PARAMETERS = (Parameter("mu_s", "static friction", low=0.0), Parameter("k", "slope of mu(I)", low=0.0), PHI)
    stress_ratio_limit = np.inf

    def __post_init__(self):
        check_parameters(self)

    def friction(self, inertial_number):
        return self.mu_s + self.k * np.asarray(inertial_number, dtype=float)

    def inertial_number(self, mu):
        return np.clip(np.abs(np.asarray(mu, dtype=float)) - self.mu_s, 0.0, None) / self.k

    def parameters(self):
        return {"rheology": self.name, **asdict(self)}

    def steady_shear_rate(self, domain, rtol=None):
        gamma_dot = self.inertial_number(domain.stress_ratio) * np.sqrt(self.phi * domain.pressure)
        return SteadyShearRate(gamma_dot, bool(np.any(gamma_dot > 0)), 0.0, 0, gamma_dot)

    def rest_state(self, domain):
        return RestState(domain.max_stress_ratio, self.mu_s, np.clip(domain.stress_ratio - self.mu_s, 0.0, None))


def test_a_registered_toy_law_works_everywhere(monkeypatch, capsys):
    # One class and one registry entry: solve, thresholds and the CLI (options built from
    # its PARAMETERS, other laws' options refused) need nothing else.
    monkeypatch.setitem(LAWS, "toy", ToyLaw)
    law = ToyLaw(k=1.5)
    flow = solve(InclinedPlane(24.0, 10.0), law)
    assert flow.inertial_number == pytest.approx((np.tan(np.radians(24.0)) - 0.4) / 1.5, rel=1e-12)
    assert list(stopping_height([20.0, 24.0], law).hstop) == [np.inf, 0.0]
    assert critical_friction(20.0, law) == 0.4
    assert main(["model", "incline", "--rheology", "toy", "--k", "1.5", "--theta", "24", "--h", "10", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["parameters"]["k"] == 1.5 and data["u_surface"] == pytest.approx(flow.u_surface)
    assert main(["model", "mu-s", "--rheology", "toy", "--alpha", "3"]) == 2
    assert "--alpha does not apply to --rheology toy" in capsys.readouterr().err
    with pytest.raises(ValueError, match="k must be > 0"):
        ToyLaw(k=0.0)


def test_every_law_declares_its_fields():
    # The CLI and calibration read the parameters from PARAMETERS: they must be exactly
    # the dataclass fields, and each law's registry key must be its name.
    from dataclasses import fields
    for key, law in LAWS.items():
        assert law.name == key
        assert [p.name for p in law.PARAMETERS] == [f.name for f in fields(law)]


@pytest.mark.parametrize("args, words", [
    (["friction", "--I", "0.1", "--i0", "1e-300"], "I = 0.1 is beyond the largest inertial number eq. 3.9 reaches"),
    (["mu-s", "--alpha", "1e300"], "eq. 3.9 gives no flow below mu2"),
])
def test_parameters_that_leave_eq_3_9_without_a_root_get_one_line(args, words, capsys):
    # a bracket without a sign change was a bare scipy message ("f(a) and f(b) must have
    # different signs") reported as an internal error
    from rheo_cli.main import main
    assert main(["model", *args]) == 2
    err = capsys.readouterr().err
    assert words in err and "f(a)" not in err and err.count("\n") == 1
