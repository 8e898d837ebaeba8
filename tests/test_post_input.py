"""Bad input to the post-processing: each a clear error or an explicitly flagged result."""
import argparse
import json

import numpy as np
import pytest

from rheo_cli import post_cmd
from validation.dumps import scan_dump
from validation.profiles import profile_run
from validation.synthetic import simple_cubic, write_run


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


def test_nan_in_a_frame_is_an_error(run):
    dump = run / "dump.lammpstrj"
    lines = dump.read_text().splitlines(keepends=True)
    fields = lines[9 + 5].split()
    fields[6] = "nan"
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
