"""What a plane-shear-under-gravity run says: plate friction μ0, band width δ, creeping
tail, with the same definitions as the model (:class:`rheo_model.ShearGravityProfile`).

Depth z below the plate's bottom-row centres (d), u (√(gd)) along the drive; u_plate is
the plate's speed.
"""
from dataclasses import dataclass

import numpy as np

from rheo_model.geometries import decay_length
from rheo_model.results import nan_array
from rheo_model.units import PHI_UNITS, inertial_number

TAIL_TOP = 0.05
"""Upper end of the tail fit window, u/u_plate: below the band edge (0.1). The DEM noise
floor (3σ of a 30-time-unit window) sits near 5e-3 u_plate, so the model's own window
(1e-4..1e-2) would leave no tail to fit; DEM and model are fitted on the same window."""
TAIL_BOTTOM = 1e-4
"""Lowest u/u_plate a tail fit may reach when the noise allows."""

NOISE_SIGMAS = 3.0
"""The velocity noise floor is this many times the median block error of u in the bed
below twice the band width."""


@dataclass(frozen=True)
class ShearBand:
    """``u_plate`` (√(gd)); ``mu0`` = τ/P on the plate (−Σplate_fx/Σplate_fz over the
    steady window, a ratio of means: :func:`plate_friction`) with ``mu0_err`` (block error);
    ``band_width`` δ (d, u = 0.1 u_plate)
    and ``band_width_err`` (from the u error bars at δ); ``tail_length`` (d) fitted over
    [``tail_lower``, ``tail_upper``] = [max(1e-4 u_plate, floor), 0.05 u_plate] (√(gd);
    None if fewer than 3 bins) and
    ``tail_length_err``, half the difference of the fits on the window's upper and lower
    halves (None if either has fewer than 3 bins), ``tail_decades``
    the decades of u that window spans, ``noise_floor`` (√(gd)); ``inertial_number`` at the
    plate (γ̇ of the first 2 d over √(φ P0)).

    The window's halves meet at its geometric middle √(tail_lower tail_upper); ``noise_floor``
    is NaN when fewer than 3 bins lie deeper than 2δ. ``mu0``, ``tail_decades`` and
    ``inertial_number`` are dimensionless; ``band_width_err`` and ``tail_length_err`` in d.
    """

    u_plate: float
    mu0: float
    mu0_err: float
    band_width: float
    band_width_err: float
    tail_length: float | None
    tail_length_err: float | None
    tail_lower: float
    tail_upper: float
    tail_decades: float
    noise_floor: float
    inertial_number: float


def plate_friction(fx, fz, n_blocks=5):
    """Plate friction τ/P = −Σfx/Σfz (ratio of means, not mean of ratios: the plate can lose
    contact for an instant, fz = 0, seen at P0 = 5, u = 3) and its standard error from the
    ratios of ``n_blocks`` consecutive block sums.

    Parameters
    ----------
    fx, fz : numpy.ndarray
        The force on the plate along x and z per thermo row (LAMMPS units, m g: only their
        ratio is used).
    n_blocks : int, optional
        Blocks for the error.

    Returns
    -------
    mu0 : float
        τ/P, dimensionless.
    mu0_err : float
        Its standard error.
    """
    ratios = np.array([-a.sum() / b.sum() for a, b in zip(np.array_split(fx, n_blocks), np.array_split(fz, n_blocks))])
    return float(-fx.sum() / fz.sum()), float(ratios.std(ddof=1) / np.sqrt(n_blocks))


def plate_speed(thermo, from_step=0, n_blocks=5):
    """(mean, standard error from ``n_blocks`` block means) of the plate speed plate_vx
    (√(gd)) over the steps from ``from_step``: a stress-driven plate's measured u_plate.

    Parameters
    ----------
    thermo : dict
        Thermo columns (lists or arrays) with ``step`` and ``plate_vx`` (√(gd)).
    from_step : int, optional
        First LAMMPS timestep of the window.
    n_blocks : int, optional
        Blocks for the error.

    Returns
    -------
    mean : float
        √(gd).
    error : float
        √(gd).
    """
    window = np.asarray(thermo["step"]) >= from_step
    vx = np.asarray(thermo["plate_vx"], float)[window]
    blocks = [b.mean() for b in np.array_split(vx, n_blocks)]
    return float(vx.mean()), float(np.std(blocks, ddof=1) / np.sqrt(n_blocks))


