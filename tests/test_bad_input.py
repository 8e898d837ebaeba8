"""A battery of bad input across every sub-command of `rheo`, run in-process through
`rheo_cli.main.main` (capfd: what numpy, LAPACK or LAMMPS would print to the file
descriptors is captured too).

Each case must exit with its documented status (README "Exit status": 2 bad input, 3 a run
failed or was interrupted, 4 environment, 1 internal error) and print exactly one line on
stderr, ``rheo...: error: ...``, that contains the case's fragment (the parameter or file,
and its range where there is one), with nothing on stdout and no traceback. No DEM run is
ever launched: LAMMPS' launcher is replaced by one that fails the test.
"""
import errno
import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rheo_cli.main import main

ROOT = Path(__file__).resolve().parents[1]
HAS_MDA = importlib.util.find_spec("MDAnalysis") is not None
HAS_LAMMPS = importlib.util.find_spec("lammps") is not None
needs_mda = pytest.mark.skipif(not HAS_MDA, reason="needs MDAnalysis (the [dem] extra)")
needs_lammps = pytest.mark.skipif(not HAS_LAMMPS, reason="needs lammps (the [dem] extra)")


@pytest.fixture(autouse=True)
def no_launch(monkeypatch):
    """Any attempt to start LAMMPS fails the test (bad input is refused before it)."""
    from dem_inputs.engine import launch

    def launched(*args, **kwargs):
        raise AssertionError("LAMMPS was launched for bad input")

    monkeypatch.setattr(launch, "Process", launched)
    monkeypatch.setattr(launch, "lammps_version", launched)


@pytest.fixture
def files(tmp_path, monkeypatch):
    """The paths the cases refer to, with cwd = tmp_path (cases use relative paths)."""
    monkeypatch.chdir(tmp_path)
    Path("FILE").write_text("a file where a folder is expected\n")
    Path("case").mkdir()
    Path("case/profile.json").write_text("{}")
    Path("bad.toml").write_text('[[case]]\nkind = "chute"\ntheta = 24 h = 5\n')
    Path("badkey.toml").write_text('[[case]]\nkind = "chute"\ntheta = 24\nh = 5\nsteps = 10\n'
                                   'purpose = "p"\nthetta = 3\n')
    if HAS_MDA:
        from support.synthetic import simple_cubic, write_run

        pos = simple_cubic(4, 4, 4, z0=0.5)
        rng = np.random.default_rng(0)
        frames = [dict(step=10 * k, box=np.array([[0, 4], [0, 4], [0, 5.0]]), positions=pos,
                       velocities=rng.normal(0, 0.1, (len(pos), 3)),
                       virial=np.tile([-1.0, -1, -1, 0, 0.3, 0], (len(pos), 1)),
                       types=np.where(pos[:, 2] < 1, 2, 1)) for k in range(6)]
        run = write_run(tmp_path / "run", frames)
        for name, text in (("list", "[1, 2, 3]"), ("geom", '{"deck": "chute", "geometry": [1]}'),
                           ("notjson", "{not json"), ("steady", '{"deck": "chute", "geometry": '
                                                     '{"z_base": 0.5}, "steady": 3}'),
                           ("zref", '{"deck": "chute", "geometry": {"z_base": "high"}}')):
            Path(name).mkdir()
            (Path(name) / "dump.lammpstrj").write_text((run / "dump.lammpstrj").read_text())
            (Path(name) / "provenance.json").write_text(text)
        Path("bare").mkdir()
        (Path("bare") / "dump.lammpstrj").write_text((run / "dump.lammpstrj").read_text())
        (run / "profile.chunk").write_text("# Chunk-averaged data\n# Timestep Number-of-chunks\n"
                                           "# Chunk Coord1 Ncount vx vy vz density/number\n"
                                           "0 2 10\n  1 0.25 5 0.1 0 0 0.9\n  1 oops\n")
    return tmp_path


def check_one_line(capfd, code, argv, fragments, status):
    """The exit status, nothing on stdout, one line on stderr holding every fragment."""
    check_output(*capfd.readouterr(), code, argv, fragments, status)


def check_output(out, err, code, argv, fragments, status):
    """check_one_line on a finished process's stdout, stderr and exit status."""
    assert code == status, (argv, code, err)
    assert "Traceback" not in err and out == "", (out, err)
    lines = err.splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith("rheo") and ": error: " in lines[0], lines[0]
    for fragment in [fragments] if isinstance(fragments, str) else fragments:
        assert fragment in lines[0], (fragment, lines[0])


