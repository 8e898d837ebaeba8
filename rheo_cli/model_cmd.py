"""`rheo model …` and `rheo figures`: the continuum model from the command line.

The rheology options are built from the registry ``rheo_model.law.LAWS``
(rheo_cli.model_options): each parameter a registered law declares becomes an option,
each law keeps its own defaults, and an option of another law is refused. A continuum
geometry may bring its own command in a module of rheo_cli.model_commands (split-bottom).

Every number is checked here before the model sees it (finite, in range, the option
named): the library's own checks name its variables (|tau|/P, MAX_DEPTH), not the
options, and some bad values (inf, NaN, a grid too large for memory) reach numpy or
LAPACK before any check.
"""
import sys
import math
from pathlib import Path

import numpy as np

from rheo_cli import model_commands
from rheo_cli.model_options import grid_option, rheology_from, rheology_options
from rheo_cli.output import BadInput, check_folder, check_number, emit
from rheo_model import InclinedPlane, PlaneShearGravity, SelfActivated, solve
from rheo_model.domain import MAX_DEPTH
from rheo_model.grid import MIN_RESOLUTION
from rheo_model.law import LAWS
from rheo_model.thresholds import H_MIN, critical_friction, stopping_height

MAX_CELLS = 6400
"""Largest grid the CLI solves on (length x resolution): the self-activated kernel is a
dense n x n matrix, measured 0.3 GB and 13 s for n = 3200 (h = 400 d at 8 points per d);
6400 cells take ~1.3 GB. It also caps a semi-infinite bed, which may be deepened to the
solver's MAX_DEPTH (400 d): --resolution <= 16 there."""
MAX_INERTIAL_NUMBER = 100.0
"""Largest I for `rheo model friction`: two decades beyond the dense regime (I < ~1),
where every law here is at its I -> inf limit (eq. 3.9 cannot be inverted beyond
I ~ 1e7 in double precision)."""

PROFILE_KEYS = {
    "incline": ["z", "u", "gamma_dot", "inertial_number", "mu", "pressure", "u_surface", "u_mean",
                "froude", "shape_ratio", "flowing", "residual", "iterations", "resolution", "parameters"],
    "shear-gravity": ["z", "u", "gamma_dot", "inertial_number", "mu", "pressure", "u_plate",
                      "band_width", "tail_length", "depth", "flowing", "residual", "iterations",
                      "resolution", "parameters"],
}


def check_grid(args, length, what, rule):
    """--resolution finite and >= MIN_RESOLUTION, and `length` (d) x resolution within
    MAX_CELLS; `what` says what sets the length, `rule` what must then hold.

    Parameters
    ----------
    args : argparse.Namespace
        With ``resolution`` (grid points per d).
    length : float
        The length to be gridded, d.
    what, rule : str
        For the message.

    Raises
    ------
    BadInput
        For a resolution below MIN_RESOLUTION or not finite.
    ValueError
        For more than MAX_CELLS cells.
    """
    check_number("--resolution", args.resolution, MIN_RESOLUTION, low_closed=True,
                 unit="points per d (the kernel of eq. 3.8 needs 4)")
    cells = length * args.resolution
    if cells > MAX_CELLS:
        raise ValueError(f"{what} at --resolution {args.resolution:g} needs {cells:.4g} grid "
                         f"cells, more than the {MAX_CELLS} this command solves on (memory "
                         f"grows as their square): {rule} must stay <= {MAX_CELLS}")


def check_theta(flag, theta, rheology):
    """Inclinations in (0, 90) degrees with tan(theta) below the law's stress-ratio limit.

    Parameters
    ----------
    flag : str
        The option, for the message.
    theta : float or list of float
        Inclinations, degrees.
    rheology : rheo_model.law.Law

    Raises
    ------
    BadInput
        For an angle outside (0, 90) degrees.
    ValueError
        For tan(theta) at or above the law's ``stress_ratio_limit``.
    """
    check_number(flag, theta, 0.0, 90.0, unit="degrees")
    limit = rheology.stress_ratio_limit
    for t in np.atleast_1d(theta):
        if math.tan(math.radians(t)) >= limit:
            raise ValueError(
                f"{flag} = {t:g} is outside the allowed range for --rheology {rheology.name}: "
                f"tan(theta) must stay below mu2 = {limit:g} (no steady flow beyond), "
                f"theta < {math.degrees(math.atan(limit)):.4g} degrees")


