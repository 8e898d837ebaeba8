"""The linear split-bottom cell's steady field (in.split_bottom): u_x(y, z) binned from the
dump, its two shear zones folded onto one, the zone width W from error-function fits at the
surface and at each height, the pressure p(z) against the layer's weight, and the
cross-check of the field against the deck's in-situ profile_yz.chunk.

Geometry and conventions (dem_inputs/geometries/split_bottom.py). The box is periodic in x
(the shear direction, length lx) and y (across, ly); the base half ly/4 < y < 3 ly/4 moves
at +v/2 along x, the rest at -v/2: two shear zones, above the splits at y = ly/4 and 3 ly/4.
Each grain's y is folded to its signed distance from the nearest split (`split_distance`),

    y' = y - ly/4      for 0 <= y < ly/2   (split at ly/4: the +v/2 half is at y > ly/4),
    y' = 3 ly/4 - y    for ly/2 <= y < ly  (split at 3 ly/4: the +v/2 half is at y < 3 ly/4),

so that y' > 0 is always the +v/2 side and the two zones fall onto one, u_x(y', z) with
u -> +v/2 for y' -> +ly/4 and u -> -v/2 for y' -> -ly/4; x is averaged over (periodic).
Heights z are above the base's top layer (provenance geometry.z_base, the mean centre
height of the base grains within 0.5 d of the highest, as for the chute's profiles).
Only the flowing grains (type 1) enter u; grains below z = 0 (fallen into the base-free
gap at a split, resting on the floor) are left out.

The zone's profile at each height is fitted (Fenistein & van Hecke 2003, the linear form of
their omega/Omega = [1 + erf((r - r_c)/W)]/2) to

    u_x / (v/2) = erf((y' - y_c) / W),

W and y_c free (the amplitude is v/2: V-scaled). The cell's symmetry (y' -> -y', u -> -u)
makes y_c = 0: a fitted y_c away from 0 says the folding or the steady state is wrong.
Fits use scipy.optimize.curve_fit with the block errors as sigma and absolute_sigma=True;
the parameter errors are then multiplied by sqrt(chi2/dof) when chi2/dof > 1 (the Birge
ratio: the form misses the points or the block errors are too small), never shrunk. The
fit treats the bins as independent, though neighbouring bins share grains' collective
motion; `W_surface_blocks_err` (the spread of the fits to each block's field) is the
check that does not assume it.

The pressure p(z) = trace/3 and sigma_zz(z), averaged over x and y, come from the per-atom
virials (validation.post.profiles.DepthProfileAnalysis, spread over the grains' volumes;
the base grains' halves over their flow-side hemispheres) plus the kinetic part, which in a
quasi-static zone is negligible (measured: `Lithostatic.kinetic_fraction`). They are
compared with the weight of the grains above, (1/phi_u) integral of phi from z up, which is
phi rho_p g (H - z) for a uniform layer: sigma_zz must equal it (the vertical force
balance, averaged over the periodic y), p = trace/3 equals it only if the normal stresses
are isotropic.

Units: lengths in d, velocities in sqrt(g d), stresses in rho g d with rho = phi_u rho_p
(phi_u: the run's phi_for_stress_units, rheo_model.units; LAMMPS' c_sa is -stress x volume
in m g d, divided by the bin volume and by phi_u rho_p), shear rates in sqrt(g/d).
"""
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from MDAnalysis.analysis.base import AnalysisBase
from scipy.optimize import curve_fit
from scipy.special import erf

from dem_inputs.engine.monitor import drift
from rheo_model.units import PHI_UNITS, RHO_P
from validation.post.dumps import STRESS_COLUMNS, open_dump, open_run
from validation.post.profiles import DepthProfileAnalysis, block_error

INSITU_FIELD_NAME = "profile_yz.chunk"
"""The deck's in-situ (y, z) field: fix ave/chunk on bin/2d y z (LAMMPS coordinates)."""
SURFACE_LAYER = 1.0
"""d: the surface profile is that of the grains whose centres lie between z_surface -
SURFACE_LAYER and z_surface (the top grain layer), z_surface the free surface: each bin
weighted by the fraction of it inside that layer (`surface_weights`)."""
W_DRIFT_TOL = 0.1
"""Largest relative drift of the surface W over the window's blocks (`W_surface_drift`) for
the field to count as steady by its own measure: the field check beside the monitor's on
half_vx, to which W is about five times as sensitive (half_vx falls by ~0.1 W/(ly/4) of v/2
as the zone widens); 10 % of W is 0.2-0.5 d, about one bin."""
LITHOSTATIC_TOL = 0.1
"""Largest relative deviation of p(z) from the layer's weight above z, over the checked
heights (LITHOSTATIC_BASE above the base to where one grain layer's weight lies above),
for p to count as lithostatic."""
LITHOSTATIC_BASE = 1.0
"""d: the bins nearer the base than this are not checked (they cut the base's grains,
whose per-atom virials are spread over a hemisphere: validation.post.profiles)."""
ZONE_SEPARATION = 2.0
"""The two zones are separate when each half-cell ly/4 (split to midway) holds
ZONE_SEPARATION widths W: there erf(2) = 0.995 of the velocity jump is reached."""
FLOAT_PRECISION = 1e-6
"""Relative precision of a dumped velocity (6 significant digits; MDAnalysis reads float32)."""
FIELD_BLOCKS = 10
"""Blocks in time for the field's error bars (more than the profiles' 5: the fits weight each
bin by its block error, and a weight from 5 blocks is uncertain by 35 %; on synthetic
profiles the pull (W - W0)/W_err scattered by 1.4 with 5 blocks, 1.1 with 10)."""
MIN_FIT_BINS = 5
"""Fewest bins with a finite velocity and error for a profile to be fitted (2 parameters)."""


