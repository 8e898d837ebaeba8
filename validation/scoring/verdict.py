"""The verdict: the per-law, per-test summary that ranks the laws, the leaderboard, and the
report's opening table. Which laws are scored with which parameters is law_sets'.

Summary per law and test (the metric's family, a key of FAMILIES, the registry of
validation.scoring.families): passed over scored, and χ²/dof = mean of ((model −
DEM)/DEM error)² over the scored metrics with a value and an error (trend metrics count in
passed/scored only). Held-out metrics (they fitted a parameter) are left out, and so are a
family's metrics in its alternative thickness convention (Metric.alternative): they count
in half of the verdict draws (validation.scoring.uncertainty), not in the nominal verdict."""
import math


from validation.scoring.calibration import MISFIT_P
from validation.scoring.families import FAMILIES
from validation.scoring.uncertainty import DECIDED, N_DRAWS

def summarize(metrics):
    """{parameters label: {law: {test: {passed, scored, chi2_dof, n_chi2, none}}}} of metric
    dicts, leaving out held-out metrics and those of an alternative convention; ``none`` is
    why the law has no value in the test (`no_value_reason`), None where it has one: such a
    test reads "none" in every table and the leaderboard, and is left out of the law's totals.

    Parameters
    ----------
    metrics : list of dict
        Metric dicts with ``parameters`` and ``held_out`` (`mark`).

    Returns
    -------
    dict
        chi2_dof None where no metric had a value and an error.
    """
    out = {}
    for m in metrics:
        if m["held_out"] or m.get("alternative"):
            continue
        cell = out.setdefault(m["parameters"], {}).setdefault(m["law"], {}).setdefault(
            m["family"], {"passed": 0, "scored": 0, "chi2": 0.0, "n_chi2": 0, "members": []})
        cell["members"].append(m)
        cell["scored"] += 1
        cell["passed"] += bool(m["passed"])
        if m["tolerance"] is not None and m["model"] is not None and m["dem_err"]:
            cell["chi2"] += ((m["model"] - m["dem"]) / m["dem_err"]) ** 2
            cell["n_chi2"] += 1
    for laws in out.values():
        for law, tests in laws.items():
            for family, cell in tests.items():
                cell["chi2_dof"] = cell["chi2"] / cell["n_chi2"] if cell["n_chi2"] else None
                cell["none"] = no_value_reason(law, family, cell.pop("members"))
                del cell["chi2"]
    return out


def valued(tests):
    """The cells of one law's {test: cell} where it has a value (cell "none" is None)."""
    return [cell for cell in tests.values() if not cell.get("none")]


def mark(metrics, parameters, held_out=()):
    """Metric dicts with `parameters` ('calibrated' | 'paper') and `held_out` added.

    Parameters
    ----------
    metrics : list of dict
    parameters : str
    held_out : collection of str, optional
        Metric names.

    Returns
    -------
    list of dict
    """
    return [{**m, "parameters": parameters, "held_out": m["name"] in held_out} for m in metrics]


NOTHING_SCORED = ("No test was scored: the cases hold no steady flowing chute or plate run "
                  "and no hstop bracket.")


def leaderboard_lines(summary):
    """Markdown table: one row per (parameters, law), passed/scored and χ²/dof per test
    (NOTHING_SCORED when no test was).

    Parameters
    ----------
    summary : dict
        A `summarize`.

    Returns
    -------
    list of str
    """
    tests = sorted({t for laws in summary.values() for tests in laws.values() for t in tests})
    if not tests:
        return [NOTHING_SCORED]
    lines = ["| parameters | law | " + " | ".join(f"{t}: passed/scored, chi2/dof" for t in tests) + " |",
             "|---|---|" + "---|" * len(tests)]
    for label, laws in summary.items():
        for law, cells in laws.items():
            row = []
            for t in tests:
                c = cells.get(t)
                chi = "-" if not c or c["chi2_dof"] is None else (
                    f"{c['chi2_dof']:.3g}" if math.isfinite(c["chi2_dof"]) else "inf")
                row.append("-" if not c else f"{c['passed']}/{c['scored']}, {chi}")
            lines.append(f"| {label} | {law} | " + " | ".join(row) + " |")
    return lines


