"""Input rejection before launch, and the run-judging and file-cutting logic (no LAMMPS)."""
import numpy as np
import pytest

from dem_inputs import decks
from dem_inputs.engine import monitor, rundir
from dem_inputs.engine.checks import check, processor_grid
from rheo_cli.main import main


@pytest.mark.parametrize("deck, change, word", [
    ("chute", {"theta": 0}, "theta"), ("chute", {"theta": 90}, "theta"),
    ("chute", {"h": 0}, "h"), ("chute", {"h": -3}, "h"),
    ("chute", {"lx": 2}, "lx"), ("chute", {"ly": 3.5}, "ly"),
    ("chute", {"dt": 0.001}, "dt"), ("chute", {"poly": 0.9}, "poly"),
    ("chute", {"contact": "lj"}, "contact"), ("chute", {"steps": 1.5}, "steps"),
    ("chute", {"profile_every": 150}, "profile_every"),
    ("shear_gravity", {"p0": 0}, "p0"), ("shear_gravity", {"p0": -1}, "p0"),
    ("shear_gravity", {"drive": "stress", "mu0": 1.0}, "mu0"),
    ("shear_gravity", {"drive": "velocity", "us": -1}, "us"),
    ("chute", {"base": "smooth"}, "base"), ("chute", {"base_slice_lo": 9}, "base_slice_lo"),
    ("chute", {"h": "inf"}, "h"), ("chute", {"theta": "nan"}, "theta"),
    ("simple_shear", {"inertial_number": 0}, "inertial_number"),
    ("simple_shear", {"inertial_number": -0.1}, "inertial_number"),
    ("simple_shear", {"inertial_number": 3}, "inertial_number"),
    ("simple_shear", {"p0": 0}, "p0"), ("simple_shear", {"n_grains": 50}, "n_grains"),
    ("simple_shear", {"thermo_every": 105, "deform_every": 10}, "thermo_every"),
    ("simple_shear", {"control": "strain"}, "control"),
    ("simple_shear", {"control": "volume"}, "phi_target"),          # phi_target 0: not set
    ("simple_shear", {"control": "volume", "phi_target": 0.8}, "phi_target"),
])
def test_impossible_input_is_rejected_with_its_name(deck, change, word):
    with pytest.raises(ValueError, match=word):
        check(deck, {**decks.defaults(deck), **change})


def test_cores_must_fit_the_box():
    assert processor_grid(10, 10, 4) == (2, 2)
    assert processor_grid(20, 10, 2) == (2, 1)
    assert processor_grid(10, 10, 7) is None      # 7 x 1 leaves 1.4 d sub-domains
    with pytest.raises(ValueError, match="cores = 36"):
        check("chute", decks.defaults("chute"), cores=36)


def test_cli_reports_bad_input_without_launching(tmp_path, capsys):
    assert main(["dem", "run", "chute", "--theta", "95", "--out", str(tmp_path / "r")]) == 2
    assert "theta" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
    assert main(["dem", "run", "shear-gravity", "--mu0", "1.5", "--out", str(tmp_path)]) == 2
    assert main(["dem", "run", "chute", "--set", "nope=1", "--out", str(tmp_path)]) == 2


def test_simple_shear_cli_refuses_bad_rate_and_strain(tmp_path, capsys):
    for args, word in ((["--inertial-number", "0"], "inertial_number"),
                       (["--inertial-number=-1e-3"], "inertial_number"),
                       (["--inertial-number", "0.1", "--strain", "0"], "strain"),
                       (["--inertial-number", "0.1", "--strain=-2"], "strain"),
                       (["--inertial-number", "0.1", "--strain", "inf"], "strain")):
        assert main(["dem", "run", "simple-shear", "--p0", "17.45", *args,
                     "--out", str(tmp_path / "r")]) == 2
        err = capsys.readouterr().err
        assert word in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()


def test_strain_sets_the_steps():
    from rheo_cli.dem_cmd import steps_for_strain
    # gammadot = I sqrt(phi p0) = 0.01 sqrt(0.6 * 15) = 0.03: a strain of 3 is 100 time units
    assert steps_for_strain("simple_shear", {"p0": 15, "inertial_number": 0.01}, 3.0) == 1_000_000


ONDEM_H14 = decks.DECK_DIR / "ondem" / "H14.data.0"


