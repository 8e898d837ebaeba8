"""Judging a run from its thermo series: failed, arrested, steady.

All functions take numpy arrays of the thermo.csv columns (time in sqrt(d/g), ke per
flowing grain in m g d, plate_vx in sqrt(g d)) and return plain values.
"""
import numpy as np

ARREST_KE = 1e-5       # m g d per grain: below this after ARREST_AFTER the flow has stopped
ARREST_AFTER = 10.0    # sqrt(d/g) of the tilted/sheared stage (MercuryDPM's hstop criterion)
STEADY_BLOCKS = 4


def failure(rows, kn):
    """Why the run is broken (text), or None. `rows`: dict of arrays (thermo columns).

    Broken: a non-finite value in any column, or KE per grain above 0.005 kn m g d,
    i.e. grains faster than 0.1 d sqrt(kn/m), which overlap by more than 0.1 d on impact.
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


def arrested(time, ke):
    """True when KE per grain fell below ARREST_KE at a time >= ARREST_AFTER."""
    late = time >= ARREST_AFTER
    return bool(np.any(late) and ke[late][-1] < ARREST_KE)


def watched_series(deck, params, rows):
    """The series whose steadiness defines steady state: the chute's KE per grain; under a
    plate driven at a set speed, the friction the bed exerts on it, -plate_fx/plate_fz, and
    the KE (which catches the start-up of the velocity profile; in quasi-static shear it is
    dominated by rare rearrangement bursts, 1e-5 to 7e-4 m g d per grain at u = 0.01, so
    such runs need long windows); under a set stress, the plate speed and the KE."""
    if deck == "chute":
        return [rows["ke"]]
    if params.get("drive") == "stress":
        return [rows["plate_vx"], rows["ke"]]
    return [-rows["plate_fx"] / rows["plate_fz"], rows["ke"]]


def criterion_text(window, tol):
    return (f"over the last {window:g} sqrt(d/g), split into {STEADY_BLOCKS} blocks, every "
            f"block mean of each watched series (chute: ke; plate at set speed: plate friction "
            f"-plate_fx/plate_fz and ke; plate at set stress: plate_vx and ke) is within "
            f"{tol:g} (relative) of the window mean, and the means of its two halves differ by "
            f"less than {tol:g} of it; the steady window from from_step to the end passes the "
            f"same test as a whole")


def window_is_steady(series, tol):
    """True when each series' block means stay within tol of their mean and the means of
    its two halves differ by less than tol of it (both relative): block means alone let a
    slow, steady acceleration through (seen: KE +0.45 % per sqrt(d/g), ±4.5 % over 30),
    while the halves differ by 6.8 %; a fluctuating but steady series (plane shear, KE
    ±10 % bursts of ~10 sqrt(d/g)) keeps its halves within a few %."""
    for values in series:
        blocks = np.array([b.mean() for b in np.array_split(values, STEADY_BLOCKS)])
        scale = abs(blocks.mean())
        if scale == 0 or np.max(np.abs(blocks - blocks.mean())) > tol * scale:
            return False
        half = len(values) // 2
        if abs(values[half:].mean() - values[:half].mean()) > tol * scale:
            return False
    return True


def steady_state(step, time, series, window, tol, checks=200):
    """(reached, from_step): is the last `window` steady, and since which step it has been.

    Windows ending at up to `checks` evenly spaced rows are tested; from_step is the start
    of the first passing window after the last failing one.
    """
    if len(time) < 2 * STEADY_BLOCKS or time[-1] - time[0] < window:
        return False, None
    ends = np.unique(np.linspace(np.searchsorted(time, time[0] + window), len(time) - 1,
                                 checks).astype(int))
    first = None  # row where the current run of passing windows starts
    for end in ends:
        start = np.searchsorted(time, time[end] - window)
        if window_is_steady([s[start:end + 1] for s in series], tol):
            first = start if first is None else first
        else:
            first = None
    if first is None:
        return False, None
    last_start = np.searchsorted(time, time[-1] - window)
    for start in range(first, last_start + 1, max(1, (last_start - first) // checks)):
        if window_is_steady([s[start:] for s in series], tol):  # the whole steady window
            return True, int(step[start])
    return True, int(step[last_start])
