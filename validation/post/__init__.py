"""Post-processing of DEM runs (MDAnalysis): dumps and contacts, depth profiles and their
in-situ counterparts, the simple-shear bulk, the split-bottom field, and the numbers read
off chute and plate profiles. Reads run directories; knows nothing of cases, calibration or
scoring.

:data:`MEASUREMENTS` maps a geometry's ``measurement`` (dem_inputs.geometries.base.Geometry)
to what a finished run of it is processed into (validation.campaigns.jobs.process_case),
and what the cases, the dataset, its schemas and the CLI need of it: the descriptor in
validation.post.measurement, one module per kind in validation.post.measurements. The
modules behind each entry are imported when it is used (MDAnalysis takes seconds).
"""
from validation.post import measurements  # noqa: F401  (registers the kinds)
from validation.post.measurement import MEASUREMENTS, Command, Measurement, Option

__all__ = ["MEASUREMENTS", "Command", "Measurement", "Option"]
