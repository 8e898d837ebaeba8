"""`rheo validate` end to end on model-made runs: the report, results.json and figures."""
import json

import pytest

from rheo_cli.main import main
from support.synthetic import model_provenance, write_model_case


def test_validate_writes_report_results_and_figures(validated_report):
    # `rheo validate --runs MODEL_MADE_RUNS --out out --no-model-figures --json`, run once
    # for the suite (conftest.py: validated_report, shared with test_staging and test_signals)
    out = validated_report.out
    assert validated_report.status == 0, validated_report.stderr
    summary = json.loads(validated_report.stdout)      # stdout: the one JSON object
    # progress on stderr only (52 s on the committed data were silent to the end)
    stages = [line for line in validated_report.stderr.splitlines() if line.startswith("validate: ")]
    assert len(stages) >= 4 and all(line.endswith("s so far)") for line in stages)
    assert "calibrating on the DEM material" in validated_report.stderr
    assert "writing the report" in validated_report.stderr
    results = json.loads((out / "results.json").read_text())
    metrics = results["metrics"]
    assert summary["metrics"] == len(metrics) > 10
    for entry in metrics:
        assert {"name", "law", "dem", "model", "tolerance", "passed", "parameters", "held_out"} <= set(entry)
    # The data were made by the paper's non-local model; calibrated on its own homogeneous
    # law (the eight simple-shear points) it must come back closely enough that its
    # predictions all pass, and the held-out hstop is not scored.
    calibrated = [m for m in metrics if m["law"] == "nonlocal" and m["parameters"] == "calibrated"]
    assert calibrated and all(m["passed"] for m in calibrated if not m["held_out"]), \
        [m["name"] for m in calibrated if not m["passed"]]
    calibration = json.loads((out / "calibration.json").read_text())
    assert calibration["laws"]["nonlocal"]["used"] and calibration["laws"]["local"]["used"]
    for law, record in calibration["laws"].items():
        if record["used"]:
            errors = record["errors"]
            assert all(errors[k] < abs(v) for k, v in record["parameters"].items() if k in errors), law
    table = results["summary"]["calibrated"]["nonlocal"]
    assert table["concave"]["passed"] == table["concave"]["scored"]
    assert "hstop" not in table  # its only metric fitted NGF's A: held out for every law
    assert (out / "leaderboard.md").read_text().count("| calibrated |") >= 2
    assert (out / "leaderboard.png").stat().st_size > 10_000
    report = (out / "report.md").read_text()
    angles = sorted({r["theta"] for r in json.loads((out / "comparison.json").read_text())["concave"]})
    figures = [f"concave_profiles_{theta:g}deg.png" for theta in angles]
    for figure in figures + ["hstop.png", "shear_band.png", "calibration.png"]:
        assert (out / "figures" / figure).stat().st_size > 10_000
        assert f"figures/{figure}" in report
    # The tests' range of I: the model-made chutes' bulks (I ~ 0.1-0.4) hold 3 of the 8
    # simple-shear points, too few for a 3-parameter law: the range is named with why, in
    # the data and in the report, and no second calibration is made up.
    ranges = json.loads((out / "comparison.json").read_text())["calibration_ranges"]
    assert [r["range"] for r in ranges] == ["whole ladder", "tests' range"]
    assert ranges[0]["points"] == 8 and ranges[1]["why"].startswith("3 point(s) to fit: at least 4 are needed")
    assert "tests' range (I = 0.072-0.4): not calibrated, 3 point(s) to fit" in report


def test_validate_on_a_folder_with_nothing_usable_says_so(tmp_path, capfd):
    # A runs folder whose only run is still running: nothing to score, one line, exit 2,
    # and no report that would look like a result.
    running = tmp_path / "runs" / "chute_t24_h5"
    running.mkdir(parents=True)
    (running / "provenance.json").write_text(json.dumps({"deck": "chute", "status": "running"}))
    out = tmp_path / "out"
    assert main(["validate", "--runs", str(tmp_path / "runs"), "--out", str(out), "--no-model-figures"]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no usable run in it" in err[0]
    assert not (out / "report.md").exists()



@pytest.mark.parametrize("text, fragment", [
    ("{not json", "not a JSON provenance file"),
    ("[1, 2, 3]", "a provenance file holds a JSON object, this one a list"),
    ('"finished"', "a provenance file holds a JSON object, this one a str"),
    ('{"deck": "chute"}', "'status' should be a string, got None"),
    ('{"deck": "chute", "status": "finished", "steady": null}', "whether it reached steady state"),
])
def test_validate_names_a_corrupt_provenance(tmp_path, capfd, text, fragment):
    # One usable run beside one whose provenance.json is damaged: the damaged file is bad
    # input (one line naming it, exit 2), found before any scoring starts, not a traceback
    # or an "internal error" (a KeyError or JSONDecodeError from deep inside).
    runs = tmp_path / "runs"
    steps = list(range(0, 1000, 100))
    write_model_case(runs, "chute_t24_h3", model_provenance("chute", "arrested", {"theta": 24.0, "h": 3.0}),
                     None, {"step": steps, "ke": [0.0] * len(steps)})
    write_model_case(runs, "chute_t24_h9", model_provenance("chute", "finished", {"theta": 24.0, "h": 9.0}),
                     None, {"step": steps, "ke": [1.0] * len(steps)})
    (runs / "chute_t24_h9" / "provenance.json").write_text(text)
    out = tmp_path / "out"
    code = main(["validate", "--runs", str(runs), "--out", str(out), "--no-model-figures"])
    captured = capfd.readouterr()
    err = captured.err.strip().splitlines()
    assert code == 2, captured.err
    assert len(err) == 1 and "Traceback" not in captured.err, err
    assert err[0].startswith("rheo: error: ") and f"{runs / 'chute_t24_h9' / 'provenance.json'}: " in err[0]
    assert fragment in err[0], err[0]
    assert not (out / "report.md").exists()


def test_validate_with_nothing_to_score_writes_a_readable_report(tmp_path, capsys, model_made_runs):
    """Simple-shear cases only: calibrated, nothing scored. Exit 2 with the reason, and a
    report without empty tables or links to figures that were not drawn."""
    import re
    import shutil

    from validation.scoring.verdict import NOTHING_SCORED

    runs = tmp_path / "runs"
    for case in model_made_runs.glob("simple_*"):
        shutil.copytree(case, runs / case.name)
    out = tmp_path / "out"
    assert main(["validate", "--runs", str(runs), "--out", str(out), "--no-model-figures"]) == 2
    assert "nothing to score" in capsys.readouterr().err
    report = (out / "report.md").read_text()
    assert report.count(NOTHING_SCORED) == 2                       # the verdict and the leaderboard
    assert "|  |" not in report and "Layer weight" not in report  # no empty table, no layers weighed
    assert (out / "leaderboard.md").read_text().splitlines()[2] == NOTHING_SCORED
    for link in re.findall(r"!\[[^]]*\]\(([^)]+)\)", report):
        assert (out / link).is_file(), link                       # every figure it shows was drawn
    assert "{'" not in report                                      # no Python dict in the notes
    assert "Per test:" not in report                               # no key to a table not there
