"""Post-processing of the DEM runs (MDAnalysis) and their comparison with the models."""
