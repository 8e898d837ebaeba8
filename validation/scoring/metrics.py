"""The Metric: one comparison of a model value with a DEM value, and what every test
family builds its metrics from: names, the tolerance check, trend and slope metrics, the
steady-flow filter and the metric table.

Every comparison is a :class:`Metric`: the DEM value with its error, the model's value,
a tolerance with its reason, and whether the model is within it. Quantitative gaps are
recorded, not hidden: the paper itself expects only qualitative agreement for the
thinnest flows, and the report says so with the numbers. Trend metrics check the sign of
a dependence (profile shape vs thickness, band width vs plate speed).
"""
from dataclasses import asdict, dataclass

import numpy as np

H_UNCERTAINTY = 0.5
"""d: the DEM flowing thickness ∫φdz/φ_bulk is uncertain by about one bin (0.5 d) through
the base and surface bins; model values are taken at h ± H_UNCERTAINTY to fold it in."""


def metric_name(family, subject, quantity=None):
    """"family/subject[/quantity]": how a metric is named in the report and results.json.

    Parameters
    ----------
    family, subject : str
    quantity : str, optional
        Left out when None or empty.

    Returns
    -------
    str
    """
    return "/".join(part for part in (family, subject, quantity) if part)


@dataclass(frozen=True)
class Metric:
    """One comparison. ``family``: the test it belongs to (a key of
    validation.scoring.families.FAMILIES); ``subject``: what it is measured on (a case, an
    angle, a series); ``quantity``: the compared quantity (None when the family has one,
    hstop); ``law`` (a key of rheo_model.law.LAWS); ``dem`` ± ``dem_err``, ``model``,
    ``tolerance`` (None for a trend), ``passed``, ``reason`` (of the tolerance),
    ``missing``: why ``model`` is None (e.g. the speed is beyond the model's largest steady
    speed), else None. Its ``name`` is metric_name(family, subject, quantity). Fields added
    later take defaults, so that every family's metrics stay valid; to_dict writes them
    all.

    A metric built by `compared` also carries its DEM value's realizations
    (``n_realizations``, ``realization_spread``: relative 1σ, ``spread_source``: measured
    on the ensemble or the spread model, validation.scoring.realizations) and how its
    tolerance is made, tolerance = ``sigmas`` √(dem_err² + model_err²) + ``allowance``:
    ``model_err`` (1σ, the calibration's uncertainty propagated into the model value,
    validation.scoring.uncertainty.with_model_errors) is None until it is known.

    ``one_realization`` is the comparison as a harness without the realization axis made it
    ({"seed", "dem", "dem_err", "passed"}: the reference realization's value and block
    error, tolerance sigmas × dem_err + allowance, no calibration error;
    RealizationValue.reference), for the verdict's "survived / flipped / undecided" count
    (uncertainty.one_realization_classes); None where the DEM value is no mean over
    realizations (an hstop fit) or the metric was not built by `compared`.

    A family that scores one quantity in two thickness conventions (the flow rule) marks
    each metric's ``convention`` (its name, e.g. "nominal") and the second convention's
    ``alternative`` (True): the verdict draws count each convention in half of the draws
    (validation.scoring.uncertainty.draw_outcomes), the nominal verdict counts the primary
    one only (verdict.summarize). None and False for every other metric."""

    family: str
    subject: str
    quantity: str | None
    law: str
    dem: float | None
    dem_err: float | None
    model: float | None
    tolerance: float | None
    passed: bool
    reason: str
    missing: str | None = None
    n_realizations: int | None = None
    realization_spread: float | None = None
    spread_source: str | None = None
    sigmas: float | None = None
    allowance: float | None = None
    model_err: float | None = None
    convention: str | None = None
    alternative: bool = False
    one_realization: dict | None = None

    @property
    def name(self):
        """metric_name(family, subject, quantity)."""
        return metric_name(self.family, self.subject, self.quantity)

    def to_dict(self):
        """The fields and ``name``, for results.json.

        Returns
        -------
        dict
        """
        return {"name": self.name, **asdict(self)}


TOLERANCE_SIGMAS = 2.0
"""A model value passes within 2σ of the combined DEM and model error (95 % for a Gaussian
error), plus the metric's reading allowance."""


def compared(family, subject, quantity, law, dem, model, allowance, reason, missing=None,
             sigmas=TOLERANCE_SIGMAS):
    """The Metric of a model value against a DEM value with its realizations.

    Parameters
    ----------
    family, subject, quantity, law : str
        As Metric's.
    dem : validation.scoring.realizations.RealizationValue
        The DEM value: its mean, err (1σ: block and realization terms), n, spread, source.
    model : float or None
    allowance : float
        Added to sigmas × the error: the reading error of the quantity or the model's change
        over the DEM input's own uncertainty (e.g. h ± H_UNCERTAINTY), in its unit.
    reason : str
        The tolerance in words; the realization term is appended.
    missing : str, optional
        Why ``model`` is None.
    sigmas : float, optional

    Returns
    -------
    Metric
    """
    tolerance = sigmas * dem.err + allowance
    term = (f"; DEM error over {dem.n} realizations" if dem.n > 1 else
            "; DEM error with the realization spread" if dem.spread is not None else "; one realization")
    reference = dem.reference()
    one = None if reference is None else {
        "seed": reference[0], "dem": reference[1], "dem_err": reference[2],
        "passed": within(reference[1], model, sigmas * (reference[2] or 0.0) + allowance)}
    return Metric(family, subject, quantity, law, dem.mean, dem.err, model, tolerance,
                  within(dem.mean, model, tolerance), reason + term, missing, dem.n, dem.spread,
                  dem.source, sigmas, allowance, one_realization=one)


