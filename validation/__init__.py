"""Validation of the continuum laws against DEM, in three layers, each importing only the
ones below it: post (run directories to profiles and bulk numbers), campaigns (cases, jobs,
the dataset) and scoring (calibration, metrics, verdict, report)."""
