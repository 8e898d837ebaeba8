"""The schemas of a processed DEM case's files: JSON Schemas (draft 2020-12) for the JSON
files and Frictionless Table Schemas for the CSV files, kept in the dataset itself
(``<dataset>/schemas/``, SCHEMA_FOLDER) so that a copy of the folder carries them.

Which schema a file has follows from its name (SCHEMA_OF, and each measurement's own:
validation.post.MEASUREMENTS), and for thermo.csv from its case's deck (provenance.json
beside it): ``thermo.<deck>.schema.json``, made from the deck's geometry descriptor
(Geometry.thermo_columns: `thermo_schema`, written by `rheo data manifest`). The JSON checks
use `jsonschema`; the CSV checks here read the header (its columns must be among the
schema's fields, `fieldsMatch: superset`, and hold step, time and ke) and, when asked,
every cell against its field's type. Units are in each field's description.
"""
import csv
import fnmatch
import io
import json
from functools import lru_cache
from pathlib import Path

import numpy as np

from dem_inputs.engine import rundir
from dem_inputs.geometries import GEOMETRIES
from validation.post import MEASUREMENTS

SCHEMA_FOLDER = "schemas"
PROJECT_SCHEMAS = Path(__file__).resolve().parents[1] / "data" / "dem" / SCHEMA_FOLDER
"""The project's schemas (in the committed dataset); `rheo data manifest` copies them into
a user's folder."""
SCHEMA_OF = {"provenance.json": "provenance.schema.json",
             "hstop_bisection.json": "hstop_bisection.schema.json",
             "convergence.csv": "convergence.schema.json"}
"""File name -> its schema's file name, beside each measurement's (Measurement.file ->
Measurement.schema, validation.post.MEASUREMENTS: profile.json, bulk.json, field.json) and
thermo.csv's (thermo_schema_name)."""
REQUIRED_COLUMNS = ("step", "time", "ke")
UNDEFINED_NUMBERS = {"provenance.schema.json": ("steady/drift/*", "steady/drift_err/*",
                                                "steady/ke_drift", "steady/ke_drift_err")}
"""Where a JSON file of the dataset may hold NaN or Infinity (which Python's json writes and
JSON lacks), by its schema: the steady-state drifts of provenance.json, NaN when they cannot
be fitted and inf over a zero mean (dem_inputs.engine.monitor.drift; the dataset's index says
them in words). Anywhere else, e.g. a bulk.json's mu, they are refused, the key named."""


THERMO_DESCRIPTION = ("The run's thermo series every campaign.thermo_stride timesteps (provenance.json) and its "
                      "last two rows. Columns a deck version did not write are absent (fieldsMatch superset); "
                      "step, time and ke are always there.")


def thermo_schema(geometry):
    """The Table Schema of a deck's thermo.csv, from its descriptor's columns in order
    (Geometry.thermo_columns: name, type, description with the unit).

    Parameters
    ----------
    geometry : dem_inputs.geometries.Geometry

    Returns
    -------
    dict
    """
    return {"$id": thermo_schema_name(geometry.deck), "title": f"thermo.csv of {Path(geometry.deck_file).name}",
            "description": THERMO_DESCRIPTION,
            "fields": [{"name": c.name, "type": c.type, "description": c.description}
                       for c in geometry.thermo_columns],
            "fieldsMatch": "superset"}


def write_thermo_schemas(folder=PROJECT_SCHEMAS):
    """Write every registered geometry's thermo schema (`thermo_schema`) into `folder` where
    the file is missing or differs, so that a new geometry's thermo.csv has its schema
    without a file written by hand. Returns the names written.

    Parameters
    ----------
    folder : str or pathlib.Path, optional
        The project's schemas (the default: `rheo data manifest` copies them on).

    Returns
    -------
    list of str
    """
    written = []
    for geometry in GEOMETRIES.values():
        path = Path(folder) / thermo_schema_name(geometry.deck)
        text = json.dumps(thermo_schema(geometry), indent=1) + "\n"
        if not path.is_file() or path.read_text() != text:
            rundir.write_atomic(path, text)
            written.append(path.name)
    if written:  # the cached reads of the old files
        _load.cache_clear()
        _validator.cache_clear()
    return written


