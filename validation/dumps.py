"""Opening DEM outputs: a LAMMPS custom dump (checked) and the run directory around it.

A dump is scanned once, cheaply, before MDAnalysis reads it (`scan_dump`): the scan
checks every frame's header, finds an incomplete last frame (which MDAnalysis would drop
without a word) and records each frame's step and box bounds. The box bounds are needed
because MDAnalysis shifts every frame so that the box's lower corner is at 0: the
LAMMPS coordinate of an atom is ``ts.positions + box_lo[frame]``.

Units: none are converted. LAMMPS `units lj` with grain diameter d = 1, g = 1 and grain
density rho_p = 6/pi: lengths in d, velocities in sqrt(g d), times in sqrt(d/g).
"""
from dataclasses import dataclass
from itertools import islice
import json
from pathlib import Path
import warnings

import numpy as np

DUMP_NAME = "dump.lammpstrj"
PROVENANCE_NAME = "provenance.json"
INSITU_NAME = "profile.chunk"
STRESS_COLUMNS = tuple(f"c_sa[{k}]" for k in range(1, 7))  # xx yy zz xy xz yz
REQUIRED_COLUMNS = ("id", "type", "radius", "x", "y", "z", "vx", "vy", "vz") + STRESS_COLUMNS
GEOMETRIES = ("chute", "shear_gravity")


@dataclass(frozen=True)
class DumpIndex:
    """What one pass over a dump's headers found.

    path: the dump; n_atoms; columns: the ATOMS header's column names;
    steps: (n_frames,) LAMMPS step of each complete frame;
    box_lo, box_hi: (n_frames, 3) box bounds of each frame in LAMMPS coordinates (d);
    dropped_incomplete_frame: True when an incomplete last frame was found and left out
    (only with ``allow_truncated=True``; otherwise that is an error).
    """

    path: Path
    n_atoms: int
    columns: tuple
    steps: np.ndarray
    box_lo: np.ndarray
    box_hi: np.ndarray
    dropped_incomplete_frame: bool

    @property
    def n_frames(self):
        return len(self.steps)