def depth_where(z, ratio, level):
    """First depth where the decreasing ratio u/u_plate falls to ``level`` (linear
    interpolation between bins).

    Parameters
    ----------
    z : numpy.ndarray
        Depths below the plate, d.
    ratio : numpy.ndarray
        u/u_plate at ``z``.
    level : float
        The ratio sought.

    Returns
    -------
    float
        The depth, d; NaN when no bin is at or below ``level``, or the first one already is.
    """
    below = np.nonzero(ratio <= level)[0]
    if not len(below) or below[0] == 0:
        return float("nan")
    i = below[0]
    return float(np.interp(level, [ratio[i], ratio[i - 1]], [z[i], z[i - 1]]))


def shear_band(profile, thermo, u_plate, p0, phi_units=PHI_UNITS, from_step=0):
    """ShearBand of a DEM profile dict and thermo series (dict of lists).

    Parameters
    ----------
    profile : dict
        A DepthProfile dict: ``z`` (d below the plate's bottom-row centres), ``u`` and
        ``u_err`` (√(gd)); empty bins (None) and z ≤ 0 are left out.
    thermo : dict
        Thermo columns with ``step``, ``plate_fx`` and ``plate_fz``.
    u_plate : float
        The plate's speed, √(gd).
    p0 : float
        The plate's pressure P0, ρgd.
    phi_units : float, optional
        φu of the stress unit ρgd (ρ = φu ρp), for the inertial number.
    from_step : int, optional
        First LAMMPS timestep of the window for μ0.

    Returns
    -------
    ShearBand
    """
    z = np.array(profile["z"], float)
    u, u_err = nan_array(profile["u"]), nan_array(profile["u_err"])
    keep = np.isfinite(u) & (z > 0)
    z, u, u_err = z[keep], u[keep], u_err[keep]
    steps = np.asarray(thermo["step"])
    window = steps >= from_step
    mu0, mu0_err = plate_friction(np.asarray(thermo["plate_fx"])[window], np.asarray(thermo["plate_fz"])[window])
    ratio = u / u_plate
    delta = depth_where(z, ratio, 0.1)
    slope = np.gradient(ratio, z)
    i = np.argmin(np.abs(z - delta))
    delta_err = float(np.nan_to_num(u_err[i] / u_plate / max(abs(slope[i]), 1e-12)))
    deep = z > 2 * delta
    floor = float(NOISE_SIGMAS * np.median(u_err[deep])) if deep.sum() >= 3 else float("nan")
    lower = max(TAIL_BOTTOM * u_plate, floor if np.isfinite(floor) else 0.0)
    upper = TAIL_TOP * u_plate
    monotone = np.minimum.accumulate(u)  # the tail ends where u first rises back into noise
    tail = (u <= monotone + 1e-300) & (z > delta)
    tail_length = decay_length(z[tail], u[tail], lower, upper)
    middle = np.sqrt(lower * upper)
    halves = [decay_length(z[tail], u[tail], a, b) for a, b in ((middle, upper), (lower, middle))]
    tail_length_err = None if None in halves or tail_length is None else abs(halves[0] - halves[1]) / 2
    near = z <= 2.0
    rate = abs(np.polyfit(z[near], u[near], 1)[0]) if near.sum() >= 2 else float("nan")
    return ShearBand(u_plate, mu0, mu0_err, delta, delta_err, tail_length, tail_length_err, lower, upper,
                     float(np.log10(upper / lower)) if lower < upper else 0.0, floor,
                     float(inertial_number(rate, p0, phi_units)))
