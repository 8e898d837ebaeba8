"""What a chute run's depth profile says: flowing thickness, surface speed, profile shape,
and the bulk μ(I) point used for calibration.

Inputs are DepthProfile dicts (``DepthProfile.to_dict()``, or the committed
``profile.json``): z above the base (d), u (√(gd)), φ, stresses (ρgd), I, μ with
block-average errors. Numbers derived here follow the model's conventions
(:class:`rheo_model.InclineProfile`): z = 0 at the base grains' centres.
"""
from dataclasses import dataclass

import numpy as np

from rheo_model.results import nan_array
from rheo_model.units import PHI_UNITS, inertial_number

BULK_MARGIN = 3.0
"""Distance (d) from the base and from the free surface excluded from the bulk: the
profile of a thick layer has boundary layers of a few d at both ends (fig. 7)."""


def _array(profile, key):
    return nan_array(profile[key])


def flowing_thickness(profile):
    """(h, φ_bulk): h (d) = ∫φ dz / φ_bulk, φ_bulk the median volume fraction of the
    occupied bins (φ > 0.05) between a quarter and three quarters of the highest occupied
    bin's height; h is the thickness of a layer of uniform bulk density holding the same
    grains (the model's h).

    Parameters
    ----------
    profile : dict
        A DepthProfile dict, with ``z`` (d above the base), ``phi`` and ``bin`` (d).

    Returns
    -------
    h : float
        The flowing thickness, d.
    phi_bulk : float
        φ_bulk, dimensionless.
    """
    z, phi = _array(profile, "z"), _array(profile, "phi")
    dz = profile["bin"]
    occupied = phi > 0.05
    top = z[occupied].max()
    middle = (z > 0.25 * top) & (z < 0.75 * top) & occupied
    return float(np.nansum(phi) * dz / np.median(phi[middle])), float(np.median(phi[middle]))


@dataclass(frozen=True)
class ChuteShape:
    """Shape numbers of a steady chute profile, DEM or model alike: ``h`` (d), ``u_surface``
    (√(gd), u at z = h), ``shape_ratio`` = u(h/2)/u_surface and ``surface_shear_ratio`` =
    mean γ̇ over [h − 2, h − 1] over mean γ̇ over [h/2 − 1/2, h/2 + 1/2] (Bagnold: ≈ 0.55
    for h = 10; concave profiles exceed 1). Errors ``*_err`` from the profile's error bars
    (0 for a model; ``u_surface_err``: the u error at z = h).

    The ratios and their errors are dimensionless; ``u_surface_err`` is in √(gd).
    """

    h: float
    u_surface: float
    shape_ratio: float
    shape_ratio_err: float
    surface_shear_ratio: float
    surface_shear_ratio_err: float
    u_surface_err: float = 0.0


def shape_numbers(z, u, h, u_err=None, u_surface=None):
    """ChuteShape from a velocity profile u(z) (z above the base, d) of a layer of thickness
    h; u(h) is interpolated (DEM bins extend past the surface) unless ``u_surface`` is given
    (the model's profile ends at the last cell centre below h).

    Parameters
    ----------
    z : numpy.ndarray
        Positions above the base, d (increasing).
    u : numpy.ndarray
        Velocities at ``z``, √(gd); NaN entries (empty bins) are left out.
    h : float
        The layer's thickness, d.
    u_err : numpy.ndarray, optional
        Errors of ``u``, √(gd) (NaN read as 0); default none.
    u_surface : float, optional
        u(h), √(gd), instead of interpolating it.

    Returns
    -------
    ChuteShape
        Errors combined in quadrature from the u errors at the points used.
    """
    u_err = np.zeros_like(u) if u_err is None else np.nan_to_num(u_err)
    valid = np.isfinite(u)
    z, u, u_err = z[valid], u[valid], u_err[valid]
    u_s = float(np.interp(h, z, u)) if u_surface is None else float(u_surface)
    u_mid = float(np.interp(h / 2, z, u))
    s_err, m_err = float(np.interp(h, z, u_err)), float(np.interp(h / 2, z, u_err))
    ratio = u_mid / u_s
    ratio_err = ratio * np.hypot(m_err / u_mid, s_err / u_s)

    def mean_rate(a, b):
        ua, ub = np.interp([a, b], z, u)
        ea, eb = np.interp([a, b], z, u_err)
        return (ub - ua) / (b - a), np.hypot(ea, eb) / (b - a)

    top, top_err = mean_rate(h - 2.0, h - 1.0)
    mid, mid_err = mean_rate(h / 2 - 0.5, h / 2 + 0.5)
    shear_ratio = top / mid
    shear_err = abs(shear_ratio) * np.hypot(top_err / top, mid_err / mid)
    return ChuteShape(h, u_s, ratio, float(ratio_err), float(shear_ratio), float(shear_err), s_err)


def depth_mean_speed(z, u, h, u_err=None, samples=200):
    """(ū, ū_err): the depth-averaged speed (1/h)∫₀ʰ u dz (√(gd)) of a profile u(z) on bin
    centres z (d above the base), u interpolated between the centres and held at the end
    values beyond them; its error the depth average of u_err (the bins' block errors taken
    as fully correlated: a flowing layer speeds up and slows down as a whole).

    Parameters
    ----------
    z : array_like
        Bin centres, d above the base.
    u : array_like
        Velocities, √(gd); NaN bins are left out.
    h : float
        The layer's thickness, d.
    u_err : array_like, optional
        Errors of ``u``, √(gd) (NaN read as 0); without them the error is 0.
    samples : int, optional
        Points of the midpoint rule over [0, h].

    Returns
    -------
    mean : float
        ū, √(gd).
    error : float
        ū_err, √(gd).
    """
    z, u = np.asarray(z, float), np.asarray(u, float)
    valid = np.isfinite(u)
    grid = (np.arange(samples) + 0.5) / samples * h
    mean = float(np.interp(grid, z[valid], u[valid]).mean())
    if u_err is None:
        return mean, 0.0
    err = np.nan_to_num(np.asarray(u_err, float))[valid]
    return mean, float(np.interp(grid, z[valid], err).mean())


