"""Judging a run from its thermo series: failed, arrested, steady.

The functions take the thermo.csv columns as numpy arrays, `rows` a dict of them by
column name (step in LAMMPS timesteps, time in sqrt(d/g), ke per flowing grain in m g d,
plate_vx in sqrt(g d)), and return plain values, or the series and rows they select.
Windows and times are in sqrt(d/g); drifts and tolerances are relative (fractions of a
series' mean).
"""
import numpy as np

from dem_inputs.geometries import geometry_of

ARREST_KE = 1e-5       # m g d per grain: below this after ARREST_AFTER the flow has stopped
ARREST_RATIO = 1e-5    # E_kin / E_elastic below this after ARREST_AFTER: stopped (MercuryDPM)
ARREST_AFTER = 10.0    # sqrt(d/g) of the tilted/sheared stage (MercuryDPM's hstop criterion)
ARREST_CRITERIA = ("ke", "elastic")
"""`ke`: translational KE per flowing grain below ARREST_KE (the project's test since
session 1); `elastic`: the ratio of that KE to the elastic energy per grain (thermo column
`elastic`, |F|^2/(2 kn) over the contacts) below ARREST_RATIO, MercuryDPM's hstop test,
10^4-10^5 times stricter for a layer of a few d (E_elastic ~ 1e-5 - 1e-4 m g d per grain)."""
STEADY_BLOCKS = 8      # block means through which the drift line is fitted
STEADY_WINDOW = 60.0
"""sqrt(d/g): default steady window. Detrended chute KE fluctuates 1.5-3 % (h >= 7) with a
correlation time of 2-6 sqrt(d/g), so 60 units bound a drift to +-1-2.5 % (1 sigma); over
30 units the error of a drift is 2-5 %, as large as the tolerance."""
STEADY_TOL = 0.05
"""Default largest relative change of a watched series over the steady window (drift):
5 % of KE per 60 sqrt(d/g) is a mean acceleration of ~0.1 % of g sin(theta), a bias of
~0.001 in a chute's mu = tau/P, below its error bar."""


def failure(rows, kn):
    """Why the run is broken (text), or None. `rows`: dict of arrays (thermo columns).

    Broken: a non-finite value in any column, or KE per grain above 0.005 kn m g d,
    i.e. grains faster than 0.1 d sqrt(kn/m), which overlap by more than 0.1 d on impact.

    Parameters
    ----------
    rows : dict of str to numpy.ndarray
        Thermo columns by name, with ``step`` and ``ke`` (m g d per flowing grain).
    kn : float
        The normal stiffness, m g/d.

    Returns
    -------
    str or None
        The reason, naming the first step where it shows, or None.
    """
    for name, values in rows.items():
        if not np.all(np.isfinite(values)):
            step = rows["step"][~np.isfinite(values)][0]
            return f"non-finite {name} at step {step:.0f}: the integration blew up"
    ke_max = 0.005 * kn
    if np.any(rows["ke"] > ke_max):
        step = rows["step"][rows["ke"] > ke_max][0]
        return (f"kinetic energy per grain above {ke_max:g} m g d at step {step:.0f}: grains "
                "overlap by more than 0.1 d on impact (time step too large, or an explosion)")
    return None


def arrest_measure(rows, criterion="ke"):
    """(series, threshold) of an arrest criterion (ARREST_CRITERIA) on thermo rows.

    Parameters
    ----------
    rows : dict of str to numpy.ndarray
        Thermo columns by name: ``ke`` (m g d per flowing grain), and ``elastic`` (m g d per
        flowing grain) for the elastic criterion.
    criterion : {"ke", "elastic"}, optional
        The criterion.

    Returns
    -------
    series : numpy.ndarray
        The KE per grain (m g d), or the ratio KE / elastic energy (dimensionless).
    threshold : float
        ARREST_KE (m g d) or ARREST_RATIO.

    Raises
    ------
    ValueError
        An unknown criterion, or ``elastic`` without the thermo column ``elastic``.
    """
    if criterion == "ke":
        return rows["ke"], ARREST_KE
    if criterion == "elastic":
        if "elastic" not in rows:
            raise ValueError("arrest = elastic needs the thermo column 'elastic' (chute deck)")
        with np.errstate(over="ignore"):  # no contact at all (a thin layer in flight): inf, moving
            return rows["ke"] / np.maximum(rows["elastic"], np.finfo(float).tiny), ARREST_RATIO
    raise ValueError(f"arrest = {criterion!r} is not a criterion: one of {', '.join(ARREST_CRITERIA)}")


def arrested(rows, criterion="ke"):
    """True when the criterion's series is below its threshold at the last row, and that row
    is at a time >= ARREST_AFTER (sqrt(d/g)).

    Parameters
    ----------
    rows : dict of str to numpy.ndarray
        Thermo columns by name, with ``time`` (sqrt(d/g)).
    criterion : {"ke", "elastic"}, optional
        The criterion (arrest_measure).

    Returns
    -------
    bool

    Raises
    ------
    ValueError
        As arrest_measure.
    """
    series, threshold = arrest_measure(rows, criterion)
    late = rows["time"] >= ARREST_AFTER
    return bool(np.any(late) and series[late][-1] < threshold)


