"""One DEM case as the scoring reads it: its provenance, depth profile (or split-bottom
field) and thermo series,
by name (a processed case, dataset.load_case, or a run directory,
validation.scoring.pipeline.load_cases).

Units as in the data: lengths in d, velocities in √(gd), stresses in ρgd, angles in
degrees, times in √(d/g)."""
from dataclasses import dataclass, field
from pathlib import Path


def _entry(*path, doc):
    """A read-only property: the provenance's entry at ``path`` (its keys, outermost first)."""
    def read(case):
        value = case.provenance
        for key in path:
            value = value[key]
        return value
    return property(read, doc=doc)


@dataclass(frozen=True)
class DemCase:
    """A DEM case, a named result in the manner of SciPy's result objects: the records
    as read, with the provenance entries the scoring reads as properties.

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

    Examples
    --------
    >>> case = DemCase("chute_t22_h9", {"deck": "chute", "status": "arrested",
    ...                                 "geometry": {"theta": 22.0, "h": 9.0}})
    >>> case.theta, case.status, case.profile is None
    (22.0, 'arrested', True)
    """

    name: str
    provenance: dict
    profile: dict | None = field(default=None, repr=False)
    thermo: dict | None = field(default=None, repr=False)
    folder: Path | None = field(default=None, repr=False)
    bulk: dict | None = field(default=None, repr=False)
    field: dict | None = field(default=None, repr=False)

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
