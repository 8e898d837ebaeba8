"""Depth profiles of a steady DEM flow from a LAMMPS dump, streamed frame by frame.

Conventions (dimensionless, as in the model): lengths in d, velocities in sqrt(g d), shear
rates in sqrt(g/d), stresses in rho g d with rho = phi_units * rho_p (phi_units = rheo_model.units.PHI_UNITS
by default, the project's stress-unit convention, not the measured volume fraction), so that
I = |gamma_dot| / sqrt(phi_units * P). The LAMMPS runs use `units lj` with d = 1, g = 1
and grain density rho_p = units.RHO_P (a grain of radius r has mass (2r)^3): a LAMMPS stress s
is s / (phi_units * rho_p) in rho g d.

The profile coordinate is the height above the rough base (chute) or the depth below the
plate (plane shear under gravity); tensors stay in LAMMPS axes (x flow, z up).

What enters each field (the averaging kernel, box or Gaussian, acts on z only):
- volume fraction phi: the exact volume of each sphere inside the bin (sphere-slab
  intersection); with the Gaussian, that field on fine bins, smoothed;
- velocity u = sum m vx / sum m over grain centres (mass-weighted; count-weighted as in
  fix ave/chunk when the grains are monodisperse);
- stress tensor (compressive positive) = contact part + sum m (v - u)(v - u) / volume.
  The contact part is, when the run wrote its pair dump (`dump.pairs`, see
  `validation.post.contacts`), each contact's force laid along its branch vector (the
  method of planes averaged over the bin; `stress_method` "contacts"): at rest sigma_zz is
  then the weight above, to the grain, up to the walls. Otherwise ("per-atom virial") it
  is -sum(c_sa) / volume: c_sa is LAMMPS' per-atom virial (-stress * volume), spread over the
  grain's volume as phi is (its contacts are on its surface; assigning it to the centre
  makes the stress of a layered packing oscillate from bin to bin); the kinetic part, at
  the grain's centre, uses the window-averaged streaming velocity u of the grain's
  (accumulation) bin: the
  mean-velocity variation across one such bin, m (gamma_dot h)^2 / 12 per grain, with h
  the bin or width/5 for the Gaussian, is not removed;
- pressure P = trace / 3, shear stress tau = -stress_xz (positive when the upper layers
  drag the lower ones forward), gamma_dot = du/dz along LAMMPS z (np.gradient of the
  profile: positive when the upper layers move faster, in both geometries), mu = tau / P.
Only the selected grains (default: the flowing ones, type 1) enter u, phi and the kinetic
stress; the contact stress takes every contact of a selected grain, walls included. With
the per-atom virial, the contact stress also takes the per-atom virial of the wall grains (default: the
frozen base and the plate, types 2 and 3): each wall-grain contact's virial is split in
halves between its two grains, and without the walls' halves the bin touching the base
would carry only about half the weight. A wall grain's half is spread over the volume of
its hemisphere facing the flow (between its centre z and z + r, slab by slab as phi is),
where its contacts' branch vectors lie (spread over its whole volume, half of it would
fall below the profile's origin). The numbers behind both choices: docs/lab_notes.md.
Errors are standard errors over n_blocks consecutive blocks of frames in time (the blocks
must be longer than the correlation time for them to mean anything).
Empty bins (no grain centre in the whole window; for the Gaussian, none within 4 widths)
have NaN in u, stresses, I, mu and are marked in `empty`; phi there is the measured
(possibly zero) solid fraction.
"""
from dataclasses import asdict, dataclass

import numpy as np
from MDAnalysis.analysis.base import AnalysisBase
from scipy import sparse
from scipy.special import ndtr

from validation.post.contacts import (ContactMismatch, Contacts, branch_weights, check_virial,
                                 contact_source)
from rheo_model.units import PHI_UNITS, RHO_P
from validation.post.dumps import STRESS_COLUMNS, has_stress, open_dump, open_foreign, open_run