MODEL = [
    (["model", "mu-s", "--mu2", "1e6"], "--mu2 = 1e+06 is outside the allowed range: a finite number in (0, 2]"),
    (["model", "mu-s", "--mu2", "inf"], "--mu2 = inf is outside the allowed range"),
    (["model", "mu-s", "--alpha", "nan"], "--alpha = nan is outside the allowed range"),
    (["model", "mu-s", "--mu-s", "0.5"], "--mu-s does not apply to --rheology nonlocal"),
    (["model", "mu-s", "--rheology", "local", "--alpha", "-5"], "--alpha does not apply to --rheology local"),
    (["model", "mu-s", "--rheology", "local", "--mu-s", "0.7"], "mu_s must lie in (0, mu2=0.62)"),
    (["model", "mu-s", "--phi", "1.5"], "--phi = 1.5 is outside the allowed range: a finite number in (0, 1]"),
    (["model", "mu-s", "--rheology", "ngf", "--bc", "sticky"], "argument --bc: invalid choice: 'sticky'"),
    (["model", "mu-s", "--rheology", "viscous"], "argument --rheology: invalid choice: 'viscous'"),
    (["model", "friction", "--rheology", "local", "--I", "-0.1"], "--I = -0.1 is outside the allowed range: a finite number in [0, 100]"),
    (["model", "friction", "--I", "1e7"], "--I = 1e+07 is outside the allowed range"),
    (["model", "friction", "--I", "nan"], "--I = nan is outside the allowed range"),
    (["model", "friction", "--I", "abc"], "argument --I: invalid float value: 'abc'"),
    (["model", "incline", "--theta", "2_4", "--h", "10"], "argument --theta: invalid float value: '2_4'"),
    # was: 1000 steps (Python's int reads digit separators), as --theta 2_4 was 24
    (["dem", "run", "chute", "--steps", "10_00", "--out", "r"], "argument --steps: invalid int value: '10_00'"),
    (["model", "hstop", "--theta", "24", "--h-max", "-5"], "--h-max = -5 is outside the allowed range: a finite number > 0.25 d"),
    (["model", "hstop", "--theta", "24", "--h-max", "inf"], "--h-max = inf is outside the allowed range"),
    (["model", "hstop", "--theta", "20", "40"], "--theta = 40 is outside the allowed range for --rheology nonlocal"),
    (["model", "hstop", "--theta", "24", "--resolution", "nan"], "--resolution = nan is outside the allowed range: a finite number >= 4"),
    (["model", "incline", "--theta", "24", "--h", "inf"], "--h = inf is outside the allowed range: a finite number > 0 d"),
    (["model", "incline", "--theta", "24", "--h", "1e7"], "--h 1e+07 d at --resolution 8 needs 8e+07 grid cells"),
    (["model", "incline", "--theta", "89.9", "--h", "10"], "--theta = 89.9 is outside the allowed range for --rheology nonlocal: tan(theta) must stay below mu2 = 0.62"),
    (["model", "incline", "--theta", "nan", "--h", "10"], "--theta = nan is outside the allowed range: a finite number in (0, 90) degrees"),
    (["model", "incline", "--theta", "24", "--h", "10", "--resolution", "inf"], "--resolution = inf is outside the allowed range"),
    (["model", "incline", "--theta", "24", "--h", "10", "--resolution", "3"], "--resolution = 3 is outside the allowed range"),
    (["model", "incline", "--theta", "24"], "the following arguments are required: --h"),
    (["model", "shear-gravity", "--p0", "inf", "--mu0", "0.45"], "--p0 = inf is outside the allowed range: a finite number > 0 rho g d"),
    (["model", "shear-gravity", "--p0", "1e9", "--mu0", "0.45"], "--p0 = 1e+09 is outside the allowed range for --mu0 0.45"),
    (["model", "shear-gravity", "--p0", "20", "--mu0", "0.45", "--depth", "inf"], "--depth = inf is outside the allowed range"),
    (["model", "shear-gravity", "--p0", "20", "--mu0", "0.7"], "--mu0 = 0.7 is outside the allowed range for --rheology nonlocal"),
    (["model", "shear-gravity", "--p0", "20", "--mu0", "-0.1"], "--mu0 = -0.1 is outside the allowed range: a finite number >= 0"),
    (["model", "shear-gravity", "--p0", "20", "--mu0", "0.45", "--resolution", "20"], "400 x --resolution must stay <= 6400"),
    (["model", "critical-friction", "--p0", "5", "nan"], "--p0 = nan is outside the allowed range"),
    (["model", "critical-friction", "--p0", "0"], "--p0 = 0 is outside the allowed range"),
    (["model", "nonsense"], "argument QUANTITY: invalid choice: 'nonsense'"),
    # an option given twice is refused, not the last one silently kept (Parser's _StoreOnce)
    (["model", "incline", "--theta", "24", "--h", "10", "--h", "5"], "argument --h: given twice (10.0, then 5.0): give it once"),
    (["model", "incline", "--the", "24", "--theta=25", "--h", "10"], "argument --theta: given twice (24.0, then 25.0)"),
    (["model", "friction", "--I", "0.1", "--I", "0.2"],
     "argument --I: given twice (0.1, then 0.2): give it once, with every value after it (--I 0.1 0.2)"),
    (["model", "critical-friction", "--p0", "5", "--resolution", "4", "--resolution", "8"], "argument --resolution: given twice"),
    (["figures", "--resolution", "2"], "--resolution = 2 is outside the allowed range"),
    (["figures", "--out", "FILE/figs"], "--out FILE/figs: "),
    (["figures", "--rheology", "local"], "give non-local parameters (--rheology nonlocal)"),
]