PREDICTS, MISSES = 2 / 3, 1 / 3
"""A law predicts a test when at least PREDICTS of its scored metrics are within tolerance,
misses it below MISSES, and gets it in part in between."""


def verdict_lines(metrics, calibration=None, draws=None):
    """The report's first screen: one sentence that ranks the laws (per law and parameter
    set, metrics within tolerance over those scored, summed over the tests) and names the
    best per test; three tables, one row per law and parameter set, each narrow enough to
    read (at most 120 characters with six tests): the verdict (its μ(I) fit, and per test
    predicts / in part / misses, "undecided" where the draws decide no class, or "none"
    with the reason where the law has no value); the counts behind it (metrics within
    tolerance over those scored, and the share of the draws giving the class shown); and
    the model/DEM ratio of each test's headline quantity (Family.phrase). Held-out metrics
    are not counted; a family not in FAMILIES is named by its key.

    Parameters
    ----------
    metrics : list of dict
        Marked metric dicts (`mark`).
    calibration : dict, optional
        calibration.json's record: its laws' ``p_value`` and ``misfit`` flag the row of
        the calibrated parameters ("misfit, p = ...").
    draws : list of dict, optional
        results.json's "verdicts" (validation.scoring.uncertainty.verdict_probabilities
        per law, parameters and test): a verdict cell gives its class only where the draws
        decide it, else "undecided"; the count cell gives the class's share of the draws
        (an undecided one's leading class's, named under the table).

    Returns
    -------
    list of str
        [NOTHING_SCORED] when no test was scored.
    """
    summary = summarize(metrics)
    families = sorted({f for laws in summary.values() for tests in laws.values() for f in tests})
    if not families:
        return [NOTHING_SCORED]
    rows = sorted(((f"{law}-{parameters}", parameters, law, tests) for parameters, laws in summary.items()
                   for law, tests in laws.items()),
                  key=lambda r: -sum(c["passed"] for c in valued(r[3])) / max(1, sum(c["scored"] for c in valued(r[3]))))
    draws = {(d["law"], d["parameters"], d["family"]): d for d in draws or []}
    reasons = []
    tables = table_rows(rows, families, metrics, calibration, draws, reasons)
    share = (f", and the share of the {N_DRAWS} draws that give the class of the verdict table "
             "(an undecided verdict's most frequent class, named above)") if draws else ""
    return ([ranking_sentence(rows, families), ""]
            + markdown_table(["law-parameters", "μ(I) fit"] + families, tables["verdict"])
            + [""] + [f"({k}) {why}" for k, why in enumerate(reasons, 1)] + ([""] if reasons else [])
            + decided_lines(draws)
            + ["Tests: " + "; ".join(f"{f} = {FAMILIES[f].title if f in FAMILIES else f}" for f in families) + ".", "",
               f"Metrics within tolerance over those scored (their totals in the sentence above){share}:", ""]
            + markdown_table(["law-parameters"] + families, tables["counts"])
            + ["", "Model/DEM ratio of each test's main quantity (median, range over the DEM cases):", ""]
            + markdown_table(["law-parameters"] + [ratio_header(f) for f in families], tables["ratios"]))


def table_rows(rows, families, metrics, calibration, draws, reasons):
    """{"verdict", "counts", "ratios"}: each table's rows of cells, one per law and
    parameter set of `rows` (verdict_lines'), by `row_cells` (which appends to `reasons`)."""
    tables = {"verdict": [], "counts": [], "ratios": []}
    for label, parameters, law, tests in rows:
        cells = row_cells(label, law, parameters, tests, families, metrics, reasons, draws)
        tables["verdict"].append([label, fit_flag(law, parameters, calibration)] + cells["verdict"])
        tables["counts"].append([label] + cells["counts"])
        tables["ratios"].append([label] + cells["ratios"])
    return tables


def markdown_table(header, rows):
    """The lines of a Markdown table: its header, the rule, one line per row of cells."""
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + [
        "| " + " | ".join(row) + " |" for row in rows]