GAUSS_CUTOFF = 4.0  # Gaussian kernels are cut at 4 widths (weight lost: 6e-5)
STRESS_ORDER = ("xx", "yy", "zz", "xy", "xz", "yz")
MIN_BIN = 0.01
"""d: finest accumulation bin (the bin, or width/5 with the Gaussian). Each grain's volume
is cut into ~2r/bin slabs per frame: 100 per grain here, already 10^5 numbers per frame
for 1000 grains."""
MAX_BINS = 100_000
"""Most accumulation bins (the sums hold n_blocks x bins x 18 numbers)."""
STRESS_FIELDS = ("pressure", "shear_stress", "normal_stress", "I", "mu")
"""The fields that need the contact stress."""
STRESS_METHODS = {
    "contacts": "contacts: each contact's force along its branch vector (pair dump)",
    "virial": "per-atom virial spread over grain volumes (walls: the flow-side hemisphere)",
}
"""profile_run's `stress` choices (besides "auto": contacts when the pair dump covers the
window) and the description each profile records."""


@dataclass
class DepthProfile:
    """A steady-state depth profile with block-average error bars (``*_err``).

    z: (n,) bin centres / kernel positions, d (height above base, or depth below plate);
    u: streaming velocity along x, sqrt(g d); phi: volume fraction;
    pressure: P = trace/3, rho g d; shear_stress: tau = -sigma_xz, rho g d;
    normal_stress: sigma_zz, rho g d; stress: (n, 6) compressive-positive tensor
    (xx yy zz xy xz yz, LAMMPS axes), rho g d; kinetic_pressure: the kinetic part of P
    (trace/3 of sum m (v - u)(v - u) / volume), rho g d;
    gamma_dot: du/dz along LAMMPS z, sqrt(g/d); I: |gamma_dot|/sqrt(phi_units P);
    mu: tau/P; n_grains: mean number of grain centres per bin and frame;
    empty: bins with no grain centre in the window (NaN fields there).
    Metadata: coordinate ("height above base" | "depth below plate"), z_ref (LAMMPS z of
    the origin), bin, width (Gaussian width or None for boxes), n_frames, n_blocks,
    steps (first, last), phi_units, rho_p, source, flags (why the result is not a clean
    steady state; empty when it is), stress_method (where the contact stress comes from:
    STRESS_METHODS).

    Units of the metadata: z_ref, bin and width in d; steps are LAMMPS timesteps (the
    window's first and last frames); rho_p the grain density in lj units (m/d^3, RHO_P);
    source the dump's path.
    """

    z: np.ndarray
    u: np.ndarray
    u_err: np.ndarray
    phi: np.ndarray
    phi_err: np.ndarray
    pressure: np.ndarray
    pressure_err: np.ndarray
    shear_stress: np.ndarray
    shear_stress_err: np.ndarray
    normal_stress: np.ndarray
    normal_stress_err: np.ndarray
    gamma_dot: np.ndarray
    gamma_dot_err: np.ndarray
    I: np.ndarray
    I_err: np.ndarray
    mu: np.ndarray
    mu_err: np.ndarray
    stress: np.ndarray
    kinetic_pressure: np.ndarray
    n_grains: np.ndarray
    empty: np.ndarray
    coordinate: str
    z_ref: float
    bin: float
    width: float | None
    n_frames: int
    n_blocks: int
    steps: tuple
    phi_units: float
    rho_p: float
    source: str = ""
    flags: tuple = ()
    stress_method: str = ""

    def to_dict(self):
        """Every field by name, for JSON output (profile.json).

        Returns
        -------
        dict
            The fields, in the units above (arrays as numpy arrays).
        """
        return asdict(self)


def sphere_volume_below(h, r):
    """Volume of a sphere of radius r on the side h' < h of a plane at height h above
    its centre (h clipped to [-r, r]).

    Parameters
    ----------
    h : float or numpy.ndarray
        The plane's height above the centre, d.
    r : float or numpy.ndarray
        The radius, d.

    Returns
    -------
    float or numpy.ndarray
        The volume, d^3.
    """
    cap = np.clip(h, -r, r) + r  # height of the part below the plane
    return np.pi * cap**2 * (3 * r - cap) / 3


def gaussian_matrix(z, edges, w):
    """(len(z), len(edges) - 1) weights that take a field constant on each bin
    [edges[k], edges[k+1]) to its convolution with a normal density of standard deviation
    w at the points z (exact), cut at GAUSS_CUTOFF widths from the bin.

    Parameters
    ----------
    z : numpy.ndarray
        The output points, d.
    edges : numpy.ndarray
        The bins' edges, d (increasing).
    w : float
        The Gaussian's standard deviation, d.

    Returns
    -------
    numpy.ndarray
        The weights (dimensionless), shape (len(z), len(edges) - 1).
    """
    lo = (z[:, None] - edges[None, :-1]) / w
    hi = (z[:, None] - edges[None, 1:]) / w
    weights = ndtr(lo) - ndtr(hi)
    return np.where((hi < GAUSS_CUTOFF) & (lo > -GAUSS_CUTOFF), weights, 0.0)


