"""`rheo model …` and `rheo figures`: the continuum model from the command line.

The rheology options are built from the registry ``rheo_model.law.LAWS``: each
parameter a registered law declares becomes an option, each law keeps its own defaults,
and an option of another law is refused.

Every number is checked here before the model sees it (finite, in range, the option
named): the library's own checks name its variables (|tau|/P, MAX_DEPTH), not the
options, and some bad values (inf, NaN, a grid too large for memory) reach numpy or
LAPACK before any check.
"""
import sys
import math
from dataclasses import fields
from pathlib import Path

import numpy as np

from rheo_cli.output import BadInput, check_folder, check_number, emit
from rheo_model import (DEFAULT_RESOLUTION, InclinedPlane, PlaneShearGravity, SelfActivated, SplitBottomCell,
                        solve)
from rheo_model import antiplane
from rheo_model.domain import MAX_DEPTH
from rheo_model.grid import MIN_RESOLUTION
from rheo_model.law import LAWS
from rheo_model.thresholds import H_MIN, critical_friction, stopping_height

MAX_CELLS = 6400
"""Largest grid the CLI solves on (length x resolution): the self-activated kernel is a
dense n x n matrix, measured 0.3 GB and 13 s for n = 3200 (h = 400 d at 8 points per d);
6400 cells take ~1.3 GB. It also caps a semi-infinite bed, which may be deepened to the
solver's MAX_DEPTH (400 d): --resolution <= 16 there."""
MAX_FRICTION = 2.0
"""Largest friction coefficient (mu_s, mu2) accepted: tan 63 deg, steeper than the angle of
repose of any dry granular material (< ~50 deg)."""
FRICTION_PARAMETERS = ("mu_s", "mu2")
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


def registered_parameters():
    """{name: (Parameter, {law name: its default})} over every registered law.

    Returns
    -------
    dict
        Parameter name -> (rheo_model.parameters.Parameter, {law name: default value}).
    """
    table = {}
    for law in LAWS.values():
        defaults = {f.name: f.default for f in fields(law)}
        for parameter in law.PARAMETERS:
            table.setdefault(parameter.name, (parameter, {}))[1][law.name] = defaults[parameter.name]
    return table


def rheology_from(args):
    """The rheology the options describe; unset options keep the chosen law's defaults.
    ValueError naming any given option that the chosen law does not have.

    Parameters
    ----------
    args : argparse.Namespace
        With ``rheology`` and one attribute per registered parameter (None when not given).

    Returns
    -------
    rheo_model.law.Law
        An instance of the chosen law.

    Raises
    ------
    ValueError
        For another law's option, or a value out of its parameter's range (BadInput for a
        friction coefficient above MAX_FRICTION).
    """
    law = LAWS[args.rheology]
    own = {parameter.name: parameter for parameter in law.PARAMETERS}
    given = {name: getattr(args, name) for name in registered_parameters() if getattr(args, name) is not None}
    stray = [name for name in given if name not in own]
    if stray:
        flags = ", ".join("--" + name.replace("_", "-") for name in stray)
        allowed = " ".join(parameter.flag for parameter in law.PARAMETERS)
        raise ValueError(f"{flags} {'does' if len(stray) == 1 else 'do'} not apply to --rheology "
                         f"{law.name} (its options: {allowed})")
    for name, value in given.items():
        parameter = own[name]
        if parameter.choices:
            continue
        if not (math.isfinite(value) and parameter.contains(value)):
            raise ValueError(f"{parameter.flag} = {value:g} is outside the allowed range: a finite "
                             f"number {parameter.range}")
        if name in FRICTION_PARAMETERS:
            check_number(parameter.flag, value, 0.0, MAX_FRICTION, high_closed=True,
                         unit=f"(a friction coefficient: at most tan 63 deg = {MAX_FRICTION:g})")
    return law(**given)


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


def _rheology_options(parser):
    group = parser.add_argument_group(
        "rheology (each law keeps its own defaults, shown per law; another law's option is refused)")
    group.add_argument("--rheology", choices=list(LAWS), default="nonlocal")
    for parameter, defaults in registered_parameters().values():
        shown = ", ".join(f"{law}: {value}" for law, value in defaults.items())
        kind = {"choices": parameter.choices, "type": str} if parameter.choices else {"type": float}
        group.add_argument(parameter.flag, dest=parameter.name, help=f"{parameter.help} [{shown}]", **kind)
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def _grid_option(parser):
    parser.add_argument("--resolution", type=float, default=DEFAULT_RESOLUTION,
                        help=f"grid points per grain diameter (default {DEFAULT_RESOLUTION:g})")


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


