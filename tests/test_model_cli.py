"""`rheo model …` and `rheo figures`: JSON contracts, errors, figures written from data."""
import json
import subprocess
import sys

import numpy as np
import pytest

from rheo_cli.main import main


def run_json(capsys, *argv):
    assert main(list(argv)) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1, "--json prints exactly one line: one JSON object"
    return json.loads(out)


def test_mu_s(capsys):
    assert run_json(capsys, "model", "mu-s", "--json")["mu_s"] == pytest.approx(0.337, abs=1e-3)
    assert run_json(capsys, "model", "mu-s", "--rheology", "local", "--mu-s", "0.4", "--json")["mu_s"] == 0.4


def test_friction(capsys):
    data = run_json(capsys, "model", "friction", "--I", "0.01", "0.1", "0.3", "--json")
    assert data["I"] == [0.01, 0.1, 0.3]
    assert len(data["mu"]) == 3 and data["mu"] == sorted(data["mu"])


def test_hstop(capsys):
    data = run_json(capsys, "model", "hstop", "--theta", "20", "24", "28", "--json")
    assert set(data) >= {"theta", "hstop", "hstop_minus_layer"}
    assert np.all(np.diff(data["hstop"]) < 0)
    low = run_json(capsys, "model", "hstop", "--theta", "15", "--json")
    # no flow at any thickness: JSON has no inf, the CLI writes "inf" (null is "undefined")
    assert low["hstop"] == ["inf"] and low["hstop_minus_layer"] == ["inf"]
    assert np.isinf(np.array(low["hstop"], dtype=float)).all()  # reads back as inf


def test_incline_profiles(capsys):
    nonlocal_ = run_json(capsys, "model", "incline", "--theta", "24", "--h", "10", "--json")
    local = run_json(capsys, "model", "incline", "--theta", "24", "--h", "10", "--rheology", "local", "--json")
    for data in (nonlocal_, local):
        assert set(data) >= {"z", "u", "gamma_dot", "u_surface", "u_mean", "froude", "flowing"}
        assert data["flowing"] and len(data["z"]) == len(data["u"]) == 80
    assert local["parameters"]["rheology"] == "local"
    stopped = run_json(capsys, "model", "incline", "--theta", "24", "--h", "2", "--json")
    assert stopped["flowing"] is False and stopped["u_surface"] == 0.0
    # u(h/2)/u_surface is 0/0 at rest: null (undefined), as shear-gravity's band_width, not 0.0
    assert stopped["shape_ratio"] is None and 0 < nonlocal_["shape_ratio"] < 1


def test_a_flag_twice_is_harmless(capsys):
    # only an option that takes a value is refused when repeated (tests/test_bad_input.py)
    assert run_json(capsys, "model", "mu-s", "--json", "--json")["mu_s"] == pytest.approx(0.337, abs=1e-3)


def test_shear_gravity(capsys):
    data = run_json(capsys, "model", "shear-gravity", "--p0", "20", "--mu0", "0.45", "--json")
    assert set(data) >= {"z", "u", "u_plate", "band_width", "tail_length", "flowing"}
    assert data["u"][0] < data["u_plate"] and data["band_width"] > 0


@pytest.mark.parametrize("rheology", ["nonlocal", "ngf", "local"])
def test_shear_gravity_without_stress_is_at_rest(capsys, rheology):
    # --mu0 0 is in the documented range (>= 0): every law answers "at rest", none crashes
    # (nonlocal: ARPACK on the zero kernel) or asks for a bed deeper than 400 d (ngf)
    for depth in ([], ["--depth", "20"]):
        data = run_json(capsys, "model", "shear-gravity", "--p0", "20", "--mu0", "0", "--rheology",
                        rheology, *depth, "--json")
        assert data["flowing"] is False and data["u_plate"] == 0.0 and set(data["gamma_dot"]) == {0.0}


