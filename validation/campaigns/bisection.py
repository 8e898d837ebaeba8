"""hstop(θ) by bisection: the thickest layer that stops on a chute at θ, to a stated resolution.

The protocol is MercuryDPM's FlowRulePaper's (issue #23):
- each trial starts *flowing*: a Bagnold profile of surface speed
  u_s = (2/3) I_start √(φ cosθ) h^{3/2} (eq. 2.3 at I = START_INERTIAL_NUMBER),
  so that an arrest measures hstop (a flow stopping), not hstart (an hstart bisection,
  start = "rest", runs the same protocol from a layer settled at rest);
- it has *arrested* when E_kin/E_elastic < 1e-5 after t = 10 √(d/g) (arrest = "elastic",
  dem_inputs.engine.monitor);
- a layer still moving at t_max has *flowed*.

The bracket [arrested h, flowing h] starts from the table's `low` and `high`, both run as
trials; an end on the wrong side moves the bracket outwards by the table's width
(high − low), not below one grain. Each next trial is the midpoint, until the width is at most `resolution`.
The workflow's state is the data: a trial's outcome is read off its processed run
(validation/data/dem/<name>/provenance.json), so a campaign run again goes on where the
last one stopped.

Units: h in d (the nominal thickness, grain volume / (φu × base area)), θ in degrees, times
in √(d/g)."""
from dataclasses import dataclass
from math import cos, radians
from pathlib import Path

from dem_inputs.geometries.base import MIN_LAYER
from rheo_model.units import PHI_UNITS
from validation.campaigns.costs import core_hours
from validation.post.dumps import read_provenance

REFERENCE_BOX = 10.0
"""d: the side of the square periodic box of the bisections that make the hstop and hstart
brackets; a bisection in another box (a trial named _L{box}) is a box-size check of them."""

START_INERTIAL_NUMBER = 0.3
"""I of the Bagnold profile each trial starts from: session 4's DEM-scaled start, below the
thick-layer I of 21-24 deg (0.25-0.5), so the start neither stops a layer that would flow
nor carries far past its steady speed."""
T_MAX = 500.0
"""√(d/g) after the tilt: MercuryDPM's hstop horizon (ON-DEM's protocol runs to 2500)."""
RESOLUTION = 0.25
"""d: the bracket width at which the bisection stops."""


ARRESTED, FLOWING, FAILED = "arrested", "flowing", "failed"
STARTS = {"flowing": "hstop", "rest": "hstart"}
"""How a bisection's trials start, and the threshold (and name prefix) that measures."""
HSTART_T_MAX = 100.0
"""√(d/g): a layer tilted from rest that starts accelerates within a few tens of time
units (22 deg, h = 12 from rest: still at rest at t = 200), so hstart trials stop sooner."""


def outcome_in(data_dir):
    """outcome_of(name) for trials processed into ``data_dir``: ARRESTED or FLOWING from a
    run's status (arrested, or finished at t_max), FAILED, or None (not run, or running).

    Parameters
    ----------
    data_dir : str or pathlib.Path
        A processed dataset's folder (dataset.DATA_DIR or a case file's own), holding
        ``<name>/provenance.json`` per case.

    Returns
    -------
    callable
        ``outcome_of(name) -> str or None``: ARRESTED, FLOWING, FAILED, or None for a case
        with no provenance there or with any other status (running); it raises ValueError
        naming a provenance.json that is not a JSON object (read_provenance).
    """
    def outcome_of(name):
        path = Path(data_dir) / name / "provenance.json"
        if not path.is_file():
            return None
        status = read_provenance(path)["status"]
        return {"arrested": ARRESTED, "finished": FLOWING, "failed": FAILED}.get(status)
    return outcome_of


@dataclass(frozen=True)
class Bracket:
    """The bisection's state: ``arrested`` and ``flowing`` (d; None while unknown), the
    trials run so far as (h, outcome) in order, ``state`` (why it stopped, or what it waits
    for) and ``waiting`` (the h of the trials it waits for, d).

    Attributes
    ----------
    theta : float
        The chute's angle, degrees.
    arrested, flowing : float or None
        The thickest arrested and the thinnest flowing trial's h, d.
    trials : tuple of (float, str)
        (h in d, ARRESTED | FLOWING | FAILED) of each decided trial, in the order run.
    state : str
        "resolved", "waiting for h = ...", or why the bisection stopped short (a failed
        trial, a non-monotonic bracket, every layer down to one grain (MIN_LAYER) flowing).
    waiting : tuple of float
        h (d) of the trials not decided yet.
    """
    theta: float
    arrested: float | None
    flowing: float | None
    trials: tuple
    state: str
    waiting: tuple = ()

    @property
    def width(self):
        """flowing − arrested, d, or None while one side is unknown."""
        return None if None in (self.arrested, self.flowing) else self.flowing - self.arrested


