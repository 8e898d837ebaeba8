"""Opening DEM outputs: a LAMMPS custom dump (checked) and the run directory around it.

A dump is scanned once, cheaply, before MDAnalysis reads it (`scan_dump`): the scan
checks every frame's header, finds an incomplete last frame (which MDAnalysis would drop
without a word) and records each frame's step and box bounds. The box bounds are needed
because MDAnalysis shifts every frame so that the box's lower corner is at 0: the
LAMMPS coordinate of an atom is ``ts.positions + box_lo[frame]``.

Units: none are converted. LAMMPS `units lj` with grain diameter d = 1, g = 1 and grain
density rho_p = rheo_model.units.RHO_P: lengths in d, velocities in sqrt(g d), times in sqrt(d/g).

A dump this project did not write (no provenance.json beside it) opens with
`open_foreign`: the geometry is given (chute | shear_gravity, with the atom types of the
base and the plate), and the profile's origin is measured from the dump as the project's
runner measures it. Such a dump needs the columns id type radius x y z vx vy vz (or
xu yu zu); the per-atom stress columns are optional (without them the profile has u and
phi, and says that its stresses are missing).
"""
from dataclasses import dataclass
from itertools import islice
import json
from pathlib import Path
import warnings

import numpy as np

from dem_inputs.geometries import GEOMETRIES, geometry_of, with_profiles
from validation.post.measurement import MEASUREMENTS

DUMP_NAME = "dump.lammpstrj"
PROVENANCE_NAME = "provenance.json"
INSITU_NAME = "profile.chunk"
STRESS_COLUMNS = tuple(f"c_sa[{k}]" for k in range(1, 7))  # xx yy zz xy xz yz
REQUIRED_COLUMNS = ("id", "type", "radius", "x", "y", "z", "vx", "vy", "vz") + STRESS_COLUMNS
BASIC_COLUMNS = ("id", "type", "radius", "vx", "vy", "vz")
POSITION_COLUMNS = (("x", "y", "z"), ("xu", "yu", "zu"))
"""Positions MDAnalysis reads as LAMMPS coordinates (it takes the first set present).
Scaled ones (xs ys zs) are refused: MDAnalysis 2.x shifts them by the box's lower corner
after scaling, which this module's `box_lo` correction would then count twice."""
TOP_LAYER = 0.5
"""d: a wall's layer next to the flow, as dem_inputs.engine.provenance counts the base's top layer
(base grains within 0.5 d of the highest base centre); for a plate, its bottom row."""


def stress_columns_for(prefix):
    """The six per-atom stress columns of a compute named by `prefix` ('c_sa' -> c_sa[1]
    ... c_sa[6], LAMMPS order xx yy zz xy xz yz).

    Parameters
    ----------
    prefix : str
        The compute's name as the dump writes it (c_ID).

    Returns
    -------
    tuple of str
    """
    return tuple(f"{prefix}[{k}]" for k in range(1, 7))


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
        """The number of complete frames indexed (int)."""
        return len(self.steps)


@dataclass(frozen=True)
class RawFrame:
    """One frame of a text dump as `walk_frames` finds it: its 9 header lines (bytes; fewer
    for a fragment at the end of the file), the byte `offset` of its first value line, the
    `count` of value lines present (at most the header's count) and the `last` of them."""

    header: list
    offset: int
    count: int
    last: bytes

    @property
    def announced(self):
        """The header's count of value lines (line 4), None if it is not a number."""
        line = self.header[3].strip() if len(self.header) > 3 else b""
        return int(line) if line.isdigit() else None

    @property
    def complete(self):
        """All 9 header lines and all the announced value lines, the last one ended."""
        return (len(self.header) == 9 and self.announced is not None and self.count == self.announced
                and (self.count == 0 or self.last.endswith(b"\n")))


def walk_frames(f):
    """The frames of an open text dump (binary mode), in order, without parsing their
    values; the walk ends after the first frame that is not complete (a run still
    writing, or killed), which is yielded too, and after a frame whose count line is not
    a number (its caller's header check says so).

    Parameters
    ----------
    f : file object
        The dump, opened in binary mode at the start of a frame.

    Yields
    ------
    RawFrame
    """
    while True:
        header = list(islice(f, 9))
        if not header:
            return
        frame = RawFrame(header, f.tell(), 0, b"")
        n = frame.announced
        if len(header) < 9 or n is None:
            yield frame
            return
        count, last = 0, b""
        for count, last in enumerate(islice(f, n), 1):
            pass
        frame = RawFrame(header, frame.offset, count, last)
        yield frame
        if not frame.complete:
            return


