"""Case files: DEM cases as data (TOML, schema in validation/campaigns/cases.toml's header).

A case file lists ``[[case]]`` tables, each of a ``kind`` that states the physics in the
numbers a physicist chooses (tilt, depth, plate speed, inertial number, strain); the
loader derives what follows from them the same way for every case: the name, the
settling steps, the steady window, a Bagnold start, the steps of a strain. A list
value sweeps (the product over the listed keys, in the order written). Each case is
expanded into one dict: ``name``, ``deck`` (a geometry's deck name, dem_inputs.geometries),
``purpose``, ``steady_window`` (√(d/g)), ``overrides`` (deck variables), ``cases_file``
(the case file's resolved path), and where they apply ``initial`` (a configuration file:
ON-DEM and deck cases), ``arrest`` (the arrest criterion, when not "ke": ON-DEM, hstop
and hstart trials, deck cases) and ``bisection`` (a trial's HstopBisection fields).

Units as everywhere (rheo_model.units): lengths in d, velocities in √(gd), stresses in ρgd (ρ = φu ρp),
times in √(d/g); dt = 1e-4 √(d/g) (the decks' default); steps are LAMMPS timesteps."""
from dataclasses import asdict
import fnmatch
import inspect
import itertools
import math
import re
from pathlib import Path

import numpy as np

from dem_inputs import decks
from dem_inputs.geometries import GEOMETRIES, geometry_of
from dem_inputs.geometries.derivations import DEFAULT_SEED, DT, realization, settle_steps
from dem_inputs.geometries.simple_shear import SIMPLE_SHEAR_MIN_TIME  # noqa: F401  (its floor of time)
from dem_inputs.engine.errors import BadInput, deliberate
from dem_inputs.engine.monitor import ARREST_CRITERIA, STEADY_WINDOW
from dem_inputs.engine.checks import check
from rheo_model.parameters import Parameter
from validation.campaigns.bisection import HSTART_T_MAX, RESOLUTION, T_MAX, HstopBisection
from rheo_model.units import PHI_UNITS, shear_rate

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

PROJECT_CASES = Path(__file__).resolve().parent / "cases.toml"
"""The project's own table: its processed results are the committed validation/data/dem."""
CLUSTER_CASES = Path(__file__).resolve().parent / "cluster_cases.toml"
"""ON-DEM cases in the benchmark's full protocol, too costly for a 2-core session."""
ONDEM_DIR = Path(__file__).resolve().parents[2] / "dem_inputs" / "ondem"


BASES = {"sparse": {"base": "sparse", "poly": 0}, "standard": {"base": "standard", "poly": 0.2}}
"""The two series. sparse: the project's first runs (flat layer + sparse monolayer, 0.14 d
probe-height std; monodisperse grains), kept as they were run and named as before.
standard: a slice of a random packing (0.19-0.20 d, as ON-DEM's) and the simple-shear
material (poly = 0.2), names tagged `std`. The two are never mixed in one score."""

STANDARD_I = {19: 0.175, 20: 0.253, 21: 0.341, 22: 0.461}
"""Inertial numbers from which u_init = "bagnold" starts a chute: where session 3's
simple-shear μ(I) equalled tanθ. That μ(I) was 0.04 low (its box was updated every 10
steps), so these I are 2-3 times the steady ones (the converged μ(I) reaches tan 22° at
I ≈ 0.25): a start speed only, never a result. Fixed here, not read from the data, so that
a case's u_init (and its name and resume) never changes."""


def bagnold_surface_speed(theta, h, phi=PHI_UNITS):
    """The local law's steady surface speed (eq. 2.3, √(gd)) of a layer h (d) at θ (deg):
    u_s = (2/3) I √(φ cosθ) h^{3/2}, I from STANDARD_I.

    Parameters
    ----------
    theta : float
        Degrees, a key of STANDARD_I.
    h : float
        d.
    phi : float, optional
        The stress unit's φu (default PHI_UNITS).

    Returns
    -------
    float
        u_s in √(gd), rounded to 0.01.

    Raises
    ------
    ValueError
        θ not a key of STANDARD_I.
    """
    if theta not in STANDARD_I:
        raise ValueError(f"u_init = \"bagnold\" needs theta in {sorted(STANDARD_I)} (STANDARD_I), got {theta}")
    return round(float(2 / 3 * STANDARD_I[theta] * (phi * np.cos(np.radians(theta))) ** 0.5 * h ** 1.5), 2)


