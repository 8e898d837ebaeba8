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
    # totals summed over the tests where each law has a value, best first: the local law's
    # hstop (0 everywhere: no finite-size arrest) is "none", out of its total (1/3, not 1/5)
    assert "nonlocal-calibrated 4/5, ngf-paper 2/5, local-calibrated 1/3" in first
    assert "concave: nonlocal-calibrated (100 %)" in first
    assert "hstop: nonlocal-calibrated and ngf-paper (50 %)" in first


def tables(lines):
    """The first screen's tables, in order (verdict, counts, ratios): each {row label: [cells
    after it]}, with its header line under the key None."""
    found = []
    for k, line in enumerate(lines):
        if line.startswith("| law-parameters |"):
            rows = {None: line}
            for row in lines[k + 2:]:
                if not row.startswith("|"):
                    break
                label, *cells = [c.strip() for c in row.strip("|").split("|")]
                rows[label] = cells
            found.append(rows)
    return found


def test_the_verdict_rows_are_narrow_and_the_ratios_are_in_a_second_table():
    lines = verdict.verdict_lines(metrics(), CALIBRATION)
    first, second, ratios = tables(lines)
    assert first[None] == "| law-parameters | μ(I) fit | concave | hstop |"
    assert first["nonlocal-calibrated"] == ["fits, p = 0.4", "predicts", "in part"]
    assert second["nonlocal-calibrated"] == ["3/3", "1/2"]
    assert "nonlocal-calibrated 4/5" in lines[0]  # the totals: in the ranking sentence
    assert not any("model/DEM" in " ".join(cells) for label, cells in first.items() if label)
    assert ratios[None] == "| law-parameters | concave u(h/2)/u_s | hstop hstop |"
    assert ratios["nonlocal-calibrated"][0].startswith("1.00")   # the quantity in the head, not each cell


