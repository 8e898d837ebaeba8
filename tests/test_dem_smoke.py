"""Smoke runs of the two decks (seconds each): outputs parse, gravity points the right
way, the base stays put, the plate holds its pressure, a killed run resumes."""
import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

pytest.importorskip("lammps")  # needs the [dem] extra

from dem_inputs.engine import rundir, runner

pytestmark = pytest.mark.dem

DUMP_COLUMNS = ("id type radius x y z vx vy vz omegax omegay omegaz "
                "c_sa[1] c_sa[2] c_sa[3] c_sa[4] c_sa[5] c_sa[6]").split()
RHO = 0.6 * 6 / math.pi        # bulk density phi rho_p, the stress unit is RHO g d
NAMED_OPTIONS = ("theta", "h", "settle_steps", "steps")
"""CHUTE's variables that `rheo dem run` sets by an option of their own (--set refuses them)."""
CHUTE = dict(theta=24, h=3, settle_steps=60000, steps=3000, thermo_every=50,
             dump_every=1000, profile_every=1000, profile_sample=50, restart_every=1000)
SHEAR = dict(h=4, p0=10, us=1.0, settle_steps=40000, steps=4000, thermo_every=20, base="sparse", poly=0,
             dump_every=2000, profile_every=2000, profile_sample=50, restart_every=2000)


def frames(path):
    """{step: (columns, array)} of a LAMMPS text dump."""
    out = {}
    with open(path) as f:
        for line in f:
            if line.startswith("ITEM: TIMESTEP"):
                step = int(next(f))
            elif line.startswith("ITEM: NUMBER OF ATOMS"):
                n = int(next(f))
            elif line.startswith("ITEM: ATOMS"):
                assert step not in out, f"frame {step} twice"
                out[step] = (line.split()[2:], np.array([next(f).split() for _ in range(n)], float))
    return out


def profile_steps(path):
    lines = open(path).read().splitlines()
    assert sum(l.startswith("#") for l in lines) == 3, "one header only"
    return [int(l.split()[0]) for l in lines if l and not l.startswith(("#", " "))]


@pytest.fixture(scope="module")
def chute(tmp_path_factory):
    out = tmp_path_factory.mktemp("chute")
    return out, runner.run("chute", out, CHUTE, progress=None)


@pytest.fixture(scope="module")
def shear(tmp_path_factory):
    out = tmp_path_factory.mktemp("shear")
    return out, runner.run("shear_gravity", out, SHEAR, progress=None)


def test_chute_outputs_parse(chute):
    out, record = chute
    assert record["status"] == "finished"
    saved = json.loads((out / "provenance.json").read_text())
    assert saved["parameters"]["theta"] == 24 and saved["deck"] == "chute"
    assert len(saved["deck_sha256"]) == 64 and saved["lammps_version"] == 20250722
    th = rundir.read_thermo(out / "thermo.csv")
    assert list(th) == ["step", "time", "ke", "base_fx", "base_fy", "base_fz", "elastic"]
    assert np.array_equal(th["step"], np.arange(0, 3001, 50))
    fr = frames(out / "dump.lammpstrj")
    assert sorted(fr) == [0, 1000, 2000, 3000]
    assert fr[0][0] == DUMP_COLUMNS
    assert profile_steps(out / "profile.chunk") == [1000, 2000, 3000]
    # the standard base's slice has its top at z = 1 d: its top half-diameter of centres
    # lies in [0.5, 1] d, with a mean near 0.75
    assert 0.6 < saved["geometry"]["z_base"] < 0.9
    # a slice of a random packing: ON-DEM's gives 1.45 grains/d^2 and a probe-height std of
    # 0.20 d; the same within the scatter of one 10 x 10 d slice (~10 %)
    assert saved["base"]["name"] == "standard"
    assert 1.3 < saved["base"]["grains_per_area"] < 1.6
    assert 0.17 < saved["base"]["probe_height_std"] < 0.24


