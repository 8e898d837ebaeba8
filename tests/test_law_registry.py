"""A law is one module: defining its class registers it (rheo_model.law.LAWS), and
calibration, the verdict and `rheo validate` read its facts (parameters with search
ranges, HOMOGENEOUS, FREE_LENGTH) from the class. A law from another package comes in
through its entry point (group rheo.laws) or `--law module:Class`."""
import importlib.util
import json
import sys
import textwrap

import numpy as np
import pytest

from rheo_cli.main import main
from rheo_model.law import LAWS
from validation.scoring.calibration import fit_law
from support.synthetic import MODEL_SIMPLE_SHEAR_I

TOY = '''
"""A toy local law, mu = mu_s + k I, in a module of its own."""
from dataclasses import asdict, dataclass

import numpy as np

from rheo_model.law import Law
from rheo_model.parameters import PHI, Parameter, check_parameters
from rheo_model.solvers import RestState, SteadyShearRate
from rheo_model.units import PHI_UNITS, shear_rate


@dataclass(frozen=True)
class Linear(Law):
    mu_s: float = 0.3
    k: float = 0.5
    phi: float = PHI_UNITS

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
        rate = shear_rate(self.inertial_number(domain.stress_ratio), domain.pressure, self.phi)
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


def _package(root, entry_points):
    """A package `toylaws` holding the toy law, 'installed' on a path: its dist-info
    declares `entry_points` (importlib.metadata reads it as pip would have written it)."""
    (root / "toylaws").mkdir(parents=True)
    (root / "toylaws" / "__init__.py").write_text(textwrap.dedent(TOY))
    info = root / "toylaws-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: toylaws\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(entry_points)
    return root


@pytest.fixture
def installed(tmp_path, monkeypatch):
    """Put a toylaws distribution with the given entry points on sys.path; afterwards
    unregister what it registered."""
    def install(entry_points="[rheo.laws]\nlinear = toylaws:Linear\n"):
        monkeypatch.syspath_prepend(str(_package(tmp_path / "site", entry_points)))
    yield install
    LAWS.pop("linear", None)
    sys.modules.pop("toylaws", None)


def test_defining_the_class_registers_it_and_calibration_reads_its_facts(toy_law):
    assert LAWS["linear"] is toy_law and list(LAWS)[:3] == ["local", "nonlocal", "ngf"]
    I = np.array(MODEL_SIMPLE_SHEAR_I)
    mu = 0.35 + 0.8 * I                       # the toy law's own form: the fit recovers it
    fit = fit_law("linear", I, 0.01 * I, mu, 0.003 + 0 * I)
    assert fit.parameters == pytest.approx({"mu_s": 0.35, "k": 0.8}, rel=1e-6)
    assert fit.dof == len(I) - 2 and fit.constrained


def _validate_scores_linear(runs, tmp_path, capsys, extra=()):
    out = tmp_path / "out"
    assert main(["validate", "--runs", str(runs), "--out", str(out), "--no-model-figures", "--json", *extra]) == 0
    capsys.readouterr()
    calibration = json.loads((out / "calibration.json").read_text())
    assert calibration["laws"]["linear"]["used"] is True
    metrics = json.loads((out / "results.json").read_text())["metrics"]
    mine = {m["parameters"] for m in metrics if m["law"] == "linear"}
    assert mine == {"paper", "calibrated"}
    assert "| linear-calibrated |" in (out / "report.md").read_text()


def test_a_toy_law_is_calibrated_and_scored_by_rheo_validate(toy_law, tmp_path, capsys, model_made_runs):
    _validate_scores_linear(model_made_runs, tmp_path, capsys)


def test_a_law_from_an_installed_package_is_scored_through_its_entry_point(installed, tmp_path, capsys,
                                                                         model_made_runs):
    installed()
    assert "linear" not in LAWS           # nothing imports toylaws: only the entry point does
    _validate_scores_linear(model_made_runs, tmp_path, capsys)
    assert LAWS["linear"].__module__ == "toylaws"


def test_a_law_named_on_the_command_line_is_calibrated(tmp_path, capsys, model_made_runs):
    path = tmp_path / "my_law.py"
    path.write_text(textwrap.dedent(TOY))
    bulks = sorted(str(p) for p in model_made_runs.iterdir() if p.name.startswith("simple"))
    try:
        assert main(["calibrate", "--law", f"{path}:Linear", *bulks]) == 0
    finally:
        LAWS.pop("linear", None)
        sys.modules.pop("rheo_law_my_law", None)
    assert "\nlinear: mu_s = " in capsys.readouterr().out


def test_a_broken_plugin_is_reported_and_skipped(installed, capsys):
    installed("[rheo.laws]\nbroken = toylaws:NoSuchClass\n")
    assert main(["model", "mu-s", "--rheology", "local"]) == 0
    err = capsys.readouterr().err
    assert "rheo: warning: law 'broken' (toylaws:NoSuchClass, entry point rheo.laws) not loaded" in err


def test_a_law_may_not_take_a_built_in_name(tmp_path, capsys):
    path = tmp_path / "clash.py"
    path.write_text(textwrap.dedent(TOY).replace('name = "linear"', 'name = "local"'))
    try:
        assert main(["calibrate", "--law", f"{path}:Linear", "x"]) == 2
    finally:
        sys.modules.pop("rheo_law_clash", None)
    assert "law name 'local' of rheo_law_clash.Linear is taken by rheo_model.rheologies.LocalMuI" in capsys.readouterr().err
    assert LAWS["local"].__module__ == "rheo_model.rheologies"


def test_every_registered_law_declares_what_calibration_needs():
    # calibration.LAWS and verdict.FREE_LENGTH are gone: the class is the only place
    for name, cls in LAWS.items():
        assert cls.name == name and cls.HOMOGENEOUS
        for parameter in cls.HOMOGENEOUS + ((cls.FREE_LENGTH,) if cls.FREE_LENGTH else ()):
            low, high = cls.search_range(parameter)
            assert cls.parameter(parameter).contains(low) and low < cls.default(parameter) < high


def test_the_readme_example_is_the_tested_toy_law():
    """README's "Score your own rheology in 20 lines" shows TOY: the same code, comments and
    the module docstring aside (a drift between them would document an untested law)."""
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    section = readme.split("## Score your own rheology in 20 lines", 1)[1].split("\n## ", 1)[0]
    (example,) = re.findall(r"```python\n(.*?)```", section, re.S)

    def code(text):
        lines = [re.sub(r"\s+#.*$", "", line).rstrip() for line in text.splitlines()]
        return [line for line in lines if line and not line.startswith('"""')]
    assert code(example) == code(TOY)


@pytest.mark.parametrize("body, status, message", [
    ("x = (\n", 2, "importing {path} failed: SyntaxError"),
    ("raise RuntimeError('boom')\n", 2, "importing {path} failed: RuntimeError: boom"),
    # was 'a required package is not installed: no_such_package_here', without the --law it came from
    ("import no_such_package_here\n", 4, ":Linear: {path} imports a package that is not installed: no_such_package_here"),
])
def test_a_law_file_that_fails_to_import_is_one_line(tmp_path, capsys, body, status, message):
    # the user's module is bad input (2), or needs a package that is not there (4): never
    # an internal error; a failed import leaves nothing registered or cached
    path = tmp_path / "broken_law.py"
    path.write_text(body)
    assert main(["calibrate", "--law", f"{path}:Linear", "x"]) == status
    err = capsys.readouterr().err
    assert err.startswith("rheo: error: ") and err.count("\n") == 1
    assert message.format(path=path) in err
    assert "rheo_law_broken_law" not in sys.modules


def test_a_law_file_imports_a_module_beside_it(tmp_path, capsys):
    # as a script would: its folder is searched (last, and only while it is imported), so a
    # helper beside it is no "required package is not installed" (exit 4); here the class
    # is missing: bad input (2) naming --law
    (tmp_path / "law_helper_beside.py").write_text("SLOPE = 1.0\n")
    path = tmp_path / "law_with_helper.py"
    path.write_text("import law_helper_beside\n")
    before = list(sys.path)
    assert main(["calibrate", "--law", f"{path}:NoSuch", "x"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--law {path}:NoSuch: {path} has no class NoSuch" in err, err
    assert sys.path == before
