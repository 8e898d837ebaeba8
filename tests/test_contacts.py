"""The contact-resolved stress (validation.post.contacts) on a synthetic stack with known forces:
10 x 10 columns of touching grains (radius 0.5, mass 1) on a frozen base layer of smaller
grains (radius 0.25), each contact carrying the weight of the grains above plus a known
damping part."""
import numpy as np
import pytest

pytest.importorskip("MDAnalysis", reason="the post-processing needs the [dem] extra")

from validation.post.contacts import ContactMismatch, branch_weights
from rheo_model.units import RHO_P
from validation.post.profiles import profile_run
from support.synthetic import simple_cubic, write_run

STRESS_UNIT = 0.6 * RHO_P  # a LAMMPS stress over this is in rho g d (phi_units = 0.6)
LAYERS, GAMMAN, SLIP, CLOSING, DT, PUSH = 6, 50.0, 0.3, 0.01, 1e-4, 80.0
LAW = {"damping": "mass_velocity", "gamman": GAMMAN, "dt": DT}


def stack(tmp_path, n_frames=5, pair_frames=None, stress_law=LAW, dumped_push=PUSH):
    """The stack at rest, base at LAMMPS z = -0.5 (the profile's origin), layer k at
    k + 0.25 (0.75 + k above the base: every 1 d bin holds centres).

    The force from below on a grain of layer k is the weight it carries, L - k (m g),
    along z, plus the tangential -SLIP (L - k) along x (friction holding it against a
    downslope pull); the per-atom virials hold each contact's r_a f_b in halves. Each
    layer closes on the one below at CLOSING sqrt(g d) at the half step where LAMMPS
    computed those forces; the dumped velocities are half a step later under a total
    force PUSH (m g, along z) on every flowing grain (the force dump holds
    `dumped_push`). That changes the closing speed on the frozen base by dt PUSH / 2, so
    the pair dump, which LAMMPS evaluates at the dumped velocities, gives each base contact
    a normal force gamman dt PUSH / 2 = 0.2 m g smaller. Frames at steps 100, 200, ...
    (step 0 is a setup frame, not taken to the half step)."""
    base = simple_cubic(10, 10, 1, z0=-0.5)
    flow = simple_cubic(10, 10, LAYERS, z0=0.25)
    positions = np.vstack([base, flow])
    types = np.r_[np.full(100, 2), np.ones(len(flow), int)]
    layer = np.r_[np.full(100, -1), np.round(flow[:, 2] - 0.25).astype(int)]
    radius = np.r_[np.full(100, 0.25), np.full(len(flow), 0.5)]
    velocities = np.zeros((len(positions), 3))
    velocities[:, 2] = np.where(layer >= 0, -CLOSING * (layer + 1) + 0.5 * DT * PUSH, 0.0)
    force = np.zeros((len(positions), 3))
    force[:, 2] = np.where(layer >= 0, dumped_push, 0.0)
    rows, virial = [], np.zeros((len(positions), 6))
    for i in np.flatnonzero(layer >= 0):
        below = np.flatnonzero((np.abs(positions[:, 0] - positions[i, 0]) < 1e-9)
                               & (np.abs(positions[:, 1] - positions[i, 1]) < 1e-9)
                               & (layer == layer[i] - 1))
        j = int(below[0])
        lag = GAMMAN * 0.5 * DT * PUSH if types[j] == 2 else 0.0  # eta = gamman m_i (frozen j)
        carried = LAYERS - layer[i]
        r = positions[i] - positions[j]
        rows.append([i + 1, j + 1, carried - lag, -SLIP * carried, 0, 0, *r])
        f = np.array([-SLIP * carried, 0, carried])
        half = 0.5 * np.r_[r * f, r[0] * f[1], r[0] * f[2], r[1] * f[2]]  # LAMMPS: r_a f_b
        virial[i] -= half
        virial[j] -= half
    table = np.array(rows)
    frames = [dict(step=100 * k, box=np.array([[0, 10], [0, 10], [-1, LAYERS + 1.0]]),
                   positions=positions, velocities=velocities, virial=virial, types=types,
                   radius=radius)
              for k in range(1, n_frames + 1)]
    pair_frames = range(1, n_frames + 1) if pair_frames is None else pair_frames
    return write_run(tmp_path / "stack", frames, z_ref=-0.5, steady_from=100,
                     pairs=[(100 * k, table) for k in pair_frames],
                     forces=[(100 * k, force) for k in range(1, n_frames + 1)],
                     parameters=stress_law)