DUMP_START = b"ITEM: TIMESTEP"
"""The first line of every LAMMPS text dump (dump atom / custom)."""


def scan_dump(path, allow_truncated=False):
    """Check a LAMMPS text dump frame by frame and index its headers: a DumpIndex.

    ValueError naming the frame for a misplaced header, a change of atom count or columns, a
    triclinic box, an incomplete last frame (unless `allow_truncated`: dropped, the index says
    so), a file that is no text dump, no complete frame or steps not increasing; FileNotFoundError.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no dump file at {path}")
    steps, lo, hi = [], [], []
    columns = n_atoms = None
    truncated = False
    with open(path, "rb") as f:
        if not f.read(len(DUMP_START)).startswith(DUMP_START):
            raise ValueError(f"{path}: not a LAMMPS text dump (it does not start with "
                             f"'{DUMP_START.decode()}')")
        f.seek(0)
        for frame, raw in enumerate(walk_frames(f)):
            if len(raw.header) < 9:
                truncated = True
                break
            try:
                step, n, bounds, atoms_line = _parse_header(raw.header)
            except ValueError as err:
                raise ValueError(f"{path}: frame {frame} has a corrupt header ({err})") from None
            if columns is None:
                columns, n_atoms = tuple(atoms_line.split()[2:]), n
            elif n != n_atoms:
                raise ValueError(f"{path}: frame {frame} (step {step}) has {n} atoms, "
                                 f"the first frame {n_atoms}")
            elif tuple(atoms_line.split()[2:]) != columns:
                raise ValueError(f"{path}: frame {frame} (step {step}) changes the columns")
            if not raw.complete or len(raw.last.split()) != len(columns):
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


def open_dump(path, allow_truncated=False, dt=1.0, stress_columns=STRESS_COLUMNS,
              require_stress=True):
    """Scan and check a dump, then open it with MDAnalysis.

    Returns (universe, index). The Universe's trajectory carries velocities and, in
    ``ts.data``, the radius and the per-atom stress columns (`stress_columns`, default
    c_sa[1..6]); ``ts.time`` is step * dt (dt in sqrt(d/g)). Raises ValueError when a
    needed column is missing (velocities in particular: they cannot be recovered from
    positions); the stress columns are needed only with `require_stress` (see
    `has_stress`). Also ValueError for a corrupt dump (`scan_dump`, or a first frame or a
    frame count that MDAnalysis does not read as the scan did); FileNotFoundError without
    the file. Positions in MDAnalysis are shifted by the frame's box_lo (module doc).

    Returns
    -------
    universe : MDAnalysis.Universe
    index : DumpIndex
    """
    import MDAnalysis as mda

    index = scan_dump(path, allow_truncated)
    columns = set(index.columns)
    missing = [c for c in BASIC_COLUMNS if c not in columns]
    if not any(set(names) <= columns for names in POSITION_COLUMNS):
        scaled = " (scaled xs ys zs are not read: dump x y z)" if {"xs", "ys", "zs"} <= columns else ""
        missing += ["x y z" + scaled]
    if require_stress:
        missing += [c for c in stress_columns if c not in columns]
    if missing:
        what = " (no velocities)" if {"vx", "vy", "vz"} & set(missing) else ""
        needed = (REQUIRED_COLUMNS if require_stress and stress_columns == STRESS_COLUMNS
                  else BASIC_COLUMNS[:3] + ("x", "y", "z") + BASIC_COLUMNS[3:]
                  + (tuple(stress_columns) if require_stress else ()))
        raise ValueError(f"{path}: the dump lacks column(s) {' '.join(missing)}{what}; the "
                         f"profile needs {' '.join(needed)}")
    extra = ["radius"] + [c for c in stress_columns if c in columns]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "Guessed all Masses to 1.0": masses come from radii
        try:
            universe = mda.Universe(str(path), format="LAMMPSDUMP", dt=dt,
                                    additional_columns=extra)
        except (ValueError, IndexError, KeyError) as err:
            raise ValueError(f"{path}: corrupt dump: MDAnalysis cannot read its first frame "
                             f"({err})") from None
    if universe.trajectory.n_frames != index.n_frames:
        raise ValueError(f"{path}: MDAnalysis sees {universe.trajectory.n_frames} frames, "
                         f"the scan {index.n_frames}: corrupt dump")
    return universe, index


def has_stress(index, stress_columns=STRESS_COLUMNS):
    """True when the dump holds all six per-atom stress columns.

    Parameters
    ----------
    index : DumpIndex
    stress_columns : sequence of str, optional

    Returns
    -------
    bool
    """
    return all(c in index.columns for c in stress_columns)


def read_json_object(path, kind):
    """The JSON object in the file `path` (a `kind` file: provenance, bulk, ...): ValueError
    naming the file when it is not UTF-8 JSON or holds another JSON value.

    Parameters
    ----------
    path : str or pathlib.Path
    kind : str
        What the file is, for the message.

    Returns
    -------
    dict

    Raises
    ------
    ValueError
        If the file is not UTF-8 JSON, or holds a JSON value other than an object.
    FileNotFoundError
        If there is no such file.
    """
    path = Path(path)
    try:
        value = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: not a JSON {kind} file ({err})") from None
    if not isinstance(value, dict):
        raise ValueError(f"{path}: a {kind} file holds a JSON object, this one a {type(value).__name__}")
    return value


def read_provenance(path):
    """provenance.json as a dict, with the fields whose type the post-processing relies on
    checked: ``geometry`` and ``steady`` (objects, or absent / null) and ``dt`` (a number
    > 0, default 1); ValueError naming the file and the field otherwise.

    Parameters
    ----------
    path : str or pathlib.Path
        The provenance.json.

    Returns
    -------
    dict

    Raises
    ------
    ValueError
        If the file is not a JSON object or a checked field has the wrong type.
    FileNotFoundError
        If there is no such file.
    """
    path = Path(path)
    prov = read_json_object(path, "provenance")
    for key in ("geometry", "steady"):
        if prov.get(key) is not None and not isinstance(prov[key], dict):
            raise ValueError(f"{path}: '{key}' should be an object, got {prov[key]!r:.60}")
    dt = prov.get("dt", 1.0)
    if not (_is_number(dt) and dt > 0):
        raise ValueError(f"{path}: 'dt' should be a number > 0, got {dt!r:.60}")
    return prov


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value)


@dataclass(frozen=True)
class Run:
    """A DEM run directory (or a bare dump with the geometry given by hand).

    dump: path of the dump; provenance: the parsed provenance.json ({} for a bare dump);
    geometry: a deck with depth profiles (dem_inputs.geometries: chute, shear_gravity); z_ref:
    LAMMPS z (d) of the profile's origin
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
        return geometry_of(self.geometry).profile[1]

    @property
    def insitu(self):
        """The path of the run's in-situ profile, profile.chunk beside the dump."""
        return self.dump.with_name(INSITU_NAME)