def _series_name(kind, base, rest):
    return f"{kind}_{'std_' if base == 'standard' else ''}{rest}"


def chute(theta, h, steps, purpose, u_init=0.0, base="standard", box=10.0, seed=DEFAULT_SEED):
    """A chute at θ (deg) with a layer h (d) on a ``box`` × ``box`` d base (name tagged
    _L{box} off 10), realization ``seed`` (name tagged _s{seed} off DEFAULT_SEED).
    ``u_init`` > 0 (surface speed, √(gd)), or "bagnold" (the local law's
    steady profile), starts the layer flowing, so that an arrest measures hstop (a flow
    stopping) rather than hstart and the transient is shorter.

    Parameters
    ----------
    theta, h : float
        Degrees; d.
    steps : int
        LAMMPS timesteps of the tilted stage (counted from the tilt).
    purpose : str
    u_init : float or "bagnold", optional
        0: from rest.
    base : str, optional
        A key of BASES ("standard" or "sparse"); "standard" tags the name ``std``.
    box : float, optional
        The base's side, d.
    seed : int, optional
        The realization (base, packing, diameters): `realization`.

    Returns
    -------
    dict
        The case (module docstring).

    Raises
    ------
    ValueError
        u_init = "bagnold" at a θ not in STANDARD_I.
    """
    if u_init == "bagnold":
        u_init = bagnold_surface_speed(theta, h)
    tag, seeded = realization(seed)
    name = _series_name("chute", base, f"t{theta:g}_h{h:g}" + (f"_u{u_init:g}" if u_init else "")
                        + (f"_L{box:g}" if box != 10 else "") + tag)
    return {"name": name, "deck": "chute", "purpose": purpose, "steady_window": STEADY_WINDOW,
            "overrides": {"theta": theta, "h": h, "settle_steps": settle_steps(h), "steps": steps,
                          **BASES[base], **({"u_init": u_init} if u_init else {}),
                          **({"lx": box, "ly": box} if box != 10 else {}), **seeded}}


def shear(p0, us, h, steps, purpose, base="standard", seed=DEFAULT_SEED):
    """Plane shear under gravity at plate pressure p0 (ρgd) and plate speed ``us``
    (√(gd)) over a bed h (d), realization ``seed`` (`realization`: name tagged _s{seed}
    off DEFAULT_SEED). Its steady window spans a plate displacement of 6 d, at
    least 30 √(d/g): plate friction fluctuates with the rearrangements, which come per
    distance sheared rather than per time.

    Parameters
    ----------
    p0, us, h : float
        ρgd; √(gd); d.
    steps : int
        LAMMPS timesteps of the sheared stage (settling: twice settle_steps(h)).
    purpose : str
    base : str, optional
        A key of BASES.

    Returns
    -------
    dict
        The case (deck shear_gravity, the plate driven at constant velocity).
    """
    tag, seeded = realization(seed)
    return {"name": _series_name("shear", base, f"p{p0:g}_u{us:g}") + tag, "deck": "shear_gravity",
            "purpose": purpose, "steady_window": max(30.0, 6.0 / us),
            "overrides": {"p0": p0, "us": us, "h": h, "drive": "velocity",
                          "settle_steps": 2 * settle_steps(h), "steps": steps, **BASES[base], **seeded}}


ONDEM_T_MAX = 500.0
"""√(d/g): MercuryDPM's hstop horizon; the benchmark's own protocol runs to 2500."""


