"""Bad input to the post-processing: each a clear error or an explicitly flagged result."""
import argparse
import json

import numpy as np
import pytest

pytest.importorskip("MDAnalysis", reason="the post-processing needs the [dem] extra")

from rheo_cli import post_cmd
from validation.post.dumps import scan_dump
from validation.post.profiles import profile_run
from support.synthetic import simple_cubic, write_run


def frames(n_frames=6, layers=4):
    pos = simple_cubic(4, 4, layers, z0=0.5)
    n = len(pos)
    rng = np.random.default_rng(0)
    return [dict(step=10 * k, box=np.array([[0, 4], [0, 4], [0, layers + 1.0]]),
                 positions=pos, velocities=rng.normal(0, 0.1, (n, 3)),
                 virial=np.tile([-1.0, -1, -1, 0, 0.3, 0], (n, 1))) for k in range(n_frames)]


@pytest.fixture
def run(tmp_path):
    return write_run(tmp_path / "run", frames())


def test_truncated_dump_is_refused_or_dropped_with_flag(run):
    dump = run / "dump.lammpstrj"
    text = dump.read_text()
    dump.write_text(text[: len(text) - 200])  # cut inside the last frame's atoms
    with pytest.raises(ValueError, match="incomplete"):
        profile_run(run)
    p = profile_run(run, allow_truncated=True)
    assert p.n_frames == 5 and "incomplete last frame dropped" in p.flags


def test_dump_cut_in_the_last_line_is_truncated(run):
    dump = run / "dump.lammpstrj"
    dump.write_text(dump.read_text()[:-3])
    with pytest.raises(ValueError, match="incomplete"):
        scan_dump(dump)


def test_corrupt_header_names_the_frame(run):
    dump = run / "dump.lammpstrj"
    lines = dump.read_text().splitlines(keepends=True)
    per_frame = 9 + 64
    lines[2 * per_frame + 2] = "ITEM: GARBAGE\n"
    dump.write_text("".join(lines))
    with pytest.raises(ValueError, match="frame 2 has a corrupt header"):
        profile_run(run)


def test_corrupt_number_names_the_frame(run):
    dump = run / "dump.lammpstrj"
    lines = dump.read_text().splitlines(keepends=True)
    fields = lines[3 * (9 + 64) + 20].split()
    fields[5] = "1.2.3"  # z
    lines[3 * (9 + 64) + 20] = " ".join(fields) + "\n"
    dump.write_text("".join(lines))
    with pytest.raises(ValueError, match=r"corrupt dump: frame 3 \(step 30\)"):
        profile_run(run)


@pytest.mark.parametrize("column", [6, 12], ids=["vx", "c_sa[1]"])  # id type radius x y z v omega c_sa
def test_nan_in_a_frame_is_an_error(run, column):
    dump = run / "dump.lammpstrj"
    lines = dump.read_text().splitlines(keepends=True)
    fields = lines[9 + 5].split()
    fields[column] = "nan"
    lines[9 + 5] = " ".join(fields) + "\n"
    dump.write_text("".join(lines))
    with pytest.raises(RuntimeError, match="non-finite"):
        profile_run(run)


def test_dump_without_velocities(tmp_path, run):
    dump = run / "dump.lammpstrj"
    out = []
    for line in dump.read_text().splitlines():
        fields = line.split()
        if line.startswith("ITEM: ATOMS"):
            line = line.replace(" vx vy vz", "")
        elif len(fields) == 18:
            line = " ".join(fields[:6] + fields[9:])
        out.append(line)
    dump.write_text("\n".join(out) + "\n")
    with pytest.raises(ValueError, match="no velocities"):
        profile_run(run)


def test_appended_runs_with_repeated_steps(tmp_path):
    fr = frames()
    fr[3]["step"] = fr[2]["step"]
    with pytest.raises(ValueError, match="steps do not increase"):
        profile_run(write_run(tmp_path / "r", fr))


