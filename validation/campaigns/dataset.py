"""The DEM dataset as processed by `rheo dem campaign` (validation/campaigns/jobs.py): where it is,
how to read one case, and its index (README.md).

A processed case is a folder ``DATA/<name>/``: ``provenance.json`` (the runner's, plus a
``campaign`` block: purpose, overrides, steady window, CPU time), ``thermo.csv`` (the run's
thermo series thinned to every THERMO_STRIDE steps), and for flowing runs ``profile.json``
(the steady-window depth profile) or, for simple shear, ``bulk.json``, or, for the
split-bottom cell, ``field.json`` (validation.post.split_field): its geometry's measurement,
validation.post.MEASUREMENTS (read_measured). The project's own
dataset is DATA_DIR (committed); a user's case file is processed into a folder of its own.

Units as everywhere: lengths in d, velocities in √(gd), stresses in ρgd (ρ = φu ρp, rheo_model.units).
"""
import csv
import math
from pathlib import Path

from dem_inputs.engine import provenance, rundir
from dem_inputs.engine.monitor import STEADY_BLOCKS, STEADY_TOL, STEADY_WINDOW
from dem_inputs.geometries import geometry_of
from rheo_model.units import PHI_UNITS
from validation.campaigns.dem_case import DemCase
from validation.post import MEASUREMENTS
from validation.post.dumps import read_json_object

DATA_DIR = Path(__file__).resolve().parents[1] / "data" / "dem"
THERMO_STRIDE = 1000   # steps between the committed thermo rows
FLOWING_KE = 1e-3
"""KE per grain (m g d) above which a chute that did not reach steady state counts as
still flowing at its end (mean speeds ~0.05 sqrt(gd)); between this and the runner's
arrest threshold (1e-5) it is undecided (creeping, maybe stopping) and not committed."""
LAST_ROWS = 200
"""Thermo rows whose KE must all exceed FLOWING_KE (the last 2 sqrt(d/g) at the decks'
default thermo_every = 100 steps)."""


def load_case(name, data_dir=DATA_DIR):
    """A processed case: its provenance, thermo rows and measurement (read_measured).

    Parameters
    ----------
    name : str
        The case's name, its folder under ``data_dir``.
    data_dir : str or pathlib.Path, optional
        The processed dataset (default DATA_DIR, the committed one).

    Returns
    -------
    DemCase
        Its thermo is thermo.csv by column (every THERMO_STRIDE steps and the last row),
        empty for a file without rows; each measurement kind's file, ``case.<kind>``, None
        without one (case.profile: profile.json, None for arrested, unsteady or simple-shear
        runs; case.bulk: a simple-shear case's bulk.json; case.field: a split-bottom case's
        field.json); its folder ``data_dir/name``.

    Raises
    ------
    FileNotFoundError
        No provenance.json in the case's folder (a missing thermo.csv raises it too).
    BadInput
        A provenance.json that is not a provenance (dem_inputs.engine.provenance.read).
    ValueError
        A measurement's file (profile.json, ...) that is not a JSON object (read_json).
    """
    folder = Path(data_dir) / name
    record = provenance.read(folder / "provenance.json")
    if record is None:
        raise FileNotFoundError(2, "no processed case here (no provenance.json)", str(folder))
    with open(folder / "thermo.csv") as f:
        rows = list(csv.DictReader(f))
    thermo = {key: [float(r[key]) for r in rows] for key in rows[0]} if rows else {}
    return DemCase(name, record, thermo=thermo, folder=folder, measured=read_measured(folder))


def read_measured(folder):
    """Every measurement kind's file in a case folder (a processed case or a run directory).

    Parameters
    ----------
    folder : pathlib.Path

    Returns
    -------
    dict
        {kind: the file's JSON object, or None without one} of every kind of
        validation.post.MEASUREMENTS (DemCase's `measured`).

    Raises
    ------
    ValueError
        A file that is not a JSON object (read_json).
    """
    return {kind: read_json(folder / measured.file) for kind, measured in MEASUREMENTS.items()}