def arrest_text(rows, criterion="ke"):
    """The arrest as provenance's message says it: the criterion's last value, its
    threshold and the last row's time (sqrt(d/g)).

    Parameters
    ----------
    rows : dict of str to numpy.ndarray
        Thermo columns by name.
    criterion : {"ke", "elastic"}, optional
        The criterion (arrest_measure).

    Returns
    -------
    str

    Raises
    ------
    ValueError
        As arrest_measure.
    """
    series, threshold = arrest_measure(rows, criterion)
    name = "KE per grain" if criterion == "ke" else "E_kin / E_elastic"
    return (f"{name} {series[-1]:.3g} < {threshold:g} at t = {rows['time'][-1]:.1f} >= "
            f"{ARREST_AFTER:g} sqrt(d/g)")


def watched_series(deck, params, rows):
    """The series whose steadiness defines steady state: the geometry's own
    (dem_inputs.geometries: the chute's KE per grain, the plate's shear force or speed,
    the simple-shear box's friction and sigma_yy).

    Parameters
    ----------
    deck : str
        A geometry's deck name.
    params : dict
        The run's typed deck variables.
    rows : dict of str to numpy.ndarray
        Thermo columns by name.

    Returns
    -------
    list of numpy.ndarray
        Geometry.watched.
    """
    return geometry_of(deck).watched(rows, params)


def criterion_text(window, tol, fluctuating=False):
    """The steady-state criterion in words, as provenance records it.

    Parameters
    ----------
    window : float
        The shortest steady window, sqrt(d/g).
    tol : float
        The largest relative drift over a window.
    fluctuating : bool, optional
        The geometry's Geometry.fluctuating (steady_state's accept_noisy).

    Returns
    -------
    str
    """
    return (f"over the window from from_step to the end (at least {window:g} sqrt(d/g)), each "
            f"watched series (chute: ke; plate at set speed: its shear force -plate_fx; plate "
            f"at set stress: plate_vx and ke; simple shear: mu = -pxy/pyy and pyy; split-bottom: "
            f"half_vx) changes by at most {tol:g} of its mean along a straight line fitted through "
            f"its {STEADY_BLOCKS} block means, and that change is known to within {tol / 2:g} (1 "
            f"sigma, from the block means' scatter about the line); so does every window to the end "
            f"from a later start down to the shortest such one, and no shorter window (down to "
            f"{window:g}) drifts beyond {tol:g} by more than 2 sigma"
            + (f"; this geometry's series wanders on the runs' own scales, so a window whose drift "
               f"is not known to within {tol / 2:g} counts as steady when it does not exceed {tol:g} "
               f"by more than 2 sigma" if fluctuating else ""))


def block_means(values, n_blocks=STEADY_BLOCKS):
    """Means of `values` over `n_blocks` consecutive blocks of (nearly) equal length.

    Parameters
    ----------
    values : numpy.ndarray
        A series.
    n_blocks : int, optional
        Blocks (numpy.array_split).

    Returns
    -------
    numpy.ndarray
        Shape (n_blocks,).
    """
    return np.array([b.mean() for b in np.array_split(values, n_blocks)])


def drift(values, n_blocks=STEADY_BLOCKS):
    """(change, error): relative change of a series over its whole length, from the least-
    squares line through its `n_blocks` block means, and the 1-sigma error of that change
    from the block means' scatter about the line (blocks much longer than the series'
    correlation time, ~2-6 sqrt(d/g) for chute KE, are independent). (nan, nan) when it
    cannot be fitted: fewer values than blocks (or 3), or a value that is not finite (the window
    verdict is then 'noisy', never 'steady').

    Parameters
    ----------
    values : array_like
        A series (one thermo column over the window).
    n_blocks : int, optional
        Blocks (len(values): the values are themselves independent block means).

    Returns
    -------
    change : float
        The fitted line's rise from the window's start to its end over the mean of the
        block means (relative); inf when that mean is 0.
    error : float
        Its 1-sigma error (relative); inf when the mean is 0.
    """
    values = np.asarray(values, dtype=float)
    if len(values) < max(n_blocks, 3) or not np.all(np.isfinite(values)):
        return np.nan, np.nan
    means = block_means(values, n_blocks)
    scale = abs(means.mean())
    if scale == 0:
        return np.inf, np.inf
    x = (np.arange(n_blocks) + 0.5) / n_blocks   # block centres, fraction of the window
    (slope, _), cov = np.polyfit(x, means / scale, 1, cov=True)
    return float(slope), float(np.sqrt(cov[0, 0]))


def window_verdict(series, tol):
    """'steady' when each series' drift over the window is at most tol and resolved to
    tol/2; 'drifting' when some series' drift exceeds tol by more than 2σ; else 'noisy'
    (consistent with tol, but the window is too short to bound the drift).

    A drift test, not block means within a band: block means within ±5 % let a steady
    acceleration through (seen: chute KE +13 % per 60 sqrt(d/g) passed four 7.5-unit blocks
    within 5 %), and the precision condition keeps a window too noisy to bound its drift
    (thin layers: KE wandering by 10-17 %) from counting as steady by chance.

    Parameters
    ----------
    series : list of numpy.ndarray
        The watched series over the window.
    tol : float
        The largest relative drift.

    Returns
    -------
    {"steady", "drifting", "noisy"}
    """
    verdict = "steady"
    for values in series:
        change, error = drift(values)
        if abs(change) - 2 * error > tol:
            return "drifting"
        if not (abs(change) <= tol and error <= tol / 2):
            verdict = "noisy"
    return verdict


