"""A test family from another package, end to end: a tiny package of a user's own (its own
pyproject.toml declaring the family in the entry-point group ``rheo.families``, and plate
shear data at P0 = 50 rho g d in a folder of its own, a case kind the harness does not
know) is installed with pip into a throw-away venv, and `rheo validate` run by that venv's
Python must score every law on it, with both parameter sets, in results.json, the
leaderboard and the report. Nothing imports the package but the entry point."""
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FAMILY = "plate_p50"

MODULE = '''
"""Plate shear under gravity at P0 = 50 rho g d: the band width measured by a user, read
from this package's data/ folder (one JSON record per run: u_plate, band_width and its
1 sigma error, d and sqrt(g d))."""
import json
from pathlib import Path

from rheo_model.steady_flow import solve_plate_speed
from validation.scoring.families import Family
from validation.scoring.metrics import Metric, within

P0 = 50.0


class PlateShearP50(Family):
    name = "plate_p50"
    title = "plate shear at P0 = 50 (a user's data)"
    headline = ("band_width", "band width")

    def cases(self, dataset):
        return [json.loads(p.read_text()) for p in sorted((Path(__file__).parent / "data").glob("*.json"))]

    def score(self, cases, rheologies, scoring):
        metrics, rows = [], []
        for run in cases:
            row = {"run": run["name"], "models": {}}
            for law, rheology in rheologies.items():
                try:
                    width = solve_plate_speed(P0, run["u_plate"], rheology, density=scoring.density()).band_width
                except ValueError:
                    width = None
                row["models"][law] = width
                tolerance = 2 * run["band_width_err"] + 0.5
                metrics.append(Metric(self.name, run["name"], "band_width", law, run["band_width"],
                                      run["band_width_err"], width, tolerance,
                                      within(run["band_width"], width, tolerance),
                                      "2 sigma of the measured width + half a bin each side"))
            rows.append(row)
        return metrics, {"runs": rows}

    def section(self, data, figures):
        return ["## Plate shear at P0 = 50 (plug-in)", ""] + [
            f"- {row['run']}: " + ", ".join(f"{law} {width}" for law, width in row["models"].items())
            for row in data["runs"]] + [""]
'''

PYPROJECT = f'''
[build-system]
requires = ["setuptools>=64"]
build-backend = "setuptools.build_meta"

[project]
name = "plate-p50-family"
version = "0.1"

[project.entry-points."rheo.families"]
{FAMILY} = "{FAMILY}:PlateShearP50"

[tool.setuptools]
packages = ["{FAMILY}"]
'''


@pytest.fixture(scope="module")
def venv_python(tmp_path_factory):
    """A venv of its own with the user's package installed by pip (editable, no deps), the
    harness (this work tree) and its dependencies (this interpreter's site-packages) seen
    through a .pth file, so that nothing is downloaded or rebuilt."""
    base = tmp_path_factory.mktemp("plugin")
    package = base / "plate_p50_family"
    (package / FAMILY / "data").mkdir(parents=True)
    (package / "pyproject.toml").write_text(textwrap.dedent(PYPROJECT))
    (package / FAMILY / "__init__.py").write_text(textwrap.dedent(MODULE))
    for name, u_plate, width in (("p50_u0.5", 0.5, 6.2), ("p50_u1", 1.0, 6.8)):
        (package / FAMILY / "data" / f"{name}.json").write_text(json.dumps(
            {"name": name, "u_plate": u_plate, "band_width": width, "band_width_err": 0.3}))
    venv = base / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          check=True, capture_output=True, text=True).stdout.strip()
    here = [p for p in sys.path if p.endswith("site-packages")]
    Path(site, "harness.pth").write_text("\n".join([str(ROOT)] + here) + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet", "--no-deps",
                    "--no-build-isolation", "--no-index", "-e", str(package)], check=True)
    return python


def test_an_installed_family_is_scored_for_every_law(venv_python, model_made_runs, tmp_path):
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}   # this work tree, not an installed harness
    done = subprocess.run([str(venv_python), "-m", "rheo_cli.main", "validate", "--runs", str(model_made_runs),
                           "--out", str(out), "--no-model-figures", "--json"],
                          capture_output=True, text=True, env=env, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    from rheo_model.law import LAWS

    results = json.loads((out / "results.json").read_text())
    mine = [m for m in results["metrics"] if m["family"] == FAMILY]
    scored = {(m["law"], m["parameters"]) for m in mine}
    parameters = {m["parameters"] for m in results["metrics"]}
    assert parameters == {"paper", "calibrated"}
    assert scored == {(law, p) for law in LAWS for p in parameters}          # every law, both sets
    assert len(mine) == 2 * len(scored)                                      # both of its runs
    assert all(m["dem"] in (6.2, 6.8) and m["reason"] for m in mine)
    summary = results["summary"]
    assert all(FAMILY in summary[p][law] for law in LAWS for p in parameters)
    board = (out / "leaderboard.md").read_text()
    assert f"| {FAMILY}: passed/scored, chi2/dof |" in board.splitlines()[2]
    report = (out / "report.md").read_text()
    assert "plate shear at P0 = 50 (a user's data)" in report                # its verdict column
    assert "## Plate shear at P0 = 50 (plug-in)" in report                   # its section
    assert f"| {FAMILY}/p50_u1/band_width | ngf | calibrated |" in report    # its metrics


def test_a_broken_family_plugin_is_one_error_line(venv_python, model_made_runs, tmp_path):
    # The package's module is broken after installation (editable: the source is the
    # installed code): rheo validate refuses with one line naming the entry point, exit 2.
    package = Path(subprocess.run([str(venv_python), "-c", f"import {FAMILY}; print({FAMILY}.__file__)"],
                                  capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)},
                                  check=True).stdout.strip())
    source = package.read_text()
    try:
        package.write_text(source + "\nraise RuntimeError('a bug of the plug-in')\n")
        done = subprocess.run([str(venv_python), "-m", "rheo_cli.main", "validate", "--runs", str(model_made_runs),
                               "--out", str(tmp_path / "out"), "--no-model-figures"],
                              capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    finally:
        package.write_text(source)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert lines[-1].startswith(f"rheo: error: family plug-in '{FAMILY}' ({FAMILY}:PlateShearP50, "
                                "entry point rheo.families) failed to load: RuntimeError: a bug of the plug-in")
    assert "Traceback" not in done.stderr