@dataclass(frozen=True)
class HstopBisection:
    """The bisection at θ (deg) from the bracket [low, high] (d) to ``resolution`` (d), each
    trial a chute (dem_inputs.geometries.chute) of ``box`` × ``box`` d run to ``t_max``.
    ``start``: "flowing" (a Bagnold start: the bracket is hstop's) or "rest" (a layer
    settled at rest and tilted: the thinnest layer that starts is hstart, the material being
    hysteretic; "arrested" then means "did not start").

    Attributes
    ----------
    theta : float
        The chute's angle, degrees.
    low, high : float
        The first bracket's ends, d (0 < low < high); both are run as the first trials.
    resolution : float
        The bracket width at which the bisection stops, d.
    t_max : float
        Each trial's run time after the tilt, √(d/g).
    box : float
        The base's side, d.
    start : str
        A key of STARTS: "flowing" or "rest".

    Raises
    ------
    ValueError
        Unless 0 < low < high, or if ``start`` is not a key of STARTS.
    """
    theta: float
    low: float
    high: float
    resolution: float = RESOLUTION
    t_max: float = T_MAX
    box: float = REFERENCE_BOX
    start: str = "flowing"

    def __post_init__(self):
        if not 0 < self.low < self.high:
            raise ValueError(f"low = {self.low:g}, high = {self.high:g}: need 0 < low < high (d)")
        if self.start not in STARTS:
            raise ValueError(f"start = {self.start!r}: one of {', '.join(STARTS)}")

    def name(self, h):
        """A trial's case name: hstop_t{θ}_h{h} (hstart_… from rest), tagged _L{box} off the
        10 d box.

        Parameters
        ----------
        h : float
            The trial's nominal thickness, d.

        Returns
        -------
        str
        """
        return f"{STARTS[self.start]}_t{self.theta:g}_h{h:g}" + (f"_L{self.box:g}" if self.box != REFERENCE_BOX else "")

    def start_speed(self, h):
        """√(gd): the surface speed of the Bagnold start at START_INERTIAL_NUMBER (eq. 2.3),
        0 from rest.

        Parameters
        ----------
        h : float
            The trial's nominal thickness, d.

        Returns
        -------
        float
            u_s in √(gd), rounded to 3 decimals (it enters the case's deck variables).
        """
        if self.start == "rest":
            return 0.0
        return round(2 / 3 * START_INERTIAL_NUMBER * (PHI_UNITS * cos(radians(self.theta))) ** 0.5
                     * h ** 1.5, 3)

    def bracket(self, outcome_of):
        """The Bracket after the trials whose outcomes ``outcome_of(name)`` knows: both ends
        first (run side by side), then one trial at a time (the midpoint, or an end moved
        outwards while both trials fell on one side).

        Parameters
        ----------
        outcome_of : callable
            ``outcome_of(name) -> str or None`` (outcome_in): a trial's outcome, None while
            it is not decided.

        Returns
        -------
        Bracket
        """
        trials, waiting = [], []
        for h in (self.low, self.high):
            outcome = outcome_of(self.name(h))
            (waiting.append(h) if outcome is None else trials.append((h, outcome)))
        while not waiting:
            following = self._next(trials)
            if isinstance(following, str):
                return Bracket(self.theta, *_sides(trials), tuple(trials), following)
            outcome = outcome_of(self.name(following))
            (waiting.append(following) if outcome is None else trials.append((following, outcome)))
        return Bracket(self.theta, *_sides(trials), tuple(trials),
                       "waiting for h = " + ", ".join(f"{h:g}" for h in waiting), tuple(waiting))

    def _next(self, trials):
        """The next trial's h (d), or why there is none."""
        failed = [h for h, outcome in trials if outcome == FAILED]
        if failed:
            return f"trial h = {failed[0]:g} failed"
        arrested, flowing = _sides(trials)
        width = self.high - self.low
        if flowing is None:    # the thick end stopped: move up
            return arrested + width
        if arrested is None:   # the thin end flowed: move down, to one grain at the least
            if flowing <= MIN_LAYER:
                return f"every layer down to h = {flowing:g} flows"
            return max(flowing - width, MIN_LAYER)
        if arrested > flowing:
            return f"not monotonic: h = {arrested:g} arrested above h = {flowing:g} flowing"
        if flowing - arrested <= self.resolution + 1e-9:
            return "resolved"
        return round((arrested + flowing) / 2, 4)

    def trial_heights(self, outcome_of):
        """Every h (d) to have a case for: the trials decided, and the ones waited for.

        Parameters
        ----------
        outcome_of : callable
            ``outcome_of(name) -> str or None``, as for `bracket`.

        Returns
        -------
        list of float
            h in d, the decided trials first, in the order run.
        """
        bracket = self.bracket(outcome_of)
        return [h for h, _ in bracket.trials] + list(bracket.waiting)


