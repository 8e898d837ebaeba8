"""Physics of the dump-based depth profiles, on synthetic dumps with known fields."""
import numpy as np
import pytest
from scipy.integrate import quad

pytest.importorskip("MDAnalysis", reason="the post-processing needs the [dem] extra")

from rheo_model.units import RHO_P
from validation.post.profiles import gaussian_matrix, profile_run, sphere_volume_below
from support.synthetic import simple_cubic, write_run

STRESS_UNIT = 0.6 * RHO_P  # a LAMMPS stress over this is in rho g d (phi_units = 0.6)
# Velocities are stored as float32 by MDAnalysis: relative rounding 6e-8, so 1e-5
# relative tolerances below are "exact up to storage".
FLOAT32 = 1e-5


def box(lx, ly, zlo, zhi):
    return np.array([[0.0, lx], [0.0, ly], [zlo, zhi]])


def lattice_run(tmp_path, n_frames=10, velocity=None, virial=None, zlo=0.0, z_ref=0.0,
                layers=10, deck="chute", z0=0.5, **kw):
    """Simple cubic lattice (spacing 1, radius 0.5: phi = pi/6) of 10 x 10 x `layers`
    grains, lowest layer at LAMMPS z = z0; velocity(pos, frame) and virial(pos) give the
    per-atom columns."""
    pos = simple_cubic(10, 10, layers, z0=z0)
    n = len(pos)
    frames = [dict(step=100 * k, box=box(10, 10, zlo, z0 + layers + 1), positions=pos,
                   velocities=np.zeros((n, 3)) if velocity is None else velocity(pos, k),
                   virial=np.zeros((n, 6)) if virial is None else virial(pos))
              for k in range(n_frames)]
    return write_run(tmp_path / "run", frames, deck=deck, z_ref=z_ref, **kw)


def test_sphere_volume_below_limits():
    r = 0.7
    assert sphere_volume_below(-1.0, r) == 0.0
    assert sphere_volume_below(1.0, r) == pytest.approx(4 / 3 * np.pi * r**3, rel=1e-14)
    assert sphere_volume_below(0.0, r) == pytest.approx(2 / 3 * np.pi * r**3, rel=1e-14)


def test_gaussian_matrix_is_exact_convolution():
    """A field constant on bins (|field| <= 1), convolved with the normal density: against
    quadrature; the kernel is cut beyond 4 widths, losing at most 2 ndtr(-4) = 6.3e-5 of
    the weight, hence abs 7e-5. A constant field stays constant to that cut."""
    edges = np.linspace(-3, 3, 61)
    values = np.sin(edges[:-1])
    z = np.array([-0.37, 0.0, 0.61])  # 4 widths from the ends of the field
    w = 0.5
    smoothed = gaussian_matrix(z, edges, w) @ values
    field = lambda s: values[np.clip(np.searchsorted(edges, s, "right") - 1, 0, 59)]
    for zj, sj in zip(z, smoothed):
        direct = quad(lambda s: field(s) * np.exp(-0.5 * ((zj - s) / w) ** 2)
                      / (w * np.sqrt(2 * np.pi)), -3, 3, points=edges, limit=200)[0]
        assert sj == pytest.approx(direct, rel=0, abs=7e-5)
    assert np.allclose(gaussian_matrix(z, edges, w).sum(1), 1, atol=7e-5)


def test_simple_cubic_volume_fraction_is_pi_over_6(tmp_path):
    """Interior bins of a simple cubic packing hold exactly pi/6 when the bin spans whole
    lattice periods (bin 1) or half periods cut through the centres (bin 0.5, edges on the
    layers); bins cut elsewhere hold the analytic slab volumes. Exact to rounding."""
    run = lattice_run(tmp_path, n_frames=5, z0=0.5)
    interior = slice(2, 16)
    for bin_width in (1.0, 0.5):
        p = profile_run(run, bin=bin_width)
        assert np.allclose(p.phi[interior if bin_width == 0.5 else slice(1, 8)], np.pi / 6,
                           rtol=1e-12, atol=0)
    # Edges at z = k/2 + 1/4 (z_ref 0.25): a bin centred on a layer holds the middle slab
    # |s| < 1/4 of its sphere, the next one the two caps 1/4 < |s| < 1/2.
    run_off = lattice_run(tmp_path / "off", n_frames=5, z0=0.5, z_ref=0.25)
    p = profile_run(run_off, bin=0.5)
    middle = 2 * np.pi * (0.25 * 0.25 - 0.25**3 / 3) / 0.5
    caps = (np.pi / 6 - middle * 0.5) / 0.5
    assert np.allclose(p.phi[2:16:2], middle, rtol=1e-12)
    assert np.allclose(p.phi[3:16:2], caps, rtol=1e-12)


