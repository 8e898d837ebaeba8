"""The split-bottom field (validation/post/split_field.py): the fold of the two zones onto
one, the erf fit of the zone width on a synthetic dump of known W, p(z) against the weight
above on synthetic stresses, the dump field against the deck's in-situ profile_yz.chunk on
a short LAMMPS run, the campaign's field.json, and the command's bad inputs."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.special import erf

from rheo_cli.main import main
from rheo_model.units import RHO_P
from support.synthetic import write_run
from validation.campaigns import dataset, jobs
from validation.post.dumps import PROVENANCE_NAME
from validation.post.split_field import field_run, split_distance

V, W0, LX, LY, H = 0.04, 2.0, 4.0, 20.0, 6
NOISE = 0.004    # sqrt(g d): each grain's velocity fluctuation about the profile


def zone_velocity(y, width=W0):
    """u_x of the synthetic cell written zone by zone, without split_distance: the split at
    ly/4 has the +v/2 half above it in y, the one at 3 ly/4 below it."""
    near_first = y < LY / 2
    return np.where(near_first, V / 2 * erf((y - LY / 4) / width), V / 2 * erf((3 * LY / 4 - y) / width))


def lattice_frame(rng, step, zone=None, anisotropy=1.0, width=W0):
    """One frame: grains on layers z = 0.5, 1.5, ... (one grain per d^2 per layer, x on a
    lattice, y at random; `zone` "first"/"second" puts them all in the half-cell of that split),
    vx = zone_velocity + noise, and per-atom virials c_sa = -stress x volume (the volume of
    the packing each grain stands for, 1 d^3) with sigma_zz = the weight of the grains above
    the centre (rho_p g: half the grain's own volume and the whole layers above, pi/6 d per
    layer) and sigma_xx = sigma_yy = anisotropy x sigma_zz."""
    x, layer = np.meshgrid(np.arange(LX) + 0.5, np.arange(H), indexing="ij")
    x = np.repeat(x.ravel(), int(LY))
    layer = np.repeat(layer.ravel(), int(LY))
    low, high = {None: (0, LY), "first": (0, LY / 2), "second": (LY / 2, LY)}[zone]
    y = rng.uniform(low, high, len(x))
    z = layer + 0.5
    n = len(x)
    vx = zone_velocity(y, width) + NOISE * rng.standard_normal(n)
    volume = np.pi / 6
    szz = RHO_P * volume * (H - layer - 0.5)   # lj stress: rho_p g x grain volume above per d^2
    cell = 1.0    # d^3 per grain (1 d^2 per grain in each layer, layers 1 d apart)
    virial = -np.column_stack([anisotropy * szz, anisotropy * szz, szz, 0 * szz, 0 * szz, 0 * szz]) * cell
    return dict(step=step, box=np.array([[0, LX], [0, LY], [-1, H + 2]]),
                positions=np.column_stack([x, y, z]),
                velocities=np.column_stack([vx, np.zeros(n), np.zeros(n)]), virial=virial)


def write_insitu_field(path, frames, bin=0.5):
    """profile_yz.chunk as the deck's fix ave/chunk writes it (bin/2d y z lower, LAMMPS
    coordinates from the box's lower corner), one output per frame after the first, each
    the frame's own count-weighted vx per bin."""
    with open(path, "w") as f:
        f.write("# Chunk-averaged data for fix profyz and group flow\n"
                "# Timestep Number-of-chunks Total-count\n"
                "# Chunk Coord1 Coord2 Ncount vx density/number c_sa[1] c_sa[2] c_sa[3] "
                "c_sa[4] c_sa[5] c_sa[6]\n")
        for frame in frames[1:]:
            (y_lo, y_hi), (z_lo, z_hi) = frame["box"][1], frame["box"][2]
            y_edges, z_edges = np.arange(y_lo, y_hi + 1e-9, bin), np.arange(z_lo, z_hi + 1e-9, bin)
            y, z = frame["positions"][:, 1], frame["positions"][:, 2]
            count = np.histogram2d(y, z, (y_edges, z_edges))[0]
            momentum = np.histogram2d(y, z, (y_edges, z_edges), weights=frame["velocities"][:, 0])[0]
            vx = np.divide(momentum, count, out=np.zeros_like(count), where=count > 0)
            f.write(f"{frame['step']} {count.size} {count.sum():g}\n")
            yc, zc = np.meshgrid((y_edges[1:] + y_edges[:-1]) / 2, (z_edges[1:] + z_edges[:-1]) / 2,
                                 indexing="ij")
            for k, row in enumerate(zip(yc.ravel(), zc.ravel(), count.ravel(), vx.ravel()), 1):
                f.write(f"  {k} {row[0]:g} {row[1]:g} {row[2]:g} {row[3]:.9g} 0 0 0 0 0 0 0\n")