DEM_RUN = [
    (["--h", "inf"], "h = inf is outside the allowed range: a finite number"),
    (["--h", "0.01"], "h = 0.01 is outside the allowed range: h >= 1 d"),
    (["--h", "1e7"], "with at most 1e+07 grains"),
    (["--theta", "95"], "theta = 95.0 is outside the allowed range: 0 < theta < 90"),
    # the initial file is read but its copy not written before every value is checked
    (["--initial", str(Path(__file__).resolve().parents[1] / "dem_inputs" / "ondem" / "H14.data.0"),
      "--theta", "95"], "theta = 95.0 is outside the allowed range: 0 < theta < 90"),
    (["--until-steady", "--steady-window", "0"], "--steady-window = 0 is outside the allowed range: a finite number > 0"),
    (["--steady-tol", "-1"], "--steady-tol = -1 is outside the allowed range: a finite number in (0, 1)"),
    (["--steady-tol", "nan"], "--steady-tol = nan is outside the allowed range"),
    (["--until-steady", "--max-steps", "0"], "--max-steps = 0 is outside the allowed range: an integer >= 1"),
    (["--steps", "0"], "--steps = 0 is outside the allowed range: an integer >= 1"),
    (["--cores", "0"], "--cores = 0 is outside the allowed range: an integer >= 1"),
    (["--cores", "64"], "cores = 64 cannot split a 10 x 10 d box"),
    (["--h", "nan"], "h = nan is outside the allowed range: a finite number"),
    (["--set", "foo"], "--set expects NAME=VALUE, got 'foo'"),
    (["--set", "nosuch=1"], "chute has no variable nosuch"),
    (["--set", "poly=0.1", "--set", "poly=0.2"], "--set poly given twice (--set poly=0.1, then --set poly=0.2): give it once"),
    (["--box", "10", "10", "--box", "5", "5"], "argument --box: given twice (10.0 10.0, then 5.0 5.0)"),
    (["--out", "r2"], "argument --out: given twice (r, then r2)"),
    (["--box", "inf", "10"], "lx = inf is outside the allowed range"),
    (["--box", "2", "10"], "lx = 2.0 is outside the allowed range: >= 4 d"),
    (["--strain", "3"], "--strain applies to simple-shear only"),
    (["--seed", "-3"], "seed = -3 is outside the allowed range: a positive integer"),
    (["--settle-steps", "-1"], "settle_steps = -1 is outside the allowed range: >= 0"),
]


@pytest.mark.parametrize("argv, fragment", MODEL)
def test_model(capfd, files, argv, fragment):
    check_one_line(capfd, main(argv), argv, fragment, 2)


@pytest.mark.parametrize("options, fragment", DEM_RUN)
def test_dem_run_chute(capfd, files, options, fragment):
    argv = ["dem", "run", "chute", "--out", "r"] + options
    check_one_line(capfd, main(argv), argv, fragment, 2)
    assert not Path("r").exists()  # refused before anything is written: nothing to resume


