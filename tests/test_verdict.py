"""The verdict's machinery: which points calibrate, how a free length is fitted on the
held-out observable, the weight of a DEM material's layer, and the scoring that leaves the
held-out metric out."""
from dataclasses import replace

import numpy as np
import pytest

from rheo_model import InclinedPlane, LocalMuI, SelfActivated, solve
from rheo_model.ngf import NGF
from rheo_model.thresholds import stopping_height
from validation.campaigns.dem_case import DemCase
from validation.scoring import law_sets, verdict
from validation.scoring.calibration import Calibration, chute_bulks_against_homogeneous, fit_law

PAPER = SelfActivated(mu2=0.62, i0=0.26, alpha=3.3)
I_BRANCH = np.geomspace(0.05, 1.0, 7)


def points(mu, I=I_BRANCH, mu_err=0.003, phi=None):
    phi = np.linspace(0.59, 0.53, len(I)) if phi is None else phi
    return [{"I": float(i), "I_err": 0.01 * float(i), "mu": float(m), "mu_err": mu_err, "phi": float(f),
             "run": f"run{k}"} for k, (i, m, f) in enumerate(zip(I, mu, phi))]


def test_a_held_parameter_is_not_fitted_and_has_no_error():
    mu = PAPER.friction(I_BRANCH)
    fit = fit_law("nonlocal", I_BRANCH, 0.01 * I_BRANCH, mu, np.full(7, 0.003), fixed={"alpha": 3.3})
    assert fit.parameters["alpha"] == 3.3 and set(fit.errors) == {"mu2", "i0"}
    assert fit.dof == 5 and fit.fixed == ("alpha",) and fit.constrained
    # noise-free points of the law itself: the other two come back to 1e-4
    assert fit.parameters["mu2"] == pytest.approx(0.62, abs=1e-4)
    assert fit.parameters["i0"] == pytest.approx(0.26, abs=1e-4)


def dem_fit(theta, rheology, calibration, half_width=0.25):
    """{theta: a resolved HstopFit} whose nominal hstop holds the grains of the law's own
    layer at the calibration's density (the thickness convention: nominal = phi_hat x the
    law's geometric hstop), so the held-out fit must give the law back."""
    from validation.scoring.arrest_probability import HstopFit

    h = calibration.density(np.tan(np.radians(theta))) * float(stopping_height(theta, rheology).hstop[0])
    intervals = {"68%": (h - half_width, h + half_width), "95%": (h - 2 * half_width, h + 2 * half_width)}
    return {theta: HstopFit(theta, 10.0, (), h, 0.1, intervals, True)}


def test_alpha_left_loose_by_mu_of_I_is_fitted_on_the_held_out_hstop():
    # The fit's alpha marked loose (at its bound): laws_used must refit it so that the
    # law's hstop(24 deg) holds the DEM fit's nominal hstop, with mu2 and I0 refitted on mu(I) at
    # each trial alpha. On the law's own noise-free mu(I) the truth is the root with the
    # best mu(I) fit; 1e-3 on alpha is the root finder's xtol (1e-4) with the stopping
    # height's discretisation.
    calibration_points = points(PAPER.friction(I_BRANCH))
    fit = fit_law("nonlocal", I_BRANCH, 0.01 * I_BRANCH, PAPER.friction(I_BRANCH), np.full(7, 0.003),
                  fixed={"alpha": 1.0})
    calibration = Calibration(calibration_points, {"nonlocal": replace(fit, at_bound=["alpha"], fixed=())},
                              ["runs"], {}, ())
    used, records, _ = law_sets.laws_used(calibration, dem_fit(24.0, PAPER, calibration))
    record = records["nonlocal"]
    assert record["used"] and record["length_from_mu_I"] is False
    assert record["held_out"] == ["hstop/theta24"]
    assert used["nonlocal"].alpha == pytest.approx(3.3, abs=1e-3)
    assert used["nonlocal"].mu2 == pytest.approx(0.62, abs=1e-3)


