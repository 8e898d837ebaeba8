"""Numerical convergence: each numerical knob of in.simple_shear varied at a fixed
inertial number, against the run with every knob at the deck's default (the ladder's
settings, which calibrate every law), and the chutes' time step and base.

A knob's row holds the varied run's μ and φ, the reference's, their differences with
1σ errors (block errors added in quadrature), its cost in core-hours and whether it is
converged: |Δμ| ≤ MU_CONVERGED + 2σ and |Δφ| ≤ PHI_CONVERGED + 2σ. The knobs: the box
update cadence (deform_every), the time step (dt), the box (n_grains with its seed), the
packing (seed) and the drive (control: pressure held at p0, or constant volume at the
pressure-controlled run's φ), plus the thermo cadence of the stress averages, checked on
the committed series themselves (every THERMO_STRIDE steps against the full series).
Chute pairs (chute_rows) compare the bulk of steady chutes of the same physics at
another dt or on another base; there μ = tanθ, so they are converged on
|ΔI| ≤ CHUTE_I_CONVERGED + 2σ and |Δφ| ≤ PHI_CONVERGED + 2σ.
Units: μ, φ and I dimensionless (I = γ̇ d/√(σyy/ρp)), pressure in ρgd, u_surface in
√(gd), dt in √(d/g), deform_every and cadences in LAMMPS timesteps, cost in core-hours."""
import csv
import functools
from dataclasses import asdict
import io
import json
from pathlib import Path

import numpy as np

from dem_inputs import decks
from dem_inputs.engine import rundir
from dem_inputs.engine.checks import check
from dem_inputs.geometries import geometry_of
from validation.campaigns.costs import core_hours

MU_CONVERGED = 0.005
"""Largest |Δμ| (beyond 2σ) for a knob to count as converged: an eighth of the box-update
artefact (0.04) and below the 0.01 the single-material test allows between the simple
shear and a chute's tan θ; at the chutes' bulk I (0.15-0.35) dμ/dI ≈ 0.25, so 0.005 in μ
moves the I a law predicts at a given tan θ by ~0.02 (~10 %)."""
PHI_CONVERGED = 0.003
"""Largest |Δφ| (beyond 2σ): a tenth of the φ range of the ladder (0.56-0.60), below
φ's spread between the chutes' bulks at one angle."""
KNOBS = ("deform_every", "dt", "n_grains", "seed", "control")
"""The deck variables a convergence row varies, one at a time (n_grains comes with its
seed: another box is also another packing)."""
UNVARIED = {
    "plate dt": "the same contact law and dt = 1e-4 as the simple shear and the chutes, at a similar "
                "stiffness number kn/(P d) ~ 1e4 near the base of a 16 d layer: their dt rows stand "
                "for it (not run separately)",
    "plate drive, base freeze, gravity": "applied every step by their fixes (setforce/aveforce, freeze, "
                                         "gravity): no cadence to vary",
    "neighbour list": "rebuilt when a grain has moved half the 0.2 d skin, checked every step: no "
                      "contact is missed by construction",
    "profile and dump sampling": "read the state without acting on it: they set the noise of a mean, "
                                 "not the mean (the thermo-cadence rows measure it for the stresses)",
}
"""The numerical knobs of the chute and plate decks not varied by a DEM run, and why, as the
report lists them. The chute's dt is varied where the cases hold such pairs (chute_rows):
the first entry's "not run separately" is older than those rows."""
FILE = "convergence.csv"
COLUMNS = ("name", "knob", "value", "reference", "I", "mu", "mu_err", "phi", "phi_err",
           "pressure", "pressure_err", "mu_ref", "mu_ref_err", "phi_ref", "phi_ref_err", "d_mu",
           "d_mu_err", "d_phi", "d_phi_err", "I_ref", "d_I", "d_I_err", "u_surface", "d_u_surface",
           "d_u_surface_err", "core_h", "converged")


@functools.lru_cache(maxsize=1)
def _defaults():
    """The simple-shear deck's typed defaults, parsed once per process (every case asks)."""
    return check("simple_shear", decks.defaults("simple_shear"))


def varied_knobs(parameters):
    """{knob: value} of the KNOBS a simple-shear run's parameters set away from the deck's
    defaults (empty: a reference run, of the ladder).

    Parameters
    ----------
    parameters : dict
        A run's deck variables (its provenance's ``parameters``); a knob missing from them
        is at the deck's default.

    Returns
    -------
    dict
        {knob: value}, dt in √(d/g), deform_every in LAMMPS timesteps.
    """
    defaults = _defaults()
    return {k: parameters.get(k, defaults[k]) for k in KNOBS if parameters.get(k, defaults[k]) != defaults[k]}


