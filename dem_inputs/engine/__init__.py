"""The DEM execution engine: input checks, launching LAMMPS (lammps module, lmp, mpiexec,
srun), watching a run (progress, steady state, arrest), its run directory, provenance and
restarts. The decks it runs live one level up, in dem_inputs/."""