OTHER = [
    (["dem", "run", "shear-gravity", "--mu0", "1.5", "--out", "r"], "mu0 = 1.5 is outside the allowed range: 0 <= mu0 < 1"),
    (["dem", "run", "shear-gravity", "--p0", "-1", "--out", "r"], "p0 = -1.0 is outside the allowed range: p0 > 0"),
    (["dem", "run", "shear-gravity", "--us", "1", "--mu0", "0.3", "--out", "r"], "argument --mu0: not allowed with argument --us"),
    (["dem", "run", "simple-shear", "--strain", "inf", "--out", "r"], "--strain = inf is outside the allowed range: a finite strain > 0"),
    # shorter than the case files' floor of 40 sqrt(d/g) (here gammadot = 0.346 sqrt(g/d)), or
    # within the start-up transient: no bulk value could come out (was: LAMMPS started)
    (["dem", "run", "simple-shear", "--strain", "1e-9", "--out", "r"],
     "--strain = 1e-09 is outside the allowed range: a strain >= 13.9 here (40 sqrt(d/g) of shear"),
    (["dem", "run", "simple-shear", "--strain", "2", "--inertial-number", "0.001", "--out", "r"],
     "--strain = 2 is outside the allowed range: a strain > 2 here"),
    (["dem", "run", "simple-shear", "--inertial-number", "5", "--out", "r"], "inertial_number = 5.0 is outside the allowed range: 0 < I <= 1"),
    (["dem", "run", "shear-gravity", "--arrest", "elastic", "--out", "r"], "--arrest elastic applies to chute only"),
    (["dem", "run", "shear-gravity", "--mu0", "0.3", "--arrest", "elastic", "--out", "r"],
     "--arrest elastic applies to chute only (the shear-gravity deck prints no elastic energy)"),
    (["dem", "run", "simple-shear", "--arrest", "elastic", "--out", "r"], "--arrest elastic applies to chute only"),
    (["dem", "run", "chute", "--initial", "nosuchfile", "--out", "r"], "nosuchfile: no such file"),
    (["dem", "run", "chute", "--initial", "fifo", "--out", "r"],
     "initial configuration fifo: not a regular file (a device, a pipe?)"),
    (["dem", "run", "chute", "--out", "FILE"], "--out FILE: is a file, not a folder"),
    (["dem", "run", "chute", "--out", "FILE/sub"], ["--out FILE/sub: ", "FILE is a file, not a folder"]),
    (["dem", "run", "pendulum", "--out", "r"], "argument deck: invalid choice: 'pendulum'"),
    (["dem", "campaign", "--case", "nosuch", "--list"], "unknown case(s) ['nosuch']"),
    (["dem", "campaign", "--executor", "slurm", "--time", "60", "--list"],
     "--executor slurm: --list only lists the cases and runs nothing, so --executor would be ignored"),
    (["dem", "campaign", "--max-parallel", "2", "--list"], "--max-parallel: --list only lists the cases"),
    # names that match no case of the queue: refused, not an empty selection with exit 0
    (["dem", "campaign", "--queue", "simple", "--case", "chute_std_t24_h6_u2.18", "--runs", "r"],
     "case(s) ['chute_std_t24_h6_u2.18'] are not in the queue simple"),
    (["dem", "campaign", "--list", "--queue", "split", "--case", "chute_std_t24_h6_u2.18"],
     "are not in the queue split (its deck split_bottom)"),
    # --list reads --data (the bisections' outcomes): a mistyped one listed fewer cases
    (["dem", "campaign", "--list", "--data", "nosuch"], "--data nosuch: no such folder (--list reads"),
    (["dem", "campaign", "--list", "--data", "FILE"], "--data FILE: not a folder"),
    (["dem", "campaign", "--list", "--runs", "r"], "--runs: --list only lists the cases and reads no run folder"),
    (["dem", "campaign", "--list", "--cases", "badkey.toml", "--data", "case", "--runs", "r"],
     "--runs: --list only lists the cases"),
    (["dem", "campaign", "--list", "--cases", "fifo"], "--cases fifo: not a regular file"),
    (["dem", "campaign", "--queue", "everything"], "argument --queue: invalid choice: 'everything'"),
    (["dem", "campaign", "--max-parallel", "0", "--runs", "r"], "--max-parallel = 0 is outside the allowed range: an integer >= 1"),
    (["dem", "campaign", "--max-parallel", "-3", "--runs", "r"], "--max-parallel = -3 is outside the allowed range: an integer >= 1"),
    (["dem", "campaign", "--max-parallel", "1.5", "--runs", "r"], "argument --max-parallel: invalid int value: '1.5'"),
    (["dem", "campaign", "--cores", "0", "--runs", "r"], "--cores = 0 is outside the allowed range: an integer >= 1"),
    (["dem", "campaign", "--executor", "slurm", "--time", "-10", "--runs", "r"], "--time = -10 is outside the allowed range: an integer >= 1"),
    (["dem", "campaign", "--executor", "slurm", "--runs", "r"], "--time MINUTES is needed with --executor slurm"),
    (["dem", "campaign", "--data", "FILE", "--runs", "r"], "--data FILE: is a file, not a folder"),
    (["dem", "campaign", "--partition", "debug", "--runs", "r"], "--partition applies to --executor slurm only"),
    (["dem", "campaign", "--account", "granular", "--runs", "r"], "--account applies to --executor slurm only"),
    (["dem", "campaign", "--executor", "pbs", "--runs", "r"], "argument --executor: invalid choice: 'pbs'"),
    (["dem", "campaign", "--cases", "nosuch.toml", "--runs", "r"], "--cases nosuch.toml: no such file or folder"),
    (["dem", "campaign", "--cases", "case", "--runs", "r"], "--cases case: a folder, not a file"),
    (["dem", "campaign", "--cases", "bad.toml", "--runs", "r"], "--cases bad.toml: not valid TOML"),
    (["dem", "campaign", "--cases", "badkey.toml", "--runs", "r"], "--cases badkey.toml: case 1 (kind chute): unknown key 'thetta'"),
    (["dem", "campaign", "--cases", "badkey.toml", "--runs", "FILE"], "--runs FILE: is a file, not a folder"),
    (["validate", "--runs", "FILE", "--no-model-figures"], "--runs FILE: not a folder"),
    (["validate", "--runs", "nosuch", "--no-model-figures"], "--runs nosuch: no such file or folder"),
    (["calibrate", "nosuch"], "RUN_DIR nosuch: no such folder"),
    # a folder without a processed case: refused as verify and manifest do (list printed a
    # blank line, export a header, exit 0)
    (["data", "list", "case"], "case: no processed case in it (no <case>/provenance.json)"),
    (["data", "export", "case", "--to", "t.csv"], "case: no processed case in it"),
    # an empty folder name is Path("") == the current folder: refused, not taken as "."
    (["validate", "--out", "", "--no-model-figures"], "--out is empty: give a folder name"),
    (["figures", "--out", ""], "--out is empty: give a folder name"),
    (["dem", "run", "chute", "--out", " "], "--out is empty: give a folder name"),
    (["dem", "campaign", "--runs", ""], "--runs is empty: give a folder name"),
]