@pytest.mark.parametrize("status", ["running", "arrested", "failed"])
def test_unfinished_run_refused_then_flagged(tmp_path, status):
    run = write_run(tmp_path / status, frames(), status=status)
    with pytest.raises(ValueError, match=f"status is '{status}'"):
        profile_run(run)
    p = profile_run(run, allow_unsteady=True)
    assert any(status in f for f in p.flags)


def test_unsteady_run_refused_then_flagged(tmp_path):
    run = write_run(tmp_path / "u", frames(), reached=False, steady_from=None)
    with pytest.raises(ValueError, match="steady state not reached"):
        profile_run(run)
    p = profile_run(run, allow_unsteady=True)
    assert "steady state not reached" in p.flags and len(p.flags) == 2


def test_clean_run_has_no_flags(run):
    assert profile_run(run).flags == ()


def test_too_few_frames_for_blocks(tmp_path):
    run = write_run(tmp_path / "few", frames(n_frames=6), steady_from=30)
    with pytest.raises(ValueError, match="too few frames"):
        profile_run(run, n_blocks=5)  # steps 30, 40, 50: 3 frames
    assert profile_run(run, n_blocks=3).n_frames == 3
    with pytest.raises(ValueError, match="n_blocks must be >= 2"):
        profile_run(run, n_blocks=1)


def test_missing_provenance(run):
    (run / "provenance.json").unlink()
    with pytest.raises(FileNotFoundError, match="provenance.json"):
        profile_run(run)


