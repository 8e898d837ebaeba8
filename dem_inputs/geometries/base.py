"""The geometry descriptor and its registry, and the input checks that geometries share.

Following MDAnalysis's readers, a subclass of :class:`Geometry` that defines ``deck`` is
entered in :data:`GEOMETRIES` under it when the class is defined.
"""
import math
from typing import NamedTuple

GEOMETRIES = {}
"""Every registered geometry descriptor (an instance) by its deck name, in definition order."""

MIN_BOX = 4.0        # d: a periodic box narrower than a few grains is not a granular flow
MIN_LAYER = 1.0      # d: a layer or bed thinner than one grain is no layer
MAX_GRAINS = 10**7
"""Most flowing grains the runner launches (in.build's nflow = phi h lx ly / grain volume):
the project's cases hold 10^3-10^4; 10^7 is a large cluster job, and a mistyped h or box
(h = 1e7: 10^9 grains) would only fail inside LAMMPS, after the launch."""


class Column(NamedTuple):
    """One column of a deck's thermo.csv: its name (the deck's `fix print` title), its
    description with its unit, and its Table Schema type."""
    name: str
    description: str
    type: str = "number"


THERMO_COMMON = (
    Column("step", "LAMMPS timestep", "integer"),
    Column("time", "time since the start of the production stage, sqrt(d/g)"),
    Column("ke", "translational kinetic energy per flowing grain, m g d"),
)
"""The thermo columns every deck writes first (validation.dataset.schemas requires them)."""
BASE_FORCES = (
    Column("base_fx", "x force of the flowing grains on the frozen base, m g"),
    Column("base_fy", "y force on the base, m g"),
    Column("base_fz", "z force on the base, m g"),
)
"""The thermo columns of a deck with a frozen base, after THERMO_COMMON."""


class Geometry:
    """A DEM geometry: its facts as class attributes, its checks and steady-state series as
    methods. A subclass that defines ``deck`` is registered (one instance) in
    :data:`GEOMETRIES` when it is defined.

    Attributes
    ----------
    deck : str
        Its name in provenance and code, and the key of :data:`GEOMETRIES`.
    deck_file : str
        Its LAMMPS deck in dem_inputs/ (``in.<deck>``), or an absolute path.
    cli_name, kind, queue : str
        Its name on the command line (``rheo dem run <cli_name>``), its case kind in a case
        file, and its ``rheo dem campaign --queue``.
    case : callable or None
        The constructor of its case kind, when the descriptor owns it (a method): its
        keyword arguments are the keys of the kind's [[case]] tables, and it returns the
        case (validation.campaigns.cases' module doc: ``name``, ``deck``, ``purpose``,
        ``steady_window`` in √(d/g), ``overrides``), deriving what it needs with
        dem_inputs.geometries.derivations. None: the kind is given by its deck variables,
        as ``kind = "deck"`` is, unless validation.campaigns.cases.KINDS has it.
    case_numbers : tuple of rheo_model.parameters.Parameter
        The numeric keys of its case kind that validation.campaigns.cases.NUMBERS lacks,
        each with its range and, as ``help``, its unit: a case file's value out of range is
        refused before anything is derived from it.
    with_base : bool
        A frozen rough base (atom type 2) under the flow, the box split in x and y only.
    profile : tuple or None
        (provenance geometry key of the profile's origin, direction): +1 a height above it,
        -1 a depth below it, in d; None for a bulk measurement (no depth profile).
    origin_series : str or None
        The thermo column whose mean over the steady window is the profile's origin (a
        moving wall: the plate's height, d), or None when the run's census fixes it (the
        base).
    angle : str or None
        The deck variable that tilts it (the chute's theta, degrees), if any.
    homogeneous : bool
        A homogeneous shear whose length is given as a strain (``--strain``).
    reads_initial : bool
        It can start from a configuration file (``--initial``).
    arrest_criteria : tuple of str
        The arrest tests (engine.monitor.ARREST_CRITERIA, ``--arrest``) its thermo output
        can decide: "ke" (every deck), "elastic" (a deck that prints the elastic energy).
    measurement : str
        What a finished run is processed into (validation.post.MEASUREMENTS): "profile"
        (depth profiles: ``profile`` is set), "bulk" (a homogeneous run's bulk values) or
        "field" (a 2D velocity field u_x(y, z): the split-bottom cell).
    model : type or None
        The rheo_model geometry that solves the same flow.
    tests : tuple of str
        The metric families (validation.scoring.verdict.FAMILIES) scored on it, or
        ("calibration",) for the material's μ(I).
    thermo_columns : tuple of Column
        The deck's thermo.csv columns in order (its `fix print` title, and the columns older
        versions of the deck wrote): the dataset's Table Schema of its thermo.csv is made
        from them (validation.dataset.schemas.thermo_schema).
    fluctuating : bool
        Its watched series wanders on scales as long as any affordable run (dem_inputs.
        engine.monitor.steady_state's accept_noisy): a window is steady when no drift
        beyond the tolerance is seen at 2σ, though the window cannot bound it to half the
        tolerance; the measurement's errors (block and realization) carry the wandering.
    """

    deck = None
    deck_file = None
    cli_name = None
    kind = None
    queue = None
    case = None
    case_numbers = ()
    with_base = False
    profile = None
    origin_series = None
    angle = None
    homogeneous = False
    reads_initial = False
    arrest_criteria = ("ke",)
    measurement = "profile"
    model = None
    tests = ()
    thermo_columns = THERMO_COMMON
    fluctuating = False

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("deck"):
            GEOMETRIES[cls.deck] = cls()

    def check(self, p):
        """ValueError naming the first of this geometry's deck variables `p` (typed) that is
        out of its range; the base class checks nothing.

        Parameters
        ----------
        p : dict
            Typed deck variables (engine.checks.check), in the decks' units.

        Raises
        ------
        ValueError
            A variable is out of its range (the message names it and the range).
        """

    def watched(self, rows, params):
        """The thermo series (arrays) whose steadiness defines the run's steady state.

        Parameters
        ----------
        rows : dict of str to numpy.ndarray
            Thermo columns by name (thermo.csv).
        params : dict
            The run's typed deck variables.

        Returns
        -------
        list of numpy.ndarray
            By default the KE per flowing grain, ``rows["ke"]`` (m g d).
        """
        return [rows["ke"]]

    def judged_rows(self, rows, params):
        """The thermo rows a steady window may hold (all of them by default).

        Parameters
        ----------
        rows : dict of str to numpy.ndarray
            Thermo columns by name.
        params : dict
            The run's typed deck variables.

        Returns
        -------
        dict of str to numpy.ndarray
            The same columns, cut to the rows that may be judged (here `rows` itself).
        """
        return rows

    def can_arrest(self, params):
        """Whether a run with deck variables `params` can come to rest (and be stopped there).

        Parameters
        ----------
        params : dict
            The run's typed deck variables.

        Returns
        -------
        bool
            False by default.
        """
        return False

    def scored_by(self, family):
        """Whether the metric family (or "calibration") is measured on this geometry.

        Parameters
        ----------
        family : str
            A metric family (validation.scoring.verdict.FAMILIES) or "calibration".

        Returns
        -------
        bool
            `family` is in :attr:`tests`.
        """
        return family in self.tests

    def __repr__(self):
        return f"<geometry {self.deck}>"