def ondem(H, theta, purpose, t_max=ONDEM_T_MAX):
    """An ON-DEM benchmark case: its initial file H{H}.data.0, tilted to θ (deg) at t = 0
    (no settling), run to t_max (√(d/g)), the ondem contact set (tangential damping =
    normal), arrest judged by MercuryDPM's test.

    Parameters
    ----------
    H : int
        The configuration's H (grains per base area, d: ondem.THICKNESS_PER_H), a file
        held in ONDEM_DIR.
    theta : float
        Degrees.
    purpose : str
    t_max : float, optional
        √(d/g); steps = t_max / DT.

    Returns
    -------
    dict
        The case, with ``initial`` and ``arrest`` = "elastic".

    Raises
    ------
    ValueError
        No file H{H}.data.0 in ONDEM_DIR (the message lists those held).
    """
    initial = ONDEM_DIR / f"H{H}.data.0"
    if not initial.is_file():
        held = sorted(int(f.name[1:].split(".")[0]) for f in ONDEM_DIR.glob("H*.data.0"))
        raise ValueError(f"H = {H}: no ON-DEM configuration {initial.name} (held: H = "
                         f"{', '.join(map(str, held))})")
    return {"name": f"ondem_H{H}_t{theta:g}", "deck": "chute", "purpose": purpose,
            "steady_window": STEADY_WINDOW, "initial": str(initial),
            "arrest": "elastic",
            "overrides": {"theta": theta, "settle_steps": 0, "steps": int(round(t_max / DT)),
                          "gammat_gamman": 1.0, "poly": 0, "dump_every": 50000, "profile_every": 50000}}


SIMPLE_SHEAR_P0 = 17.45
"""rho g d: sigma_yy of the simple-shear cases, 20 m g/d^2, so that kn/(P d) = 2e5 / 20 = 1e4."""
SIMPLE_SHEAR_STRAIN = 8.0
"""Shear strain of each simple-shear case, unless SIMPLE_SHEAR_MIN_TIME is longer; its
steady window is at least the last SIMPLE_SHEAR_WINDOW of strain (and half the run's time),
and starts after its start-up transient (geometries.simple_shear.SIMPLE_SHEAR_TRANSIENT). Over a window of 3 strain units the drift of mu
in the 1238-grain box had a 1-sigma error of 2.4-4.2 %, at the 2.5 % the test requires."""
SIMPLE_SHEAR_WINDOW = 3.0


def simple_shear(inertial_number, purpose, p0=SIMPLE_SHEAR_P0, strain=SIMPLE_SHEAR_STRAIN,
                 n_grains=None, seed=None, deform_every=1, dt=DT, phi_target=None):
    """A homogeneous simple-shear case at the requested inertial number; its steps shear
    the box by ``strain`` at gammadot = I sqrt(phi p0) (rheo_model.units.shear_rate), for at least
    SIMPLE_SHEAR_MIN_TIME. The numerical knobs of the convergence study each tag the name
    when they differ from the converged default: ``n_grains`` and ``seed`` (both: another
    box, `_nN_sS`), ``deform_every`` (box update cadence, steps: `_cN`), ``dt`` (√(d/g):
    `_dtX`), ``phi_target`` (constant volume at that grain volume fraction instead of σyy
    held at p0: `_cvX`).

    Parameters
    ----------
    inertial_number, p0, strain : float
        I (dimensionless); σyy, ρgd; the shear strain (dimensionless).

    Raises
    ------
    ValueError
        n_grains without seed or seed without n_grains; a deform_every that does not
        divide the thermo cadence (steps).
    """
    rate = shear_rate(inertial_number, p0)
    duration = max(strain / rate, SIMPLE_SHEAR_MIN_TIME)
    # output cadence from a fixed reference (strain 5, ~2e4 thermo rows at most), so that
    # raising a case's strain extends its run instead of changing its set-up
    every = 100 * max(1, round(5.0 / (rate * dt) / 2e6))
    if (n_grains is None) != (seed is None):
        raise ValueError("n_grains and seed go together (another box)")
    if every % deform_every:
        raise ValueError(f"deform_every = {deform_every} must divide the thermo cadence {every} steps")
    knobs = {} if n_grains is None else {"n_grains": n_grains, "seed": seed}
    suffix = f"_n{n_grains}_s{seed}" if knobs else ""
    if deform_every != 1:
        knobs["deform_every"], suffix = deform_every, suffix + f"_c{deform_every:g}"
    if dt != DT:
        knobs["dt"], suffix = dt, suffix + f"_dt{dt:g}"
    if phi_target is not None:
        knobs.update(control="volume", phi_target=phi_target)
        suffix += f"_cv{phi_target:g}"
    return {"name": f"simple_p{p0:g}_I{inertial_number:g}{suffix}", "deck": "simple_shear",
            "purpose": purpose, "steady_window": max(SIMPLE_SHEAR_WINDOW / rate, duration / 2),
            "overrides": {"p0": p0, "inertial_number": inertial_number, "steps": int(round(duration / dt)),
                          "thermo_every": every, "profile_every": 100 * every,
                          "profile_sample": every, "restart_every": 100 * every, **knobs}}


