"""Verdicts that say how sure they are: each (law, parameters, test) verdict evaluated over
draws of everything the DEM and the calibration leave uncertain.

A metric (a dict, validation.scoring.metrics) compares a DEM value ``dem`` ± ``dem_err``
(1σ: block errors and the realization spread, validation.scoring.realizations) with a
model value ``model`` ± ``model_err`` (1σ: the calibration's, `model_errors`). Its
tolerance is ``sigmas`` × √(dem_err² + model_err²) + ``allowance`` (`tolerance`): the
allowance holds what is not a random error (a bin's reading, the model's change for
h ± 0.5 d).

One draw (`draw_outcomes`) replaces each DEM value by dem + dem_err·N(0, 1) (an hstop by a
draw of its profile likelihood, arrest_probability.HstopFit.draws), each model value by
model + model_err·N(0, 1), picks one thickness convention for the families that have two
(a metric's ``convention``; the draw takes each with probability 1/2), and judges every
metric against its nominal tolerance. A verdict's class is predicts / in part / misses as
in the nominal verdict (verdict.PREDICTS, MISSES); `verdict_probabilities` gives each
class's share of the draws. A verdict is *decided* when one class has at least DECIDED
of the draws (its class is that one), else *undecided*.

DECIDED = 0.8 because it is the smallest share for which a reader's sentence "X predicts
the test" is wrong in fewer than one case in five, and with N_DRAWS = 2000 draws the share
is known to ±0.9 % (binomial 1σ at 0.8), so a verdict cannot flip between runs of the
report from the draws' own noise unless it is within 2 % of the line (the draws are
seeded, DRAW_SEED, so the report is reproducible)."""
import numpy as np

N_DRAWS = 2000
DRAW_SEED = 29
DECIDED = 0.8
CLASSES = ("predicts", "in part", "misses")


def tolerance(metric):
    """sigmas × √(dem_err² + model_err²) + allowance, or the metric's stored tolerance
    when it has no decomposition (a trend: None).

    Parameters
    ----------
    metric : dict

    Returns
    -------
    float or None
    """
    if metric.get("sigmas") is None or metric.get("tolerance") is None:
        return metric.get("tolerance")
    return (metric["sigmas"] * float(np.hypot(metric.get("dem_err") or 0.0, metric.get("model_err") or 0.0))
            + metric["allowance"])


def classify(share, predicts, misses):
    """The verdict class of a share of metrics passed."""
    return "predicts" if share >= predicts else "misses" if share < misses else "in part"


def _groups(metrics):
    """{(law, parameters, family): [metric]} of the counted metrics (not held out)."""
    groups = {}
    for m in metrics:
        if not m.get("held_out"):
            groups.setdefault((m["law"], m["parameters"], m["family"]), []).append(m)
    return groups


def draw_outcomes(metrics, hstop_draws, n_draws=N_DRAWS, seed=DRAW_SEED):
    """{metric index: bool array over draws} of passing, and {index: chosen-convention mask}.

    Parameters
    ----------
    metrics : list of dict
    hstop_draws : dict
        {metric subject (e.g. "theta22"): numpy.ndarray of hstop draws (d), at least
        n_draws}; hstop metrics without draws use the normal draw of dem_err.
    n_draws, seed : int, optional

    Returns
    -------
    passed : dict
        {index: numpy.ndarray of bool (n_draws,)}: the metric passes in that draw; trend
        metrics (no tolerance) keep their nominal outcome in every draw.
    counted : dict
        {index: numpy.ndarray of bool}: the metric counts in that draw (its convention was
        drawn; always for a metric without one).
    """
    rng = np.random.default_rng(seed)
    conventions = sorted({m["convention"] for m in metrics if m.get("convention")})
    picked = {family: rng.integers(0, 2, n_draws) for family in {m["family"] for m in metrics if m.get("convention")}}
    primary = {family: None for family in picked}
    for m in metrics:
        if m.get("convention") and not m.get("alternative"):
            primary[m["family"]] = m["convention"]
    passed, counted = {}, {}
    for i, m in enumerate(metrics):
        limit = m.get("tolerance")
        if limit is None or m["model"] is None or m["dem"] is None:
            passed[i] = np.full(n_draws, bool(m["passed"]))
        else:
            dem = (hstop_draws[m["subject"]][:n_draws] if m["family"] == "hstop" and m["subject"] in hstop_draws
                   else m["dem"] + (m.get("dem_err") or 0.0) * rng.standard_normal(n_draws))
            model = m["model"] + (m.get("model_err") or 0.0) * rng.standard_normal(n_draws)
            passed[i] = np.abs(model - dem) <= limit
        if m.get("convention") and len(conventions) > 1:
            is_primary = m["convention"] == primary[m["family"]]
            counted[i] = (picked[m["family"]] == 0) if is_primary else (picked[m["family"]] == 1)
        else:
            counted[i] = np.ones(n_draws, bool) if not m.get("alternative") else np.zeros(n_draws, bool)
    return passed, counted