@pytest.mark.parametrize("argv, fragment", OTHER)
def test_other_commands(capfd, files, argv, fragment):
    os.mkfifo("fifo")  # stands for /dev/null: neither missing nor a folder
    check_one_line(capfd, main(argv), argv, fragment, 2)
    assert not Path("r").exists()


def test_the_runner_refuses_an_arrest_test_its_deck_cannot_decide(files):
    # the library's own check, before the folder or LAMMPS (was: after ~21 s of building)
    from dem_inputs.engine import runner
    from dem_inputs.engine.errors import BadInput

    with pytest.raises(BadInput, match="arrest = 'elastic' needs a thermo column that the shear_gravity"):
        runner.run("shear_gravity", "r", {"drive": "stress", "mu0": 0.3}, watch=runner.Watch(arrest="elastic"))
    assert not Path("r").exists()


@needs_lammps
def test_resume_of_nothing(capfd, files):
    argv = ["dem", "run", "chute", "--resume", "--out", "empty"]
    check_one_line(capfd, main(argv), argv, "nothing to resume in", 2)


PROFILE = [
    (["run", "--bin", "1000"], "bin width = 1000 d leaves 1 bin in the profile's extent"),
    (["run", "--bin", "nan"], "--bin = nan is outside the allowed range: a finite number > 0 d"),
    (["run", "--bin", "1e-9"], "bin width = 1e-09 is outside the allowed range: a finite number >= 0.01 d"),
    (["run", "--z-max", "-5"], "--z-max = -5 is outside the allowed range: a finite number > 0 d"),
    (["run", "--z-max", "nan"], "--z-max = nan is outside the allowed range"),
    (["run", "--phi", "nan"], "--phi = nan is outside the allowed range: a finite number in (0, 1]"),
    (["run", "--from-step", "-100"], "--from-step = -100 is outside the allowed range: an integer >= 0"),
    (["run", "--from-step", "1000"], "too few frames for block averages: 0 frame(s) from step 1000"),
    (["run", "--blocks", "1"], "--blocks = 1 is outside the allowed range: an integer >= 2"),
    (["run", "--blocks", "100"], "too few frames for block averages: 6 frame(s) from step 0"),
    (["run", "--width", "nan"], "--width = nan is outside the allowed range"),
    (["run", "--width", "100"], "Gaussian width = 100 d is wider than the profile's extent"),
    (["run", "--theta", "20"], "--theta is for a dump without provenance: give --geometry"),
    (["run", "--check-insitu"], "corrupt in-situ profile: the output at step 0 cannot be read"),
    (["list"], "list/provenance.json: a provenance file holds a JSON object, this one a list"),
    (["geom"], "geom/provenance.json: 'geometry' should be an object, got [1]"),
    (["steady"], "steady/provenance.json: 'steady' should be an object, got 3"),
    (["notjson"], "notjson/provenance.json: not a JSON provenance file"),
    (["zref"], "zref/provenance.json: geometry.z_base should be a number, got 'high'"),
    (["nosuch"], "no run directory or dump at nosuch"),
    (["case"], "case is a processed case (profile.json, no dump)"),
    (["bare"], "no provenance.json beside bare/dump.lammpstrj: the geometry and the steady "
               "window are unknown (for a dump of your own, give its geometry: --geometry"),
    (["bare", "--geometry", "chute", "--base-type", "7"], "no atom of base type 7 (--base-type); the dump's atom types: 1, 2"),
    (["bare", "--geometry", "chute", "--base-type", "0"], "--base-type = 0 is outside the allowed range: an integer >= 1"),
    (["bare", "--geometry", "shear-gravity"], "no atom of plate type 3 (--plate-type)"),
    (["bare", "--geometry", "shear-gravity", "--theta", "20"], "--theta applies to --geometry chute only"),
    (["bare", "--geometry", "chute", "--theta", "95"], "--theta = 95 is outside the allowed range"),
    (["bare", "--geometry", "chute", "--check-insitu"], "--check-insitu compares with a run's profile.chunk"),
    (["bare", "--geometry", "cone"], "argument --geometry: invalid choice: 'cone'"),
    # a run's dump: its provenance.json was silently set aside (and flagged as missing)
    (["run", "--geometry", "chute"], "--geometry is for a dump without provenance: run/dump.lammpstrj has "
                                     "run/provenance.json beside it"),
    (["run/dump.lammpstrj", "--geometry", "chute"], "drop --geometry (rheo dem profile run/dump.lammpstrj)"),
]