def test_ondem_file_gives_box_base_and_thickness():
    from dem_inputs.engine.initial import read_initial
    init = read_initial(ONDEM_H14)
    assert init.box == (0.0, 20.0, 0.0, 10.0)
    assert init.is_base.sum() == 289 and init.n_flow == 2800      # N - 289 = 200 H
    assert np.all(init.radii == 0.5)
    zlo, zhi = init.z_range()  # z sized from the particles, not from the header's 0-16.8
    assert zlo < -1.2 and zhi > 22.6
    # h = (pi/6) H / phi = 0.8727 H at phi = 0.6
    assert init.thickness(0.6) == pytest.approx(np.pi / 6 * 14 / 0.6, rel=1e-12)


@pytest.mark.parametrize("text, word", [
    ("3 0 0 0 0 20 10 16.8\n1 2 3 0 0 0\n1 2 3 0 0 0\n1 2 3 0 0 0\n", "columns"),
    ("2 0 0 0 0 20 10 16.8\n" + "1 2 0 0 0 0 0.5 0 0 0 0 0 0 0\n" * 2, "no flowing grains"),
    ("5 0 0 0 0 20 10 16.8\n" + "1 2 0 0 0 0 0.5 0 0 0 0 0 0 0\n" * 3, "announces 5"),
    ("LAMMPS data\n\n2 atoms\n0 10 xlo xhi\n0 10 ylo yhi\n0 10 zlo zhi\n\nAtoms # sphere\n\n"
     "1 1 1 1.9 5 5 5\n2 1 1 1.9 5 5 7\n", "base type 2"),
])
def test_bad_initial_file_is_refused(tmp_path, text, word):
    from dem_inputs.engine.initial import read_initial
    path = tmp_path / "bad.data"
    path.write_text(text)
    with pytest.raises(ValueError, match=word):
        read_initial(path)


def test_initial_cli_refuses_a_bad_file_before_launching(tmp_path, capsys):
    bad = tmp_path / "bad.data.0"
    bad.write_text("3 0 0 0 0 20 10 16.8\n1 2 3\n1 2 3\n1 2 3\n")
    assert main(["dem", "run", "chute", "--initial", str(bad), "--theta", "21",
                 "--out", str(tmp_path / "r")]) == 2
    assert "columns" in capsys.readouterr().err
    assert not (tmp_path / "r" / "provenance.json").exists()


def test_lammps_data_round_trip(tmp_path):
    from dem_inputs.engine.initial import read_initial, write_lammps
    init = read_initial(ONDEM_H14)
    write_lammps(init, tmp_path / "h14.data")
    again = read_initial(tmp_path / "h14.data")
    assert np.array_equal(again.is_base, init.is_base)
    assert np.allclose(again.positions, init.positions, atol=1e-12)
    assert again.box == init.box


def test_contact_sets_name_the_tangential_damping():
    assert decks.contact_set("silbert") == {"gammat_gamman": 0.0}
    chute = decks.defaults("chute")
    assert decks.contact_set_of({**chute, "gammat_gamman": 1.0}, "chute") == "ondem"
    assert decks.contact_set_of({**chute, "gammat_gamman": "0.5"}, "chute") == "project"
    assert decks.contact_set_of({**chute, "gammat_gamman": 0.3}, "chute") == "custom"
    # every variable of the contact law counts, not only the one the sets differ in:
    # --contact ondem --set kn=1000 is no longer recorded as 'ondem'
    for change in ({"kn": 1000.0}, {"mu": 0.3}, {"damping": "tsuji"}, {"contact": "hertz"}):
        assert decks.contact_set_of({**chute, "gammat_gamman": 1.0, **change}, "chute") == "custom"
    assert decks.contact_set_of({"gammat_gamman": 1.0}, "chute") == "custom"  # the law unknown
    with pytest.raises(ValueError, match="project, silbert, ondem"):
        decks.contact_set("hertz")


def test_elastic_arrest_is_stricter():
    """KE per grain 1e-6 is at rest by the KE test (< 1e-5) but not by MercuryDPM's, when
    the elastic energy per grain is 1e-2 (ratio 1e-4 > 1e-5)."""
    t = np.arange(0, 20, 0.1)
    rows = {"time": t, "ke": np.full_like(t, 1e-6), "elastic": np.full_like(t, 1e-2)}
    assert monitor.arrested(rows, "ke") and not monitor.arrested(rows, "elastic")
    assert monitor.arrested({**rows, "ke": np.full_like(t, 1e-8)}, "elastic")
    with pytest.raises(ValueError, match="elastic"):
        monitor.arrested({"time": t, "ke": rows["ke"]}, "elastic")


