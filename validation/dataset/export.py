"""The dataset as one tidy long table: one row per case, quantity and (where it has one)
coordinate, with its value, 1σ error, unit and the file it came from; written as CSV with
its Frictionless Table Schema beside it (``<OUT>.schema.json``), so that pandas or R read
it without this project.

Quantities (quantities()): each measurement's (validation.post.MEASUREMENTS, its rows:
the steady depth profiles of profile.json per bin, u, phi, I, mu, pressure at coordinate z;
the simple shears' bulk I, mu, phi, pressure, bulk.json; the split-bottom zone width W at
the surface and per height, field.json); the arrest trials' outcome, arrest time and t_max
(hstop/hstart trials: provenance.json); the plane shears' band width, creeping tail and
plate friction (validation.post.shear_data on profile.json and thermo.csv, as the scoring
computes them). Every case row carries the case's parameters (theta, h, p0, plate speed, I
asked, seed).
"""
import csv
import errno
import io
import json
import os
from pathlib import Path

from dem_inputs.engine import rundir
from dem_inputs.geometries import geometry_of
from validation.campaigns.dataset import processed_cases, read_measured
from validation.campaigns.dem_case import DemCase
from validation.post import MEASUREMENTS
from validation.post.dumps import read_provenance

COLUMNS = (
    ("case", "string", "the case (its folder in the dataset)"),
    ("deck", "string", "the LAMMPS deck: chute, shear_gravity, simple_shear, split_bottom"),
    ("series", "string", "standard (std base, polydisperse grains), sparse (the older monodisperse sparse-base "
                         "series: never score it with the standard one), ondem (the ON-DEM benchmark's files)"),
    ("theta", "number", "inclination, degrees"),
    ("h", "number", "layer thickness asked, d"),
    ("p0", "number", "plate or box pressure asked, rho g d"),
    ("plate_speed", "number", "plate speed asked, sqrt(g d) (split-bottom: the halves' relative speed)"),
    ("inertial_number_asked", "number", "simple shear: the I asked"),
    ("seed", "integer", "random seed of the packing (one realization per seed)"),
    ("quantity", "string", "what `value` is (listed in the schema's description)"),
    ("coordinate", "string", "what z is: height above base, depth below plate, height above the split-bottom base"),
    ("z", "number", "the bin's coordinate, d (empty: a scalar quantity)"),
    ("value", "number", "the quantity, in `unit`"),
    ("error", "number", "its 1 sigma error (block averages over the steady window), in `unit`"),
    ("text", "string", "a quantity's word (trial outcome: arrested or flowing)"),
    ("unit", "string", "unit of value and error: d, sqrt(g d), sqrt(d/g), rho g d, or 1 (dimensionless)"),
    ("source", "string", "the dataset file(s) the number comes from"),
)
BAND = {"band_width": "d", "tail_length": "d", "mu0": "1"}
"""validation.post.shear_data.ShearBand's fields exported, with their errors (``*_err``)."""
TRIAL_QUANTITIES = ("trial_outcome", "trial_arrest_time", "trial_t_max")
"""The arrest trials' quantities (from their provenance.json)."""


def quantities():
    """The table's quantities in words: each measurement kind's (Measurement.quantities, in
    the registry's order), the arrest trials' and the plane shears' band.

    Returns
    -------
    str
    """
    groups = [m.quantities for m in MEASUREMENTS.values() if m.quantities]
    groups += [TRIAL_QUANTITIES, tuple(f"shear_{quantity}" for quantity in BAND)]
    return "; ".join(", ".join(group) for group in groups)


def _series(name):
    return "ondem" if name.startswith("ondem") else "standard" if "std" in name or not name.startswith(
        ("chute_", "shear_", "hstop_", "hstart_")) else "sparse"


def _case_columns(case):
    """The columns every row of a case shares."""
    p = case.parameters
    return {"case": case.name, "deck": case.deck, "series": _series(case.name), "theta": p.get("theta"),
            "h": p.get("h"), "p0": p.get("p0"), "plate_speed": p.get("us", p.get("v")),
            "inertial_number_asked": p.get("inertial_number"), "seed": case.provenance.get("seed")}


