"""DEM campaigns: the case table (cases.toml), the job engine that runs and processes
cases (jobs), the committed dataset (dataset, staging) and the numerical-convergence study."""
