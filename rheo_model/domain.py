"""A geometry as a rheology sees it: the grid, the stresses on it and what its ends are;
and the search for a bed deep enough that a semi-infinite geometry's answer no longer
depends on where it is cut.

Both the steady solve (:mod:`rheo_model.steady_flow`) and the flow thresholds
(:mod:`rheo_model.thresholds`) build on this module, and neither imports the other's
internals.
"""
from dataclasses import dataclass

import numpy as np

from rheo_model.grid import Grid
from rheo_model.rheologies import check_stress_ratio

DEFAULT_RESOLUTION = 8.0
"""Grid points per d. tests/test_solver_convergence.py shows the error of u_surface falls
as dz^1.5 (the √(h − z) surface behaviour of γ̇) and is ~0.1 % at 8 points per d."""

DEPTH_TOLERANCE = 1e-9
"""A semi-infinite bed is deep enough when γ̇ (or the unstable mode) at its bottom is
below this fraction of its maximum; the bed is deepened by half until it is."""

MAX_DEPTH = 400.0
"""Deepest bed (d) the solver will try before giving up."""


@dataclass(frozen=True)
class Domain:
    """A finite geometry on a grid: cell centres ``grid.z`` (d), ``pressure`` P and
    ``shear_stress`` τ there (ρgd), ``face_pressure`` P on the n + 1 cell faces
    z = 0, dz, …, L (it vanishes on a free surface), ``boundaries`` (what the ends z = 0
    and z = L are: ROUGH_BASE, PLATE or FREE_SURFACE of :mod:`rheo_model.boundaries`),
    and ``max_stress_ratio``, the geometry's sup |τ|/P (reached on a boundary, not
    necessarily at a cell centre)."""

    grid: Grid
    pressure: np.ndarray
    shear_stress: np.ndarray
    face_pressure: np.ndarray
    boundaries: tuple
    max_stress_ratio: float

    @property
    def stress_ratio(self):
        """μ = |τ|/P at the cell centres."""
        return np.abs(self.shear_stress) / self.pressure


def discretise(geometry, rheology, resolution):
    """The :class:`Domain` of a finite geometry, after checking that max |τ|/P is within
    the rheology's range (ModelValidityError otherwise).

    Parameters
    ----------
    geometry : InclinedPlane or PlaneShearGravity
        A finite geometry (``length`` in d, not None).
    rheology : Law
        The law whose ``stress_ratio_limit`` the geometry must respect.
    resolution : float
        Grid points per d.

    Returns
    -------
    Domain

    Raises
    ------
    ModelValidityError
        If the geometry's max |τ|/P reaches the law's ``stress_ratio_limit``.
    ValueError
        If ``resolution`` is below ``grid.MIN_RESOLUTION``.
    """
    check_stress_ratio(rheology, geometry.max_stress_ratio)
    grid = Grid.with_resolution(geometry.length, resolution)
    pressure, shear_stress = geometry.stresses(grid.z)
    face_pressure = geometry.stresses(grid.dz * np.arange(grid.n + 1))[0]
    return Domain(grid, pressure, shear_stress, face_pressure, geometry.boundaries,
                  geometry.max_stress_ratio)


def on_deep_enough_bed(geometry, mu_s, evaluate):
    """``evaluate(geometry)`` → (result, mode) on a finite geometry; for a semi-infinite
    one (length None) the bed is deepened until the mode has decayed at its bottom
    (DEPTH_TOLERANCE). Returns the result. A bed without shear stress (max |τ|/P = 0) is at
    rest under every law whatever its depth: it is evaluated on the first depth only.

    Parameters
    ----------
    geometry : InclinedPlane or PlaneShearGravity
        The geometry; ``length`` None for a semi-infinite bed.
    mu_s : float
        The law's static friction (dimensionless), for the bed's first depth.
    evaluate : callable
        ``evaluate(finite_geometry)`` → (result, mode), ``mode`` a non-negative array at
        the cell centres whose last entry is at the bed's bottom.

    Returns
    -------
    object
        The result of ``evaluate`` on the geometry, or on the first deep-enough bed (the
        depth grows by a factor 1.5 from ``geometry.initial_depth(mu_s)``).

    Raises
    ------
    RuntimeError
        If no bed up to ``MAX_DEPTH`` (d) is deep enough.
    """
    if geometry.length is not None:
        return evaluate(geometry)[0]
    depth = geometry.initial_depth(mu_s)
    if geometry.max_stress_ratio == 0:
        return evaluate(geometry.with_depth(depth))[0]
    while depth <= MAX_DEPTH:
        result, mode = evaluate(geometry.with_depth(depth))
        if mode[-1] <= DEPTH_TOLERANCE * mode.max():
            return result
        depth *= 1.5
    raise RuntimeError(f"the bed would need to be deeper than {MAX_DEPTH} d for the answer not to "
                       f"depend on its depth ({geometry}); lower resolution or mu0, or raise MAX_DEPTH")