def split_distance(y, ly):
    """The signed distance from the nearest split line, positive on the +v/2 side (module doc).

    Parameters
    ----------
    y : numpy.ndarray
        LAMMPS y, d (any periodic image).
    ly : float
        The box width across the splits, d.

    Returns
    -------
    numpy.ndarray
        y' in [-ly/4, ly/4], d.
    """
    y = np.mod(y, ly)
    return np.where(y < ly / 2, y - ly / 4, 3 * ly / 4 - y)


def fold_edges(ly, bin):
    """The bin edges of the folded coordinate y': multiples of `bin` from the split (y' = 0)
    out to ly/4 or just beyond (the outer bins may be partly outside the cell).

    Parameters
    ----------
    ly, bin : float
        Box width and bin width, d.

    Returns
    -------
    numpy.ndarray
        2 n + 1 edges, d, n = ceil(ly / (4 bin)).
    """
    n = int(np.ceil(ly / 4 / bin - 1e-9))
    return bin * np.arange(-n, n + 1)


class SplitFieldAnalysis(AnalysisBase):
    """Stream a dump and accumulate the folded field u_x(y', z) of the selected grains on
    `bin` x `bin` d boxes, per block of frames; ``results`` holds ``sums`` (n_blocks, n_y,
    n_z, 4: mass, mass x vx, count, vx, summed over the block's frames: [..., 2:] gives the
    count-weighted u_x of fix ave/chunk), ``block_frames``, and
    the grids ``y_edges``, ``z_edges`` (d).

    Parameters
    ----------
    universe, index : MDAnalysis.Universe, DumpIndex
        From validation.post.dumps.open_dump.
    z_ref : float
        LAMMPS z (d) of the field's z = 0 (the base's top layer, or the in-situ grid's lower
        edge for the cross-check).
    ly : float
        Box width across the splits, d (checked against the dump's box).
    bin : float, optional
        Bin width in y' and z, d.
    n_blocks : int, optional
        Blocks in time for the error bars (>= 2).
    z_max : float, optional
        Height of the field's top edge, d (default: the top of the selected grains in the
        universe's current frame, plus 1 d).
    select : str, optional
        MDAnalysis selection of the grains (the flowing ones).
    rho_p : float, optional
        Grain density, m/d^3 (the masses' weights).
    source : str, optional
        The dump's path, for messages.

    Raises
    ------
    ValueError
        A setting out of range, a selection that matches no atom, a box width that is not
        `ly`; at ``run``, fewer frames than `n_blocks`.
    RuntimeError
        At ``run``, a non-finite position or velocity.
    """

    def __init__(self, universe, index, z_ref, ly, bin=0.5, n_blocks=FIELD_BLOCKS, z_max=None,
                 select="type 1", rho_p=RHO_P, source="", **kwargs):
        super().__init__(universe.trajectory, **kwargs)
        if not (np.isfinite(bin) and 0 < bin <= ly / 4):
            raise ValueError(f"bin = {bin} is outside the allowed range: 0 < bin <= ly/4 = {ly / 4:g} d")
        if n_blocks < 2:
            raise ValueError(f"n_blocks must be >= 2 for error bars (got {n_blocks})")
        width = index.box_hi[:, 1] - index.box_lo[:, 1]
        if not np.allclose(width, ly, rtol=0, atol=1e-6):
            raise ValueError(f"{source}: the dump's box is {width[0]:g} d wide in y, the run's "
                             f"ly is {ly:g} d")
        self._atoms = universe.select_atoms(select)
        if len(self._atoms) == 0:
            raise ValueError(f"selection {select!r} matches no atom")
        self._index, self._z_ref, self._ly = index, float(z_ref), float(ly)
        self._bin, self._n_blocks, self._rho_p, self._source = float(bin), int(n_blocks), rho_p, source
        if z_max is None:
            ts = universe.trajectory.ts
            z = self._atoms.positions[:, 2] + index.box_lo[ts.frame, 2] - self._z_ref
            z_max = float(np.max(z + ts.data["radius"][self._atoms.ix])) + 1.0
        if not (np.isfinite(z_max) and z_max >= 2 * bin):
            raise ValueError(f"z_max = {z_max:.4g} d is outside the allowed range: at least "
                             f"two bins, {2 * bin:g} d")
        self.results.y_edges = fold_edges(ly, bin)
        self.results.z_edges = bin * np.arange(int(np.ceil(z_max / bin - 1e-9)) + 1)

    def _prepare(self):
        if self.n_frames < self._n_blocks:
            raise ValueError(f"too few frames for block averages: {self.n_frames} frame(s) "
                             f"in the window for {self._n_blocks} blocks")
        n_y, n_z = len(self.results.y_edges) - 1, len(self.results.z_edges) - 1
        self.results.sums = np.zeros((self._n_blocks, n_y, n_z, 4))
        self.results.block_frames = np.zeros(self._n_blocks)

    def _single_frame(self):
        ts, lo = self._ts, self._index.box_lo[self._ts.frame]
        position = self._atoms.positions.astype(float) + lo
        vx = self._atoms.velocities[:, 0].astype(float)
        if not (np.all(np.isfinite(position)) and np.all(np.isfinite(vx))):
            raise RuntimeError(f"{self._source}: non-finite position or velocity at step "
                               f"{ts.data['step']}: a failed run?")
        m = self._rho_p * 4 / 3 * np.pi * ts.data["radius"][self._atoms.ix] ** 3
        n_y, n_z = self.results.sums.shape[1:3]
        i = np.floor(split_distance(position[:, 1], self._ly) / self._bin).astype(int) + n_y // 2
        j = np.floor((position[:, 2] - self._z_ref) / self._bin).astype(int)
        inside = (i >= 0) & (i < n_y) & (j >= 0) & (j < n_z)
        block = self._frame_index * self._n_blocks // self.n_frames
        flat = i[inside] * n_z + j[inside]
        for q, weight in enumerate((m, m * vx, np.ones_like(m), vx)):
            self.results.sums[block, :, :, q] += np.bincount(
                flat, weight[inside], n_y * n_z).reshape(n_y, n_z)
        self.results.block_frames[block] += 1


