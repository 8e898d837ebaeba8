"""The files of a run directory: atomic writes, reading thermo.csv, cutting outputs back
to a restart step, and merging a resumed segment's files into the run's. Steps are LAMMPS
timesteps (the first column of thermo.csv, a dump's ITEM: TIMESTEP, a profile block's
first field)."""
import json
import os
import shutil
from pathlib import Path

import numpy as np

THERMO = "thermo.csv"
THERMO_RESUMED = "thermo.resume.csv"   # a resumed segment's fix print, merged into THERMO
LOG = "log.lammps"
LOG_RESUMED = "log.resume.lammps"
DUMP = "dump.lammpstrj"
PAIRS = "dump.pairs"                   # the contacts at each dump step (validation.post.contacts)
FORCES = "dump.forces"                 # each grain's total force at each dump step (same)
PROFILE = "profile.chunk"
PROVENANCE = "provenance.json"
PROGRESS = "progress.log"
STOP = "STOP"
DECKS = "decks"                        # the run's own copy of the deck and its includes
MPI_ERR = "mpiexec.err"
RESTARTS = ("restart.a", "restart.b", "restart.last")
SETTLED = "restart.settled"
OUTPUTS = (THERMO, THERMO_RESUMED, LOG, LOG_RESUMED, DUMP, PAIRS, FORCES, PROFILE, PROVENANCE,
           PROGRESS, STOP, MPI_ERR, SETTLED) + RESTARTS


def fsync_folder(folder):
    """Flush a folder's entries (a rename into it, a new file) to the disk.

    Parameters
    ----------
    folder : str or pathlib.Path
    """
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path, text):
    """Write `text` to `path` through a temporary file, flushed to the disk, and a rename:
    a reader, or a crash, sees the old file or the new one, never a part. When the write or
    the rename fails (a disk full, `path` a folder), the temporary file is removed and the
    old file, if any, stays.

    Parameters
    ----------
    path : str or pathlib.Path
        The file; the temporary one is ``<name>.tmp`` beside it.
    text : str
    """
    path = Path(path)
    tmp = path.with_name(f"{path.name}.tmp")
    f = open(tmp, "w")  # should this fail, there is no .tmp of ours to remove
    try:
        with f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:  # a full disk, `path` a folder, Ctrl-C: no .tmp left behind
        tmp.unlink(missing_ok=True)
        raise
    fsync_folder(path.parent)


def read_bytes(path):
    """The content of `path`, or None if there is no such file.

    Parameters
    ----------
    path : str or pathlib.Path

    Returns
    -------
    bytes or None
    """
    try:
        return Path(path).read_bytes()
    except FileNotFoundError:
        return None


def restore(path, content):
    """Put `path` back as it was: `content` (bytes, from read_bytes), or no file (None).

    Parameters
    ----------
    path : str or pathlib.Path
    content : bytes or None
        Written atomically (decoded as UTF-8); None removes the file.
    """
    if content is None:
        Path(path).unlink(missing_ok=True)
    else:
        write_atomic(path, content.decode())


def write_json(path, data):
    """Write `data` as indented JSON, atomically (write_atomic).

    Parameters
    ----------
    path : str or pathlib.Path
    data : dict
    """
    write_atomic(path, json.dumps(data, indent=2) + "\n")


def read_thermo(path):
    """thermo.csv as a dict of float arrays by column name (empty arrays if no rows), or
    None while LAMMPS has not yet written its header line (the runner polls the file).
    FileNotFoundError if there is no such file.

    Parameters
    ----------
    path : str or pathlib.Path
        A thermo.csv (fix print: a comma-separated header, then one row per line).

    Returns
    -------
    dict of str to numpy.ndarray or None
        The complete rows whose first character is a digit and that have every column.

    Raises
    ------
    FileNotFoundError
        No such file.
    """
    if not Path(path).exists():
        raise FileNotFoundError(f"no thermo file at {path}")
    return ThermoFollower(path).read()


class ThermoFollower:
    """Reads a thermo.csv that LAMMPS is still writing, parsing only the complete lines
    added since the last call (re-parsing the whole file every poll cost the runner
    ~16-34 % of a core on long runs). `read()` returns the same dict as read_thermo.

    Parameters
    ----------
    path : str or pathlib.Path
        The thermo.csv to follow (it need not exist yet).
    """

    def __init__(self, path):
        self.path, self._offset, self._header, self._blocks = Path(path), 0, None, []

    def read(self):
        """Every row so far, after parsing the complete lines added since the last call.

        Returns
        -------
        dict of str to numpy.ndarray or None
            As read_thermo; None while the file or its header line is missing.
        """
        if not self.path.exists():
            return None
        with open(self.path, "rb") as f:
            f.seek(self._offset)
            chunk = f.read()
        end = chunk.rfind(b"\n") + 1          # only complete lines
        self._offset += end
        lines = chunk[:end].decode().splitlines()
        if self._header is None and lines:
            self._header, lines = lines[0].split(","), lines[1:]
        if self._header is None:
            return None
        body = [r.split(",") for r in lines if r and r[0].isdigit()]
        body = [r for r in body if len(r) == len(self._header)]
        if body:
            self._blocks.append(np.array(body, dtype=float))
        if len(self._blocks) > 1:
            self._blocks = [np.concatenate(self._blocks)]
        data = self._blocks[0] if self._blocks else np.empty((0, len(self._header)))
        return {name: data[:, i] for i, name in enumerate(self._header)}