@needs_mda
@pytest.mark.parametrize("options, fragment", PROFILE)
def test_dem_profile(capfd, files, options, fragment):
    argv = ["dem", "profile"] + options
    check_one_line(capfd, main(argv), argv, fragment, 2)


@needs_mda
def test_dem_field_of_a_bare_dump_advises_no_option_it_lacks(capfd, files):
    # `rheo dem field` has no --geometry (was: "give its geometry: --geometry chute|shear-gravity")
    argv = ["dem", "field", "bare"]
    check_one_line(capfd, main(argv), argv, "no provenance.json beside bare/dump.lammpstrj: the geometry "
                   "and the steady window are unknown (a field is measured in a run directory of "
                   "`rheo dem run split-bottom` only)", 2)


@needs_mda
@pytest.mark.parametrize("column", [2, 3])
def test_dem_profile_of_a_non_finite_grain(capfd, files, column):
    # a flowing grain at z = inf (column 2) or with vx = nan (3) in the first frame: the
    # failed run's status 3, before the bins are sized from that frame's top (was: exit 1,
    # OverflowError, for z = inf)
    from support.synthetic import simple_cubic, write_frame

    pos, vel = simple_cubic(4, 4, 4, z0=0.5), np.zeros((64, 3))
    (pos if column == 2 else vel)[-1, column % 3] = np.inf if column == 2 else np.nan
    with open("broken.dump", "w") as f:
        for step in range(0, 60, 10):
            write_frame(f, step, np.array([[0, 4], [0, 4], [0, 5.0]]), pos, vel, np.zeros((64, 6)),
                        types=np.where(pos[:, 2] < 1, 2, 1))
    argv = ["dem", "profile", "broken.dump", "--geometry", "chute"]
    check_one_line(capfd, main(argv), argv, "broken.dump: non-finite position or velocity at step 0", 3)


EXPORT = [
    ("case", "--to case: a folder, not a file"),
    ("t2.csv", "--to t2.csv: its Table Schema t2.csv.schema.json is a folder, not a file"),
    ("nosuch/t.csv", "--to nosuch/t.csv: the folder nosuch does not exist"),
    ("FILE/t.csv", "--to FILE/t.csv: FILE is a file, not a folder"),
    # a FIFO stands for /dev/null, which the rename would replace (as root): never test on it
    ("fifo", "--to fifo: not a regular file"),
    ("", "--to is empty: give a file name"),
]


@pytest.mark.parametrize("to, fragment", EXPORT)
def test_data_export_destinations(capfd, files, to, fragment):
    # both destinations are checked before either is written: no <out>.tmp left, no half
    # pair (t2.csv was replaced before its schema failed)
    Path("t2.csv").write_text("old")
    Path("t2.csv.schema.json").mkdir()
    os.mkfifo("fifo")
    Path("ds/c1").mkdir(parents=True)
    Path("ds/c1/provenance.json").write_text("{}")  # a dataset of one case
    before = sorted(p.name for p in files.rglob("*"))
    argv = ["data", "export", "ds", "--to", to]
    check_one_line(capfd, main(argv), argv, fragment, 2)
    assert sorted(p.name for p in files.rglob("*")) == before and Path("t2.csv").read_text() == "old"