def decided_lines(draws):
    """The line under the verdict table: how many verdicts the draws decide, how many
    differ from the nominal one, and what a share means; none without draws. A test where
    the law has no value (class "none": pipeline.verdict_draws) is no verdict."""
    draws = {key: d for key, d in (draws or {}).items() if d["class"] != "none"}
    if not draws:
        return []
    decided = [d for d in draws.values() if d["decided"]]
    undecided = [(key, d) for key, d in sorted(draws.items()) if not d["decided"]]
    changed = [(key, d) for key, d in sorted(draws.items()) if d["decided"] and d["class"] != d["nominal"]]
    return [f"**{len(decided)} of {len(draws)} verdicts are decided**: one class holds in at least "
            f"{100 * DECIDED:.0f} % of {N_DRAWS} draws of the DEM errors (realizations, P(arrest | h)), "
            f"the calibration's and the thickness convention. "
            f"Undecided ({len(undecided)}): {_named(undecided)}. Decided otherwise than at the nominal "
            f"values ({len(changed)}): {_named(changed)}.", ""] + against_one_realization(draws)


def against_one_realization(draws):
    """The line that says what the realization axis changed: each verdict's class over
    the draws against its class on one realization's values and block errors, without
    the calibration's error (the draw record's one_realization): survived (decided, the
    same class), flipped (decided, another class), became undecided; none without it."""
    keyed = [(key, d) for key, d in sorted(draws.items()) if d.get("one_realization")]
    if not keyed:
        return []
    survived = [(key, d) for key, d in keyed if d["decided"] and d["class"] == d["one_realization"]]
    flipped = [(key, d) for key, d in keyed if d["decided"] and d["class"] != d["one_realization"]]
    undecided = [(key, d) for key, d in keyed if not d["decided"]]
    name = lambda found: ", ".join(f"{law}-{parameters} {family} ({d['one_realization']} on one "
                                   f"realization, {d['class']} now)" for (law, parameters, family), d in found) or "none"
    return [f"**Against one realization** (each DEM value the reference seed's with its block error "
            f"alone, no calibration error: how the verdict was made before the realization axis): "
            f"{len(survived)} of {len(keyed)} verdicts survived, {len(flipped)} flipped ({name(flipped)}), "
            f"{len(undecided)} became undecided ({name(undecided)}).", ""]


def _named(keyed):
    """'nonlocal-paper concave (predicts at the nominal values, in part over the draws)',
    or for an undecided one '(predicts at the nominal values; in part in 62 % of the
    draws)', ... of [((law, parameters, family), draw record)]; 'none' without any."""
    def over_the_draws(record):
        if record["decided"]:
            return f", {record['class']} over the draws"
        best = max(record["shares"], key=record["shares"].get)
        return f"; {best} in {100 * record['shares'][best]:.0f} % of the draws"

    return ", ".join(f"{law}-{parameters} {family} ({record['nominal']} at the nominal values"
                     + over_the_draws(record) + ")"
                     for (law, parameters, family), record in keyed) or "none"


def row_cells(label, law, parameters, tests, families, metrics, reasons, draws=None):
    """One law's cells per family in the three tables of `verdict_lines`: {"verdict":
    ["predicts", "undecided", "not scored", "none (k)" (the k-th entry this appends to
    `reasons`), ...], "counts": ["5/6 (97 %)", "none", ...], "ratios": [Family.phrase of the
    law's metrics, "none", ...]}."""
    cells = {"verdict": [], "counts": [], "ratios": []}
    for family in families:
        mine = [m for m in metrics if m["law"] == law and m["parameters"] == parameters
                and not m["held_out"] and not m.get("alternative") and m["family"] == family]
        cell = tests.get(family)
        why = cell and cell.get("none")
        draw = (draws or {}).get((law, parameters, family))
        if cell is None:
            cells["verdict"].append("not scored")
        elif why:
            reasons.append(f"{label}, {family}: none, {why}")
            cells["verdict"].append(f"none ({len(reasons)})")
        else:
            cells["verdict"].append(verdict_cell(cell, draw))
        cells["counts"].append("-" if cell is None else "none" if why else count_cell(cell, draw))
        phrase = FAMILIES[family].phrase(mine) if family in FAMILIES and mine else ""
        cells["ratios"].append("none" if why else phrase.split(" model/DEM ")[-1] or "-")
    return cells


