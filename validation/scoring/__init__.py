"""Scoring: calibration of every law on the material, the comparison metrics, the verdict,
the report and its figures."""
