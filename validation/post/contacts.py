"""Contact-resolved stress: each contact's force laid along its branch vector.

The contact part of the stress in a bin is the method-of-planes stress averaged over the
bin (Todd, Evans & Daivis 1995; the line-integral coarse-graining of Weinhart et al. 2012):

    sigma_ab(bin) = (1 / (A h)) sum_c f_a r_b L_c(bin) / |r_z|,

with r = x_i - x_j the branch vector of contact c, f the force on i from j, A the box
area, h the bin height and L_c(bin) the length of the contact's z-extent inside the bin
(a horizontal contact goes whole to the bin of its height). Compressive positive, in
LAMMPS' component order xx yy zz xy xz yz (`Contacts.virial`: the shear slots are the
tractions on horizontal planes); its trace over a frame's contacts equals that of the
per-atom virials, -sum(c_sa). At rest, sigma_zz on any plane is then the weight of the
grain centres above it, to the grain; the per-atom virial spread over grain volumes is
not, within a grain of a wall.

The forces come from the deck's local dump (`dump.pairs`, written with the atom dump):
LAMMPS `compute property/local patom1 patom2` and `compute pair/local force p1 p2 p3 p10
p11 p12`, both with `cutoff radius` so that they list the same contacts in the same order:
the normal force |F_n| (elastic and damping), the tangential force f_t on i (p1-p3,
damping and Coulomb cap included) and r (p10-p12). pair/local evaluates them again at the
dump, with the end-of-step velocities of the grains (and the half-step velocities of the
ghost images that stand for a grain across the periodic boundary, which LAMMPS does not
update after the step), while velocity Verlet computed the forces that moved the grains
(and the per-atom virials) with the half-step ones, v - dt f / (2 m); the dumped normal
force is therefore taken back to the half step by the deck's damping law (`DampingLaw`),
with each grain's total force f from `dump.forces` (a check in LAMMPS on two colliding
grains: docs/lab_notes.md). The trace of r f only sees the normal force (f_t is
perpendicular to r), so every frame's contacts are checked against the atoms' per-atom
virials to VIRIAL_RTOL. The tangential force stays as dumped: its
damping is off by gamma_t dt / 2 times the change of the sliding speed over half a step,
which bounds it to ~0.25 % of the contact force (gamma_t = gamma_n / 2, dt = 1e-4); the
setup frame (step 0) needs no correction.

Units: lj (d = 1, g = 1, rho_p = rheo_model.units.RHO_P, a grain of radius r has mass (2r)^3); forces in
m g, lengths in d, velocities in sqrt(g d), times in sqrt(d/g), virials (f r) in m g d.
"""
from dataclasses import dataclass
from itertools import islice
from pathlib import Path

import numpy as np

from validation.post.dumps import walk_frames

PAIRS_NAME = "dump.pairs"
FORCES_NAME = "dump.forces"
FORCE_COLUMNS = ("id", "fx", "fy", "fz")
"""Each grain's total force (m g) at the pair dump's steps, sorted by id."""
PAIR_COLUMNS = ("c_pp[1]", "c_pp[2]", "c_pf[1]", "c_pf[2]", "c_pf[3]", "c_pf[4]",
                "c_pf[5]", "c_pf[6]", "c_pf[7]")
"""id_i id_j |F_n| (elastic and damping, at the end-of-step velocities; m g) f_t (x y z, on
i; m g) r = x_i - x_j (x y z; d), as in.output writes them."""
VIRIAL_RTOL = 1e-5
"""Largest relative difference between a frame's contact virial trace and the atoms'
per-atom virial trace, for a serial run. Measured: at most 1.7e-7 (median 4e-8) over 400
frames each of a 21 and a 22 degree chute (the 6-digit per-atom virials); without the
half-step correction the same frames were 1.2-1.7e-3 off, and 1e-4 with it but without
the ghost images' half-step velocities (`ContactSource.contacts_at`)."""
VIRIAL_RTOL_MPI = 5e-4
"""The same on several MPI ranks: a contact across two ranks' subdomains also has a ghost
as its second grain, which the dump does not tell; left uncorrected, such contacts were
up to 1.8e-4 off in a serial run's worst frame when all ghosts were."""
DAMPING_STYLES = ("mass_velocity", "velocity")
"""Normal damping laws handled here: F_d = -eta (v_i - v_j).n, eta = gamman m_eff
(mass_velocity; m_eff = m_i m_j / (m_i + m_j), the other grain's mass when one is
frozen) or gamman (velocity)."""
SETUP_STEP = 0
"""The production stage's setup frame: its forces used the dumped velocities themselves."""