def check_from_step(from_step):
    """None, or a step >= 0 (ValueError otherwise).

    Parameters
    ----------
    from_step : int or None
        A LAMMPS timestep (a whole number, possibly a float).

    Returns
    -------
    int or None
        `from_step`, unchanged.

    Raises
    ------
    ValueError
        If it is not None and not a whole number >= 0.
    """
    if from_step is not None and not (_is_number(from_step) and from_step >= 0
                                      and float(from_step).is_integer()):
        raise ValueError(f"from_step = {from_step!r} is outside the allowed range: a step >= 0")
    return from_step


def find_dump(path, measurement="profile"):
    """The dump of a run directory, or `path` itself; FileNotFoundError saying what the
    path is instead (nothing, a processed case without a dump, a folder without one).

    Parameters
    ----------
    path : str or pathlib.Path
        A run directory, or a dump file.
    measurement : str, optional
        A kind of validation.post.MEASUREMENTS whose reader reads dumps ("profile",
        "field"): whose command the message names (Measurement.reader).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FileNotFoundError
        If there is no dump at `path` (or DUMP_NAME in it).
    """
    path = Path(path)
    dump = path / DUMP_NAME if path.is_dir() else path
    if dump.is_file():
        return dump
    if not path.exists():
        raise FileNotFoundError(f"no run directory or dump at {path} (a run directory appears "
                                "when its run has started: rheo dem run / rheo dem campaign)")
    processed = [m.file for m in MEASUREMENTS.values() if m.reader and (path / m.file).is_file()]
    if processed:
        deck = (read_provenance(path / PROVENANCE_NAME) or {}).get("deck") if (path / PROVENANCE_NAME).is_file() else None
        raise FileNotFoundError(f"{path} is a processed case{f' of the {deck} deck' if deck else ''} "
                                f"({processed[0]}, no dump): its {processed[0][:-5]} is {path / processed[0]}; "
                                f"`rheo dem {MEASUREMENTS[measurement].reader}` reads a run directory with {DUMP_NAME}")
    raise FileNotFoundError(f"no dump at {dump}")