def test_the_verdict_and_count_tables_stay_narrow_with_every_test_and_undecided_draws():
    """The real report's worst case, not a two-test toy: six tests (the paper's five and the
    split-bottom), six law-parameter sets, a misfit's p-value of 1.9e-18, and verdicts the
    draws leave undecided (the longest cell), with the draws' shares beside the counts. The
    rows ran to 807 characters (issue #32), then to 150 once the shares were put in the cells."""
    families = ["concave", "flow", "flowrule", "hstop", "shear", "split_bottom"]
    sets = [(law, parameters) for law in ("nonlocal", "ngf", "local") for parameters in ("calibrated", "paper")]
    ms = [metric(f, f"c{k}", law, parameters, 1.0, 1.0 + 0.3 * k, k < 20, "u_surface")
          for f in families for law, parameters in sets for k in range(29)]
    draws = [{"law": law, "parameters": parameters, "family": f, "decided": (i // len(sets) + i) % 2 == 0, "class": "in part",
              "nominal": "predicts", "shares": {"predicts": 0.45, "in part": 0.444, "misses": 0.106}}
             for i, (f, (law, parameters)) in enumerate((f, lp) for f in families for lp in sets)]
    calibration = {"laws": {"ngf": {"p_value": 1.9e-18, "misfit": True}, "local": {"p_value": 0.028, "misfit": False},
                            "nonlocal": {"p_value": 0.054, "misfit": False}}}
    lines = verdict.verdict_lines(ms, calibration, draws)
    first, second, _ = tables(lines)
    for found in (first, second):
        start = lines.index(found[None])
        rows = lines[start:start + 2 + len(sets)]
        assert all(len(line) <= WIDTH for line in rows), max(rows, key=len)
    assert first["ngf-calibrated"][0] == "misfit, p = 1.9e-18"
    assert first["ngf-calibrated"][1:3] == ["in part", "undecided"]
    assert second["ngf-calibrated"][:2] == ["20/29 (44 %)", "20/29 (45 %)"]  # an undecided one: its leading class's  # an undecided one's leading class


def test_a_law_with_no_value_reads_none_with_the_reason():
    lines = verdict.verdict_lines(metrics(), CALIBRATION)
    cells = tables(lines)[0]["local-calibrated"]
    assert cells[2] == "none (1)"                   # hstop, not 'misses 0/2' nor a ratio of 0.00
    assert tables(lines)[1]["local-calibrated"][1] == tables(lines)[2]["local-calibrated"][1] == "none"
    assert any(line.startswith("(1) local-calibrated, hstop: none, the local law gives hstop = 0") and "finite-size arrest" in line
               for line in lines)
    assert not any("hstop model/DEM 0.00" in line for line in lines)


def test_a_missing_model_value_gives_its_own_reason():
    ms = [metric("hstop", "theta22", "ngf", "paper", 5.0, None, False, missing="no layer flows at 22 deg")]
    lines = verdict.verdict_lines(ms)
    assert "(1) ngf-paper, hstop: none, no layer flows at 22 deg" in lines


def test_a_misfit_of_mu_of_I_is_flagged_beside_the_law():
    lines = verdict.verdict_lines(metrics(), CALIBRATION)
    row = {label: cells[0] for label, cells in tables(lines)[0].items() if label}
    assert row["local-calibrated"] == "misfit, p = 3e-40"
    assert row["nonlocal-calibrated"] == "fits, p = 0.4"
    assert row["ngf-paper"] == "-"                  # paper parameters were not fitted


def test_the_fit_column_reads_the_calibration_s_p_value_and_misfit_flag():
    # law_sets' records carry the fit's p_value and misfit (calibration.Fit's): p = 1e-70
    # (chi2/dof 40.6 on 9 dof, issue #32's NGF) is a misfit, p = 0.44 a fit
    calibration = {"laws": {"local": {"p_value": 1e-70, "misfit": True}, "nonlocal": {"p_value": 0.44, "misfit": False}}}
    lines = verdict.verdict_lines(metrics(), calibration)
    row = {label: cells[0] for label, cells in tables(lines)[0].items() if label}
    assert row["local-calibrated"] == "misfit, p = 1e-70"
    assert row["nonlocal-calibrated"] == "fits, p = 0.44"


def test_a_test_without_a_value_is_none_in_the_leaderboard_and_the_verdict_records(tmp_path, monkeypatch):
    """One decision of "none" (verdict.summarize's cell): the local law's hstop is "none" in
    the summary the leaderboard draws (its bar is the label "none", no 0/2 bar), and
    pipeline.verdict_draws gives it class "none" with its reason, which decided_lines does not
    count as a verdict (results.json said "misses" where the first screen said "none")."""
    from validation.scoring import figures
    from validation.scoring.pipeline import verdict_draws
    from validation.scoring.realizations import Realizations

    marked = metrics()
    summary = verdict.summarize(marked)
    assert summary["calibrated"]["local"]["hstop"]["none"].endswith("(it has no finite-size arrest)")
    assert summary["calibrated"]["nonlocal"]["hstop"]["none"] is None
    drawn = []
    monkeypatch.setattr(figures, "save", lambda fig, path: drawn.append(fig))
    figures.draw_leaderboard(summary, tmp_path / "leaderboard.png", {})
    labels = [t.get_text() for t in drawn[0].axes[0].texts]
    assert labels.count("none") == 1 and "0/2" not in labels   # local's hstop; the others' counts
    records = {(d["law"], d["family"]): d for d in verdict_draws(marked, Realizations({}))}
    assert records["local", "hstop"]["class"] == "none" and "finite-size" in records["local", "hstop"]["none"]
    assert records["nonlocal", "hstop"]["class"] != "none"
    line = verdict.decided_lines({(d["law"], d["parameters"], d["family"]): d for d in records.values()})[0]
    assert f"of {len(records) - 1} verdicts are decided" in line


def test_the_calibration_table_prints_the_errors_the_sigma_points_propagate():
    """The fitted parameters' errors in the report are the Birge-scaled ones (× √(χ²/dof) =
    √(18.67/9) = 1.44 for this fit), which the calibration error of every model value comes
    from (calibration.Fit.sigma_points), not the unscaled fit errors the table printed."""
    from validation.scoring import report

    fit = {"parameters": {"mu_s": 0.3402}, "errors": {"mu_s": 0.0012548}, "scaled_errors": {"mu_s": 0.0018075},
           "used": True, "mu_s": 0.3402, "chi2": 18.67, "dof": 9, "held_out": [], "p_value": 0.028, "misfit": False}
    data = {"calibration": {"laws": {"local": fit}, "flags": []}}
    row = next(line for line in report.calibration_section(data) if line.startswith("| local |"))
    assert "mu_s = 0.3402 ± 0.0018" in row and "0.0013" not in row