def test_a_layer_without_contacts_is_moving_by_the_elastic_test_and_says_nothing():
    """A thin layer in flight has no contact: elastic = 0. KE / tiny overflowed, and numpy's
    RuntimeWarning landed in the campaign's output (26 deg, h = 1.75); the ratio is inf
    (or huge), so the layer is moving, and no warning is raised."""
    import warnings

    t = np.arange(0, 20, 0.1)
    rows = {"time": t, "ke": np.full_like(t, 10.0), "elastic": np.zeros_like(t)}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert not monitor.arrested(rows, "elastic")
        series, threshold = monitor.arrest_measure(rows, "elastic")
    assert np.all(series > threshold)


def test_probe_roughness_of_a_square_layer():
    """A square layer of touching unit grains: a unit probe rests at the top of a grain
    (z = 1) above a centre and at z = sqrt(1 - 1/2) = 0.707 above a hole (hole corner to
    centre 1/sqrt 2): a spread of ~0.1 d; a flat-topped single grain per cell is smoother."""
    from dem_inputs.engine.roughness import probe_heights, roughness
    g = np.arange(10) + 0.5
    centres = np.array([(x, y, 0.0) for x in g for y in g])
    h = probe_heights(centres, np.full(100, 0.5), (0, 10, 0, 10))
    assert h.max() == pytest.approx(1.0, abs=1e-3) and h.min() == pytest.approx(np.sqrt(0.5), abs=0.01)
    assert roughness(centres, np.full(100, 0.5), (0, 10, 0, 10))["grains_per_area"] == 1.0


def test_failure_arrest_and_steady_criteria():
    t = np.arange(0, 40, 0.01)
    rows = {"step": t / 1e-4, "time": t, "ke": np.ones_like(t)}
    assert monitor.failure(rows, kn=2e5) is None
    assert "non-finite" in monitor.failure({**rows, "ke": np.r_[rows["ke"][:-1], np.nan]}, 2e5)
    assert "kinetic energy" in monitor.failure({**rows, "ke": rows["ke"] * 2e3}, 2e5)
    assert monitor.arrested({"time": t, "ke": np.full_like(t, 1e-6)})
    early = t[t < 5]
    assert not monitor.arrested({"time": early, "ke": np.full_like(early, 1e-6)})  # too early to tell
    ramp = np.minimum(t / 10, 1) + 0.01 * np.sin(7 * t)
    reached, from_step = monitor.steady_state(rows["step"], t, [ramp], window=10, tol=0.05)
    assert reached and 5 / 1e-4 < from_step < 12 / 1e-4
    assert not monitor.steady_state(rows["step"], t, [t], window=10, tol=0.05)[0]


DUMP_FRAME = "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp ff\n" \
             "0 1\n0 1\n0 1\nITEM: ATOMS id type\n1 1\n"


def test_outputs_are_cut_back_to_the_restart_step(tmp_path):
    (tmp_path / "thermo.csv").write_text("step,time,ke\n0,0,1\n100,0.01,2\n200,0.02,3\n")
    (tmp_path / "dump.lammpstrj").write_text("".join(DUMP_FRAME.format(s) for s in (0, 100, 200)))
    head = "# a\n# b\n# c\n"
    (tmp_path / "profile.chunk").write_text(head + "100 1 5\n  1 0.25 5\n" + head + "200 1 5\n  1 0.25 4\n")
    rundir.cut_outputs(tmp_path, 100)
    assert rundir.read_thermo(tmp_path / "thermo.csv")["step"].tolist() == [0, 100]
    assert (tmp_path / "dump.lammpstrj").read_text() == DUMP_FRAME.format(0) + DUMP_FRAME.format(100)
    assert (tmp_path / "profile.chunk").read_text() == head + "100 1 5\n  1 0.25 5\n"
    (tmp_path / "thermo.resume.csv").write_text("step,time,ke\n100,0.01,9\n200,0.02,4\n")
    rundir.merge_thermo(tmp_path)
    assert rundir.read_thermo(tmp_path / "thermo.csv")["ke"].tolist() == [1, 2, 4]


