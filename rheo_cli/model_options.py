"""The options every `rheo model` command shares: the rheology, built from the registry
``rheo_model.law.LAWS`` (each parameter a registered law declares becomes an option, each
law keeps its own defaults, and an option of another law is refused), --json and the
grid's --resolution. Used by rheo_cli.model_cmd and by each geometry's own command
(rheo_cli.model_commands).
"""
import math
from dataclasses import fields

from rheo_cli.output import check_number
from rheo_model import DEFAULT_RESOLUTION
from rheo_model.law import LAWS

MAX_FRICTION = 2.0
"""Largest friction coefficient (mu_s, mu2) accepted: tan 63 deg, steeper than the angle of
repose of any dry granular material (< ~50 deg)."""
FRICTION_PARAMETERS = ("mu_s", "mu2")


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


def rheology_options(parser):
    """The rheology options of a `rheo model` command (--rheology and every registered law's
    parameters, each with its per-law defaults) and --json."""
    group = parser.add_argument_group(
        "rheology (each law keeps its own defaults, shown per law; another law's option is refused)")
    group.add_argument("--rheology", choices=list(LAWS), default="nonlocal")
    for parameter, defaults in registered_parameters().values():
        shown = ", ".join(f"{law}: {value}" for law, value in defaults.items())
        kind = {"choices": parameter.choices, "type": str} if parameter.choices else {"type": float}
        group.add_argument(parameter.flag, dest=parameter.name, help=f"{parameter.help} [{shown}]", **kind)
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def grid_option(parser):
    """--resolution, grid points per d (default DEFAULT_RESOLUTION)."""
    parser.add_argument("--resolution", type=float, default=DEFAULT_RESOLUTION,
                        help=f"grid points per grain diameter (default {DEFAULT_RESOLUTION:g})")
