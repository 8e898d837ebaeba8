"""Initial configurations from a file: MercuryDPM `.data` (the ON-DEM benchmark's) or a
LAMMPS data file, turned into the LAMMPS data file the chute deck reads (`initial`).

MercuryDPM `.data` (checked on the ON-DEM files, dem_inputs/ondem/README.md): a header
line `N t xmin ymin zmin xmax ymax zmax`, then one line per particle, `x y z vx vy vz
radius` and 7 more columns (orientation, angular velocity, species). The first
`base_count` (289 in ON-DEM) particles are the frozen rough base. x and y come from the
header (periodic); z does not (base centres go down to -1.2 d and the loose pour above the
header's zmax), so z is sized from the particles. A LAMMPS data file (atom_style sphere)
gives the base by atom type.

Atom types written: 1 flowing, 2 base (as in in.build); 3 types are declared for the plate.
Units as the decks (rheo_model.units): d = 1, rho_p = RHO_P; lengths in d, velocities in
sqrt(g d).
"""
import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dem_inputs.engine.errors import BadInput
from rheo_model.units import PHI_UNITS, RHO_P

ONDEM_BASE = 289             # particles of the frozen base at the head of an ON-DEM .data file
MERCURY_COLUMNS = 14         # columns MercuryDPM writes per particle (7 are read)
INITIAL_DATA = "initial.data"  # the run's own copy of its configuration, in its run directory
HEADROOM = 6.0
"""d of empty box above the highest grain (the box's top is a wall-less fixed boundary)."""


@dataclass(frozen=True)
class Initial:
    """Particles of an initial configuration: positions (N, 3), velocities (N, 3), radii
    (N,) in d and sqrt(g d); `is_base` marks the frozen grains; box [xlo, xhi, ylo, yhi].

    Attributes
    ----------
    positions : numpy.ndarray
        Centres, shape (N, 3), d.
    velocities : numpy.ndarray
        Shape (N, 3), sqrt(g d).
    radii : numpy.ndarray
        Shape (N,), d.
    is_base : numpy.ndarray
        Shape (N,), bool: the frozen base's grains.
    box : tuple of float
        (xlo, xhi, ylo, yhi), d: the periodic box in x and y.
    source : str
        The file it was read from.
    """
    positions: np.ndarray
    velocities: np.ndarray
    radii: np.ndarray
    is_base: np.ndarray
    box: tuple
    source: str

    @property
    def n_flow(self):
        """Number of flowing (not base) grains."""
        return int((~self.is_base).sum())

    def thickness(self, phi):
        """Layer thickness h = V_grains / (phi lx ly) of the flowing grains, d.

        Parameters
        ----------
        phi : float
            The volume fraction the layer is taken to have.

        Returns
        -------
        float
            h, d.
        """
        volume = (4 / 3 * np.pi * self.radii[~self.is_base] ** 3).sum()
        return float(volume / (phi * (self.box[1] - self.box[0]) * (self.box[3] - self.box[2])))

    def z_range(self):
        """(zlo, zhi) of the box: 0.5 d below the lowest grain's bottom and HEADROOM above
        the highest grain's top.

        Returns
        -------
        tuple of float
            (zlo, zhi), d.
        """
        z, r = self.positions[:, 2], self.radii
        return float((z - r).min() - 0.5), float((z + r).max() + HEADROOM)


def _fail(path, what):
    raise BadInput(f"initial configuration {path}: {what}")


def _text(path):
    """The text of a configuration file; BadInput naming it when it is not text (UTF-8)."""
    try:
        return Path(path).read_bytes().decode("utf-8")
    except UnicodeDecodeError as err:
        _fail(path, f"not a text file (byte {err.start} is not UTF-8)")


def _numbers(words, path):
    """The words of one line as floats; BadInput naming the file and the line otherwise."""
    try:
        return [float(w) for w in words]
    except ValueError:
        _fail(path, f"{' '.join(words)!r}: a value that is not a number")


