"""The DEM geometries: one descriptor per geometry, registered by defining its class.

Each module here defines one :class:`~dem_inputs.geometries.base.Geometry` subclass with
its facts: the deck it runs, its names on the command line, in the case table and as a
campaign queue, its case kind, its input checks, the series that decide its steady state,
whether it can arrest, the origin and direction of its depth profiles (or a bulk
measurement), its model geometry and the tests that score it. Every module of this package
is imported here, in the order of their names (as validation.scoring.families does), so
adding a geometry is one module here plus its deck (plus a model geometry in rheo_model
where the solver lacks one); the modules that define no descriptor (base, derivations)
register nothing.
"""
import importlib
import pkgutil

from dem_inputs.geometries.base import GEOMETRIES, Geometry, by_cli_name, geometry_of, with_profiles


def import_all():
    """Import every module of this package (on its ``__path__``), in the order of their names:
    defining a descriptor class registers it in :data:`GEOMETRIES`; a module imported before
    is not run again."""
    for name in sorted(m.name for m in pkgutil.iter_modules(__path__)):
        importlib.import_module(f"{__name__}.{name}")


import_all()

__all__ = ["GEOMETRIES", "Geometry", "by_cli_name", "geometry_of", "import_all", "with_profiles"]