def hstop(theta, low, high, purpose, resolution=RESOLUTION, t_max=T_MAX, box=10.0, outcome_of=None):
    """hstop(θ) by bisection (validation.campaigns.bisection) from the bracket [low, high]
    (d) to ``resolution`` (d): the chute trials decided so far (``outcome_of(name)``, None:
    none) and the one to run next. Each starts flowing (HstopBisection.start_speed), has a
    ``box`` × ``box`` d base, runs to ``t_max`` (√(d/g)) and is judged by MercuryDPM's
    elastic arrest test.

    Parameters
    ----------
    theta : float
        Degrees.
    purpose : str
    outcome_of : callable, optional
        ``outcome_of(name) -> str or None`` (bisection.outcome_in).

    Returns
    -------
    list of dict
        The trials' cases (with ``bisection``), decided ones first.

    Raises
    ------
    ValueError
        Unless 0 < low < high (HstopBisection).
    """
    return _bisection_cases(HstopBisection(theta, low, high, resolution, t_max, box), purpose, outcome_of)


def hstart(theta, low, high, purpose, resolution=2 * RESOLUTION, t_max=HSTART_T_MAX, box=10.0,
           outcome_of=None):
    """hstart(θ), the thinnest layer tilted from rest that starts, by bisection as `hstop`
    but from rest (resolution 0.5 d and t_max = 100 √(d/g) by default).

    Returns
    -------
    list of dict
        The trials' cases, as `hstop`'s (no u_init).
    """
    return _bisection_cases(HstopBisection(theta, low, high, resolution, t_max, box, start="rest"),
                            purpose, outcome_of)


def hstop_trials(theta, h, purpose, seed=DEFAULT_SEED, t_max=T_MAX, box=10.0):
    """One arrest trial of the hstop ensemble (issue #29): the bisection's trial at θ (deg)
    and h (d), the same start, arrest test, box and t_max (√(d/g)), on realization
    ``seed``. hstop is then the h at which P(arrest | h) = 1/2 (validation.scoring.
    arrest_probability), fitted over every trial at θ: these, the bisection's, the box
    checks' and the ladder's. Name hstop_t{θ}_h{h}[_L{box}][_s{seed}]; with DEFAULT_SEED
    it is the bisection trial of that h itself.

    Parameters
    ----------
    theta, h : float
        Degrees; d.
    purpose : str
    seed : int, optional
        The realization (`realization`).
    t_max, box : float, optional
        √(d/g); d.

    Returns
    -------
    dict
        The case, with ``trial`` (theta, h, box, t_max, start, seed: the record that
        makes it a threshold trial) and ``arrest`` = "elastic".
    """
    bisection = HstopBisection(theta, h, h + RESOLUTION, t_max=t_max, box=box)
    tag, seeded = realization(seed)
    return {"name": bisection.name(h) + tag, "deck": "chute", "purpose": purpose, "arrest": "elastic",
            "steady_window": STEADY_WINDOW,
            "trial": {"theta": theta, "h": h, "box": box, "t_max": t_max, "start": bisection.start, "seed": seed},
            "overrides": {"theta": theta, "h": h, "settle_steps": settle_steps(h),
                          "steps": int(round(t_max / DT)), **BASES["standard"],
                          "u_init": bisection.start_speed(h), **({"lx": box, "ly": box} if box != 10 else {}),
                          **seeded}}


