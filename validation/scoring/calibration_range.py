"""How the verdict depends on the calibration's range of I (issue #29, item 5): every law
calibrated again on the same material over a second range of inertial numbers, the same
range for every law, and scored again; the verdicts of both calibrations side by side.

The ranges:
- **the whole ladder**: every homogeneous simple-shear point (the main calibration);
- **the tests' range**: the inertial numbers that the scored steady chutes' bulks cover
  (calibration.chute_bulks_against_homogeneous: I ± I_err of each bulk), widened to the
  ladder points that enclose them, so that the range is set by the tests and not by where
  the ladder happens to have points inside it. On the committed dataset the bulks span
  I = 0.12-0.62, and the enclosing ladder points I = 0.097-0.75 (5 of 12 points).

The calibration stage makes both (law_sets.tests_range_sets); the scoring stage scores both
and draws their verdicts (validation.scoring.pipeline.range_study).

A law whose verdict changes between the two calibrations is predicted by the range it was
fitted on, not by its form alone: that is what this section is for. Dimensionless (I)."""
from dataclasses import dataclass

import numpy as np

WHOLE, TESTS = "whole ladder", "tests' range"


@dataclass(frozen=True)
class RangeCalibration:
    """Every law calibrated on one range of I: its ``name``, ``i_range`` (low, high), the
    ``laws`` (law_sets.LawSets, None where the range has too few points) and ``why``."""

    name: str
    i_range: tuple
    laws: object
    why: str | None = None


def tests_i_range(points, bulk_rows):
    """(low, high) of I: the largest ladder point at or below the lowest bulk's I − I_err
    and the smallest at or above the highest bulk's I + I_err (the ladder's ends where none
    is); None without bulks.

    Parameters
    ----------
    points : list of dict
        The calibration's points (I).
    bulk_rows : list of dict
        chute_bulks_against_homogeneous rows (I, I_err).

    Returns
    -------
    tuple of float or None
    """
    if not bulk_rows:
        return None
    ladder = np.sort([p["I"] for p in points])
    low = min(r["I"] - (r.get("I_err") or 0.0) for r in bulk_rows)
    high = max(r["I"] + (r.get("I_err") or 0.0) for r in bulk_rows)
    below, above = ladder[ladder <= low], ladder[ladder >= high]
    return (float(below[-1] if below.size else ladder[0]), float(above[0] if above.size else ladder[-1]))


def range_record(name, calibration, verdicts):
    """One range's entry of comparison.json "calibration_ranges": its name, (low, high)
    (None: every point), the points fitted, each law's χ²/dof and p, and its verdicts
    ({law, family, nominal, class, decided, shares} of the calibrated parameters)."""
    return {"range": name, "i_range": calibration.i_range, "points": len(calibration.fitted_points),
            "fits": {law: {"chi2": fit.chi2, "dof": fit.dof, "p_value": fit.p_value, "misfit": fit.misfit}
                     for law, fit in calibration.fits.items()},
            "verdicts": [v for v in verdicts if v["parameters"] == "calibrated"]}


def _range_label(record):
    low_high = record["i_range"]
    span = "every point" if low_high is None else f"I = {low_high[0]:.2g}-{low_high[1]:.2g}"
    return f"{record['range']} ({span}, {record['points']} points)"


def _cell(verdict):
    """'predicts (97 %)' or 'undecided (in part 55 %)': the class over the draws and its share."""
    share, top = max((s, c) for c, s in verdict["shares"].items())
    return f"{verdict['class']} ({top + ' ' if not verdict['decided'] else ''}{100 * share:.0f} %)"


def range_lines(records):
    """The report's section: one row per (calibrated law, family), a column per range with
    the verdict over the draws, and the rows whose class differs between ranges counted;
    [] with fewer than two ranges.

    Parameters
    ----------
    records : list of dict
        range_record's, the whole ladder first; a range with ``why`` instead of fits (too
        few points) is named with its reason.

    Returns
    -------
    list of str
    """
    refused = [f"- {r['range']} (I = {r['i_range'][0]:.2g}-{r['i_range'][1]:.2g}): not calibrated, {r['why']}"
               for r in records if "why" in r]
    records = [r for r in records if "why" not in r]
    if len(records) < 2:
        return (["## The verdict against the calibration's range of I", ""] + refused + [""]) if refused else []
    by_range = [{(v["law"], v["family"]): v for v in r["verdicts"]} for r in records]
    keys = sorted(set().union(*by_range))
    rows, changed = [], 0
    for law, family in keys:
        found = [verdicts.get((law, family)) for verdicts in by_range]
        classes = {v["class"] for v in found if v}
        changed += int(len(classes) > 1 or None in found)
        rows.append(f"| {law}-calibrated | {family} | " + " | ".join(_cell(v) if v else "not calibrated"
                                                                  for v in found) + " |")
    fit_lines = [f"- {_range_label(r)}: " + ", ".join(
        f"{law} χ²/dof = {f['chi2']:.3g}/{f['dof']}" + (f" (p = {f['p_value']:.2g}{', misfit' if f['misfit'] else ''})"
                                                      if f["p_value"] is not None else "")
        for law, f in r["fits"].items()) for r in records] + refused
    return (["## The verdict against the calibration's range of I", "",
             "Every law calibrated on the same points of the material's μ(I), over two ranges of I "
             "(validation/scoring/calibration_range.py: the tests' range is the I the scored steady "
             "chutes' bulks cover, widened to the ladder points that enclose it), then scored and drawn "
             "as in the verdict table.", ""] + fit_lines + ["",
            "| law-parameters | test | " + " | ".join(_range_label(r) for r in records) + " |",
            "|---|---|" + "---|" * len(records)] + rows +
            ["", f"**{changed} of {len(keys)} calibrated verdicts change with the calibration's range.**", ""])
