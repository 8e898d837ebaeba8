"""Bad input found by the new-user sweep of 2026-12-24 (/tmp/sweep/sweep50.md, its item
numbers in brackets): a dataset file that is not JSON, a file given for its case folder, a
case given twice under two spellings, a μ(I) fit that does not converge, and a manifest
that wrote schemas before refusing or over a user's own file. Each command must refuse
with one line naming the file (exit status 2), or, for the fit, report the law it could
not fit and fit the others; each test quotes what the command did before its fix."""
import json
import shutil
import sys
from pathlib import Path

import pytest

from rheo_cli.main import main
from support.synthetic import model_provenance
from validation.campaigns.dataset import DATA_DIR

sys.path.insert(0, str(Path(__file__).parent))
from test_bad_input import check_one_line  # noqa: E402  (one line, nothing on stdout, the status)

CHUTE = "chute_std_t24_h6_u2.18"
"""A committed steady chute case (provenance.json, thermo.csv, profile.json)."""
SIMPLE = "simple_p17.45_I1"
"""A committed simple-shear case (provenance.json, thermo.csv, bulk.json)."""

LADDER = {"0.0019": (0.0019049, 1.1426e-06, 0.34070, 0.0030616),
          "0.0071": (0.0070636, 1.3383e-05, 0.34457, 0.0021391),
          "0.026": (0.025715, 2.9072e-05, 0.35008, 0.0027371),
          "0.098": (0.096863, 9.5696e-05, 0.36295, 0.0031133),
          "0.36": (0.33452, 6.3114e-04, 0.41850, 0.0033667)}
"""(I, I_err, μ, μ_err), dimensionless, 1σ errors, of five of the six committed simple-shear
ladder cases (validation/data/dem/simple_p17.45_I<I asked>/bulk.json at commit 840ff26),
the I = 1 one left out: on them the non-local law's fit (μ2, I0, α) finds no optimum, the
μ(I) points ending at I = 0.33, far below its saturation (sweep item 19). Kept here so
that a re-processed dataset cannot change what the test fits."""