def velocity_field(sums):
    """(u, u_err): the mass-weighted u_x of each bin over the window, and its standard error
    over the blocks (validation.post.profiles.block_error); NaN where a bin is empty.

    Parameters
    ----------
    sums : numpy.ndarray
        (n_blocks, ..., 2 or more): mass and mass x vx per block, last axis.

    Returns
    -------
    u, u_err : numpy.ndarray
        sqrt(g d), shape sums.shape[1:-1].
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        u = sums[..., 1].sum(0) / sums[..., 0].sum(0)
    return u, block_error(block_velocities(sums))


def block_velocities(sums):
    """Each block's mass-weighted u_x (NaN where the bin is empty in that block), sqrt(g d).

    Parameters
    ----------
    sums : numpy.ndarray
        (n_blocks, ..., 2 or more): mass and mass x vx per block, last axis.

    Returns
    -------
    numpy.ndarray
        Shape sums.shape[:-1].
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        return sums[..., 1] / sums[..., 0]


@dataclass(frozen=True)
class ErfFit:
    """u/(v/2) = erf((y' - y_c)/W) fitted to one profile: W, y_c (d) and their errors (d,
    scaled by sqrt(chi2/dof) when that exceeds 1), chi2 / dof (before scaling), n_bins
    fitted. NaN for a profile with fewer than MIN_FIT_BINS usable bins or a failed fit."""
    W: float
    W_err: float
    y_c: float
    y_c_err: float
    chi2_dof: float
    n_bins: int


def no_fit(n_bins=0):
    """The ErfFit of a profile that is not fitted (NaN values), with its usable bins."""
    return ErfFit(np.nan, np.nan, np.nan, np.nan, np.nan, n_bins)


def bin_averaged_erf(y, w, c, bin):
    """erf((y' - c)/w) averaged over bins of width `bin` centred on `y` (the grains of a
    bin fill it evenly): (w/bin) [F(x+) - F(x-)], F(x) = x erf(x) + exp(-x^2)/sqrt(pi),
    x+- = (y +- bin/2 - c)/w. Its width is sqrt(w^2 + bin^2/6): the erf at the bin
    centres would give a W too large by that (0.5 % at W = 2 d, bin 0.5 d).

    Parameters
    ----------
    y : numpy.ndarray
        Bin centres, d.
    w, c : float
        Width and centre, d.
    bin : float
        d.

    Returns
    -------
    numpy.ndarray
    """
    antiderivative = lambda x: x * erf(x) + np.exp(-x * x) / np.sqrt(np.pi)
    return w / bin * (antiderivative((y + bin / 2 - c) / w) - antiderivative((y - bin / 2 - c) / w))


def fit_erf(y, u, u_err, v):
    """Fit u/(v/2) = erf((y - y_c)/W), averaged over each bin (`bin_averaged_erf`, the bin
    width from the spacing of `y`), to a profile (curve_fit, sigma = u_err/(v/2),
    absolute_sigma; errors scaled by the Birge ratio when chi2/dof > 1).

    Parameters
    ----------
    y : numpy.ndarray
        Folded coordinate y', d: bin centres, evenly spaced.
    u, u_err : numpy.ndarray
        u_x and its error, sqrt(g d) (bins where either is not finite, or u_err <= 0, are
        left out).
    v : float
        The halves' relative speed, sqrt(g d).

    Returns
    -------
    ErfFit
    """
    use = np.isfinite(u) & np.isfinite(u_err) & (u_err > 0)
    n = int(use.sum())
    if n < MIN_FIT_BINS:
        return no_fit(n)
    bin = float(np.median(np.diff(y)))
    y, target, sigma = y[use], u[use] / (v / 2), u_err[use] / (v / 2)
    model = lambda y, w, c: bin_averaged_erf(y, w, c, bin)
    try:
        (w, c), cov = curve_fit(model, y, target, p0=(1.0, 0.0), sigma=sigma,
                                absolute_sigma=True, bounds=((1e-3, -np.inf), (np.inf, np.inf)))
    except (RuntimeError, ValueError):  # no convergence: no fit
        return no_fit(n)
    chi2_dof = float(np.sum(((model(y, w, c) - target) / sigma) ** 2) / (n - 2))
    err = np.sqrt(np.diag(cov)) * np.sqrt(max(chi2_dof, 1.0))
    return ErfFit(float(w), float(err[0]), float(c), float(err[1]), chi2_dof, n)


def free_surface(z, phi):
    """The free surface's height: where phi(z) last falls through half its largest value
    (linear interpolation between bin centres), d.

    Parameters
    ----------
    z, phi : numpy.ndarray
        Bin centres (d, increasing) and volume fractions.

    Returns
    -------
    float
        d; z[-1] if phi never falls below half its maximum.
    """
    half = np.nanmax(phi) / 2
    above = np.flatnonzero(phi >= half)
    k = above[-1]
    if k + 1 >= len(z):
        return float(z[-1])
    return float(z[k] + (phi[k] - half) / (phi[k] - phi[k + 1]) * (z[k + 1] - z[k]))