def _deposit(k, weight, q, n_bins):
    """sum_i,j weight[i, j] * q[i, :] into bins k[i, j] (out-of-range k dropped)."""
    inside = (k >= 0) & (k < n_bins)
    atom = np.broadcast_to(np.arange(len(k))[:, None], k.shape)
    spread = sparse.csr_matrix((weight[inside], (k[inside], atom[inside])),
                               shape=(n_bins, len(k)))
    return spread @ q


_PAIRS = ([0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2])  # xx yy zz xy xz yz


def _check_settings(bin, width, n_blocks, phi_units, rho_p, z_max):
    """ValueError naming the first DepthProfileAnalysis setting out of its range."""
    if not (np.isfinite(bin) and bin >= MIN_BIN):
        raise ValueError(f"bin width = {bin} is outside the allowed range: a finite "
                         f"number >= {MIN_BIN:g} d")
    if width is not None and not (np.isfinite(width) and width >= 5 * MIN_BIN):
        raise ValueError(f"Gaussian width = {width} is outside the allowed range: a "
                         f"finite number >= {5 * MIN_BIN:g} d (its fine bins are width/5)")
    if n_blocks < 2:
        raise ValueError(f"n_blocks must be >= 2 for error bars (got {n_blocks})")
    if not (0 < phi_units <= 1) or not (0 < rho_p < np.inf):
        raise ValueError(f"phi_units = {phi_units} must lie in (0, 1] and rho_p = {rho_p} "
                         "be a finite number > 0")
    if z_max is not None and not (np.isfinite(z_max) and z_max > 0):
        raise ValueError(f"z_max = {z_max} is outside the allowed range: a finite number > 0 d")