def test_branch_weights_share_a_contact_by_its_extent():
    """A branch from 0.2 to 1.4 over bins of 0.5 from 0: 0.3, 0.5, 0.4 of its 1.2 d in
    bins 0, 1, 2; a horizontal one goes whole to its bin. Exact up to rounding."""
    k, w = branch_weights(np.array([0.2, 0.7]), np.array([1.4, 0.7]), 0.0, 0.5)
    assert np.allclose(w.sum(1), 1, atol=1e-12)
    assert dict(zip(k[0], w[0])) == pytest.approx({0: 0.25, 1: 5 / 12, 2: 1 / 3, 3: 0.0})
    assert (k[1][w[1] > 0].tolist(), w[1].max()) == ([1], 1.0)


def test_contact_stress_is_the_weight_above_each_plane(tmp_path):
    """A plane between the centres of layers k - 1 and k carries L - k per column (m g
    over 1 d^2): over the 1 d bin [k, k + 1), 0.75 of it at L - k and 0.25 at L - k - 1,
    so sigma_zz = L - k - 0.25 exactly, the bin next to the base included (the per-atom
    virial gave 4-7 % less there on a real bed); tau / sigma_zz is SLIP on every bin.
    Exact up to the dump's 9 significant digits, hence rel 1e-6."""
    p = profile_run(stack(tmp_path), bin=1.0)
    assert p.stress_method.startswith("contacts")
    inside = p.z < LAYERS
    carried = LAYERS - np.floor(p.z[inside]) - 0.25
    assert p.normal_stress[inside] == pytest.approx(carried / STRESS_UNIT, rel=1e-6)
    assert p.mu[inside] == pytest.approx(SLIP * p.normal_stress[inside] / p.pressure[inside], rel=1e-6)
    assert p.shear_stress[inside] == pytest.approx(SLIP * carried / STRESS_UNIT, rel=1e-6)


def test_per_atom_virial_smears_the_near_base_stress(tmp_path):
    """The same stack through the per-atom virial (stress = virial): its first bin above
    the base is not the weight (the reason for the contact stress), and its
    per-atom xz slot (r_x f_z = 0 for vertical contacts) has no shear stress at all."""
    p = profile_run(stack(tmp_path), bin=1.0, stress="virial")
    assert p.stress_method.startswith("per-atom")
    assert abs(p.normal_stress[0] * STRESS_UNIT / (LAYERS - 0.25) - 1) > 0.05
    assert np.allclose(p.shear_stress[p.z < LAYERS], 0, atol=1e-9)


@pytest.mark.parametrize("dumped_push, shown", [(0.0, "0.77%"), (0.99 * PUSH, "0.01%")])
def test_velocities_are_taken_back_to_the_half_step(tmp_path, dumped_push, shown):
    """The control for the exact test above: a force dump without the push (the dumped
    velocities then taken for the half-step ones) leaves each of the 100 base contacts
    0.2 m g short: 0.77 % of the frame's virial trace, which the frame check refuses. A
    force dump 1 % short of the push leaves 0.0077 %, below the 1e-4 that the ghost
    images' missing half step left on real chutes (VIRIAL_RTOL's notes): refused too."""
    with pytest.raises(ContactMismatch, match=f"at step 100 .* by {shown}"):
        profile_run(stack(tmp_path, dumped_push=dumped_push), bin=1.0)


def test_a_push_dumped_to_six_digits_passes_the_frame_check(tmp_path):
    """A force dump 2e-5 short of the push (1.5e-7 of the trace, the 6-digit round-off
    measured on real frames, VIRIAL_RTOL's notes) is accepted: the profile takes its
    stress from the contacts."""
    p = profile_run(stack(tmp_path, dumped_push=PUSH * (1 - 2e-5)), bin=1.0)
    assert p.stress_method.startswith("contacts")