def split_run(path, n_frames=10, seed=1, widen=0.0, **frame):
    """A finished, steady split-bottom run directory of synthetic lattice frames, with its
    in-situ field (write_insitu_field); the zone's width grows by `widen` W0 over the frames."""
    rng = np.random.default_rng(seed)
    frames = [lattice_frame(rng, 1000 * k, width=W0 * (1 + widen * k / n_frames), **frame)
              for k in range(n_frames + 1)]
    write_run(path, frames)
    write_insitu_field(Path(path) / "profile_yz.chunk", frames)
    record = json.loads((Path(path) / PROVENANCE_NAME).read_text())
    record.update(deck="split_bottom", parameters=dict(v=V, lx=LX, ly=LY, h=H, bin=0.5),
                  geometry={"z_base": 0.0, "lx": LX, "ly": LY, "h": H})
    (Path(path) / PROVENANCE_NAME).write_text(json.dumps(record))
    return path


def test_split_distance_folds_the_two_splits_onto_one_signed_coordinate():
    # an independent statement of the fold: +v/2 side positive at both splits, periodic
    a = np.array([0.3, 1.7, 4.9])
    for y, s in ((LY / 4 + a, a), (LY / 4 - a, -a), (3 * LY / 4 - a, a), (3 * LY / 4 + a, -a)):
        assert split_distance(y, LY) == pytest.approx(s)
        assert split_distance(y + LY, LY) == pytest.approx(s)
        assert split_distance(y - 3 * LY, LY) == pytest.approx(s)


def test_each_zone_alone_folds_onto_the_same_field(tmp_path):
    # the two zones' halves of the box, each written with its own formula, give the same
    # folded field within its errors; a fold with the second split's sign wrong would
    # give u(-y') there: the difference would be 2u, tens of errors in the zone
    first = field_run(split_run(tmp_path / "first", zone="first"))
    second = field_run(split_run(tmp_path / "second", zone="second", seed=2))
    both = np.isfinite(first.u) & np.isfinite(second.u)
    z = (first.u - second.u)[both] / np.hypot(first.u_err, second.u_err)[both]
    assert both.sum() > 50
    assert np.mean(z ** 2) < 2.0     # same field: about 1 (5 blocks: t with 4 dof, mean square 2)
    assert np.mean(((first.u + second.u) / np.hypot(first.u_err, second.u_err))[both] ** 2) > 50


def test_the_fit_recovers_the_zone_width(tmp_path):
    field = field_run(split_run(tmp_path / "run"))
    # W0 at the surface and at every fitted height, within 3 errors (the bins average erf
    # over 0.5 d: a bias of (0.5/W0)^2/24 ~ 0.3 %, well below the errors)
    assert abs(field.W_surface - W0) < 3 * field.W_surface_err
    fitted = np.isfinite(field.W_z)
    assert fitted.sum() >= 4
    assert np.all(np.abs(field.W_z[fitted] - W0) < 3 * field.W_z_err[fitted])
    assert abs(field.y_c_surface) < 3 * field.y_c_surface_err       # the cell's symmetry
    assert field.W_surface_err < 0.1 * W0                             # and the fit resolves W
    # grains independent from bin to bin: the fits to each block alone scatter as the fit's
    # error says (a ratio within 3: an error from 5 blocks is itself uncertain by ~35 %)
    assert 1 / 3 < field.W_surface_blocks_err / field.W_surface_err < 3
    assert 1 / 3 < field.y_c_surface_blocks_err / field.y_c_surface_err < 3
    assert field.zones_separate and field.half_cell == LY / 4
    # the folded field holds both zones' grains: ly/4 x lx x (one layer) per bin row
    assert field.u.shape == (2 * int(LY / 4 / 0.5), len(field.z))
    d = field.to_dict()
    assert d["W_surface"] == field.W_surface and "lithostatic" in d


def test_lithostatic_pressure_on_synthetic_stresses(tmp_path):
    # isotropic stresses equal to the weight above each grain: on 1-d bins holding whole
    # layers the pipeline (c_sa -> stress over bin volume -> rho g d, and the weight from phi)
    # must agree to the dump's 9 digits in sigma_zz; p also holds the kinetic part of the
    # synthetic velocities, rho phi <vx^2>/3 ~ 1e-4 of p (about the y-averaged streaming
    # velocity: the erf profile's own spread is in it)
    field = field_run(split_run(tmp_path / "iso"), bin=1.0)
    litho = field.lithostatic
    assert litho["deviation_zz"] < 1e-6 and litho["deviation"] < 1e-3 and litho["holds"]
    assert 1e-5 < litho["kinetic_fraction"] < 1e-3
    assert field.p_lithostatic[0] == pytest.approx((H - 0.5) * np.pi / 6 / 0.6)
    # sigma_xx = sigma_yy = sigma_zz / 2: p = 2/3 of the weight, sigma_zz still the weight
    half = field_run(split_run(tmp_path / "aniso", anisotropy=0.5), bin=1.0).lithostatic
    assert half["deviation"] == pytest.approx(1 / 3, abs=1e-3) and not half["holds"]
    assert half["deviation_zz"] < 1e-6 and half["holds_zz"]
    assert half["lateral_ratio"] == pytest.approx(0.5, abs=1e-3) and litho["lateral_ratio"] == pytest.approx(1, abs=1e-3)


