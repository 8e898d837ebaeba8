"""The flow-rule test (validation/scoring/families/flow_rule.py) and the hstop brackets it divides by
(families.hstop.arrest_brackets), on synthetic 'DEM' data made by a known law: the law that
made the data passes every metric, the local law (no finite hstop) has no flow-rule line,
a line through exact points has no scatter, and the Monte Carlo errors are reproducible."""
import numpy as np
import pytest

from rheo_model import InclinedPlane, LocalMuI, SelfActivated, solve
from rheo_model.thresholds import stopping_height
from validation.campaigns.dem_case import DemCase
from validation.scoring.families import flow_rule
from validation.scoring.families.hstop import arrest_brackets, hstop_test
from support.synthetic import model_chute_profile, model_provenance

NONLOCAL = SelfActivated()
LOCAL = LocalMuI(mu_s=NONLOCAL.mu_s)
ANGLES = (23.0, 25.0)


def steady(theta, h):
    provenance = model_provenance("chute", "finished", {"theta": theta, "h": h})
    provenance["parameters"]["u_init"] = 1.0
    return DemCase(f"chute_t{theta:g}_h{h:g}", provenance, model_chute_profile(theta, h, NONLOCAL))


def arrested(theta, h, bisection=None):
    provenance = model_provenance("chute", "arrested", {"theta": theta, "h": h})
    provenance["parameters"]["u_init"] = 1.0
    if bisection is not None:
        provenance["campaign"] = {"bisection": {"theta": theta, "box": bisection}}
    return DemCase(f"arrested_t{theta:g}_h{h:g}_{bisection}", provenance)


def flowing_trial(theta, h, box=10.0):
    provenance = model_provenance("chute", "finished", {"theta": theta, "h": h})
    provenance["parameters"]["u_init"] = 1.0
    provenance["steady"] = {"reached": False, "from_step": None}  # moving at t_max, not steady
    provenance["campaign"] = {"bisection": {"theta": theta, "box": box}}
    return DemCase(f"trial_t{theta:g}_h{h:g}_{box}", provenance)


def synthetic_series():
    """Steady layers at 1.5-5 hstop at two angles, with bisection brackets of +-0.1 d about
    the law's own hstop (so the DEM's h/hstop is the law's to 3 %); no thermo series:
    steady, arrested and bisection runs need none."""
    cases = []
    for theta in ANGLES:
        hstop = float(stopping_height(theta, NONLOCAL).hstop[0])
        cases += [arrested(theta, hstop - 0.1, bisection=10.0), flowing_trial(theta, hstop + 0.1)]
        # on whole bins (0.5 d), where the synthetic profile's flowing thickness is exact
        cases += [steady(theta, round(2 * k * hstop) / 2) for k in (1.5, 2.0, 3.5, 5.0)]
    return cases


def scored(cases, laws):
    _, hstop = hstop_test(cases, laws, curve_angles=[22.0])
    return flow_rule.flow_rule_test(cases, laws, hstop["angles"], lambda mu: 1.0)


def test_the_law_that_made_the_data_passes_and_the_local_law_has_no_line():
    metrics, data = scored(synthetic_series(), {"nonlocal": NONLOCAL, "local": LOCAL})
    mine = [m for m in metrics if m.law == "nonlocal"]
    assert len(mine) == 2 * 4 + 2 and all(m.passed for m in mine), [m for m in mine if not m.passed]
    collapse = {m.quantity: m for m in mine if m.subject == "collapse"}
    # same points, x = h/hstop from brackets centred on the law's hstop: the same line
    assert collapse["beta"].model == pytest.approx(collapse["beta"].dem, rel=1e-3)
    local = {m.quantity: m for m in metrics if m.law == "local" and m.subject == "collapse"}
    assert local["scatter"].model is None and not local["scatter"].passed
    assert "no finite stopping height" in local["scatter"].missing
    assert set(data["lines"]) == {"dem", "nonlocal"}


