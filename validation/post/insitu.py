"""The in-situ profile of a run (`fix ave/chunk` on `bin/1d z`, file profile.chunk) and its
cross-check against the profile computed from the dump of the same run.

Units as in LAMMPS `units lj` with d = 1, g = 1: z in d (LAMMPS box coordinates, bin
centres), velocities in sqrt(g d), number density in d^-3. (in.simple_shear bins along y
in `units reduced`: its coordinates are fractions of ly; validation.post.bulk reads only
its velocities.)
fix ave/chunk averages vx over the atoms of a bin (count-weighted); the dump profile is
mass-weighted, the same thing for monodisperse grains.
"""
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from validation.post.dumps import open_dump, open_run
from validation.post.profiles import DepthProfileAnalysis, block_error


@dataclass
class InsituProfile:
    """Time average of profile.chunk over the outputs from `from_step` on.

    z: bin centres, LAMMPS z (d); u: Ncount-weighted mean vx, sqrt(g d); u_err: standard
    error over n_blocks blocks of outputs; density: number density, d^-3; count: mean
    Ncount per output; steps: (first, last) output step; n_outputs.
    """

    z: np.ndarray
    u: np.ndarray
    u_err: np.ndarray
    density: np.ndarray
    count: np.ndarray
    steps: tuple
    n_outputs: int

    @property
    def bin(self):
        """The bin width: the median spacing of the bin centres (d)."""
        return float(np.median(np.diff(self.z)))


def _outputs(path, data, n_columns, coord, from_step):
    """[(step, {bin coordinate: row})] of the outputs from `from_step` on, from the data lines
    of a fix ave/chunk file (each output: a 'step n_chunks' line and its n_chunks rows)."""
    outputs, i = [], 0
    while i < len(data):
        try:
            step, n_chunks = (int(v) for v in data[i].split()[:2])
        except ValueError:
            raise ValueError(f"{path}: corrupt in-situ profile: {data[i][:60]!r} should be an "
                             "output's 'step number-of-chunks' line") from None
        rows = data[i + 1:i + 1 + n_chunks]
        if len(rows) < n_chunks:
            raise ValueError(f"{path}: the output at step {step} is truncated")
        if step >= from_step:
            try:
                table = np.array([r.split() for r in rows], dtype=float)
                if rows and (table.ndim != 2 or table.shape[1] != n_columns):
                    raise ValueError(f"rows of {n_columns} columns expected")
            except ValueError as err:
                raise ValueError(f"{path}: corrupt in-situ profile: the output at step {step} "
                                 f"cannot be read ({err})") from None
            outputs.append((step, {round(c, 6): t for c, t in zip(table[:, coord], table)}))
        i += 1 + n_chunks
    return outputs


