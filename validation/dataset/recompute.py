"""The processed numbers of a case recomputed from the case's own committed files.

What can be: a simple shear's bulk values that come from its thermo series (bulk.json's
I, mu, phi, sigma_yy with their block errors, the normal stresses, the measured shear
rate, the strain window, the stiffness and whether sigma_yy held p0: validation/post/bulk.py
on thermo.csv over the window from bulk.json's first step), and the steady-state drifts
of its provenance (dem_inputs/engine/monitor.py on thermo.csv over the steady window).
What cannot: the depth profiles (profile.json) and the split-bottom fields (field.json)
come from the runs' dumps, and bulk.json's profile_* and homogeneous from the run's
profile.chunk, none of which is committed (each is gigabytes to megabytes per run).
"""
import json
from pathlib import Path

import numpy as np

from dem_inputs.engine import monitor, rundir
from validation.post.bulk import PRESSURE_TOL, bulk_values

THERMO_BULK = ("I", "I_err", "mu", "mu_err", "phi", "phi_err", "pressure", "pressure_err",
               "normal_stresses", "shear_rate", "strain_window", "stiffness", "pressure_reached")
"""bulk.json's fields that come from thermo.csv (the rest from profile.chunk and the run's
parameters)."""


def bulk_from_thermo(folder):
    """bulk.json's THERMO_BULK fields of a processed simple-shear case, from its thermo.csv.

    Parameters
    ----------
    folder : str or pathlib.Path
        The case folder (provenance.json, thermo.csv, bulk.json).

    Returns
    -------
    dict
        The fields in bulk.json's units (validation.post.bulk.BulkResult).
    """
    folder = Path(folder)
    record = json.loads((folder / "provenance.json").read_text())
    bulk = json.loads((folder / "bulk.json").read_text())
    rows = rundir.read_thermo(folder / "thermo.csv")
    values = bulk_values(rows, record["parameters"], bulk["steps"][0])
    target = bulk.get("pressure_target")
    values["pressure_reached"] = target is None or abs(values["pressure"] / target - 1) <= PRESSURE_TOL
    return values


def steady_drift_from_thermo(folder):
    """The drift of each watched series and of the KE over the provenance's steady window,
    from the committed thermo.csv (monitor.drift over the rows from steady.from_step).

    Parameters
    ----------
    folder : str or pathlib.Path
        A case folder whose run reached steady state.

    Returns
    -------
    dict
        ``drift``, ``drift_err`` (lists, fractions of each series' mean), ``ke_drift``,
        ``ke_drift_err``, ``rows`` (the committed rows in the window).
    """
    folder = Path(folder)
    record = json.loads((folder / "provenance.json").read_text())
    rows = rundir.read_thermo(folder / "thermo.csv")
    window = {k: v[rows["step"] >= record["steady"]["from_step"]] for k, v in rows.items()}
    watched = monitor.watched_series(record["deck"], record["parameters"], window)
    drifts = [monitor.drift(series) for series in watched]
    ke = monitor.drift(window["ke"])
    return {"drift": [float(d) for d, _ in drifts], "drift_err": [float(e) for _, e in drifts],
            "ke_drift": float(ke[0]), "ke_drift_err": float(ke[1]), "rows": int(np.size(window["step"]))}
