"""The catalogue of a processed dataset (`rheo data list`): per case its kind, the
parameters a physicist chose, its status and the metric families that score it.

Units: theta in degrees, h and box lengths in d, p0 in ρgd, speeds in √(gd), I
dimensionless, times in √(d/g).
"""
from pathlib import Path

from dem_inputs.geometries import geometry_of
from validation.campaigns.dataset import processed_cases
from validation.post.dumps import read_provenance

SHOWN = ("theta", "h", "u_init", "p0", "us", "mu0", "inertial_number", "v", "ly", "lx", "seed")
"""The deck variables shown as a case's parameters (where its deck has them)."""


def case_status(record):
    """A processed case's status in a word or two: steady, not steady (the run went on
    flowing), arrested.

    Parameters
    ----------
    record : dict
        Its provenance.

    Returns
    -------
    str
    """
    if record["status"] == "arrested":
        return "arrested"
    return "steady" if record["steady"]["reached"] else "not steady"


def case_kind(record):
    """A processed case's kind, as the case table names it: hstop or hstart (a bisection's
    trial), hstop_trials (an ensemble's), ondem (started from the benchmark's file), else
    its geometry's kind (chute, shear, simple_shear, split_bottom).

    Parameters
    ----------
    record : dict
        Its provenance.

    Returns
    -------
    str
    """
    campaign = record.get("campaign", {})
    if "bisection" in campaign:
        return "hstart" if campaign["bisection"].get("start") == "rest" else "hstop"
    if "trial" in campaign:
        return "hstop_trials"
    if record.get("initial_source"):
        return "ondem"
    return geometry_of(record["deck"]).kind


def catalogue(data_dir):
    """One entry per processed case of `data_dir`, in the project's case table's order.

    Parameters
    ----------
    data_dir : str or pathlib.Path

    Returns
    -------
    list of dict
        ``name``, ``kind`` (case_kind), ``deck``,
        ``parameters`` ({variable: value} of SHOWN), ``status`` (case_status), ``files``
        (the case folder's files) and ``scored_by`` (the geometry's metric families:
        dem_inputs.geometries, ``tests``).

    Raises
    ------
    ValueError
        A case's provenance.json that is not a JSON object, or has a field of the wrong
        type (read_provenance: the file named).
    """
    entries = []
    for name in processed_cases(data_dir):
        folder = Path(data_dir) / name
        record = read_provenance(folder / "provenance.json")
        geometry = geometry_of(record["deck"])
        params = record["parameters"]
        entries.append({"name": name, "kind": case_kind(record), "deck": record["deck"],
                        "parameters": {k: params[k] for k in SHOWN if k in params},
                        "status": case_status(record), "files": sorted(p.name for p in folder.iterdir() if p.is_file()),
                        "scored_by": list(geometry.tests)})
    return entries


def catalogue_lines(entries):
    """The catalogue as text, one line per case.

    Parameters
    ----------
    entries : list of dict
        `catalogue`'s.

    Returns
    -------
    str
    """
    lines = []
    for e in entries:
        params = " ".join(f"{k}={v:g}" if isinstance(v, (int, float)) else f"{k}={v}" for k, v in e["parameters"].items())
        lines.append(f"{e['name']}: {e['kind']}, {params}; {e['status']}; scored by {', '.join(e['scored_by'])}")
    return "\n".join(lines)