def test_gaussian_volume_fraction(tmp_path):
    """With a Gaussian of width 0.5 the period-1 layering is damped by
    exp(-2 pi^2 w^2) = 0.7 %: interior phi within 1 % of pi/6."""
    run = lattice_run(tmp_path, n_frames=5)
    p = profile_run(run, bin=0.25, width=0.5)
    interior = (p.z > 2.5) & (p.z < 8.5)
    assert np.allclose(p.phi[interior], np.pi / 6, rtol=0.01)


def test_uniform_virial_gives_known_stress(tmp_path):
    """c_sa = -(pressure tensor x volume per grain), one grain per d^3: P = s_p and
    tau = -Pi_xz = s_xz (LAMMPS units) over phi_units * rho_p, exactly (no velocities, so
    no kinetic part)."""
    s_p, s_xz = 3.0, 1.2
    virial = lambda pos: np.tile([-s_p, -s_p, -s_p, 0.0, s_xz, 0.0], (len(pos), 1))
    p = profile_run(lattice_run(tmp_path, virial=virial), bin=1.0)
    full = slice(0, 9)
    assert np.allclose(p.pressure[full], s_p / STRESS_UNIT, rtol=1e-12)
    assert np.allclose(p.shear_stress[full], s_xz / STRESS_UNIT, rtol=1e-12)
    assert np.allclose(p.mu[full], s_xz / s_p, rtol=1e-12)
    assert np.allclose(p.pressure_err[full], 0, atol=1e-12)  # static: no block scatter


def test_streaming_velocity_not_in_kinetic_stress(tmp_path):
    """Thermal velocities of variance T on a plug flow U: the kinetic pressure is
    n m T / (phi_units rho_p) whatever U. Same thermal velocities with U = 0 and U = 5:
    equal to float32 storage; vs n m T: 2000 samples per component and bin give a
    relative scatter sqrt(2/6000) = 2 % on the trace, tolerance 8 % (4 sigma)."""
    temperature = 0.04
    def velocity(plug):
        def v(pos, k):
            rng = np.random.default_rng(k)
            return rng.normal(0, np.sqrt(temperature), (len(pos), 3)) + [plug, 0, 0]
        return v
    still = profile_run(lattice_run(tmp_path / "a", n_frames=20, velocity=velocity(0.0)), bin=1.0)
    moving = profile_run(lattice_run(tmp_path / "b", n_frames=20, velocity=velocity(5.0)), bin=1.0)
    full = slice(0, 9)
    assert np.allclose(moving.u[full], still.u[full] + 5.0, rtol=FLOAT32)
    assert np.allclose(moving.kinetic_pressure[full], still.kinetic_pressure[full],
                       rtol=1e-4)  # float32 velocities ~5: 5e-7 absolute on v, 1e-4 on v'^2
    expected = 1.0 * 1.0 * temperature / STRESS_UNIT  # n = 1 per d^3, m = 1
    assert np.allclose(moving.kinetic_pressure[full], expected, rtol=0.08)
    assert np.allclose(moving.pressure[full], expected, rtol=0.08)  # no virial here