class DepthProfileAnalysis(AnalysisBase):
    """Stream a dump and accumulate a depth profile; ``results.profile`` is a DepthProfile.

    Frames are accumulated on box bins: the output bins, or with a Gaussian, fine bins of
    width/5 reaching 4 widths beyond the profile, whose time averages are convolved
    exactly with the Gaussian at the end (the fine binning adds (width/5)^2/12 to the
    kernel's variance: an effective width 1.0017 w). Memory holds n_blocks x n_bins
    sums, never frames.

    Parameters
    ----------
    universe, index : MDAnalysis.Universe, DumpIndex
        From `validation.post.dumps.open_dump`.
    z_ref : float
        LAMMPS z (d) of the profile's origin.
    direction : int, optional
        +1 height above z_ref, -1 depth below it.
    bin : float, optional
        Bin width or kernel spacing (d), at least MIN_BIN.
    width : float, optional
        Gaussian standard deviation (d), at least 5 MIN_BIN; None for boxes.
    n_blocks : int, optional
        Blocks in time for the error bars (>= 2, at most one per frame).
    z_max : float, optional
        Extent of the profile, d (default: the top of the selected grains in the frame
        the universe is on, plus 1 d).
    select : str, optional
        MDAnalysis selection of the grains.
    walls : str, optional
        Selection of the frozen grains whose per-atom virial also enters the stress when
        there is no `contacts` (None: none). With `contacts`, every contact of a selected
        grain enters, and every grain not selected is a wall that carries its own support.
    phi_units, rho_p : float, optional
        Stress-unit convention and grain density (lj units, m/d^3; see module doc).
    source : str, optional
        The dump's path, recorded in the profile and named in errors.
    flags : tuple of str, optional
        Why the result is not a clean steady state, recorded in the profile.
    stress_columns : sequence of str, optional
        The per-atom stress columns (compute stress/atom, xx yy zz xy xz yz); None or
        empty: no stress (NaN stress fields, with or without `contacts`).
    contacts : ContactSource, optional
        `validation.post.contacts.ContactSource` (the run's pair dump) for the
        contact-resolved stress, None for the per-atom virial.
    **kwargs
        Passed to MDAnalysis' AnalysisBase.

    Raises
    ------
    ValueError
        For a setting out of its range, a selection matching no atom, no selected grain on
        the flow side of z_ref, or bins the extent cannot hold; at ``run``, for fewer frames
        than `n_blocks` (and ContactMismatch for a frame whose contacts do not match its
        per-atom virials).
    RuntimeError
        At ``run``, for a non-finite position, velocity or per-atom stress.
    """

    # accumulated densities: at grain centres m, m v (3), m v v (6), count; over grain
    # volumes -virial / V_grain (6), solid volume
    _N_CENTRE, _N_Q = 11, 18

    def __init__(self, universe, index, z_ref, direction=1, bin=0.5, width=None, n_blocks=5,
                 z_max=None, select="type 1", walls="type 2 or type 3", phi_units=PHI_UNITS,
                 rho_p=RHO_P, source="", flags=(), stress_columns=STRESS_COLUMNS, contacts=None,
                 **kwargs):
        super().__init__(universe.trajectory, **kwargs)
        _check_settings(bin, width, n_blocks, phi_units, rho_p, z_max)
        self._stress_columns = tuple(stress_columns) if stress_columns else None
        self._atoms = universe.select_atoms(select)
        if len(self._atoms) == 0:
            raise ValueError(f"selection {select!r} matches no atom")
        self._walls = universe.select_atoms(walls) if walls else universe.atoms[[]]
        self._everyone, self._contacts = universe.atoms, contacts
        self._selected = np.zeros(len(universe.atoms), bool)
        self._selected[self._atoms.ix] = True
        self._index, self._z_ref, self._direction = index, float(z_ref), direction
        self._bin, self._width, self._n_blocks = float(bin), width, int(n_blocks)
        self._phi_units, self._rho_p = phi_units, rho_p
        self._source, self._flags = str(source), tuple(flags)
        if z_max is None:
            ts = universe.trajectory.ts
            z, r = self._coordinate(ts)
            self._check_finite(ts, z, self._atoms.velocities)  # before z_max sizes the bins
            z_max = np.max(z + r) + 1.0
            if not z_max > 0:
                raise ValueError(f"no selected grain lies on the flow side of the origin z_ref = "
                                 f"{z_ref:g} d: a wrong origin or geometry?")
        self._set_bins(z_max)
        self._n_fine = len(self._z) if width is None else self._smooth.shape[1]
        r_max = np.max(universe.trajectory.ts.data["radius"][np.concatenate(
            [self._atoms.ix, self._walls.ix])])
        self._n_volume = int(np.ceil(2 * r_max / self._h)) + 1

    def _set_bins(self, z_max):
        """The profile's bins over [0, z_max] d and, with a Gaussian width, its fine
        accumulation bins and smoothing matrix (ValueError when the extent cannot hold them)."""
        width = self._width
        if width is not None and width > z_max:
            raise ValueError(f"Gaussian width = {width:g} d is wider than the profile's extent "
                             f"{z_max:.4g} d: it would average the profile away")
        n_bins = int(np.ceil(z_max / self._bin))
        fine = n_bins if width is None else (z_max + 2 * GAUSS_CUTOFF * width) / (width / 5)
        if n_bins < 2:
            raise ValueError(f"bin width = {self._bin:g} d leaves {n_bins} bin in the profile's extent "
                             f"{z_max:.4g} d: a gradient needs 2, so bin <= {z_max / 2:.4g} d")
        # the Gaussian's smoothing matrix is n_bins x fine
        if fine > MAX_BINS or (width is not None and n_bins * fine > 100 * MAX_BINS):
            raise ValueError(f"bin = {self._bin:g} d{f' with width = {width:g} d' if width else ''} over "
                             f"{z_max:.4g} d needs {fine:.3g} accumulation bins, more than "
                             f"{MAX_BINS}: use a coarser bin or width")
        self._z = (np.arange(n_bins) + 0.5) * self._bin
        if width is None:
            self._h, self._origin, self._smooth = self._bin, 0.0, None
        else:
            self._h = width / 5
            reach = GAUSS_CUTOFF * width + self._h
            self._origin = -reach
            edges = np.arange(-reach, z_max + reach + self._h, self._h)
            self._smooth = gaussian_matrix(self._z, edges, width)

    def _coordinate(self, ts, atoms=None):
        atoms = self._atoms if atoms is None else atoms
        z_lammps = atoms.positions[:, 2] + self._index.box_lo[ts.frame, 2]
        return self._direction * (z_lammps - self._z_ref), ts.data["radius"][atoms.ix]

    def _check_finite(self, ts, z, v):
        """RuntimeError for a non-finite height z (d) or velocity v (sqrt(g d)) in frame ts."""
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(v))):
            raise RuntimeError(f"{self._source}: non-finite position or velocity at "
                               f"step {ts.data['step']}: a failed run?")

    def _prepare(self):
        if self.n_frames < self._n_blocks:
            raise ValueError(f"too few frames for block averages: {self.n_frames} frame(s) "
                             f"in the window for {self._n_blocks} blocks")
        self._sums = np.zeros((self._n_blocks, self._n_fine, self._N_Q))
        self._block_frames = np.zeros(self._n_blocks)
        self._area = 0.0

    def _single_frame(self):
        ts = self._ts
        z, r = self._coordinate(ts)
        v = self._atoms.velocities.astype(float)
        self._check_finite(ts, z, v)
        volume = 4 / 3 * np.pi * r**3
        m = self._rho_p * volume
        mv = m[:, None] * v
        at_centre = np.column_stack([m, mv, mv[:, _PAIRS[0]] * v[:, _PAIRS[1]],
                                     np.ones_like(m)])
        lo, hi = self._index.box_lo[ts.frame], self._index.box_hi[ts.frame]
        slab = (hi[0] - lo[0]) * (hi[1] - lo[1]) * self._h
        k_c = np.floor((z - self._origin) / self._h).astype(int)[:, None]
        block = self._frame_index * self._n_blocks // self.n_frames
        n = self._N_CENTRE
        sums = self._sums[block]
        sums[:, :n] += _deposit(k_c, np.ones(k_c.shape), at_centre, self._n_fine) / slab
        if self._contacts is not None:
            sums[:, n + 6:] += self._over_volumes(z, r, np.ones((len(m), 1))) / slab
            sums[:, n:n + 6] += self._contact_stress(ts) / slab
        else:
            virial = self._virial(ts, self._atoms)
            over_volume = np.column_stack([virial / volume[:, None], np.ones_like(m)])
            sums[:, n:] += self._over_volumes(z, r, over_volume) / slab
            if len(self._walls) and self._stress_columns:  # the walls' halves of their contacts
                z_w, r_w = self._coordinate(ts, self._walls)
                sums[:, n:n + 6] += self._over_flow_side(z_w, r_w, self._virial(ts, self._walls)) / slab
        self._block_frames[block] += 1
        self._area += slab / self._h / self.n_frames

    def _contact_stress(self, ts):
        """Sum over the frame's contacts of a selected grain of r f (compressive positive,
        6 components) times the fraction of the branch in each accumulation bin; each
        frame's contacts are first checked against the atoms' per-atom virials."""
        everyone, step = self._everyone, int(ts.data["step"])
        mass = self._rho_p * 4 / 3 * np.pi * ts.data["radius"] ** 3
        lo, hi = self._index.box_lo[ts.frame], self._index.box_hi[ts.frame]
        found = self._contacts.contacts_at(step, everyone.positions + lo, (hi - lo)[:2],
                                           everyone.velocities.astype(float), mass)
        if self._stress_columns:
            check_virial(found, self._virial(ts, everyone), step, self._source,
                         self._contacts.rtol)
        keep = self._selected[found.i] | self._selected[found.j]
        c = self._coordinate(ts, everyone)[0]
        c_i = c[found.i[keep]]
        c_j = c_i - self._direction * found.r[keep, 2]
        k, w = branch_weights(c_i, c_j, self._origin, self._h)
        return (_deposit(k, w, found.virial()[keep], self._n_fine)
                + self._wall_support(found, keep, c))

    def _wall_support(self, found, keep, c):
        """The stress the wall grains carry themselves. A frozen base grain (or a plate
        grain, which fix aveforce makes part of one rigid plate) takes its contacts' force
        F_w from the flow to the wall behind it, not through contacts: a plane cutting such
        a grain between its centre and the wall carries F_w. Each wall grain therefore gets
        a virtual branch along the profile axis from its centre to beyond the profile's end
        on its side of the flow (a base below it, a plate above), carrying the support
        force -F_w (on a bed at rest the first 0.25 d bin above the base's top layer, which
        cuts the base's highest grains, held 5.1 against the 6.0 of the weight without it)."""
        wall = ~self._selected
        rows = np.r_[found.i[keep], found.j[keep]]
        force = np.r_[found.f[keep], -found.f[keep]]
        on_wall = wall[rows]
        support = np.zeros((len(c), 3))
        np.add.at(support, rows[on_wall], -force[on_wall])
        grains = np.flatnonzero(np.any(support != 0, axis=1))
        low, high = self._origin - self._h, self._origin + (self._n_fine + 1) * self._h
        behind = np.where(c[grains] < np.median(c[self._atoms.ix]), low, high)
        branch = np.zeros((len(grains), 3))
        branch[:, 2] = self._direction * (c[grains] - behind)  # r = x_w - x_support, LAMMPS z
        virtual = Contacts(grains, grains, branch, support[grains])
        k, w = branch_weights(c[grains], behind, self._origin, self._h)
        return _deposit(k, w, virtual.virial(), self._n_fine)

    def _virial(self, ts, atoms):
        """-c_sa (compressive-positive stress x volume) of `atoms`; zeros without stress
        columns (the stress fields are then NaN)."""
        if not self._stress_columns:
            return np.zeros((len(atoms), 6))
        virial = -np.column_stack([ts.data[c][atoms.ix] for c in self._stress_columns])
        if not np.all(np.isfinite(virial)):
            raise RuntimeError(f"{self._source}: non-finite per-atom stress at step "
                               f"{ts.data['step']}: a failed run?")
        return virial

    def _over_volumes(self, z, r, q):
        """sum of q (per unit grain volume) over each grain's volume in each bin."""
        h, x = self._h, z - self._origin
        k_v = np.floor((x - r) / h).astype(int)[:, None] + np.arange(self._n_volume + 1)
        w_v = np.diff(sphere_volume_below(k_v * h - x[:, None], r[:, None]), axis=1)
        return _deposit(k_v[:, :-1], w_v, q, self._n_fine)  # bin k lies between edges k, k+1

    def _over_flow_side(self, z, r, q):
        """sum of q over the hemispheres of the grains (centres z, radii r) facing the
        flow (+z), in each bin: a wall grain's contacts are all on that side."""
        h, x = self._h, z - self._origin
        k = np.floor(x / h).astype(int)[:, None] + np.arange(self._n_volume + 1)
        edges = np.clip(k * h, x[:, None], None) - x[:, None]      # from the centre up
        w = np.diff(sphere_volume_below(edges, r[:, None]), axis=1)
        return _deposit(k[:, :-1], w / (2 / 3 * np.pi * r[:, None] ** 3), q, self._n_fine)

    def _fields(self, dens, u_stream):
        """Profile fields from mean densities (..., n_fine, 18) on the accumulation bins;
        the kinetic stress uses the streaming velocity u_stream of those bins."""
        rho, mom, mvv, count = dens[..., :1], dens[..., 1:4], dens[..., 4:10], dens[..., 10:11]
        a, c = _PAIRS
        kinetic = (mvv - u_stream[:, a] * mom[..., c] - u_stream[:, c] * mom[..., a]
                   + u_stream[:, a] * u_stream[:, c] * rho)
        smoothed = np.concatenate([rho, mom, dens[..., 11:17] + kinetic, kinetic[..., :3],
                                   count, dens[..., 17:]], axis=-1)
        if self._smooth is not None:
            smoothed = np.einsum("jk,...kq->...jq", self._smooth, smoothed)
        rho, mom = smoothed[..., 0], smoothed[..., 1:4]
        with np.errstate(invalid="ignore", divide="ignore"):
            u = np.where(rho[..., None] > 0, mom / rho[..., None], np.nan)
            stress = np.where(rho[..., None] > 0, smoothed[..., 4:10], np.nan) / (
                self._phi_units * self._rho_p)
            pressure = stress[..., :3].mean(-1)
            tau = -stress[..., 4]
            gamma_dot = self._direction * np.gradient(u[..., 0], self._bin, axis=-1)
            fields = dict(
                u=u[..., 0], phi=smoothed[..., 14], pressure=pressure, shear_stress=tau,
                normal_stress=stress[..., 2], gamma_dot=gamma_dot,
                I=np.abs(gamma_dot) / np.sqrt(self._phi_units * pressure), mu=tau / pressure)
        kinetic_p = smoothed[..., 10:13].mean(-1) / (self._phi_units * self._rho_p)
        return fields, stress, kinetic_p, smoothed[..., 13], rho == 0

    def _conclude(self):
        self._reading = False  # errors from here on are not the dump's
        mean = self._sums.sum(0) / self.n_frames
        with np.errstate(invalid="ignore", divide="ignore"):
            u_stream = np.nan_to_num(mean[:, 1:4] / mean[:, :1])  # 0 where no mass
        fields, stress, kinetic_p, count, empty = self._fields(mean, u_stream)
        blocks = self._fields(self._sums / self._block_frames[:, None, None], u_stream)[0]
        if not self._stress_columns:  # no contact stress: the total stress is unknown
            stress = np.full_like(stress, np.nan)
            for name in STRESS_FIELDS:
                fields[name] = blocks[name] = np.full_like(fields[name], np.nan)
        errors = {f"{name}_err": block_error(values) for name, values in blocks.items()}
        steps = self._index.steps[self.frames]
        self.results.profile = DepthProfile(
            z=self._z, **fields, **errors, stress=stress, kinetic_pressure=kinetic_p,
            n_grains=count * self._area * self._bin, empty=empty,
            coordinate="height above base" if self._direction > 0 else "depth below plate",
            z_ref=self._z_ref, bin=self._bin, width=self._width, n_frames=self.n_frames,
            n_blocks=self._n_blocks, steps=(int(steps[0]), int(steps[-1])),
            phi_units=self._phi_units, rho_p=self._rho_p, source=self._source,
            flags=self._flags,
            stress_method=STRESS_METHODS["contacts" if self._contacts is not None else "virial"])


