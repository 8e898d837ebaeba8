"""Reject impossible DEM input before launching LAMMPS, with the reason.

`check(deck, params, cores)` takes the deck's variables (strings or numbers, as in
`decks.defaults`) and returns them typed; `processor_grid` splits the box for MPI.
"""
import math

from dem_inputs.decks import RUNNER_VARIABLES

MIN_BOX = 4.0        # d: a periodic box narrower than a few grains is not a granular flow
MIN_SUBDOMAIN = 2.0  # d: an MPI sub-domain must exceed the ghost cut-off (d_max + skin 0.2)
MIN_STEPS_PER_CONTACT = 10
MIN_LAYER = 1.0      # d: a layer or bed thinner than one grain is no layer
MAX_GRAINS = 10**7
"""Most flowing grains the runner launches (in.build's nflow = phi h lx ly / grain volume):
the project's cases hold 10^3-10^4; 10^7 is a large cluster job, and a mistyped h or box
(h = 1e7: 10^9 grains) would only fail inside LAMMPS, after the launch."""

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


def _require(ok, name, value, allowed):
    if not ok:
        raise ValueError(f"{name} = {value} is outside the allowed range: {allowed}")


def contact_time(p):
    """Duration of a binary Hookean contact between the lightest grains, sqrt(d/g)."""
    m_eff = (1 - p["poly"] / 2) ** 3 / 2
    omega2 = p["kn"] / m_eff - p["gamman"] ** 2 / 4
    return math.pi / math.sqrt(omega2) if omega2 > 0 else math.inf