def weight_above(z, phi, bin, phi_units):
    """The weight of the grains above each bin centre per unit area, (1/phi_u) x the
    integral of phi from z up: the lithostatic normal stress, rho g d (rho = phi_u rho_p);
    phi_rho_p g (H - z) for a uniform layer of depth H.

    Parameters
    ----------
    z, phi : numpy.ndarray
        Bin centres (d, spaced by `bin`, from the base) and volume fractions (NaN as 0).
    bin : float
        d.
    phi_units : float

    Returns
    -------
    numpy.ndarray
        rho g d.
    """
    phi = np.nan_to_num(phi)
    above = np.cumsum(phi[::-1])[::-1] - phi / 2      # bins above, and half of this one
    return bin * above / phi_units


@dataclass(frozen=True)
class Lithostatic:
    """p(z) and sigma_zz(z) against the weight above z (`weight_above`) over the checked
    heights z_range (d): deviation = largest |s - weight| / weight there (p: trace/3;
    zz: sigma_zz), kinetic_fraction = largest kinetic part of p over p there, holds =
    deviation <= tol (p), holds_zz = deviation_zz <= tol (sigma_zz: the vertical force
    balance, and the continuum cell's P, rheo_model.SplitBottomCell, the weight);
    lateral_ratio = the mean over those heights of (sigma_xx + sigma_yy) / (2 sigma_zz) =
    (3 p - sigma_zz) / (2 sigma_zz): 1 for isotropic normal stresses, below 1 where p falls
    short of the weight."""
    deviation: float
    deviation_zz: float
    kinetic_fraction: float
    z_range: tuple
    tol: float
    holds: bool
    holds_zz: bool = False
    lateral_ratio: float = float("nan")


def lithostatic_check(z, pressure, normal_stress, kinetic_pressure, weight, tol=LITHOSTATIC_TOL):
    """Lithostatic p: the deviation of p (and sigma_zz) from the weight above, over the bins
    from LITHOSTATIC_BASE above the base up to where the weight above is one grain layer's
    (1 rho g d: nearer the surface the stress of a few loose grains is noise).

    Parameters
    ----------
    z : numpy.ndarray
        Bin centres above the base, d.
    pressure, normal_stress, kinetic_pressure, weight : numpy.ndarray
        p = trace/3, sigma_zz, the kinetic part of p and the weight above, rho g d.
    tol : float, optional

    Returns
    -------
    Lithostatic
    """
    checked = (z >= LITHOSTATIC_BASE) & (weight >= 1.0)
    if not checked.any():
        return Lithostatic(np.nan, np.nan, np.nan, (np.nan, np.nan), tol, False, False, np.nan)
    w = weight[checked]
    dev = float(np.nanmax(np.abs(pressure[checked] - w) / w))
    dev_zz = float(np.nanmax(np.abs(normal_stress[checked] - w) / w))
    kinetic = float(np.nanmax(kinetic_pressure[checked] / pressure[checked]))
    zz = normal_stress[checked]
    lateral = float(np.nanmean((3 * pressure[checked] - zz) / (2 * zz)))
    return Lithostatic(dev, dev_zz, kinetic, (float(z[checked][0]), float(z[checked][-1])),
                       tol, bool(dev <= tol), bool(dev_zz <= tol), lateral)


