"""The test families, one module each (base.Family; registered by defining the class):
the concave profile and the surface speed, the stopping height, the flow rule, the shear
band, the ON-DEM benchmark. Families of other packages come in through the entry-point
group ``rheo.families`` (base.load_installed_families)."""
from validation.scoring.families.base import FAMILIES, Dataset, Drawing, Family, Scoring, load_installed_families
from validation.scoring.families import concave, hstop, flow_rule, shear_band, ondem  # noqa: F401 (registers them)

__all__ = ["FAMILIES", "Dataset", "Drawing", "Family", "Scoring", "load_installed_families"]