def read_json(path):
    """The JSON object in the file at `path` (a case's measurement: profile.json, bulk.json,
    field.json, ...), or None where there is none.

    Parameters
    ----------
    path : pathlib.Path

    Returns
    -------
    dict or None

    Raises
    ------
    ValueError
        The file is not UTF-8 JSON holding an object (validation.post.dumps.read_json_object:
        the file named).
    """
    return read_json_object(path, path.stem) if path.exists() else None


def processed_cases(data_dir=DATA_DIR, cases=None):
    """Names of the cases processed into ``data_dir``: in the order of ``cases`` (a case
    list, validation.campaigns.cases; default the project's table), then any others by name.

    Parameters
    ----------
    data_dir : str or pathlib.Path, optional
        The processed dataset (default DATA_DIR); hidden folders (a swap under way) are
        skipped.
    cases : list of dict, optional
        Loaded cases giving the order (default cases.project_cases()).

    Returns
    -------
    list of str
    """
    from validation.campaigns.cases import project_cases

    done = {p.parent.name for p in Path(data_dir).glob("*/provenance.json")
            if not p.parent.name.startswith(".")}  # a folder being swapped in (campaign)
    order = [c["name"] for c in (project_cases() if cases is None else cases)]
    return [n for n in order if n in done] + sorted(done - set(order))


def _bulk_table(data_dir, names):
    """Index lines for the simple-shear cases' bulk values (bulk.json)."""
    rows = []
    for name in names:
        path = Path(data_dir) / name / "bulk.json"
        if path.exists():
            b = read_json_object(path, "bulk")
            rows.append(f"| {name} | {b['I']:.4g} ± {b['I_err']:.2g} | {b['mu']:.4f} ± {b['mu_err']:.4f} | "
                        f"{b['phi']:.4f} ± {b['phi_err']:.4f} | {b['pressure']:.3g} | {b['stiffness']:.3g} | "
                        f"{b['strain_window'][0]:.2f}-{b['strain_window'][1]:.2f} | {b['window_verdict']} |")
    if not rows:
        return []
    return ["", "Homogeneous simple shear (validation/post/bulk.py), block averages over the strain window "
            "after the start-up transient: I from the measured shear rate, mu = tau_xy / sigma_yy, "
            "phi of the box, sigma_yy in rho g d, stiffness kn / (sigma_yy d); `noisy`: the drift "
            "test is consistent with the tolerance but does not resolve it to half (see provenance).", "",
            "| case | I | mu | phi | sigma_yy | kn/(P d) | strain | window |", "|---|---|---|---|---|---|---|---|"] + rows


UNDEFINED_DRIFT = "n/a (undefined)"
"""Index cell of a drift that monitor.drift could not compute (NaN in the provenance, or
null): the window held fewer than STEADY_BLOCKS thermo rows, so some block is empty (numpy's
"Mean of empty slice"), or the series held a non-finite value."""
ZERO_MEAN_DRIFT = "n/a (mean 0)"
"""Index cell of a drift relative to a series whose mean is 0 (monitor.drift: inf)."""


def drift_text(change, error):
    """One drift of a provenance's steady record as the index prints it: "+0.012 ± 0.004",
    or a word when it is not a number (never "+nan ± nan").

    Parameters
    ----------
    change, error : float or None
        The relative change of the watched series over the window and its 1σ error
        (dem_inputs.engine.monitor.drift; fractions of its mean, dimensionless).

    Returns
    -------
    str
        The signed pair to 3 decimals; UNDEFINED_DRIFT when either is not a number (None,
        NaN), ZERO_MEAN_DRIFT when either is infinite.
    """
    values = (change, error)
    if any(not isinstance(v, (int, float)) or math.isnan(v) for v in values):
        return UNDEFINED_DRIFT
    if any(math.isinf(v) for v in values):
        return ZERO_MEAN_DRIFT
    return f"{change:+.3f} ± {error:.3f}"