def finished_split_run(path, **record):
    """A finished split_run directory of 40 frames with a flat thermo.csv, dt 1e-2: the thermo
    spans t = 0-400, past the zone's formation (SplitBottom.FORMATION_DEPTHS h / v = 150), and
    a steady window from there holds 25 frames; `record` updates its provenance."""
    run_dir = split_run(path, n_frames=40)
    provenance = json.loads((run_dir / PROVENANCE_NAME).read_text())
    provenance.update(status="finished", last_step=40000, dt=1e-2, **record)
    (run_dir / PROVENANCE_NAME).write_text(json.dumps(provenance))
    rows = "\n".join(f"{s},{s * 1e-2},1e-4,0,0,-100,-5" for s in range(0, 40001, 100))
    (run_dir / "thermo.csv").write_text("step,time,ke,base_fx,base_fy,base_fz,split_fx\n" + rows + "\n")
    return run_dir


def test_process_case_writes_field_json_and_load_case_reads_it(tmp_path):
    # The run's own record says "not steady" (a runner's older criterion): the campaign
    # judges it again, and the field is measured on that verdict, not refused on the file's
    run_dir = finished_split_run(tmp_path / "runs" / "split_case", segments=[],
                                 steady={"reached": False, "from_step": None})
    (run_dir / "log.lammps").write_text("")
    case = {"name": "split_case", "purpose": "test", "overrides": {"steps": 40000},
            "steady_window": 0.1}
    out = tmp_path / "data"
    jobs.process_case(case, run_dir, out)
    loaded = dataset.load_case("split_case", out)
    assert loaded.field is not None and loaded.profile is None
    assert loaded.field["W_surface"] == pytest.approx(W0, abs=3 * loaded.field["W_surface_err"])
    # the in-situ field written from the dump's own frames: the same numbers to their
    # printed digits (z-scores against the velocities' precision floor below 1)
    check = loaded.field["insitu_check"]
    assert check["n_bins"] > 100 and check["max_z_score"] < 1


def test_every_geometry_measurement_is_processed():
    # a geometry whose measurement has no entry would fail in process_case at its first run
    from dem_inputs.geometries import GEOMETRIES
    from validation.post import MEASUREMENTS

    assert {g.measurement for g in GEOMETRIES.values()} <= set(MEASUREMENTS)
    assert GEOMETRIES["split_bottom"].measurement == "field"
    assert MEASUREMENTS["field"].file == "field.json"


def rheo(argv, capsys):
    status = main(argv)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_field_command_bad_inputs(tmp_path, capsys):
    # a folder that is not a run directory
    (tmp_path / "empty").mkdir()
    status, out, err = rheo(["dem", "field", str(tmp_path / "empty")], capsys)
    assert status == 2 and err.count("\n") == 1 and "no dump" in err
    # a run of another geometry
    chute = write_run(tmp_path / "chute", [lattice_frame(np.random.default_rng(0), 0)])
    status, out, err = rheo(["dem", "field", str(chute)], capsys)
    assert status == 2 and err.count("\n") == 1 and "'chute'" in err and "split_bottom" in err
    # a run not steady: refused, then averaged and flagged with --allow-unsteady
    run_dir = split_run(tmp_path / "unsteady")
    record = json.loads((run_dir / PROVENANCE_NAME).read_text())
    record["steady"] = {"reached": False, "from_step": None}
    (run_dir / PROVENANCE_NAME).write_text(json.dumps(record))
    status, out, err = rheo(["dem", "field", str(run_dir)], capsys)
    assert status == 2 and err.count("\n") == 1 and "steady state not reached" in err
    status, out, err = rheo(["dem", "field", str(run_dir), "--allow-unsteady", "--json"], capsys)
    assert status == 0 and "steady state not reached" in json.loads(out)["flags"]
    # numbers out of range, named by their option
    for flag, value in (("--bin", "0"), ("--blocks", "1"), ("--from-step", "-5")):
        status, out, err = rheo(["dem", "field", str(run_dir), flag, value], capsys)
        assert status == 2 and flag in err and err.count("\n") == 1