def test_chute_gravity_points_down_slope(chute):
    out, record = chute
    # Tilting accelerates the layer along +x (down-slope), not along y: the change of the
    # mean velocity over 0.3 sqrt(d/g), ~0.06 sqrt(g d), is 5 standard errors of the mean.
    fr = frames(out / "dump.lammpstrj")
    cols = fr[0][0]
    flow = fr[0][1][:, cols.index("type")] == 1
    dvx, dvy = (fr[3000][1][flow, cols.index(v)].mean() - fr[0][1][flow, cols.index(v)].mean()
                for v in ("vx", "vy"))
    assert dvx > 0.03 and abs(dvy) < dvx / 2
    # Base force: the layer's weight normal to the base, -sum(m) cos(theta) g (m = d^3 for
    # rho_p = 6/pi: polydisperse grains), as a time average (10 %: collisions make the
    # instantaneous force noisy, 60 samples; the pour of a polydisperse layer is taller,
    # hence the 60000 settling steps: at 40000 the last grains still landed, +10 %).
    th = rundir.read_thermo(out / "thermo.csv")
    mass = (2 * fr[0][1][flow, cols.index("radius")]) ** 3
    weight = mass.sum() * math.cos(math.radians(24))
    assert th["base_fz"].mean() == pytest.approx(-weight, rel=0.1)


def test_chute_base_does_not_move(chute):
    out, _ = chute
    fr = frames(out / "dump.lammpstrj")
    (cols, first), (_, last) = fr[0], fr[3000]
    base = first[:, 1] == 2
    assert base.sum() > 100
    for name in ("x", "y", "z", "vx", "vy", "vz"):
        i = cols.index(name)
        assert np.array_equal(first[base, i], last[base, i]), name
    assert np.all(last[base, cols.index("vx")] == 0)


def test_shear_plate_holds_pressure(shear):
    out, record = shear
    th = rundir.read_thermo(out / "thermo.csv")
    assert list(th)[6:9] == ["plate_z", "plate_vx", "plate_fz"]
    area = record["parameters"]["lx"] * record["parameters"]["ly"]
    late = th["step"] >= 1000  # after a short relaxation of the plate
    # The time-averaged bed force on the plate balances the load p0 * rho g d * area;
    # 5 %: plate oscillations and collisions over ~0.3 sqrt(d/g) of averaging.
    assert th["plate_fz"][late].mean() / (RHO * area) == pytest.approx(10, rel=0.05)
    assert np.allclose(th["plate_vx"], 1.0)
    assert np.ptp(th["plate_z"][late]) < 0.1
    assert record["geometry"]["z_plate"] > record["geometry"]["z_base"] + 3
    cols, last = frames(out / "dump.lammpstrj")[4000]
    plate = last[:, 1] == 3
    assert np.allclose(last[plate, cols.index("vx")], 1.0)
    assert np.ptp(last[plate, cols.index("vz")]) < 1e-9  # the plate moves as one body


def _children(pid):
    """Pids of the child processes of `pid` (Linux /proc)."""
    path = f"/proc/{pid}/task/{pid}/children"
    return [int(c) for c in open(path).read().split()] if os.path.exists(path) else []


def _thermo_last_step(path):
    """Step of the last complete row of a thermo.csv (None before the first row)."""
    if not path.exists():
        return None
    lines = path.read_text().split("\n")[1:-1]   # header, then complete rows only
    return int(lines[-1].split(",")[0]) if lines else None


KILL_AFTER = 1500  # a step between the first restart (1000) and the reference's end (3000)