def read_mercury(path, base_count=ONDEM_BASE):
    """Initial from a MercuryDPM .data file whose first `base_count` particles are the base.

    Parameters
    ----------
    path : str or pathlib.Path
        The .data file (header ``N t xmin ymin zmin xmax ymax zmax``, then one line per
        particle, ``x y z vx vy vz radius ...``).
    base_count : int, optional
        Particles at the head of the file that form the frozen base.

    Returns
    -------
    Initial
        Its box from the header's x and y bounds.

    Raises
    ------
    BadInput
        Not UTF-8 text, a header without 8 fields, a particle count that disagrees with
        the header, a line with fewer than 7 columns or a value that is not a number, a
        non-finite value or a radius <= 0, or no particle after the base.
    """
    lines = _text(path).split("\n")
    head = lines[0].split()
    if len(head) != 8:
        _fail(path, f"the header has {len(head)} fields, a MercuryDPM .data header has 8 "
                    "(N t xmin ymin zmin xmax ymax zmax)")
    numbers = _numbers(head, path)
    n = int(numbers[0])
    rows = [line.split() for line in lines[1:] if line.strip()]
    if len(rows) != n:
        _fail(path, f"the header announces {n} particles, the file holds {len(rows)}")
    short = [i for i, r in enumerate(rows) if len(r) < 7]
    if short:
        _fail(path, f"particle line {short[0] + 2} has {len(rows[short[0]])} columns, at "
                    f"least 7 are needed (x y z vx vy vz radius; MercuryDPM writes {MERCURY_COLUMNS})")
    if n <= base_count:
        _fail(path, f"{n} particles, but the first {base_count} are the base: no flowing grains")
    data = np.array([_numbers(r[:7], path) for r in rows])
    if not np.all(np.isfinite(data)) or np.any(data[:, 6] <= 0):
        _fail(path, "a non-finite value or a radius <= 0")
    x0, y0, _, x1, y1, _ = numbers[2:]
    is_base = np.arange(n) < base_count
    return Initial(data[:, :3], data[:, 3:6], data[:, 6], is_base, (x0, x1, y0, y1), str(path))


def read_lammps(path, base_type=2):
    """Initial from a LAMMPS data file (atom_style sphere: id type diameter density x y z),
    the base being the atoms of type `base_type`; velocities from its Velocities section.

    Parameters
    ----------
    path : str or pathlib.Path
        The data file.
    base_type : int, optional
        The atom type of the frozen base.

    Returns
    -------
    Initial
        Radii half the diameters; a velocity of 0 for an atom the Velocities section lacks.

    Raises
    ------
    BadInput
        Not UTF-8 text, an Atoms line with fewer than 7 columns or a value that is not a
        number, no Atoms section or no xlo/ylo bounds, or no atom (or only atoms) of the
        base type.
    """
    text = _text(path).splitlines()
    box, atoms, velocities, section = {}, [], {}, None
    for line in text:
        words = line.split("#")[0].split()
        if not words:
            continue
        if len(words) >= 4 and words[2] in ("xlo", "ylo", "zlo"):
            box[words[2]] = tuple(_numbers(words[:2], path))
        elif words[0] in ("Atoms", "Velocities", "Masses"):
            section = words[0]
        elif section == "Atoms" and words[0][0].isdigit():
            if len(words) < 7:
                _fail(path, f"an Atoms line has {len(words)} columns, atom_style sphere needs 7")
            atoms.append(_numbers(words[:7], path))
        elif section == "Velocities" and words[0][0].isdigit():
            velocities[int(_numbers(words[:1], path)[0])] = _numbers(words[1:4], path)
    if not atoms or "xlo" not in box or "ylo" not in box:
        _fail(path, "no Atoms section or no box (xlo xhi, ylo yhi): not a LAMMPS data file")
    data = np.array(atoms)
    is_base = data[:, 1] == base_type
    if not is_base.any():
        _fail(path, f"no atom of the base type {base_type}")
    if is_base.all():
        _fail(path, "every atom is of the base type: no flowing grains")
    v = np.array([velocities.get(int(i), [0.0, 0.0, 0.0]) for i in data[:, 0]])
    return Initial(data[:, 4:7], v, data[:, 2] / 2, is_base, box["xlo"] + box["ylo"], str(path))


def read_initial(path):
    """Initial from a MercuryDPM .data file or a LAMMPS data file; BadInput with the reason
    otherwise. A file whose first line is 8 numbers (a MercuryDPM header) is read as
    MercuryDPM (with ONDEM_BASE base particles), whatever its name; any other as LAMMPS.

    Parameters
    ----------
    path : str or pathlib.Path
        The configuration file.

    Returns
    -------
    Initial

    Raises
    ------
    BadInput
        No such file, a folder or another non-regular file (/dev/null), or the reader's
        reason (read_mercury, read_lammps).
    """
    path = Path(path)
    if path.is_dir():
        _fail(path, "a folder, not a file (give a configuration file in it, e.g. "
                    "dem_inputs/ondem/H14.data.0)")
    if not path.is_file():
        _fail(path, "no such file" if not path.exists() else "not a regular file (a device, a pipe?): "
                    "give a configuration file")
    first = _text(path).split("\n", 1)[0].split()
    if len(first) == 8 and all(_is_number(w) for w in first):
        return read_mercury(path)
    return read_lammps(path)