def test_bagnold_chute_profile(tmp_path):
    """A Bagnold chute: P = cos(theta)(h - z), tau = tan(theta) P (through c_sa),
    u = (2/3) I sqrt(phi cos) (h^1.5 - (h - z)^1.5). One lattice layer at each bin centre,
    with the box's lower corner at z = -2.3 and the base at z = 1.2 (MDAnalysis shifts
    frames by the lower corner: this checks the shift is undone). Expected: mu = tan
    exactly; I recovered to the second-order central-difference error
    b^2 u'''/(6 u') = (h - z)^-2 / 16 <= 0.7 % for h - z >= 3; tolerance 1 %."""
    theta, i0, h, z_base = np.radians(24), 0.3, 10.0, 1.2
    unit = STRESS_UNIT
    def height(pos):
        return pos[:, 2] - z_base
    def velocity(pos, k):
        u = 2 / 3 * i0 * np.sqrt(0.6 * np.cos(theta)) * (h**1.5 - np.clip(h - height(pos), 0, None) ** 1.5)
        return np.column_stack([u, 0 * u, 0 * u])
    def virial(pos):
        p = np.cos(theta) * (h - height(pos)) * unit
        return np.column_stack([-p, -p, -p, 0 * p, np.tan(theta) * p, 0 * p])
    run = lattice_run(tmp_path, velocity=velocity, virial=virial, zlo=-2.3, z_ref=z_base,
                      z0=z_base + 0.5, layers=10)
    p = profile_run(run, bin=1.0)
    assert p.coordinate == "height above base"
    assert np.allclose(p.z[:10], np.arange(10) + 0.5)
    assert np.allclose(p.pressure[:10], np.cos(theta) * (h - p.z[:10]), rtol=1e-12)
    assert np.allclose(p.mu[:10], np.tan(theta), rtol=1e-12)
    assert np.allclose(p.u[:10], velocity(np.column_stack([0 * p.z, 0 * p.z, p.z + z_base]),
                                          0)[:10, 0], rtol=FLOAT32)
    bulk = (p.z > 1) & (p.z < h - 3)
    assert np.allclose(p.I[bulk], i0, rtol=0.01)


def test_plane_shear_depth_below_plate(tmp_path):
    """Plane shear: the coordinate is the depth below the plate; u = exp(-depth/2)
    decreases downwards, so gamma_dot = du/dz (LAMMPS z) is positive. One layer at each
    bin centre: u exact to float32 storage; central differences on an exponential of
    decay length 2 with bin 1: relative error b^2 / (6 * 2^2) = 4 %, tolerance 5 %."""
    z_plate = 10.5
    def velocity(pos, k):
        u = np.exp(-(z_plate - pos[:, 2]) / 2)
        return np.column_stack([u, 0 * u, 0 * u])
    p = profile_run(lattice_run(tmp_path, velocity=velocity, deck="shear_gravity",
                                z_ref=z_plate, z0=1.0), bin=1.0)
    assert p.coordinate == "depth below plate"
    assert np.allclose(p.z[:10], np.arange(10) + 0.5)
    assert np.allclose(p.u[:10], np.exp(-p.z[:10] / 2), rtol=FLOAT32)
    inner = slice(1, 9)
    assert np.allclose(p.gamma_dot[inner], 0.5 * np.exp(-p.z[inner] / 2), rtol=0.05)


def test_empty_bins_are_nan_and_flagged(tmp_path):
    """Bins without a grain centre: NaN velocity, stress, I, mu, and `empty` set."""
    p = profile_run(lattice_run(tmp_path, z0=0.75), bin=0.5)
    assert p.empty.any() and (~p.empty).any()
    for name in ("u", "pressure", "shear_stress", "I", "mu"):
        assert np.all(np.isnan(getattr(p, name)[p.empty])), name
    assert np.all(np.isfinite(p.u[~p.empty]))


def test_block_errors_match_sampling_noise(tmp_path):
    """Independent Gaussian velocities (std s) on 100 grains per bin and 40 frames: the
    standard error of u is s / sqrt(4000). With 10 blocks one bin's estimate scatters by
    24 %; the median over 9 bins is within 20 %."""
    s = 0.2
    def velocity(pos, k):
        return np.random.default_rng(100 + k).normal(0, s, (len(pos), 3))
    p = profile_run(lattice_run(tmp_path, n_frames=40, velocity=velocity), bin=1.0,
                    n_blocks=10)
    ratio = p.u_err[:9] / (s / np.sqrt(4000))
    assert 0.8 < np.median(ratio) < 1.2


def test_box_lower_corner_moving_between_frames(tmp_path):
    """Grains fixed in LAMMPS coordinates while the box's lower bound changes from frame
    to frame (shrink-wrapped box): the profile is that of a single frame."""
    pos = simple_cubic(10, 10, 10, z0=0.5)
    n = len(pos)
    frames = [dict(step=k, box=box(10, 10, -0.3 * k, 12), positions=pos,
                   velocities=np.zeros((n, 3)), virial=np.zeros((n, 6))) for k in range(5)]
    p = profile_run(write_run(tmp_path / "run", frames), bin=1.0)
    assert np.allclose(p.phi[:9], np.pi / 6, rtol=1e-12)
    assert np.allclose(p.n_grains[:10], 100)
