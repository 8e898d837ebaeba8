"""Post-processing of a real (short) LAMMPS run of the project's plane-shear deck: the
dump profile against the in-situ fix ave/chunk profile, and momentum balance."""
import numpy as np
import pytest

pytest.importorskip("MDAnalysis")  # needs the [dem] extra

from dem_inputs.engine import runner
from validation.post.insitu import cross_check
from validation.post.profiles import profile_run

pytestmark = pytest.mark.dem

# 682 flowing grains, 10 x 10 box, bed depth 6, p0 = 5, plate at 0.5 sqrt(g d):
# about 13 s on one core. Three time units are too short for the runner's steady test
# (plate friction and KE, blocks and halves within 5 %), so the checks below average the
# last half (steps 15000-30000, after the band has formed in ~1 time unit) explicitly.
WINDOW = dict(from_step=15000, allow_unsteady=True)
SHEAR = dict(h=6, p0=5, us=0.5, settle_steps=40000, steps=30000, thermo_every=100,
             dump_every=500, profile_every=500, profile_sample=25, restart_every=10000)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("post_shear")
    record = runner.run("shear_gravity", out, SHEAR, progress=None, watch=runner.Watch(window=1.0))
    assert record["status"] == "finished"
    return out


def test_dump_profile_matches_insitu(run):
    """Same bins, same window, different samples (the dump every 500 steps, the in-situ
    profile every 25): the velocity difference is statistical, so within 4 combined
    standard errors; bin densities within 2 % (sampling noise of the mean count, ~0.5 %)."""
    check = cross_check(run, **WINDOW)
    assert check.max_z_score < 4
    assert check.max_density_rel_diff < 0.02


def test_plane_shear_momentum_balance(run):
    """Steady plane shear: tau uniform with depth (no body force along x) and
    sigma_zz = p0 + (phi / phi_units) * depth (the bed's weight). In the bulk (1.5 < depth
    < 5.5, away from the plate and the base): tau within 4 standard errors of its mean,
    the slope of sigma_zz within 15 % of phi/0.6 and its intercept within 1 of p0 = 5
    (4 times their fit uncertainty from the block errors of about 0.2 rho g d per bin)."""
    p = profile_run(run, **WINDOW)
    assert p.coordinate == "depth below plate" and p.flags == ("steady state not reached",)
    bulk = (p.z > 1.5) & (p.z < 5.5)
    tau, err = p.shear_stress[bulk], p.shear_stress_err[bulk]
    mean = np.average(tau, weights=err**-2)
    assert np.all(np.abs(tau - mean) < 4 * err)
    slope, intercept = np.polyfit(p.z[bulk], p.normal_stress[bulk], 1)
    assert slope == pytest.approx(p.phi[bulk].mean() / 0.6, rel=0.15)
    assert intercept == pytest.approx(5.0, abs=1.0)
    assert np.all(np.diff(p.u[bulk]) < 0)  # the velocity decays away from the plate


@pytest.fixture(scope="module")
def static_bed(tmp_path_factory):
    """A bed at rest on the standard base (chute tilted 0.01 degree: it arrests, a flagged
    result), profiled over its last 4 time units; and its weight above each bin centre,
    integral of phi / phi_units (rho g d). About 40 s on one core."""
    out = tmp_path_factory.mktemp("static_bed")
    record = runner.run("chute", out, dict(
        theta=0.01, h=6, settle_steps=60000, steps=120000, thermo_every=100,
        dump_every=2000, profile_every=2000, profile_sample=100, restart_every=20000),
        progress=None, watch=runner.Watch(window=2.0))
    assert record["status"] == "arrested"
    with pytest.raises(ValueError, match="arrested"):
        profile_run(out)
    p = profile_run(out, allow_unsteady=True, from_step=50000)
    assert any("arrested" in f for f in p.flags)
    weight = (np.cumsum((p.phi / 0.6)[::-1])[::-1] - 0.5 * p.phi / 0.6) * p.bin
    return p, weight


def test_static_bed_normal_stress_is_its_weight(static_bed):
    """A bed at rest carries its own weight: sigma_zz(z) = weight above z. This checks the
    per-atom virial sign, its volume and unit conversion (1 / (0.6 * 6/pi)) and the volume
    fraction together. In the bulk (1 < z < 5.5) the fit of sigma_zz against the weight has
    slope 1 within 3 % and intercept 0 within 0.2: the bins deviate by up to 0.15 from the
    weight through the grain-scale force network of the static packing, not through noise
    (their block errors are ~0.005)."""
    p, weight = static_bed
    bulk = (p.z > 1) & (p.z < 5.5)
    slope, intercept = np.polyfit(weight[bulk], p.normal_stress[bulk], 1)
    assert slope == pytest.approx(1, abs=0.03)
    assert intercept == pytest.approx(0, abs=0.2)


def test_near_base_stress_carries_the_weight(static_bed):
    """The lowest d above the base carries the weight: the contact stress (each force laid
    along its branch vector, base contacts included) gives, at rest, the weight of the
    grain centres above each plane. Over z in [0, 1] d it is compared with the weight of
    the measured phi, which spreads each grain's mass over its volume instead of its
    centre: for the layer whose centres lie within a radius of z = 1 that moves up to
    (3/16) of a grain's weight across the bin edge, about 1 % of the 6 d bed's weight.
    Tolerance 3 % (asked by issue 9). The per-atom virial, spread over grain volumes, was
    4 % off here (its test had 7 %)."""
    p, weight = static_bed
    assert p.stress_method.startswith("contacts")
    near = p.z < 1
    assert p.normal_stress[near].mean() == pytest.approx(weight[near].mean(), rel=0.03)