@dataclass(frozen=True)
class FrameIndex:
    """One pass over a local dump's (or a plain atom dump's) headers: path, columns,
    steps (n_frames,), offsets (byte offset of each frame's first line of values) and
    counts (lines per frame).

    ``steps`` are LAMMPS timesteps; ``columns`` the names of the frame's values, as
    :func:`scan_frames` was asked for them.
    """

    path: Path
    columns: tuple
    steps: np.ndarray
    offsets: np.ndarray
    counts: np.ndarray

    def frame_of(self, step):
        """Index of the frame written at `step` (KeyError if there is none).

        Parameters
        ----------
        step : int
            A LAMMPS timestep.

        Returns
        -------
        int

        Raises
        ------
        KeyError
            If the dump holds no frame at `step`.
        """
        k = int(np.searchsorted(self.steps, step))
        if k == len(self.steps) or self.steps[k] != step:
            raise KeyError(step)
        return k

    def covers(self, steps):
        """True when the dump holds a frame at every one of `steps`.

        Parameters
        ----------
        steps : array_like of int
            LAMMPS timesteps.

        Returns
        -------
        bool
        """
        return bool(np.all(np.isin(steps, self.steps)))

    def read(self, frame):
        """(n, len(columns)) array of frame `frame`'s values (ValueError if a line has
        another number of values).

        Parameters
        ----------
        frame : int
            The frame's index (:meth:`frame_of`).

        Returns
        -------
        numpy.ndarray
            One row per line of the frame, in the dump's units (lj: forces m g, lengths d).

        Raises
        ------
        ValueError
            If the frame's lines do not hold len(columns) values each.
        """
        n = int(self.counts[frame])
        if n == 0:
            return np.zeros((0, len(self.columns)))
        with open(self.path, "rb") as f:
            f.seek(int(self.offsets[frame]))
            table = np.loadtxt(islice(f, n), ndmin=2)
        if table.shape[1] != len(self.columns):
            raise ValueError(f"{self.path}: step {self.steps[frame]} has {table.shape[1]} "
                             f"values per line, expected {len(self.columns)}")
        return table


def scan_frames(path, columns, item="ENTRIES"):
    """Index a LAMMPS dump whose frames hold `columns` under "ITEM: NUMBER OF <count>" and
    "ITEM: <item> ..." (local dump: ENTRIES; atom dump: ATOMS); ValueError naming the frame
    when a header is not where it should be or the columns differ. An incomplete last
    frame (a run still writing, or killed) is left out of the index.

    Parameters
    ----------
    path : str or pathlib.Path
        The dump.
    columns : sequence of str
        The column names each frame's "ITEM: <item>" line must list.
    item : str, optional
        "ENTRIES" for a local dump, "ATOMS" for an atom dump.

    Returns
    -------
    FrameIndex

    Raises
    ------
    ValueError
        If a frame's header is corrupt or lists other columns.
    FileNotFoundError
        If there is no file at `path`.
    """
    path = Path(path)
    steps, offsets, counts = [], [], []
    with open(path, "rb") as f:
        for frame, raw in enumerate(walk_frames(f)):
            header = raw.header
            if len(header) < 9:
                break
            if not (header[0].startswith(b"ITEM: TIMESTEP") and header[2].startswith(b"ITEM: NUMBER OF")
                    and raw.announced is not None and header[8].startswith(f"ITEM: {item}".encode())):
                raise ValueError(f"{path}: frame {frame} has a corrupt dump header")
            found = tuple(header[8].decode().split()[2:])
            if found != tuple(columns):
                raise ValueError(f"{path}: frame {frame} has columns {' '.join(found)}, "
                                 f"expected {' '.join(columns)}")
            if not raw.complete:
                break
            steps.append(int(header[1]))
            offsets.append(raw.offset)
            counts.append(raw.count)
    return FrameIndex(path, tuple(columns), np.array(steps, dtype=int), np.array(offsets),
                      np.array(counts))