def test_field_command_summary(tmp_path, capsys):
    status, out, err = rheo(["dem", "field", str(split_run(tmp_path / "run"))], capsys)
    assert status == 0 and err == ""
    assert "W_surface = " in out and "zones separate" in out


@pytest.mark.dem
def test_insitu_field_matches_the_dump_on_a_short_lammps_run(tmp_path):
    # the deck's fix ave/chunk on bin/2d y z against the dump's frames, folded alike, over
    # the same window: a test of the fold, the bins' registration and the window, not of
    # steadiness (the run is far from steady); `rheo dem run` ends cleanly (exit 0) and
    # says that the run is not steady
    pytest.importorskip("lammps")
    from validation.post.dumps import open_dump, open_run
    from validation.post.split_field import insitu_check

    out = tmp_path / "sb"
    done = subprocess.run(
        [sys.executable, "-m", "rheo_cli.main", "dem", "run", "split-bottom", "--h", "3",
         "--box", "6", "26", "--settle-steps", "20000", "--steps", "40000",
         "--set", "dump_every=2000", "--set", "profile_every=2000", "--out", str(out), "--json"],
        capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-500:]
    assert json.loads(done.stdout)["deck"] == "split_bottom"
    assert "did not reach steady state: no field.json" in done.stderr
    run = open_run(out, None, allow_unsteady=True, measurement="field")
    universe, index = open_dump(run.dump)
    check = insitu_check(run, universe, index, n_blocks=10)
    # the same field: mean z^2 about (10 - 1)/(10 - 3) = 1.3 (t with 9 dof), less as the
    # dump's frames are among the in-situ samples (seen 0.7); 2.5 leaves room for the
    # scatter over ~190 correlated bins
    assert check.n_bins > 150 and check.chi2_dof < 2.5
    # and the comparison resolves a misregistration: the in-situ field one bin off in z or
    # in y (seen 6-11) or mirrored in y (a wrong fold's sign, seen 13)
    compared = np.isfinite(check.z_score)
    for shifted in (np.roll(check.u_insitu, 1, axis=1), np.roll(check.u_insitu, 1, axis=0),
                    -check.u_insitu[::-1]):
        with np.errstate(invalid="ignore", divide="ignore"):
            z = (check.u_dump - shifted) / check.difference_err
        keep = compared & np.isfinite(z)
        assert np.mean(z[keep] ** 2) > 4


def test_a_widening_zone_is_flagged_by_its_own_blocks(tmp_path):
    """The field's own steadiness (W_surface_drift over its blocks): a zone that widens by 40 %
    over the window is flagged, the steady one is not, and the drift read from the blocks is
    the written one within 3 sigma: the line's rise over the window, 0.4 W0, relative to the
    mean width 1.2 W0."""
    steady = field_run(split_run(tmp_path / "steady", n_frames=20))
    assert not any("drifts" in f for f in steady.flags)
    assert abs(steady.W_surface_drift) < 3 * steady.W_surface_drift_err
    widening = field_run(split_run(tmp_path / "widening", n_frames=20, widen=0.4))
    expected = 0.4 / 1.2
    assert abs(widening.W_surface_drift - expected) < 3 * widening.W_surface_drift_err
    assert any("surface W drifts" in f for f in widening.flags)


def test_the_surface_layer_moves_with_the_surface_continuously():
    """surface_weights: for a surface anywhere between two bin centres the layer holds
    SURFACE_LAYER of height and its weighted mean height is SURFACE_LAYER/2 below the surface
    (a mask of whole bins jumped by a bin at each centre, session 16)."""
    from validation.post.split_field import SURFACE_LAYER, surface_weights
    z = 0.25 + 0.5 * np.arange(12)
    for z_s in np.linspace(3.6, 4.4, 17):
        w = surface_weights(z, z_s, 0.5)
        assert w.sum() * 0.5 == pytest.approx(SURFACE_LAYER)
        assert np.sum(w * z) / w.sum() == pytest.approx(z_s - SURFACE_LAYER / 2)


def test_load_cases_measures_a_split_bottom_run_directory_by_its_field(tmp_path):
    """`rheo validate --runs` on a raw run directory (dump, provenance, thermo; no field.json):
    the pipeline takes the split-bottom's own measurement, the field (W = W0 within 3 errors),
    where it profiled every non-homogeneous run as a chute and refused this one (session 16)."""
    from validation.scoring.pipeline import load_cases

    finished_split_run(tmp_path / "runs" / "split_case")
    [case] = load_cases(tmp_path / "runs")
    assert case.profile is None and case.field is not None
    assert case.field["W_surface"] == pytest.approx(W0, abs=3 * case.field["W_surface_err"])
