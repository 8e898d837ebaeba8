"""Case files (validation/campaigns/cases.py): the project's TOML table reproduces the Python table
it replaced, kinds derive their numbers, sweeps expand, and a bad file is refused naming
the file, the case and the key."""
import json
from pathlib import Path

import pytest

from validation.campaigns import cases

ROOT = Path(__file__).resolve().parents[1]
SESSION3 = json.loads((Path(__file__).parent / "data" / "campaign_table_session3.json").read_text())
"""validation/campaigns/jobs.py's CASES and CLUSTER_CASES as they were when the table became
data (names, overrides, steady windows, arrest, initial files relative to the repository):
the run directories and the committed data are found by these names and resume with these
deck variables."""


BEFORE_OWN_KINDS = json.loads((Path(__file__).parent / "data" / "campaign_table_97d6dfa.json").read_text())
"""Both case files as cases.load gave them at 97d6dfa (cases_file left out, initial files
relative to the repository), before the split-bottom kind moved into its descriptor
(dem_inputs/geometries/split_bottom.py: SplitBottom.case, issue #31)."""

PROJECT_AND_CLUSTER = [(cases.PROJECT_CASES, "cases"), (cases.CLUSTER_CASES, "cluster_cases")]


def frozen(table):
    return [dict(c, initial=str(Path(c["initial"]).relative_to(ROOT))) if "initial" in c else c
            for c in table]


def assert_kept(path, old_cases):
    """Every one of `old_cases` is in the case file `path` under its name, with the same
    deck variables (json.dumps: of the same types and order, 24 is not 24.0), steady
    window, arrest and initial file, so that its run directory resumes and its committed
    data is found. Only `steps` may change, and only upwards for a case with committed data
    (a case extended; a threshold trial's `t_max` likewise, its steps follow from it: a case
    not run yet may be resized), and the purpose (its reason) may be rewritten; new cases may
    be added."""
    from validation.campaigns.dataset import DATA_DIR

    table = {c["name"]: c for c in frozen(cases.load(path))}
    for old in old_cases:
        new = table[old["name"]]
        if (DATA_DIR / old["name"]).is_dir():
            assert new["overrides"]["steps"] >= old["overrides"]["steps"], old["name"]
        assert new.get("trial", {}).get("t_max", 0) >= old.get("trial", {}).get("t_max", 0), old["name"]
        assert new.pop("cases_file") == str(path)  # added since, not a deck variable
        same = lambda c: json.dumps({**c, "purpose": None, "overrides": {**c["overrides"], "steps": None},
                                     **({"trial": {**c["trial"], "t_max": None}} if "trial" in c else {})})
        assert same(new) == same(old), old["name"]


@pytest.mark.parametrize("path, key", PROJECT_AND_CLUSTER)
def test_toml_table_keeps_every_case_of_the_python_table(path, key):
    # The table the TOML replaced, with two exceptions, whose data git history keeps: the
    # simple-shear cases ran with the box updated every 10 steps (mu 0.04 low) and were
    # replaced by the converged ladder (session 7); the sparse-base series, which nothing
    # scored, is retired (issue #30).
    assert_kept(path, [c for c in SESSION3[key]
                       if c["deck"] != "simple_shear" and c["overrides"].get("base") != "sparse"])


@pytest.mark.parametrize("path, key", PROJECT_AND_CLUSTER)
def test_a_kind_that_moved_into_its_descriptor_derives_every_case_as_before(path, key):
    # every case of both files, each kind's derivations (name, steady window, settling,
    # realization) wherever their code now lives
    assert_kept(path, BEFORE_OWN_KINDS[key])


def write(tmp_path, text):
    path = tmp_path / "my_cases.toml"
    path.write_text(text)
    return path