def cli(argv):
    parser = argparse.ArgumentParser()
    post_cmd.register_dem(parser.add_subparsers())
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_json(run, capsys):
    assert cli(["profile", str(run), "--bin", "1", "--blocks", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("z", "u", "u_err", "phi", "pressure", "shear_stress", "I", "mu", "flags"):
        assert key in out
    assert out["z"][:4] == [0.5, 1.5, 2.5, 3.5]
    assert out["phi"][1] == pytest.approx(np.pi / 6, rel=1e-12)
    assert out["u"][-1] is None  # empty bin: NaN becomes null, and empty says so
    assert out["empty"][-1] is True


def test_cli_summary_and_dump_path(run, capsys):
    assert cli(["profile", str(run / "dump.lammpstrj"), "--width", "0.5"]) == 0
    assert "height above base" in capsys.readouterr().out


# --- dumps this project did not write: `rheo dem profile DUMP --geometry ...` -------------

def hand_written_chute(path, n_frames=6, columns="id type x y z vx vy vz radius", shuffle=True):
    """A chute dump as another set-up would write it: no provenance, only the columns
    `columns`, rows not sorted by id. Base (type 2): a square layer of centres at LAMMPS
    z = 0.5; flowing grains (type 1): a simple cubic stack (spacing 1, radius 0.5) with
    centres at z = 1.5 ... 6.5, moving along x at u = 0.3 (z - 0.5), the height above the
    base's centres; `columns` may also name xs ys zs (scaled positions)."""
    rng = np.random.default_rng(3)
    base = simple_cubic(5, 5, 1, z0=0.5)
    flow = simple_cubic(5, 5, 6, z0=1.5)
    pos = np.vstack([base, flow])
    types = np.r_[np.full(len(base), 2), np.ones(len(flow), int)]
    with open(path, "w") as f:
        for k in range(n_frames):
            vx = np.r_[np.zeros(len(base)), 0.3 * (flow[:, 2] - 0.5)]
            values = {"id": np.arange(1, len(pos) + 1), "type": types, "x": pos[:, 0],
                      "y": pos[:, 1], "z": pos[:, 2], "vx": vx, "vy": 0 * vx, "vz": 0 * vx,
                      "radius": np.full(len(pos), 0.5), "xs": pos[:, 0] / 5, "ys": pos[:, 1] / 5,
                      "zs": pos[:, 2] / 10}
            order = rng.permutation(len(pos)) if shuffle else np.arange(len(pos))
            f.write(f"ITEM: TIMESTEP\n{1000 * k}\nITEM: NUMBER OF ATOMS\n{len(pos)}\n"
                    f"ITEM: BOX BOUNDS pp pp fm\n0 5\n0 5\n0 10\nITEM: ATOMS {columns}\n")
            for i in order:
                f.write(" ".join(f"{values[c][i]:.10g}" for c in columns.split()) + "\n")
    return path


def test_hand_written_dump_gives_u_and_phi_and_says_stresses_are_missing(tmp_path, capsys):
    # the "done when": columns id type x y z vx vy vz radius, no provenance
    dump = hand_written_chute(tmp_path / "mine.lammpstrj")
    assert cli(["profile", str(dump), "--geometry", "chute", "--bin", "1", "--theta", "22",
                "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    # origin: the base's centres (z = 0.5); the stack's centres at heights 1 ... 6 d
    assert out["z_ref"] == 0.5 and out["coordinate"] == "height above base"
    assert out["z"][:7] == [0.5, 1.5, 2.5, 3.5, 4.5, 5.5, 6.5]
    # bin [k, k+1) holds the layer centred at k: u = 0.3 k, exact up to float32 storage
    assert np.allclose(out["u"][1:7], 0.3 * np.arange(1, 7), rtol=1e-6, atol=1e-6)
    # interior bins hold one grain's volume per unit cell: pi/6 (exact slab volumes)
    assert np.allclose(out["phi"][1:6], np.pi / 6, rtol=1e-12)
    assert out["phi"][0] == pytest.approx(np.pi / 12, rel=1e-12)  # lower half of layer 1
    # no stress columns: every stress field null, and said so; u and phi are not flagged
    for name in ("pressure", "shear_stress", "normal_stress", "I", "mu"):
        assert all(v is None for v in out[name]), name
    assert len(out["missing"]) == 1 and "no per-atom stress columns c_sa[1]..[6]" in out["missing"][0]
    assert any("no provenance: the steady state was not checked" in f for f in out["flags"])
    assert out["geometry"]["theta"] == 22 and out["geometry"]["tan_theta"] == pytest.approx(0.40403, abs=1e-5)


def test_hand_written_dump_summary_lists_what_is_missing(tmp_path, capsys):
    dump = hand_written_chute(tmp_path / "mine.lammpstrj")
    assert cli(["profile", str(dump), "--geometry", "chute"]) == 0
    text = capsys.readouterr().out
    assert "MISSING: no per-atom stress columns" in text and "FLAG: no provenance" in text


def test_foreign_dump_with_stress_matches_the_run_directory_profile(tmp_path):
    """The project's own synthetic dump read alone (--geometry chute) and as a run
    directory (provenance z_base = 0.5, the base's centres) is the same computation:
    identical fields."""
    from validation.post.profiles import profile_dump

    pos = simple_cubic(4, 4, 5, z0=0.5)
    rng = np.random.default_rng(0)
    fr = [dict(step=10 * k, box=np.array([[0, 4], [0, 4], [0, 6.0]]), positions=pos,
               velocities=rng.normal(0, 0.1, (len(pos), 3)),
               virial=np.tile([-1.0, -1, -1, 0, 0.3, 0], (len(pos), 1)),
               types=np.where(pos[:, 2] < 1, 2, 1)) for k in range(6)]
    run = write_run(tmp_path / "run", fr, z_ref=0.5)
    own = profile_run(run, bin=1.0)  # bins of 1 d: each holds a layer of centres
    alone, missing = profile_dump(run / "dump.lammpstrj", "chute", bin=1.0)
    assert missing == [] and alone.z_ref == 0.5
    for name in ("u", "phi", "pressure", "shear_stress", "normal_stress", "I", "mu", "u_err",
                 "stress"):
        np.testing.assert_array_equal(getattr(alone, name), getattr(own, name), err_msg=name)
    assert np.isfinite(alone.pressure[1:4]).all() and len(alone.z) >= 4  # stresses are there
    assert alone.flags and not own.flags           # only the provenance-less one is flagged


def test_foreign_shear_dump_depth_below_the_moving_plate(tmp_path):
    """Plane shear without provenance: the origin is the plate's bottom row (type 3,
    centres within 0.5 d of its lowest) averaged over the window, which moves here by
    0.01 d per frame; grains below it at depths 1, 2, 3 d move at u = 1, 0.5, 0.25."""
    from validation.post.profiles import profile_dump

    flow = simple_cubic(4, 4, 3, z0=6.0)                        # z = 6, 7, 8
    bottom, top = simple_cubic(4, 4, 1, z0=9.0), simple_cubic(4, 4, 1, z0=9.8)
    base = simple_cubic(4, 4, 1, z0=5.0)
    path = tmp_path / "shear.dump"
    with open(path, "w") as f:
        for k in range(6):
            lift = 0.01 * k
            pos = np.vstack([base, flow, bottom + [0, 0, lift], top + [0, 0, lift]])
            types = [2] * 16 + [1] * 48 + [3] * 32
            u = np.r_[np.zeros(16), np.select([flow[:, 2] == 6, flow[:, 2] == 7], [0.25, 0.5], 1.0),
                      np.ones(32)]
            f.write(f"ITEM: TIMESTEP\n{100 * k}\nITEM: NUMBER OF ATOMS\n{len(pos)}\n"
                    "ITEM: BOX BOUNDS pp pp fm\n0 4\n0 4\n4 11\nITEM: ATOMS id type x y z vx vy vz radius\n")
            for i, (p, t, v) in enumerate(zip(pos, types, u), 1):
                f.write(f"{i} {t} {p[0]} {p[1]} {p[2]:.6f} {v} 0 0 0.5\n")
    profile, missing = profile_dump(path, "shear_gravity", bin=1.0, n_blocks=3)
    assert profile.coordinate == "depth below plate" and missing
    # the bottom row's mean height over the 6 frames: 9 + 0.01 * 2.5 (the top row at 9.8
    # is not within 0.5 d of the lowest plate centre)
    assert profile.z_ref == pytest.approx(9.025, abs=1e-6)
    # depths of the layers: 1.025, 2.025, 3.025 -> bins [1, 2), [2, 3), [3, 4)
    assert np.allclose(profile.u[1:4], [1.0, 0.5, 0.25], rtol=1e-6)


def test_scaled_coordinates_are_refused_by_name(tmp_path):
    from validation.post.profiles import profile_dump

    dump = hand_written_chute(tmp_path / "scaled.dump", columns="id type xs ys zs vx vy vz radius")
    with pytest.raises(ValueError, match=r"scaled xs ys zs are not read: dump x y z"):
        profile_dump(dump, "chute")


def test_foreign_dump_without_radius_names_it(tmp_path):
    from validation.post.profiles import profile_dump

    dump = hand_written_chute(tmp_path / "r.dump", columns="id type x y z vx vy vz")
    with pytest.raises(ValueError, match=r"lacks column\(s\) radius"):
        profile_dump(dump, "chute")


def test_foreign_window_from_step(tmp_path):
    from validation.post.profiles import profile_dump

    dump = hand_written_chute(tmp_path / "w.dump", n_frames=8)
    profile, _ = profile_dump(dump, "chute", from_step=3000)
    assert profile.n_frames == 5 and profile.steps == (3000, 7000)
    assert "window from step 3000" in profile.flags[0]


@pytest.mark.parametrize("content", [b"hello world garbage\n", b"\x00\x01\xff binary"])
def test_a_file_that_is_not_a_dump_is_called_so(tmp_path, capsys, content):
    # it was reported as "truncated (run still writing, or killed)"
    from rheo_cli.main import main
    path = tmp_path / "garbage.txt"
    path.write_bytes(content)
    assert main(["dem", "profile", str(path), "--geometry", "chute"]) == 2
    err = capsys.readouterr().err
    assert "not a LAMMPS text dump" in err and "truncated" not in err
