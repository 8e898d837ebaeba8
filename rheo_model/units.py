"""The project's units and the conversions between them, in one place.

Lengths are in grain diameters d, velocities in √(gd), times in √(d/g), shear rates in
√(g/d), and stresses in ρgd with ρ = φu ρp the bulk density of the stress unit
(φu = ``PHI_UNITS`` = 0.6, a convention, not the flow's own φ). The inertial number is then
I = γ̇ d / √(P/ρp) = γ̇ / √(φu P).

The DEM runs use LAMMPS ``units lj`` with d = 1, g = 1 and grain density ρp = ``RHO_P``
= 6/π, so that a grain of diameter 1 has mass 1; a LAMMPS stress s (m g/d²) is
s / (φu ρp) in ρgd. The decks compute the same conversions in LAMMPS syntax (``phi``,
``6/PI``: dem_inputs/in.simple_shear), for a user who runs them with a bare ``lmp``.
"""
import math

import numpy as np

PHI_UNITS = 0.6
"""φu: the volume fraction of the stress unit, ρ = φu ρp."""

RHO_P = 6 / math.pi
"""ρp: the grain density in LAMMPS lj units (d = 1, a grain of diameter 1 has mass 1)."""

LAMMPS_UNITS = "lj: d=1, g=1, rho_p=6/pi, m=1"
"""How the LAMMPS runs are set up, as their provenance records it."""


def shear_rate(inertial_number, pressure, phi=PHI_UNITS):
    """γ̇ = I √(φ P), in √(g/d), of inertial number I at pressure P in ρgd (ρ = φ ρp).

    Parameters
    ----------
    inertial_number : float or array_like
        I, dimensionless.
    pressure : float or array_like
        P, in ρgd.
    phi : float, optional
        Volume fraction φ of the stress unit ρgd (ρ = φ ρp); default ``PHI_UNITS``.

    Returns
    -------
    float or numpy.ndarray
        γ̇, in √(g/d).
    """
    return inertial_number * np.sqrt(phi * pressure)


def inertial_number(shear_rate, pressure, phi=PHI_UNITS):
    """I = |γ̇| / √(φ P) of a shear rate in √(g/d) at pressure P in ρgd (ρ = φ ρp).

    Parameters
    ----------
    shear_rate : float or array_like
        γ̇, in √(g/d).
    pressure : float or array_like
        P, in ρgd.
    phi : float, optional
        Volume fraction φ of the stress unit ρgd (ρ = φ ρp); default ``PHI_UNITS``.

    Returns
    -------
    float or numpy.ndarray
        I, dimensionless.
    """
    return np.abs(shear_rate) / np.sqrt(phi * pressure)


def from_lammps_stress(stress, phi=PHI_UNITS):
    """A LAMMPS lj stress (m g/d²) in ρgd, ρ = φ ρp.

    Parameters
    ----------
    stress : float or array_like
        The stress in LAMMPS lj units, m g/d².
    phi : float, optional
        Volume fraction φ of the stress unit ρgd (ρ = φ ρp); default ``PHI_UNITS``.

    Returns
    -------
    float or numpy.ndarray
        The stress in ρgd.
    """
    return stress / (phi * RHO_P)


def to_lammps_stress(stress, phi=PHI_UNITS):
    """A stress in ρgd (ρ = φ ρp) as a LAMMPS lj stress, m g/d².

    Parameters
    ----------
    stress : float or array_like
        The stress in ρgd.
    phi : float, optional
        Volume fraction φ of the stress unit ρgd (ρ = φ ρp); default ``PHI_UNITS``.

    Returns
    -------
    float or numpy.ndarray
        The stress in LAMMPS lj units, m g/d².
    """
    return stress * phi * RHO_P