def block_error(values):
    """Standard error of the mean over the blocks (axis 0) that have a finite value;
    NaN where fewer than two have.

    Parameters
    ----------
    values : numpy.ndarray
        Block means, blocks along axis 0.

    Returns
    -------
    numpy.ndarray
        The standard error, in the unit of `values`, shape values.shape[1:].
    """
    finite = np.isfinite(values)
    n = finite.sum(0)
    mean = np.where(finite, values, 0).sum(0) / np.maximum(n, 1)
    var = np.where(finite, (values - mean) ** 2, 0).sum(0) / np.maximum(n - 1, 1)
    return np.where(n >= 2, np.sqrt(var / np.maximum(n, 1)), np.nan)


def profile_run(path, bin=0.5, from_step=None, width=None, n_blocks=5, phi_units=None,
                z_max=None, allow_unsteady=False, allow_truncated=False, stress="auto", record=None):
    """DepthProfile of a run directory (or a dump beside its provenance.json). Stresses are
    in rho g d with rho = phi_units rho_p; phi_units defaults to the run's own
    (provenance `phi_for_stress_units`, the deck's `phi`; PHI_UNITS if it has none).
    stress: "contacts" (the run's pair dump, which must hold every frame of the window),
    "virial" (per-atom virials) or "auto" (contacts when the pair dump covers the window:
    runs started before the decks wrote it, or resumed across that change, have none or
    part of one); the profile's `stress_method` says which was used.

    The window runs from `from_step` (default: provenance steady.from_step) to the end.
    Unfinished or unsteady runs are refused unless `allow_unsteady` (then flagged), an
    incomplete last frame likewise with `allow_truncated`; see `validation.post.dumps`.
    ValueError also for a corrupt dump, a setting out of range or too few frames for
    `n_blocks`; FileNotFoundError without the dump or its provenance.json.

    Parameters
    ----------
    path : str or pathlib.Path
    bin : float, optional
        Bin width or kernel spacing, d.
    from_step : int, optional
        First LAMMPS timestep of the window.
    width : float, optional
        Gaussian standard deviation, d; None for box bins.
    n_blocks : int, optional
        Blocks in time for the error bars.
    phi_units : float, optional
    z_max : float, optional
        Extent of the profile, d.
    record : dict, optional
        The provenance to judge the run by (validation.post.dumps.open_run).
    allow_unsteady, allow_truncated : bool, optional
    stress : {"auto", "contacts", "virial"}, optional

    Returns
    -------
    DepthProfile
    """
    run = open_run(path, from_step, allow_unsteady, record=record)
    universe, index = open_dump(run.dump, allow_truncated, dt=run.provenance.get("dt", 1.0))
    if phi_units is None:
        phi_units = float(run.provenance.get("phi_for_stress_units") or PHI_UNITS)
    start = int(np.searchsorted(index.steps, run.from_step))
    contacts = contact_source(run.dump.parent, universe, index.steps[start:],
                              run.provenance.get("parameters") or {}, frozen="type 2",
                              stress=stress, cores=_most_cores(run.provenance))
    return _profile(run, universe, index, "type 1", "type 2 or type 3", STRESS_COLUMNS,
                    bin=bin, width=width, n_blocks=n_blocks, z_max=z_max, phi_units=phi_units,
                    contacts=contacts)