def thermo_schema_name(deck):
    """The Table Schema file of a deck's thermo.csv.

    Parameters
    ----------
    deck : str
        The provenance's deck (chute, shear_gravity, simple_shear, split_bottom).

    Returns
    -------
    str
    """
    return f"thermo.{deck}.schema.json"


def schema_name(relpath, deck_of):
    """The schema file (under SCHEMA_FOLDER) of a dataset file, or None (README.md, the
    schemas themselves).

    Parameters
    ----------
    relpath : str
        The file's path in the dataset, "/"-separated.
    deck_of : callable
        case folder name -> its deck (for thermo.csv).

    Returns
    -------
    str or None
    """
    parts = relpath.split("/")
    if parts[0] == SCHEMA_FOLDER:
        return None
    if parts[-1] == "thermo.csv" and len(parts) == 2:
        return thermo_schema_name(deck_of(parts[0]))
    measured = {m.file: m.schema for m in MEASUREMENTS.values()}
    return {**SCHEMA_OF, **measured}.get(parts[-1])


@lru_cache(maxsize=None)
def _load(folder, name):
    from validation.post.dumps import read_json_object

    return read_json_object(Path(folder) / name, "schema")


def load_schema(folder, name):
    """A schema of a dataset's SCHEMA_FOLDER (read once per process).

    Parameters
    ----------
    folder : str or pathlib.Path
        The dataset's schema folder.
    name : str

    Returns
    -------
    dict

    Raises
    ------
    ValueError
        The schema file is not a JSON object (read_json_object: the file named).
    """
    return _load(str(Path(folder).resolve()), name)


@lru_cache(maxsize=None)
def _validator(folder, name):
    import jsonschema

    return jsonschema.Draft202012Validator(_load(folder, name))


def json_problems(value, folder, name):
    """What makes a JSON document invalid against a JSON Schema: one line per error.

    Parameters
    ----------
    value : object
        The parsed document.
    folder : str or pathlib.Path
        The dataset's schema folder.
    name : str
        The schema's file name in it.

    Returns
    -------
    list of str
        "at <path>: <message>", empty when it validates.
    """
    validator = _validator(str(Path(folder).resolve()), name)
    errors = sorted(validator.iter_errors(value), key=lambda e: list(map(str, e.absolute_path)))
    return [f"at {'/'.join(map(str, e.absolute_path)) or '(top)'}: {e.message[:160]}" for e in errors]


BOOLEANS = ("true", "false", "True", "False", "TRUE", "FALSE", "1", "0")
"""Table Schema's default trueValues and falseValues."""


def _boolean(text):
    if text not in BOOLEANS:
        raise ValueError(text)


CONVERT = {"integer": int, "number": float, "boolean": _boolean, "string": str}


def _cell_ok(text, kind):
    """Whether one cell is of its field's type ("" is a missing value: Table Schema's
    default missingValues)."""
    try:
        text == "" or CONVERT[kind](text)
    except ValueError:
        return False
    return True


def _numeric_table(text, kinds):
    """Whether a table of numeric fields only parses whole (numpy, in C: the thermo series),
    its integer fields integral; False sends it to the row-by-row check, which names the cell."""
    if any(k not in ("integer", "number") for k in kinds):
        return False
    try:
        values = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1, ndmin=2)
    except ValueError:
        return False
    integers = [n for n, k in enumerate(kinds) if k == "integer"]
    return values.shape[1] == len(kinds) and bool(np.all(values[:, integers] == np.round(values[:, integers])))