def read_insitu(path, from_step=0, n_blocks=5):
    """Read a fix ave/chunk file (columns Chunk Coord1 Ncount vx ... density/number)
    into an InsituProfile.

    Bins are matched between outputs by their coordinate, so a varying number of chunks is
    handled. Raises ValueError for a missing column, a truncated block, too few outputs, a
    file that is not text or an output that cannot be read; FileNotFoundError without it.

    Parameters
    ----------
    path : str or pathlib.Path
        The file (profile.chunk).
    from_step : int, optional
        LAMMPS timestep: the outputs at and after it are averaged.
    n_blocks : int, optional
        Consecutive blocks of outputs for the error bars.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no in-situ profile at {path}")
    try:
        with open(path) as f:
            lines = f.read().splitlines()
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text file (an in-situ profile is fix ave/chunk text)") from None
    names = next((ln.split()[1:] for ln in lines if ln.split()[:2] == ["#", "Chunk"]), None)
    needed = ("Coord1", "Ncount", "vx", "density/number")
    if names is None or any(n not in names for n in needed):
        raise ValueError(f"{path}: expected a '# Chunk' header with columns {needed}")
    col = {n: names.index(n) for n in needed}
    outputs = _outputs(path, [ln for ln in lines if ln.strip() and not ln.startswith("#")],
                       len(names), col["Coord1"], from_step)
    if len(outputs) < n_blocks:
        raise ValueError(f"{path}: {len(outputs)} output(s) from step {from_step}, too few "
                         f"for {n_blocks} blocks")
    z = np.array(sorted({c for _, rows in outputs for c in rows}))
    sums = np.zeros((n_blocks, len(z), 3))  # Ncount, Ncount * vx, density
    for k, (_, rows) in enumerate(outputs):
        for j, c in enumerate(z):
            if c in rows:
                t = rows[c]
                sums[k * n_blocks // len(outputs), j] += (
                    t[col["Ncount"]], t[col["Ncount"]] * t[col["vx"]], t[col["density/number"]])
    with np.errstate(invalid="ignore", divide="ignore"):
        u = sums[:, :, 1].sum(0) / sums[:, :, 0].sum(0)
        u_blocks = sums[:, :, 1] / sums[:, :, 0]
    return InsituProfile(z, u, block_error(u_blocks),
                         sums[:, :, 2].sum(0) / len(outputs), sums[:, :, 0].sum(0) / len(outputs),
                         (outputs[0][0], outputs[-1][0]), len(outputs))


@dataclass
class InsituCheck:
    """Dump-based vs in-situ velocity and number density on the in-situ bins.

    z: LAMMPS z of the bin centres (d); u_dump, u_dump_err, u_insitu, u_insitu_err in
    sqrt(g d); density_dump, density_insitu in d^-3; z_score: (u_dump - u_insitu) over
    the combined error (NaN where a bin is empty in either); max_z_score: its largest
    magnitude; max_density_rel_diff: largest relative density difference in bins holding
    at least one grain per frame on average.
    """

    z: np.ndarray
    u_dump: np.ndarray
    u_dump_err: np.ndarray
    u_insitu: np.ndarray
    u_insitu_err: np.ndarray
    density_dump: np.ndarray
    density_insitu: np.ndarray
    z_score: np.ndarray
    max_z_score: float
    max_density_rel_diff: float

    def to_dict(self):
        """Every field by name, for JSON output.

        Returns
        -------
        dict
            The fields, in the units above (arrays as numpy arrays).
        """
        return asdict(self)


def cross_check(path, from_step=None, n_blocks=5, select="type 1", allow_unsteady=False,
                allow_truncated=False):
    """Compare the dump's velocity profile with profile.chunk of the same run, on the
    in-situ bins (box binning of grain centres, LAMMPS z), over the same steady window.
    `select` must be the group the deck's fix ave/chunk averages over. ValueError for a run
    refused by open_run, a corrupt dump or in-situ file, or too few frames or outputs for
    `n_blocks`; FileNotFoundError without the dump, provenance.json or profile.chunk.

    Parameters
    ----------
    path : str or pathlib.Path
        A run directory (or its dump), with provenance.json and profile.chunk.
    from_step : int, optional
        First LAMMPS timestep of the window; default provenance ``steady.from_step``.
    n_blocks : int, optional
        Blocks in time for the error bars, on both sides.
    select : str, optional
        MDAnalysis selection of the grains the dump profile averages.
    allow_unsteady : bool, optional
        Compare an unfinished or unsteady run too (`validation.post.dumps.open_run`).
    allow_truncated : bool, optional
        Drop an incomplete last dump frame rather than refuse the dump.

    Returns
    -------
    InsituCheck
    """
    run = open_run(path, from_step, allow_unsteady)
    insitu = read_insitu(run.insitu, run.from_step, n_blocks)
    universe, index = open_dump(run.dump, allow_truncated)
    b = insitu.bin
    lower = insitu.z[0] - b / 2
    analysis = DepthProfileAnalysis(universe, index, z_ref=lower, bin=b, n_blocks=n_blocks,
                                    z_max=insitu.z[-1] + b / 2 - lower, select=select,
                                    source=str(run.dump))
    analysis.run(start=int(np.searchsorted(index.steps, run.from_step)))
    dump = analysis.results.profile
    j = np.round((insitu.z - lower) / b - 0.5).astype(int)
    u_d, e_d = dump.u[j], dump.u_err[j]
    dens_d = dump.n_grains[j] / (index.box_hi[0, 0] - index.box_lo[0, 0]) / (
        index.box_hi[0, 1] - index.box_lo[0, 1]) / b
    with np.errstate(invalid="ignore", divide="ignore"):
        z_score = (u_d - insitu.u) / np.hypot(e_d, insitu.u_err)
        rel = np.abs(dens_d - insitu.density) / insitu.density
    full = insitu.count >= 1
    return InsituCheck(insitu.z, u_d, e_d, insitu.u, insitu.u_err, dens_d, insitu.density,
                       z_score, float(np.nanmax(np.abs(z_score))),
                       float(np.nanmax(np.where(full, rel, np.nan))))