def _label(varied):
    if "n_grains" in varied:
        return "box", f"{varied['n_grains']} grains, seed {varied.get('seed', _defaults()['seed'])}"
    knob = next(iter(varied))
    if knob == "control":
        return knob, "constant volume"
    return knob, f"{varied[knob]:g}"


def _reference_label(knob):
    d = _defaults()
    return {"box": f"{d['n_grains']} grains, seed {d['seed']}", "control": "sigma_yy held at p0",
            "seed": f"{d['seed']}"}.get(knob, f"{d.get(knob, '')}")


def _key(parameters):
    return round(float(parameters["p0"]), 6), round(float(parameters["inertial_number"]), 9)


def _row(name, knob, value, reference, bulk, ref_bulk, core_h):
    d_mu, d_phi = bulk["mu"] - ref_bulk["mu"], bulk["phi"] - ref_bulk["phi"]
    d_mu_err, d_phi_err = np.hypot(bulk["mu_err"], ref_bulk["mu_err"]), np.hypot(bulk["phi_err"], ref_bulk["phi_err"])
    converged = abs(d_mu) <= MU_CONVERGED + 2 * d_mu_err and abs(d_phi) <= PHI_CONVERGED + 2 * d_phi_err
    return {"name": name, "knob": knob, "value": value, "reference": reference, "I": bulk["I"],
            "mu": bulk["mu"], "mu_err": bulk["mu_err"], "phi": bulk["phi"], "phi_err": bulk["phi_err"],
            "pressure": bulk["pressure"], "pressure_err": bulk.get("pressure_err"),
            "mu_ref": ref_bulk["mu"], "mu_ref_err": ref_bulk["mu_err"], "phi_ref": ref_bulk["phi"],
            "phi_ref_err": ref_bulk["phi_err"], "d_mu": float(d_mu), "d_mu_err": float(d_mu_err),
            "d_phi": float(d_phi), "d_phi_err": float(d_phi_err), "I_ref": ref_bulk["I"],
            "d_I": float(bulk["I"] - ref_bulk["I"]),
            "d_I_err": float(np.hypot(bulk.get("I_err") or 0.0, ref_bulk.get("I_err") or 0.0)),
            "core_h": core_h, "converged": bool(converged)}


def convergence_rows(cases):
    """The convergence table of `cases` ((DemCase, bulk dict or None) of processed
    simple-shear cases): one row per case that varies a knob and has a reference at its
    p0 and requested I, in the order of the cases.

    Parameters
    ----------
    cases : list of (DemCase, dict or None)
        Cases of other decks, and simple-shear cases without a bulk, are skipped.

    Returns
    -------
    list of dict
        One row per varied case, the keys of COLUMNS but the u_surface ones (μ, φ, I and
        their differences dimensionless, pressure in ρgd, core_h in core-hours).
    """
    usable = [(case, bulk) for case, bulk in cases if geometry_of(case.deck).homogeneous and bulk is not None]
    references = {_key(case.parameters): bulk for case, bulk in usable if not varied_knobs(case.parameters)}
    rows = []
    for case, bulk in usable:
        varied = varied_knobs(case.parameters)
        reference = references.get(_key(case.parameters))
        if not varied or reference is None:
            continue
        knob, value = _label(varied)
        rows.append(_row(case.name, knob, value, _reference_label(knob), bulk, reference,
                         core_hours(case.provenance)))
    return rows


CHUTE_I_CONVERGED = 0.02
"""Largest |ΔI| (beyond 2σ) of a chute's bulk for its dt to count as converged: in a steady
chute μ = tanθ by force balance, so a numerical knob shows in the bulk I (and φ) instead;
MU_CONVERGED / (dμ/dI ≈ 0.25 at the chutes' I) = 0.02."""
TIMING_KEYS = ("dt", "steps", "settle_steps", "base_settle_steps", "thermo_every", "dump_every",
               "profile_every", "profile_sample", "restart_every")
"""Deck variables that a chute's dt row changes with dt (the same times in steps of dt)."""
BUILD_KEYS = ("initial", "h", "seed")
"""Deck variables of how a layer was built (a file, or a seed and h): two chutes that differ
only in them and in TIMING_KEYS are the same physics on another (or the same) base."""