def _bisection_cases(bisection, purpose, outcome_of):
    """The chute cases of a bisection's trials so far (outcome_of) and the next."""
    theta, box = bisection.theta, bisection.box
    box_size = {} if box == 10.0 else {"lx": box, "ly": box}
    return [{"name": bisection.name(h), "deck": "chute", "purpose": purpose, "arrest": "elastic",
             "steady_window": STEADY_WINDOW, "bisection": asdict(bisection),
             "overrides": {"theta": theta, "h": h, "settle_steps": settle_steps(h),
                           "steps": int(round(bisection.t_max / DT)), **BASES["standard"],
                           **({"u_init": bisection.start_speed(h)} if bisection.start == "flowing" else {}),
                           **box_size}}
            for h in bisection.trial_heights(outcome_of or (lambda name: None))]


def deck_case(name, deck, purpose, overrides, steady_window=STEADY_WINDOW, arrest="ke", initial=None):
    """A case given as deck variables (``overrides``) under a name of the user's; ``initial``:
    a configuration file to start from (a LAMMPS data file of the flowing grains, type 1,
    and the base, type 2, or a MercuryDPM .data file), relative to the case file, which
    sets the box and h (dem_inputs.engine.initial).

    Parameters
    ----------
    name, deck, purpose : str
        deck: a geometry's deck name (dem_inputs.geometries).
    overrides : dict
        Deck variables, in the deck's units (dem_inputs/README.md).
    steady_window : float, optional
        √(d/g).
    arrest : str, optional
        An arrest criterion (monitor.ARREST_CRITERIA: "ke" or "elastic").
    initial : str, optional

    Returns
    -------
    dict
        The case; ``arrest`` only when not "ke", ``initial`` only when given (resolved by
        `load`).

    Raises
    ------
    ValueError
        ``deck`` is no geometry's deck.
    """
    geometry_of(deck)   # ValueError naming the decks
    return {"name": name, "deck": deck, "purpose": purpose, "steady_window": float(steady_window),
            "overrides": dict(overrides), **({"arrest": arrest} if arrest != "ke" else {}),
            **({"initial": initial} if initial is not None else {})}


KINDS = {"chute": chute, "shear": shear, "simple_shear": simple_shear, "ondem": ondem,
         "hstop": hstop, "hstart": hstart, "hstop_trials": hstop_trials}
"""The case kinds derived here (names, settling, output cadence); a geometry's own kind is
its descriptor's (Geometry.case). A kind whose constructor takes ``outcome_of`` is a
workflow: it returns a list of cases that depends on the outcomes of those already run
(``outcome_of(name)``)."""


def kinds():
    """Every case kind: KINDS; each geometry's (dem_inputs.geometries): its descriptor's
    own constructor (Geometry.case) where it has one, else KINDS' or, for a kind of neither,
    a case given as its deck variables (as `deck_case`); and last "deck" (`deck_case`).

    Returns
    -------
    dict
        {kind: constructor}; a constructor's keyword arguments are the keys of its tables.
    """
    own = {g.kind: g.case or KINDS.get(g.kind) or _deck_kind(g.deck) for g in GEOMETRIES.values()}
    return {**KINDS, **own, "deck": deck_case}


def _deck_kind(deck):
    def case(name, purpose, overrides, steady_window=STEADY_WINDOW, arrest="ke", initial=None):
        return deck_case(name, deck, purpose, overrides, steady_window, arrest, initial)
    return case


def queues():
    """{campaign queue: deck} of every geometry (dem_inputs.geometries), e.g. "chute",
    "shear", "simple"."""
    return {g.queue: g.deck for g in GEOMETRIES.values()}


NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
"""A case name: its run folder RUNS/<name> and data folder, so one path component that
is neither hidden nor a parent (letters, digits, _ . -, starting with a letter or digit)."""


def _expand(entry, where):
    """The cases of one [[case]] table: a list value sweeps, the product in written order."""
    swept = {k: v for k, v in entry.items() if isinstance(v, list)}
    empty = [k for k, v in swept.items() if not v]
    if empty:
        raise ValueError(f"{where}: {', '.join(empty)} = []: an empty sweep makes no case "
                         "(give at least one value)")
    for values in itertools.product(*swept.values()):
        yield {**entry, **dict(zip(swept, values))}


