"""Scoring: calibration of every law on the material, the comparison metrics (comparison,
flow_rule), the ON-DEM outcomes (ondem), the verdict, the report and its figures."""
