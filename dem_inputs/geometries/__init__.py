"""The DEM geometries: one descriptor per geometry, registered by defining its class.

Each module here defines one :class:`~dem_inputs.geometries.base.Geometry` subclass with
its facts: the deck it runs, its names on the command line, in the case table and as a
campaign queue, its input checks, the series that decide its steady state, whether it can
arrest, the origin and direction of its depth profiles (or a bulk measurement), its model
geometry and the tests that score it. Adding a geometry is one module here plus its deck
(plus a model geometry in rheo_model where the solver lacks one).
"""
from dem_inputs.geometries.base import GEOMETRIES, Geometry, by_cli_name, geometry_of, with_profiles
from dem_inputs.geometries import chute, shear_gravity, simple_shear, split_bottom  # noqa: F401  (registers them)

__all__ = ["GEOMETRIES", "Geometry", "by_cli_name", "geometry_of", "with_profiles"]