def check_mu0(mu0, rheology):
    """--mu0 = tau0/P0 >= 0 and below the law's stress-ratio limit.

    Parameters
    ----------
    mu0 : float
        The plate's stress ratio, dimensionless.
    rheology : rheo_model.law.Law

    Raises
    ------
    BadInput
        For a negative or non-finite value.
    ValueError
        For a value at or above the law's ``stress_ratio_limit``.
    """
    check_number("--mu0", mu0, 0.0, low_closed=True, unit="(tau0/P0)")
    limit = rheology.stress_ratio_limit
    if mu0 >= limit:
        raise ValueError(f"--mu0 = {mu0:g} is outside the allowed range for --rheology "
                         f"{rheology.name}: tau0/P0 must stay below mu2 = {limit:g} (no steady "
                         "state beyond)")


def homogeneous_rheology_from(args, what):
    """`rheology_from`, refusing the given options that do not enter the law's homogeneous
    μ(I) (Law.HOMOGENEOUS: NGF's --bc and every law's --phi act on flows in space only), so
    that `what` (mu-s, friction) never silently ignores one.

    Raises
    ------
    BadInput
    """
    rheology = rheology_from(args)  # another law's option, or a value out of range, first
    law = LAWS[args.rheology]
    idle = [p.flag for p in law.PARAMETERS if p.name not in law.HOMOGENEOUS and getattr(args, p.name) is not None]
    if idle:
        uses = " ".join(p.flag for p in law.PARAMETERS if p.name in law.HOMOGENEOUS)
        raise BadInput(f"{', '.join(idle)} {'does' if len(idle) == 1 else 'do'} not change {what} (of "
                       f"--rheology {law.name}'s homogeneous mu(I), set by {uses}): drop "
                       f"{'it' if len(idle) == 1 else 'them'}")
    return rheology


def cmd_mu_s(args):
    """`rheo model mu-s`: the law's static friction.
    """
    emit({"mu_s": homogeneous_rheology_from(args, "mu_s").mu_s}, args.json)


def cmd_friction(args):
    """`rheo model friction`: μ(I) at the given inertial numbers.
    """
    check_number("--I", args.I, 0.0, MAX_INERTIAL_NUMBER, low_closed=True, high_closed=True,
                 unit="(inertial number)")
    rheology = homogeneous_rheology_from(args, "mu(I)")
    emit({"I": args.I, "mu": np.atleast_1d(rheology.friction(args.I)).tolist()}, args.json)


def cmd_hstop(args):
    """`rheo model hstop`: the stopping height hstop(θ), d.
    """
    rheology = rheology_from(args)
    check_theta("--theta", args.theta, rheology)
    check_number("--h-max", args.h_max, H_MIN, unit=f"d (the thinnest layer tried is {H_MIN:g} d)")
    check_grid(args, args.h_max, f"--h-max {args.h_max:g} (layers up to h_max are tried)",
               "--h-max x --resolution")
    result = stopping_height(args.theta, rheology, args.resolution, args.h_max)
    if result.above_h_max.any():  # an inf that would read as "never flows"
        angles = ", ".join(f"{t:g}" for t in result.theta[result.above_h_max])
        raise BadInput(f"--h-max {args.h_max:g}: hstop at {angles} deg lies above it (no layer up to "
                       f"{args.h_max:g} d flows there, though tan(theta) > mu_s = {rheology.mu_s:.4g}): "
                       f"raise --h-max")
    emit(result.to_dict(), args.json)


def cmd_incline(args):
    """`rheo model incline`: the steady profile of a layer down a rough incline.
    """
    rheology = rheology_from(args)
    check_theta("--theta", args.theta, rheology)
    check_number("--h", args.h, 0.0, unit="d")
    check_grid(args, args.h, f"--h {args.h:g} d", "--h x --resolution")
    flow = solve(InclinedPlane(args.theta, args.h), rheology, args.resolution)
    _emit_profile(flow, "incline", args.json)


