"""Synthetic DEM outputs with known fields, for the tests and the benchmark.

They are written in the run directory contract of dem_inputs (a LAMMPS custom dump with
the columns of `validation.dumps.REQUIRED_COLUMNS` plus angular velocities, and a
provenance.json), so the post-processing reads them exactly as it reads real runs.
"""
import json
from pathlib import Path

import numpy as np

from validation.dumps import DUMP_NAME, PROVENANCE_NAME

COLUMNS = ("id type radius x y z vx vy vz omegax omegay omegaz "
           "c_sa[1] c_sa[2] c_sa[3] c_sa[4] c_sa[5] c_sa[6]")


def simple_cubic(nx, ny, nz, spacing=1.0, z0=0.0):
    """(n, 3) centres of a simple cubic lattice whose lowest layer is at height z0."""
    i, j, k = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    return np.column_stack([(i.ravel() + 0.5) * spacing, (j.ravel() + 0.5) * spacing,
                            z0 + k.ravel() * spacing])


def write_frame(f, step, box, positions, velocities, virial, radius=0.5, types=1):
    """Append one frame. box: (3, 2) lo/hi bounds; virial: (n, 6) c_sa values
    (LAMMPS sign: -stress * volume); radius, types: scalars or (n,) arrays."""
    n = len(positions)
    f.write(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\n"
            "ITEM: BOX BOUNDS pp pp fm\n")
    np.savetxt(f, box, fmt="%.10g")
    f.write(f"ITEM: ATOMS {COLUMNS}\n")
    table = np.column_stack([np.arange(1, n + 1), np.broadcast_to(types, n),
                             np.broadcast_to(radius, n), positions, velocities,
                             np.zeros((n, 3)), virial])
    np.savetxt(f, table, fmt=["%d", "%d"] + ["%.9g"] * 16)


def write_run(directory, frames, deck="chute", z_ref=0.0, status="finished",
              steady_from=0, reached=True):
    """A run directory with dump.lammpstrj from `frames` (an iterable of write_frame
    keyword dicts) and a provenance.json; returns its path."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    with open(directory / DUMP_NAME, "w") as f:
        for frame in frames:
            write_frame(f, **frame)
    key = "z_base" if deck == "chute" else "z_plate"
    provenance = {"deck": deck, "status": status, "dt": 1e-4,
                  "steady": {"reached": reached, "from_step": steady_from,
                             "criterion": "synthetic"},
                  "geometry": {key: z_ref}, "phi_for_stress_units": 0.6}
    (directory / PROVENANCE_NAME).write_text(json.dumps(provenance))
    return directory


def write_chunk(path, outputs):
    """A fix ave/chunk file; outputs: iterable of (step, z_centres, count, vx, density)."""
    with open(path, "w") as f:
        f.write("# Chunk-averaged data for fix prof and group flow\n"
                "# Timestep Number-of-chunks Total-count\n"
                "# Chunk Coord1 Ncount vx vy vz density/number\n")
        for step, z, count, vx, density in outputs:
            f.write(f"{step} {len(z)} {count.sum():g}\n")
            for k, row in enumerate(zip(z, count, vx, density), 1):
                f.write(f"  {k} {row[0]:.6g} {row[1]:.9g} {row[2]:.9g} 0 0 {row[3]:.9g}\n")