def _sides(trials):
    """(thickest arrested h, thinnest flowing h) of (h, outcome) trials, None where none."""
    arrested = [h for h, outcome in trials if outcome == ARRESTED]
    flowing = [h for h, outcome in trials if outcome == FLOWING]
    return (max(arrested) if arrested else None), (min(flowing) if flowing else None)


FILE = "hstop_bisection.json"
"""The bisections' table in the dataset (validation/data/dem): `rheo dem hstop --write`."""


def bisections(cases):
    """The HstopBisection of each hstop table among loaded cases (in file order, once).

    Parameters
    ----------
    cases : list of dict
        Loaded cases (validation.campaigns.cases.load); those of a bisection carry its
        fields under ``"bisection"``.

    Returns
    -------
    list of HstopBisection
    """
    found = []
    for case in cases:
        if "bisection" in case and HstopBisection(**case["bisection"]) not in found:
            found.append(HstopBisection(**case["bisection"]))
    return found


def bisection_table(found, data_dir):
    """The protocol, and per bisection its bracket (d), state and trials: h (d), outcome,
    the times (√(d/g)) at which the elastic and the KE arrest tests first held (None:
    never), the run's end time (last step × dt, √(d/g)) and its core-hours.

    Parameters
    ----------
    found : list of HstopBisection
        The bisections (`bisections`).
    data_dir : str or pathlib.Path
        The processed dataset whose trials decide them.

    Returns
    -------
    dict
        {"protocol": {...}, "angles": [...]}, one entry of "angles" per bisection with
        theta (deg), box (d), start, threshold, arrested, flowing, width and resolution (d),
        state, t_max (√(d/g)) and its trials; the content of FILE.

    Raises
    ------
    ValueError
        A trial's provenance.json that is not a JSON object (read_provenance: the file named).
    """
    outcome_of = outcome_in(data_dir)
    angles = []
    for bisection in found:
        bracket = bisection.bracket(outcome_of)
        trials = []
        for h, outcome in bracket.trials:
            record = read_provenance(Path(data_dir) / bisection.name(h) / "provenance.json")
            times = record.get("arrest_times") or {}
            trials.append({"h": h, "name": bisection.name(h), "outcome": outcome,
                           "arrest_time": times.get("elastic"), "arrest_time_ke": times.get("ke"),
                           "end_time": (record.get("last_step") or 0) * record["dt"],
                           "core_hours": round(core_hours(record), 4)})
        angles.append({"theta": bisection.theta, "box": bisection.box, "start": bisection.start,
                       "threshold": STARTS[bisection.start], "arrested": bracket.arrested,
                       "flowing": bracket.flowing, "width": bracket.width, "state": bracket.state,
                       "resolution": bisection.resolution, "t_max": bisection.t_max, "trials": trials})
    return {"protocol": {"start_inertial_number": START_INERTIAL_NUMBER, "arrest": "E_kin/E_elastic < 1e-5 "
                         "after t = 10 sqrt(d/g)", "flowing": "still moving at t_max"},
            "angles": angles}


def table_lines(table):
    """The table as text: one line per bisection, its trials in order (h in d, outcome's
    initial), and their summed cost in core-hours.

    Parameters
    ----------
    table : dict
        A `bisection_table`.

    Returns
    -------
    list of str
    """
    lines = []
    for a in table["angles"]:
        side = lambda h: "?" if h is None else f"{h:g}"
        trials = ", ".join(f"{t['h']:g} {t['outcome'][0].upper()}" for t in a["trials"])
        hours = sum(t["core_hours"] for t in a["trials"])
        lines.append(f"{a['theta']:4g} deg (box {a['box']:g} d): {a['threshold']} in [{side(a['arrested'])}, "
                     f"{side(a['flowing'])}] d, {a['state']}; trials {trials or '-'}; {hours:.2f} core-h")
    return lines