def test_a_run_directory_is_run_by_one_process_at_a_time(tmp_path):
    import fcntl

    from dem_inputs.engine import runner

    with open(tmp_path / "run.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)  # another runner holds it
        with pytest.raises(runner.RunInUse, match="another process"):
            runner.run("chute", tmp_path, {"h": 3, "steps": 10}, progress=None)


def test_steady_state_rejects_a_slow_drift_and_a_window_too_noisy_to_tell():
    # KE rising 0.2 % per time unit: +12 % over a 60-unit window (seen on a 22 deg chute
    # whose four 7.5-unit block means stayed within 5 %). A flat series with 2 % noise
    # passes; the same with 25 % noise cannot bound its drift to 5 % and does not.
    t = np.arange(0, 150, 0.01)
    rng = np.random.default_rng(0)
    noise = rng.standard_normal(len(t))
    drifting = 5.0 * (1 + 0.002 * t) + 0.1 * noise
    step = np.arange(len(t)) * 100
    assert monitor.steady_state(step, t, [drifting], 60.0, 0.05) == (False, None)
    change, error = monitor.drift(drifting[t >= 90])
    assert change == pytest.approx(0.12 / 1.24, abs=0.01) and error < 0.01
    reached, from_step = monitor.steady_state(step, t, [5.0 + 0.1 * noise], 60.0, 0.05)
    assert reached and from_step == 0
    # White noise averages out within a block: give the noisy series a 10-unit correlation
    # time (a slow random walk pulled back to its mean), like a thin layer's KE.
    slow = np.zeros(len(t))
    for i in range(1, len(t)):
        slow[i] = slow[i - 1] * (1 - 0.001) + 0.0112 * noise[i]   # std 0.25, tau = 10 units
    assert monitor.steady_state(step, t, [5.0 * (1 + slow)], 60.0, 0.05)[0] is False


def test_a_fluctuating_geometry_takes_a_noisy_window_but_not_a_drifting_one():
    """accept_noisy (Geometry.fluctuating: the split-bottom's half_vx): the slowly wandering
    flat series of the test above (std 25 %, tau = 10 units: its drift not known to 2.5 %)
    is steady only with it; a series rising 24 % over the last 60 units, with the same wandering
    scaled to 3 % (the split-bottom's), is not steady either way: the test still sees a
    drift beyond 5 % at 2 sigma. The split-bottom descriptor is the one fluctuating geometry,
    and its provenance's criterion says so."""
    from dem_inputs.geometries import GEOMETRIES

    t = np.arange(0, 150, 0.01)
    rng = np.random.default_rng(0)
    noise = rng.standard_normal(len(t))
    slow = np.zeros(len(t))
    for i in range(1, len(t)):
        slow[i] = slow[i - 1] * (1 - 0.001) + 0.0112 * noise[i]
    step = np.arange(len(t)) * 100
    wandering = 5.0 * (1 + slow)
    assert monitor.steady_state(step, t, [wandering], 60.0, 0.05)[0] is False
    assert monitor.steady_state(step, t, [wandering], 60.0, 0.05, accept_noisy=True)[0] is True
    rising = 5.0 * (1 + 0.004 * (t - 90) + 0.12 * slow)
    for accept in (False, True):
        assert monitor.steady_state(step, t, [rising], 60.0, 0.05, accept_noisy=accept) == (False, None)
    assert [name for name, g in GEOMETRIES.items() if g.fluctuating] == ["split_bottom"]
    assert "counts as steady" in monitor.criterion_text(60.0, 0.05, fluctuating=True)
    assert "counts as steady" not in monitor.criterion_text(60.0, 0.05)


def test_thermo_file_without_header_yet(tmp_path):
    # The runner polls thermo.csv; LAMMPS creates it before writing its header line.
    path = tmp_path / "thermo.csv"
    path.write_text("")
    assert rundir.read_thermo(path) is None
    path.write_text("step,time,ke\n0,0,1.5\n100,0.01")  # last row still being written
    assert rundir.read_thermo(path)["ke"].tolist() == [1.5]


def _finished(tmp_path, base_fz, steps, dump_every=1000, from_step=None, deck="chute"):
    """A finished run's record and thermo.csv, as the runner leaves them."""
    rows = "\n".join(f"{s},{s * 1e-4},0.1,0,0,{f},0" for s, f in zip(steps, base_fz))
    (tmp_path / "thermo.csv").write_text("step,time,ke,base_fx,base_fy,base_fz,elastic\n" + rows + "\n")
    return {"deck": deck, "status": "finished", "run_dir": str(tmp_path), "last_step": steps[-1],
            "parameters": {"dump_every": dump_every}, "steady": {"from_step": from_step}}


def test_finished_run_warns_when_grains_still_fall(tmp_path):
    from rheo_cli.dem_cmd import run_warnings

    steps = list(range(0, 10001, 100))
    # resting: no warning (10 frames from step 0 are enough for 5 blocks)
    assert run_warnings(_finished(tmp_path, [-50.0] * len(steps), steps)) == []
    # falling at the end: base_fz = 0 in the last row
    falling = run_warnings(_finished(tmp_path, [0.0] * len(steps), steps))
    assert len(falling) == 1 and "base_fz = 0 at the last step 10000" in falling[0]
    assert "--settle-steps" in falling[0]
    # falling at the start only, landing at step 300
    late = run_warnings(_finished(tmp_path, [0.0] * 4 + [-50.0] * (len(steps) - 4), steps))
    assert late == [late[0]] and "base_fz = 0 from step 0 to step 300" in late[0]
    # an arrested or unfinished run is not judged
    assert run_warnings({**_finished(tmp_path, [0.0] * len(steps), steps), "status": "arrested"}) == []


def test_finished_run_warns_when_the_dump_is_too_short(tmp_path):
    from rheo_cli.dem_cmd import PROFILE_BLOCKS, run_warnings

    steps = list(range(0, 3001, 100))
    # frames at 0, 1000, 2000, 3000: 4 < 5 blocks
    short = run_warnings(_finished(tmp_path, [-50.0] * len(steps), steps))
    assert PROFILE_BLOCKS == 5 and len(short) == 1
    assert "the dump has 4 frame(s) to step 3000 (dump_every = 1000)" in short[0]
    # 31 frames, but only 3 in the steady window from step 2800 (2800, 2900, 3000)
    window = run_warnings(_finished(tmp_path, [-50.0] * len(steps), steps, dump_every=100,
                                    from_step=2800))
    assert len(window) == 1 and "3 frame(s) from step 2800" in window[0]
    assert run_warnings(_finished(tmp_path, [-50.0] * len(steps), steps, dump_every=500)) == []


def test_cli_prints_the_warnings_after_a_finished_run(tmp_path, capsys, monkeypatch):
    from dem_inputs.engine import runner

    steps = list(range(0, 3001, 100))
    record = _finished(tmp_path, [0.0] * len(steps), steps)
    record.update(message="ran all steps", wall_time_s=1.0, cores=1,
                  steady={"reached": False, "from_step": None}, geometry={"z_base": None, "z_plate": None})
    monkeypatch.setattr(runner, "run", lambda *a, **k: record)
    monkeypatch.setattr("rheo_cli.dem_cmd.check_lammps", lambda: None)
    assert main(["dem", "run", "chute", "--out", str(tmp_path / "r")]) == 0
    warnings = [l for l in capsys.readouterr().err.splitlines() if l.startswith("rheo: warning:")]
    assert len(warnings) == 2  # still falling, and 4 frames


def test_resume_and_overwrite_together_are_refused(tmp_path, capsys):
    # --resume --overwrite was accepted and threw the interrupted run away
    from rheo_cli.main import main
    assert main(["dem", "run", "chute", "--theta", "24", "--h", "4", "--resume", "--overwrite",
                 "--out", str(tmp_path / "r")]) == 2
    assert "not allowed with argument" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_the_run_summary_says_only_what_the_deck_has():
    from rheo_cli.dem_cmd import _summary
    record = {"deck": "simple_shear", "status": "finished", "message": "ran all steps", "last_step": 100,
              "wall_time_s": 3.0, "cores": 1, "run_dir": "r",
              "steady": {"reached": False, "from_step": None}, "geometry": {"z_base": None, "z_plate": None}}
    text = _summary(record)
    assert "None" not in text and "z_base" not in text and "not steady" in text
    record.update(deck="chute", steady={"reached": True, "from_step": 4000}, geometry={"z_base": 0.5, "z_plate": None})
    assert "steady from step 4000; z_base = 0.5 d" in _summary(record) and "z_plate" not in _summary(record)


def test_a_drift_that_cannot_be_fitted_is_nan_without_warnings():
    # fewer rows than STEADY_BLOCKS (an empty block) or a non-finite value: no fit, and no
    # numpy "Mean of empty slice" warning on the way (the dataset index prints n/a for it)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for values in ([1.0, 2.0, 3.0], np.r_[np.ones(20), np.nan]):
            change, error = monitor.drift(values)
            assert np.isnan(change) and np.isnan(error)
            assert monitor.window_verdict([values], 0.05) == "noisy"
    assert monitor.drift(np.ones(40)) == pytest.approx((0.0, 0.0), abs=1e-12)