@dataclass(frozen=True)
class DampingLaw:
    """The deck's normal damping: style (one of DAMPING_STYLES) and gamman (sqrt(g/d),
    per unit effective mass for mass_velocity).

    For ``velocity`` gamman is itself the coefficient eta, a force per unit velocity
    (m sqrt(g/d)).
    """

    style: str
    gamman: float

    @classmethod
    def from_parameters(cls, parameters):
        """The law of a run's deck variables (provenance ``parameters``); ValueError when
        its damping style is not handled here (DAMPING_STYLES).

        Parameters
        ----------
        parameters : dict
            The run's deck variables: ``damping`` (default "mass_velocity") and ``gamman``
            (default 50).

        Returns
        -------
        DampingLaw

        Raises
        ------
        ValueError
            If the damping style is not one of DAMPING_STYLES.
        """
        style = parameters.get("damping", "mass_velocity")
        if style not in DAMPING_STYLES:
            raise ValueError(f"damping = {style!r}: the contact-resolved stress takes the "
                             f"normal damping to the half step for {', '.join(DAMPING_STYLES)} only")
        return cls(style, float(parameters.get("gamman", 50.0)))

    def coefficient(self, m_i, m_j, frozen_i, frozen_j):
        """eta of each contact (force per unit normal relative velocity).

        Parameters
        ----------
        m_i, m_j : numpy.ndarray
            Masses of each contact's two grains, m.
        frozen_i, frozen_j : numpy.ndarray of bool
            Whether each grain is frozen (its partner's mass is then m_eff).

        Returns
        -------
        numpy.ndarray
            eta per contact, m sqrt(g/d).
        """
        if self.style == "velocity":
            return np.full(np.shape(m_i), self.gamman)
        m_eff = np.where(frozen_i, m_j, np.where(frozen_j, m_i, m_i * m_j / (m_i + m_j)))
        return self.gamman * m_eff


@dataclass(frozen=True)
class Contacts:
    """One frame's contacts: i, j (row indices into the frame's atoms), r = x_i - x_j and
    f, the total force on i from j, both (n, 3).

    r in d, f in m g (normal force at the half step, tangential force as dumped).
    """

    i: np.ndarray
    j: np.ndarray
    r: np.ndarray
    f: np.ndarray

    def virial(self):
        """(n, 6) f_a r_b, compressive positive, in LAMMPS' order xx yy zz xy xz yz: the
        off-diagonal slots hold f_x r_y, f_x r_z, f_y r_z, so that xz and yz are the
        traction along x and y on a horizontal plane (what the momentum balance of a chute
        or a plate holds). LAMMPS' per-atom virial holds r_x f_y, r_x f_z, r_y f_z instead;
        the two agree where the grains' torques balance, not at a frozen wall.

        Returns
        -------
        numpy.ndarray
            Shape (n, 6), m g d.
        """
        a, b = (0, 1, 2, 0, 0, 1), (0, 1, 2, 1, 2, 2)
        return self.f[:, a] * self.r[:, b]


def contacts_of(table, i, j, v_end, v_half, m, frozen, law, ghost=None):
    """Contacts of a pair-dump frame whose atoms are the rows i, j of the atom arrays.
    The dumped normal force, evaluated with the end-of-step velocities v_end, is taken to
    the half-step velocities v_half at which the forces were computed: F_n + eta
    ((v_i - v_j).n at v_end - the same at v_half), where for a `ghost` contact (bool per
    contact) j's velocity already was the half-step one. Velocity arrays (n_atoms, 3),
    masses m and frozen (bool) per row.

    Parameters
    ----------
    table : numpy.ndarray
        The frame's pair-dump values, (n, 9) in PAIR_COLUMNS order (forces m g, r in d).
    i, j : numpy.ndarray of int
        Rows of each contact's two atoms.
    v_end, v_half : numpy.ndarray
        Velocities per row at the end of the step and at the half step, sqrt(g d).
    m : numpy.ndarray
        Masses per row, m.
    frozen : numpy.ndarray of bool
        Frozen grains per row.
    law : DampingLaw
    ghost : numpy.ndarray of bool, optional
        Contacts whose second grain is a ghost image; default none.

    Returns
    -------
    Contacts
    """
    r = table[:, 6:9]
    n = r / np.linalg.norm(r, axis=1)[:, None]
    late = v_end - v_half
    late_j = late[j] if ghost is None else np.where(ghost[:, None], 0.0, late[j])
    lag = np.einsum("ka,ka->k", late[i] - late_j, n)
    eta = law.coefficient(m[i], m[j], frozen[i], frozen[j])
    f = (table[:, 2] + eta * lag)[:, None] * n + table[:, 3:6]
    return Contacts(i, j, r, f)