def processor_grid(lx, ly, cores):
    """(px, py) with px*py = cores and sub-domains at least MIN_SUBDOMAIN wide, or None."""
    grids = [(px, cores // px) for px in range(1, cores + 1) if cores % px == 0]
    grids = [(px, py) for px, py in grids if lx / px >= MIN_SUBDOMAIN and ly / py >= MIN_SUBDOMAIN]
    return min(grids, key=lambda g: abs(math.log((lx / g[0]) / (ly / g[1])))) if grids else None


def _check_chute(p):
    _require(0 < p["theta"] < 90, "theta", p["theta"], "0 < theta < 90 degrees")


def _check_shear_gravity(p):
    _require(p["p0"] > 0, "p0", p["p0"], "p0 > 0 (rho g d)")
    if p["drive"] == "stress":
        _require(0 <= p["mu0"] < 1, "mu0", p["mu0"], "0 <= mu0 < 1 with a stress drive")
    else:
        _require(p["us"] >= 0, "us", p["us"], "us >= 0 (sqrt(g d))")


def flowing_grains(p):
    """in.build's nflow: phi h lx ly over the mean volume of diameters uniform in
    [1 - poly/2, 1 + poly/2] d."""
    return p["phi"] * p["h"] * p["lx"] * p["ly"] / (math.pi / 6 * (1 + p["poly"] ** 2 / 4))


def _check_layer(p):
    """The variables of a layer on a frozen base (chute, plane shear under gravity)."""
    _require(p["h"] >= MIN_LAYER, "h", p["h"], f"h >= {MIN_LAYER:g} d (at least one grain thick)")
    for name in ("lx", "ly"):
        _require(p[name] >= MIN_BOX, name, p[name], f">= {MIN_BOX:g} d (a few grains)")
    if "phi" in p and "poly" in p:
        n = flowing_grains(p)
        _require(n <= MAX_GRAINS, "h", p["h"],
                 f"h x lx x ly with at most {MAX_GRAINS:.0e} grains (h = {p['h']:g} d in a "
                 f"{p['lx']:g} x {p['ly']:g} d box holds {n:.3g})")
    _require(p["settle_steps"] >= 0, "settle_steps", p["settle_steps"], ">= 0")
    _require(p["dump_every"] >= 1, "dump_every", p["dump_every"], ">= 1")
    _require(0 < p["bin"] <= p["h"], "bin", p["bin"], f"0 < bin <= h = {p['h']:g} d")
    _require(p["base_layers"] >= 3, "base_layers", p["base_layers"],
             ">= 3 (the slice is cut from inside the packing)")
    top = p["base_layers"] - 1 - 1.2 - 0.5      # packing from the floor at z = -1 to layers - 1
    _require(0.5 <= p["base_slice_lo"] <= top, "base_slice_lo", p["base_slice_lo"],
             f"0.5 <= base_slice_lo <= {top:.2f} d "
             "(a slice clear of the floor and of the packing's top)")


MAX_INERTIAL_NUMBER = 1.0
"""Above I ~ 1 a sheared packing is a dilute gas, not a dense flow."""
MIN_GRAINS = 200
"""A periodic box of fewer grains is only ~5 d wide: narrower than the correlation length
of dense shear (a few d)."""


def _check_simple_shear(p):
    _require(p["p0"] > 0, "p0", p["p0"], "p0 > 0 (rho g d)")
    _require(0 < p["inertial_number"] <= MAX_INERTIAL_NUMBER, "inertial_number",
             p["inertial_number"], f"0 < I <= {MAX_INERTIAL_NUMBER:g}")
    _require(p["n_grains"] >= MIN_GRAINS, "n_grains", p["n_grains"], f">= {MIN_GRAINS}")
    _require(p["gain"] > 0, "gain", p["gain"], "gain > 0 (1/sqrt(d/g))")
    for name in ("compact_steps", "deform_every"):
        _require(p[name] >= 1, name, p[name], ">= 1")
    _require(p["thermo_every"] % p["deform_every"] == 0, "thermo_every", p["thermo_every"],
             f"a multiple of deform_every = {p['deform_every']}")
    if p["control"] == "volume":
        _require(0.3 < p["phi_target"] < 0.74, "phi_target", p["phi_target"],
                 "0.3 < phi_target < 0.74 with control = volume (the pressure-controlled run's mean phi)")


DECK_CHECKS = {"chute": (_check_chute, _check_layer),
               "shear_gravity": (_check_shear_gravity, _check_layer),
               "simple_shear": (_check_simple_shear,)}


def check(deck, params, cores=1):
    """Typed parameters, or ValueError naming the first impossible one and its range."""
    p = _typed(params)
    for name, allowed in CHOICES.items():
        if name in p:
            _require(p[name] in allowed, name, p[name], " or ".join(allowed))
    for deck_check in DECK_CHECKS[deck]:
        deck_check(p)
    _require(0 < p["phi"] < 0.74, "phi", p["phi"], "0 < phi < 0.74")
    _require(0 <= p["poly"] <= 0.5, "poly", p["poly"], "0 <= poly <= 0.5")
    _require(p["kn"] > 0, "kn", p["kn"], "kn > 0 (m g/d)")
    _require(p["gamman"] >= 0, "gamman", p["gamman"], "gamman >= 0 (sqrt(g/d))")
    _require(p["gammat_gamman"] >= 0, "gammat_gamman", p["gammat_gamman"], ">= 0")
    _require(p["mu"] >= 0, "mu", p["mu"], "mu >= 0")
    _require(p["seed"] > 0, "seed", p["seed"], "a positive integer")
    limit = contact_time(p) / MIN_STEPS_PER_CONTACT if p["contact"] == "hooke" else math.inf
    _require(0 < p["dt"] <= limit, "dt", p["dt"],
             f"0 < dt <= {limit:.3g} sqrt(d/g) ({MIN_STEPS_PER_CONTACT} steps per contact)")
    for name in ("steps", "thermo_every", "profile_sample", "restart_every"):
        _require(p[name] >= 1, name, p[name], ">= 1")
    _require(p["profile_every"] % p["profile_sample"] == 0, "profile_every", p["profile_every"],
             f"a multiple of profile_sample = {p['profile_sample']}")
    _require(cores >= 1, "cores", cores, ">= 1")
    if "lx" in p and processor_grid(p["lx"], p["ly"], cores) is None:
        most = int(p["lx"] // MIN_SUBDOMAIN) * int(p["ly"] // MIN_SUBDOMAIN)
        raise ValueError(
            f"cores = {cores} cannot split a {p['lx']:g} x {p['ly']:g} d box into px x py "
            f"sub-domains of at least {MIN_SUBDOMAIN:g} d (z is not split): use at most {most} "
            "cores, as a product px*py with px <= lx/2 and py <= ly/2")
    return p
