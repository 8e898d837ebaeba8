"""What a run records about itself next to its outputs (provenance.json), and reading it
back. Lengths in d, times in sqrt(d/g), steps in LAMMPS timesteps, wall times in s; the
deck variables as the decks take them (stresses in rho g d, angles in degrees)."""
import json
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import numpy as np

from dem_inputs.decks import contact_set_of
from dem_inputs.engine.errors import BadInput
from dem_inputs.engine.roughness import roughness
from rheo_model.units import LAMMPS_UNITS, PHI_UNITS

TOP_LAYER = 0.5   # d: depth below the highest base centre that counts as the base's top layer
PACKAGES = ("lammps", "mpich", "numpy", "MDAnalysis", "rheo-harness")  # versions recorded


HARNESS = Path(__file__).resolve().parents[2]
"""The harness's source tree (a git checkout, or an installed copy without .git)."""


def read(path):
    """The provenance dict in `path`, or None if there is no such file; BadInput naming
    the file when it is not UTF-8 JSON holding an object.

    Parameters
    ----------
    path : str or pathlib.Path
        A provenance.json.

    Returns
    -------
    dict or None

    Raises
    ------
    BadInput
        Not UTF-8 JSON, or not an object with a string ``status``.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        return None
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise BadInput(f"{path}: not a provenance file (not UTF-8 JSON: {err})") from None
    if not isinstance(data, dict) or not isinstance(data.get("status"), str):
        raise BadInput(f"{path}: not a provenance file (a JSON {type(data).__name__}, "
                       "not an object with a status)")
    return data


def harness_revision():
    """{"revision": the harness's git commit, "dirty": whether tracked files differ from
    it}, both None where the harness is not a git checkout (or git is missing).

    Returns
    -------
    dict
        ``revision`` (str or None) and ``dirty`` (bool or None) of HARNESS.
    """
    def git(*args):
        return subprocess.run(["git", "-C", str(HARNESS), *args], capture_output=True, text=True,
                              timeout=30, check=True).stdout.strip()
    try:
        return {"revision": git("rev-parse", "HEAD"),
                "dirty": bool(git("status", "--porcelain", "--untracked-files=no"))}
    except (OSError, subprocess.SubprocessError):
        return {"revision": None, "dirty": None}


def package_versions():
    """The versions of Python and of PACKAGES.

    Returns
    -------
    dict of str to str or None
        ``python`` and each of PACKAGES, None for a package that is not installed.
    """
    versions = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def dump_census(path):
    """From the first frame of a dump: atom counts per type, the base's top height and its
    roughness (dem_inputs.engine.roughness).

    z_base (d) is the mean centre height of the base's top layer, the base grains (type 2)
    within TOP_LAYER of the highest base centre: the model's z = 0. On the project's sparse
    base these are its random monolayer (centres in [0.8, 1.2] d; the flat layer sits at
    z = 0); on a slice of a packing (the standard and ON-DEM bases), its top half-diameter.

    Parameters
    ----------
    path : str or pathlib.Path
        A LAMMPS text dump (dump.lammpstrj) whose atom columns include type, x, y, z and
        radius among its first six.

    Returns
    -------
    dict or None
        ``n_flow``, ``n_base``, ``n_plate`` (atoms of types 1, 2, 3), ``z_base`` (d) and
        ``base_roughness`` (roughness.roughness of the base grains in the frame's x and y
        bounds); None when the dump holds no frame.
    """
    with open(path) as f:
        for line in f:
            if line.startswith("ITEM: NUMBER OF ATOMS"):
                n = int(next(f))
            if line.startswith("ITEM: BOX BOUNDS"):
                box = [float(v) for _ in range(2) for v in next(f).split()[:2]]
            if line.startswith("ITEM: ATOMS"):
                columns = line.split()[2:]
                rows = np.array([next(f).split()[:6] for _ in range(n)], dtype=float)
                break
        else:
            return None
    col = {name: rows[:, columns.index(name)] for name in ("type", "x", "y", "z", "radius")}
    base = col["type"] == 2
    top = base & (col["z"] > col["z"][base].max() - TOP_LAYER)
    centres = np.column_stack([col["x"], col["y"], col["z"]])[base]
    return {"n_flow": int(np.sum(col["type"] == 1)), "n_base": int(np.sum(base)),
            "n_plate": int(np.sum(col["type"] == 3)), "z_base": float(col["z"][top].mean()),
            "base_roughness": roughness(centres, col["radius"][base], box)}


def _initial_source(path):
    """The first line of a chute's initial data file (dem_inputs.engine.initial writes its source
    and the source's SHA-256 there), or None for a built start."""
    if not path or path == "none":
        return None
    with open(path) as f:
        return f.readline().lstrip("# ").strip()


def record(deck, params, cores, lammps_version, deck_sha256, command_line):
    """The provenance of a new run, before it starts (status 'running').

    Parameters
    ----------
    deck : str
    params : dict
        Its typed deck variables (with ``seed`` and ``dt``).
    cores : int
        MPI ranks.
    lammps_version : int
    deck_sha256 : str
    command_line : str or None
        Recorded as given; None records this process's sys.argv.

    Returns
    -------
    dict
        With ``geometry``: lx, ly, h, z_base, z_plate (d), theta (degrees), p0 (rho g d),
        us (sqrt(g d)), mu0; ``dt`` (sqrt(d/g)); ``wall_time_s`` (s).
    """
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
        "contact_set": contact_set_of(params, deck),
        "initial_source": _initial_source(params.get("initial")),
        "geometry": {"lx": params.get("lx"), "ly": params.get("ly"), "z_base": None, "z_plate": None,
                     "theta": params.get("theta"), "h": params.get("h"), "p0": params.get("p0"),
                     "inertial_number": params.get("inertial_number"),
                     "mu0": params.get("mu0") if params.get("drive") == "stress" else None,
                     "us": params.get("us") if params.get("drive") == "velocity" else None},
        "dt": params["dt"],
        "units": LAMMPS_UNITS,
        "phi_for_stress_units": params.get("phi", PHI_UNITS),
        "last_step": None,
        "segments": [],
        "versions": package_versions(),
        "harness": harness_revision(),
        "platform": platform.platform(),
        "command_line": command_line or " ".join(sys.argv),
    }