MAX_NODES_2D = 200_000
"""Largest split-bottom grid (nodes of the half cell, (ly/4 res + 1)(H res + 1)) the CLI
solves on: each Newton step factorises a sparse matrix of that size (NGF: twice), ~10 s
per step at 50 000 nodes here."""
SPLIT_KEYS = ["zone_width", "zone_heights", "zone_widths", "y", "u_surface", "fit_rms", "midline_deficit",
              "zone_inertial_number", "residual", "iterations", "resolution", "parameters"]


MAX_SPLIT_SPEED = 1.0
"""sqrt(g d): the fastest --V of `rheo model split-bottom`. The test is the slow
split-bottom flow (DEM at V = 0.02-0.04, where the zone's I at mid-depth is about 0.004 at
H = 10 d); I there grows about as V, so at V = 1 it is about 0.1, the end of the
quasi-static range, and beyond it the widening zone is another flow (at V = 1e300 the
solve overflowed)."""


def check_split_bottom(args):
    """--H, --V, --ly, --resolution and --regularisation of `rheo model split-bottom`.

    Parameters
    ----------
    args : argparse.Namespace

    Raises
    ------
    BadInput
        For a value out of its range, or a grid coarser than antiplane.MIN_RESOLUTION.
    ValueError
        For a grid of more than MAX_NODES_2D nodes, fewer than antiplane.MIN_CELLS cells, or
        --regularisation with a law other than local.
    """
    check_number("--H", args.H, 0.0, unit="d (the layer depth)")
    check_number("--V", args.V, 0.0, MAX_SPLIT_SPEED, high_closed=True,
                 unit=f"sqrt(g d) (the halves' relative speed; at most {MAX_SPLIT_SPEED:g}: the cell's slow, "
                      "quasi-static range)")
    check_number("--ly", args.ly, 0.0, unit="d (the period across the splits)")
    check_number("--density", args.density, 0.0, unit="(phi/phi_u)")
    check_number("--resolution", args.resolution, antiplane.MIN_RESOLUTION, low_closed=True,
                 unit="points per d (the split-bottom solver needs 2)")
    check_number("--regularisation", args.regularisation, 0.0, 1.0, unit="(eps over V/d)")
    if args.regularisation is not None and args.rheology != "local":
        raise BadInput(f"--regularisation applies to --rheology local only (it regularises the local "
                       f"law's rigid zones), not to {args.rheology}")
    _check_nodes(args.H, args.ly, args.resolution)


def _check_nodes(H, ly, resolution):
    """BadInput when the half cell's grid ((ly/4 res + 1)(H res + 1) nodes, H and ly in d)
    exceeds MAX_NODES_2D, with the deepest --H it allows here and at the coarsest grid."""
    def nodes(res, depth):
        return (ly / 4 * res + 1) * (depth * res + 1)

    def deepest(res):
        return (MAX_NODES_2D / (ly / 4 * res + 1) - 1) / res

    if nodes(resolution, H) <= MAX_NODES_2D:
        return
    coarsest = antiplane.MIN_RESOLUTION
    lower = (f", or lower --resolution (at {coarsest:g}: --H <= {deepest(coarsest):.4g} d)"
             if resolution > coarsest and deepest(coarsest) >= H else
             f" (it is {deepest(coarsest):.4g} d at the coarsest --resolution {coarsest:g})"
             if resolution > coarsest else "")
    raise BadInput(f"--H {H:g} --ly {ly:g} at --resolution {resolution:g} needs {nodes(resolution, H):.3g} "
                   f"grid nodes, more than the {MAX_NODES_2D} this command solves on: here --H must stay "
                   f"<= {deepest(resolution):.4g} d{lower}")


