"""The test families, one module each (base.Family; registered by defining the class):
the concave profile and the surface speed, the stopping height, the flow rule, the shear
band, the ON-DEM benchmark. Every module of this package is imported here, in the order
of their names, so that a new family is one new module and nothing else; families of
other packages come in through the entry-point group ``rheo.families``
(base.load_installed_families)."""
import importlib
import pkgutil

from validation.scoring.families.base import FAMILIES, Dataset, Drawing, Family, Scoring, load_installed_families

for _module in sorted(m.name for m in pkgutil.iter_modules(__path__)):
    importlib.import_module(f"{__name__}.{_module}")   # defining its classes registers them

__all__ = ["FAMILIES", "Dataset", "Drawing", "Family", "Scoring", "load_installed_families"]