def _most_cores(provenance):
    """The most MPI ranks any segment of a run used (1 for a dump without provenance)."""
    return max([provenance.get("cores") or 1]
               + [s.get("cores") or 1 for s in provenance.get("segments", [])])


def profile_dump(path, geometry, base_type=2, plate_type=3, bin=0.5, from_step=None,
                 width=None, n_blocks=5, phi_units=PHI_UNITS, z_max=None, allow_truncated=False,
                 stress_columns=STRESS_COLUMNS):
    """(DepthProfile, missing) of a dump with no provenance (`validation.post.dumps.open_foreign`:
    the geometry and the atom types of base and plate given). `missing` lists, one
    sentence each, what the dump's columns do not allow (the stresses without per-atom
    stress columns: their fields are then NaN); the profile's flags say that no steady
    state was checked. ValueError for what open_foreign refuses, a corrupt dump, a setting
    out of range or too few frames for `n_blocks`; FileNotFoundError without the dump.

    Parameters
    ----------
    path : str or pathlib.Path
    geometry : {"chute", "shear_gravity"}
        A deck with depth profiles.
    base_type, plate_type : int, optional
        LAMMPS atom types of the frozen base and of the plate; every other type flows.
    bin : float, optional
        Bin width or kernel spacing, d.
    from_step : int, optional
        First LAMMPS timestep of the window (default: the first frame).
    width : float, optional
        Gaussian standard deviation, d; None for box bins.
    n_blocks : int, optional
        Blocks in time for the error bars.
    phi_units : float, optional
        φu of the stress unit rho g d (rho = φu rho_p).
    z_max : float, optional
        Extent of the profile, d.
    allow_truncated : bool, optional
        Drop an incomplete last frame (flagged) rather than refuse the dump.
    stress_columns : sequence of str, optional
        The six per-atom stress columns (xx yy zz xy xz yz).

    Returns
    -------
    profile : DepthProfile
    missing : list of str
    """
    run, universe, index = open_foreign(path, geometry, base_type, plate_type, from_step,
                                        allow_truncated, stress_columns)
    missing = []
    if not has_stress(index, stress_columns):
        missing.append(f"no per-atom stress columns {stress_columns[0]}..{stress_columns[-1][-3:]} "
                       f"(compute stress/atom): {', '.join(STRESS_FIELDS)} not computed")
        stress_columns = None
    walls = f"type {base_type} or type {plate_type}"
    profile = _profile(run, universe, index, f"not ({walls})", walls, stress_columns, bin=bin,
                       width=width, n_blocks=n_blocks, z_max=z_max, phi_units=phi_units)
    return profile, missing