def test_resumed_run_continues_the_series(chute, tmp_path):
    """Kill a run mid-way (SIGKILL), resume it, compare with the uninterrupted run.

    The killed run is the reference's set-up with steps = 10^6, which changes nothing
    before its end (`run ${steps} upto`): it cannot finish before the kill. When its
    thermo passes KILL_AFTER, LAMMPS is paused (SIGSTOP), the step it reached is read,
    and runner and LAMMPS are killed (SIGKILL): the kill lands between the first restart
    (1000) and the reference's end (3000), or the test says where it landed. The resume
    then runs to the reference's 3000 steps (`--resume` accepts a changed `steps`).
    (Before: the killed run had the reference's 3000 steps, and a 50 ms poll often came
    after its last 1000 steps, ~32 ms on an idle machine, had run: 4 failures in 10.)

    Up to the restart step the two runs are the same computation: rows agree exactly.
    After it they agree closely but not bit for bit: positions and velocities are
    restored exactly, but LAMMPS recomputes contact forces at the restart step, adding
    one increment to the tangential history of sliding contacts (~0.1 % on a few % of
    the grains); granular dynamics amplify this chaotically (seen: 1e-6 relative in KE
    100 steps later, 2e-5 after 900). So: KE within 1e-4 on the next row and within
    1e-2 on every later row of this 1000-step comparison; no duplicated or lost rows.
    """
    ref_dir, _ = chute
    args = [sys.executable, "-m", "rheo_cli.main", "dem", "run", "chute", "--out", str(tmp_path)]
    for name, value in {**CHUTE, "steps": 10**6}.items():   # named options as options (#32)
        args += ([f"--{name.replace('_', '-')}", str(value)] if name in NAMED_OPTIONS else ["--set", f"{name}={value}"])
    job = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    thermo = tmp_path / "thermo.csv"
    # generous: under a full machine the 40000 settling steps take minutes
    deadline = time.monotonic() + 1800
    lmp = None
    try:
        while job.poll() is None and time.monotonic() < deadline:
            step = _thermo_last_step(thermo)
            if step is not None and step >= KILL_AFTER:
                lmp = _children(job.pid)
                for pid in lmp:
                    os.kill(pid, signal.SIGSTOP)  # LAMMPS paused: the step is known
                break
            time.sleep(0.002)
        assert job.poll() is None, "the runner ended before it could be interrupted"
        assert lmp, f"no LAMMPS process under the runner (last step {_thermo_last_step(thermo)})"
        paused_at = _thermo_last_step(thermo)
    finally:
        os.kill(job.pid, signal.SIGKILL)
        job.wait()
        for pid in lmp or ():
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
    # the kill landed mid-run: after the first restart, before the reference's end
    assert KILL_AFTER <= paused_at < 3000, f"killed at step {paused_at}"
    assert json.loads((tmp_path / "provenance.json").read_text())["status"] == "running"

    record = runner.run("chute", tmp_path, {"steps": CHUTE["steps"]}, resume=True, progress=None)
    assert record["status"] == "finished" and len(record["segments"]) == 1
    restart = record["segments"][0]["from_step"]
    # the last restart written before the kill (2000 may be cut short by the kill)
    assert restart in (1000, 2000) and restart <= paused_at
    print(f"paused and killed at step {paused_at}, resumed from step {restart}")

    ref, got = rundir.read_thermo(ref_dir / "thermo.csv"), rundir.read_thermo(thermo)
    assert np.array_equal(ref["step"], got["step"])
    before = ref["step"] <= restart
    for name in ref:
        assert np.array_equal(ref[name][before], got[name][before]), name
    nxt = np.searchsorted(ref["step"], restart) + 1
    assert got["ke"][nxt] == pytest.approx(ref["ke"][nxt], rel=1e-4)
    assert np.allclose(got["ke"][~before], ref["ke"][~before], rtol=1e-2, atol=0)
    assert sorted(frames(tmp_path / "dump.lammpstrj")) == [0, 1000, 2000, 3000]
    assert profile_steps(tmp_path / "profile.chunk") == [1000, 2000, 3000]


def test_finished_run_is_extended_not_overwritten(chute, tmp_path):
    """A finished run (e.g. not yet steady) continues with --resume and more --steps from
    its final restart; without more steps it is refused."""
    import shutil

    ref_dir, _ = chute
    run_dir = tmp_path / "run"
    shutil.copytree(ref_dir, run_dir)
    with pytest.raises(FileExistsError, match="extend"):
        runner.run("chute", run_dir, resume=True, progress=None)
    record = runner.run("chute", run_dir, {"steps": 4000}, resume=True, progress=None)
    assert record["status"] == "finished" and record["last_step"] == 4000
    steps = rundir.read_thermo(run_dir / "thermo.csv")["step"]
    assert np.array_equal(steps, np.arange(0, 4001, 50))  # no row lost or repeated
    assert sorted(frames(run_dir / "dump.lammpstrj")) == [0, 1000, 2000, 3000, 4000]


