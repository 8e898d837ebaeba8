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


def criterion_text(window, tol):
    return (f"over the last {window:g} sqrt(d/g), split into {STEADY_BLOCKS} blocks, every "
            f"block mean of each watched series (ke; plate_vx for plane shear) is within "
            f"{tol:g} (relative) of the window mean")


def window_is_steady(series, tol):
    """True when each series' block means stay within tol of their mean (relative)."""
    for values in series:
        blocks = np.array([b.mean() for b in np.array_split(values, STEADY_BLOCKS)])
        scale = abs(blocks.mean())
        if scale == 0 or np.max(np.abs(blocks - blocks.mean())) > tol * scale:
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
    from_step = None
    for end in ends:
        start = np.searchsorted(time, time[end] - window)
        if window_is_steady([s[start:end + 1] for s in series], tol):
            if from_step is None:
                from_step = int(step[start])
        else:
            from_step = None
    return from_step is not None, from_step
