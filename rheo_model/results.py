"""Result objects: steady profiles with named fields and the numbers derived from them.

Units (project convention): z and lengths in d, u in √(gd), γ̇ in √(g/d), stresses in
ρgd (ρ = φρp), I = γ̇/√(φP) and μ = τ/P dimensionless.
"""
import math
from dataclasses import dataclass, fields
from typing import Optional

import numpy as np


def to_jsonable(obj, infinity_as_text=False):
    """Plain-Python copy of ``obj`` for JSON: numpy arrays and scalars converted, and NaN
    or ±inf (which JSON lacks) written as None, or with ``infinity_as_text`` ±inf as the
    strings "inf" / "-inf" (never) and only NaN as None (undefined).

    Parameters
    ----------
    obj : object
        Nested dicts, lists, tuples, numpy arrays and scalars.
    infinity_as_text : bool, optional
        Write ±inf as "inf" / "-inf" rather than None.

    Returns
    -------
    object
        The copy: dicts with str keys, lists for tuples and arrays, Python scalars.
    """
    convert = lambda v: to_jsonable(v, infinity_as_text)
    if isinstance(obj, dict):
        return {str(k): convert(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [convert(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return convert(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return ("inf" if obj > 0 else "-inf") if infinity_as_text and not math.isnan(obj) else None
    return obj


def nan_array(values):
    """The inverse for a list read back from JSON: a float array with None as NaN.

    Parameters
    ----------
    values : list
        Numbers and None.

    Returns
    -------
    numpy.ndarray
    """
    return np.array([np.nan if v is None else v for v in values], dtype=float)


@dataclass(frozen=True)
class FlowProfile:
    """A steady shear-flow profile on the cell centres of the solver's grid.

    ``z`` position (d): height above the rough base for an incline, depth below the plate
    for plane shear under gravity; ``u`` velocity along the flow (√(gd)), zero at the
    fixed boundary (the base, or the bottom of the bed); ``gamma_dot`` = |du/dz| (√(g/d));
    ``inertial_number`` I = γ̇/√(φP); ``mu`` the stress ratio τ/P; ``pressure`` P (ρgd).
    ``flowing`` is False for a state below the flow threshold: then u = γ̇ = 0 exactly.
    ``residual`` is the relative residual of the law's discretised steady equation at
    exit (max|γ̇ − G(γ̇)|/max γ̇ for eq. 3.8, max|F(g)| over the size of its terms for
    NGF; 0 for the local law and for no flow), ``iterations`` the solver's steps,
    ``resolution`` the grid points per d, ``parameters`` the rheology and geometry.
    """

    z: np.ndarray
    u: np.ndarray
    gamma_dot: np.ndarray
    inertial_number: np.ndarray
    mu: np.ndarray
    pressure: np.ndarray
    flowing: bool
    residual: float
    iterations: int
    resolution: float
    parameters: dict

    def to_dict(self):
        """Plain-Python dict (arrays as lists) for JSON output.

        Returns
        -------
        dict
            Every field by name, in the units above.
        """
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = value.tolist() if isinstance(value, np.ndarray) else value
        return out


@dataclass(frozen=True)
class InclineProfile(FlowProfile):
    """Steady uniform flow down a rough incline (layer 0 ≤ z ≤ h, base at z = 0).

    ``u_surface`` = u(h) and ``u_mean`` = (1/h)∫₀ʰ u dz in √(gd); ``froude`` =
    u_mean/√(h cosθ) (Fr = ū/√(gh cosθ) in dimensional form); ``shape_ratio`` =
    u(h/2)/u_surface: 1 − 2^{−3/2} ≈ 0.646 for a Bagnold profile, 1/2 for a linear one,
    below 1/2 for a concave one; None when not flowing (0/0: undefined, as ShearGravityProfile's
    band_width).
    """

    u_surface: float
    u_mean: float
    froude: float
    shape_ratio: Optional[float]


@dataclass(frozen=True)
class ShearGravityProfile(FlowProfile):
    """Plane shear under gravity: plate at depth z = 0, bed down to z = ``depth`` (d).

    ``u_plate`` = u(0) in √(gd); ``band_width`` δ (d), the depth where u = 0.1 u_plate;
    ``tail_length`` (d), the decay length ℓ of the creeping tail, from a least-squares
    fit ln u = const − z/ℓ over 1e-4 ≤ u/u_plate ≤ 1e-2 (the two decades below the
    band). Both are None when there is no flow, and ``tail_length`` is None when u falls
    to zero without a tail (local rheology).
    """

    u_plate: float
    band_width: Optional[float]
    tail_length: Optional[float]
    depth: float


@dataclass(frozen=True)
class HomogeneousShear:
    """Homogeneous plane shear at pressure ``pressure`` (ρgd) and stress ratio ``mu``:
    inertial number ``inertial_number``, shear rate ``gamma_dot`` (√(g/d)).

    Attributes
    ----------
    flowing : bool
        True when I > 0 (the stress ratio is above the law's μs).
    parameters : dict
        The rheology's and the geometry's parameters.
    """

    mu: float
    pressure: float
    inertial_number: float
    gamma_dot: float
    flowing: bool
    parameters: dict

    def to_dict(self):
        """Every field by name, for JSON output.

        Returns
        -------
        dict
        """
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class StoppingHeight:
    """hstop(θ) on an incline: ``theta`` (degrees), ``hstop`` the critical thickness (d)
    where the law's state at rest (for the self-activated model the zero-flow state of
    eq. 3.8) loses stability, ``hstop_minus_layer`` = max(hstop − 1, 0), the paper's
    fig. 5b convention (the glued layer not counted).
    ``inf`` means no flow at any thickness up to ``h_max``: either tanθ ≤ μs (no layer
    ever flows) or ``above_h_max`` (tanθ > μs, and hstop lies beyond the search).

    Attributes
    ----------
    resolution : float
        Grid points per d.
    h_max : float
        The bound of the search, in d: hstop is inf when no layer up to h_max flows, and
        never above h_max otherwise.
    parameters : dict
        The rheology's parameters.
    above_h_max : numpy.ndarray of bool
        Per angle: hstop is inf only because the search stopped at h_max (tanθ > μs).
    """

    theta: np.ndarray
    hstop: np.ndarray
    hstop_minus_layer: np.ndarray
    resolution: float
    h_max: float
    parameters: dict
    above_h_max: np.ndarray = None

    def to_dict(self):
        """Every field by name (arrays as lists), for JSON output.

        Returns
        -------
        dict
        """
        return {"theta": self.theta.tolist(), "hstop": self.hstop.tolist(),
                "hstop_minus_layer": self.hstop_minus_layer.tolist(),
                "resolution": self.resolution, "h_max": self.h_max, "parameters": self.parameters,
                "above_h_max": None if self.above_h_max is None else self.above_h_max.tolist()}