def test_ngf_length_is_fitted_on_the_held_out_hstop_and_alpha_kept_when_mu_of_I_pins_it():
    truth = NGF(mu_s=0.32, b=0.6, a=0.5)
    mu = truth.friction(I_BRANCH)
    fits = {"ngf": fit_law("ngf", I_BRANCH, 0.01 * I_BRANCH, mu, np.full(7, 0.003)),
            "nonlocal": fit_law("nonlocal", I_BRANCH, 0.01 * I_BRANCH, PAPER.friction(I_BRANCH),
                                np.full(7, 0.003))}
    calibration = Calibration(points(mu), fits, ["runs"], {}, ())
    used, records, _ = law_sets.laws_used(calibration, dem_fit(24.0, truth, calibration))
    # NGF's hstop = (pi/2) A / sqrt(tan theta - mu_s) is linear in A: A to 1e-3
    assert used["ngf"].a == pytest.approx(0.5, abs=1e-3)
    assert records["ngf"]["held_out"] == ["hstop/theta24"]
    # mu(I) over I = 0.05-1 determines alpha: it is not refitted, nothing is held out for it
    assert records["nonlocal"]["length_from_mu_I"] is True and records["nonlocal"]["held_out"] == []


def test_the_layer_weighs_the_material_phi():
    # P = phi_hat cos(theta)(h - z) scales gamma_dot = I(mu) sqrt(phi_u P) by sqrt(phi_hat)
    # at every height, for every law (mu is unchanged): u_s scales exactly (to the
    # solvers' tolerance, 1e-6 relative).
    for law in (PAPER, LocalMuI(), NGF()):
        light = solve(InclinedPlane(24.0, 10.0, density=0.9), law).u_surface
        assert light / solve(InclinedPlane(24.0, 10.0), law).u_surface == pytest.approx(0.9 ** 0.5, rel=1e-6)


def test_calibration_density_follows_phi_of_I():
    # phi falls linearly in the point index (evenly in log I) from 0.59 to 0.53: at the
    # mu of the 4th point the density is its phi / 0.6; a bed at rest takes the slowest's.
    calibration = Calibration(points(PAPER.friction(I_BRANCH)), {}, [], {}, ())
    assert calibration.density(float(PAPER.friction(I_BRANCH[3]))) == pytest.approx(0.56 / 0.6, rel=1e-9)
    assert calibration.density() == pytest.approx(0.59 / 0.6)
    assert calibration.density(0.1) == pytest.approx(0.59 / 0.6)


def test_a_chute_bulk_is_read_against_the_homogeneous_flow_at_its_own_I():
    # A chute whose bulk has the law's mu and phi at I = I_BRANCH[3] (the 4th point, phi 0.56)
    # must show no gap; the same chute 0.04 more frictional shows +0.04 in mu and none in
    # phi (interpolation at a point is exact). Outside the points' I range there is no row.
    calibration = Calibration([dict(p, phi_err=0.001) for p in points(PAPER.friction(I_BRANCH))], {}, [], {}, ())
    I, mu = I_BRANCH[3], float(PAPER.friction(I_BRANCH[3]))
    z = np.arange(0.25, 16, 0.5)
    profile = {"z": z, "bin": 0.5, "u": 1.0 + z, "phi": np.full(z.size, 0.56), "phi_err": np.full(z.size, 0.004),
               "normal_stress": 16.0 - z, "normal_stress_err": 0.01 * (16.0 - z),
               "gamma_dot": I * np.sqrt(0.6 * (16.0 - z)), "gamma_dot_err": np.full(z.size, 0.01)}
    chute = lambda name, friction: DemCase(name, {"deck": "chute", "geometry": {"theta": 22.0}},
                                           {**profile, "shear_stress": friction * (16.0 - z),
                                            "shear_stress_err": 0.01 * (16.0 - z)})
    rows = chute_bulks_against_homogeneous(calibration, [chute("same", mu), chute("stiffer", mu + 0.04)])
    same, stiffer = rows
    assert same["I"] == pytest.approx(I, rel=1e-9) and same["mu_hom"] == pytest.approx(mu, rel=1e-9)
    assert same["mu"] - same["mu_hom"] == pytest.approx(0.0, abs=1e-9)
    assert stiffer["mu"] - stiffer["mu_hom"] == pytest.approx(0.04, abs=1e-9)
    assert stiffer["phi"] - stiffer["phi_hom"] == pytest.approx(0.0, abs=1e-9)
    assert calibration.homogeneous_at(2 * I_BRANCH[-1]) is None