def _is_number(word):
    try:
        float(word)
        return True
    except ValueError:
        return False


def write_lammps(initial, path):
    """Write `initial` as a LAMMPS data file (atom_style sphere, 3 atom types).

    Its first line names the source file and the source's SHA-256 (provenance reads it
    back); types 1 flowing, 2 base; density RHO_P; z bounds from Initial.z_range;
    velocities with zero angular velocity.

    Parameters
    ----------
    initial : Initial
        The configuration; its `source` must still exist (it is hashed).
    path : str or pathlib.Path
        The data file to write.
    """
    zlo, zhi = initial.z_range()
    kinds = np.where(initial.is_base, 2, 1)
    digest = hashlib.sha256(Path(initial.source).read_bytes()).hexdigest()
    lines = [f"# from {initial.source} sha256 {digest}", "", f"{len(kinds)} atoms", "3 atom types", "",
             f"{initial.box[0]:.17g} {initial.box[1]:.17g} xlo xhi",
             f"{initial.box[2]:.17g} {initial.box[3]:.17g} ylo yhi", f"{zlo:.17g} {zhi:.17g} zlo zhi", "",
             "Atoms # sphere", ""]
    lines += [f"{i + 1} {k} {2 * r:.17g} {RHO_P:.17g} {x:.17g} {y:.17g} {z:.17g}"
              for i, (k, r, (x, y, z)) in enumerate(zip(kinds, initial.radii, initial.positions))]
    lines += ["", "Velocities", ""]
    lines += [f"{i + 1} {vx:.17g} {vy:.17g} {vz:.17g} 0 0 0" for i, (vx, vy, vz) in enumerate(initial.velocities)]
    Path(path).write_text("\n".join(lines) + "\n")


def chute_overrides(path, run_dir=None, phi=PHI_UNITS):
    """Deck variables of a chute started from the configuration in `path`: {initial, lx,
    ly, h}. Its h is the thickness of its flowing grains at volume fraction `phi`.
    `initial` is the file itself (absolute): the runner places its copy in the run
    directory (place_initial) once the input is checked and the directory is locked.
    With `run_dir` the copy is placed there now and `initial` names it (the callers that
    placed it themselves, e.g. campaigns started before the runner did).

    Parameters
    ----------
    path : str or pathlib.Path
        A configuration file (read_initial).
    run_dir : str or pathlib.Path, optional
        Where to place its copy now (place_initial); None leaves that to the runner.
    phi : float, optional
        The volume fraction that turns the flowing grains' volume into h.

    Returns
    -------
    dict
        ``initial`` (str, absolute path), ``lx`` and ``ly`` (the box's lengths, d), ``h``
        (d, rounded to 6 decimals).

    Raises
    ------
    BadInput
        The file cannot be read as a configuration.
    """
    initial = read_initial(path)
    source = str(Path(path).resolve()) if run_dir is None else place_initial(path, run_dir)
    return {"initial": source, "lx": initial.box[1] - initial.box[0],
            "ly": initial.box[3] - initial.box[2], "h": round(initial.thickness(phi), 6)}


def place_initial(path, run_dir):
    """Write the configuration in `path` as `initial.data` (LAMMPS data) in `run_dir`;
    returns its absolute path. When `path` is that file itself (the run's own copy) it is
    kept as it is; any other file already there is written over.

    Parameters
    ----------
    path : str or pathlib.Path
        A configuration file (read_initial).
    run_dir : str or pathlib.Path
        The run directory (created if missing).

    Returns
    -------
    str
        The absolute path of ``run_dir/initial.data``.

    Raises
    ------
    BadInput
        The file cannot be read as a configuration.
    """
    target = (Path(run_dir) / INITIAL_DATA).resolve()
    if Path(path).resolve() != target:
        target.parent.mkdir(parents=True, exist_ok=True)
        write_lammps(read_initial(path), target)
    return str(target)
