"""What a new user tripped on (issue 32): an option silently shadowed or ignored, a partial
write, messages that named the wrong thing, output that was not readable. Each test
failed before its fix: the message or status it asserts is not what the command said then
(quoted in each test)."""
import json
import os
import sys
from pathlib import Path

import pytest

from rheo_cli.main import main

sys.path.insert(0, str(Path(__file__).parent))
from test_bad_input import check_one_line  # noqa: E402  (one line, nothing on stdout, the status)


@pytest.fixture
def here(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


# --- options that were shadowed or ignored (the run went ahead: exit 0 after hours) --------

SILENT = [
    # was: ran at 30 degrees, the command line recording --theta 24
    (["dem", "run", "chute", "--theta", "24", "--set", "theta=30", "--out", "r"],
     "--set theta=30: theta has its own option: use --theta instead"),
    (["dem", "run", "chute", "--set", "h=3", "--out", "r"], "use --h instead"),
    (["dem", "run", "chute", "--set", "lx=20", "--out", "r"], "use --box LX LY instead"),
    (["dem", "run", "split-bottom", "--h", "3", "--set", "ly=24", "--out", "r"], "use --box LX LY instead"),
    (["dem", "run", "chute", "--set", "steps=10", "--out", "r"], "use --steps"),
    (["dem", "run", "shear-gravity", "--set", "drive=stress", "--out", "r"], "use --us or --mu0 instead"),
    (["dem", "run", "chute", "--contact", "ondem", "--set", "gammat_gamman=0.2", "--out", "r"],
     "--contact ondem sets gammat_gamman too"),
    # was: ignored, the stage ran its default 100000 steps
    (["dem", "run", "chute", "--max-steps", "5000", "--out", "r"],
     "--max-steps caps --until-steady and does nothing without it"),
    # was: accepted (mu_s = 2: a repose angle of 63 degrees)
    (["model", "incline", "--rheology", "ngf", "--mu-s", "2", "--theta", "70", "--h", "10"],
     "--mu-s = 2 is outside the allowed range: a finite number in (0, 1]"),
]


@pytest.mark.parametrize("argv, fragment", SILENT)
def test_a_shadowed_or_idle_option_is_refused_before_anything_is_written(capfd, here, argv, fragment):
    check_one_line(capfd, main(argv), argv, fragment, 2)
    assert not Path("r").exists()


def test_an_unshadowed_set_and_max_steps_with_until_steady_still_pass_the_checks(capfd, here, monkeypatch):
    """The refusals above are not of every --set or --max-steps: these reach the launch
    (stopped there: LAMMPS "not installed")."""
    monkeypatch.setattr("importlib.util.find_spec", lambda name, *a: None)
    argv = ["dem", "run", "chute", "--set", "poly=0.1", "--until-steady", "--max-steps", "5000", "--out", "r"]
    check_one_line(capfd, main(argv), argv, "LAMMPS is not installed", 4)


def test_the_defaults_a_run_used_are_in_help_and_in_its_recorded_command_line(capsys, monkeypatch):
    """Was: `--h H  layer thickness / bed depth, d` and the command line as typed only."""
    from rheo_cli.dem_cmd import recorded_command_line

    assert main(["dem", "run", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "layer thickness / bed depth, d (default: chute 10, shear-gravity 20" in text
    assert "chute tilt, degrees (0 < theta < 90; default: chute 24)" in text
    monkeypatch.setattr(sys, "argv", ["rheo", "dem", "run", "chute", "--theta", "24", "--out", "x"])
    line = recorded_command_line("chute", {"theta": 24.0}, resume=False)
    assert line.startswith("rheo dem run chute --theta 24 --out x  # deck defaults: --h 10 --box 10 10")
    assert "--theta" not in line.split("#")[1]            # given: not a default
    assert recorded_command_line("chute", {"theta": 24.0}, resume=True).find("#") < 0


# --- every destination checked before the first byte --------------------------------------

def test_a_users_file_named_figures_refuses_validate_before_anything_is_written(capfd, here):
    """Was: exit 2, after calibration.json and comparison.json were written into --out."""
    Path("out").mkdir()
    Path("out/figures").write_text("my notes")
    argv = ["validate", "--out", "out", "--no-model-figures"]
    check_one_line(capfd, main(argv), argv,
                   ["--out out: figures is a file of yours where the output's folder figures/ goes",
                    "nothing was written"], 2)
    assert sorted(p.name for p in Path("out").iterdir()) == ["figures"]
    assert Path("out/figures").read_text() == "my notes"
    assert [p.name for p in here.iterdir() if ".staging-" in p.name] == []


def test_the_swap_checks_every_destination_before_it_moves_a_file(here):
    """The stage's own check (a name the early check cannot know): a folder of the user's
    where the report writes a file stops the swap before calibration.json moves in."""
    from validation.campaigns.staging import StagedFolder

    Path("out/report.md").mkdir(parents=True)
    with pytest.raises(IsADirectoryError, match="report.md is a folder where the output's file report.md goes"):
        with StagedFolder("out") as stage:
            for name in ("calibration.json", "comparison.json", "report.md"):
                (stage / name).write_text(name)
    assert sorted(p.name for p in Path("out").iterdir()) == ["report.md"]
    assert [p.name for p in here.iterdir() if ".staging-" in p.name] == []


# --- messages that named the wrong thing ------------------------------------------------

@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs /proc, where no folder can be made")
@pytest.mark.parametrize("argv", [["validate", "--out", "/proc/xx", "--no-model-figures"],
                                  ["figures", "--out", "/proc/nofolder"]])
def test_an_out_where_no_folder_can_be_made_is_named_as_given(capfd, here, argv):
    """Was: '/proc/.xx.staging-...: no such file or folder' (an internal path, and wrong)."""
    check_one_line(capfd, main(argv), argv, [f"--out {argv[2]}: no folder can be created in /proc"], 2)


def test_initial_that_is_a_folder_says_so(capfd, here):
    """Was: 'initial configuration somedir: no such file'."""
    Path("somedir").mkdir()
    argv = ["dem", "run", "chute", "--initial", "somedir", "--out", "r"]
    check_one_line(capfd, main(argv), argv, "initial configuration somedir: a folder, not a file", 2)


def test_calibrate_on_a_missing_folder_says_it_is_missing(capfd, here):
    """Was: 'missing_dir: no provenance.json (not a run or processed case)'."""
    argv = ["calibrate", "missing_dir"]
    check_one_line(capfd, main(argv), argv, "RUN_DIR missing_dir: no such folder", 2)


def test_profile_of_a_run_whose_provenance_is_a_folder_says_so(capfd, here):
    """Was: 'give its geometry' (then 'no dump at RUN/dump.lammpstrj')."""
    Path("RUN/provenance.json").mkdir(parents=True)
    argv = ["dem", "profile", "RUN"]
    check_one_line(capfd, main(argv), argv, "RUN_DIR_OR_DUMP RUN: its provenance.json is a folder", 2)


def test_convergence_of_an_empty_folder_is_refused(capfd, here):
    """Was: exit 0 and a bare CSV header."""
    Path("emptydir").mkdir()
    argv = ["dem", "convergence", "--runs", "emptydir"]
    check_one_line(capfd, main(argv), argv, "--runs emptydir: no convergence row", 2)


def test_a_refused_run_with_json_ends_its_error_line(capfd, here):
    """The error line (stderr) ends with a newline and stdout stays empty with --json: the
    reported missing newline was stdout's empty stream shown beside stderr's line."""
    argv = ["dem", "run", "split-bottom", "--h", "3", "--box", "8", "24", "--out", "x", "--json"]
    assert main(argv) == 2
    out, err = capfd.readouterr()
    assert out == "" and err.endswith("\n") and err.count("\n") == 1, (out, err)


# --- plain output ----------------------------------------------------------------------

def test_incline_without_json_prints_a_table_not_array_lengths(capsys):
    """Was: 'z: array of 80 values' for every profile."""
    assert main(["model", "incline", "--theta", "24", "--h", "10"]) == 0
    out = capsys.readouterr().out
    assert "array of" not in out
    lines = out.splitlines()
    header = next(i for i, l in enumerate(lines) if l.split()[:2] == ["z", "u"])
    rows = [l.split() for l in lines[header + 1:] if l and l[0] != "("]
    z, u = (float(r[0]) for r in rows), [float(r[1]) for r in rows]
    assert len(rows) == 11 and list(z) == sorted(float(r[0]) for r in rows)
    assert u == sorted(u) and u[0] < 0.05 < u[-1]        # the profile rises from the base to the surface
    data = json.loads(_json(["model", "incline", "--theta", "24", "--h", "10", "--json"], capsys))
    assert float(rows[-1][1]) == pytest.approx(data["u"][-1], rel=1e-3)   # the top row is the surface cell
    assert "(11 of 80 rows, evenly spaced; --json for all)" in out


def _json(argv, capsys):
    assert main(argv) == 0
    return capsys.readouterr().out


def test_convergence_prints_a_table(capsys):
    """Was: the raw CSV (27 columns of the header line first)."""
    assert main(["dem", "convergence"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0].split()[:2] == ["case", "knob"] and set(lines[1]) <= {"-", " "}
    assert "," not in lines[0]
    rows = json.loads(_json(["dem", "convergence", "--json"], capsys))["rows"]
    assert len(lines) == len(rows) + 3                     # header, rule, rows, the legend
    first = rows[0]
    assert f"{first['d_mu']:+.4f} +- {first['d_mu_err']:.4f}" in lines[2]


# --- the README says what the code does (each was wrong once: issue 32) --------------------

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()
VENV_BIN = Path(__file__).resolve().parents[1] / ".venv" / "bin"
needs_the_checkouts_venv = pytest.mark.skipif(
    Path(sys.executable).parent.resolve() != VENV_BIN.resolve(),
    reason="the README's commands name the checkout's .venv, and this suite runs in another")


def test_the_calibration_minimum_is_stated_once_and_as_the_code_applies_it():
    """It was stated three ways (2, 4, 'more than the largest law's parameters'), and
    law_sets refused below 2 while calibrate refused below 4."""
    import re

    from validation.scoring import calibration, law_sets

    stated = {int(n) for n in re.findall(r"at least (\d+) calibration cases", README)}
    assert stated == {calibration.minimum_points()}, stated
    few = [object()] * (calibration.minimum_points() - 1)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(law_sets, "calibration_sources", lambda cases: few)
        none, why = law_sets.calibrate_material([])
    assert none is None and f"at least {calibration.minimum_points()} are needed" in why


def test_the_parts_tables_entry_points_import_from_where_it_says():
    """`stopping_height` and `critical_friction` were listed as rheo_model's, which does not
    export them: each "`module`: `name`, `name(...)`" of the Parts table is imported."""
    import importlib
    import re

    parts = [line for line in README.splitlines() if line.startswith("| `") and "/` |" in line]
    pairs = []
    for row in parts:
        entry = row.rstrip(" |").rsplit(" | ", 1)[1]
        for module, names in re.findall(r"`([a-z_][\w.]*)`: ((?:`[^`]+`(?:, )?)+)", entry):
            pairs += [(module, re.match(r"\w+", n).group()) for n in re.findall(r"`([^`]+)`", names)]
    assert ("rheo_model.thresholds", "stopping_height") in pairs and ("rheo_model", "solve") in pairs, pairs
    for module, name in pairs:
        assert hasattr(importlib.import_module(module), name), f"README: {module} has no {name}"


def test_the_readme_names_the_manifest_the_report_writes():
    from validation.campaigns.staging import MANIFEST

    assert f"`{MANIFEST}` lists the files" in README


@needs_the_checkouts_venv
def test_the_readmes_activate_line_puts_rheo_on_path():
    """After `make validate`, `rheo ...` was 'command not found': the README never said how
    rheo gets on PATH. Its line, run in a shell whose PATH has no venv, finds the venv's."""
    import subprocess

    line = next(l.split("#")[0].strip() for l in README.splitlines() if l.startswith("source "))
    path = os.pathsep.join(p for p in os.environ.get("PATH", "").split(os.pathsep)
                           if Path(p).resolve() != VENV_BIN.resolve())
    env = {k: v for k, v in os.environ.items() if k != "VIRTUAL_ENV"} | {"PATH": path}
    done = subprocess.run(["bash", "-c", f"{line} && command -v rheo"], cwd=VENV_BIN.parents[1],
                          env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and Path(done.stdout.strip()).resolve() == (VENV_BIN / "rheo").resolve(), done


@needs_the_checkouts_venv
def test_the_readmes_benchmark_command_runs_as_written():
    """`python benchmarks/bench_model.py` failed with ModuleNotFoundError (a python without
    the project); the README's command, in its quick mode (ngf: its docstring's), runs."""
    import re
    import shlex
    import subprocess

    command = re.search(r"`(\.venv/bin/python benchmarks/bench_model\.py)`", README).group(1)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    done = subprocess.run(shlex.split(command) + ["ngf"], cwd=VENV_BIN.parents[1], env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and "NGF beside the self-activated model" in done.stdout, done.stderr[-2000:]


# --- a second sweep of 50 bad inputs (issue 32's "try 50 more") ------------------------------

@pytest.mark.parametrize("argv, fragment", [
    # was: exit 0, "hstop": [inf], which reads as "never flows", while hstop(24) = 2.73 d
    (["model", "hstop", "--theta", "24", "--h-max", "0.5"], "--h-max 0.5: hstop at 24 deg lies above it"),
    # was: 2.727 d, above the bound it was given
    (["model", "hstop", "--theta", "24", "--h-max", "2.5"], "--h-max 2.5: hstop at 24 deg lies above it"),
    # was: exit 0, --bc and --phi ignored (mu(I) is homogeneous: neither enters it)
    (["model", "friction", "--I", "0.1", "--rheology", "ngf", "--bc", "zero-flux"],
     "--bc does not change mu(I) (of --rheology ngf's homogeneous mu(I), set by --mu-s --b): drop it"),
    (["model", "mu-s", "--phi", "0.55"], "--phi does not change mu_s"),
    # was: numpy overflow warnings, then 'internal error: Factor is exactly singular'
    (["model", "split-bottom", "--H", "10", "--V", "1e300"], "--V = 1e+300 is outside the allowed range"),
    # was: 'ly = 32 d is too narrow ... try 128 d', blaming ly for an absurd --V
    (["model", "split-bottom", "--H", "10", "--V", "1e9"], "in (0, 1] sqrt(g d)"),
])
def test_second_sweep_model_inputs_are_refused_in_one_line(capfd, argv, fragment):
    check_one_line(capfd, main(argv), argv, fragment, 2)


def test_hstop_within_its_bound_is_found_and_never_above_it(capsys):
    """hstop(24 deg) = 2.73 d: found with --h-max 3, as with the default 200 (to the search's
    1e-3 d), so the refusal above is the bound's, not the law's."""
    found = {}
    for h_max in ("3", "200"):
        assert main(["model", "hstop", "--theta", "24", "--h-max", h_max, "--json"]) == 0
        found[h_max] = json.loads(capsys.readouterr().out)
        assert found[h_max]["above_h_max"] == [False]
    assert found["3"]["hstop"][0] <= 3 and abs(found["3"]["hstop"][0] - found["200"]["hstop"][0]) < 2e-3


@pytest.mark.parametrize("argv, mine", [(["figures", "--out", "out", "--resolution", "4"], "figure6.json"),
                                        (["validate", "--out", "out", "--no-model-figures"], "results.json")])
def test_a_users_file_where_an_output_file_goes_refuses_before_anything_is_computed(capfd, here, argv, mine):
    """Was: exit 0 and the user's out/figure6.json replaced by the figure's data (the README
    promises that a report never touches a file it did not write: its manifest lists those)."""
    Path("out").mkdir()
    (Path("out") / mine).write_text("mine")
    check_one_line(capfd, main(argv), argv, [f"--out out: {mine} is a file of yours", "nothing was written"], 2)
    assert (Path("out") / mine).read_text() == "mine" and sorted(p.name for p in Path("out").iterdir()) == [mine]
    assert [p.name for p in here.iterdir() if ".staging-" in p.name] == []


def test_the_report_writes_every_file_it_checks_before_it_starts(validated_report):
    """The early check covers pipeline.RESULT_FILES: each must be a file the report writes
    (a name missing from it would be checked only at the swap, after the whole run)."""
    from validation.campaigns.staging import written_before
    from validation.scoring.pipeline import RESULT_FILES

    assert set(RESULT_FILES) <= written_before(validated_report.out)


def test_field_of_a_processed_chute_case_names_field_and_the_deck(capfd, here):
    """Was: '... `rheo dem profile` reads a run directory with dump.lammpstrj' for `rheo dem
    field`: the wrong command, and not that the case is a chute's."""
    case = Path("case")
    case.mkdir()
    (case / "profile.json").write_text("{}")
    (case / "provenance.json").write_text(json.dumps({"deck": "chute"}))
    argv = ["dem", "field", "case"]
    check_one_line(capfd, main(argv), argv, ["case is a processed case of the chute deck (profile.json, no dump)",
                                             "`rheo dem field` reads a run directory"], 2)


def test_a_law_files_missing_import_names_the_law_option(capfd, here):
    """Was: 'a required package is not installed: this_module_does_not_exist' (exit 4),
    without pointing at the user's own file, where the import is."""
    Path("brokenlaw.py").write_text("import this_module_does_not_exist\n")
    argv = ["validate", "--law", "brokenlaw.py:X", "--out", "o", "--no-model-figures"]
    check_one_line(capfd, main(argv), argv, "--law brokenlaw.py:X: brokenlaw.py imports a package that is not "
                                            "installed: this_module_does_not_exist", 4)