def test_a_held_out_metric_is_not_counted():
    metric = {"law": "ngf", "dem": 5.0, "dem_err": 0.5, "tolerance": 1.0, "reason": "",
              "parameters": "calibrated"}
    metrics = [{**metric, "name": "hstop/theta21", "family": "hstop", "subject": "theta21", "quantity": None,
                "model": 5.0, "passed": True, "held_out": True},
               {**metric, "name": "hstop/theta22", "family": "hstop", "subject": "theta22", "quantity": None,
                "model": 9.0, "passed": False, "held_out": False}]
    cell = verdict.summarize(metrics)["calibrated"]["ngf"]["hstop"]
    assert (cell["passed"], cell["scored"]) == (0, 1)
    assert cell["chi2_dof"] == pytest.approx(((9.0 - 5.0) / 0.5) ** 2)


def test_the_nominal_verdict_counts_the_primary_thickness_convention_only():
    """A flow-rule Fr in both conventions: the primary (nominal) passes, the alternative
    (measured) fails. The nominal verdict is the primary's, 1/1 (the alternative counts in
    half of the verdict draws, tests/test_realizations.py), and the metric table notes why
    the alternative row is not counted."""
    from validation.scoring.metrics import format_metrics

    metric = {"family": "flowrule", "subject": "chute_t24_h6", "law": "nonlocal", "dem": 0.3, "dem_err": 0.01,
              "tolerance": 0.02, "reason": "", "parameters": "calibrated", "held_out": False, "missing": None}
    metrics = [{**metric, "name": "flowrule/chute_t24_h6/froude", "quantity": "froude", "model": 0.3,
                "passed": True, "convention": "nominal", "alternative": False},
               {**metric, "name": "flowrule/chute_t24_h6/froude_measured", "quantity": "froude_measured",
                "model": 0.5, "passed": False, "convention": "measured", "alternative": True}]
    cell = verdict.summarize(metrics)["calibrated"]["nonlocal"]["flowrule"]
    assert (cell["passed"], cell["scored"]) == (1, 1)
    assert "measured thickness convention: not in the nominal verdict" in format_metrics(metrics, markdown=True)
    assert "nonlocal: 1 of 1 within tolerance" in format_metrics(metrics)

def test_ondem_outcomes_set_each_case_against_both_expectations():
    from validation.scoring.families.ondem import ondem_outcomes, outcome_lines

    def case(H, status, t_end, ke_end):
        provenance = {"deck": "chute", "status": status, "geometry": {"theta": 21.0},
                      "arrest_times": {"ke": 120.0 if status == "arrested" else None, "elastic": None}}
        return DemCase(f"ondem_H{H}_t21", provenance, None, {"time": [0.0, t_end], "ke": [1.0, ke_end]})

    rows = ondem_outcomes([case(14, "arrested", 120.0, 9e-6), case(20, "finished", 500.0, 0.3),
                           DemCase("chute_std_t21_h9", {"status": "finished"})])
    # H20 flows at t = 500, short of the benchmark's 2500: cut short, not shown to flow
    assert [(r.H, r.outcome, r.readme_says, r.weinhart_implies) for r in rows] == [
        (14, "arrested", "flows", "arrests"), (20, "flowing, cut short", "arrests", "flows")]
    assert rows[0].h == pytest.approx(12.18) and rows[1].t_end == 500.0
    assert "| ondem_H14_t21 | 12.2 | arrested | 120 | 9e-06 | 120 / - | flows | arrests |" in outcome_lines(rows)