def check_bed(args, rheology, p0, mu0):
    """A plate at pressure p0 with tau0/P0 = mu0 over --depth, or over a semi-infinite bed
    that must fit in the solver's MAX_DEPTH.

    Parameters
    ----------
    args : argparse.Namespace
        With ``depth`` (d, or None) and ``resolution``.
    rheology : rheo_model.law.Law
    p0 : float
        The plate's pressure, rho g d.
    mu0 : float
        tau0/P0, dimensionless.

    Raises
    ------
    BadInput
        For p0, --depth or --resolution out of range.
    ValueError
        For too many grid cells, or a semi-infinite bed whose sheared layer reaches below
        MAX_DEPTH.
    """
    check_number("--p0", p0, 0.0, unit="rho g d")
    if args.depth is not None:
        check_number("--depth", args.depth, 0.0, unit="d")
        check_grid(args, args.depth, f"--depth {args.depth:g} d", "--depth x --resolution")
        return
    check_grid(args, MAX_DEPTH, f"a bed without --depth (deepened up to {MAX_DEPTH:g} d)",
               f"{MAX_DEPTH:g} x --resolution")
    first = PlaneShearGravity(p0, mu0).initial_depth(rheology.mu_s)
    if first > MAX_DEPTH:
        most = MAX_DEPTH / (2 * (mu0 / rheology.mu_s - 1))
        raise ValueError(
            f"--p0 = {p0:g} is outside the allowed range for --mu0 {mu0:g}: the sheared layer "
            f"reaches p0 (mu0/mu_s - 1) = {first / 2:.4g} d below the plate, and the deepest bed "
            f"solved is {MAX_DEPTH:g} d: --p0 must stay below {most:.4g} rho g d here (or give "
            "a finite --depth)")


def _deep_bed(call, what, advice):
    """Run `call`; the library's 'bed would need to be deeper than MAX_DEPTH' (a plain
    RuntimeError, not a ConvergenceError) said in terms of the options, with `advice`:
    what the command's own options can change."""
    from rheo_model.errors import ConvergenceError

    try:
        return call()
    except RuntimeError as err:
        if isinstance(err, ConvergenceError) or "MAX_DEPTH" not in str(err):
            raise
        raise ValueError(f"{what}: the answer would need a bed deeper than {MAX_DEPTH:g} d, the "
                         f"deepest solved; {advice}") from None


def cmd_shear_gravity(args):
    """`rheo model shear-gravity`: the steady profile of plane shear under gravity.
    """
    rheology = rheology_from(args)
    check_mu0(args.mu0, rheology)
    check_bed(args, rheology, args.p0, args.mu0)
    flow = _deep_bed(lambda: solve(PlaneShearGravity(args.p0, args.mu0, args.depth), rheology,
                                   args.resolution), f"--p0 {args.p0:g} --mu0 {args.mu0:g}",
                     "give a smaller --p0 or --mu0, a coarser --resolution, or a finite --depth")
    _emit_profile(flow, "shear-gravity", args.json)


def cmd_critical_friction(args):
    """`rheo model critical-friction`: the threshold μ0c = tau0/P0 at each p0 (fig. 8b).
    """
    rheology = rheology_from(args)
    check_number("--p0", args.p0, 0.0, unit="rho g d")
    check_grid(args, MAX_DEPTH, f"a bed deepened up to {MAX_DEPTH:g} d", f"{MAX_DEPTH:g} x --resolution")
    mu0_c = [_deep_bed(lambda: critical_friction(p, rheology, args.resolution), f"--p0 {p:g}",
                       "give a smaller --p0 or a coarser --resolution") for p in args.p0]
    emit({"p0": args.p0, "mu0_c": mu0_c}, args.json)


def _emit_profile(flow, kind, as_json):
    data = flow.to_dict()
    emit({key: data[key] for key in PROFILE_KEYS[kind]}, as_json)