NUMBERS = tuple(Parameter(key, unit, low=0.0, high=high) for key, high, unit in (
    ("theta", 90.0, "degrees"), ("h", math.inf, "d"), ("steps", math.inf, "steps"),
    ("p0", math.inf, "rho g d"), ("us", math.inf, "sqrt(g d)"), ("inertial_number", math.inf, ""),
    ("strain", math.inf, ""), ("t_max", math.inf, "sqrt(d/g)"), ("n_grains", math.inf, "grains"),
    ("seed", math.inf, ""), ("H", math.inf, "d"), ("deform_every", math.inf, "steps"),
    ("dt", math.inf, "sqrt(d/g)"), ("phi_target", 0.74, ""), ("steady_window", math.inf, "sqrt(d/g)"),
    ("low", math.inf, "d"), ("high", math.inf, "d"), ("resolution", math.inf, "d"), ("box", math.inf, "d")))
"""The numeric keys of KINDS and those the geometries share, with their open ranges (help =
unit): checked before anything is derived from them (a negative h would reach a square
root). A geometry's own keys are its descriptor's (Geometry.case_numbers): `numbers`."""
INTEGERS = ("steps", "n_grains", "seed", "deform_every", "H")
"""Numeric keys that count something: whole numbers."""


def numbers():
    """Every kind's numeric keys: NUMBERS, then each geometry's own (Geometry.case_numbers,
    in definition order) that NUMBERS and the geometries before it lack.

    Returns
    -------
    tuple of rheo_model.parameters.Parameter
    """
    keys = {parameter.name: parameter for parameter in NUMBERS}
    for geometry in GEOMETRIES.values():
        for parameter in geometry.case_numbers:
            keys.setdefault(parameter.name, parameter)
    return tuple(keys.values())


def _choices():
    """The keys whose values are one of a list (the decks: every registered geometry's)."""
    return (Parameter("arrest", "", choices=ARREST_CRITERIA), Parameter("base", "", choices=tuple(BASES)),
            Parameter("deck", "", choices=tuple(GEOMETRIES)))
TEXTS = ("name", "purpose", "initial")
TABLES = ("overrides", "set")


def _check_fields(fields, where):
    """BadInput naming the key, its value and what is allowed, for the first key of a
    [[case]] table (after sweeping) whose value is not of its kind: numbers finite and in
    range (whole for counts), choices among theirs, texts strings, tables tables."""
    def refuse(name, allowed, what="is not allowed"):
        raise BadInput(f"{where}: {name} = {fields[name]!r} {what}: {allowed}")

    for parameter in numbers():
        value = fields.get(parameter.name)
        if value is None:
            continue
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        kind = "an integer" if parameter.name in INTEGERS else "a finite number"
        if not (number and math.isfinite(value) and parameter.contains(value)
                and (parameter.name not in INTEGERS or isinstance(value, int))):
            refuse(parameter.name, f"{kind} {parameter.range} {parameter.help}".rstrip(),
                   "is outside the allowed range")
    for parameter in _choices():
        if parameter.name in fields and not (isinstance(fields[parameter.name], str)
                                             and parameter.contains(fields[parameter.name])):
            refuse(parameter.name, f"one of {', '.join(map(repr, parameter.choices))}")
    for name in TEXTS:
        if name in fields and not isinstance(fields[name], str):
            refuse(name, "a text (in quotes)")
    for name in TABLES:
        if name in fields and not isinstance(fields[name], dict):
            refuse(name, "a table of deck variables ({name = value, ...})")
    u_init = fields.get("u_init")
    if u_init is not None and u_init != "bagnold" and not (
            isinstance(u_init, (int, float)) and not isinstance(u_init, bool)
            and math.isfinite(u_init) and u_init >= 0):
        refuse("u_init", "a finite speed >= 0 sqrt(g d), or \"bagnold\"", "is outside the allowed range")


WORKFLOW_ARGUMENT = "outcome_of"
"""The constructor argument that makes a kind a workflow (KINDS); not a key of its tables."""


