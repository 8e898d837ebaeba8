"""The tidy long table (`rheo data export`, issue 33): its numbers are the dataset's, read
back with the csv module and compared with the case files and with the bisections' own
table (hstop_bisection.json, written by another module); frictionless validates it against
its Table Schema; the README's pandas example runs on it in a Python that cannot import
this project."""
import csv
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from rheo_cli.main import main
from validation.campaigns.dataset import DATA_DIR

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """(path, rows) of the committed dataset's table, exported once."""
    out = tmp_path_factory.mktemp("export") / "dem_table.csv"
    assert main(["data", "export", str(DATA_DIR), "--to", str(out)]) == 0
    with open(out, newline="") as f:
        return out, list(csv.DictReader(f))


def number(cell):
    return None if cell == "" else float(cell)


def test_profile_and_bulk_numbers_are_the_datasets(exported):
    _, rows = exported
    for path in sorted(DATA_DIR.glob("*/profile.json")):
        profile = json.loads(path.read_text())
        mine = [r for r in rows if r["case"] == path.parent.name and r["quantity"] == "profile_u"]
        assert [(number(r["z"]), number(r["value"]), number(r["error"])) for r in mine] == list(
            zip(profile["z"], profile["u"], profile["u_err"])), path
    for path in sorted(DATA_DIR.glob("*/bulk.json")):
        bulk = json.loads(path.read_text())
        mine = {r["quantity"]: (number(r["value"]), number(r["error"])) for r in rows if r["case"] == path.parent.name}
        assert {q: mine[f"bulk_{q}"] for q in ("I", "mu", "phi", "pressure")} == {
            q: (bulk[q], bulk[f"{q}_err"]) for q in ("I", "mu", "phi", "pressure")}, path


def test_trials_agree_with_the_bisection_table(exported):
    """Every trial of hstop_bisection.json is in the table with its outcome and arrest
    time (the table's come from the trials' provenance, the bisection table's from
    validation.campaigns.bisection)."""
    _, rows = exported
    table = json.loads((DATA_DIR / "hstop_bisection.json").read_text())
    trials = [(a, t) for a in table["angles"] for t in a["trials"]]
    assert trials
    for angle, trial in trials:
        mine = {r["quantity"]: r for r in rows if r["case"] == trial["name"]}
        assert mine["trial_outcome"]["text"] == trial["outcome"]
        assert number(mine["trial_arrest_time"]["value"]) == trial["arrest_time"]
        assert number(mine["trial_t_max"]["value"]) == angle["t_max"]
        assert (number(mine["trial_outcome"]["theta"]), number(mine["trial_outcome"]["h"])) == (angle["theta"], trial["h"])


def test_frictionless_validates_the_table_against_its_schema(exported):
    import frictionless

    out, rows = exported
    schema = json.loads(Path(f"{out}.schema.json").read_text())
    report = frictionless.Resource(path=out.name, basepath=str(out.parent), schema=frictionless.Schema.from_descriptor(schema)).validate()
    assert report.valid, report.flatten(["rowNumber", "fieldName", "message"])[:5]
    assert len(rows) > 1000 and {r["quantity"] for r in rows} >= {"profile_u", "bulk_mu", "trial_outcome", "shear_band_width"}


def test_the_readme_pandas_example_runs_without_this_project(exported, tmp_path):
    out, _ = exported
    code = re.search(r"<!-- pandas example.*?```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S).group(1)
    assert len(code.splitlines()) <= 20
    (tmp_path / "dem_table.csv").write_bytes(out.read_bytes())
    guard = "import sys; sys.modules['rheo_model'] = sys.modules['validation'] = sys.modules['rheo_cli'] = None\n"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run([sys.executable, "-c", guard + code], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "mu_of_I.png").stat().st_size > 1000 and "simple_p17.45_I1 " in done.stdout


def test_list_names_every_case_with_what_scores_it(capsys):
    assert main(["data", "list", "--json"]) == 0
    cases = json.loads(capsys.readouterr().out)["cases"]
    assert sorted(c["name"] for c in cases) == sorted(p.parent.name for p in DATA_DIR.glob("*/provenance.json"))
    kinds = {c["name"]: (c["kind"], c["scored_by"]) for c in cases}
    assert kinds["simple_p17.45_I1"] == ("simple_shear", ["calibration"])
    assert kinds["hstop_t22_h4"][0] == "hstop" and kinds["hstart_t24_h4"][0] == "hstart"
