"""Continuum solvers for dense granular flows: local μ(I), the self-activated non-local
model of Pouliquen & Forterre (2009) and the nonlocal granular fluidity (NGF) of Kamrin &
Koval (2012), on homogeneous plane shear, the inclined plane and plane shear under gravity,
and (in 2D, rheo_model.antiplane) the linear split-bottom cell.
Every law registers itself by name in ``LAWS`` when its class is defined (rheo_model.law).

Units: lengths in d, velocities in √(gd), shear rates in √(g/d), stresses in ρgd with
ρ = φρp the bulk density; I = γ̇/√(φP), μ = τ/P.
"""
from rheo_model.errors import ConvergenceError, ModelValidityError
from rheo_model.geometries import InclinedPlane, PlaneShear, PlaneShearGravity, SplitBottomCell
from rheo_model.results import (FlowProfile, HomogeneousShear, InclineProfile, ShearGravityProfile,
                                StoppingHeight)
from rheo_model.law import LAWS
from rheo_model.rheologies import LocalMuI, SelfActivated
from rheo_model.ngf import NGF  # after the two above: LAWS keeps local, nonlocal, ngf
from rheo_model.steady_flow import DEFAULT_RESOLUTION, solve
from rheo_model.antiplane import GeometryNotDefined
from rheo_model.split_bottom import SplitBottomField

__all__ = [
    "ConvergenceError", "GeometryNotDefined", "ModelValidityError", "InclinedPlane", "PlaneShear",
    "PlaneShearGravity", "SplitBottomCell", "SplitBottomField",
    "FlowProfile", "HomogeneousShear", "InclineProfile", "ShearGravityProfile", "StoppingHeight",
    "LAWS", "LocalMuI", "NGF", "SelfActivated", "DEFAULT_RESOLUTION", "solve",
]