@pytest.fixture
def here(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def committed_case(name, into):
    """A copy of the committed case `name` in the folder `into` (made if missing)."""
    return Path(shutil.copytree(DATA_DIR / name, Path(into) / name))


def cut_short(path, keep=300):
    """`path` cut to its first `keep` characters: JSON that ends mid-object."""
    path = Path(path)
    path.write_text(path.read_text()[:keep])
    return path


def files_in(folder):
    """Every path under `folder` with its bytes: what a refused command must leave as it was."""
    return {p: p.read_bytes() for p in Path(folder).rglob("*") if p.is_file()}


# --- a dataset file that is not JSON: one line naming it ------------------------------------

def test_validate_names_a_runs_profile_that_is_cut_short(capfd, here):
    """[25] Was: exit 1, 'internal error (a bug: please report it ...): JSONDecodeError:
    Expecting ',' delimiter: line 1 column 301 (char 300)'."""
    cut_short(committed_case(CHUTE, "myruns") / "profile.json")
    argv = ["validate", "--runs", "myruns", "--out", "out", "--no-model-figures"]
    check_one_line(capfd, main(argv), argv, f"myruns/{CHUTE}/profile.json: not a JSON profile file", 2)
    assert not Path("out").exists()


@pytest.mark.parametrize("argv", [["data", "list", "lds"], ["data", "export", "lds", "--to", "x.csv"]])
def test_data_list_and_export_name_a_provenance_that_is_not_json(capfd, here, argv):
    """[33, 34] Was: exit 1, 'internal error (...): JSONDecodeError: Expecting value: line 1
    column 1 (char 0)', where `rheo calibrate` named the same file."""
    Path("lds/case1").mkdir(parents=True)
    Path("lds/case1/provenance.json").write_text("garbage{")
    check_one_line(capfd, main(argv), argv, "lds/case1/provenance.json: not a JSON provenance file", 2)
    assert not Path("x.csv").exists() and not Path("x.csv.schema.json").exists()


@pytest.mark.parametrize("case, broken", [(CHUTE, "profile.json"), (SIMPLE, "bulk.json")])
def test_export_names_a_measurement_file_that_is_cut_short(capfd, here, case, broken):
    """Was: exit 1, 'internal error (...): JSONDecodeError' for either file."""
    cut_short(committed_case(case, "data") / broken)
    argv = ["data", "export", "data", "--to", "x.csv"]
    check_one_line(capfd, main(argv), argv, f"data/{case}/{broken}: not a JSON {broken[:-5]} file", 2)
    assert not Path("x.csv").exists()


@pytest.mark.parametrize("case, broken", [(CHUTE, "profile.json"), (SIMPLE, "bulk.json")])
def test_a_processed_case_that_is_cut_short_is_bad_input_naming_the_file(here, case, broken):
    """dataset.load_case (`rheo validate` on the committed dataset, the campaign's index of a
    case file's own): was a JSONDecodeError, which the CLI called an internal error (exit 1)."""
    from rheo_cli.main import classify
    from validation.campaigns.dataset import load_case

    cut_short(committed_case(case, "data") / broken)
    with pytest.raises(ValueError, match=f"data/{case}/{broken}: not a JSON {broken[:-5]} file") as refused:
        load_case(case, "data")
    assert classify(refused.value)[0] == 2


def test_hstop_names_a_trial_provenance_that_is_cut_short(capfd, here):
    """[50] Was: exit 1, 'internal error (...): JSONDecodeError: Expecting ',' delimiter:
    line 2 column 1 (char 39)'."""
    Path("c.toml").write_text('[[case]]\nkind = "hstop"\ntheta = 24\nlow = 2\nhigh = 3\npurpose = "fine"\n')
    Path("data/hstop_t24_h2").mkdir(parents=True)
    Path("data/hstop_t24_h2/provenance.json").write_text('{"deck": "chute", "status": "finished"\n')
    argv = ["dem", "hstop", "--cases", "c.toml", "--data", "data"]
    check_one_line(capfd, main(argv), argv, "data/hstop_t24_h2/provenance.json: not a JSON provenance file", 2)


# --- rheo calibrate: what a case is, and fits that do not converge ---------------------------

def ladder_case(folder, I, I_err, mu, mu_err):
    """A processed simple-shear case at (I ± I_err, μ ± μ_err): the synthetic material's
    provenance and a bulk.json (φ = 0.59, pressure 17.45 ρgd)."""
    folder = Path(folder)
    folder.mkdir(parents=True)
    provenance = model_provenance("simple_shear", "finished", {})
    provenance["parameters"].update(p0=17.45, inertial_number=I)
    (folder / "provenance.json").write_text(json.dumps(provenance))
    (folder / "bulk.json").write_text(json.dumps({"I": I, "I_err": I_err, "mu": mu, "mu_err": mu_err, "phi": 0.59,
                                                  "phi_err": 0.001, "pressure": 17.45}))
    return str(folder)


def five_cases():
    """The folders of LADDER's cases, cal/s<I asked>, in increasing I."""
    return [ladder_case(f"cal/s{asked}", *point) for asked, point in LADDER.items()]


def curve_fit_gives_up(*args, **kwargs):
    """scipy.optimize.curve_fit at its evaluation limit, whatever the points."""
    raise RuntimeError("Optimal parameters not found: The maximum number of function evaluations is exceeded.")


def test_calibrate_on_a_file_in_a_case_folder_says_to_give_the_folder(capfd, here):
    """[18] Was: 'cal/s0.0019/bulk.json: no provenance.json (not a run or processed case)'."""
    runs = five_cases()
    argv = ["calibrate", f"{runs[0]}/bulk.json", *runs[1:]]
    check_one_line(capfd, main(argv), argv,
                   ["cal/s0.0019/bulk.json: a file, not a case folder", "give its folder, cal/s0.0019"], 2)


def test_calibrate_refuses_a_case_given_again_with_a_trailing_slash(capfd, here):
    """[20] Was: exit 0, 'calibrated on 6 point(s)' on five cases, the last one fitted
    twice (the duplicate check compared the paths as typed)."""
    runs = five_cases()
    argv = ["calibrate", *runs, "./" + runs[-1] + "/"]
    check_one_line(capfd, main(argv), argv,
                   f"the same run is given more than once ({runs[-1]} and ./{runs[-1]}/): each case is one point", 2)


def test_a_law_whose_fit_does_not_converge_is_reported_not_fitted_and_the_others_fitted(capsys, here):
    """[19] Was: exit 1, 'internal error (...): RuntimeError: Optimal parameters not found:
    The maximum number of function evaluations is exceeded.' (curve_fit, the non-local
    law), no law reported."""
    runs = five_cases()
    assert main(["calibrate", *runs]) == 0
    out = capsys.readouterr().out
    assert out.startswith("calibrated on 5 point(s), I = 0.0019-0.335")
    assert "\nlocal: " in out and "\nngf: " in out and "\nnonlocal: " not in out
    assert ("flag: nonlocal: mu(I) not fitted: curve_fit found no optimum of its mu2, i0, alpha on 5 points "
            "(I = 0.0019-0.335; the maximum number of function evaluations is exceeded): add cases over a "
            "wider range of I") in out
    assert main(["calibrate", *runs, "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert set(result["laws"]) == {"local", "ngf"}
    assert any(flag.startswith("nonlocal: mu(I) not fitted: ") for flag in result["flags"])


def test_no_law_fitting_is_one_line_naming_each_law(capfd, here, monkeypatch):
    """Was: exit 1, 'internal error (...): RuntimeError: Optimal parameters not found' at the
    first law that failed."""
    from validation.scoring import calibration

    monkeypatch.setattr(calibration, "curve_fit", curve_fit_gives_up)
    argv = ["calibrate", *five_cases()]
    check_one_line(capfd, main(argv), argv, [f"{law}: mu(I) not fitted: curve_fit found no optimum"
                                             for law in ("local", "nonlocal", "ngf")], 2)


def test_a_refit_that_does_not_converge_is_a_reason_not_a_crash(here, monkeypatch):
    """The held-out length's refit (law_sets.held_out_fit, through Calibration.refit) gets
    the same refusal, a ValueError it records as the law's why. Was: RuntimeError."""
    from validation.scoring import calibration

    fitted = calibration.calibrate(five_cases())
    monkeypatch.setattr(calibration, "curve_fit", curve_fit_gives_up)
    with pytest.raises(ValueError, match="ngf: mu\\(I\\) not fitted: curve_fit found no optimum of its mu_s on 5"):
        fitted.refit("ngf", {"b": 0.2})


# --- rheo data manifest: validate first, and never over a user's schema ----------------------

def nan_friction(folder):
    """[30] a case's bulk.json holding "mu": NaN (Python's json writes it, no JSON reader reads it)."""
    bulk = committed_case(SIMPLE, folder) / "bulk.json"
    bulk.write_text(json.dumps({**json.loads(bulk.read_text()), "mu": float("nan")}))


def list_descriptor(folder):
    """[31] a datapackage.json that is a JSON list."""
    committed_case(SIMPLE, folder)
    (Path(folder) / "datapackage.json").write_text("[]")


@pytest.mark.parametrize("corrupt, fragment", [
    (nan_friction, f"invalid files, not manifested: {SIMPLE}/bulk.json: at mu: NaN is not a JSON number"),
    (list_descriptor, "mds/datapackage.json: not a data package descriptor"),
])
def test_a_refused_manifest_writes_nothing(capfd, here, corrupt, fragment):
    """[30, 31] Was: exit 2 with this line, and a new mds/schemas/ of 10 files left behind
    (the schemas were copied in before the files and the descriptor were checked)."""
    corrupt("mds")
    before = files_in("mds")
    argv = ["data", "manifest", "mds"]
    check_one_line(capfd, main(argv), argv, fragment, 2)
    assert files_in("mds") == before and not Path("mds/schemas").exists()


def test_manifest_refuses_to_overwrite_a_users_own_schema_file(capfd, here):
    """[32] Was: exit 0, 'mds/datapackage.json: version 1.0.0 (first release), 14 files',
    and mds/schemas/bulk.schema.json, the user's own text, replaced by the project's."""
    committed_case(SIMPLE, "mds")
    mine = Path("mds/schemas/bulk.schema.json")
    mine.parent.mkdir()
    mine.write_text("my own notes on the bulk schema\n")
    before = files_in("mds")
    argv = ["data", "manifest", "mds"]
    check_one_line(capfd, main(argv), argv,
                   ["mds/schemas/bulk.schema.json: differs from the project's bulk.schema.json and is not the "
                    "file datapackage.json records", "move or rename it"], 2)
    assert files_in("mds") == before
    project = DATA_DIR / "schemas" / "bulk.schema.json"  # the project's own: byte-identical, kept
    mine.write_bytes(project.read_bytes())
    assert main(argv) == 0
    assert mine.read_bytes() == project.read_bytes()
    assert "schemas/bulk.schema.json" in {r["path"] for r in json.loads(Path("mds/datapackage.json").read_text())["resources"]}


@pytest.mark.parametrize("mine", ["my notes", "my notes\nline two\n", "# my log\n\n- a\n- b\n"])
def test_manifest_keeps_a_users_changelog_whole_under_its_entry(capfd, here, mine):
    """Was: a CHANGELOG.md of one or two lines an IndexError (exit 1, after the schemas
    were copied in), and a longer one lost its first two lines (taken for the title)."""
    committed_case(SIMPLE, "mds")
    Path("mds/CHANGELOG.md").write_text(mine)
    assert main(["data", "manifest", "mds"]) == 0
    log = Path("mds/CHANGELOG.md").read_text()
    assert log.startswith("# CHANGELOG of ") and log.endswith(mine)
    assert main(["data", "manifest", "mds"]) == 0          # nothing changed: no new entry
    assert Path("mds/CHANGELOG.md").read_text() == log