@dataclass
class SplitField:
    """The split-bottom cell's steady field over a window, folded onto one zone (module doc).

    y: (n_y,) bin centres of the folded coordinate y' (signed distance from the split,
    positive on the +v/2 side), d; z: (n_z,) bin centres above the base's top layer, d;
    u, u_err: (n_y, n_z) mass-weighted u_x and its block error, sqrt(g d) (NaN: empty);
    n_grains: (n_y, n_z) mean grain centres per bin and frame (both zones together).
    The surface profile: u_surface, u_surface_err (n_y,) of the grains with centres in
    surface_z = (z_surface - SURFACE_LAYER, z_surface), d (z_surface the free surface, d:
    free_surface of phi; `surface_weights`); its fit W_surface, W_surface_err, y_c_surface,
    y_c_surface_err (d), chi2_dof_surface; W_surface_blocks_err, y_c_surface_blocks_err:
    the standard errors of W and y_c over fits to each block's surface profile alone (d;
    NaN if a block's fit fails): the bins share the grains' collective motion, which the
    fit's errors ignore (on the pilot, h 4: 0.24 against the fit's 0.07 d for W);
    W_surface_blocks (n_blocks,) those fits' W, d, and W_surface_drift, W_surface_drift_err
    their relative change over the window along a fitted line and its 1-sigma error
    (dem_inputs.engine.monitor.drift): the field's own steadiness, flagged when it exceeds
    W_DRIFT_TOL by more than 2 sigma.
    Each height's fit: W_z, W_z_err, y_c_z, y_c_z_err (d), chi2_dof_z (n_z,), NaN where
    not fitted (above z_surface, or too few bins); I_centre: the inertial number at the
    zone's centre, (v / (sqrt(pi) W_z)) / sqrt(phi_u p), the erf's largest shear rate.
    The pressure profile (validation.post.profiles.DepthProfileAnalysis on the same bins in
    z, per-atom virials, box bins, the y and x average): pressure, pressure_err (trace/3),
    normal_stress, normal_stress_err (sigma_zz), kinetic_pressure, p_lithostatic (the
    weight above, `weight_above`), rho g d; phi, phi_err; lithostatic: Lithostatic as a
    dict (its deviations are relative). The kinetic part (in pressure, and alone in
    kinetic_pressure) is taken about the streaming velocity of each z bin averaged over y,
    so it also holds the mean flow's spread across the zone, at most phi rho_p (v/2)^2 / 3:
    an upper bound, 1e-4 of p in the quasi-static pilot (h 4, v 0.04).
    zones_separate: ly/4 >= ZONE_SEPARATION x zone_width (zone_width = the largest fitted
    W, surface or height, d; half_cell = ly/4, d).
    Run: v (sqrt(g d)), lx, ly, h (d), z_ref (LAMMPS z of z = 0, d), bin (d), n_blocks,
    n_frames, steps (first, last: LAMMPS timesteps of the window's frames), phi_units,
    source, flags (why it is not a clean steady state; empty when it is),
    fit_errors (how the fits' errors are made); insitu_check: InsituFieldCheck as a dict,
    or None when not asked for.
    """

    y: np.ndarray
    z: np.ndarray
    u: np.ndarray
    u_err: np.ndarray
    n_grains: np.ndarray
    z_surface: float
    surface_z: tuple
    u_surface: np.ndarray
    u_surface_err: np.ndarray
    W_surface: float
    W_surface_err: float
    W_surface_blocks_err: float
    W_surface_blocks: np.ndarray
    W_surface_drift: float
    W_surface_drift_err: float
    y_c_surface: float
    y_c_surface_err: float
    y_c_surface_blocks_err: float
    chi2_dof_surface: float
    W_z: np.ndarray
    W_z_err: np.ndarray
    y_c_z: np.ndarray
    y_c_z_err: np.ndarray
    chi2_dof_z: np.ndarray
    I_centre: np.ndarray
    pressure: np.ndarray
    pressure_err: np.ndarray
    normal_stress: np.ndarray
    normal_stress_err: np.ndarray
    kinetic_pressure: np.ndarray
    p_lithostatic: np.ndarray
    phi: np.ndarray
    phi_err: np.ndarray
    lithostatic: dict
    zones_separate: bool
    zone_width: float
    half_cell: float
    v: float
    lx: float
    ly: float
    h: float
    z_ref: float
    bin: float
    n_blocks: int
    n_frames: int
    steps: tuple
    phi_units: float
    source: str = ""
    flags: tuple = ()
    fit_errors: str = ("curve_fit with the block errors, absolute_sigma; scaled by "
                       "sqrt(chi2/dof) when chi2/dof > 1")
    insitu_check: dict | None = field(default=None)

    def to_dict(self):
        """Every field by name, for field.json.

        Returns
        -------
        dict
            The fields, in the units above (arrays as numpy arrays).
        """
        return asdict(self)


def summary_line(field):
    """One line of a field (SplitField.to_dict, or field.json as read): W at the surface with
    its errors, y_c, the lithostatic deviations, whether the zones are separate.

    Parameters
    ----------
    field : dict

    Returns
    -------
    str
    """
    f, litho = field, field["lithostatic"]
    num = lambda x, spec: "nan" if x is None else format(x, spec)   # JSON null: not fitted
    return (f"W_surface = {num(f['W_surface'], '.3g')} +- {num(f['W_surface_err'], '.2g')} d "
            f"(blocks: +- {num(f['W_surface_blocks_err'], '.2g')}), y_c = "
            f"{num(f['y_c_surface'], '+.2g')} +- {num(f['y_c_surface_err'], '.2g')} d (blocks: "
            f"+- {num(f['y_c_surface_blocks_err'], '.2g')}), chi2/dof "
            f"{num(f['chi2_dof_surface'], '.2g')} (surface layer z = {f['surface_z'][0]:.2f}-"
            f"{f['surface_z'][1]:.2f} d; over the blocks W drifts {num(f.get('W_surface_drift'), '+.0%')} "
            f"+- {num(f.get('W_surface_drift_err'), '.0%')}); p lithostatic to {num(litho['deviation'], '.1%')} "
            f"(sigma_zz {num(litho['deviation_zz'], '.1%')}; (sigma_xx + sigma_yy)/2 sigma_zz "
            f"{num(litho.get('lateral_ratio'), '.2f')}) over z = {num(litho['z_range'][0], '.2f')}-"
            f"{num(litho['z_range'][1], '.2f')} d; zones "
            f"{'separate' if f['zones_separate'] else 'NOT separate'} (ly/4 = {f['half_cell']:g} d, "
            f"{ZONE_SEPARATION:g} W = {num(f['zone_width'] and ZONE_SEPARATION * f['zone_width'], '.3g')} d)")


def _surface_fields(y, sums, weights, v):
    """(the SplitField entries of the surface profile, the bins weighted by `weights` (one
    per z bin): its fit, the fits to each block, W's drift over them; the drift's flag or
    None)."""
    merged = (sums * weights[None, None, :, None]).sum(2)
    u, u_err = velocity_field(merged)
    fit = fit_erf(y, u, u_err, v)
    blocks = [fit_erf(y, b, np.ones_like(b), v) for b in block_velocities(merged)]  # equal weights
    spread = block_error(np.array([[f.W, f.y_c] for f in blocks]))
    W_blocks = np.array([f.W for f in blocks])
    W_drift, W_drift_err = drift(W_blocks, n_blocks=len(W_blocks))
    flag = (f"surface W drifts {W_drift:+.0%} +- {W_drift_err:.0%} over the window"
            if abs(W_drift) - 2 * W_drift_err > W_DRIFT_TOL else None)
    return dict(u_surface=u, u_surface_err=u_err, W_surface=fit.W, W_surface_err=fit.W_err,
                W_surface_blocks_err=float(spread[0]), W_surface_blocks=W_blocks, W_surface_drift=W_drift,
                W_surface_drift_err=W_drift_err, y_c_surface=fit.y_c, y_c_surface_err=fit.y_c_err,
                y_c_surface_blocks_err=float(spread[1]), chi2_dof_surface=fit.chi2_dof), flag