def test_parameters_reach_the_model(capsys):
    base = run_json(capsys, "model", "incline", "--theta", "24", "--h", "10", "--json")
    other = run_json(capsys, "model", "incline", "--theta", "24", "--h", "10", "--alpha", "2.5",
                     "--mu2", "0.65", "--i0", "0.3", "--phi", "0.58", "--resolution", "6", "--json")
    assert other["parameters"] == {"rheology": "nonlocal", "mu2": 0.65, "i0": 0.3, "alpha": 2.5,
                                   "phi": 0.58, "geometry": "incline", "theta": 24.0, "h": 10.0, "density": 1.0}
    assert other["resolution"] == 6 and other["u_surface"] != base["u_surface"]


def test_ngf_commands(capsys):
    # The examples: profiles on both geometries, hstop within 1 % of
    # (π/2)A/√(tanθ − μs) and no flow at h = 2 < hstop(24°) = 3.0 d.
    incline = run_json(capsys, "model", "incline", "--rheology", "ngf", "--theta", "24", "--h", "10", "--json")
    assert incline["flowing"] and len(incline["z"]) == 80 and incline["u_surface"] > 0
    assert incline["parameters"] == {"rheology": "ngf", "mu_s": 0.3819, "b": 0.9377, "a": 0.48, "phi": 0.6,
                                     "bc": "dirichlet-base", "geometry": "incline", "theta": 24.0, "h": 10.0, "density": 1.0}
    plate = run_json(capsys, "model", "shear-gravity", "--rheology", "ngf", "--p0", "20", "--mu0", "0.45", "--json")
    assert plate["flowing"] and plate["band_width"] > 0 and plate["tail_length"] > 0
    stop = run_json(capsys, "model", "hstop", "--rheology", "ngf", "--theta", "22", "24", "28", "--json")
    closed = 0.5 * np.pi * 0.48 / np.sqrt(np.tan(np.radians([22.0, 24.0, 28.0])) - 0.3819)
    assert stop["hstop"] == pytest.approx(closed, rel=0.01)
    stopped = run_json(capsys, "model", "incline", "--rheology", "ngf", "--theta", "24", "--h", "2", "--json")
    assert stopped["flowing"] is False and stopped["u_surface"] == 0.0
    assert stopped["shape_ratio"] is None
    zero_flux = run_json(capsys, "model", "hstop", "--rheology", "ngf", "--bc", "zero-flux", "--theta", "24", "--json")
    assert zero_flux["hstop"] == [0.0]
    other = run_json(capsys, "model", "incline", "--rheology", "ngf", "--theta", "24", "--h", "10", "--mu-s", "0.4",
                     "--b", "1.1", "--a", "0.3", "--json")
    assert other["parameters"]["mu_s"] == 0.4 and other["parameters"]["a"] == 0.3
    assert run_json(capsys, "model", "mu-s", "--rheology", "ngf", "--json")["mu_s"] == 0.3819


@pytest.mark.parametrize("argv, fragment", [
    (["model", "incline", "--rheology", "ngf", "--theta", "24", "--h", "10", "--alpha", "3"],
     "--alpha does not apply to --rheology ngf"),
    (["model", "hstop", "--theta", "24", "--bc", "zero-flux"], "--bc does not apply to --rheology nonlocal"),
    (["model", "mu-s", "--mu-s", "0.3"], "--mu-s does not apply to --rheology nonlocal"),
    (["model", "mu-s", "--rheology", "local", "--a", "0.3"], "--a does not apply to --rheology local"),
    (["model", "incline", "--rheology", "ngf", "--theta", "24", "--h", "10", "--a", "0"],
     "--a = 0 is outside the allowed range: a finite number > 0"),
    (["model", "incline", "--theta", "95", "--h", "10"], "--theta = 95 is outside the allowed range: a finite number in (0, 90)"),
    (["model", "incline", "--theta", "24", "--h", "0"], "--h = 0 is outside the allowed range: a finite number > 0"),
    (["model", "incline", "--theta", "33", "--h", "10"], "--theta = 33 is outside the allowed range for --rheology nonlocal"),
    (["model", "shear-gravity", "--p0", "-1", "--mu0", "0.4"], "--p0 = -1 is outside the allowed range: a finite number > 0"),
    (["model", "mu-s", "--alpha", "-1"], "--alpha = -1 is outside the allowed range: a finite number > 0"),
    (["model", "mu-s", "--i0", "0"], "--i0 = 0 is outside the allowed range"),
    (["model", "incline", "--theta", "24", "--h", "10", "--resolution", "1"], "--resolution = 1 is outside the allowed range: a finite number >= 4"),
])
def test_errors_are_one_line_with_the_parameter(capsys, argv, fragment):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("rheo: error:") and fragment in err and err.count("\n") == 1


