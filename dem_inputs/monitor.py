"""Judging a run from its thermo series: failed, arrested, steady.

All functions take numpy arrays of the thermo.csv columns (time in sqrt(d/g), ke per
flowing grain in m g d, plate_vx in sqrt(g d)) and return plain values.
"""
import numpy as np

ARREST_KE = 1e-5       # m g d per grain: below this after ARREST_AFTER the flow has stopped
ARREST_AFTER = 10.0    # sqrt(d/g) of the tilted/sheared stage (MercuryDPM's hstop criterion)
STEADY_BLOCKS = 8      # block means through which the drift line is fitted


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
    plate driven at a set speed, the shear force the bed exerts on it, -plate_fx (under the
    set normal load its relative drift is the plate friction's, and unlike the ratio
    -plate_fx/plate_fz it is defined when the plate loses contact for an instant, fz = 0,
    seen at P0 = 5, u = 3); under a set stress, the plate speed and the KE.

    The KE of plate-driven shear is not watched: at u_plate <= 0.1 it is a train of
    rearrangement bursts (1e-5 to 7e-4 m g d per grain at u = 0.01), whose drift over a
    60-150 sqrt(d/g) window has a 1-sigma error of 60-100 % of its mean, so no window the
    runs can afford bounds it; its drift is recorded (campaign) but does not decide."""
    if deck == "chute":
        return [rows["ke"]]
    if params.get("drive") == "stress":
        return [rows["plate_vx"], rows["ke"]]
    return [-rows["plate_fx"]]


def criterion_text(window, tol):
    return (f"over the window from from_step to the end (at least {window:g} sqrt(d/g)), each "
            f"watched series (chute: ke; plate at set speed: its shear force -plate_fx; plate "
            f"at set stress: plate_vx and ke) changes by at most "
            f"{tol:g} of its mean along a straight line fitted through its {STEADY_BLOCKS} block "
            f"means, and that change is known to within {tol / 2:g} (1 sigma, from the block "
            f"means' scatter about the line); so does every window to the end from a later "
            f"start down to the shortest such one, and no shorter window (down to {window:g}) "
            f"drifts beyond {tol:g} by more than 2 sigma")


def drift(values):
    """(change, error): relative change of a series over its whole length, from the least-
    squares line through its STEADY_BLOCKS block means, and the 1-sigma error of that change
    from the block means' scatter about the line (blocks much longer than the series'
    correlation time, ~2-6 sqrt(d/g) for chute KE, are independent)."""
    means = np.array([b.mean() for b in np.array_split(values, STEADY_BLOCKS)])
    scale = abs(means.mean())
    if scale == 0:
        return np.inf, np.inf
    x = (np.arange(STEADY_BLOCKS) + 0.5) / STEADY_BLOCKS   # block centres, fraction of the window
    (slope, _), cov = np.polyfit(x, means / scale, 1, cov=True)
    return float(slope), float(np.sqrt(cov[0, 0]))


def window_verdict(series, tol):
    """'steady' when each series' drift over the window is at most tol and resolved to
    tol/2; 'drifting' when some series' drift exceeds tol by more than 2σ; else 'noisy'
    (consistent with tol, but the window is too short to bound the drift).

    A drift test, not block means within a band: block means within ±5 % let a steady
    acceleration through (seen: chute KE +13 % per 60 sqrt(d/g) passed four 7.5-unit blocks
    within 5 %), and the precision condition keeps a window too noisy to bound its drift
    (thin layers: KE wandering by 10-17 %) from counting as steady by chance."""
    verdict = "steady"
    for values in series:
        change, error = drift(values)
        if abs(change) - 2 * error > tol:
            return "drifting"
        if not (abs(change) <= tol and error <= tol / 2):
            verdict = "noisy"
    return verdict


def steady_state(step, time, series, window, tol, checks=200):
    """(reached, from_step): does the run end in a steady window, and since which step.

    Windows ending at the last row and starting from `window` before it back to the first
    row (up to `checks` of them) are judged by window_verdict, shortest first. Shorter
    ones may be too noisy to tell; none before the first steady one may be drifting. The
    steady window then grows back while it stays steady: from_step is its start, and the
    longer window also bounds the drift of a noisy series better."""
    if len(time) < 2 * STEADY_BLOCKS or time[-1] - time[0] < window:
        return False, None
    last_start = int(np.searchsorted(time, time[-1] - window, side="right")) - 1
    starts = np.unique(np.linspace(last_start, 0, checks).astype(int))[::-1]
    from_row = None
    for start in starts:
        verdict = window_verdict([s[start:] for s in series], tol)
        if verdict == "steady":
            from_row = start
        elif from_row is not None or verdict == "drifting":
            break
    return (False, None) if from_row is None else (True, int(step[from_row]))
