"""hstop as a threshold with an uncertainty: P(arrest | h) on a chute at θ, from every trial.

A trial is one chute run started flowing (u_init > 0) at θ (deg), nominal thickness h (d),
in a box × box d base, on one realization (seed): a bisection trial, an hstop-ensemble
trial (validation.campaigns.cases.hstop_trials), a box check, or a ladder run. Near the
threshold one trial is a coin toss (issue #29: at 23°, h = 3 flowed to t = 800 and
arrested at t = 228 from the same seed), so hstop is where the arrest probability is 1/2.

Outcomes (`trial_outcome`):
- *arrested*: the run stopped (its arrest test held);
- *flowing*: it moved to its end without a significant fall of its KE over the last
  DECIDE_WINDOW (a steady run is flowing);
- *undecided*: still moving at its end but with its KE falling (relative drift over the
  last DECIDE_WINDOW below −STEADY_TOL and beyond 2σ of its error, monitor.drift): such a
  trial must be extended; it enters no fit and is listed.

The fit (`fit_arrest`): logistic P(arrest | h) = 1 / (1 + exp((h − hstop)/s)), s > 0 the
transition's width (d), by maximum likelihood with Firth's penalty (the Jeffreys prior,
½ log det of the Fisher information), which keeps the estimate finite when the outcomes are
separated (every arrested trial thinner than every flowing one: the usual case with a few
trials; plain maximum likelihood then sends s to 0). The interval on hstop is the profile
penalised likelihood's (Heinze & Schemper 2002): hstop values whose profile deviance is
within the χ²₁ quantile (1.0 for 68 %, 3.84 for 95 %); draws of hstop (`HstopFit.draws`)
sample the profile likelihood, normalised over the grid (a flat prior on hstop). An angle
is *resolved* (scored) only with at least one arrested and one flowing trial and a 95 %
interval closed within GRID_MARGIN of the transition (the thickest arrested and the
thinnest flowing trial).

Units: h, hstop, s in d; θ in degrees; times in √(d/g)."""
from dataclasses import dataclass, field

import numpy as np

from dem_inputs.engine.monitor import STEADY_TOL, drift
from dem_inputs.geometries import geometry_of

ARRESTED, FLOWING, UNDECIDED = "arrested", "flowing", "undecided"
DECIDE_WINDOW = 100.0
"""√(d/g): the stretch at a trial's end over which a falling KE makes it undecided."""
WIDTH_RANGE = (1e-3, 5.0)
"""d: the logistic width s searched (profile likelihood); the lower end is below any
resolvable width, the upper one beyond the thicknesses tried."""
GRID_MARGIN = 1.0
"""d: the hstop grid extends this far beyond the thickest arrested and the thinnest flowing
trial (the transition); a 95 % interval that reaches the grid's end is open."""
GRID_STEP = 0.01
"""d: the hstop grid's spacing (the interval's reading error)."""
LEVELS = {"68%": 1.0, "95%": 3.841458820694124}
"""Profile-deviance thresholds of the χ²₁ distribution for the quoted intervals."""


@dataclass(frozen=True)
class Trial:
    """One arrest trial: ``name`` (its case), θ (deg), h (d), ``box`` (d), ``seed``,
    ``outcome`` (ARRESTED | FLOWING | UNDECIDED), ``end_time`` (√(d/g): its arrest or its
    last step), ``source`` (bisection, ensemble, ladder)."""

    name: str
    theta: float
    h: float
    box: float
    seed: int
    outcome: str
    end_time: float
    source: str


def _arrest_time(case):
    """√(d/g): when the run's own arrest test held (its elastic test where recorded, else the
    KE test), None if it never did."""
    times = case.provenance.get("arrest_times") or {}
    return times.get("elastic") or times.get("ke")


def trial_outcome(case, t_max=None):
    """ARRESTED, FLOWING or UNDECIDED (module docstring) of a processed chute case, judged
    at its end or, given ``t_max``, as if it had ended there (the t_max check: a trial run
    to 1000 judged at 500).

    Parameters
    ----------
    case : DemCase
        Its status, arrest times and thermo series (time in √(d/g), KE per grain).
    t_max : float, optional
        √(d/g).

    Returns
    -------
    str
    """
    if case.status == "arrested":
        arrest = _arrest_time(case)
        if t_max is None or arrest is None or arrest <= t_max:
            return ARRESTED
    if case.steady_reached and t_max is None:
        return FLOWING
    time, ke = (np.asarray(case.thermo[k], float) for k in ("time", "ke"))
    end = time[-1] if t_max is None else min(t_max, time[-1])
    change, error = drift(ke[(time >= end - DECIDE_WINDOW) & (time <= end)])
    return UNDECIDED if change < -STEADY_TOL and change + 2 * error < 0 else FLOWING