def _profile(run, universe, index, select, walls, stress_columns, bin, width, n_blocks,
             z_max, phi_units, contacts=None):
    flags = run.flags + (("incomplete last frame dropped",) if index.dropped_incomplete_frame
                         else ())
    start = int(np.searchsorted(index.steps, run.from_step))
    if index.n_frames - start < n_blocks:
        raise ValueError(f"{run.dump}: too few frames for block averages: "
                         f"{index.n_frames - start} frame(s) from step {run.from_step} "
                         f"(last step {index.steps[-1]}) for {n_blocks} blocks")
    analysis = DepthProfileAnalysis(universe, index, run.z_ref, run.direction, bin=bin,
                                    width=width, n_blocks=n_blocks, z_max=z_max,
                                    phi_units=phi_units, source=str(run.dump), flags=flags,
                                    select=select, walls=walls, stress_columns=stress_columns,
                                    contacts=contacts)
    analysis._reading = True
    try:
        analysis.run(start=start)
    except (ValueError, IndexError) as err:
        if not getattr(analysis, "_reading", False) or isinstance(err, ContactMismatch):
            raise  # raised after the frames were read, or about the contacts, not the dump
        bad = min(start + getattr(analysis, "_frame_index", -1) + 1, index.n_frames - 1)
        raise ValueError(f"{run.dump}: corrupt dump: frame {bad} (step {index.steps[bad]}) "
                         f"cannot be read: {err}") from None
    return analysis.results.profile
