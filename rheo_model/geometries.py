"""Geometries: each gives the stress field P(z), τ(z) (in ρgd) on its domain, what its two
ends are (``boundaries``), where the velocity is pinned, and the numbers derived from a
profile. They know nothing of the rheology beyond the stress ratio the rheology must accept.

A geometry whose flow is not a depth profile of the shared 1D solve (rheo_model.steady_flow)
has a method ``solve(rheology, resolution, rtol)`` of its own, which
:func:`rheo_model.solve` calls: homogeneous shear, the split-bottom cell's 2D field. Each
geometry and its result type are in ``__all__``, and so in rheo_model's.
"""
from dataclasses import dataclass, replace
from typing import Optional

import numpy as np

from rheo_model import units
from rheo_model.boundaries import FREE_SURFACE, PLATE, ROUGH_BASE
from rheo_model.results import HomogeneousShear, InclineProfile, ShearGravityProfile
from rheo_model.split_bottom import SplitBottomField
from rheo_model.units import PHI_UNITS

__all__ = ["HomogeneousShear", "InclinedPlane", "InclineProfile", "PlaneShear", "PlaneShearGravity",
           "ShearGravityProfile", "SplitBottomCell", "SplitBottomField"]


def _require(condition, message):
    if not condition:
        raise ValueError(message)


@dataclass(frozen=True)
class PlaneShear:
    """Homogeneous plane shear without gravity: pressure ``pressure`` (ρgd) and stress
    ratio ``mu`` = τ/P uniform (section 3b of the paper).

    Raises
    ------
    ValueError
        If ``pressure`` ≤ 0 or ``mu`` < 0.
    """

    pressure: float
    mu: float

    def __post_init__(self):
        _require(self.pressure > 0, f"pressure must be > 0 (in rho g d), got {self.pressure}")
        _require(self.mu >= 0, f"mu must be >= 0, got {self.mu}")

    def solve(self, rheology, resolution, rtol):
        """The homogeneous flow: I from the rheology's homogeneous law (eq. 3.9 or 2.1) at μ.

        Parameters
        ----------
        rheology : Law
        resolution, rtol : float
            Not used (no grid, no iteration).

        Returns
        -------
        HomogeneousShear
            I, γ̇ (√(g/d)) and ``flowing`` (I > 0).
        """
        inertial_number = float(rheology.inertial_number(self.mu))
        return HomogeneousShear(
            mu=self.mu, pressure=self.pressure, inertial_number=inertial_number,
            gamma_dot=units.shear_rate(inertial_number, self.pressure, rheology.phi),
            flowing=inertial_number > 0, parameters={**rheology.parameters(), **self.parameters()})

    def parameters(self):
        """The dict recorded with every result: ``geometry`` and the fields.

        Returns
        -------
        dict
        """
        return {"geometry": "plane_shear", "pressure": self.pressure, "mu": self.mu}


@dataclass(frozen=True)
class InclinedPlane:
    """Uniform layer of thickness ``h`` (d) on a rough plane inclined at ``theta`` degrees.

    Rough base at z = 0 ("the first row of particles"), free surface at z = h; eq. 2.2:
    P = φ̂ cosθ (h − z), τ = φ̂ sinθ (h − z) in ρgd, so τ/P = tanθ throughout. ``density``
    φ̂ = φ/φu is the layer's volume fraction over the stress unit's φu (units.PHI_UNITS; 1: the
    paper's convention; a DEM material's φ(I) otherwise). The integral of eq. 3.8 runs
    over the layer 0 ≤ z' ≤ h and u(0) = 0.

    Raises
    ------
    ValueError
        If ``theta`` is outside (0, 90) degrees, ``h`` ≤ 0 or ``density`` ≤ 0.
    """

    theta: float
    h: float
    density: float = 1.0

    result_type = InclineProfile
    boundaries = (ROUGH_BASE, FREE_SURFACE)
    """What the ends z = 0 and z = h are."""

    def __post_init__(self):
        _require(0 < self.theta < 90, f"theta must lie in (0, 90) degrees, got {self.theta}")
        _require(self.h > 0, f"h must be > 0 (in d), got {self.h}")
        _require(self.density > 0, f"density must be > 0 (phi / {PHI_UNITS:g}), got {self.density}")

    @property
    def length(self):
        """The domain's length: h, in d."""
        return self.h

    @property
    def max_stress_ratio(self):
        """Largest |τ|/P in the layer: tanθ."""
        return float(np.tan(np.radians(self.theta)))

    def stresses(self, z):
        """(P, τ) at heights z (ρgd), eq. 2.2.

        Parameters
        ----------
        z : numpy.ndarray
            Heights above the base, in d.

        Returns
        -------
        pressure, shear_stress : numpy.ndarray
            P and τ, in ρgd.
        """
        theta = np.radians(self.theta)
        pressure = self.density * np.cos(theta) * (self.h - z)
        return pressure, np.tan(theta) * pressure

    def velocity(self, grid, gamma_dot):
        """u(z) = ∫₀ᶻ γ̇ dz' (no slip on the base).

        Parameters
        ----------
        grid : Grid
            The cell-centred grid, lengths in d.
        gamma_dot : numpy.ndarray
            γ̇ at the cell centres, in √(g/d).

        Returns
        -------
        numpy.ndarray
            u at the cell centres, in √(gd).
        """
        return grid.integral_from_zero(gamma_dot)

    def derived(self, grid, u, gamma_dot):
        """The numbers :class:`~rheo_model.results.InclineProfile` adds to the profile.

        Parameters
        ----------
        grid : Grid
            The cell-centred grid, lengths in d.
        u : numpy.ndarray
            u at the cell centres, in √(gd).
        gamma_dot : numpy.ndarray
            γ̇ at the cell centres, in √(g/d).

        Returns
        -------
        dict
            ``u_surface`` and ``u_mean`` (√(gd)), ``froude`` and ``shape_ratio``
            (dimensionless; None for a layer at rest), as defined there.
        """
        u_surface = float(grid.dz * gamma_dot.sum())
        u_mean = float(grid.dz * u.sum() / self.h)
        shape = float(np.interp(self.h / 2, grid.z, u) / u_surface) if u_surface > 0 else None  # 0/0 at rest
        return {"u_surface": u_surface, "u_mean": u_mean,
                "froude": u_mean / np.sqrt(self.h * np.cos(np.radians(self.theta))),
                "shape_ratio": shape}

    def parameters(self):
        """The dict recorded with every result: ``geometry`` and the fields.

        Returns
        -------
        dict
        """
        return {"geometry": "incline", "theta": self.theta, "h": self.h, "density": self.density}