def origin_key(geometry):
    """The provenance geometry key of the LAMMPS z from which a run's heights or depths are
    measured: the profile's origin (``geometry.profile[0]``), or for a geometry without a
    depth profile its measurement's (Measurement.origin: the split-bottom field's is the
    base's top layer, ``z_base``).

    Parameters
    ----------
    geometry : dem_inputs.geometries.Geometry

    Returns
    -------
    str
    """
    return geometry.profile[0] if geometry.profile is not None else MEASUREMENTS[geometry.measurement].origin


def open_run(path, from_step=None, allow_unsteady=False, measurement="profile", record=None):
    """Find the dump and provenance of a run directory (or a dump inside one): a Run.

    The steady window starts at `from_step` (a LAMMPS timestep), by default provenance
    ``steady.from_step``. A run that is not finished, or whose steady state was not
    reached, is refused with a ValueError, unless `allow_unsteady`: then the reasons are
    returned in ``Run.flags`` and must travel with the result. ValueError also for a
    provenance that is malformed, of a deck whose measurement is not `measurement` (a kind
    of validation.post.MEASUREMENTS that reads dumps: "profile", depth profiles; "field",
    the split-bottom cell's u_x(y, z), heights above the base) or without the origin
    (`origin_key`); FileNotFoundError without the dump or its provenance.json. `record`, when
    given, is the provenance the run is judged by in place of its provenance.json: the
    campaign's, whose steady state it has judged again with the current criterion
    (validation.campaigns.jobs.process_case; the run's own file keeps the runner's verdict).
    """
    path = Path(path)
    check_from_step(from_step)
    dump = find_dump(path, measurement)
    prov_path = dump.with_name(PROVENANCE_NAME)
    if not prov_path.is_file():
        raise FileNotFoundError(f"no {PROVENANCE_NAME} beside {dump}: the geometry and the "
                                f"steady window are unknown ({_own_dump_advice(measurement)})")
    prov = read_provenance(prov_path) if record is None else record
    geometry = prov.get("deck")
    z_ref = measured_origin(prov, prov_path, measurement)
    flags, from_step = steady_window_flags(prov, prov_path, from_step)
    if flags and not allow_unsteady:
        raise ValueError(f"{path}: " + "; ".join(flags) + " — refusing to average it "
                         "(allow_unsteady / --allow-unsteady gives a flagged result)")
    return Run(dump, prov, geometry, z_ref, int(from_step), tuple(flags))


def _own_dump_advice(measurement):
    """What to do with a dump without provenance: give its geometry to a reader that takes
    foreign dumps (Measurement.foreign_dumps: --geometry), else run the deck."""
    if MEASUREMENTS[measurement].foreign_dumps:
        return f"for a dump of your own, give its geometry: --geometry {'|'.join(g.cli_name for g in with_profiles())}"
    runs = " or ".join(f"`rheo dem run {g.cli_name}`" for g in GEOMETRIES.values() if g.measurement == measurement)
    return f"a {measurement} is measured in a run directory of {runs} only"


def measured_origin(prov, prov_path, measurement):
    """The LAMMPS z (d) of the origin (`origin_key`) of a provenance whose deck makes a
    `measurement` (a kind of validation.post.MEASUREMENTS: "profile", "field"); ValueError for
    another deck or a missing origin."""
    geometry = prov.get("deck")
    measured = [g.deck for g in GEOMETRIES.values() if g.measurement == measurement]
    if geometry not in measured:
        found = f" (a {GEOMETRIES[geometry].measurement} measurement)" if geometry in GEOMETRIES else ""
        raise ValueError(f"{prov_path}: deck is {geometry!r}{found}, expected "
                         f"{'one of ' if len(measured) > 1 else ''}{', '.join(measured)} "
                         f"(a {measurement} measurement)")
    key = origin_key(geometry_of(geometry))
    z_ref = (prov.get("geometry") or {}).get(key)
    if z_ref is None:
        raise ValueError(f"{prov_path}: geometry.{key} is missing: the profile has no origin")
    if not _is_number(z_ref):
        raise ValueError(f"{prov_path}: geometry.{key} should be a number, got {z_ref!r:.60}")
    return float(z_ref)


