"""LAMMPS decks for the DEM reference runs and the engine (dem_inputs.engine) that launches and watches them.

The decks (`in.chute`, `in.shear_gravity`, `in.simple_shear`, with the shared includes
listed in ``decks.INCLUDES``: `in.build`, `in.settings`, `in.contact`, `in.output`,
`in.plate`, ...) are plain LAMMPS input; see README.md here for their variables and the
run-directory layout the runner writes. Each geometry's facts live in
dem_inputs.geometries. Units throughout (LAMMPS ``units lj``, rheo_model.units): lengths
in grain diameters d, velocities in sqrt(g d), times in sqrt(d/g), forces in m g (m = 1,
the mass of a grain of diameter d), energies per grain in m g d, steps are LAMMPS
timesteps, angles in degrees; stresses in rho g d with rho = phi_u rho_p = 0.6 rho_p where
the text says so, else LAMMPS's own m g/d^2.
"""
