"""The in-situ profile (fix ave/chunk) reader and its cross-check with the dump profile."""
import numpy as np
import pytest

pytest.importorskip("MDAnalysis")  # needs the [dem] extra

from validation.post.insitu import cross_check, read_insitu
from support.synthetic import simple_cubic, write_chunk, write_run


def sheared_run(tmp_path, n_frames=10, zlo=-0.5, bin=1.0):
    """Lattice layers with a linear profile plus thermal noise, and profile.chunk made
    from the very same frames (one output per frame) on bins from the box's lower bound."""
    pos = simple_cubic(6, 6, 8, z0=0.3)
    n = len(pos)
    frames, outputs = [], []
    edges = zlo + bin * np.arange(int(np.ceil((9.5 - zlo) / bin)) + 1)
    centres = (edges[:-1] + edges[1:]) / 2
    for k in range(n_frames):
        v = np.random.default_rng(k).normal(0, 0.05, (n, 3))
        v[:, 0] += 0.2 * pos[:, 2]
        frames.append(dict(step=100 * k, box=np.array([[0, 6], [0, 6], [zlo, 9.5]]),
                           positions=pos, velocities=v, virial=np.zeros((n, 6))))
        j = np.digitize(pos[:, 2], edges) - 1
        count = np.bincount(j, minlength=len(centres)).astype(float)
        with np.errstate(invalid="ignore"):
            vx = np.nan_to_num(np.bincount(j, v[:, 0], len(centres)) / count)
        outputs.append((100 * k, centres, count, vx, count / (36 * bin)))
    run = write_run(tmp_path / "run", frames)
    write_chunk(run / "profile.chunk", outputs)
    return run


def test_read_insitu(tmp_path):
    p = read_insitu(sheared_run(tmp_path) / "profile.chunk", from_step=300, n_blocks=3)
    assert p.n_outputs == 7 and p.steps == (300, 900)
    assert p.bin == pytest.approx(1.0)
    full = p.count > 0
    assert np.allclose(p.count[full], 36)
    # layer at centre + 0.3, u = 0.2 z; noise 0.05 / sqrt(36 * 7) = 0.003: 0.02 is 6 sigma
    assert np.allclose(p.u[full], 0.2 * (p.z[full] + 0.3), atol=0.02)


def test_cross_check_same_data_agrees_exactly(tmp_path):
    """Both profiles from the same frames on the same bins: the velocities agree to the
    chunk file's 9 significant digits and float32 dump velocities (1e-6), so |z-score| is
    far below 1, and the number densities agree to rounding."""
    check = cross_check(sheared_run(tmp_path), n_blocks=5)
    assert check.max_z_score < 1e-2
    assert check.max_density_rel_diff < 1e-9


def test_truncated_chunk_file(tmp_path):
    run = sheared_run(tmp_path)
    text = (run / "profile.chunk").read_text().splitlines()
    (run / "profile.chunk").write_text("\n".join(text[:-3]) + "\n")
    with pytest.raises(ValueError, match="truncated"):
        read_insitu(run / "profile.chunk")
