"""The verdict: the per-law, per-test summary that ranks the laws, the leaderboard, and the
report's opening table. Which laws are scored with which parameters is law_sets'.

Summary per law and test (the metric's family, a key of FAMILIES, the registry of
validation.scoring.families): passed over scored, and χ²/dof = mean of ((model −
DEM)/DEM error)² over the scored metrics with a value and an error (trend metrics count in
passed/scored only). Held-out metrics (they fitted a parameter) are left out."""
import math

from validation.scoring.families import FAMILIES

def summarize(metrics):
    """{parameters label: {law: {test: {passed, scored, chi2_dof, n_chi2}}}} of metric dicts,
    leaving out held-out metrics.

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
        if m["held_out"]:
            continue
        cell = out.setdefault(m["parameters"], {}).setdefault(m["law"], {}).setdefault(
            m["family"], {"passed": 0, "scored": 0, "chi2": 0.0, "n_chi2": 0})
        cell["scored"] += 1
        cell["passed"] += bool(m["passed"])
        if m["tolerance"] is not None and m["model"] is not None and m["dem_err"]:
            cell["chi2"] += ((m["model"] - m["dem"]) / m["dem_err"]) ** 2
            cell["n_chi2"] += 1
    for laws in out.values():
        for tests in laws.values():
            for cell in tests.values():
                cell["chi2_dof"] = cell["chi2"] / cell["n_chi2"] if cell["n_chi2"] else None
                del cell["chi2"]
    return out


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


def verdict_lines(metrics):
    """The report's opening verdict, a Markdown table: one row per law and parameter set,
    one column per test scored (by family name, as the leaderboard): predicts / in part /
    misses, the metrics within tolerance over those scored, and the family's phrase (the
    model/DEM ratio of its headline quantity, Family.phrase). Held-out metrics are not
    counted; a family not in FAMILIES is named by its key.

    Parameters
    ----------
    metrics : list of dict
        Marked metric dicts (`mark`).

    Returns
    -------
    list of str
        [NOTHING_SCORED] when no test was scored.
    """
    summary = summarize(metrics)
    families = sorted({f for laws in summary.values() for tests in laws.values() for f in tests})
    if not families:
        return [NOTHING_SCORED]
    lines = ["| law, parameters | " + " | ".join(FAMILIES[f].title if f in FAMILIES else f for f in families) + " |",
             "|---|" + "---|" * len(families)]
    for parameters, laws in summary.items():
        for law, tests in laws.items():
            cells = []
            for family in families:
                cell = tests.get(family)
                if cell is None:
                    cells.append("not scored")
                    continue
                share = cell["passed"] / cell["scored"]
                word = "predicts" if share >= PREDICTS else "misses" if share < MISSES else "in part"
                mine = [m for m in metrics if m["law"] == law and m["parameters"] == parameters
                        and not m["held_out"] and m["family"] == family]
                ratio = FAMILIES[family].phrase(mine) if family in FAMILIES else ""
                cells.append(f"**{word}** {cell['passed']}/{cell['scored']}" + (f"; {ratio}" if ratio else ""))
            lines.append(f"| {law}, {parameters} | " + " | ".join(cells) + " |")
    return lines