def _cut_lines(path, keep):
    """Keep the lines of `path` for which keep(line) is true, atomically."""
    with open(path) as f:
        lines = [line for line in f if keep(line)]
    write_atomic(path, "".join(lines))


def cut_thermo(path, step):
    """Drop the rows after `step` (the header stays), atomically; no file, nothing done.

    Parameters
    ----------
    path : str or pathlib.Path
        A thermo.csv.
    step : int
        The last step kept, LAMMPS timesteps.
    """
    if Path(path).exists():
        _cut_lines(path, lambda line: not line[0].isdigit() or int(line.split(",")[0]) <= step)


def merge_thermo(run_dir):
    """Append a resumed segment's rows (after the run's last step) to thermo.csv, then
    remove the segment's file (thermo.resume.csv); nothing done without one.

    Parameters
    ----------
    run_dir : str or pathlib.Path
    """
    run_dir = Path(run_dir)
    part, main = run_dir / THERMO_RESUMED, run_dir / THERMO
    if not part.exists():
        return
    rows = read_thermo(main) if main.exists() else None
    last = int(rows["step"][-1]) if rows is not None and len(rows["step"]) else -1
    with open(part) as f:
        lines = f.readlines()
    new = [line for line in lines if line[0].isdigit() and int(line.split(",")[0]) > last]
    head = main.read_text() if main.exists() else "".join(l for l in lines[:1] if not l[0].isdigit())
    write_atomic(main, head + "".join(new))  # no thermo.csv yet: the segment's header starts one
    part.unlink()


def merge_log(run_dir):
    """Append a resumed segment's LAMMPS log (log.resume.lammps) to log.lammps and remove it;
    nothing done without one.

    Parameters
    ----------
    run_dir : str or pathlib.Path
    """
    run_dir = Path(run_dir)
    part = run_dir / LOG_RESUMED
    if part.exists():
        with open(run_dir / LOG, "a") as f:
            f.write(part.read_text())
        part.unlink()


def cut_dump(path, step):
    """Drop the frames after `step` from a LAMMPS text dump, atom or local (in place,
    atomically); no file, nothing done.

    Parameters
    ----------
    path : str or pathlib.Path
        The dump.
    step : int
        The last frame's step kept, LAMMPS timesteps.
    """
    if not Path(path).exists():
        return
    tmp = Path(f"{path}.tmp")
    with open(path) as src, open(tmp, "w") as dst:
        keep = True
        for line in src:
            if line.startswith("ITEM: TIMESTEP"):
                frame_step = int(next(src))
                keep = frame_step <= step
                if keep:
                    dst.write(line)
                    dst.write(f"{frame_step}\n")
                continue
            if keep:
                dst.write(line)
        dst.flush()
        os.fsync(dst.fileno())
    os.replace(tmp, path)
    fsync_folder(Path(path).parent)


def cut_profile(path, step):
    """Drop the blocks after `step` from a fix ave/chunk file, and repeated headers (those
    after its first data line), atomically; no file, nothing done.

    Parameters
    ----------
    path : str or pathlib.Path
        A profile.chunk.
    step : int
        The last block's step kept, LAMMPS timesteps.
    """
    if not Path(path).exists():
        return
    out, header_done, keep = [], False, True
    with open(path) as f:
        for line in f:
            if line.startswith("#"):
                if not header_done:
                    out.append(line)
                continue
            header_done = True
            if not line.startswith(" "):          # block line: "step nchunks count"
                keep = int(line.split()[0]) <= step
            if keep:
                out.append(line)
    write_atomic(path, "".join(out))


def cut_outputs(run_dir, step):
    """Cut thermo, dumps and profile back to `step` (the restart the run resumes from).

    Parameters
    ----------
    run_dir : str or pathlib.Path
    step : int
        The restart's step, LAMMPS timesteps.
    """
    run_dir = Path(run_dir)
    cut_thermo(run_dir / THERMO, step)
    cut_dump(run_dir / DUMP, step)
    cut_dump(run_dir / PAIRS, step)
    cut_dump(run_dir / FORCES, step)
    cut_profile(run_dir / PROFILE, step)


def remove_outputs(run_dir):
    """Remove every DEM output of a run directory (OUTPUTS, and its DECKS copy).

    Parameters
    ----------
    run_dir : str or pathlib.Path
    """
    for name in OUTPUTS:
        (Path(run_dir) / name).unlink(missing_ok=True)
    shutil.rmtree(Path(run_dir) / DECKS, ignore_errors=True)