def split_field(universe, index, z_ref, params, from_step, bin=0.5, n_blocks=FIELD_BLOCKS,
                phi_units=PHI_UNITS, source="", flags=()):
    """The SplitField of an open dump over the frames from `from_step` (see `field_run`).

    Parameters
    ----------
    universe, index : MDAnalysis.Universe, DumpIndex
    z_ref : float
        LAMMPS z of the base's top layer, d.
    params : dict
        The run's deck variables: v (sqrt(g d)), lx, ly, h (d).
    from_step : int
        First LAMMPS timestep of the window.
    bin : float, optional
        d.
    n_blocks : int, optional
    phi_units : float, optional
    source : str, optional
    flags : tuple of str, optional

    Returns
    -------
    SplitField
    """
    start = window_start(index, from_step, n_blocks, source)
    v, ly = float(params["v"]), float(params["ly"])
    y, sums, n_frames, profile = _accumulate(universe, index, z_ref, ly, bin, n_blocks, phi_units,
                                             source, start)
    z = profile.z
    u, u_err = velocity_field(sums)
    z_surface = free_surface(z, profile.phi)
    surface, drifting = _surface_fields(y, sums, surface_weights(z, z_surface, bin), v)
    depth = _depth_fields(y, u, u_err, v, z_surface, profile, bin, phi_units)
    widest = np.r_[surface["W_surface"], depth["W_z"]]
    widest = float(np.nanmax(widest)) if np.isfinite(widest).any() else np.nan
    steps = index.steps[start:]
    return SplitField(
        y=y, z=z, u=u, u_err=u_err, n_grains=sums[..., 2].sum(0) / n_frames,
        z_surface=z_surface, surface_z=(z_surface - SURFACE_LAYER, z_surface), **surface, **depth,
        zones_separate=bool(ly / 4 >= ZONE_SEPARATION * widest), zone_width=widest,
        half_cell=ly / 4, v=v, lx=float(params["lx"]), ly=ly, h=float(params["h"]),
        z_ref=float(z_ref), bin=float(bin), n_blocks=int(n_blocks), n_frames=int(len(steps)),
        steps=(int(steps[0]), int(steps[-1])), phi_units=float(phi_units), source=str(source),
        flags=tuple(flags) + ((drifting,) if drifting else ()))


def window_start(index, from_step, n_blocks, source):
    """The first frame at or after LAMMPS step `from_step`; ValueError with fewer than
    `n_blocks` frames from there."""
    start = int(np.searchsorted(index.steps, from_step))
    if index.n_frames - start < n_blocks:
        raise ValueError(f"{source}: too few frames for block averages: {index.n_frames - start} "
                         f"frame(s) from step {from_step} (last step {index.steps[-1]}) for "
                         f"{n_blocks} blocks")
    return start


def surface_weights(z, z_surface, bin):
    """Each bin's share of the surface layer (SURFACE_LAYER below the free surface
    `z_surface`): the fraction of the bin (centres z, width `bin`, d) inside it. It moves
    with z_surface continuously, where a mask of whole bins jumped by a bin (0.5 d) when the
    surface crossed a bin's centre: the two H = 4 seeds' surfaces, 4.29 and 4.21 d, took
    layers a bin apart.

    Parameters
    ----------
    z : numpy.ndarray
        Bin centres above the base, d.
    z_surface, bin : float
        d.

    Returns
    -------
    numpy.ndarray
        Weights in [0, 1], summing to SURFACE_LAYER / bin when the layer lies inside the bins.
    """
    lo, hi = z_surface - SURFACE_LAYER, z_surface
    return np.clip((np.minimum(z + bin / 2, hi) - np.maximum(z - bin / 2, lo)) / bin, 0.0, 1.0)


def _accumulate(universe, index, z_ref, ly, bin, n_blocks, phi_units, source, start):
    """Run the field and the stress-profile analyses from frame `start`: the bin centres y (d),
    the field's per-block sums, the number of frames and the depth profile (stresses, φ)."""
    analysis = SplitFieldAnalysis(universe, index, z_ref, ly, bin=bin, n_blocks=n_blocks, source=source)
    z_edges = analysis.results.z_edges
    analysis.run(start=start)
    stress = DepthProfileAnalysis(universe, index, z_ref, bin=bin, n_blocks=n_blocks,
                                  z_max=z_edges[-1] - bin / 2, walls="type 2", phi_units=phi_units,
                                  source=source, stress_columns=STRESS_COLUMNS)
    stress.run(start=start)
    y = (analysis.results.y_edges[1:] + analysis.results.y_edges[:-1]) / 2
    return y, analysis.results.sums, analysis.n_frames, stress.results.profile


def _depth_fields(y, u, u_err, v, z_surface, profile, bin, phi_units):
    """The SplitField entries that are functions of depth: the erf fit at each height below
    the surface (W_z, y_c_z in d), the zone's centre inertial number v/(√π W)/√(φ P), the
    stresses (ρgd) and φ, and the lithostatic check against the weight above."""
    z = profile.z
    fits = [fit_erf(y, u[:, k], u_err[:, k], v) if z[k] < z_surface else no_fit()
            for k in range(len(z))]
    W_z = np.array([f.W for f in fits])
    weight = weight_above(z, profile.phi, bin, phi_units)
    litho = lithostatic_check(z, profile.pressure, profile.normal_stress,
                              profile.kinetic_pressure, weight)
    with np.errstate(invalid="ignore", divide="ignore"):
        I_centre = v / (np.sqrt(np.pi) * W_z) / np.sqrt(phi_units * profile.pressure)
    return dict(
        W_z=W_z, W_z_err=np.array([f.W_err for f in fits]), y_c_z=np.array([f.y_c for f in fits]),
        y_c_z_err=np.array([f.y_c_err for f in fits]),
        chi2_dof_z=np.array([f.chi2_dof for f in fits]), I_centre=I_centre,
        pressure=profile.pressure, pressure_err=profile.pressure_err,
        normal_stress=profile.normal_stress, normal_stress_err=profile.normal_stress_err,
        kinetic_pressure=profile.kinetic_pressure, p_lithostatic=weight, phi=profile.phi,
        phi_err=profile.phi_err, lithostatic=asdict(litho))


