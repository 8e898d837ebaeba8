"""The split-bottom cell's result: the field u_x(y, z) of the half cell and the zone width W
fitted to it, u(y, z) = (V/2) erf((y − y_split)/W(z)) (Fenistein & van Hecke 2003 write the
surface profile as ½[1 + erf(y/W)] in units of the speed difference V: the same function).

Units: lengths in d, u in √(gd).
"""
from dataclasses import dataclass, fields

import numpy as np
from scipy.interpolate import RegularGridInterpolator
from scipy.optimize import minimize_scalar
from scipy.special import erf

from rheo_model.results import to_jsonable


GRID_FLOOR = 0.1
"""The fit's smallest W, in node spacings: u = (V/2) erf(y/W) is a step between two nodes
for any W below ~dy/6, so a W of GRID_FLOOR·dy means "narrower than the grid resolves"."""


@dataclass(frozen=True)
class ZoneProfile:
    """``width`` W at the surface (d); ``heights`` the node heights z > 0 (d) and ``widths``
    W(z) there (d; the base z = 0 is the step itself); ``surface_velocity`` u(y, H) (√(gd));
    ``fit_rms`` the rms of u/(V/2) − erf((y − y_split)/W) at the surface (dimensionless);
    ``midline_deficit`` the largest 1 − u(ly/2, z)/(V/2) over the heights."""

    width: float
    heights: np.ndarray
    widths: np.ndarray
    surface_velocity: np.ndarray
    fit_rms: float
    midline_deficit: float


def fit_zone_width(distance, u, half_speed):
    """W (d) of the least-squares fit u = half_speed·erf(distance/W), and the fit's rms
    residual in units of half_speed.

    Parameters
    ----------
    distance : numpy.ndarray
        y − y_split ≥ 0 at the nodes, d.
    u : numpy.ndarray
        u there, √(gd).
    half_speed : float
        V/2, √(gd).

    Returns
    -------
    width : float
        W, d (GRID_FLOOR times the node spacing for a step the grid does not resolve).
    rms : float
        Dimensionless.
    """
    ratio = u / half_speed
    misfit = lambda log_w: np.mean((ratio - erf(distance / np.exp(log_w))) ** 2)
    floor = GRID_FLOOR * distance[1]
    fit = minimize_scalar(misfit, bounds=(np.log(floor), np.log(10 * distance[-1])), method="bounded",
                          options={"xatol": 1e-10})
    if misfit(np.log(floor)) <= fit.fun:  # a step between two nodes: the misfit is flat below the grid
        return float(floor), float(np.sqrt(misfit(np.log(floor))))
    return float(np.exp(fit.x)), float(np.sqrt(fit.fun))


def zone_profile(distance, z, u, half_speed):
    """W(z) at every node height z > 0 and the surface numbers (:class:`ZoneProfile`).

    Parameters
    ----------
    distance : numpy.ndarray
        y − y_split at the n_y nodes, from 0 (the split) to ly/4 (the midline), d.
    z : numpy.ndarray
        The n_z node heights from the base 0 to the surface H, d.
    u : numpy.ndarray
        (n_z, n_y) nodal velocities, √(gd).
    half_speed : float
        V/2, √(gd).

    Returns
    -------
    ZoneProfile
    """
    fits = [fit_zone_width(distance, row, half_speed) for row in u[1:]]
    return ZoneProfile(width=fits[-1][0], heights=z[1:], widths=np.array([w for w, _ in fits]),
                       surface_velocity=u[-1], fit_rms=fits[-1][1],
                       midline_deficit=float(np.max(1.0 - u[1:, -1] / half_speed)))


@dataclass(frozen=True)
class SplitBottomField:
    """The steady field of a law in the split-bottom cell, on the half cell from a split
    line to the midline beside it.

    ``y`` (n_y,) node positions across the cell, d, from y_split = ly/4 to ly/2; ``z``
    (n_z,) node heights from the base (0) to the free surface (H), d; ``u`` (n_z, n_y) the
    velocity along x, √(gd), 0 on the split line and +V/2 on the base beside it; ``profile``
    the zone fit (:class:`ZoneProfile`): ``zone_width`` W at the surface, ``widths`` W(z);
    ``zone_inertial_number`` the largest I at mid-depth (the zone's, dimensionless);
    ``residual`` the solve's relative residual, ``iterations`` its Newton (and Picard)
    steps, ``resolution`` grid points per d, ``parameters`` the law's, the cell's and the
    numerics (the local law's ε).
    """

    y: np.ndarray
    z: np.ndarray
    u: np.ndarray
    profile: ZoneProfile
    zone_inertial_number: float
    residual: float
    iterations: int
    resolution: float
    parameters: dict

    @property
    def zone_width(self):
        """W at the surface, d."""
        return self.profile.width

    @property
    def u_surface(self):
        """u(y, H) at the nodes, √(gd)."""
        return self.profile.surface_velocity

    def velocity_at(self, y, z):
        """u at points (y, z) of the whole periodic cell (d), from the half cell by its
        symmetries: even about y = 0 and ly/2, odd about the splits ly/4 and 3ly/4;
        linear interpolation between nodes.

        Parameters
        ----------
        y, z : array_like
            Positions across the cell (any y: periodic in ly) and heights in [0, H], d.

        Returns
        -------
        numpy.ndarray
            u, √(gd).
        """
        ly = self.parameters["ly"]
        folded = np.abs((np.asarray(y, float) + ly / 2) % ly - ly / 2)  # in [0, ly/2]
        sign = np.where(folded >= ly / 4, 1.0, -1.0)
        inside = np.where(folded >= ly / 4, folded, ly / 2 - folded)
        interpolate = RegularGridInterpolator((self.z, self.y), self.u)
        points = np.stack(np.broadcast_arrays(np.asarray(z, float), np.clip(inside, self.y[0], self.y[-1])), -1)
        return sign * interpolate(points)

    def to_dict(self):
        """Plain-Python dict for JSON: the fields (``u`` as rows by height) and the zone fit
        as ``zone_width``, ``zone_heights``, ``zone_widths``, ``u_surface``, ``fit_rms``,
        ``midline_deficit``.

        Returns
        -------
        dict
        """
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "profile"}
        p = self.profile
        out.update(zone_width=p.width, zone_heights=p.heights, zone_widths=p.widths,
                   u_surface=p.surface_velocity, fit_rms=p.fit_rms, midline_deficit=p.midline_deficit)
        return to_jsonable(out)
