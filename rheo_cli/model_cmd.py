"""`rheo model …` and `rheo figures`: the continuum model from the command line."""
import numpy as np

from rheo_cli.output import emit
from rheo_model import (DEFAULT_RESOLUTION, InclinedPlane, LocalMuI, PlaneShearGravity,
                        SelfActivated, solve)
from rheo_model.thresholds import critical_friction, stopping_height

PROFILE_KEYS = {
    "incline": ["z", "u", "gamma_dot", "inertial_number", "mu", "pressure", "u_surface", "u_mean",
                "froude", "shape_ratio", "flowing", "residual", "iterations", "resolution", "parameters"],
    "shear-gravity": ["z", "u", "gamma_dot", "inertial_number", "mu", "pressure", "u_plate",
                      "band_width", "tail_length", "depth", "flowing", "residual", "iterations",
                      "resolution", "parameters"],
}


def rheology_from(args):
    """The rheology the options describe; unset options keep the paper's defaults."""
    given = {name: getattr(args, name) for name in ("mu2", "i0", "phi") if getattr(args, name) is not None}
    if args.rheology == "local":
        if args.mu_s is not None:
            given["mu_s"] = args.mu_s
        return LocalMuI(**given)
    if args.alpha is not None:
        given["alpha"] = args.alpha
    return SelfActivated(**given)


def _rheology_options(parser):
    group = parser.add_argument_group("rheology (defaults: the paper's mu2=0.62, I0=0.26, alpha=3.3, phi=0.6)")
    group.add_argument("--rheology", choices=["nonlocal", "local"], default="nonlocal")
    group.add_argument("--mu2", type=float, help="limiting (microscopic) friction coefficient")
    group.add_argument("--i0", type=float, help="inertial-number scale I0")
    group.add_argument("--alpha", type=float, help="spatial extent of the stress fluctuations (nonlocal)")
    group.add_argument("--phi", type=float, help="volume fraction converting stresses in rho g d to I")
    group.add_argument("--mu-s", dest="mu_s", type=float, help="static friction (local rheology only)")
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def _grid_option(parser):
    parser.add_argument("--resolution", type=float, default=DEFAULT_RESOLUTION,
                        help=f"grid points per grain diameter (default {DEFAULT_RESOLUTION:g})")


def cmd_mu_s(args):
    emit({"mu_s": rheology_from(args).mu_s}, args.json)


def cmd_friction(args):
    rheology = rheology_from(args)
    emit({"I": args.I, "mu": np.atleast_1d(rheology.friction(args.I)).tolist()}, args.json)


def cmd_hstop(args):
    result = stopping_height(args.theta, rheology_from(args), args.resolution, args.h_max)
    emit(result.to_dict(), args.json)


def cmd_incline(args):
    flow = solve(InclinedPlane(args.theta, args.h), rheology_from(args), args.resolution)
    _emit_profile(flow, "incline", args.json)


def cmd_shear_gravity(args):
    flow = solve(PlaneShearGravity(args.p0, args.mu0, args.depth), rheology_from(args), args.resolution)
    _emit_profile(flow, "shear-gravity", args.json)


def cmd_critical_friction(args):
    rheology = rheology_from(args)
    emit({"p0": args.p0, "mu0_c": [critical_friction(p, rheology, args.resolution) for p in args.p0]},
         args.json)


def _emit_profile(flow, kind, as_json):
    data = flow.to_dict()
    emit({key: data[key] for key in PROFILE_KEYS[kind]}, as_json)


def cmd_figures(args):
    from rheo_model.paper_figures import make_all  # matplotlib only when drawing

    rheology = rheology_from(args)
    if not isinstance(rheology, SelfActivated):
        raise ValueError("figures compare the non-local model with the local law: "
                         "give non-local parameters (--rheology nonlocal)")
    written = make_all(args.out, rheology, resolution=args.resolution)
    emit({"out": str(args.out), "files": [str(p) for p in written]}, args.json,
         summary=lambda r: "\n".join(["wrote:"] + r["files"]))


def register(commands):
    model = commands.add_parser("model", help="continuum model predictions (local and non-local)")
    sub = model.add_subparsers(dest="model_command", required=True, metavar="QUANTITY")

    p = sub.add_parser("mu-s", help="static friction mu_s (root of eq. 3.9 at I = 0)")
    _rheology_options(p)
    p.set_defaults(func=cmd_mu_s)

    p = sub.add_parser("friction", help="homogeneous friction law mu(I) (eq. 3.9)")
    p.add_argument("--I", type=float, nargs="+", required=True, help="inertial numbers")
    _rheology_options(p)
    p.set_defaults(func=cmd_friction)

    p = sub.add_parser("hstop", help="stopping height hstop(theta) on an incline, in d")
    p.add_argument("--theta", type=float, nargs="+", required=True, help="inclinations in degrees")
    p.add_argument("--h-max", type=float, default=200.0, help="thickest layer searched, in d")
    _rheology_options(p)
    _grid_option(p)
    p.set_defaults(func=cmd_hstop)

    p = sub.add_parser("incline", help="steady profile down a rough incline")
    p.add_argument("--theta", type=float, required=True, help="inclination in degrees")
    p.add_argument("--h", type=float, required=True, help="layer thickness in d")
    _rheology_options(p)
    _grid_option(p)
    p.set_defaults(func=cmd_incline)

    p = sub.add_parser("shear-gravity", help="plane shear under gravity below a plate")
    p.add_argument("--p0", type=float, required=True, help="plate pressure in rho g d")
    p.add_argument("--mu0", type=float, required=True, help="applied tau0/P0 at the plate")
    p.add_argument("--depth", type=float, help="bed depth in d (default: deep enough not to matter)")
    _rheology_options(p)
    _grid_option(p)
    p.set_defaults(func=cmd_shear_gravity)

    p = sub.add_parser("critical-friction", help="threshold tau0/P0 for the plate to move (fig. 8b)")
    p.add_argument("--p0", type=float, nargs="+", required=True, help="plate pressures in rho g d")
    _rheology_options(p)
    _grid_option(p)
    p.set_defaults(func=cmd_critical_friction)

    p = commands.add_parser("figures", help="redraw the paper's figures 4-8 from the model")
    p.add_argument("--out", default="figures", help="output folder for data (JSON) and PNGs")
    _rheology_options(p)
    _grid_option(p)
    p.set_defaults(func=cmd_figures)