def branch_weights(c_i, c_j, origin, h):
    """Where each contact's stress goes along the profile coordinate: (k, w), both
    (n, span), bin indices and the fraction of the branch's extent [c_i, c_j] in each bin
    (bins of width h from `origin`; a branch shorter than 1e-9 h goes whole to its bin).

    Parameters
    ----------
    c_i, c_j : numpy.ndarray
        The profile coordinate of each contact's two ends, d.
    origin : float
        The lower edge of bin 0, d.
    h : float
        The bin width, d.

    Returns
    -------
    k : numpy.ndarray of int
        Bin indices, (n, span) (out of range where the branch leaves the bins).
    w : numpy.ndarray
        Fractions of each branch in those bins, (n, span); each row sums to 1.
    """
    lo, hi = np.minimum(c_i, c_j), np.maximum(c_i, c_j)
    length = hi - lo
    first = np.floor((lo - origin) / h).astype(int)
    span = int(np.ceil(length.max() / h)) + 1 if len(length) else 1
    k = first[:, None] + np.arange(span)
    edge = origin + k * h
    overlap = np.clip(np.minimum(hi[:, None], edge + h) - np.maximum(lo[:, None], edge), 0, None)
    flat = length < 1e-9 * h
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.where(flat[:, None], (np.arange(span) == 0)[None, :] * 1.0,
                     overlap / length[:, None])
    return k, w


class ContactMismatch(ValueError):
    """A frame's contacts do not add up to its atoms' per-atom virials."""


def check_virial(contacts, atom_virial, step, source, rtol=VIRIAL_RTOL):
    """ContactMismatch when the frame's contact virial trace differs from the atoms'
    per-atom virial trace (-sum c_sa over every atom) by more than `rtol`.

    Parameters
    ----------
    contacts : Contacts
        The frame's contacts.
    atom_virial : numpy.ndarray
        -c_sa of every atom, (n_atoms, 6), m g d.
    step : int
        The frame's LAMMPS timestep (for the message).
    source : str
        The dump (for the message).
    rtol : float, optional
        The largest relative difference.

    Raises
    ------
    ContactMismatch
        If the traces differ by more than `rtol` (relative).
    """
    ours = contacts.virial()[:, :3].sum()
    theirs = atom_virial[:, :3].sum()
    if abs(ours - theirs) > rtol * abs(theirs):
        raise ContactMismatch(f"{source}: at step {step} the contacts' virial trace {ours:.6g} "
                         f"differs from the atoms' {theirs:.6g} by "
                         f"{abs(ours - theirs) / abs(theirs):.2%} (allowed {rtol:.1e}): "
                         "pair and atom dumps out of step, or the damping law is not the deck's")


@dataclass(frozen=True)
class ContactSource:
    """A run's contacts, frame by frame: the pair and force dumps' indexes, the deck's
    damping law and time step dt (sqrt(d/g)), row_of_id (atom id -> row of the atom
    dump's atoms, -1 for none) and frozen (bool per row: grains held by fix freeze, whose
    effective mass is the other grain's), rtol (the frame check's: VIRIAL_RTOL, or
    VIRIAL_RTOL_MPI for a run that used several ranks).
    """

    pairs: FrameIndex
    forces: FrameIndex
    law: DampingLaw
    dt: float
    row_of_id: np.ndarray
    frozen: np.ndarray
    rtol: float = VIRIAL_RTOL

    def contacts_at(self, step, positions, periods, velocities, mass):
        """The Contacts of the frame at `step`, given the atom dump's LAMMPS positions,
        the box's periodic lengths (lx, ly), the (end-of-step) velocities and the masses,
        per row. The half-step velocities are v - dt f / (2 m) with f each grain's total
        force (dump.forces), except at the setup frame. A contact across the periodic
        boundary has a ghost image as its second grain, whose velocity LAMMPS last
        updated at the half step: pair/local used that one for it (a contact is taken as
        one when its dumped r differs from x_i - x_j by more than half a period in x or y).

        Parameters
        ----------
        step : int
            The frame's LAMMPS timestep.
        positions : numpy.ndarray
            (n_atoms, 3) LAMMPS positions, d.
        periods : sequence of float
            (lx, ly), d.
        velocities : numpy.ndarray
            (n_atoms, 3) end-of-step velocities, sqrt(g d).
        mass : numpy.ndarray
            (n_atoms,) masses, m.

        Returns
        -------
        Contacts

        Raises
        ------
        KeyError
            If the pair or force dump has no frame at `step`.
        ValueError
            If a dump's frame is malformed or names an atom the atom dump does not hold.
        """
        table = self.pairs.read(self.pairs.frame_of(step))
        rows = self.forces.read(self.forces.frame_of(step))
        force = np.zeros_like(velocities)
        force[self.rows_of(rows[:, 0], self.forces.path)] = rows[:, 1:4]
        lag = 0.0 if step == SETUP_STEP else 0.5 * self.dt
        half_step = velocities - lag * force / mass[:, None]
        i, j = self.rows_of(table[:, 0], self.pairs.path), self.rows_of(table[:, 1], self.pairs.path)
        apart = (positions[i] - positions[j])[:, :2] - table[:, 6:8]
        ghost = np.any(np.abs(apart) > 0.5 * np.asarray(periods), axis=1)
        return contacts_of(table, i, j, velocities, half_step, mass, self.frozen, self.law, ghost)

    def rows_of(self, ids, source):
        """Rows of the atom dump holding the atoms `ids` (ValueError naming `source` for an
        id the atom dump does not hold).

        Parameters
        ----------
        ids : array_like of int
            LAMMPS atom ids.
        source : str or pathlib.Path
            The dump that names them (for the message).

        Returns
        -------
        numpy.ndarray of int

        Raises
        ------
        ValueError
            For an id the atom dump does not hold.
        """
        ids = np.asarray(ids).astype(int)
        if len(ids) and (ids.min() < 1 or ids.max() >= len(self.row_of_id)
                         or np.any(self.row_of_id[ids] < 0)):
            raise ValueError(f"{source} names atom ids that the atom dump does not hold")
        return self.row_of_id[ids]