def test_pair_dump_must_cover_the_window(tmp_path):
    """A pair dump missing frames: auto falls back to the per-atom virial and says so;
    stress = contacts refuses with the count; a damping law not rebuilt likewise."""
    run = stack(tmp_path, pair_frames=range(1, 4))
    assert profile_run(run).stress_method.startswith("per-atom")
    with pytest.raises(ValueError, match="holds 3 of 5"):
        profile_run(run, stress="contacts")
    with pytest.raises(ValueError, match="is not one of"):
        profile_run(run, stress="planes")
    tsuji = stack(tmp_path / "t", stress_law={"damping": "tsuji", "gamman": 0.5})
    with pytest.raises(ValueError, match="tsuji"):
        profile_run(tsuji, stress="contacts")


def test_local_dump_frames_with_no_contacts_and_unknown_ids(tmp_path):
    """A frame without contacts (a loose pour) reads as an empty table of the dump's 9
    columns; an atom id that the atom dump does not hold is refused by name."""
    from validation.post.contacts import PAIR_COLUMNS, scan_frames
    from support.synthetic import write_local
    path = tmp_path / "dump.pairs"
    write_local(path, [(0, np.zeros((0, 9))), (10, np.array([[1, 99, 1.0, 0, 0, 0, 0, 0, 1]]))],
                PAIR_COLUMNS, "ENTRIES")
    index = scan_frames(path, PAIR_COLUMNS)
    assert index.steps.tolist() == [0, 10] and index.read(0).shape == (0, 9)
    run = stack(tmp_path)
    (run / "dump.pairs").write_text((run / "dump.pairs").read_text().replace("\n102 101 ", "\n102 9999 ", 1))
    with pytest.raises(ValueError, match="names atom ids that the atom dump does not hold"):
        profile_run(run, bin=1.0)


def test_local_dump_cut_in_its_last_frame_or_with_a_corrupt_count(tmp_path):
    """The pair dump of a run still writing ends inside a frame: that frame is left out.
    A count line that is not a number is a corrupt header, named by frame."""
    from validation.post.contacts import PAIR_COLUMNS, scan_frames
    from support.synthetic import write_local
    path = tmp_path / "dump.pairs"
    rows = np.array([[1, 2, 1.0, 0, 0, 0, 0, 0, 1], [2, 3, 2.0, 0, 0, 0, 0, 0, 1]])
    write_local(path, [(0, rows), (10, rows), (20, rows)], PAIR_COLUMNS, "ENTRIES")
    text = path.read_text()
    for cut in (1, len(text.splitlines()[-1]) + 2):  # inside the last line; the whole last line
        path.write_text(text[:-cut])
        assert scan_frames(path, PAIR_COLUMNS).steps.tolist() == [0, 10]
    path.write_text(text.replace("ITEM: NUMBER OF ENTRIES\n2\n", "ITEM: NUMBER OF ENTRIES\nx\n", 2))
    with pytest.raises(ValueError, match="frame 0 has a corrupt dump header"):
        scan_frames(path, PAIR_COLUMNS)


def test_a_ghost_image_is_already_at_the_half_step():
    """Two grains closing at 0.2 (end of step) on a contact whose second grain is a ghost
    image (across the periodic boundary): pair/local took the ghost's velocity at the half
    step, so only the first grain's lag is undone. Here both lag by 0.01 towards each other:
    the correction is gamman m_eff (0.01 + 0.01) for a local pair, gamman m_eff 0.01 for a
    ghost pair (m_eff = 1/2)."""
    from validation.post.contacts import DampingLaw, contacts_of
    table = np.array([[1, 2, 10.0, 0, 0, 0, 1.0, 0, 0]])  # r = x_1 - x_2 along x
    v_end = np.array([[-0.1, 0, 0], [0.1, 0, 0]])
    v_half = np.array([[-0.09, 0, 0], [0.09, 0, 0]])
    args = (table, np.array([0]), np.array([1]), v_end, v_half, np.ones(2), np.zeros(2, bool),
            DampingLaw("mass_velocity", GAMMAN))
    local = contacts_of(*args).f[0, 0]
    ghost = contacts_of(*args, ghost=np.array([True])).f[0, 0]
    assert local == pytest.approx(10 - GAMMAN * 0.5 * 0.02, rel=1e-12)
    assert ghost == pytest.approx(10 - GAMMAN * 0.5 * 0.01, rel=1e-12)