def test_sigterm_stops_cleanly_for_resume(tmp_path):
    """A background job ignores Ctrl-C; SIGTERM must leave a resumable run behind."""
    args = [sys.executable, "-m", "rheo_cli.main", "dem", "run", "chute", "--out", str(tmp_path),
            "--h", "3", "--settle-steps", "5000", "--steps", "200000",
            "--set", "thermo_every=50", "--set", "restart_every=1000"]
    log = open(tmp_path / "cli.err", "w")
    job = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=log)
    thermo = tmp_path / "thermo.csv"
    deadline = time.monotonic() + 120
    while job.poll() is None and time.monotonic() < deadline:
        if thermo.exists() and thermo.read_text().count("\n") > 30:
            break
        time.sleep(0.05)
    job.send_signal(signal.SIGTERM)
    status = job.wait(timeout=60)
    log.close()
    # 3 is the CLI's exit status for an interrupted run
    assert status == 3, (status, (tmp_path / "cli.err").read_text()[-2000:])
    record = json.loads((tmp_path / "provenance.json").read_text())
    assert record["status"] == "running" and "resume" in record["message"]


def test_chute_starts_with_the_requested_flow(chute, tmp_path):
    """u_init adds a Bagnold-shaped down-slope velocity to the settled grains at tilt (so
    an arrest is a flow stopping, hstop, not a packing failing to start, hstart). The
    settled state is the same as the reference run's (same seed, one core), so the
    difference of their step-0 frames is the added profile, to dump precision."""
    ref_dir, _ = chute
    params = dict(CHUTE, u_init=1.5, steps=100, dump_every=100)
    runner.run("chute", tmp_path, params, progress=None)
    cols, atoms = frames(tmp_path / "dump.lammpstrj")[0]
    _, ref = frames(ref_dir / "dump.lammpstrj")[0]
    flow = atoms[:, cols.index("type")] == 1
    z = atoms[flow, cols.index("z")]
    added = atoms[flow, cols.index("vx")] - ref[flow, cols.index("vx")]
    zeta = np.clip((z - 1) / params["h"], 0, 1)
    assert np.allclose(added, params["u_init"] * (1 - (1 - zeta) ** 1.5), atol=1e-5)


def test_watcher_failure_stops_lammps(tmp_path, monkeypatch):
    """If watching the run fails, LAMMPS is stopped before the error propagates: no
    LAMMPS thread is left writing outputs into whatever the working directory becomes."""
    import threading

    calls = []

    def broken(self):
        calls.append(1)
        if len(calls) > 3:
            raise OSError("simulated watcher failure")
        return None

    monkeypatch.setattr(runner._Series, "read", broken)
    before = threading.active_count()
    with pytest.raises(OSError, match="simulated"):
        runner.run("chute", tmp_path / "run", dict(CHUTE, settle_steps=2000, steps=100000),
                   progress=None, watch=runner.Watch(poll=0.05))
    assert threading.active_count() == before


SIMPLE = dict(p0=17.45, inertial_number=0.1, compact_steps=30000, steps=15000, thermo_every=100,
              profile_every=5000, profile_sample=100, restart_every=5000)


@pytest.fixture(scope="module")
def simple_shear(tmp_path_factory):
    """A short homogeneous simple shear (1238 grains, I = 0.1: strain 0.5 then resumed to
    strain 1; about 15 s on one core), profiled over its resumed half."""
    from validation.post.bulk import bulk_run
    out = tmp_path_factory.mktemp("simple")
    runner.run("simple_shear", out, SIMPLE, progress=None)
    record = runner.run("simple_shear", out, {"steps": 30000}, resume=True, progress=None)
    return out, record, bulk_run(out, from_step=15000)