def format_metrics(metrics, markdown=False):
    """The metrics (Metric objects or their dicts) as a table: plain text, or Markdown with
    the parameter set of each row ('paper' | 'calibrated', when marked), held-out rows
    marked as such (they fitted a parameter and are not counted), rows of an alternative
    thickness convention noted (not counted either) and why a value is '-'.

    Parameters
    ----------
    metrics : list of Metric or dict
    markdown : bool, optional
        False: fixed-width text ending with each law's count within tolerance.

    Returns
    -------
    str
        A sentence saying there are none when ``metrics`` is empty.
    """
    rows = [m.to_dict() if isinstance(m, Metric) else m for m in metrics]
    if not rows:
        return "No metrics: the tests need DEM cases."
    f = lambda v, digits=4: "-" if v is None else f"{v:.{digits}g}"
    passed = lambda m: ("held out" if m.get("held_out") else
                        "yes" if m["passed"] else ("**no**" if markdown else "NO"))
    cells = [(m["name"], m["law"], m.get("parameters", "-"), f(m["dem"]), f(m["dem_err"], 2), f(m["model"]),
              "trend" if m["tolerance"] is None else f(m["tolerance"], 2), passed(m)) for m in rows]
    header = ("metric", "law", "parameters", "DEM", "+-", "model", "tolerance", "passed")
    if markdown:
        header += ("why '-' / note",)
        cells = [c + (_why_dash(m),) for c, m in zip(cells, rows)]
        return "\n".join(["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
                         + ["| " + " | ".join(c) + " |" for c in cells])
    lines = [f"{header[0]:50s} {header[1]:8s} {header[2]:10s} " + " ".join(f"{h:>9s}" for h in header[3:])]
    lines += [f"{c[0]:50s} {c[1]:8s} {c[2]:10s} " + " ".join(f"{v:>9s}" for v in c[3:]) for c in cells]
    for law in sorted({m["law"] for m in rows}):
        mine = [m for m in rows if m["law"] == law and not m.get("held_out") and not m.get("alternative")]
        lines.append(f"{law}: {sum(m['passed'] for m in mine)} of {len(mine)} within tolerance")
    return "\n".join(lines)


def _why_dash(m):
    """Why a metric row shows '-' (or that it is held out, or in an alternative thickness
    convention), for the Markdown table."""
    notes = [m["missing"]] if m.get("missing") else []
    if m["dem_err"] is None and m["dem"] is not None:
        notes.append("+-: a trend's DEM slope has no error bar of its own here")
    if m.get("held_out"):
        notes.append("held out: it fitted the law's free length, so it is not a test")
    if m.get("alternative"):
        notes.append(f"{m['convention']} thickness convention: not in the nominal verdict, counted in half "
                     "of the verdict draws")
    return "; ".join(notes)


def steady_flow(case):
    """Only finished runs that reached steady state, with a profile, enter a comparison.

    Parameters
    ----------
    case : DemCase

    Returns
    -------
    bool
    """
    return case.status == "finished" and case.steady_reached and case.profile is not None


def within(dem, model, tolerance):
    """Whether |model − dem| ≤ tolerance; False when either value is None.

    Returns
    -------
    bool
    """
    return model is not None and dem is not None and bool(abs(model - dem) <= tolerance)


def dem_slope(x, y, sigma):
    """(slope, 1σ) of the DEM's y(x) by least squares with weights 1/σ: the error is the
    larger of the one from the error bars and (with more than 3 points) the one from the
    scatter about the line."""
    x, y, sigma = (np.asarray(v, float) for v in (x, y, sigma))
    (slope, _), cov = np.polyfit(x, y, 1, w=1 / sigma, cov="unscaled")
    slope_err = float(np.sqrt(cov[0, 0]))
    if len(x) > 3:
        slope_err = max(slope_err, float(np.sqrt(np.polyfit(x, y, 1, w=1 / sigma, cov=True)[1][0, 0])))
    return float(slope), slope_err


def _model_slope(x, model_y):
    return float(np.polyfit(np.asarray(x, float), model_y, 1)[0]) if None not in model_y else None


def _missing(model_y):
    n = sum(v is None for v in model_y)
    return f"the model has no value at {n} of the {len(model_y)} points" if n else None


def trend_metric(family, subject, quantity, law, x, dem_y, dem_err, model_y, what):
    """Sign of the least-squares slope of y(x), DEM vs model. Passes when the DEM slope
    is resolved (beyond its error, dem_slope), the model's slope has the same sign, and
    the model's slope is itself beyond that error: a model whose y does not depend on x
    (the local law's profile shape) must not pass on the sign of its round-off."""
    slope, slope_err = dem_slope(x, dem_y, dem_err)
    model_slope = _model_slope(x, model_y)
    passed = (model_slope is not None and abs(slope) > slope_err
              and np.sign(model_slope) == np.sign(slope) and abs(model_slope) > slope_err)
    return Metric(family, subject, quantity, law, slope, slope_err, model_slope, None, bool(passed),
                  f"trend: sign of d({what}) must agree, both slopes beyond the DEM slope's 1 sigma",
                  _missing(model_y))


def slope_metric(family, subject, quantity, law, x, dem_y, dem_err, model_y, what, reading):
    """The least-squares slope of y(x), DEM (dem_slope) vs model, within 2σ of the DEM
    slope plus ``reading`` (the y reading error, e.g. half a bin, over the span of x)."""
    slope, slope_err = dem_slope(x, dem_y, dem_err)
    model_slope = _model_slope(x, model_y)
    tolerance = 2 * slope_err + reading / float(np.ptp(x))
    return Metric(family, subject, quantity, law, slope, slope_err, model_slope, tolerance,
                  within(slope, model_slope, tolerance),
                  f"slope d({what}): 2 sigma of the DEM slope + {reading:g} d over the span of x",
                  _missing(model_y))