def scan_dump(path, allow_truncated=False):
    """Check a LAMMPS text dump frame by frame and index its headers.

    Raises ValueError naming the frame when a header is not where it should be, the atom
    count or the columns change, the box is triclinic, or the last frame is incomplete
    (unless `allow_truncated`, which drops that frame and says so in the index).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no dump file at {path}")
    steps, lo, hi = [], [], []
    columns = n_atoms = None
    truncated = False
    with open(path, "rb") as f:
        while True:
            header = list(islice(f, 9))
            if not header:
                break
            frame = len(steps)
            if len(header) < 9:
                truncated = True
                break
            try:
                step, n, bounds, atoms_line = _parse_header(header)
            except ValueError as err:
                raise ValueError(f"{path}: frame {frame} has a corrupt header ({err})") from None
            if columns is None:
                columns, n_atoms = tuple(atoms_line.split()[2:]), n
            elif n != n_atoms:
                raise ValueError(f"{path}: frame {frame} (step {step}) has {n} atoms, "
                                 f"the first frame {n_atoms}")
            elif tuple(atoms_line.split()[2:]) != columns:
                raise ValueError(f"{path}: frame {frame} (step {step}) changes the columns")
            count, last = 0, b""
            for count, last in enumerate(islice(f, n), 1):
                pass
            if count < n or len(last.split()) != len(columns) or not last.endswith(b"\n"):
                truncated = True
                break
            steps.append(step)
            lo.append(bounds[:, 0])
            hi.append(bounds[:, 1])
    if truncated and not allow_truncated:
        raise ValueError(f"{path}: the last frame (frame {len(steps)}) is incomplete: the "
                         "dump is truncated (run still writing, or killed); pass "
                         "allow_truncated / --allow-truncated to drop that frame")
    if not steps:
        raise ValueError(f"{path}: no complete frame in the dump")
    if np.any(np.diff(steps) <= 0):
        raise ValueError(f"{path}: steps do not increase from frame to frame "
                         "(two runs appended to one dump?)")
    return DumpIndex(path, n_atoms, columns, np.array(steps), np.array(lo), np.array(hi),
                     truncated)


def _parse_header(lines):
    lines = [line.decode() for line in lines]
    expected = {0: "ITEM: TIMESTEP", 2: "ITEM: NUMBER OF ATOMS", 4: "ITEM: BOX BOUNDS",
                8: "ITEM: ATOMS"}
    for k, start in expected.items():
        if not lines[k].startswith(start):
            raise ValueError(f"line {k + 1} of the frame should start with {start!r}")
    bounds = np.array([line.split() for line in lines[5:8]], dtype=float)
    if bounds.shape != (3, 2):
        raise ValueError("triclinic boxes are not supported")
    return int(lines[1]), int(lines[3]), bounds, lines[8]


def open_dump(path, allow_truncated=False, dt=1.0):
    """Scan and check a dump, then open it with MDAnalysis.

    Returns (universe, index). The Universe's trajectory carries velocities and, in
    ``ts.data``, the radius and the per-atom stress columns c_sa[1..6]; ``ts.time`` is
    step * dt (dt in sqrt(d/g)). Raises ValueError when a needed column is missing
    (velocities in particular: they cannot be recovered from positions).
    """
    import MDAnalysis as mda

    index = scan_dump(path, allow_truncated)
    missing = [c for c in REQUIRED_COLUMNS if c not in index.columns]
    if missing:
        what = " (no velocities)" if {"vx", "vy", "vz"} & set(missing) else ""
        raise ValueError(f"{path}: the dump lacks column(s) {' '.join(missing)}{what}; the "
                         f"profile needs {' '.join(REQUIRED_COLUMNS)}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "Guessed all Masses to 1.0": masses come from radii
        universe = mda.Universe(str(path), format="LAMMPSDUMP", dt=dt,
                                additional_columns=["radius", *STRESS_COLUMNS])
    if universe.trajectory.n_frames != index.n_frames:
        raise ValueError(f"{path}: MDAnalysis sees {universe.trajectory.n_frames} frames, "
                         f"the scan {index.n_frames}: corrupt dump")
    return universe, index


@dataclass(frozen=True)
class Run:
    """A DEM run directory (or a bare dump with the geometry given by hand).

    dump: path of the dump; provenance: the parsed provenance.json ({} for a bare dump);
    geometry: "chute" or "shear_gravity"; z_ref: LAMMPS z (d) of the profile's origin
    (chute: `geometry.z_base`, the mean centre height of the base's top layer, the
    model's z = 0; plane shear: `geometry.z_plate`, the mean centre height of the plate's
    bottom row over the steady window, held fixed); from_step: first step of the window;
    flags: reasons the result is not a clean steady-state one (empty when it is).
    """

    dump: Path
    provenance: dict
    geometry: str
    z_ref: float
    from_step: int
    flags: tuple

    @property
    def direction(self):
        """+1: profile coordinate = height above z_ref; -1: depth below z_ref."""
        return 1 if self.geometry == "chute" else -1

    @property
    def insitu(self):
        return self.dump.with_name(INSITU_NAME)


def open_run(path, from_step=None, allow_unsteady=False):
    """Find the dump and provenance of a run directory (or a dump inside one).

    The steady window starts at `from_step`, by default provenance ``steady.from_step``.
    A run that is not finished, or whose steady state was not reached, is refused with a
    ValueError, unless `allow_unsteady`: then the reasons are returned in ``Run.flags``
    and must travel with the result.
    """
    path = Path(path)
    dump = path / DUMP_NAME if path.is_dir() else path
    prov_path = dump.with_name(PROVENANCE_NAME)
    if not dump.is_file():
        raise FileNotFoundError(f"no dump at {dump}")
    if not prov_path.is_file():
        raise FileNotFoundError(f"no {PROVENANCE_NAME} beside {dump}: the geometry and the "
                                "steady window are unknown")
    prov = json.loads(prov_path.read_text())
    geometry = prov.get("deck")
    if geometry not in GEOMETRIES:
        raise ValueError(f"{prov_path}: deck is {geometry!r}, expected one of {GEOMETRIES}")
    key = "z_base" if geometry == "chute" else "z_plate"
    z_ref = (prov.get("geometry") or {}).get(key)
    if z_ref is None:
        raise ValueError(f"{prov_path}: geometry.{key} is missing: the profile has no origin")

    flags = []
    status = prov.get("status")
    if status != "finished":
        flags.append(f"status is {status!r}, not 'finished'")
    steady = prov.get("steady") or {}
    if not steady.get("reached"):
        flags.append("steady state not reached")
    if from_step is None:
        from_step = steady.get("from_step")
        if from_step is None:
            flags.append("no steady.from_step (window taken from step 0)")
            from_step = 0
    if flags and not allow_unsteady:
        raise ValueError(f"{path}: " + "; ".join(flags) + " — refusing to average it "
                         "(allow_unsteady / --allow-unsteady gives a flagged result)")
    return Run(dump, prov, geometry, float(z_ref), int(from_step), tuple(flags))
