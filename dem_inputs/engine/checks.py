"""Reject impossible DEM input before launching LAMMPS, with the reason.

`check(deck, params, cores)` takes the deck's variables (strings or numbers, as in
`decks.defaults`) and returns them typed, after the checks every deck shares and its
geometry's own (dem_inputs.geometries); `processor_grid` splits the box for MPI. The
variables are in the decks' units (their comments): lengths in d, times in sqrt(d/g),
steps are LAMMPS timesteps, kn in m g/d, gamman in sqrt(g/d), angles in degrees,
stresses in rho g d.
"""
import math

from dem_inputs.decks import RUNNER_VARIABLES
from dem_inputs.geometries import geometry_of
from dem_inputs.geometries.base import require

MIN_SUBDOMAIN = 2.0  # d: an MPI sub-domain must exceed the ghost cut-off (d_max + skin 0.2)
MIN_STEPS_PER_CONTACT = 10  # at least this many time steps per binary contact (contact_time)

INTEGERS = ("seed", "settle_steps", "steps", "thermo_every", "dump_every",
            "profile_every", "profile_sample", "restart_every", "n_grains", "compact_steps",
            "deform_every", "base_layers", "base_settle_steps")
CHOICES = {"contact": ("hooke", "hertz"),
           "damping": ("mass_velocity", "viscoelastic", "velocity", "tsuji"),
           "drive": ("velocity", "stress"), "base": ("standard", "sparse"),
           "control": ("pressure", "volume")}


def _typed(params):
    typed = {}
    for name, value in params.items():
        if name in CHOICES or name in RUNNER_VARIABLES + ("initial",):
            typed[name] = value
            continue
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a number, got {value!r}") from None
        if not math.isfinite(number):  # inf or nan would reach LAMMPS and fail there
            raise ValueError(f"{name} = {value} is outside the allowed range: a finite number")
        if name in INTEGERS:
            if number != int(number):
                raise ValueError(f"{name} must be an integer, got {value!r}")
            number = int(number)
        typed[name] = number
    return typed


def contact_time(p):
    """Duration of a binary Hookean contact between the lightest grains, sqrt(d/g).

    The lightest grains have diameter 1 - poly/2 d (mass (1 - poly/2)^3 m), their reduced
    mass is half that; the damped half-period is pi / sqrt(kn/m_eff - gamman^2/4).

    Parameters
    ----------
    p : dict
        Typed deck variables with ``poly``, ``kn`` (m g/d) and ``gamman`` (sqrt(g/d), per
        reduced mass).

    Returns
    -------
    float
        The contact duration, sqrt(d/g); inf when the contact is overdamped.
    """
    m_eff = (1 - p["poly"] / 2) ** 3 / 2
    omega2 = p["kn"] / m_eff - p["gamman"] ** 2 / 4
    return math.pi / math.sqrt(omega2) if omega2 > 0 else math.inf


def processor_grid(lx, ly, cores):
    """(px, py) with px*py = cores and sub-domains at least MIN_SUBDOMAIN wide, or None.

    Parameters
    ----------
    lx, ly : float
        The box's lengths in x and y, d (z is never split).
    cores : int
        MPI ranks.

    Returns
    -------
    tuple of int or None
        Of the grids that fit, the one whose sub-domains are closest to square (smallest
        |log((lx/px) / (ly/py))|); None when none fits.
    """
    grids = [(px, cores // px) for px in range(1, cores + 1) if cores % px == 0]
    grids = [(px, py) for px, py in grids if lx / px >= MIN_SUBDOMAIN and ly / py >= MIN_SUBDOMAIN]
    return min(grids, key=lambda g: abs(math.log((lx / g[0]) / (ly / g[1])))) if grids else None


def check(deck, params, cores=1):
    """Typed parameters, or ValueError naming the first impossible one and its range.

    Parameters
    ----------
    deck : str
    params : dict
        The deck's variables, strings or numbers (as decks.defaults gives them).
    cores : int, optional
        MPI ranks; the box must split into that many sub-domains (processor_grid).

    Returns
    -------
    dict
        int for INTEGERS, float for other numbers; choices, initial, runner's as given.

    Raises
    ------
    ValueError
        An unknown deck, a value that is not a finite number (or integer), or the first
        out of range: the choices, the geometry's checks, then the shared ones.
    """
    p = _typed(params)
    for name, allowed in CHOICES.items():
        if name in p:
            require(p[name] in allowed, name, p[name], " or ".join(allowed))
    geometry_of(deck).check(p)
    require(0 < p["phi"] < 0.74, "phi", p["phi"], "0 < phi < 0.74")
    require(0 <= p["poly"] <= 0.5, "poly", p["poly"], "0 <= poly <= 0.5")
    require(p["kn"] > 0, "kn", p["kn"], "kn > 0 (m g/d)")
    require(p["gamman"] >= 0, "gamman", p["gamman"], "gamman >= 0 (sqrt(g/d))")
    require(p["gammat_gamman"] >= 0, "gammat_gamman", p["gammat_gamman"], ">= 0")
    require(p["mu"] >= 0, "mu", p["mu"], "mu >= 0")
    require(p["seed"] > 0, "seed", p["seed"], "a positive integer")
    limit = contact_time(p) / MIN_STEPS_PER_CONTACT if p["contact"] == "hooke" else math.inf
    require(0 < p["dt"] <= limit, "dt", p["dt"],
             f"0 < dt <= {limit:.3g} sqrt(d/g) ({MIN_STEPS_PER_CONTACT} steps per contact)")
    for name in ("steps", "thermo_every", "profile_sample", "restart_every"):
        require(p[name] >= 1, name, p[name], ">= 1")
    require(p["profile_every"] % p["profile_sample"] == 0, "profile_every", p["profile_every"],
             f"a multiple of profile_sample = {p['profile_sample']}")
    require(cores >= 1, "cores", cores, ">= 1")
    if "lx" in p and processor_grid(p["lx"], p["ly"], cores) is None:
        most = int(p["lx"] // MIN_SUBDOMAIN) * int(p["ly"] // MIN_SUBDOMAIN)
        raise ValueError(
            f"cores = {cores} cannot split a {p['lx']:g} x {p['ly']:g} d box into px x py "
            f"sub-domains of at least {MIN_SUBDOMAIN:g} d (z is not split): use at most {most} "
            "cores, as a product px*py with px <= lx/2 and py <= ly/2")
    return p