def _build(fields, where, outcome_of=None):
    """The cases of a [[case]] table's fields (after sweeping): one, or a workflow's list
    (given ``outcome_of``)."""
    fields = dict(fields)
    kind = fields.pop("kind", None)
    constructors = kinds()
    if not isinstance(kind, str) or kind not in constructors:
        raise BadInput(f"{where}: kind = {kind!r}: one of {', '.join(constructors)}")
    _check_fields(fields, where)
    extra = fields.pop("set", {})
    keys = dict(inspect.signature(constructors[kind]).parameters)
    workflow = keys.pop(WORKFLOW_ARGUMENT, None) is not None
    unknown = [k for k in fields if k not in keys]
    missing = [n for n, p in keys.items() if p.default is p.empty and n not in fields]
    if unknown or missing:
        raise BadInput(f"{where} (kind {kind}): " + "; ".join(
            ([f"unknown key {', '.join(map(repr, unknown))}"] if unknown else [])
            + ([f"missing key {', '.join(map(repr, missing))}"] if missing else []))
            + f" (keys of {kind}: {', '.join(keys)}, set)")
    if "purpose" in fields:
        try:
            fields["purpose"] = str(fields["purpose"]).format(**fields)
        except (KeyError, IndexError, ValueError) as err:
            raise BadInput(f"{where} (kind {kind}): purpose = {fields['purpose']!r} cannot be "
                             f"filled ({type(err).__name__}: {err}); braces may name the keys "
                             f"{', '.join(k for k in fields if k != 'purpose')}, and {{{{ }}}} "
                             "writes a literal brace") from None
    try:
        built = constructors[kind](**fields, **({WORKFLOW_ARGUMENT: outcome_of} if workflow else {}))
    except ValueError as err:  # the kind's own refusal; anything else is a bug and propagates
        if not deliberate(err):
            raise
        raise BadInput(f"{where} (kind {kind}): {err}") from None
    own = sorted(set(extra) & set(keys))
    if own:  # it would change the case under a name (and a seed) that says otherwise
        given = [f"{k} = {extra[k]!r}" for k in own]
        raise BadInput(f"{where} (kind {kind}): set = {{{', '.join(given)}}}: {', '.join(own)} "
                       f"{'is a key' if len(own) == 1 else 'are keys'} of kind {kind}, which "
                       f"{'names or derives' if len(own) == 1 else 'name or derive'} the case: write "
                       f"{' and '.join(given)} in the table instead")
    for case in built if workflow else [built]:
        shadowed = sorted(k for k in extra if k in case["overrides"] and case["overrides"][k] != extra[k])
        if shadowed:
            given = ", ".join(f"{k} = {extra[k]!r}" for k in shadowed)
            kept = ", ".join(f"{k} = {case['overrides'][k]!r}" for k in shadowed)
            raise BadInput(f"{where} (case {case['name']}): set = {{{given}}} would replace what kind "
                           f"{kind} set ({kept}): give each deck variable once (kind deck takes them all in overrides)")
        case["overrides"].update(extra)
        _check_case(case, where)
        yield case


def _initial_from(case, path, where):
    """The case with its `initial` file resolved against the case file's folder (an absolute
    path stays); BadInput if there is no such file."""
    if "initial" not in case:
        return case
    initial = (path.parent / case["initial"]).resolve()
    if not initial.is_file():
        raise BadInput(f"{where} (case {case['name']}): initial = {case['initial']!r}: no such file "
                       f"({initial})")
    return dict(case, initial=str(initial))


def _check_case(case, where):
    """BadInput unless the case's name is one path component (NAME) and its deck
    variables are the deck's own and within their ranges (dem_inputs.engine.checks), so
    that a typo fails here, not in a queued job."""
    name = str(case["name"])
    if not NAME.fullmatch(name):
        raise BadInput(f"{where}: name = {name!r} is not a folder name: letters, digits, "
                         "_ . - only, starting with a letter or a digit")
    known = decks.defaults(case["deck"])
    unknown = sorted(set(case["overrides"]) - set(known))
    if unknown:
        raise BadInput(f"{where} (case {name}): {', '.join(unknown)} "
                         f"{'is not a variable' if len(unknown) == 1 else 'are not variables'} "
                         f"of the {case['deck']} deck (dem_inputs/README.md lists them)")
    try:
        check(case["deck"], {**known, **case["overrides"]})
    except ValueError as err:
        if not deliberate(err):
            raise
        raise BadInput(f"{where} (case {name}): {err}") from None