def chute_rows(cases, chute_dt=1e-4):
    """Rows of pairs of steady chute cases of the same physics (every deck variable but
    TIMING_KEYS and BUILD_KEYS equal, and the same nominal h to 0.5 d): each run at a dt other
    than ``chute_dt`` (√(d/g)) against each at ``chute_dt`` (knob "chute dt" on the same base,
    "chute dt, another base" otherwise), and two runs at ``chute_dt`` on different bases
    ("chute base": a base from another file, e.g. the dt run's settled state; cases that
    differ only in their seed are realizations, validation.scoring.realizations, and make no
    row). A base is the same when its
    grains per area and probe-height spread are (the provenance's "base"). Bulk μ, φ and I
    (validation.post.chute_data.bulk_point) of both; converged when |ΔI| ≤
    CHUTE_I_CONVERGED + 2σ and |Δφ| ≤ PHI_CONVERGED + 2σ. ``cases``: DemCase of processed
    runs.

    Returns
    -------
    list of dict
        Rows of COLUMNS (pressure None; u_surface and d_u_surface in √(gd)).
    """
    steady = [case for case in cases  # layers on an incline: a bulk μ = tanθ
              if geometry_of(case.deck).angle is not None and case.profile is not None and case.steady_reached]
    dt = lambda c: float(c.provenance.get("dt") or c.parameters.get("dt", chute_dt))  # the run's, else the deck's
    value = lambda v: repr(float(v)) if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)
    physics = lambda c: (repr(sorted((k, value(v)) for k, v in c.parameters.items()
                                     if k not in TIMING_KEYS + BUILD_KEYS)),
                         round(2 * float(c.h)) / 2)
    base = lambda c: tuple((c.provenance.get("base") or {}).get(k) for k in ("grains_per_area", "probe_height_std"))
    at_dt = [c for c in steady if abs(dt(c) - chute_dt) < 1e-12]
    rows = []
    for varied in steady:
        for reference in at_dt:
            if varied.name == reference.name or physics(varied) != physics(reference):
                continue
            same_dt = abs(dt(varied) - chute_dt) < 1e-12
            if same_dt and varied.name < reference.name:
                continue  # a base pair once
            same_base = base(varied) == base(reference) and None not in base(varied)
            knob = ("chute base" if same_dt else "chute dt" if same_base else "chute dt, another base")
            if same_dt and same_base:
                continue  # a replica, not a knob
            if same_dt and varied.parameters.get("initial") == reference.parameters.get("initial") \
                    and varied.parameters.get("seed") != reference.parameters.get("seed"):
                continue  # realizations of one case: validation.scoring.realizations, not a knob
            rows.append(_chute_row(varied, reference, knob, dt))
    return rows


def _chute_row(varied, reference, knob, dt):
    """A chute pair's row; also the surface speeds u_s (√(gd), ChuteShape) and their
    difference, which the base's slip moves."""
    from validation.post.chute_data import bulk_point, dem_shape

    provenance = varied.provenance
    bulk, ref = (asdict(bulk_point(case.profile, varied.theta)) for case in (varied, reference))
    value = f"{dt(varied):g}" if knob != "chute base" else _base_label(provenance)
    label = f"{reference.name} ({dt(reference):g}, {_base_label(reference.provenance)})"
    row = _row(varied.name, knob, value, label, dict(bulk, pressure=None), ref, core_hours(provenance))
    surface, surface_ref = dem_shape(varied.profile), dem_shape(reference.profile)
    row.update(u_surface=surface.u_surface, d_u_surface=surface.u_surface - surface_ref.u_surface,
               d_u_surface_err=float(np.hypot(surface.u_surface_err, surface_ref.u_surface_err)))
    row["converged"] = bool(abs(row["d_I"]) <= CHUTE_I_CONVERGED + 2 * row["d_I_err"]
                            and abs(row["d_phi"]) <= PHI_CONVERGED + 2 * row["d_phi_err"])
    return row


def _base_label(provenance):
    base = provenance.get("base") or {}
    return f"base {base.get('grains_per_area')} grains/d^2, roughness {base.get('probe_height_std', 0):.3f} d"


def to_csv(rows):
    """The rows as CSV text (COLUMNS; floats to 6 significant digits).

    Parameters
    ----------
    rows : list of dict
        Rows with keys among COLUMNS (a missing key is an empty cell).

    Returns
    -------
    str
    """
    out = io.StringIO()
    writer = csv.DictWriter(out, COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    return out.getvalue()


def read_bulk(folder):
    """(provenance, bulk dict or None) of a processed simple-shear case folder.

    Parameters
    ----------
    folder : str or pathlib.Path

    Returns
    -------
    provenance : dict
    bulk : dict or None
        bulk.json (I, μ, φ dimensionless, pressure in ρgd), None without one.

    Raises
    ------
    FileNotFoundError
        No provenance.json in the folder.
    """
    folder = Path(folder)
    provenance = json.loads((folder / rundir.PROVENANCE).read_text())
    bulk = folder / "bulk.json"
    return provenance, (json.loads(bulk.read_text()) if bulk.exists() else None)