def test_simple_shear_rate_is_measured(simple_shear):
    """I is computed from the measured shear rate: the tilt's rate over ly. It equals the
    deck's own R ly0 / ly (fix deform's erate is relative to ly at the fix's definition)
    within 0.1 % (np.gradient over thermo rows), and the requested rate within the box's
    dilation since then (ly grows ~1 % while the sheared packing dilates; < 3 %)."""
    out, record, bulk = simple_shear
    th = rundir.read_thermo(out / "thermo.csv")
    late = th["step"] >= 15000
    assert bulk.shear_rate == pytest.approx(th["shear_rate"][late].mean(), rel=1e-3)
    assert bulk.shear_rate == pytest.approx(bulk.shear_rate_requested, rel=0.03)
    # the streaming velocity is linear across the box (no band): its slope is the tilt's
    # rate within 10 % (seen 3-6 % below it over 1.5 time units: ten bins, 3 profile
    # blocks; a band would leave part of the box unsheared), deviation from a line < 10 %
    assert bulk.profile_shear_rate == pytest.approx(bulk.shear_rate, rel=0.10)
    assert bulk.homogeneous


def test_simple_shear_resume_redefines_the_shear(simple_shear):
    """After read_restart the shear fix is defined again, relative to the ly of the restart
    (xy erate): the tilt carries on across the resume, and the rate measured from it
    follows the deck's R ly0 / ly in both segments (within 0.5 %: np.gradient of the
    tilt over thermo rows), back up to R after the resume by the dilation since the
    first definition (< 3 %)."""
    from validation.post.bulk import measured_shear_rate, unwrapped_tilt
    out, record, _ = simple_shear
    th = rundir.read_thermo(out / "thermo.csv")
    assert np.array_equal(th["step"], np.arange(0, 30001, 100))
    rate = measured_shear_rate(th)
    i = int(np.searchsorted(th["step"], 15000))
    away = np.abs(np.arange(len(rate)) - i) > 1    # the central difference at the resume row mixes both
    assert np.allclose(rate[away], th["shear_rate"][away], rtol=5e-3)
    # redefined at the restart: R ly(restart) / ly, within the 0.1 % that ly moves in 2 rows
    assert th["shear_rate"][i + 2] == pytest.approx(SIMPLE["inertial_number"] * np.sqrt(0.6 * 17.45), rel=1e-3)
    assert th["shear_rate"][i - 2] == pytest.approx(th["shear_rate"][i + 2], rel=0.03)
    assert np.all(np.diff(unwrapped_tilt(th)) > 0)


def test_simple_shear_holds_sigma_yy_and_streaming_free_stresses(simple_shear):
    """The box holds sigma_yy at p0 (within 3 %: the controller's error over ~1.5 time units
    of a fluctuating stress), and with the streaming velocity removed the normal stresses
    are nearly isotropic: sigma_xx within 15 % of sigma_yy (a profile-blind kinetic stress
    added rho (gammadot ly / 2)^2, 10 % here; 37 against 20 at P = 20, I = 0.3 elsewhere)."""
    _, record, bulk = simple_shear
    assert record["contact_set"] == "project" and record["deck"] == "simple_shear"
    assert bulk.pressure == pytest.approx(17.45, rel=0.03)
    sxx, syy, szz = bulk.normal_stresses
    assert sxx == pytest.approx(syy, rel=0.15)
    assert 0 < bulk.mu < 0.6 and bulk.phi_err < 0.01