def verdict_probabilities(metrics, hstop_draws, predicts, misses, n_draws=N_DRAWS, seed=DRAW_SEED):
    """{(law, parameters, family): {"nominal", "shares": {class: share}, "class",
    "decided"}} over the draws (module docstring).

    Parameters
    ----------
    metrics : list of dict
        Marked metric dicts (parameters, held_out), with dem_err, model_err, tolerance and,
        for two conventions, convention and alternative.
    hstop_draws : dict
        As for `draw_outcomes`.
    predicts, misses : float
        verdict.PREDICTS and MISSES.

    Returns
    -------
    dict
    """
    passed, counted = draw_outcomes(metrics, hstop_draws, n_draws, seed)
    index = {id(m): i for i, m in enumerate(metrics)}
    out = {}
    for key, group in _groups(metrics).items():
        rows = [index[id(m)] for m in group]
        n_passed = np.sum([passed[i] & counted[i] for i in rows], axis=0)
        n_counted = np.sum([counted[i] for i in rows], axis=0)
        share = np.where(n_counted > 0, n_passed / np.maximum(n_counted, 1), np.nan)
        classes = np.array([classify(s, predicts, misses) for s in share])
        shares = {c: float(np.mean(classes == c)) for c in CLASSES}
        nominal = [m for m in group if not m.get("alternative")]
        nominal_class = classify(sum(bool(m["passed"]) for m in nominal) / len(nominal), predicts, misses) \
            if nominal else None
        best = max(shares, key=shares.get)
        out[key] = {"nominal": nominal_class, "shares": shares,
                    "class": best if shares[best] >= DECIDED else "undecided",
                    "decided": shares[best] >= DECIDED}
    return out


def one_realization_classes(metrics, predicts, misses):
    """{(law, parameters, family): class} of the nominal verdict as a harness without the
    realization axis gave it: each metric judged on its reference realization's value and
    block error, without the calibration's error (Metric.one_realization); a metric without
    one (a trend) counts as it passed, and a verdict with none (the stopping height: its
    fits pool every seed's trials) is left out. The primary convention only, as the nominal
    verdict. The verdict's "survived / flipped / undecided" count compares these with the
    draws' classes (verdict.against_one_realization).

    Parameters
    ----------
    metrics : list of dict
        Marked metric dicts.
    predicts, misses : float
        verdict.PREDICTS and MISSES.

    Returns
    -------
    dict
    """
    out = {}
    for key, group in _groups(metrics).items():
        nominal = [m for m in group if not m.get("alternative")]
        if any(m.get("one_realization") for m in nominal):
            passed = [(m.get("one_realization") or m)["passed"] for m in nominal]
            out[key] = classify(sum(map(bool, passed)) / len(passed), predicts, misses)
    return out


def model_errors(values_at, sigma_points):
    """A prediction's 1σ calibration error from its values at a fit's sigma points
    (calibration.Fit.sigma_points: two per principal axis of the scaled covariance): the
    half-difference of each pair, summed in quadrature (linearised propagation; a value
    missing at a point, None, makes the error None: the law leaves its range there).

    Parameters
    ----------
    values_at : list of float or None
        The prediction at each sigma point, in sigma_points' order.
    sigma_points : list of tuple
        (axis, sign, parameters) as Fit.sigma_points gives them.

    Returns
    -------
    float or None
    """
    if not sigma_points or any(v is None for v in values_at):
        return None
    pairs = {}
    for (axis, sign, _), value in zip(sigma_points, values_at):
        pairs.setdefault(axis, {})[sign] = value
    return float(np.sqrt(sum(((p[1] - p[-1]) / 2) ** 2 for p in pairs.values())))


def with_model_errors(metrics, errors):
    """The metric dicts with each one's ``model_err`` set from ``errors`` ({(law, name): 1σ
    or None}) and, where it is known, its tolerance (`tolerance`) and ``passed`` judged
    again; a metric without a decomposition (a trend, a slope: no sigmas) records it only.

    Parameters
    ----------
    metrics : list of dict
    errors : dict

    Returns
    -------
    list of dict
        New dicts; the input is not changed.
    """
    out = []
    for m in metrics:
        m = {**m, "model_err": errors.get((m["law"], m["name"]))}
        if m["model_err"] is not None and m.get("sigmas") is not None and m["tolerance"] is not None:
            m["tolerance"] = tolerance(m)
            m["passed"] = m["model"] is not None and m["dem"] is not None and bool(abs(m["model"] - m["dem"]) <= m["tolerance"])
        out.append(m)
    return out
