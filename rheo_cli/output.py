"""What every sub-command shares: printing results (one JSON object on stdout with --json,
a short summary otherwise), the exit statuses, and the checks of command-line numbers.

JSON has no inf or NaN. In --json output an infinite number is the string "inf" (or
"-inf"): "never", e.g. hstop where no layer up to --h-max flows, or mu0_c where the plate
never moves; null is a value that is undefined or not computed (NaN: an empty bin of a
DEM profile, a stress without stress columns, a band width without flow). Both read back
with float() / numpy (np.array(["inf", 1.0], dtype=float)).
"""
import json
import math
from pathlib import Path

import numpy as np

from dem_inputs.engine.errors import BadInput, Unavailable  # noqa: F401  (Unavailable: the sub-commands' exit status 4)
from rheo_model.results import to_jsonable

from rheo_cli.status import EXIT_BAD_INPUT, EXIT_ENVIRONMENT, EXIT_FAILED, EXIT_INTERNAL, EXIT_OK  # noqa: F401


def jsonable(obj):
    """Plain-Python copy of `obj` for JSON: numpy arrays and scalars converted, NaN as
    None (undefined), +-inf as the strings "inf" / "-inf" (never).

    Parameters
    ----------
    obj : object
        Nested dicts, lists, tuples, numpy arrays and scalars.

    Returns
    -------
    object
    """
    return to_jsonable(obj, infinity_as_text=True)


def emit(result, as_json, summary=None):
    """Print `result` (a dict) as JSON, or `summary(result)` (default: :func:`readable`).

    Parameters
    ----------
    result : dict
    as_json : bool
        One JSON object on stdout (--json).
    summary : callable, optional
        result -> the text to print without --json.
    """
    text = json.dumps(jsonable(result), allow_nan=False) if as_json else (summary or readable)(result)
    try:
        print(text, flush=True)  # a full disk is said here, about stdout, not at exit
    except BrokenPipeError:
        raise  # the reader left (`| head`): main() exits quietly
    except OSError as err:
        raise OSError(err.errno, err.strerror, "stdout (the command's output)") from None


TABLE_ROWS = 11
"""Rows :func:`readable` shows of a long profile (evenly spaced, both ends included)."""


def _cell(value):
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, float, np.integer, np.floating)):
        return f"{float(value):.4g}"
    return str(value)


def readable(result):
    """A result as text: one line per scalar (4 significant digits), a dict as 'k = v'
    pairs, and the lists of one length as the columns of a table (a long one thinned to
    TABLE_ROWS evenly spaced rows, and said so; --json gives every value).

    Parameters
    ----------
    result : dict

    Returns
    -------
    str
    """
    columns = {k: list(v) for k, v in result.items() if isinstance(v, (list, tuple, np.ndarray))}
    lengths = {len(v) for v in columns.values()}
    lines = []
    for key, value in result.items():
        if key in columns and len(lengths) > 1:
            lines.append(f"{key}: " + ", ".join(_cell(v) for v in value))
        elif isinstance(value, dict):
            lines.append(f"{key}: " + ", ".join(f"{k} = {_cell(v)}" for k, v in value.items()))
        elif key not in columns:
            lines.append(f"{key}: {_cell(value)}")
    if len(lengths) == 1:
        (n,) = lengths
        rows = sorted({round(k * (n - 1) / (TABLE_ROWS - 1)) for k in range(TABLE_ROWS)}) if n > TABLE_ROWS else range(n)
        table = [list(columns)] + [[_cell(columns[k][i]) for k in columns] for i in rows]
        widths = [max(len(row[j]) for row in table) for j in range(len(columns))]
        lines += ["  ".join(c.rjust(w) for c, w in zip(row, widths)) for row in table]
        if n > TABLE_ROWS:
            lines.append(f"({len(rows)} of {n} rows, evenly spaced; --json for all)")
    return "\n".join(lines)


def check_number(flag, value, low=-math.inf, high=math.inf, low_closed=False,
                 high_closed=False, unit="", integer=False):
    """`value` if it is a finite number in the range, else BadInput naming `flag` and
    the range (a list or tuple of values is checked value by value). None passes.

    Parameters
    ----------
    flag : str
        The option, for the message.
    value : float, list, tuple or None
    low, high : float, optional
        The range's ends.
    low_closed, high_closed : bool, optional
        Whether the range includes them.
    unit : str, optional
        The unit, for the message.
    integer : bool, optional
        Say "an integer" rather than "a finite number" in the message (the type is argparse's).

    Returns
    -------
    float, list, tuple or None
        `value`.

    Raises
    ------
    BadInput
        If a value is not finite or out of the range.
    """
    if value is None:
        return value
    if isinstance(value, (list, tuple)):
        for v in value:
            check_number(flag, v, low, high, low_closed, high_closed, unit, integer)
        return value
    above = value >= low if low_closed else value > low
    below = value <= high if high_closed else value < high
    if not (math.isfinite(value) and above and below):
        raise BadInput(f"{flag} = {value:g} is outside the allowed range: "
                         f"{describe_range(low, high, low_closed, high_closed, unit, integer)}")
    return value