def field_run(path, bin=0.5, from_step=None, n_blocks=FIELD_BLOCKS, allow_unsteady=False,
              allow_truncated=False, check_insitu=False, record=None):
    """The SplitField of a split-bottom run directory over its steady window (default: from
    provenance steady.from_step), stresses in rho g d with the run's phi_for_stress_units.

    Parameters
    ----------
    path : str or pathlib.Path
        A run directory of in.split_bottom (or its dump).
    bin : float, optional
        Bin width in y' and z, d.
    from_step : int, optional
        First LAMMPS timestep of the window.
    n_blocks : int, optional
        Blocks in time for the error bars.
    allow_unsteady, allow_truncated : bool, optional
        Average an unfinished or unsteady run (flagged); drop an incomplete last frame.
    check_insitu : bool, optional
        Add the cross-check against profile_yz.chunk (`insitu_check`) as ``insitu_check``.
    record : dict, optional
        The provenance to judge the run by (validation.post.dumps.open_run).

    Returns
    -------
    SplitField

    Raises
    ------
    ValueError
        A run of another geometry, not finished or not steady (unless `allow_unsteady`), a
        corrupt dump, a setting out of range, too few frames for `n_blocks`.
    FileNotFoundError
        No dump or provenance.json (or, with `check_insitu`, no profile_yz.chunk).
    """
    run = open_run(path, from_step, allow_unsteady, measurement="field", record=record)
    universe, index = open_dump(run.dump, allow_truncated, dt=run.provenance.get("dt", 1.0))
    phi_units = float(run.provenance.get("phi_for_stress_units") or PHI_UNITS)
    flags = run.flags + (("incomplete last frame dropped",) if index.dropped_incomplete_frame else ())
    result = split_field(universe, index, run.z_ref, run.provenance.get("parameters") or {},
                         run.from_step, bin=bin, n_blocks=n_blocks, phi_units=phi_units,
                         source=str(run.dump), flags=flags)
    if check_insitu:
        result.insitu_check = insitu_check(run, universe, index, n_blocks).to_dict()
    return result


@dataclass
class InsituField:
    """The folded field of profile_yz.chunk over the outputs from a step on: y (n_y,), z
    (n_z,) bin centres (y' and the height above the chunk grid's lower edge z_lo, d), u,
    u_err (n_y, n_z): Ncount-weighted vx and its block error, sqrt(g d); u_blocks
    (n_blocks, n_y, n_z): each block's u; count: mean Ncount per output; steps (first, last
    output), n_outputs."""
    y: np.ndarray
    z: np.ndarray
    u: np.ndarray
    u_err: np.ndarray
    u_blocks: np.ndarray
    count: np.ndarray
    z_lo: float
    steps: tuple
    n_outputs: int


def _chunk_outputs(path, from_step):
    """(column names, [(step, rows array)]) of a fix ave/chunk file, the outputs from
    `from_step` on."""
    lines = Path(path).read_text().splitlines()
    header = [ln for ln in lines if ln.startswith("# Chunk ")]
    if not header:
        raise ValueError(f"{path}: not a fix ave/chunk file (no '# Chunk ...' header)")
    names = header[0][1:].split()
    data = [ln for ln in lines if ln.strip() and not ln.startswith("#")]
    outputs, i = [], 0
    while i < len(data):
        try:
            step, n = (int(w) for w in data[i].split()[:2])
            rows = np.array([r.split() for r in data[i + 1:i + 1 + n]], dtype=float).reshape(n, -1)
        except ValueError:
            raise ValueError(f"{path}: corrupt in-situ field near {data[i][:60]!r}") from None
        if rows.shape[1] != len(names) or len(data) < i + 1 + n:
            raise ValueError(f"{path}: the output at step {step} is truncated or has "
                             f"{rows.shape[1]} columns, the header {len(names)}")
        if step >= from_step:
            outputs.append((step, rows))
        i += 1 + n
    return names, outputs