def test_simple_shear_run_writes_bulk_json_and_refuses_an_unreached_p0(tmp_path, capsys):
    """`rheo dem run simple-shear` leaves bulk.json in its run folder. A box compacted for
    only 1500 steps never reaches p0 (sigma_yy ~ 5 of 17.45 after 20000 steps at I = 0.3,
    300 grains: the controller's max/rate 0.2 bounds how fast it compresses): exit 3, the
    warning names sigma_yy and p0, and bulk.json says pressure_reached false. A box
    compacted properly and sheared to strain 3.9 (past the transient's 2) holds p0."""
    import json

    from rheo_cli.main import main
    args = ["dem", "run", "simple-shear", "--p0", "17.45", "--inertial-number", "0.3",
            "--set", "n_grains=300"]
    assert main(args + ["--steps", "20000", "--set", "compact_steps=1500", "--out", str(tmp_path / "loose")]) == 3
    err = capsys.readouterr().err
    assert "never held its pressure" in err and "p0 = 17.45" in err
    loose = json.loads((tmp_path / "loose" / "bulk.json").read_text())
    assert loose["pressure_reached"] is False and loose["pressure"] < 0.5 * 17.45
    assert main(args + ["--steps", "40000", "--set", "compact_steps=40000", "--out", str(tmp_path / "dense")]) == 0
    dense = json.loads((tmp_path / "dense" / "bulk.json").read_text())
    assert dense["pressure_reached"] is True and dense["control"] == "pressure"
    assert dense["pressure"] == pytest.approx(17.45, rel=0.05)


def test_constant_volume_simple_shear_fills_its_target_phi(tmp_path):
    """control = volume: after compaction the box is resized so that the drawn grains
    (sum of their volumes) fill phi_target, and it shears at constant volume: phi stays
    at the target to 1e-9, and the tilt rate is the requested one (ly does not change)."""
    from validation.post.bulk import bulk_run
    out = tmp_path / "cv"
    runner.run("simple_shear", out, dict(SIMPLE, n_grains=300, compact_steps=20000, steps=6000,
                                         control="volume", phi_target=0.585), progress=None)
    th = rundir.read_thermo(out / "thermo.csv")
    assert np.allclose(th["phi"], 0.585, atol=1e-9) and np.ptp(th["ly"]) == 0
    bulk = bulk_run(out, from_step=3000)
    assert bulk.control == "volume" and bulk.pressure_target is None and bulk.pressure_reached
    assert bulk.shear_rate == pytest.approx(bulk.shear_rate_requested, rel=1e-3)


SPLIT = dict(h=2, v=0.2, lx=4, ly=28, settle_steps=20000, steps=2000, thermo_every=50,
             dump_every=1000, profile_every=1000, profile_sample=50, restart_every=1000)


def test_split_bottom_run_is_extended_with_its_halves_moving_on(tmp_path):
    """A finished split-bottom run extended from its final restart (as a campaign extends an
    unsteady one): LAMMPS keeps groups in a restart file, not regions, so every region the
    production stage reads must be defined on a resume too (session 16: half_vx's region was
    defined only on a fresh start, and both H = 4 extensions stopped at their first row).
    Independent checks: the thermo series runs on without a gap, half_vx stays between the
    halves' speeds (-v/2, v/2), and the +v/2 half's grains, moved by fix move, are displaced
    by v/2 per unit time across the resume as before it (fix move takes its origin from the
    restart file: a reset origin would jump them back)."""
    run_dir = tmp_path / "split"
    runner.run("split_bottom", run_dir, SPLIT, progress=None)
    record = runner.run("split_bottom", run_dir, {"steps": 3000}, resume=True, progress=None)
    assert record["status"] == "finished" and record["last_step"] == 3000
    rows = rundir.read_thermo(run_dir / "thermo.csv")
    assert np.array_equal(rows["step"], np.arange(0, 3001, 50))
    assert np.all(np.abs(rows["half_vx"]) < SPLIT["v"] / 2)
    dump = frames(run_dir / "dump.lammpstrj")
    cols, first = dump[0]
    i = {c: cols.index(c) for c in ("id", "type", "x", "y")}
    def plus_half_x(step):
        cols, a = dump[step]
        a = a[np.argsort(a[:, i["id"]])]
        base = a[:, i["type"]] == 2
        middle = (a[:, i["y"]] > SPLIT["ly"] / 4 + 1.5) & (a[:, i["y"]] < 3 * SPLIT["ly"] / 4 - 1.5)
        return a[base & middle, i["x"]]
    dt = 1e-4
    for step in (2000, 3000):  # before and after the resume (x unwrapped within lx: 0.03 d moved)
        moved = np.median(plus_half_x(step) - plus_half_x(0))
        assert moved == pytest.approx(SPLIT["v"] / 2 * step * dt, rel=1e-3)