def decay_length(z, u, lower, upper):
    """ℓ (d) of a least-squares fit ln u = a − z/ℓ over the points with lower ≤ u ≤ upper,
    or None with fewer than 3 such points.

    Parameters
    ----------
    z : numpy.ndarray
        Positions, in d.
    u : numpy.ndarray
        Positive values at ``z`` (any unit: velocities, or u/u_plate).
    lower, upper : float
        The fitting window, in u's unit.

    Returns
    -------
    float or None
        ℓ, in d.
    """
    window = (u >= lower) & (u <= upper)
    if window.sum() < 3:
        return None
    return float(-1 / np.polyfit(z[window], np.log(u[window]), 1)[0])


TAIL_WINDOW = (1e-4, 1e-2)
"""u/u_plate range over which the creeping tail's decay length is fitted."""


@dataclass(frozen=True)
class PlaneShearGravity:
    """Plane shear under gravity (eq. 2.6): a rough plate at depth z = 0 under pressure
    ``p0`` (ρgd) and shear stress τ0 = ``mu0``·p0 over a bed; z is the depth below the
    plate, P = p0 + φ̂ z, τ = τ0. ``depth`` (d) is the bed's depth; None lets the solver
    deepen the bed until the answer no longer depends on it. u = 0 at the bottom.
    ``density`` φ̂ = φ/φu: the bed's volume fraction over the stress unit's φu (units.PHI_UNITS).

    Raises
    ------
    ValueError
        If ``p0`` ≤ 0, ``mu0`` < 0, ``depth`` ≤ 0 or ``density`` ≤ 0.
    """

    p0: float
    mu0: float
    depth: Optional[float] = None
    density: float = 1.0

    result_type = ShearGravityProfile
    boundaries = (PLATE, ROUGH_BASE)
    """What the ends z = 0 (the plate) and z = depth (the bed's bottom, at rest) are."""

    def __post_init__(self):
        _require(self.p0 > 0, f"p0 must be > 0 (confining pressure in rho g d), got {self.p0}")
        _require(self.mu0 >= 0, f"mu0 = tau0/p0 must be >= 0, got {self.mu0}")
        _require(self.depth is None or self.depth > 0, f"depth must be > 0 (in d), got {self.depth}")
        _require(self.density > 0, f"density must be > 0 (phi / {PHI_UNITS:g}), got {self.density}")

    @property
    def length(self):
        """The domain's length: ``depth``, in d, or None for a semi-infinite bed."""
        return self.depth

    @property
    def max_stress_ratio(self):
        """Largest |τ|/P in the bed: μ0, at the plate."""
        return self.mu0

    def initial_depth(self, mu_s):
        """A first bed depth (d): twice the depth where τ0/P has fallen to μs, at least 10 d.

        Parameters
        ----------
        mu_s : float
            The law's static friction, dimensionless.

        Returns
        -------
        float
            The depth, in d.
        """
        return max(10.0, 2.0 * (self.mu0 * self.p0 / mu_s - self.p0) / self.density)

    def with_depth(self, depth):
        """The same geometry over a bed of ``depth`` (d).

        Parameters
        ----------
        depth : float
            The bed's depth, in d.

        Returns
        -------
        PlaneShearGravity
        """
        return replace(self, depth=depth)

    def stresses(self, z):
        """(P, τ) at depths z (ρgd), eq. 2.6 with z downward from the plate.

        Parameters
        ----------
        z : numpy.ndarray
            Depths below the plate, in d.

        Returns
        -------
        pressure, shear_stress : numpy.ndarray
            P and τ, in ρgd.
        """
        pressure = self.p0 + self.density * z
        return pressure, np.full_like(pressure, self.mu0 * self.p0)

    def velocity(self, grid, gamma_dot):
        """u(z) = ∫_z^depth γ̇ dz' (the bottom of the bed at rest).

        Parameters
        ----------
        grid : Grid
            The cell-centred grid, lengths in d.
        gamma_dot : numpy.ndarray
            γ̇ at the cell centres, in √(g/d).

        Returns
        -------
        numpy.ndarray
            u at the cell centres, in √(gd).
        """
        return grid.integral_to_end(gamma_dot)

    def derived(self, grid, u, gamma_dot):
        """The numbers :class:`~rheo_model.results.ShearGravityProfile` adds to the profile.

        Parameters
        ----------
        grid : Grid
            The cell-centred grid, lengths in d.
        u : numpy.ndarray
            u at the cell centres, in √(gd).
        gamma_dot : numpy.ndarray
            γ̇ at the cell centres, in √(g/d).

        Returns
        -------
        dict
            ``u_plate`` (√(gd)), ``band_width`` and ``tail_length`` (d, or None), as
            defined there, and ``depth``, the grid's length (d).
        """
        u_plate = float(grid.dz * gamma_dot.sum())
        band_width = tail_length = None
        if u_plate > 0:
            z_edges = np.concatenate([[0.0], grid.z])
            ratio = np.concatenate([[1.0], u / u_plate])
            band_width = float(np.interp(-0.1, -ratio, z_edges))
            if np.all(u > 0):  # u reaching 0 exactly: no creeping tail
                tail_length = decay_length(z_edges, ratio, *TAIL_WINDOW)
        return {"u_plate": u_plate, "band_width": band_width, "tail_length": tail_length,
                "depth": grid.length}

    def parameters(self):
        """The dict recorded with every result: ``geometry`` and the fields.

        Returns
        -------
        dict
        """
        return {"geometry": "shear_gravity", "p0": self.p0, "mu0": self.mu0, "depth": self.depth,
                "density": self.density}