def geometry_of(deck):
    """The descriptor of `deck` (a provenance's "deck").

    Parameters
    ----------
    deck : str
        A deck name, a key of :data:`GEOMETRIES`.

    Returns
    -------
    Geometry
        The registered descriptor.

    Raises
    ------
    ValueError
        `deck` is not registered (the message names the choices).
    """
    if deck not in GEOMETRIES:
        raise ValueError(f"deck must be one of {', '.join(GEOMETRIES)}, got {deck!r}")
    return GEOMETRIES[deck]


def with_profiles():
    """The geometries whose runs have depth profiles (a `profile` origin and direction).

    Returns
    -------
    list of Geometry
        In definition order.
    """
    return [g for g in GEOMETRIES.values() if g.profile is not None]


def by_cli_name():
    """{command-line name: descriptor} of every geometry.

    Returns
    -------
    dict of str to Geometry
        Keyed by ``cli_name``, in definition order.
    """
    return {g.cli_name: g for g in GEOMETRIES.values()}


def require(ok, name, value, allowed):
    """Refuse a deck variable that is out of its range.

    Parameters
    ----------
    ok : bool
        Whether the value is allowed.
    name : str
        The variable's name, for the message.
    value
        Its value, for the message.
    allowed : str
        The allowed range, in words (with its unit).

    Raises
    ------
    ValueError
        ``not ok``: "{name} = {value} is outside the allowed range: {allowed}".
    """
    if not ok:
        raise ValueError(f"{name} = {value} is outside the allowed range: {allowed}")


def flowing_grains(p):
    """in.build's nflow: phi h lx ly over the mean volume of diameters uniform in
    [1 - poly/2, 1 + poly/2] d.

    Parameters
    ----------
    p : dict
        Typed deck variables with ``phi``, ``h``, ``lx``, ``ly`` (d) and ``poly``.

    Returns
    -------
    float
        The number of flowing grains (in.build rounds it; this does not).
    """
    return p["phi"] * p["h"] * p["lx"] * p["ly"] / (math.pi / 6 * (1 + p["poly"] ** 2 / 4))


def check_layer(p):
    """The variables of a layer on a frozen base (chute, plane shear under gravity).

    Parameters
    ----------
    p : dict
        Typed deck variables: ``h``, ``lx``, ``ly``, ``bin``, ``base_layers`` (the
        standard base's poured depth), ``base_slice_lo`` (d), ``settle_steps``,
        ``dump_every`` (steps) and, when both are given, ``phi`` and ``poly`` (then at
        most MAX_GRAINS flowing grains).

    Raises
    ------
    ValueError
        The first variable out of its range (the message names it and the range).
    """
    require(p["h"] >= MIN_LAYER, "h", p["h"], f"h >= {MIN_LAYER:g} d (at least one grain thick)")
    for name in ("lx", "ly"):
        require(p[name] >= MIN_BOX, name, p[name], f">= {MIN_BOX:g} d (a few grains)")
    if "phi" in p and "poly" in p:
        n = flowing_grains(p)
        require(n <= MAX_GRAINS, "h", p["h"],
                f"h x lx x ly with at most {MAX_GRAINS:.0e} grains (h = {p['h']:g} d in a "
                f"{p['lx']:g} x {p['ly']:g} d box holds {n:.3g})")
    require(p["settle_steps"] >= 0, "settle_steps", p["settle_steps"], ">= 0")
    require(p["dump_every"] >= 1, "dump_every", p["dump_every"], ">= 1")
    require(0 < p["bin"] <= p["h"], "bin", p["bin"], f"0 < bin <= h = {p['h']:g} d")
    require(p["base_layers"] >= 3, "base_layers", p["base_layers"],
            ">= 3 (the slice is cut from inside the packing)")
    top = p["base_layers"] - 1 - 1.2 - 0.5      # packing from the floor at z = -1 to layers - 1
    require(0.5 <= p["base_slice_lo"] <= top, "base_slice_lo", p["base_slice_lo"],
            f"0.5 <= base_slice_lo <= {top:.2f} d "
            "(a slice clear of the floor and of the packing's top)")