def test_the_battery_covers_every_sub_command():
    # the issue asks for at least 40 bad inputs across every sub-command
    assert len(MODEL) + len(DEM_RUN) + len(OTHER) + len(PROFILE) >= 40
    covered = {" ".join(a[:2] if a[0] in ("model", "dem") else a[:1]) for a, _ in MODEL + OTHER}
    covered |= {"dem run", "dem profile"}  # DEM_RUN and PROFILE
    assert {"model mu-s", "model friction", "model hstop", "model incline",
            "model shear-gravity", "model critical-friction", "figures", "dem run",
            "dem profile", "dem campaign", "validate", "calibrate"} <= covered, covered


# --- exit statuses other than 2 ----------------------------------------------------------

@needs_lammps
def test_a_failed_run_is_status_3(capfd, files, monkeypatch):
    from dem_inputs.engine import runner

    def failing(*args, **kwargs):
        raise RuntimeError("DEM run failed: Lost atoms: original 566 current 560 (see log.lammps)")

    monkeypatch.setattr(runner, "run", failing)
    argv = ["dem", "run", "chute", "--out", "r"]
    check_one_line(capfd, main(argv), argv, "DEM run failed: Lost atoms", 3)


def test_a_solver_that_does_not_converge_is_status_3(capfd, monkeypatch):
    from rheo_cli import model_cmd
    from rheo_model.errors import ConvergenceError

    def failing(*args, **kwargs):
        raise ConvergenceError("eq. 3.8 did not converge in 500 iterations", 1e-3)

    monkeypatch.setattr(model_cmd, "solve", failing)
    argv = ["model", "incline", "--theta", "24", "--h", "10"]
    check_one_line(capfd, main(argv), argv, "did not converge", 3)


def test_a_too_deep_bed_advises_the_commands_own_options(capfd, monkeypatch):
    # critical-friction has neither --mu0 nor --depth: its advice names neither
    from rheo_cli import model_cmd

    def deep(*args, **kwargs):
        raise RuntimeError("the bed would need to be deeper than 400 d ...; raise MAX_DEPTH")

    monkeypatch.setattr(model_cmd, "critical_friction", deep)
    argv = ["model", "critical-friction", "--p0", "1e12"]
    check_one_line(capfd, main(argv), argv, "--p0 1e+12: the answer would need a bed deeper than 400 d, "
                   "the deepest solved; give a smaller --p0 or a coarser --resolution", 2)


def test_ctrl_c_is_status_3(capfd, monkeypatch):
    from rheo_cli import model_cmd

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(model_cmd, "solve", interrupted)
    argv = ["model", "incline", "--theta", "24", "--h", "10"]
    check_one_line(capfd, main(argv), argv, "interrupted", 3)


def test_missing_lammps_is_status_4(capfd, files, monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "lammps" else real(name, *a))
    argv = ["dem", "run", "chute", "--out", "r"]
    check_one_line(capfd, main(argv), argv, "LAMMPS is not installed", 4)


def test_missing_mdanalysis_is_status_4(capfd, files, monkeypatch):
    import sys

    for name in [m for m in sys.modules if m == "validation.post.profiles" or m.startswith("MDAnalysis")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "MDAnalysis", None)  # import MDAnalysis -> ImportError
    argv = ["dem", "profile", "nosuch"]
    check_one_line(capfd, main(argv), argv, "a required package is not installed: MDAnalysis", 4)


def test_not_enough_memory_is_status_4(capfd, monkeypatch):
    from rheo_cli import model_cmd

    def hungry(*args, **kwargs):
        raise MemoryError("Unable to allocate 610. MiB")

    monkeypatch.setattr(model_cmd, "solve", hungry)
    argv = ["model", "incline", "--theta", "24", "--h", "10"]
    check_one_line(capfd, main(argv), argv, "not enough memory for this input", 4)


def test_a_bug_is_status_1_in_one_line(capfd, monkeypatch):
    from rheo_cli import model_cmd

    def buggy(*args, **kwargs):
        return None.u_surface

    monkeypatch.setattr(model_cmd, "solve", buggy)
    argv = ["model", "incline", "--theta", "24", "--h", "10"]
    check_one_line(capfd, main(argv), argv, "internal error (a bug", 1)
    monkeypatch.setenv("RHEO_TRACEBACK", "1")  # ...and the traceback on request
    assert main(argv) == 1 and "Traceback" in capfd.readouterr().err


