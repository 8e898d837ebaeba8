"""One DEM case as the scoring reads it: its provenance, its measurement (the depth
profile, bulk values or split-bottom field: validation.post.MEASUREMENTS) and thermo series,
by name (a processed case, dataset.load_case, or a run directory,
validation.scoring.pipeline.load_cases).

Units as in the data: lengths in d, velocities in √(gd), stresses in ρgd, angles in
degrees, times in √(d/g)."""
from dataclasses import dataclass, field
from pathlib import Path

from validation.post import MEASUREMENTS


def _entry(*path, doc):
    """A read-only property: the provenance's entry at ``path`` (its keys, outermost first)."""
    def read(case):
        value = case.provenance
        for key in path:
            value = value[key]
        return value
    return property(read, doc=doc)


_NOT_GIVEN = object()
"""DemCase's default of `profile`, `bulk` and `field`: not given (None given is "none")."""


@dataclass(frozen=True, init=False)
class DemCase:
    """A DEM case, a named result in the manner of SciPy's result objects: the records
    as read, with the provenance entries the scoring reads as properties, and each
    measurement's content (validation.post.MEASUREMENTS) as the attribute of its kind.

    Parameters
    ----------
    name : str
        The case's name (its folder).
    provenance : dict
        provenance.json as read (dem_inputs.engine.provenance): everything not promoted
        to a property is read from it.
    profile : dict or None, optional
        profile.json (a DepthProfile's fields: z in d, u in √(gd), stresses in ρgd); None
        without one (arrested, unsteady or simple-shear runs).
    thermo : dict or None, optional
        The thermo series by column, {column: list of float} (time in √(d/g), KE per
        grain in m g d); None where none was read.
    folder : pathlib.Path or None, optional
        Where it was read from (its processed folder or run directory); None for a case
        made in memory.
    bulk : dict or None, optional
        bulk.json of a homogeneous (simple-shear) case (validation.post.bulk: I, mu, phi
        with errors, pressure in ρgd, stiffness kn/(P d)); None without one.
    field : dict or None, optional
        field.json of a split-bottom case (validation.post.split_field.SplitField's
        fields: y' and z in d, u_x in √(gd), W in d, stresses in ρgd); None without one
        (other geometries, unsteady runs).
    measured : dict, optional
        {measurement kind: its file's content or None}, e.g. validation.campaigns.dataset.
        read_measured's; `profile`, `bulk` and `field` (the arguments' order before the
        registry) and `**kinds` (any registered kind by keyword) are given on top of it.

    Attributes
    ----------
    measured : dict
        {kind: content or None} of every registered kind; ``case.<kind>`` (case.profile,
        case.bulk, case.field, ...) reads it.

    Examples
    --------
    >>> case = DemCase("chute_t22_h9", {"deck": "chute", "status": "arrested",
    ...                                 "geometry": {"theta": 22.0, "h": 9.0}})
    >>> case.theta, case.status, case.profile is None
    (22.0, 'arrested', True)
    """

    name: str
    provenance: dict
    thermo: dict | None = field(default=None, repr=False)
    folder: Path | None = field(default=None, repr=False)
    measured: dict = field(default_factory=dict, repr=False)

    def __init__(self, name, provenance, profile=_NOT_GIVEN, thermo=None, folder=None, bulk=_NOT_GIVEN,
                 field=_NOT_GIVEN, measured=None, **kinds):
        unknown = [kind for kind in kinds if kind not in MEASUREMENTS]
        if unknown:
            raise TypeError(f"DemCase() got an unexpected keyword argument {unknown[0]!r}")
        given = {"profile": profile, "bulk": bulk, "field": field, **kinds}
        contents = {kind: None for kind in MEASUREMENTS} | (measured or {})
        contents |= {kind: value for kind, value in given.items() if value is not _NOT_GIVEN}
        for attribute, value in dict(name=name, provenance=provenance, thermo=thermo, folder=folder,
                                     measured=contents).items():
            object.__setattr__(self, attribute, value)   # frozen

    def __getattr__(self, name):
        """A registered measurement kind's content (case.profile, case.bulk, case.field,
        ...), None where the case has none."""
        if name in MEASUREMENTS:
            return self.__dict__.get("measured", {}).get(name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    deck = _entry("deck", doc="The deck's name, a key of dem_inputs.geometries.GEOMETRIES.")
    status = _entry("status", doc='The run\'s end: "finished" or "arrested" (a run directory\'s may be "running").')
    geometry = _entry("geometry", doc="The geometry as recorded: {theta (deg), h (d), p0 (ρgd), us (√(gd)), ...}.")
    theta = _entry("geometry", "theta", doc="The inclination in degrees (KeyError for a geometry without one).")
    h = _entry("geometry", "h", doc="The nominal thickness in d: grain volume / (φu × base area).")
    parameters = _entry("parameters", doc="The deck's variables as run, {name: value}, in the deck's units.")
    steady = _entry("steady", doc="The steady-state record: {reached, from_step (LAMMPS steps) or None, ...}.")
    steady_reached = _entry("steady", "reached", doc="Whether the run reached steady state (a bool).")

    @property
    def bisection(self):
        """The campaign's bisection-trial record (box in d, start, t_max in √(d/g)), or None."""
        return (self.provenance.get("campaign") or {}).get("bisection")
