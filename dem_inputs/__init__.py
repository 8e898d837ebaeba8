"""LAMMPS decks for the DEM reference runs and the engine (dem_inputs.engine) that launches and watches them.

The decks (`in.chute`, `in.shear_gravity`, with the shared includes `in.build`,
`in.settings`, `in.output`, `in.plate`) are plain LAMMPS input; see README.md here for
their variables and the run-directory layout the runner writes. Units throughout: lengths
in grain diameters d, times in sqrt(d/g), forces in m g (m = grain mass = 1), stresses
in rho g d with rho = phi_u rho_p (rheo_model.units) where the text says so.
"""