def test_help_is_status_0(capfd):
    assert main(["model", "incline", "--help"]) == 0
    assert "--theta" in capfd.readouterr().out


# --- permissions ---------------------------------------------------------------------------

def test_read_only_out_is_refused_before_launching(capfd, files, monkeypatch):
    # root may write anywhere, so the check's view of the folder is forced: not writable
    monkeypatch.setattr(os, "access", lambda path, mode: False)
    argv = ["dem", "run", "chute", "--out", "ro/run"]
    check_one_line(capfd, main(argv), argv,
                   ["--out ro/run: ", "is not writable (permission denied)"], 2)


@needs_lammps
def test_permission_error_deep_inside_names_the_option(capfd, files, monkeypatch):
    # a PermissionError raised by the library while it writes under --out (here the
    # runner creating the run directory, after every check) names the option
    real = Path.mkdir

    def denied(self, *args, **kwargs):
        if "ro" in self.parts:
            raise PermissionError(errno.EACCES, "Permission denied", str(self))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "mkdir", denied)
    argv = ["dem", "run", "chute", "--out", "ro/run"]
    check_one_line(capfd, main(argv), argv, "--out ro/run: permission denied", 2)


def without_permission_override():
    """The command prefix that runs a process under the kernel's file permission checks:
    none for a user; for root (as in CI), setpriv (util-linux) dropping CAP_DAC_OVERRIDE and
    CAP_DAC_READ_SEARCH, with which root writes into read-only folders. The uid stays 0, so
    root's own files (the interpreter, the checkout, tmp_path) stay readable."""
    if os.geteuid() != 0:
        return []
    setpriv = shutil.which("setpriv")
    assert setpriv, "as root this test needs setpriv (util-linux) to drop CAP_DAC_OVERRIDE"
    return [setpriv, "--inh-caps=-all", "--bounding-set=-dac_override,-dac_read_search"]


def test_write_checks_its_file_before_computing(capfd, files, monkeypatch):
    # `rheo dem hstop --data DIR --write`: said in terms of --data, before the table is made
    # (was: "no such file or folder (at /proc/hstop_bisection.json.tmp)", after it)
    from validation.campaigns import bisection

    def computed(*args, **kwargs):
        raise AssertionError("the table was computed before --data was checked")

    monkeypatch.setattr(bisection, "bisection_table", computed)
    Path("dd/hstop_bisection.json").mkdir(parents=True)
    argv = ["dem", "hstop", "--data", "dd", "--write"]
    check_one_line(capfd, main(argv), argv, "--data dd: dd/hstop_bisection.json is a folder, not a file", 2)
    monkeypatch.setattr(os, "access", lambda path, mode: False)
    argv = ["dem", "hstop", "--data", "case", "--write"]
    check_one_line(capfd, main(argv), argv, "--data case: case is not writable (permission denied)", 2)


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs Linux's /dev/full")
def test_a_full_disk_on_stdout_names_stdout(tmp_path):
    # was: "rheo: error: [Errno 28] No space left on device" (which file?)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    with open("/dev/full", "w") as full:
        done = subprocess.run([sys.executable, "-m", "rheo_cli.main", "model", "mu-s", "--json"], stdout=full,
                              stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path, timeout=600)
    check_output("", done.stderr, done.returncode, [], "stdout (the command's output): no space left on the device", 4)


def test_really_read_only_out(files):
    # a real 0555 folder, refused by the kernel's permission check rather than a stub
    Path("ro").mkdir(mode=0o555)
    argv = ["figures", "--out", "ro/figs"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([*without_permission_override(), sys.executable, "-m", "rheo_cli.main", *argv],
                          capture_output=True, text=True, env=env, timeout=600)  # a hang, not load
    check_output(done.stdout, done.stderr, done.returncode, argv,
                 ["--out ro/figs: ", f"{files / 'ro'} is not writable (permission denied)"], 2)
    assert not Path("ro/figs").exists()


# --- JSON: inf is not NaN --------------------------------------------------------------------

def test_json_tells_never_from_undefined():
    from rheo_cli.output import jsonable

    data = json.loads(json.dumps(jsonable({"a": [np.inf, -np.inf, np.nan, 1.5],
                                           "b": np.float64(np.inf)}), allow_nan=False))
    assert data == {"a": ["inf", "-inf", None, 1.5], "b": "inf"}
    assert np.array_equal(np.array(data["a"][:2] + data["a"][3:], dtype=float),
                          [np.inf, -np.inf, 1.5])


@needs_mda
def test_calibrate_a_provenance_that_is_a_list(capfd, files):
    argv = ["calibrate", "list"]
    check_one_line(capfd, main(argv), argv, "list/provenance.json", 2)