PREAMBLE = """\
A citable, checkable DEM reference of one granular material (the Frictionless Data Package
`datapackage.json` here lists every file with its SHA-256, size, schema and licence; its
version and `CHANGELOG.md` say what changed; `rheo data verify` checks a copy, `rheo data
export DIR --to table.csv` writes one tidy long table that pandas or R read without this
project; cite it with the repository's `CITATION.cff`).

What was simulated (LAMMPS, `dem_inputs/`): flows on a rough inclined plane (`chute_*`,
and the ON-DEM benchmark's `ondem_*`), arrest and start trials near the stopping height
(`hstop_*`, `hstart_*`: bisections in h at fixed angle, `hstop_bisection.json`), plane
shear under gravity below a rough plate at pressure p0 and speed u (`shear_*`),
homogeneous simple shear in a Lees-Edwards box at pressure p0 and inertial number I
(`simple_*`: the material's mu(I), phi(I); `convergence.csv`: its numerical knobs), and the
linear split-bottom cell (`split_*`: a velocity field, field.json).
Material (dem_inputs/README.md): Hookean contacts with tangential history, kn = 2e5 m g/d,
kt = 2/7 kn, normal damping 50 sqrt(g/d) per reduced mass (restitution ~0.88), tangential
damping half of it (contact set `project`; `ondem`: equal), friction 0.5, dt = 1e-4 sqrt(d/g);
diameters uniform in [0.9, 1.1] d, grain density 6/pi (mass 1 for d = 1); the standard
base is a frozen 1.2 d slice of a random packing (`chute_std_*`, `shear_std_*`); the
sparse-base series (names without `std`, monodisperse grains) is an older material: never
score the two together.
Arrest: a run stops when the KE per grain falls below 1e-5 m g d (`ke`) or E_kin/E_elastic
below 1e-5 (`elastic`, MercuryDPM's hstop test) at t >= 10 sqrt(d/g); an hstop trial that
still flows at t_max (500) counts as flowing.
Known limits: one realization (one seed: one base, one packing) per case unless its name is
tagged `_s{seed}`; block errors measure time noise, not the spread over realizations
(issue #29). The raw dumps are not part of the dataset: profiles and fields cannot be
recomputed from it, the thermo series are thinned (`campaign.thermo_stride` in each
provenance), and bulk.json's thermo-derived values are computed from the committed,
thinned series (since 1.0.0). The steady-state drifts in provenance were judged on the
full series: the chutes' recompute from thermo.csv to 0.02 sigma, the plates' and simple
shears' (stress series that decorrelate within 1000 steps) do not.
Licence: CC-BY-4.0 (data); dem_inputs/ondem/ files BSD 2-Clause.
"""
"""The index's fixed preamble: what was simulated, the material, the arrest rule, the known
limits and the licence."""


def _index_header():
    """The index's preamble (PREAMBLE, what a case folder holds, the units, the steady-state
    test) and its table header."""
    return ["# DEM reference dataset", "", *PREAMBLE.splitlines(), "",
            "Produced by `rheo dem campaign` from a case table with the project's decks and",
            "runner (cores and launcher per run in its provenance); the raw dumps stay in the runs",
            "folder. Per case: `provenance.json` (all parameters, seed, LAMMPS version, deck hash,",
            f"wall and CPU time, steady window), `thermo.csv` (every {THERMO_STRIDE} steps), `profile.json` (flowing runs:",
            "the depth profile over the steady window with block-average error bars; a run",
            "that kept flowing without reaching steady state has none and only shows that",
            "the layer did not stop).",
            f"Units: lengths in d, velocities in sqrt(g d), stresses in rho g d (rho = {PHI_UNITS:g} rho_p).", "",
            "Steady state (dem_inputs/engine/monitor.py): over the steady window (at least `window`",
            f"sqrt(d/g) long: {STEADY_WINDOW:g} for chutes, a plate displacement of 6 d and at least 30 for plane",
            "shear) the watched series (chute: KE; plane shear: the plate's shear force) changes",
            f"by at most {STEADY_TOL:g} of its mean along a line through {STEADY_BLOCKS} block means, known to within",
            f"{STEADY_TOL / 2:g} (1 sigma). `drift` is that change ± its error over the steady",
            "window, or over the last window of a run that did not reach steady state; `KE drift`",
            "the same for the KE (plane shear: recorded, not judged).",
            f"`{UNDEFINED_DRIFT}`: no drift could be fitted (the window held fewer than "
            f"{STEADY_BLOCKS} thermo rows, one per block, or a value that is not finite);",
            f"`{ZERO_MEAN_DRIFT}`: the series' mean over the window is 0, so it has no relative change.",
            "`purpose`: what the case serves, from the case table (the test family it feeds, the",
            "calibration, a convergence pair, a bisection trial, a benchmark); a case that serves",
            "none is retired from the table and the dataset (the git history keeps it).", "",
            "| case | purpose | status | steady from t | window | drift | KE drift | frames | "
            "max u_err / u_max | CPU s |",
            "|---|---|---|---|---|---|---|---|---|---|"]