def test_kinds_derive_names_and_numbers(tmp_path):
    table = cases.load(write(tmp_path, '''
[[case]]
kind = "chute"
theta = [20, 21]
h = 14
steps = 3_000_000
u_init = "bagnold"
purpose = "profile at {theta} deg"

[[case]]
kind = "simple_shear"
inertial_number = 0.1
strain = 2.0
purpose = "x"
set = {kn = 100_000}

[[case]]
kind = "deck"
name = "mine"
deck = "shear_gravity"
overrides = {p0 = 10, us = 0.5, h = 12, steps = 1000}
steady_window = 12.5
purpose = "y"
'''))
    assert [c["name"] for c in table] == ["chute_std_t20_h14_u6.63", "chute_std_t21_h14_u8.91",
                                          "simple_p17.45_I0.1", "mine"]
    assert [c["purpose"] for c in table[:2]] == ["profile at 20 deg", "profile at 21 deg"]
    # the settling outlasts, by the 1.5 safety factor, the free fall of the top grains from
    # the pour's 2h: t = sqrt(2 (2h) / g) = 2 sqrt(14) sqrt(d/g), at dt = 1e-4
    assert table[0]["overrides"]["settle_steps"] * 1e-4 >= 1.5 * (2 * 2 * 14) ** 0.5
    # strain 2 at gammadot = 0.1 sqrt(0.6 * 17.45) is 6.18 time units, below the 40 minimum
    assert table[2]["overrides"]["steps"] == 400_000 and table[2]["overrides"]["kn"] == 100_000
    assert table[3]["overrides"] == {"p0": 10, "us": 0.5, "h": 12, "steps": 1000}
    assert table[3]["steady_window"] == 12.5 and "arrest" not in table[3]


CHUTE = '[[case]]\nkind = "chute"\ntheta = 24\nh = 5\nsteps = 10\n'


