"""The `rheo` command line: a thin layer over rheo_model, dem_inputs and validation."""