def test_the_dem_froude_is_the_depth_mean_speed_over_root_h_cos_theta():
    h, fr, fr_err = flow_rule.dem_point(steady(24.0, 10.0).profile, 24.0)
    flow = solve(InclinedPlane(24.0, 10.0), NONLOCAL)
    # read off 0.5 d bins, as the model's own u_mean within 1 % (the binning's bias at h = 10)
    assert fr == pytest.approx(flow.froude, rel=0.01)
    assert fr_err == pytest.approx(1e-3 * flow.u_surface / np.sqrt(10 * np.cos(np.radians(24))), rel=1e-6)


def test_points_on_a_line_have_no_scatter_and_the_slope_is_recovered():
    x = np.array([1.5, 2.0, 3.0, 5.0])
    line = flow_rule.collapse(x, 0.136 * x - 0.05)  # Pouliquen's glass-bead beta
    assert line.beta == pytest.approx(0.136) and line.offset == pytest.approx(-0.05)
    assert line.scatter == pytest.approx(0.0, abs=1e-12)


def test_the_monte_carlo_errors_are_reproducible_and_grow_with_the_brackets():
    cases = synthetic_series()
    _, hstop = hstop_test(cases, {}, curve_angles=[22.0])
    _, data = flow_rule.flow_rule_test(cases, {}, hstop["angles"], lambda mu: 1.0)
    brackets = {r["theta"]: r for r in hstop["angles"]}
    first = flow_rule.dem_collapse_draws(data["points"], brackets, draws=500)
    again = flow_rule.dem_collapse_draws(data["points"], brackets, draws=500)
    assert np.array_equal(first[0], again[0])
    wide = {t: dict(r, arrested_h=r["arrested_h"] - 1.0, flowing_h=r["flowing_h"] + 1.0)
            for t, r in brackets.items()}
    assert np.std(flow_rule.dem_collapse_draws(data["points"], wide, draws=500)[0]) > 3 * np.std(first[0])


def test_a_complete_bisection_replaces_the_ladder_at_its_angle_and_a_box_check_does_not():
    ladder = [arrested(22.0, 3.0), steady(22.0, 4.0)]
    trials = [arrested(22.0, 3.5, bisection=10.0), flowing_trial(22.0, 3.75)]
    box_check = [arrested(22.0, 3.75, bisection=20.0)]
    brackets = arrest_brackets(ladder + trials + box_check)
    assert brackets[22.0]["protocol"] == "bisection"
    assert (max(brackets[22.0]["arrested"]), min(brackets[22.0]["flowing"])) == (3.5, 3.75)
    # a bisection with one side so far leaves the angle to the ladder
    under_way = arrest_brackets(ladder + trials[:1])
    assert under_way[22.0]["protocol"] == "ladder"
    assert (max(under_way[22.0]["arrested"]), min(under_way[22.0]["flowing"])) == (3.0, 4.0)


def test_a_law_beyond_its_validity_is_a_missing_value_not_an_error():
    """The calibrated non-local law has mu2 ~ 0.49 < tan 26 deg: its hstop there is no
    number, said in the metric, and the curve has a gap."""
    cases = [arrested(26.0, 1.5), steady(24.0, 6.0), arrested(24.0, 2.0)]
    cases[1].geometry["theta"] = 26.0  # a flowing side at 26 deg (profile unused)
    low_mu2 = SelfActivated(mu2=0.48)
    metrics, data = hstop_test(cases, {"nonlocal": low_mu2}, curve_angles=[24.0, 26.0])
    at_26 = [m for m in metrics if m.subject == "theta26"][0]
    assert at_26.model is None and "no steady state at 26 deg" in at_26.missing
    assert np.isnan(data["curves"]["nonlocal"]["hstop"][1])