def read_insitu_field(path, ly, bin, from_step=0, n_blocks=FIELD_BLOCKS):
    """The in-situ field (profile_yz.chunk: Coord1 = y, Coord2 = z bin centres, LAMMPS
    coordinates) folded as the dump's (`split_distance`): an InsituField.

    Parameters
    ----------
    path : str or pathlib.Path
    ly, bin : float
        The box width and the chunk's bin width, d; ly/4 must be a multiple of bin, so that
        the folded y bins are whole chunk bins.
    from_step : int, optional
    n_blocks : int, optional

    Returns
    -------
    InsituField

    Raises
    ------
    ValueError
        A file that is not a 2D ave/chunk file, too few outputs for `n_blocks`, or bins that
        do not fold onto whole bins.
    FileNotFoundError
    """
    names, outputs = _chunk_outputs(path, from_step)
    needed = ("Coord1", "Coord2", "Ncount", "vx")
    if any(n not in names for n in needed):
        raise ValueError(f"{path}: expected the columns {' '.join(needed)}")
    if len(outputs) < n_blocks:
        raise ValueError(f"{path}: {len(outputs)} output(s) from step {from_step}, too few for "
                         f"{n_blocks} blocks")
    if abs(ly / 4 / bin - round(ly / 4 / bin)) > 1e-6:
        raise ValueError(f"ly/4 = {ly / 4:g} d is not a multiple of the bin {bin:g} d: the "
                         "chunks' y bins do not fold onto whole bins")
    col = {n: names.index(n) for n in needed}
    z_lo = min(rows[:, col["Coord2"]].min() for _, rows in outputs) - bin / 2
    y_edges = fold_edges(ly, bin)
    n_y = len(y_edges) - 1
    n_z = int(round((max(rows[:, col["Coord2"]].max() for _, rows in outputs) - z_lo) / bin + 0.5))
    sums = np.zeros((n_blocks, n_y, n_z, 2))
    for k, (_, rows) in enumerate(outputs):
        i = np.floor(split_distance(rows[:, col["Coord1"]], ly) / bin).astype(int) + n_y // 2
        j = np.round((rows[:, col["Coord2"]] - z_lo) / bin - 0.5).astype(int)
        count = rows[:, col["Ncount"]]
        for q, weight in enumerate((count, count * rows[:, col["vx"]])):
            np.add.at(sums[k * n_blocks // len(outputs), :, :, q], (i, j), weight)
    u, u_err = velocity_field(sums)
    return InsituField((y_edges[1:] + y_edges[:-1]) / 2, bin * (np.arange(n_z) + 0.5), u, u_err,
                       block_velocities(sums), sums[..., 0].sum(0) / len(outputs), float(z_lo),
                       (int(outputs[0][0]), int(outputs[-1][0])), len(outputs))


@dataclass
class InsituFieldCheck:
    """The dump's folded field against profile_yz.chunk's on the chunk grid (y' and z above
    its lower edge, d): u_dump, u_dump_err, u_insitu, u_insitu_err (n_y, n_z), sqrt(g d),
    each with its own block error, both count-weighted (as fix ave/chunk averages; the
    field itself is mass-weighted, which differs where grains of different sizes move
    differently: in the base-free gap); difference_err: the block error of the blockwise
    difference u_dump - u_insitu (paired: a drift both see, a transient, cancels, and what
    is left is the snapshots' sampling noise against the in-situ averages); z_score =
    (u_dump - u_insitu) / difference_err, that error at least FLOAT_PRECISION |u| (the
    velocities' precision: a grain locked to the base moves at exactly v/2 in every block)
    (NaN where either is missing, and in bins holding
    less than one grain per sample on average: the grains above the surface, whose few
    blocks are not Gaussian); chi2_dof = mean z_score^2 over the n_bins compared, expected (n_blocks - 1)/(n_blocks - 3) for the same
    field (a t distribution with n_blocks - 1 degrees of freedom); max_z_score; n_blocks."""
    y: np.ndarray
    z: np.ndarray
    u_dump: np.ndarray
    u_dump_err: np.ndarray
    u_insitu: np.ndarray
    u_insitu_err: np.ndarray
    difference_err: np.ndarray
    z_score: np.ndarray
    chi2_dof: float
    max_z_score: float
    n_bins: int
    n_blocks: int

    def to_dict(self):
        """Every field by name, for JSON.

        Returns
        -------
        dict
        """
        return asdict(self)


def insitu_check(run, universe, index, n_blocks=FIELD_BLOCKS):
    """Compare the dump's folded field with profile_yz.chunk's over the same window, on the
    chunk's grid (its bin, z from its lower edge), both folded alike. The window is that of
    the in-situ outputs from the run's from_step on: the dump's frames from the first such
    output's step (an output at step N averages the samples up to N; the deck writes none
    at step 0), so that with dump_every = profile_every each block holds a frame per output.

    Parameters
    ----------
    run : validation.post.dumps.Run
        The split-bottom run (open_run(..., measurement="field")).
    universe, index : MDAnalysis.Universe, DumpIndex
        Its dump, open.
    n_blocks : int, optional

    Returns
    -------
    InsituFieldCheck
    """
    params = run.provenance.get("parameters") or {}
    ly, bin = float(params["ly"]), float(params["bin"])
    insitu = read_insitu_field(run.dump.with_name(INSITU_FIELD_NAME), ly, bin, run.from_step, n_blocks)
    analysis = SplitFieldAnalysis(universe, index, insitu.z_lo, ly, bin=bin, n_blocks=n_blocks,
                                  z_max=insitu.z[-1] + bin / 2, source=str(run.dump))
    analysis.run(start=int(np.searchsorted(index.steps, insitu.steps[0])))
    sums = analysis.results.sums[..., 2:]        # count, vx: count-weighted as ave/chunk
    u_d, e_d = velocity_field(sums)
    diff_err = np.maximum(block_error(block_velocities(sums) - insitu.u_blocks),
                          FLOAT_PRECISION * np.abs(u_d))
    with np.errstate(invalid="ignore", divide="ignore"):
        z_score = (u_d - insitu.u) / np.where((diff_err > 0) & (insitu.count >= 1), diff_err, np.nan)
    finite = np.isfinite(z_score)
    return InsituFieldCheck(insitu.y, insitu.z, u_d, e_d, insitu.u, insitu.u_err, diff_err, z_score,
                            float(np.mean(z_score[finite] ** 2)) if finite.any() else np.nan,
                            float(np.max(np.abs(z_score[finite]))) if finite.any() else np.nan,
                            int(finite.sum()), int(n_blocks))
