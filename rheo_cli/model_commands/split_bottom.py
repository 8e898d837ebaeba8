"""`rheo model split-bottom`: the steady field of the linear split-bottom cell
(rheo_model.SplitBottomCell, solved in 2D by rheo_model.antiplane), W(z) and u(y, H).
Lengths in d, speeds in sqrt(g d)."""
import numpy as np

from rheo_cli.model_options import grid_option, rheology_from, rheology_options
from rheo_cli.output import BadInput, check_number, emit
from rheo_model import SplitBottomCell
from rheo_model import antiplane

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


def register_cli(sub):
    """Add `rheo model split-bottom` to `sub`, the sub-parsers of `rheo model`."""
    p = sub.add_parser("split-bottom", help="linear split-bottom cell: the zone width W(z) of u_x(y, z)")
    p.add_argument("--H", type=float, required=True, help="layer depth in d")
    p.add_argument("--ly", type=float, default=32.0, help="period across the splits in d (default 32, the DEM deck's)")
    p.add_argument("--V", type=float, default=0.04, help="relative speed of the base halves in sqrt(g d) (default 0.04)")
    p.add_argument("--density", type=float, default=1.0, help="phi/phi_u of the layer (default 1)")
    p.add_argument("--regularisation", type=float,
                   help=f"local law only: eps over V/d (default {antiplane.DEFAULT_REGULARISATION:g})")
    rheology_options(p)
    grid_option(p)
    p.set_defaults(func=cmd_split_bottom, rheology="ngf")  # nonlocal has no 2D form: not the default here