STRESS_CHOICES = ("auto", "contacts", "virial")


def contact_source(run_dir, universe, steps, parameters, frozen="type 2", stress="auto",
                   cores=1):
    """The ContactSource of the pair and force dumps in `run_dir` for the atom-dump frames
    at `steps`, or None for the per-atom virial: stress = "virial", or "auto" without both
    dumps holding every one of `steps` or with a damping law not handled here. With stress
    = "contacts" those are ValueErrors, as is a `stress` not in STRESS_CHOICES.

    Parameters
    ----------
    run_dir : str or pathlib.Path
        The run directory (dump.pairs, dump.forces).
    universe : MDAnalysis.Universe
        The atom dump (its atoms' ids).
    steps : array_like of int
        The LAMMPS timesteps of the window's frames.
    parameters : dict
        The run's deck variables (``damping``, ``gamman``, ``dt`` in sqrt(d/g), default 1e-4).
    frozen : str, optional
        MDAnalysis selection of the frozen grains.
    stress : {"auto", "contacts", "virial"}, optional
    cores : int, optional
        The most MPI ranks the run used: rtol is VIRIAL_RTOL for 1, else VIRIAL_RTOL_MPI.

    Returns
    -------
    ContactSource or None
    """
    if stress not in STRESS_CHOICES:
        raise ValueError(f"stress = {stress!r} is not one of {', '.join(STRESS_CHOICES)}")
    if stress == "virial":
        return None
    try:
        indexes = [_covering(Path(run_dir) / name, columns, item, steps)
                   for name, columns, item in ((PAIRS_NAME, PAIR_COLUMNS, "ENTRIES"),
                                               (FORCES_NAME, FORCE_COLUMNS, "ATOMS"))]
        law = DampingLaw.from_parameters(parameters)
    except ValueError:
        if stress == "auto":
            return None
        raise
    ids = universe.atoms.ids.astype(int)
    row_of_id = np.full(ids.max() + 1, -1)
    row_of_id[ids] = np.arange(len(ids))
    is_frozen = np.zeros(len(ids), bool)
    is_frozen[universe.select_atoms(frozen).ix] = True
    return ContactSource(*indexes, law, float(parameters.get("dt", 1e-4)), row_of_id, is_frozen,
                         VIRIAL_RTOL if cores == 1 else VIRIAL_RTOL_MPI)


def _covering(path, columns, item, steps):
    """The FrameIndex of the dump at `path`; ValueError unless it holds every step."""
    index = scan_frames(path, columns, item) if path.is_file() else None
    if index is None or not index.covers(steps):
        held = 0 if index is None else int(np.isin(steps, index.steps).sum())
        raise ValueError(f"{path}: stress = contacts needs this dump at every frame of the "
                         f"window; it holds {held} of {len(steps)} (a run older than the "
                         "contact dumps, or resumed across them: use stress = virial)")
    return index
