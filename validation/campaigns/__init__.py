"""DEM campaigns: the case table (cases.toml, cases), the job engine that runs and processes
cases (jobs), the committed dataset (dataset), hstop bisections (bisection), the
numerical-convergence study (convergence) and the report's staged output folder (staging)."""