def bin_average(z, u, u_surface, h, centres, width, samples=20):
    """A model profile u(z) (cell centres z, surface speed u_surface at z = h, grains above
    h moving at u_surface) averaged over bins of ``width`` at ``centres``, as a DEM profile
    averages its grains: comparing like with like removes the bias of reading u(h) and
    u(h/2) off 0.5 d bins (about 1 % in u(h/2)/u(h) at h = 10).

    Parameters
    ----------
    z : numpy.ndarray
        The model's cell centres, d above the base (u = 0 taken at z = 0).
    u : numpy.ndarray
        u at ``z``, √(gd).
    u_surface : float
        u(h), √(gd).
    h : float
        The layer's thickness, d.
    centres : array_like
        The bins' centres, d.
    width : float
        The bins' width, d.
    samples : int, optional
        Points per bin of the midpoint rule.

    Returns
    -------
    numpy.ndarray
        The bin averages of u, √(gd), one per centre.
    """
    offsets = (np.arange(samples) + 0.5) / samples - 0.5
    points = np.asarray(centres, float)[:, None] + width * offsets[None, :]
    zz = np.concatenate([[0.0], z, [h]])
    uu = np.concatenate([[0.0], u, [u_surface]])
    return np.where(points < h, np.interp(points, zz, uu), u_surface).mean(axis=1)


def dem_shape(profile):
    """ChuteShape of a DEM chute profile, h from :func:`flowing_thickness`.

    Parameters
    ----------
    profile : dict
        A DepthProfile dict (``z``, ``u``, ``u_err``, ``phi``, ``bin``).

    Returns
    -------
    ChuteShape
    """
    h, _ = flowing_thickness(profile)
    return shape_numbers(_array(profile, "z"), _array(profile, "u"), h, _array(profile, "u_err"))


@dataclass(frozen=True)
class BulkPoint:
    """One calibration point: bulk means of the inertial number ``I`` = |γ̇|/√(φ σzz), of
    ``mu`` = τ/σzz and of the volume fraction ``phi``, with errors, over the bins farther
    than BULK_MARGIN from base and surface; ``n_bins`` used, the run's ``theta`` (deg) and
    ``h`` (d).

    The pressure is the normal stress σzz, as in the model's P(z) = ρg cosθ (h − z) (eq.
    2.2; the force balance then makes μ = tanθ); the profile's trace/3 pressure is 5-10 %
    lower in these flows. Errors: the larger of the mean block error (relative errors of
    τ, σzz, γ̇ combined) and the spread over the bulk bins (neighbouring bins are
    correlated, and a non-local flow is not uniform)."""

    I: float
    I_err: float
    mu: float
    mu_err: float
    n_bins: int
    theta: float
    h: float
    phi: float
    phi_err: float


def bulk_point(profile, theta, phi_units=PHI_UNITS):
    """BulkPoint of a chute profile at inclination ``theta`` (deg).

    Parameters
    ----------
    profile : dict
        A DepthProfile dict, with ``shear_stress``, ``normal_stress`` (ρgd), ``gamma_dot``
        (√(g/d)), ``phi`` and their ``*_err``.
    theta : float
        The chute's inclination, degrees (recorded, not used).
    phi_units : float, optional
        φu of the profile's stress unit ρgd (ρ = φu ρp), for I = |γ̇|/√(φu σzz).

    Returns
    -------
    BulkPoint

    Raises
    ------
    ValueError
        If fewer than 3 bins lie farther than BULK_MARGIN from base and surface, or a bulk
        bin is empty (a non-finite μ or I).
    """
    h, _ = flowing_thickness(profile)
    z = _array(profile, "z")
    bulk = (z >= BULK_MARGIN) & (z <= h - BULK_MARGIN)
    if bulk.sum() < 3:
        raise ValueError(f"layer of h = {h:.1f} d has fewer than 3 bins farther than "
                         f"{BULK_MARGIN} d from base and surface: too thin for a bulk mu(I) point")
    tau, sigma, rate = (_array(profile, k)[bulk] for k in ("shear_stress", "normal_stress", "gamma_dot"))
    rel = {k: _array(profile, f"{k}_err")[bulk] / np.abs(_array(profile, k)[bulk])
           for k in ("shear_stress", "normal_stress", "gamma_dot")}
    mu = tau / sigma
    I = inertial_number(rate, sigma, phi_units)
    if not (np.all(np.isfinite(mu)) and np.all(np.isfinite(I))):
        raise ValueError("empty bins inside the bulk of the layer")
    mu_block = mu * np.hypot(rel["shear_stress"], rel["normal_stress"])
    I_block = I * np.hypot(rel["gamma_dot"], 0.5 * rel["normal_stress"])
    phi, phi_block = _array(profile, "phi")[bulk], _array(profile, "phi_err")[bulk]
    return BulkPoint(float(I.mean()), float(max(np.nanmean(I_block), I.std(ddof=1))),
                     float(mu.mean()), float(max(np.nanmean(mu_block), mu.std(ddof=1))),
                     int(bulk.sum()), float(theta), h,
                     float(phi.mean()), float(max(np.nanmean(phi_block), phi.std(ddof=1))))