def inclined(case):
    """Whether a case is a layer on an incline (its geometry has an angle: the chute)."""
    return geometry_of(case.deck).angle is not None


def trials(cases, t_max=None):
    """Every arrest trial among processed cases: the chute runs started flowing (u_init > 0)
    that arrested or ran to their end, with their outcome (at ``t_max`` if given: `trial_
    outcome`). None is dropped: ladder runs, bisection trials, ensemble trials and box
    checks all count (a box other than 10 d is a fit of its own, `fits`).

    Parameters
    ----------
    cases : list of DemCase
    t_max : float, optional
        √(d/g).

    Returns
    -------
    list of Trial
        In the order of ``cases``.
    """
    found = []
    for case in cases:
        if not inclined(case) or case.status not in ("finished", "arrested") or case.thermo is None:
            continue
        parameters = case.parameters
        if not float(parameters.get("u_init", 0) or 0) > 0 or parameters.get("base") != "standard":
            continue
        campaign = case.provenance.get("campaign") or {}
        source = ("bisection" if campaign.get("bisection") else
                  "ensemble" if campaign.get("trial") else "ladder")
        outcome = trial_outcome(case, t_max)
        end = _arrest_time(case) if outcome == ARRESTED and _arrest_time(case) else case.thermo["time"][-1]
        if t_max is not None:
            end = min(end, t_max)
        found.append(Trial(case.name, float(case.theta), float(case.h), float(parameters.get("lx", 10.0)),
                           int(parameters.get("seed", 12345)), outcome, float(end), source))
    return found


WIDTH_GRID = np.geomspace(*WIDTH_RANGE, 100)
"""d: the widths over which the profile likelihood is maximised (a 9 % step in s: the
profile is flat in s about its maximum)."""


def _log_likelihood(h, arrested, hstop, width):
    """Firth-penalised log-likelihood of the logistic model, broadcast over arrays of hstop
    and width (trials along the last axis of h and arrested)."""
    x = (h - hstop[..., None]) / width[..., None]
    log_p = -np.logaddexp(0.0, x)                        # log P(arrest)
    log_q = -np.logaddexp(0.0, -x)                       # log P(flowing)
    loglik = np.sum(np.where(arrested, log_p, log_q), axis=-1)
    w = np.exp(log_p + log_q)                            # p (1 - p): the information in
    s0, s1, s2 = w.sum(-1), (w * h).sum(-1), (w * h * h).sum(-1)   # (b0, b1) is X^T W X
    determinant = s0 * s2 - s1 ** 2      # Firth's penalty, in the (b0, b1) of logit P = b0 + b1 h
    return loglik + 0.5 * np.log(np.maximum(determinant, 1e-300))


def _profile(h, arrested, grid):
    """(max over the width of the penalised log-likelihood at each hstop of grid, the width
    at that maximum), both arrays over grid: the maximum on WIDTH_GRID, refined by the
    parabola through it and its two neighbours in log s (the grid alone would leave the
    profile ragged by up to its step's curvature, and the interval's coverage with it)."""
    values = _log_likelihood(h, arrested, grid[:, None], WIDTH_GRID[None, :])
    best = np.clip(np.argmax(values, axis=1), 1, len(WIDTH_GRID) - 2)
    rows = np.arange(len(grid))
    left, mid, right = values[rows, best - 1], values[rows, best], values[rows, best + 1]
    curvature = left - 2 * mid + right
    offset = np.where(curvature < 0, 0.5 * (left - right) / np.where(curvature < 0, curvature, -1.0), 0.0)
    offset = np.clip(offset, -1.0, 1.0)
    peak = mid - 0.25 * (left - right) * offset
    step = np.log(WIDTH_GRID[1] / WIDTH_GRID[0])
    return np.maximum(peak, values.max(axis=1)), np.exp(np.log(WIDTH_GRID[best]) + offset * step)


