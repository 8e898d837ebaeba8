"""Post-processing of DEM runs (MDAnalysis): dumps and contacts, depth profiles and their
in-situ counterparts, the simple-shear bulk, the split-bottom field, and the numbers read
off chute and plate profiles. Reads run directories; knows nothing of cases, calibration or
scoring.

:data:`MEASUREMENTS` maps a geometry's ``measurement`` (dem_inputs.geometries.base.Geometry)
to what a finished run of it is processed into (validation.campaigns.jobs.process_case).
The modules behind each entry are imported when it is used (MDAnalysis takes seconds).
"""
import sys
from dataclasses import dataclass


@dataclass(frozen=True)
class Measurement:
    """What a finished run of a geometry is processed into.

    Attributes
    ----------
    file : str
        The processed case's file (profile.json, bulk.json, field.json).
    measure : callable
        ``measure(run_dir, record, rows, tol)``: the file's content (a dict, made
        JSON-able by rheo_model.results.to_jsonable) or None when the run has none (not
        steady, or a drifting window). `record` is the run's provenance (a measure may add
        its verdict to ``record["steady"]``), `rows` its thermo columns, `tol` the
        steady-state drift tolerance.
    indent : int or None
        The JSON file's indentation (None: one line).
    """
    file: str
    measure: object
    indent: int | None = None


def _steady_window(record):
    """The steady window's first step of a finished steady run, else None."""
    steady = record.get("steady") or {}
    return steady.get("from_step") if record.get("status") == "finished" and steady.get("reached") else None


def _profile(run_dir, record, rows, tol):
    """profile.json: the depth profile over the steady window (validation.post.profiles)."""
    from validation.post.profiles import profile_run

    start = _steady_window(record)
    return None if start is None else profile_run(run_dir, from_step=start).to_dict()


def _field(run_dir, record, rows, tol):
    """field.json: the split-bottom field over the steady window (validation.post.split_field),
    with its in-situ cross-check."""
    from validation.post.split_field import field_run

    start = _steady_window(record)
    return None if start is None else field_run(run_dir, from_step=start, check_insitu=True).to_dict()


def _bulk(run_dir, record, rows, tol):
    """bulk.json: a finished simple shear's bulk values (validation.post.bulk.steady_bulk),
    over its steady window or, when only noisy, its tail; None for a drifting window. The
    window verdict goes into the provenance's steady record; a box that missed its p0 is
    warned of on stderr."""
    from validation.post.bulk import pressure_warning, steady_bulk

    if record.get("status") != "finished":
        return None
    verdict, result = steady_bulk(run_dir, record, rows, tol)
    record["steady"]["window_verdict"] = verdict
    if result is None:
        return None
    if pressure_warning(result):
        print(f"   {record.get('name', run_dir)}: warning: {pressure_warning(result)}", file=sys.stderr)
    return {**result.to_dict(), "window_verdict": verdict}


MEASUREMENTS = {
    "profile": Measurement("profile.json", _profile),
    "bulk": Measurement("bulk.json", _bulk, indent=1),
    "field": Measurement("field.json", _field),
}
"""{geometry measurement: Measurement}: depth profiles (chute, plane shear under gravity),
a homogeneous shear's bulk values (simple shear), the split-bottom cell's field."""