def ratio_header(family):
    """The ratio table's column head: the test and its main quantity ('concave u(h/2)/u_s'),
    so that the cells hold the numbers alone."""
    quantity = FAMILIES[family].headline[1] if family in FAMILIES else None
    return f"{family} {quantity}" if quantity else family


def verdict_cell(cell, draw=None):
    """The class of a summary cell (passed/scored against PREDICTS and MISSES); with its
    verdict draw, the class the draws decide, or "undecided"."""
    if draw is not None:
        return draw["class"] if draw["decided"] else "undecided"
    share = cell["passed"] / cell["scored"]
    return "predicts" if share >= PREDICTS else "misses" if share < MISSES else "in part"


def count_cell(cell, draw=None):
    """"5/6" of a summary cell (passed/scored); with its verdict draw, the share of the
    draws giving the class shown, or an undecided verdict's leading class's ("5/6 (97 %)")."""
    counts = f"{cell['passed']}/{cell['scored']}"
    if draw is None:
        return counts
    shown = draw["class"] if draw["decided"] else max(draw["shares"], key=draw["shares"].get)
    return f"{counts} ({100 * draw['shares'][shown]:.0f} %)"


def ranking_sentence(rows, families):
    """'Ranked by metrics within tolerance over those scored, summed over the tests: a
    42/81, b 28/81, ...; best per test: ...' of `verdict_lines`' rows (label, parameters,
    law, {family: cell}), best first; a test where a law has no value (cell "none") is left
    out of its total and of the test's best."""
    totals = ", ".join(f"{label} {sum(c['passed'] for c in valued(tests))}/{sum(c['scored'] for c in valued(tests))}"
                       for label, _, _, tests in rows)
    best = []
    for family in families:
        scored = [(tests[family]["passed"] / tests[family]["scored"], label) for label, _, _, tests in rows
                  if family in tests and tests[family]["scored"] and not tests[family].get("none")]
        if not scored:
            best.append(f"{family}: none")
            continue
        top = max(share for share, _ in scored)
        best.append(f"{family}: " + " and ".join(label for share, label in scored if share == top)
                    + f" ({100 * top:.0f} %)")
    return (f"**Ranked by metrics within tolerance, summed over the tests where each law has a value: {totals}.** "
            f"Best per test: {'; '.join(best)}.")


def no_value_reason(law, family, metrics):
    """Why `law` has no value in `family` (none when one of its scored `metrics` has a
    non-zero model value): the metrics' own reasons (Metric.missing), or, where the law
    gives 0 for every one, that it has no such quantity (the local law's hstop: it has no
    finite-size arrest)."""
    if not metrics or any(m["model"] for m in metrics):
        return None
    missing = sorted({m.get("missing") for m in metrics if m.get("missing")})
    if missing:
        return "; ".join(missing)
    label = FAMILIES[family].headline[1] if family in FAMILIES else None
    zero = f"the {law} law gives {label or family} = 0 for every case"
    return zero + (" (it has no finite-size arrest)" if family == "hstop" else "")


def fit_flag(law, parameters, calibration):
    """The μ(I) column of the verdict: 'misfit, p = ...' where the calibration's
    fit of `law` has p < MISFIT_P (validation.scoring.calibration), 'fits, p = ...'
    otherwise; '-' for paper parameters, without a calibration or without a p-value (no
    dof). The record's p_value and misfit (calibration.Fit's). The column is headed
    "μ(I) fit", so the flag says "misfit" alone."""
    fit = ((calibration or {}).get("laws") or {}).get(law)
    if parameters != "calibrated" or not fit:
        return "-"
    p = fit.get("p_value")
    if p is None:
        return "-"
    return f"{'misfit, ' if fit.get('misfit', p < MISFIT_P) else 'fits, '}p = {p:.2g}"