def steady_state(step, time, series, window, tol, checks=200, accept_noisy=False):
    """(reached, from_step): does the run end in a steady window, and since which step.

    Windows ending at the last row and starting from `window` before it back to the first
    row (up to `checks` of them) are judged by window_verdict, shortest first. Shorter
    ones may be too noisy to tell; none before the first steady one may be drifting. The
    steady window then grows back while it stays steady: from_step is its start, and the
    longer window also bounds the drift of a noisy series better. With `accept_noisy` (a
    geometry whose series wanders on the runs' own scales: Geometry.fluctuating) a noisy
    window counts as steady: no drift beyond `tol` is seen at 2σ; a window that drifts
    (an initial transient larger than the wandering) still ends the growth.

    Parameters
    ----------
    step : numpy.ndarray
        The rows' steps, LAMMPS timesteps.
    time : numpy.ndarray
        The rows' times, sqrt(d/g).
    series : list of numpy.ndarray
        The watched series, one value per row.
    window : float
        The shortest window, sqrt(d/g).
    tol : float
        The largest relative drift (window_verdict).
    checks : int, optional
        Most window starts judged (spread evenly from the shortest window to the first row).
    accept_noisy : bool, optional
        Count a 'noisy' window as steady.

    Returns
    -------
    reached : bool
        Whether a steady window ends at the last row; False when the rows are fewer than
        2 STEADY_BLOCKS or span less than `window`.
    from_step : int or None
        The step of the steady window's first row, or None.
    """
    if len(time) < 2 * STEADY_BLOCKS or time[-1] - time[0] < window:
        return False, None
    last_start = int(np.searchsorted(time, time[-1] - window, side="right")) - 1
    starts = np.unique(np.linspace(last_start, 0, checks).astype(int))[::-1]
    from_row = None
    for start in starts:
        verdict = window_verdict([s[start:] for s in series], tol)
        if verdict == "steady" or (accept_noisy and verdict == "noisy"):
            from_row = start
        elif from_row is not None or verdict == "drifting":
            break
    return (False, None) if from_row is None else (True, int(step[from_row]))


def judged_rows(deck, rows, params):
    """The thermo rows a steady window may hold: the geometry's choice (all of them, or for
    simple shear those after its start-up transient of strain, for the split-bottom after
    its zone has formed).

    Parameters
    ----------
    deck : str
        A geometry's deck name.
    rows : dict of str to numpy.ndarray
        Thermo columns by name.
    params : dict
        The run's typed deck variables.

    Returns
    -------
    dict of str to numpy.ndarray
        Geometry.judged_rows.
    """
    return geometry_of(deck).judged_rows(rows, params)


def steady_record(deck, params, rows, window, tol):
    """The steady-state verdict of a run's thermo series, as its provenance records it:
    reached, from_step (steady_state over judged_rows), window, criterion, and the drift
    (relative change and its 1 sigma error, `drift`) of each watched series and of the KE
    over the steady window, or over the last window when there is none.

    Parameters
    ----------
    deck : str
        A geometry's deck name.
    params : dict
        The run's typed deck variables.
    rows : dict of str to numpy.ndarray
        The run's thermo columns by name.
    window : float
        The shortest steady window, sqrt(d/g).
    tol : float
        The largest relative drift.

    Returns
    -------
    dict
        ``reached`` (bool), ``from_step`` (int or None, LAMMPS timesteps), ``window``
        (sqrt(d/g)), ``criterion`` (criterion_text); and, unless the judged rows are fewer
        than STEADY_BLOCKS, ``drift`` and ``drift_err`` (lists, one per watched series,
        relative) and ``ke_drift``, ``ke_drift_err`` (relative).
    """
    rows = judged_rows(deck, rows, params)
    record = {"reached": False, "from_step": None, "window": window,
              "criterion": criterion_text(window, tol, geometry_of(deck).fluctuating)}
    if len(rows["step"]) < STEADY_BLOCKS:  # no block means to fit a drift through
        return record
    watched = watched_series(deck, params, rows)
    reached, from_step = steady_state(rows["step"], rows["time"], watched, window, tol,
                                      accept_noisy=geometry_of(deck).fluctuating)
    start = (np.searchsorted(rows["step"], from_step) if reached
             else np.searchsorted(rows["time"], rows["time"][-1] - window))
    drifts = [drift(s[start:]) for s in watched + [rows["ke"]]]
    return {**record, "reached": reached, "from_step": from_step,
            "drift": [d for d, _ in drifts[:-1]], "drift_err": [e for _, e in drifts[:-1]],
            "ke_drift": drifts[-1][0], "ke_drift_err": drifts[-1][1]}
