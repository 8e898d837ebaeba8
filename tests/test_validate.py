"""`rheo validate` end to end on model-made runs: the report, results.json and figures."""
import json

from rheo_cli.main import main
from rheo_model import SelfActivated
from validation.synthetic import write_model_made_runs


def test_validate_writes_report_results_and_figures(tmp_path, capsys):
    runs = write_model_made_runs(tmp_path / "runs", SelfActivated())
    out = tmp_path / "out"
    assert main(["validate", "--runs", str(runs), "--out", str(out), "--no-model-figures", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    results = json.loads((out / "results.json").read_text())
    assert summary["metrics"] == len(results) > 10
    for entry in results:
        assert {"name", "dem", "model", "tolerance", "passed"} <= set(entry)
    # The data were made by the paper's non-local model, and the calibration on its own
    # homogeneous law must give it back closely enough that its metrics all pass.
    assert all(m["passed"] for m in results if m["law"] == "nonlocal"), \
        [m["name"] for m in results if m["law"] == "nonlocal" and not m["passed"]]
    report = (out / "report.md").read_text()
    angles = sorted({r["theta"] for r in json.loads((out / "comparison.json").read_text())["concave"]})
    figures = [f"concave_profiles_{theta:g}deg.png" for theta in angles]
    for figure in figures + ["hstop.png", "shear_band.png", "calibration.png"]:
        assert (out / "figures" / figure).stat().st_size > 10_000
        assert f"figures/{figure}" in report
