"""Post-processing of DEM runs (MDAnalysis): dumps and contacts, depth profiles and their
in-situ counterparts, the simple-shear bulk, and the numbers read off chute and plate
profiles. Reads run directories; knows nothing of cases, calibration or scoring."""
