"""A law is one module: defining its class registers it (rheo_model.law.LAWS), and
calibration, the verdict and `rheo validate` read its facts (parameters with search
ranges, HOMOGENEOUS, FREE_LENGTH) from the class."""
import importlib.util
import json
import textwrap

import numpy as np
import pytest

from rheo_cli.main import main
from rheo_model import SelfActivated
from rheo_model.law import LAWS
from validation.calibration import fit_law
from validation.synthetic import MODEL_SIMPLE_SHEAR_I, write_model_made_runs

TOY = '''
"""A toy local law, mu = mu_s + k I, in a module of its own."""
from dataclasses import asdict, dataclass

import numpy as np

from rheo_model.law import Law
from rheo_model.parameters import PHI, Parameter, check_parameters
from rheo_model.solvers import RestState, SteadyShearRate


@dataclass(frozen=True)
class Linear(Law):
    mu_s: float = 0.3
    k: float = 0.5
    phi: float = 0.6

    name = "linear"
    PARAMETERS = (Parameter("mu_s", "static friction", low=0.0, search=(0.05, 1.0)),
                  Parameter("k", "slope of mu(I)", low=0.0, search=(1e-3, 10.0)), PHI)
    HOMOGENEOUS = ("mu_s", "k")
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
        rate = self.inertial_number(domain.stress_ratio) * np.sqrt(self.phi * domain.pressure)
        return SteadyShearRate(rate, bool(np.any(rate > 0)), 0.0, 0, rate)

    def rest_state(self, domain):
        return RestState(domain.max_stress_ratio, self.mu_s, np.clip(domain.stress_ratio - self.mu_s, 0.0, None))
'''


@pytest.fixture
def toy_law(tmp_path):
    """The toy law's module, imported from a temporary file (registering the law), and
    unregistered afterwards."""
    path = tmp_path / "toy_law.py"
    path.write_text(textwrap.dedent(TOY))
    spec = importlib.util.spec_from_file_location("toy_law", path)
    module = importlib.util.module_from_spec(spec)
    assert "linear" not in LAWS
    spec.loader.exec_module(module)
    yield module.Linear
    LAWS.pop("linear", None)


def test_defining_the_class_registers_it_and_calibration_reads_its_facts(toy_law):
    assert LAWS["linear"] is toy_law and list(LAWS)[:3] == ["local", "nonlocal", "ngf"]
    I = np.array(MODEL_SIMPLE_SHEAR_I)
    mu = 0.35 + 0.8 * I                       # the toy law's own form: the fit recovers it
    fit = fit_law("linear", I, 0.01 * I, mu, 0.003 + 0 * I)
    assert fit.parameters == pytest.approx({"mu_s": 0.35, "k": 0.8}, rel=1e-6)
    assert fit.dof == len(I) - 2 and fit.constrained


def test_a_toy_law_is_calibrated_and_scored_by_rheo_validate(toy_law, tmp_path, capsys):
    runs = write_model_made_runs(tmp_path / "runs", SelfActivated())
    out = tmp_path / "out"
    assert main(["validate", "--runs", str(runs), "--out", str(out), "--no-model-figures", "--json"]) == 0
    capsys.readouterr()
    calibration = json.loads((out / "calibration.json").read_text())
    assert calibration["laws"]["linear"]["used"] is True
    metrics = json.loads((out / "results.json").read_text())["metrics"]
    mine = {m["parameters"] for m in metrics if m["law"] == "linear"}
    assert mine == {"paper", "calibrated"}
    assert "| linear, calibrated |" in (out / "report.md").read_text()


def test_every_registered_law_declares_what_calibration_needs():
    # calibration.LAWS and verdict.FREE_LENGTH are gone: the class is the only place
    for name, cls in LAWS.items():
        assert cls.name == name and cls.HOMOGENEOUS
        for parameter in cls.HOMOGENEOUS + ((cls.FREE_LENGTH,) if cls.FREE_LENGTH else ()):
            low, high = cls.search_range(parameter)
            assert cls.parameter(parameter).contains(low) and low < cls.default(parameter) < high