def steady_window_flags(prov, prov_path, from_step):
    """The reasons a run's average would not be steady (unfinished, steady state not reached,
    no window), and the window's first step: `from_step`, or provenance ``steady.from_step``."""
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
        elif not (_is_number(from_step) and from_step >= 0):
            raise ValueError(f"{prov_path}: steady.from_step should be a step >= 0, got "
                             f"{from_step!r:.60}")
    return flags, from_step


def wall_layer(z, side):
    """Mean of the centre heights `z` of a wall's layer next to the flow: within
    TOP_LAYER of the highest centre (side +1, a base) or of the lowest (side -1, a plate).

    Parameters
    ----------
    z : numpy.ndarray
        The wall grains' centre heights, LAMMPS z (d).
    side : int
        +1 for a base, -1 for a plate.

    Returns
    -------
    float
        The layer's mean centre height, d.
    """
    edge = z.max() if side > 0 else z.min()
    return float(z[np.abs(z - edge) < TOP_LAYER].mean())


def open_foreign(path, geometry, base_type=2, plate_type=3, from_step=None,
                 allow_truncated=False, stress_columns=STRESS_COLUMNS):
    """A dump with no provenance (written by another set-up): (Run, universe, index).

    geometry: "chute" (profile origin: the mean centre height of the base's top layer in the
    first frame, atoms of `base_type`) or "shear_gravity" (of the plate's bottom row, atoms of
    `plate_type`, over the window's frames, held fixed). The other types' atoms flow; base and
    plate are walls whose contacts enter the stress. The window runs from `from_step` (a step;
    default: the first frame) to the end; the Run's flags say no steady state was checked.
    ValueError for a bad geometry, type, step, dump or an empty wall or flow; FileNotFoundError.
    """
    profiled = [g.deck for g in with_profiles()]
    if geometry not in profiled:
        raise ValueError(f"geometry = {geometry!r} is not one of {', '.join(profiled)}")
    for name, value in (("base_type", base_type), ("plate_type", plate_type)):
        if not (isinstance(value, (int, np.integer)) and value >= 1):
            raise ValueError(f"{name} = {value!r} is outside the allowed range: an atom type >= 1")
    if base_type == plate_type:
        raise ValueError(f"base_type and plate_type are both {base_type}: they must differ")
    check_from_step(from_step)
    dump = find_dump(path)
    universe, index = open_dump(dump, allow_truncated, stress_columns=stress_columns,
                                require_stress=False)
    types = universe.atoms.types.astype(int)
    present = ", ".join(str(t) for t in np.unique(types))
    side = geometry_of(geometry).profile[1]   # +1: above the base; -1: below the plate
    wall_type, label = (base_type, "--base-type") if side > 0 else (plate_type, "--plate-type")
    wall = universe.select_atoms(f"type {wall_type}")
    flow = universe.select_atoms(f"not (type {base_type} or type {plate_type})")
    if len(wall) == 0:
        raise ValueError(f"{dump}: no atom of {label.strip('-').replace('-', ' ')} {wall_type} "
                         f"({label}); the dump's atom types: {present}")
    if len(flow) == 0:
        raise ValueError(f"{dump}: every atom is of the base or plate type ({base_type}, "
                         f"{plate_type}): no flowing grain; the dump's atom types: {present}")
    start = int(np.searchsorted(index.steps, from_step or 0))
    if start >= index.n_frames:
        raise ValueError(f"{dump}: no frame from step {from_step} (last step {index.steps[-1]})")
    if side > 0:   # the frozen base: its first frame
        universe.trajectory[0]
        z_ref = wall_layer(wall.positions[:, 2] + index.box_lo[0, 2], 1)
    else:
        z_ref = float(np.mean([wall_layer(wall.positions[:, 2] + index.box_lo[ts.frame, 2], -1)
                               for ts in universe.trajectory[start:]]))
    universe.trajectory[0]  # as open_dump leaves it (a profile's default extent: frame 0)
    first = int(index.steps[start])
    flags = (f"no provenance: the steady state was not checked (window from step {first}, "
             "--from-step)",)
    run = Run(dump, {}, geometry, z_ref, first, flags)
    return run, universe, index