def load(path, outcome_of=None):
    """The cases of a case file (list of dicts, in file order); BadInput naming the
    file, the case and the key for anything the schema does not allow. A workflow kind's
    cases follow from ``outcome_of(name)`` (e.g. bisection.outcome_in(data folder); None:
    no case run yet).

    Parameters
    ----------
    path : str or pathlib.Path
        A TOML case file.
    outcome_of : callable, optional
        ``outcome_of(name) -> str or None``.

    Returns
    -------
    list of dict
        The cases, each with ``cases_file`` (the file's resolved path).

    Raises
    ------
    BadInput
        Not UTF-8 TOML, a table or key the schema refuses, or two cases of one name.
    """
    path = Path(path)
    try:
        table = tomllib.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as err:
        raise BadInput(f"--cases {path}: not a text file (byte {err.start} is not UTF-8)") from None
    except tomllib.TOMLDecodeError as err:
        raise BadInput(f"--cases {path}: not valid TOML: {err}") from None
    unknown = [k for k in table if k != "case"]
    if unknown or not isinstance(table.get("case"), list):
        raise BadInput(f"--cases {path}: expected [[case]] tables only"
                         + (f", found key {', '.join(map(repr, unknown))}" if unknown else ""))
    cases = []
    for number, entry in enumerate(table["case"], 1):
        where = f"--cases {path}: case {number}"
        if not isinstance(entry, dict):
            raise BadInput(f"{where}: not a [[case]] table")
        for fields in _expand(entry, where):
            cases += [_initial_from(dict(case, cases_file=str(path.resolve())), path, where)
                      for case in _build(fields, where, outcome_of)]
    seen = set()
    for case in cases:
        if case["name"] in seen:
            raise BadInput(f"--cases {path}: two cases named {case['name']!r}")
        seen.add(case["name"])
    return cases


def rerun_command(case, runs):
    """The command that runs (or resumes) `case` again, as its run's provenance records it
    (--cases only for a case file other than the project's).

    Parameters
    ----------
    case : dict
        A loaded case.
    runs : str or pathlib.Path
        The runs folder (RUNS), written resolved.

    Returns
    -------
    str
    """
    source = Path(case.get("cases_file", PROJECT_CASES))
    file = "" if source == PROJECT_CASES else f" --cases {source}"
    return f"rheo dem campaign{file} --runs {Path(runs).resolve()} --case {case['name']}"


def select(cases, queue=None, names=None):
    """The cases of one queue (chute | shear | simple | all) and, if given, of these names
    or shell patterns (fnmatch: "hstop_t22_*" also takes a bisection's later trials).

    Parameters
    ----------
    cases : list of dict
    queue : str, optional
        A key of `queues`, "all" or None (both: every deck).
    names : list of str, optional
        Case names or fnmatch patterns.

    Returns
    -------
    list of dict
        In the order of ``cases``.

    Raises
    ------
    ValueError
        A name or pattern that matches no case of ``cases``, or none of the queue's (the
        selection would silently be empty).
    KeyError
        A queue that is not a key of `queues`.
    """
    selected = [c for c in cases if queue in (None, "all") or c["deck"] == queues()[queue]]
    if names:
        def matching(among):
            return [n for n in names if any(fnmatch.fnmatchcase(c["name"], n) for c in among)]
        unknown = sorted(set(names) - set(matching(cases)))
        if unknown:
            raise ValueError(f"unknown case(s) {unknown}; see `rheo dem campaign --list`")
        elsewhere = sorted(set(names) - set(matching(selected)))
        if elsewhere:
            raise ValueError(f"case(s) {elsewhere} are not in the queue {queue} (its deck "
                             f"{queues()[queue]}): drop --queue, or see `rheo dem campaign --list "
                             f"--queue {queue}`")
        selected = [c for c in selected if any(fnmatch.fnmatchcase(c["name"], n) for n in names)]
    return selected


def project_cases():
    """The project's own table (validation/campaigns/cases.toml), as `load` gives it
    (no workflow outcomes: each bisection's first trials only)."""
    return load(PROJECT_CASES)
