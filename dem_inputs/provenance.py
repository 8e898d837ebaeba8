"""What a run records about itself next to its outputs (provenance.json)."""
import platform
import sys
from importlib import metadata

import numpy as np

UNITS = "lj: d=1, g=1, rho_p=6/pi, m=1"
PHI_FOR_STRESS_UNITS = 0.6
PACKAGES = ("lammps", "mpich", "numpy", "MDAnalysis", "rheo-harness")


def package_versions():
    versions = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def dump_census(path):
    """From the first frame of a dump: atom counts per type and the base's top height.

    z_base (d) is the mean centre height of the base's random top layer (type 2 grains
    above z = 0.5 d; the flat layer sits at z = 0): the model's z = 0.
    """
    with open(path) as f:
        for line in f:
            if line.startswith("ITEM: NUMBER OF ATOMS"):
                n = int(next(f))
            if line.startswith("ITEM: ATOMS"):
                columns = line.split()[2:]
                rows = np.array([next(f).split()[:6] for _ in range(n)], dtype=float)
                break
        else:
            return None
    kind, z = rows[:, columns.index("type")], rows[:, columns.index("z")]
    top = (kind == 2) & (z > 0.5)
    return {"n_flow": int(np.sum(kind == 1)), "n_base": int(np.sum(kind == 2)),
            "n_plate": int(np.sum(kind == 3)), "z_base": float(z[top].mean())}


def record(deck, params, cores, lammps_version, deck_sha256, command_line):
    """The provenance of a new run, before it starts (status 'running')."""
    return {
        "deck": deck,
        "parameters": params,
        "seed": params["seed"],
        "lammps_version": lammps_version,
        "deck_sha256": deck_sha256,
        "cores": cores,
        "wall_time_s": 0.0,
        "status": "running",
        "message": "",
        "steady": {"reached": False, "from_step": None, "criterion": ""},
        "geometry": {"lx": params["lx"], "ly": params["ly"], "z_base": None, "z_plate": None,
                     "theta": params.get("theta"), "h": params["h"], "p0": params.get("p0"),
                     "mu0": params.get("mu0") if params.get("drive") == "stress" else None,
                     "us": params.get("us") if params.get("drive") == "velocity" else None},
        "dt": params["dt"],
        "units": UNITS,
        "phi_for_stress_units": PHI_FOR_STRESS_UNITS,
        "last_step": None,
        "segments": [],
        "versions": package_versions(),
        "platform": platform.platform(),
        "command_line": command_line or " ".join(sys.argv),
    }