def test_console_script_and_figures(tmp_path):
    # Through the installed console script, as a user runs it; figures are drawn from
    # the JSON they write, so both must exist and the PNG must be a real image.
    out = tmp_path / "figs"
    proc = subprocess.run([sys.executable, "-m", "rheo_cli.main", "figures", "--out", str(out), "--json"],
                          capture_output=True, text=True, check=True)
    listing = json.loads(proc.stdout)
    for name in ("figure4", "figure5b", "figure6", "figure7b", "figure8"):
        data = json.loads((out / f"{name}.json").read_text())
        assert data["parameters"]["alpha"] == 3.3
        png = (out / f"{name}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
        assert str(out / f"{name}.png") in listing["files"]
    # NGF beside the self-activated model in fig. 5b: its hstop falls with theta, as
    # (pi/2) A / sqrt(tan theta - mu_s) does (the README advertises it)
    fig5 = json.loads((out / "figure5b.json").read_text())
    ngf = np.array(fig5["hstop_ngf"], float)
    flowing = np.isfinite(ngf)
    assert flowing.sum() > 10 and np.all(np.diff(ngf[flowing]) < 0)
    # progress on stderr, one line per figure; stdout stays the JSON
    assert proc.stderr.count("figures: [") == 5


def test_a_reader_that_stops_reading_is_not_an_error():
    """`rheo ... | head -1`: stdout's reader gone before the output is written (EPIPE) ends
    the command quietly, exit 0, with nothing on stderr."""
    import subprocess
    import sys
    from pathlib import Path

    rheo = Path(sys.executable).parent / "rheo"
    proc = subprocess.Popen([str(rheo), "model", "hstop", "--theta", "22", "24"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader leaves before a line is written
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0 and err == b"", err


def model_commands_of(parser):
    """`rheo model`'s sub-commands, in the order `rheo model --help` lists them."""
    import argparse

    def sub(p):
        return next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))

    return list(sub(sub(parser).choices["model"]).choices)


TOY_COMMAND = '''\
"""A toy geometry's own `rheo model` command: one module of rheo_cli.model_commands."""
from rheo_cli.model_options import grid_option, rheology_from, rheology_options
from rheo_cli.output import emit


def register_cli(sub):
    p = sub.add_parser("toy-ring", help="a toy geometry's command")
    p.add_argument("--width", type=float, required=True)
    rheology_options(p)
    grid_option(p)
    p.set_defaults(func=lambda args: emit({"width": args.width, "law": rheology_from(args).name}, args.json))
'''


def test_each_geometry_module_registers_its_own_model_command(tmp_path, monkeypatch, capsys, request):
    from rheo_cli import model_commands
    from rheo_cli.main import build_parser

    every = ["mu-s", "friction", "hstop", "incline", "shear-gravity", "split-bottom", "critical-friction"]
    assert model_commands_of(build_parser()) == every
    (tmp_path / "toy_ring.py").write_text(TOY_COMMAND)
    monkeypatch.setattr(model_commands, "__path__", [*model_commands.__path__, str(tmp_path)])
    request.addfinalizer(lambda: sys.modules.pop("rheo_cli.model_commands.toy_ring", None))
    assert model_commands_of(build_parser()) == [*every[:-1], "toy-ring", every[-1]]
    assert run_json(capsys, "model", "toy-ring", "--width", "3", "--rheology", "ngf", "--json") == {
        "width": 3.0, "law": "ngf"}