@pytest.mark.parametrize("text, message", [
    ('[[case]]\nkind = "chute"\ntheta = 24\nh = 5\nsteps = 10\npurpose = "p"\nthetta = 3\n', "case 1 (kind chute): unknown key 'thetta'"),
    ('[[case]]\nkind = "chute"\ntheta = 24\nsteps = 10\npurpose = "p"\n', "case 1 (kind chute): missing key 'h'"),
    ('[[case]]\nkind = "cute"\npurpose = "p"\n', "case 1: kind = 'cute'"),
    ('[[case]]\nkind = "chute"\ntheta = 24\nh = 5\nsteps = 10\npurpose = "p"\n' * 2, "two cases named 'chute_std_t24_h5'"),
    ('[[case]]\nkind = "chute"\ntheta = 24\nh = 5\nsteps = 10\npurpose = "p"\nu_init = "bagnold"\n', "theta in [19, 20, 21, 22]"),
    ('[[case]]\nkind = "deck"\nname = "x"\ndeck = "hopper"\noverrides = {}\npurpose = "p"\n', "deck = 'hopper'"),
    ('[[case]]\nkind = "chute"\ntheta = 24 h = 5\n', "not valid TOML"),
    ('[cases]\nkind = "chute"\n', "expected [[case]] tables only, found key 'cases'"),
    (CHUTE + 'purpose = "mu at {I}"\n', "purpose = 'mu at {I}' cannot be filled (KeyError: 'I')"),
    # was: listed (and run) as chute_std_t24_h5 at 30 deg; a seed set so was another
    # realization under the name of seed 12345's
    (CHUTE + 'purpose = "p"\nset = {theta = 30}\n',
     "set = {theta = 30}: theta is a key of kind chute, which names or derives the case: write theta = 30"),
    ('[[case]]\nkind = "simple_shear"\ninertial_number = 0.1\npurpose = "p"\nset = {seed = 7}\n',
     "seed is a key of kind simple_shear"),
    ('[[case]]\nkind = "deck"\nname = "m"\ndeck = "chute"\noverrides = {h = 12}\npurpose = "p"\nset = {h = 3}\n',
     "set = {h = 3} would replace what kind deck set (h = 12)"),
    (CHUTE + 'purpose = "p"\nset = {settle_steps = 500}\n', "would replace what kind chute set (settle_steps = "),
    ('[[case]]\nkind = "deck"\nname = "a/../../x"\ndeck = "chute"\noverrides = {}\npurpose = "p"\n',
     "name = 'a/../../x' is not a folder name"),
    ('[[case]]\nkind = "deck"\nname = ".submitit"\ndeck = "chute"\noverrides = {}\npurpose = "p"\n',
     "name = '.submitit' is not a folder name"),
    (CHUTE + 'purpose = "p"\nset = {dump_evry = 5}\n', "dump_evry is not a variable of the chute deck"),
    (CHUTE.replace("theta = 24", "theta = 95") + 'purpose = "p"\n',
     "theta = 95 is outside the allowed range: a finite number in (0, 90) degrees"),
    (CHUTE.replace("h = 5", "h = -5") + 'purpose = "p"\n', "h = -5 is outside the allowed range: a finite number > 0 d"),
    (CHUTE.replace("h = 5", "h = []") + 'purpose = "p"\n', "h = []: an empty sweep makes no case"),
    (CHUTE + 'purpose = "p"\nset = {dt = 0.01}\n', "case chute_std_t24_h5): dt = 0.01 is outside"),
    ('[[case]]\nkind = "ondem"\nH = 15\ntheta = 21\npurpose = "p"\n', "no ON-DEM configuration H15.data.0"),
])
def test_bad_case_file_is_refused_naming_the_key(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(ValueError) as err:
        cases.load(path)
    assert message in str(err.value) and str(path) in str(err.value)


def test_selection_by_queue_and_name():
    table = cases.project_cases()
    chutes = cases.select(table, "chute")
    assert chutes and all(c["deck"] == "chute" for c in chutes)
    assert [c["name"] for c in cases.select(table, names=["shear_std_p20_u1"])] == ["shear_std_p20_u1"]
    with pytest.raises(ValueError, match="unknown case"):
        cases.select(table, names=["nope"])


def test_readme_example_is_a_valid_case_file(tmp_path):
    readme = (ROOT / "dem_inputs" / "README.md").read_text()
    example = readme.split("## Case files")[1].split("```")[1]
    table = cases.load(write(tmp_path, example))
    assert [c["name"] for c in table] == ["chute_std_t20_h14_u6.63", "chute_std_t20_h20_u11.33",
                                          "chute_std_t21_h14_u8.91", "chute_std_t21_h20_u15.22",
                                          "simple_p17.45_I0.01", "sg_p10"]


def test_the_rerun_command_names_a_users_case_file_and_not_the_projects(tmp_path):
    (project,) = cases.select(cases.load(cases.PROJECT_CASES), names=["chute_std_t22_h16_u8.16"])
    assert (cases.rerun_command(project, tmp_path / "runs")
            == f"rheo dem campaign --runs {tmp_path / 'runs'} --case chute_std_t22_h16_u8.16")
    mine = tmp_path / "mine.toml"
    mine.write_text(CHUTE + 'purpose = "p"\n')
    (case,) = cases.load(mine)
    assert (cases.rerun_command(case, tmp_path / "runs")
            == f"rheo dem campaign --cases {mine} --runs {tmp_path / 'runs'} --case {case['name']}")


def test_a_deck_case_starts_from_a_file_relative_to_the_case_file(tmp_path):
    (tmp_path / "start.data").write_text("")
    table = write(tmp_path, '[[case]]\nkind = "deck"\nname = "x"\ndeck = "chute"\noverrides = {theta = 22}\n'
                            'initial = "start.data"\npurpose = "p"\n')
    (case,) = cases.load(table)
    assert case["initial"] == str((tmp_path / "start.data").resolve())
    (tmp_path / "start.data").unlink()
    with pytest.raises(ValueError, match="initial = 'start.data': no such file"):
        cases.load(table)