@dataclass(frozen=True)
class HstopFit:
    """P(arrest | h) at one (θ, box).

    Attributes
    ----------
    theta, box : float
        Degrees; d.
    trials : tuple of Trial
        Every trial at (θ, box), undecided ones included.
    hstop : float or None
        d: the penalised maximum-likelihood P = 1/2 thickness; None without both outcomes.
    width : float or None
        d: the logistic width s at the maximum.
    intervals : dict
        {"68%": (low, high), "95%": (low, high)} in d (profile likelihood); a bound at the
        grid's end means open on that side.
    resolved : bool
        Scored: both outcomes and a closed 95 % interval (module docstring).
    grid, deviance : numpy.ndarray
        The hstop grid (d) and its profile deviance (for draws and figures).
    """

    theta: float
    box: float
    trials: tuple
    hstop: float | None = None
    width: float | None = None
    intervals: dict = field(default_factory=dict)
    resolved: bool = False
    grid: np.ndarray = field(default=None, repr=False)
    deviance: np.ndarray = field(default=None, repr=False)

    @property
    def decided(self):
        """The trials that enter the fit (not undecided)."""
        return [t for t in self.trials if t.outcome != UNDECIDED]

    @property
    def undecided(self):
        """The trials to extend."""
        return [t for t in self.trials if t.outcome == UNDECIDED]

    @property
    def error(self):
        """d: half the 68 % interval's width (a 1σ for tables), or None unless resolved."""
        if not self.resolved:
            return None
        low, high = self.intervals["68%"]
        return 0.5 * (high - low)

    def draws(self, n, rng):
        """n draws of hstop (d) from the profile likelihood over the grid (flat prior), each
        uniform within its grid cell; empty unless resolved.

        Parameters
        ----------
        n : int
        rng : numpy.random.Generator

        Returns
        -------
        numpy.ndarray
        """
        if not self.resolved:
            return np.empty(0)
        weight = np.exp(-0.5 * (self.deviance - self.deviance.min()))
        picks = rng.choice(len(self.grid), size=n, p=weight / weight.sum())
        return self.grid[picks] + rng.uniform(-0.5, 0.5, n) * GRID_STEP

    def to_dict(self):
        """The fit for results and figures: theta, box, hstop, width, intervals, resolved,
        n_trials, n_arrested, and each trial's name, h, seed, outcome, end_time, source."""
        return {"theta": self.theta, "box": self.box, "hstop": self.hstop, "width": self.width,
                "error": self.error, "intervals": {k: list(v) for k, v in self.intervals.items()},
                "resolved": self.resolved, "n_trials": len(self.decided),
                "n_arrested": sum(t.outcome == ARRESTED for t in self.decided),
                "n_undecided": len(self.undecided),
                "trials": [{"name": t.name, "h": t.h, "seed": t.seed, "outcome": t.outcome,
                            "end_time": t.end_time, "source": t.source} for t in self.trials]}


def fit_arrest(theta, box, found):
    """The HstopFit of the trials ``found`` at one (θ, box) (module docstring).

    Parameters
    ----------
    theta, box : float
        Degrees; d.
    found : list of Trial

    Returns
    -------
    HstopFit
    """
    decided = [t for t in found if t.outcome != UNDECIDED]
    h = np.array([t.h for t in decided], float)
    arrested = np.array([t.outcome == ARRESTED for t in decided])
    if not (arrested.any() and (~arrested).any()):
        return HstopFit(theta, box, tuple(found))
    edges = (h[arrested].max(), h[~arrested].min())     # the transition lies about these
    grid = np.arange(min(edges) - GRID_MARGIN, max(edges) + GRID_MARGIN + GRID_STEP / 2, GRID_STEP)
    profile, widths = _profile(h, arrested, grid)
    deviance = 2 * (profile.max() - profile)
    best = int(np.argmax(profile))
    intervals = {}
    for level, threshold in LEVELS.items():
        inside = grid[deviance <= threshold]
        intervals[level] = (float(inside.min()), float(inside.max()))
    low, high = intervals["95%"]
    resolved = bool(low > grid[0] + GRID_STEP / 2 and high < grid[-1] - GRID_STEP / 2)
    return HstopFit(theta, box, tuple(found), float(grid[best]), float(widths[best]),
                    intervals, resolved, grid, deviance)


def fits(cases, t_max=None):
    """{(θ, box): HstopFit} of every (θ, box) with trials among ``cases``, in ascending
    order, the outcomes judged at each trial's end or at ``t_max`` (√(d/g)).

    Parameters
    ----------
    cases : list of DemCase
    t_max : float, optional

    Returns
    -------
    dict
    """
    groups = {}
    for trial in trials(cases, t_max):
        groups.setdefault((trial.theta, trial.box), []).append(trial)
    return {key: fit_arrest(*key, groups[key]) for key in sorted(groups)}
