"""Continuum solvers for dense granular flows: local μ(I), the self-activated non-local
model of Pouliquen & Forterre (2009) and the nonlocal granular fluidity (NGF) of Kamrin &
Koval (2012), on homogeneous plane shear, the inclined plane and plane shear under gravity,
and (in 2D, rheo_model.antiplane) the linear split-bottom cell.
Every law registers itself by name in ``LAWS`` when its class is defined (rheo_model.law);
every geometry and its result type (rheo_model.geometries.__all__) are exported here.

Units: lengths in d, velocities in √(gd), shear rates in √(g/d), stresses in ρgd with
ρ = φρp the bulk density; I = γ̇/√(φP), μ = τ/P.
"""
from rheo_model.errors import ConvergenceError, GeometryNotDefined, ModelValidityError
from rheo_model import geometries
from rheo_model.geometries import *  # noqa: F401,F403  (every geometry and its result type)
from rheo_model.results import FlowProfile, StoppingHeight
from rheo_model.law import LAWS
from rheo_model.rheologies import LocalMuI, SelfActivated
from rheo_model.ngf import NGF  # after the two above: LAWS keeps local, nonlocal, ngf
from rheo_model.steady_flow import DEFAULT_RESOLUTION, solve

__all__ = [
    "ConvergenceError", "GeometryNotDefined", "ModelValidityError", *geometries.__all__,
    "FlowProfile", "StoppingHeight", "LAWS", "LocalMuI", "NGF", "SelfActivated", "DEFAULT_RESOLUTION", "solve",
]