def cmd_split_bottom(args):
    """`rheo model split-bottom`: the steady field of the linear split-bottom cell.
    """
    rheology = rheology_from(args)
    check_split_bottom(args)
    cell = SplitBottomCell(args.H, args.ly, args.V, args.density)
    field = antiplane.solve_split_bottom(cell, rheology, args.resolution, regularisation=args.regularisation)
    data = field.to_dict()
    emit({key: data[key] for key in SPLIT_KEYS}, args.json, summary=_split_summary)


def _split_summary(r):
    """A few lines: W at the surface, W(z) at about five heights, u at the surface."""
    z, widths = np.array(r["zone_heights"]), np.array(r["zone_widths"])
    picks = np.unique(np.linspace(0, z.size - 1, 5).round().astype(int))
    y, u = np.array(r["y"]), np.array(r["u_surface"])
    y_picks = np.unique(np.linspace(0, y.size - 1, 6).round().astype(int))
    p = r["parameters"]
    lines = [f"split-bottom cell H = {p['H']:g} d, ly = {p['ly']:g} d, V = {p['V']:g} sqrt(g d), "
             f"{p['rheology']} law, {r['resolution']:g} points per d",
             f"zone width at the surface W = {r['zone_width']:.4g} d (erf fit rms {r['fit_rms']:.2g} of V/2; "
             f"u at the midline {100 * r['midline_deficit']:.2g} % below V/2)",
             "W(z): " + ", ".join(f"z = {z[i]:.3g}: {widths[i]:.3g}" for i in picks) + " (d)",
             "u(y - ly/4, H): " + ", ".join(f"{y[i] - y[0]:.3g}: {u[i]:.3g}" for i in y_picks) + " (d: sqrt(g d))",
             f"I at mid-depth in the zone: {r['zone_inertial_number']:.3g}; Newton residual {r['residual']:.2g}"]
    return "\n".join(lines)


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
    _rheology_options(p)
    p.set_defaults(func=cmd_mu_s)

    p = sub.add_parser("friction", help="homogeneous friction law mu(I) (for nonlocal: eq. 3.9)")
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
    _register_plate_and_cell(sub)
    _register_figures(commands)


def _register_plate_and_cell(sub):
    """`rheo model shear-gravity`, `split-bottom` and `critical-friction`: the flows under a
    plate (fig. 8) and the split-bottom cell."""
    p = sub.add_parser("shear-gravity", help="plane shear under gravity below a plate")
    p.add_argument("--p0", type=float, required=True, help="plate pressure in rho g d")
    p.add_argument("--mu0", type=float, required=True, help="applied tau0/P0 at the plate")
    p.add_argument("--depth", type=float, help="bed depth in d (default: deep enough not to matter)")
    _rheology_options(p)
    _grid_option(p)
    p.set_defaults(func=cmd_shear_gravity)

    p = sub.add_parser("split-bottom", help="linear split-bottom cell: the zone width W(z) of u_x(y, z)")
    p.add_argument("--H", type=float, required=True, help="layer depth in d")
    p.add_argument("--ly", type=float, default=32.0, help="period across the splits in d (default 32, the DEM deck's)")
    p.add_argument("--V", type=float, default=0.04, help="relative speed of the base halves in sqrt(g d) (default 0.04)")
    p.add_argument("--density", type=float, default=1.0, help="phi/phi_u of the layer (default 1)")
    p.add_argument("--regularisation", type=float,
                   help=f"local law only: eps over V/d (default {antiplane.DEFAULT_REGULARISATION:g})")
    _rheology_options(p)
    _grid_option(p)
    p.set_defaults(func=cmd_split_bottom, rheology="ngf")  # nonlocal has no 2D form: not the default here

    p = sub.add_parser("critical-friction", help="threshold tau0/P0 for the plate to move (fig. 8b)")
    p.add_argument("--p0", type=float, nargs="+", required=True, help="plate pressures in rho g d")
    _rheology_options(p)
    _grid_option(p)
    p.set_defaults(func=cmd_critical_friction)


def _register_figures(commands):
    """`rheo figures`: the paper's figures 4-8, redrawn from the model."""
    p = commands.add_parser("figures", help="redraw the paper's figures 4-8 from the model")
    p.add_argument("--out", default="figures", help="output folder for data (JSON) and PNGs")
    _rheology_options(p)
    _grid_option(p)
    p.set_defaults(func=cmd_figures)
