"""The report's first screen (issue #32): a sentence that ranks the laws by their totals and
names the best per test, a verdict table narrow enough to read, "none" with its reason
where a law has no value, and a misfit of μ(I) flagged beside the law."""
from validation.scoring import verdict

WIDTH = 120
"""The issue's limit on a verdict row (its rows ran to 807 characters)."""


def metric(family, subject, law, parameters, dem, model, passed, quantity=None, missing=None):
    return {"name": f"{family}/{subject}", "family": family, "subject": subject, "quantity": quantity,
            "law": law, "dem": dem, "dem_err": 0.1, "model": model, "tolerance": 0.2, "passed": passed,
            "parameters": parameters, "held_out": False, "missing": missing}


def metrics():
    """nonlocal-calibrated passes 4 of 5, local-calibrated 1 of 5 (its hstop is 0: the local
    law has no finite-size arrest), ngf-paper 2 of 5."""
    out = []
    for law, parameters, shape_pass, hstop_model, hstop_pass in (
            ("nonlocal", "calibrated", 3, 5.0, 1), ("local", "calibrated", 1, 0.0, 0), ("ngf", "paper", 1, 4.0, 1)):
        out += [metric("concave", f"c{k}", law, parameters, 0.5, 0.5 if k < shape_pass else 0.9, k < shape_pass,
                       "shape_ratio") for k in range(3)]
        out += [metric("hstop", f"theta{t}", law, parameters, 5.0, hstop_model, bool(hstop_pass) and t == 22)
                for t in (22, 24)]
    return out


CALIBRATION = {"laws": {"nonlocal": {"p_value": 0.4, "misfit": False},
                        "local": {"p_value": 3e-40, "misfit": True}}}


def test_the_first_line_ranks_the_laws_by_their_totals_and_names_the_best_per_test():
    first = verdict.verdict_lines(metrics(), CALIBRATION)[0]
    # totals summed over the tests, best first
    assert "nonlocal-calibrated 4/5, ngf-paper 2/5, local-calibrated 1/5" in first
    assert "concave: nonlocal-calibrated (100 %)" in first
    assert "hstop: nonlocal-calibrated and ngf-paper (50 %)" in first


def test_the_verdict_rows_are_narrow_and_the_ratios_are_in_a_second_table():
    lines = verdict.verdict_lines(metrics(), CALIBRATION)
    tables = [line for line in lines if line.startswith("|")]
    assert all(len(line) <= WIDTH for line in tables), max(tables, key=len)
    header = next(line for line in lines if line.startswith("| law-parameters | μ(I) fit | total"))
    ratios = [line for line in lines if line.startswith("| law-parameters |") and line != header]
    assert len(ratios) == 1                        # the ratio table's header
    verdict_rows = lines[lines.index(header) + 2:lines.index(header) + 5]
    assert not any("model/DEM" in row for row in verdict_rows)
    assert any("u(h/2)/u_s 1.00" in line for line in lines[lines.index(ratios[0]):])


def test_a_law_with_no_value_reads_none_with_the_reason():
    lines = verdict.verdict_lines(metrics(), CALIBRATION)
    local = next(line for line in lines if line.startswith("| local-calibrated | ") and "total" not in line
                 and "/5" in line)
    cells = [c.strip() for c in local.strip("|").split("|")]
    assert cells[4] == "none (1)"                   # hstop, not 'misses 0/2' nor a ratio of 0.00
    assert any(line.startswith("(1) local-calibrated, hstop: none, the local law gives hstop = 0") and "finite-size arrest" in line
               for line in lines)
    assert not any("hstop model/DEM 0.00" in line for line in lines)


def test_a_missing_model_value_gives_its_own_reason():
    ms = [metric("hstop", "theta22", "ngf", "paper", 5.0, None, False, missing="no layer flows at 22 deg")]
    lines = verdict.verdict_lines(ms)
    assert "(1) ngf-paper, hstop: none, no layer flows at 22 deg" in lines


def test_a_misfit_of_mu_of_I_is_flagged_beside_the_law():
    lines = verdict.verdict_lines(metrics(), CALIBRATION)
    row = {line.split("|")[1].strip(): line.split("|")[2].strip() for line in lines if line.startswith("| ")
           and "/5 |" in line}
    assert row["local-calibrated"] == "μ(I) misfit, p = 3e-40"
    assert row["nonlocal-calibrated"] == "fits, p = 0.4"
    assert row["ngf-paper"] == "-"                  # paper parameters were not fitted


def test_the_fit_column_reads_the_calibration_s_p_value_and_misfit_flag():
    # law_sets' records carry the fit's p_value and misfit (calibration.Fit's): p = 1e-70
    # (chi2/dof 40.6 on 9 dof, issue #32's NGF) is a misfit, p = 0.44 a fit
    calibration = {"laws": {"local": {"p_value": 1e-70, "misfit": True}, "nonlocal": {"p_value": 0.44, "misfit": False}}}
    lines = verdict.verdict_lines(metrics(), calibration)
    row = {line.split("|")[1].strip(): line.split("|")[2].strip() for line in lines if "/5 |" in line}
    assert row["local-calibrated"] == "μ(I) misfit, p = 1e-70"
    assert row["nonlocal-calibrated"] == "fits, p = 0.44"