def cmd_figures(args):
    """`rheo figures`: the paper's figures 4-8 drawn from the model into --out, through a
    stage swapped in whole (validation.campaigns.staging): an interrupted run keeps the
    previous figures, and a user's files in --out stay.
    """
    from rheo_model.figures.pouliquen_forterre_2009 import figure_files, make_all  # matplotlib only when drawing
    from validation.campaigns.staging import StagedFolder, check_destinations, written_before

    check_folder("--out", args.out)
    check_destinations(args.out, written_before(args.out) | set(figure_files()), flag="--out")
    rheology = rheology_from(args)
    check_grid(args, MAX_DEPTH, f"the figures' beds (deepened up to {MAX_DEPTH:g} d)",
               f"{MAX_DEPTH:g} x --resolution")
    if not isinstance(rheology, SelfActivated):
        raise ValueError("figures compare the non-local model with the local law: "
                         "give non-local parameters (--rheology nonlocal)")
    with StagedFolder(args.out) as stage:  # replaced whole, or kept whole
        written = make_all(stage, rheology, resolution=args.resolution, progress=sys.stderr)
    files = [str(Path(args.out) / p.relative_to(stage)) for p in written]
    emit({"out": str(args.out), "files": files}, args.json,
         summary=lambda r: "\n".join(["wrote:"] + r["files"]))


def register(commands):
    """Add `model` (its sub-commands) and `figures` to `commands`, the sub-parsers of `rheo`
    (argparse's add_subparsers).
    """
    model = commands.add_parser("model", help="continuum model predictions (every registered rheology)")
    sub = model.add_subparsers(dest="model_command", required=True, metavar="QUANTITY")

    p = sub.add_parser("mu-s", help="static friction mu_s (for nonlocal: the root of eq. 3.9 at I = 0)")
    rheology_options(p)
    p.set_defaults(func=cmd_mu_s)

    p = sub.add_parser("friction", help="homogeneous friction law mu(I) (for nonlocal: eq. 3.9)")
    p.add_argument("--I", type=float, nargs="+", required=True, help="inertial numbers")
    rheology_options(p)
    p.set_defaults(func=cmd_friction)

    p = sub.add_parser("hstop", help="stopping height hstop(theta) on an incline, in d")
    p.add_argument("--theta", type=float, nargs="+", required=True, help="inclinations in degrees")
    p.add_argument("--h-max", type=float, default=200.0, help="thickest layer searched, in d")
    rheology_options(p)
    grid_option(p)
    p.set_defaults(func=cmd_hstop)

    p = sub.add_parser("incline", help="steady profile down a rough incline")
    p.add_argument("--theta", type=float, required=True, help="inclination in degrees")
    p.add_argument("--h", type=float, required=True, help="layer thickness in d")
    rheology_options(p)
    grid_option(p)
    p.set_defaults(func=cmd_incline)
    _register_plate_and_geometries(sub)
    _register_figures(commands)


def _register_plate_and_geometries(sub):
    """`rheo model shear-gravity`, then each geometry's own commands (rheo_cli.model_commands:
    split-bottom), then `critical-friction`: the order `rheo model --help` lists them in."""
    p = sub.add_parser("shear-gravity", help="plane shear under gravity below a plate")
    p.add_argument("--p0", type=float, required=True, help="plate pressure in rho g d")
    p.add_argument("--mu0", type=float, required=True, help="applied tau0/P0 at the plate")
    p.add_argument("--depth", type=float, help="bed depth in d (default: deep enough not to matter)")
    rheology_options(p)
    grid_option(p)
    p.set_defaults(func=cmd_shear_gravity)
    model_commands.register_all(sub)

    p = sub.add_parser("critical-friction", help="threshold tau0/P0 for the plate to move (fig. 8b)")
    p.add_argument("--p0", type=float, nargs="+", required=True, help="plate pressures in rho g d")
    rheology_options(p)
    grid_option(p)
    p.set_defaults(func=cmd_critical_friction)


def _register_figures(commands):
    """`rheo figures`: the paper's figures 4-8, redrawn from the model."""
    p = commands.add_parser("figures", help="redraw the paper's figures 4-8 from the model")
    p.add_argument("--out", default="figures", help="output folder for data (JSON) and PNGs")
    rheology_options(p)
    grid_option(p)
    p.set_defaults(func=cmd_figures)