def _trial_rows(case):
    campaign = case.provenance["campaign"]
    trial = campaign.get("bisection") or campaign.get("trial")
    source = f"{case.name}/provenance.json"
    outcome = {"arrested": "arrested", "finished": "flowing"}[case.status]
    arrest = (case.provenance.get("arrest_times") or {}).get("elastic")
    yield {"quantity": "trial_outcome", "text": outcome, "unit": "1", "source": source}
    yield {"quantity": "trial_arrest_time", "value": arrest, "unit": "sqrt(d/g)", "source": source}
    yield {"quantity": "trial_t_max", "value": trial["t_max"], "unit": "sqrt(d/g)", "source": source}


def _band_rows(folder, case):
    from validation.post.shear_data import plate_speed, shear_band

    start = case.steady["from_step"] or 0
    thermo = rundir.read_thermo(folder / "thermo.csv")
    us = case.geometry["us"] or plate_speed(thermo, start)[0]
    band = shear_band(case.profile, thermo, us, case.geometry["p0"], from_step=start)
    source = f"{case.name}/profile.json, thermo.csv (validation.post.shear_data.shear_band)"
    for quantity, unit in BAND.items():
        yield {"quantity": f"shear_{quantity}", "value": getattr(band, quantity),
               "error": getattr(band, f"{quantity}_err"), "unit": unit, "source": source}


def case_rows(data_dir, name):
    """The table's rows of one processed case.

    Parameters
    ----------
    data_dir : str or pathlib.Path
    name : str

    Returns
    -------
    list of dict
        Keys among COLUMNS' names; None where a row has no such value.

    Raises
    ------
    ValueError
        A provenance.json or measurement file (profile.json, bulk.json, ...) of the case
        that is not a JSON object (validation.post.dumps.read_json_object: the file named).
    """
    folder = Path(data_dir) / name
    case = DemCase(name, read_provenance(folder / "provenance.json"), measured=read_measured(folder))
    campaign = case.provenance.get("campaign", {})
    rows = []
    if "bisection" in campaign or "trial" in campaign:
        rows += _trial_rows(case)
    for kind, measured in MEASUREMENTS.items():
        if case.measured[kind] is not None:
            rows += [{**row, "source": f"{name}/{measured.file}"} for row in measured.rows(case.measured[kind])]
    if case.profile is not None and geometry_of(case.deck).scored_by("shear") and case.steady_reached:
        rows += _band_rows(folder, case)
    shared = _case_columns(case)
    return [{**shared, **row} for row in rows]


def table_schema():
    """The table's Frictionless Table Schema.

    Returns
    -------
    dict
    """
    return {"title": "The DEM reference dataset as a tidy long table (validation/dataset/export.py)",
            "description": f"One row per case, quantity and coordinate. Quantities: {quantities()}.",
            "fields": [{"name": n, "type": t, "description": d} for n, t, d in COLUMNS],
            "missingValues": [""]}


def _cell(value):
    if value is None or (isinstance(value, float) and value != value):
        return ""
    return repr(value) if isinstance(value, float) else str(value)


def schema_path(out):
    """The Table Schema written beside the CSV `out`: ``<out>.schema.json``.

    Parameters
    ----------
    out : str or pathlib.Path

    Returns
    -------
    pathlib.Path
    """
    return Path(os.fspath(out) + ".schema.json")


def export(data_dir, out):
    """Write the tidy table of a processed dataset to `out` (CSV) and its Table Schema to
    ``<out>.schema.json``.

    Parameters
    ----------
    data_dir : str or pathlib.Path
        A processed dataset.
    out : str or pathlib.Path
        The CSV file to write (its folder must exist).

    Returns
    -------
    dict
        ``out``, ``schema`` (paths), ``rows``, ``cases`` (cases with rows).

    Raises
    ------
    IsADirectoryError
        If `out` or its schema's path is a folder: checked before either file is written.
    """
    out, schema = Path(out), schema_path(out)
    for path in (out, schema):
        if path.is_dir():
            raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(path))
    rows, cases = [], 0
    for name in processed_cases(data_dir):
        found = case_rows(data_dir, name)
        cases += bool(found)
        rows += found
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow([n for n, _, _ in COLUMNS])
    writer.writerows([_cell(row.get(n)) for n, _, _ in COLUMNS] for row in rows)
    rundir.write_atomic(out, text.getvalue())
    rundir.write_atomic(schema, json.dumps(table_schema(), indent=1) + "\n")
    return {"out": str(out), "schema": str(schema), "rows": len(rows), "cases": cases}