def test_the_report_captions_the_brackets_and_the_lines_with_the_numbers():
    from validation.scoring.families import FAMILIES

    cases = synthetic_series()
    _, hstop = hstop_test(cases, {"nonlocal": NONLOCAL}, curve_angles=[22.0])
    _, rule = flow_rule.flow_rule_test(cases, {"nonlocal": NONLOCAL}, hstop["angles"], lambda mu: 1.0)
    captions = {**FAMILIES["hstop"].captions(hstop), **FAMILIES["flowrule"].captions(rule)}
    low = hstop["angles"][0]
    assert f"- 23 deg: [{low['arrested_h']:g}, {low['flowing_h']:g}] (bisection, 2 runs)" in captions["Stopping height"]
    assert f"DEM beta = {rule['lines']['dem']['beta']:.3g}" in captions["Flow rule"][0]
    assert "nonlocal beta" in captions["Flow rule"][0]
    assert FAMILIES["hstop"].captions({"angles": []}) == {}


def test_hstart_trials_bound_hstart_and_never_the_hstop_bracket():
    from validation.scoring.families.hstop import start_brackets

    def rest(h, status):
        provenance = model_provenance("chute", status, {"theta": 22.0, "h": h})
        provenance["campaign"] = {"bisection": {"theta": 22.0, "box": 10.0, "start": "rest"}}
        provenance["steady"] = {"reached": False, "from_step": None}
        return DemCase(f"hstart_t22_h{h:g}", provenance)

    cases = [arrested(22.0, 3.5, bisection=10.0), flowing_trial(22.0, 3.75), rest(8.0, "arrested"),
             rest(9.0, "arrested"), rest(10.0, "finished")]
    brackets = arrest_brackets(cases)
    assert (max(brackets[22.0]["arrested"]), min(brackets[22.0]["flowing"])) == (3.5, 3.75)
    assert start_brackets(cases) == [{"theta": 22.0, "resting_h": 9.0, "started_h": 10.0}]


def test_a_box_check_is_its_own_bracket_and_the_caption_says_whether_it_moved():
    from validation.scoring.families.hstop import box_checks
    from validation.scoring.families.hstop import box_check_line

    reference = [arrested(22.0, 3.5, bisection=10.0), flowing_trial(22.0, 3.75)]
    row = {"theta": 22.0, "arrested_h": 3.5, "flowing_h": 3.75}
    assert box_checks(reference) == []  # the reference box's trials are no check
    # the small box's arrested h flowed in the large one: under way, moving down
    checks = box_checks(reference + [flowing_trial(22.0, 3.5, box=20.0)])
    assert checks == [{"theta": 22.0, "box": 20.0, "arrested_h": None, "flowing_h": 3.5}]
    line = box_check_line(checks[0], row)
    assert line == ("- box check at 22 deg: hstop in [?, 3.5] d in a 20 x 20 d box, [3.5, 3.75] in 10 x 10 d: "
                    "under way, h = 3.5 flowed where the smaller box arrested it")
    adjacent = box_checks(reference + [flowing_trial(22.0, 3.5, box=20.0), arrested(22.0, 3.25, bisection=20.0)])
    assert box_check_line(adjacent[0], row).endswith(
        ": one bracket width lower (0.25 d): the trial at h = 3.5 went opposite ways, the box's effect or that "
        "trial's chaotic arrest (one trial each), within the hstop scores' 0.5 d thickness tolerance")
    farther = box_checks(reference + [flowing_trial(22.0, 3.0, box=20.0), arrested(22.0, 2.75, bisection=20.0)])
    assert "lower by more than a bracket width, so the 10 d brackets" in box_check_line(farther[0], row)
    same = box_checks(reference + [arrested(22.0, 3.5, bisection=20.0), flowing_trial(22.0, 3.75, box=20.0)])
    assert box_check_line(same[0], row).endswith(": the same bracket (the box does not change hstop at this resolution)")
    under_way = box_checks(reference + [arrested(22.0, 3.5, bisection=20.0)])
    assert box_check_line(under_way[0], row).endswith(": under way")