def _index_row(name, data_dir):
    """One case's row of the index table."""
    case = load_case(name, data_dir)
    record, steady = case.provenance, case.steady
    t0 = "—" if steady["from_step"] is None else f"{steady['from_step'] * record['dt']:g}"
    if not case.steady_reached and case.status == "finished":
        t0 = "not steady" + (" (kept flowing)" if geometry_of(case.deck).can_arrest(case.parameters) else "")
    frames = err = "—"
    measured = next((case.measured.get(kind) for kind, m in MEASUREMENTS.items()
                     if m.velocity and case.measured.get(kind)), None)   # a field's u is (n_y, n_z): flattened
    if measured:
        flat = lambda rows: [v for row in rows for v in (row if isinstance(row, list) else [row])]
        u = [abs(v) for v in flat(measured["u"]) if v is not None]
        e = [v for v in flat(measured["u_err"]) if v is not None]
        frames = measured["n_frames"]
        err = f"{max(e) / max(u):.2g}" if u and e else "—"
    cpu = record.get("campaign", {}).get("cpu_time_s")
    window = drift = ke_drift = "—"
    if "drift" in steady:
        window = f"{steady['window']:g}"
        drift = ", ".join(drift_text(d, e) for d, e in zip(steady["drift"], steady["drift_err"]))
        ke_drift = drift_text(steady["ke_drift"], steady["ke_drift_err"])
    return (f"| {name} | {record.get('campaign', {}).get('purpose', '')} | {case.status} | "
            f"{t0} | {window} | {drift} | {ke_drift} | {frames} | {err} | "
            f"{'—' if cpu is None else f'{cpu:.0f}'} |")


def write_index(data_dir=DATA_DIR, cases=None):
    """Write ``data_dir/README.md``: every processed case with its status, steady window,
    error-bar size and CPU time (regenerated after each case, so it cannot go stale), the
    simple-shear cases' bulk values, and the cases of ``cases`` (default the project's table)
    not in it yet. The folder is created if missing; the file is replaced atomically.

    Parameters
    ----------
    data_dir : str or pathlib.Path, optional
        The processed dataset (default DATA_DIR).
    cases : list of dict, optional
        Loaded cases, the planned table (default cases.project_cases()).
    """
    from validation.campaigns.cases import project_cases

    cases = project_cases() if cases is None else cases
    names = processed_cases(data_dir, cases)
    lines = _index_header() + [_index_row(name, data_dir) for name in names]
    lines += _bulk_table(data_dir, names)
    missing = [c["name"] for c in cases if c["name"] not in names]
    if missing:
        lines += ["", "Not in the dataset (planned in the case table; `rheo dem campaign` "
                  "runs, resumes or extends them): not run yet, or run and left out as undecided "
                  f"(a chute with KE per grain between the arrest threshold and {FLOWING_KE:g} "
                  "at its end, neither steady, stopped nor clearly flowing): " + ", ".join(missing)]
    Path(data_dir).mkdir(parents=True, exist_ok=True)
    rundir.write_atomic(Path(data_dir) / "README.md", "\n".join(lines) + "\n")