def describe_range(low, high, low_closed=False, high_closed=False, unit="", integer=False):
    """The range as text for a message: 'a finite number > 0 d', 'an integer >= 1', ...

    Parameters
    ----------
    low, high : float
    low_closed, high_closed : bool, optional
    unit : str, optional
    integer : bool, optional

    Returns
    -------
    str
    """
    kind = "an integer" if integer else "a finite number"
    unit = f" {unit}" if unit else ""
    if low == -math.inf and high == math.inf:
        return kind
    if high == math.inf:
        return f"{kind} {'>=' if low_closed else '>'} {low:g}{unit}"
    if low == -math.inf:
        return f"{kind} {'<=' if high_closed else '<'} {high:g}{unit}"
    return (f"{kind} in {'[' if low_closed else '('}{low:g}, {high:g}"
            f"{']' if high_closed else ')'}{unit}")


def check_folder(flag, path):
    """`path` is, or can be made, a writable folder: BadInput naming `flag` if it is empty
    (or only blanks: Path("") would silently be the current folder), NotADirectoryError if
    it is a file or a file stands where one of its parent folders should be,
    PermissionError if it (or its nearest existing parent) is not writable, or takes no
    new folder (a read-only or pseudo file system, e.g. /proc).

    Parameters
    ----------
    flag : str
        The option, for the message.
    path : str or os.PathLike

    Raises
    ------
    BadInput, NotADirectoryError, PermissionError
        As above.
    """
    import os

    if not str(os.fspath(path)).strip():
        raise BadInput(f"{flag} is empty: give a folder name ('{flag} .' for the current folder)")
    path = Path(path)
    for folder in (path, *path.absolute().parents):
        if not folder.exists():
            continue
        if not folder.is_dir():
            where = "is a file" if folder == path else f"{folder} is a file"
            raise NotADirectoryError(f"{flag} {path}: {where}, not a folder")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise PermissionError(f"{flag} {path}: {folder} is not writable (permission denied)")
        _probe(flag, path, folder)
        return


def _probe(flag, path, folder):
    """Make and remove an empty folder in `folder`: what os.access cannot tell (a read-only
    or pseudo file system such as /proc, where even root makes nothing)."""
    import os
    import tempfile

    try:
        os.rmdir(tempfile.mkdtemp(prefix=".rheo-probe-", dir=folder))
    except OSError as err:
        raise PermissionError(f"{flag} {path}: no folder can be created in {folder} "
                              f"({os.strerror(err.errno) if err.errno else err})") from None


def check_file(flag, path, beside=(), value=None):
    """`path` can be written as a file through a rename (and so can each of the files
    `beside` it that the command writes with it, e.g. a table's schema), checked before
    anything is written: BadInput if it is empty, or stands for something else than a
    regular file that it would replace (a device such as /dev/null); IsADirectoryError if
    it or one beside it is a folder; FileNotFoundError if its folder does not exist (it is
    not created); NotADirectoryError if a file stands where that folder should be;
    PermissionError if no file can be created there.

    Parameters
    ----------
    flag : str
        The option, for the message.
    path : str or os.PathLike
    beside : iterable of (str, str or os.PathLike), optional
        (what, path) of the other files, for the message ("its Table Schema").
    value : str, optional
        The option's value as given, when the file is one the command writes in it
        (``--data DIR``: DIR/hstop_bisection.json); default `path`.

    Raises
    ------
    BadInput, IsADirectoryError, FileNotFoundError, NotADirectoryError, PermissionError
        As above.
    """
    import os

    if not str(os.fspath(path)).strip():
        raise BadInput(f"{flag} is empty: give a file name")
    path = Path(path)
    given = f"{flag} {path if value is None else value}: "
    for what, target in (("", path), *((f"{what} ", Path(p)) for what, p in beside)):
        where = given + (f"{what}{target} is " if what else "" if value is None else f"{target} is ")
        if target.is_dir():
            raise IsADirectoryError(f"{where}a folder, not a file")
        if target.exists() and not target.is_file():
            raise BadInput(f"{where}not a regular file (a device, a pipe?): it would be replaced")
    _check_file_folder(given, path)


def _check_file_folder(given, path):
    """The folder of the file `path` exists, is a folder, and takes a new file (`given`:
    the message's start, "--to OUT: ")."""
    import os
    import tempfile

    folder = path.parent
    if not folder.is_dir():
        blocker = next((p for p in (folder, *folder.absolute().parents) if p.exists()), None)
        if blocker is not None and not blocker.is_dir():
            raise NotADirectoryError(f"{given}{blocker} is a file, not a folder")
        raise FileNotFoundError(f"{given}the folder {folder} does not exist (create it first)")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise PermissionError(f"{given}{folder} is not writable (permission denied)")
    try:
        fd, probe = tempfile.mkstemp(prefix=".rheo-probe-", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise PermissionError(f"{given}no file can be created in {folder} "
                              f"({os.strerror(err.errno) if err.errno else err})") from None