@dataclass(frozen=True)
class SplitBottomCell:
    """The linear split-bottom cell (dem_inputs/in.split_bottom): a layer of depth ``H`` (d)
    on a rough base, periodic in x (the shear direction) and in y with period ``ly`` (d); the
    base moves at +``V``/2 (√(gd)) along x for ly/4 < y < 3ly/4 and at −V/2 elsewhere (splits
    at y = ly/4 and 3ly/4), gravity along −z, free surface at z = H. Anti-plane flow u_x(y, z)
    with P = φ̂ (H − z) (ρgd, lithostatic; ``density`` φ̂ = φ/φu as for InclinedPlane).

    u is odd about each split line and even about the midlines y = 0 and ly/2, so the solver
    (rheo_model.antiplane) works on the half cell ly/4 ≤ y ≤ ly/2 with u = 0 on the split line
    and ∂u/∂y = 0 on the midline.

    Raises
    ------
    ValueError
        If ``H`` ≤ 0, ``ly`` ≤ 0, ``V`` ≤ 0 or ``density`` ≤ 0.
    """

    H: float
    ly: float = 32.0
    V: float = 0.04
    density: float = 1.0

    result_type = SplitBottomField
    boundaries = (ROUGH_BASE, FREE_SURFACE)
    """What z = 0 and z = H are (the sides are symmetry lines of the periodic cell)."""

    def __post_init__(self):
        _require(self.H > 0, f"H must be > 0 (the layer depth, in d), got {self.H}")
        _require(self.ly > 0, f"ly must be > 0 (the cell's period across the splits, in d), got {self.ly}")
        _require(self.V > 0, f"V must be > 0 (the halves' relative speed, in sqrt(g d)), got {self.V}")
        _require(self.density > 0, f"density must be > 0 (phi / {PHI_UNITS:g}), got {self.density}")

    def solve(self, rheology, resolution, rtol):
        """The steady field u_x(y, z): :func:`rheo_model.antiplane.solve_split_bottom` (its
        default regularisation), which raises what it says.

        Parameters
        ----------
        rheology : Law
        resolution : float
            Grid points per d.
        rtol : float
            Relative residual of the solve.

        Returns
        -------
        SplitBottomField
        """
        from rheo_model.antiplane import solve_split_bottom  # with the laws, whose order rheo_model's import sets

        return solve_split_bottom(self, rheology, resolution, rtol)

    def parameters(self):
        """The dict recorded with every result: ``geometry`` and the fields.

        Returns
        -------
        dict
        """
        return {"geometry": "split_bottom", "H": self.H, "ly": self.ly, "V": self.V, "density": self.density}