def table_problems(text, schema, cells=True):
    """What makes a CSV text invalid against a Table Schema of this dataset: a header
    column that is not one of its fields (fieldsMatch superset), a missing step, time or
    ke (thermo), a row of the wrong length, and with `cells` a cell that is not of its
    field's type (the first few).

    Parameters
    ----------
    text : str
        The CSV text.
    schema : dict
        A Table Schema ({"fields": [{"name", "type"}, ...]}).
    cells : bool, optional
        Check every row (default); False checks the header only.

    Returns
    -------
    list of str
    """
    rows = csv.reader(io.StringIO(text))
    header = next(rows, None)
    if header is None:
        return ["empty: no header row"]
    types = {f["name"]: f["type"] for f in schema["fields"]}
    problems = [f"column {c!r} is not a field of {schema.get('$id', 'its schema')}" for c in header if c not in types]
    if schema.get("$id", "").startswith("thermo."):
        problems += [f"no column {c!r}" for c in REQUIRED_COLUMNS if c not in header]
    if problems or not cells:
        return problems
    kinds = [types[c] for c in header]
    if _numeric_table(text, kinds):
        return []
    converters = [CONVERT[k] for k in kinds]
    for number, row in enumerate(rows, start=2):
        if len(row) != len(header):
            problems.append(f"row {number}: {len(row)} cells, the header has {len(header)}")
        else:
            try:  # the fast path: every cell converts
                [convert(v) for convert, v in zip(converters, row) if v]
            except ValueError:
                problems += [f"row {number}, column {c!r}: {v!r} is not {k}" for c, v, k in zip(header, row, kinds)
                             if not _cell_ok(v, k)]
        if len(problems) >= 5:
            break
    return problems


def file_problems(name, text, folder, schema, cells=True):
    """What makes a dataset file's text invalid against its schema (JSON or Table Schema).

    Parameters
    ----------
    name : str
        The file's name (".json" or ".csv").
    text : str
    folder : str or pathlib.Path
        The dataset's schema folder.
    schema : str
        The schema's file name in it (schema_name).
    cells : bool, optional
        CSV: check every cell (default) or the header only.

    Returns
    -------
    list of str
    """
    if name.endswith(".csv"):
        return table_problems(text, load_schema(folder, schema), cells)
    try:
        value = json.loads(text, parse_constant=_NotJson)  # NaN, Infinity: kept to be named
    except json.JSONDecodeError as err:
        return [f"not JSON: {err}"]
    allowed = UNDEFINED_NUMBERS.get(schema, ())
    constants = [(path, token) for path, token in _not_json(value)
                 if not any(fnmatch.fnmatchcase(path, pattern) for pattern in allowed)]
    if constants:  # Python's json writes them, JSON has none (pandas, R, jq: an error or a string)
        return [f"at {path}: {token} is not a JSON number (null is an undefined value)" for path, token in constants]
    return json_problems(_as_floats(value), folder, schema)


def _as_floats(value):
    """The document with each _NotJson as the float it stands for (the allowed ones)."""
    if isinstance(value, _NotJson):
        return float(value.replace("Infinity", "inf"))
    if isinstance(value, dict):
        return {key: _as_floats(item) for key, item in value.items()}
    if isinstance(value, list):
        return [_as_floats(item) for item in value]
    return value


class _NotJson(str):
    """NaN, Infinity or -Infinity in a JSON text (json.loads' parse_constant), kept as its
    token so that the key holding it can be named."""


def _not_json(value, path=()):
    """(key path, token) of every _NotJson in a parsed document, in document order."""
    if isinstance(value, _NotJson):
        yield "/".join(map(str, path)) or "(top)", str(value)
    elif isinstance(value, dict):
        for key, item in value.items():
            yield from _not_json(item, path + (key,))
    elif isinstance(value, list):
        for index, item in enumerate(value):
            yield from _not_json(item, path + (index,))


def check_case_files(files, deck, schema_folder=PROJECT_SCHEMAS):
    """BadInput naming the first file of a processed case, as about to be written, that
    does not validate against its schema: the campaign's check that what it commits is
    what the schemas say (a thermo.csv of a deck without its thermo.<deck>.schema.json, a
    geometry of the user's own, is not checked).

    Parameters
    ----------
    files : dict of str
        {file name: text} of one case folder (validation.campaigns.jobs.process_case).
    deck : str
        The case's deck.
    schema_folder : str or pathlib.Path, optional
        Where the schemas are (default the project's).

    Raises
    ------
    BadInput
        A file whose text does not validate (its name, the schema, the first problems).
    """
    from dem_inputs.engine.errors import BadInput

    for name, text in files.items():
        schema = schema_name(f"case/{name}", lambda _: deck)
        if schema is None:
            continue
        if not (Path(schema_folder) / schema).is_file():
            continue  # a deck of a user's own geometry, without a thermo Table Schema: not checked
        problems = file_problems(name, text, schema_folder, schema)
        if problems:
            raise BadInput(f"{name} does not validate against {schema}: {'; '.join(problems[:3])}")