def test_the_verdict_says_predicts_or_misses_per_law_and_test_with_the_numbers():
    def metric(name, law, dem, model, passed, held_out=False):
        family, subject, *quantity = name.split("/")
        return {"name": name, "family": family, "subject": subject, "quantity": (quantity or [None])[0], "law": law, "dem": dem, "dem_err": 0.1, "model": model, "tolerance": 0.2,
                "passed": passed, "parameters": "calibrated", "held_out": held_out}
    metrics = ([metric(f"flow/c{k}/u_surface", "nonlocal", 5.0, 10.0, False) for k in range(3)]
               + [metric(f"concave/c{k}/shape_ratio", "nonlocal", 0.5, 0.5, True) for k in range(2)]
               + [metric("concave/c2/shape_ratio", "nonlocal", 0.5, 0.8, False),
                  metric("hstop/theta21", "nonlocal", 5.5, 5.5, True, held_out=True),
                  metric("hstop/theta22", "nonlocal", 3.5, 3.0, True)])
    lines = verdict.verdict_lines(metrics)
    header = next(line for line in lines if line.startswith("| law-parameters | μ(I) fit"))
    assert header == "| law-parameters | μ(I) fit | concave | flow | hstop |"
    row = lines[lines.index(header) + 2]
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells == ["nonlocal-calibrated", "-", "predicts", "misses", "predicts"]
    counts = [line for line in lines if line.startswith("| nonlocal-calibrated |")][1]
    assert [c.strip() for c in counts.strip("|").split("|")][1:] == ["2/3", "0/3", "1/1"]  # theta21 held out
    assert "nonlocal-calibrated 3/7" in lines[0]
    ratios = lines[-1].strip("|").split("|")
    assert [c.strip() for c in ratios] == ["nonlocal-calibrated", "1.00 (1.00-1.60)",
                                           "2.00 (2.00-2.00)",     # twice the DEM's speed
                                           "0.86"]
    assert lines[-3] == "| law-parameters | concave u(h/2)/u_s | flow u_s | hstop hstop |"


def test_a_log_axis_over_one_decade_gets_plain_ticks_at_the_data():
    """shear_band.png: matplotlib labelled the minor ticks of the plate-speed axis over less
    than a decade, overlapping ('3x10^-1 4x10^-1'); the axis now has ticks at the plate
    speeds only, as plain numbers."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from validation.scoring.figures import plain_log_ticks

    fig, ax = plt.subplots()
    ax.plot([0.3, 1, 3], [1, 2, 3])
    ax.set_xscale("log")
    plain_log_ticks(ax.xaxis, [0.3, 1.0, 3.0])
    fig.canvas.draw()
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0.3", "1", "3"]
    assert not ax.xaxis.get_minor_ticks() or not any(t.label1.get_text() for t in ax.xaxis.get_minor_ticks())
    plt.close(fig)


def test_the_verdict_table_marks_a_verdict_the_draws_do_not_decide():
    """Six speeds far inside their tolerance (local) and six at its edge (nonlocal, model
    1 tolerance off with a DEM error of half of it): nominally both pass 6/6, but over the
    draws the edge law passes each metric about half the time, so its class is undecided;
    the table says which, and the line under it counts 1 of 2 decided."""
    from validation.scoring import uncertainty

    def metric(law, k, model):
        return {"name": f"flow/c{k}/u_surface", "family": "flow", "subject": f"c{k}", "quantity": "u_surface",
                "law": law, "dem": 1.0, "dem_err": 0.05, "model": model, "model_err": 0.0, "tolerance": 0.1,
                "passed": True, "parameters": "calibrated", "held_out": False}
    metrics = [metric("local", k, 1.0) for k in range(6)] + [metric("nonlocal", k, 1.1) for k in range(6)]
    found = uncertainty.verdict_probabilities(metrics, {}, verdict.PREDICTS, verdict.MISSES)
    draws = [{"law": law, "parameters": p, "family": f, **record} for (law, p, f), record in found.items()]
    lines = verdict.verdict_lines(metrics, draws=draws)
    table = lines[lines.index("| law-parameters | μ(I) fit | flow |") + 2:]
    table = table[:table.index("")]  # the verdict table: up to its blank line
    rows = {cells[1].strip(): cells[3].strip() for cells in (line.split("|") for line in table)}
    assert rows == {"local-calibrated": "predicts", "nonlocal-calibrated": "undecided"}
    share = {r["law"]: r["shares"] for r in draws}
    counts = {cells[1].strip(): cells[2].strip() for cells in (line.split("|") for line in lines)
              if len(cells) == 4 and cells[2].strip().startswith("6/6 (")}
    assert counts["local-calibrated"] == f"6/6 ({100 * share['local']['predicts']:.0f} %)"
    leading = max(share["nonlocal"], key=share["nonlocal"].get)  # of an undecided verdict: its leading class's
    assert counts["nonlocal-calibrated"] == f"6/6 ({100 * share['nonlocal'][leading]:.0f} %)"
    line = next(line for line in lines if line.startswith("**1 of 2 verdicts are decided**"))
    assert (f"Undecided (1): nonlocal-calibrated flow (predicts at the nominal values; {leading} in "
            f"{100 * share['nonlocal'][leading]:.0f} % of the draws).") in line
    assert "Decided otherwise than at the nominal values (0): none." in line
