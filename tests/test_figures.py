"""The report's figures (issue #32), tested through the data they are drawn from and
matplotlib's artists: every law drawn or named with why it is absent, single points with
markers, DEM error bars visible (caps), every line identified, axes that fit the data."""
import numpy as np
import pytest

from validation.scoring import figures
from validation.scoring.families import concave, flow_rule, shear_band

LAWS = ["local", "nonlocal", "ngf"]


@pytest.fixture
def captured(monkeypatch):
    """The Figure a drawing function hands to `save`, kept open."""
    kept = []
    for module in (figures,):
        monkeypatch.setattr(module, "save", lambda fig, path: kept.append(fig))
    return kept


def labels(ax):
    legend = ax.get_legend()
    return [t.get_text() for t in legend.get_texts()] if legend else []


def test_the_leaderboard_fraction_axis_ends_at_one_and_its_labels_stay_on_it(captured, tmp_path):
    cell = {"passed": 6, "scored": 6, "chi2_dof": 1.0, "n_chi2": 6}
    summary = {"calibrated": {law: {"concave": cell, "hstop": {**cell, "passed": 1}} for law in LAWS}}
    figures.draw_leaderboard(summary, tmp_path / "l.png", {"concave": "concave profiles (fig. 7)"})
    (ax,) = captured[0].axes
    assert ax.get_ylim()[1] == 1.0                          # a fraction: it was 1.3
    annotations = [t for t in ax.texts]
    assert len(annotations) == 6 and all(t.xy[1] <= 1.0 for t in annotations)
    assert min(t.get_fontsize() for t in annotations) >= 8  # they were 6 pt
    assert min(t.get_fontsize() for t in ax.get_xticklabels()) >= 8


def shear_case(p0, u_plate, with_value=True):
    z = np.arange(0.5, 15, 1.0)
    u = u_plate * np.exp(-z / 2)
    return {"p0": p0, "z": z.tolist(), "u": u.tolist(), "u_err": (0.4 * u + 1e-3).tolist(),
            "dem": {"u_plate": u_plate, "noise_floor": 1e-3, "band_width": 3.0, "band_width_err": 0.2,
                    "mu0": 0.4, "mu0_err": 0.01},
            "models": {law: ({"u": u.tolist(), "z": z.tolist(), "band_width": 3.1, "mu0": 0.41}
                             if with_value or law != "nonlocal" else {}) for law in LAWS}}


def test_the_shear_band_draws_a_single_model_value_as_a_marker_and_names_the_noise_floors():
    # P0 = 5 has one plate speed: its model value is a single point, invisible as a bare line
    cases = [shear_case(5.0, 0.5), shear_case(10.0, 0.5), shear_case(10.0, 1.0)]
    fig = shear_band.shear_figure(cases, LAWS, "calibrated")
    ax, ax_log, ax_d, ax_mu = fig.axes[:4]
    for a in (ax_d, ax_mu):
        singles = [line for line in a.get_lines() if len(line.get_xdata()) == 1 and line.get_linestyle() != "None"]
        assert singles and all(line.get_marker() not in (None, "None", "") for line in singles)
    floors = [line for line in ax_log.get_lines() if len(line.get_xdata()) == 2 and np.ptp(line.get_xdata()) == 0]
    assert len(floors) == 3 and all("noise floor" in line.get_label() for line in floors)
    assert sum("noise floor" in text for text in labels(ax_log)) == 3


def test_the_shear_band_tail_masks_dem_bars_that_run_decades_down():
    cases = [shear_case(10.0, 1.0)]
    fig = shear_band.shear_figure(cases, LAWS, "calibrated")
    ax_log = fig.axes[1]
    for container in ax_log.containers:              # the errorbars drawn on the log panel
        data_line, caps, (bars,) = container.lines[0], container.lines[1], container.lines[2]
        for segment in bars.get_segments():
            (lo, _), (hi, _) = segment
            centre = (lo + hi) / 2
            assert lo >= centre / shear_band.TAIL_BAR_FLOOR - 1e-12
    caption = shear_band.ShearBand().captions({"cases": cases})["Shear-band test"][0]
    assert "without its bar" in caption and "noise floor" in caption


def test_the_shear_band_caption_names_a_law_absent_at_a_case_with_its_reason():
    # nonlocal-calibrated has no value above its largest plate speed at P0 = 5 (0.579 sqrt(g d)):
    # the figure leaves it out there, and the caption must say where and why
    cases = [shear_case(5.0, 0.3), shear_case(5.0, 1.0), shear_case(5.0, 3.0)]
    for case, u in zip(cases, (0.3, 1.0, 3.0)):
        case["case"] = f"shear_std_p5_u{u:g}"
    why = "u_plate = {:g} exceeds the model's largest plate speed 0.579 at p0 = 5.0"
    for case, u in zip(cases[1:], (1.0, 3.0)):
        case["models"]["nonlocal"] = {"error": why.format(u)}
    lines = shear_band.ShearBand().captions({"cases": cases})["Shear-band test"]
    absent = [line for line in lines if line.startswith("- nonlocal: not drawn at ")]
    assert absent == [f"- nonlocal: not drawn at shear_std_p5_u{u:g}: {why.format(u)}" for u in (1.0, 3.0)]
    assert not any(line.startswith(("- local", "- ngf")) for line in lines)


def flow_point(theta, x, local_has_hstop=False):
    return {"theta": theta, "x": x, "x_err": 0.1, "froude": 0.136 * x, "froude_err": 0.01,
            "models": {"local": {"x": x if local_has_hstop else None, "froude": 0.2 if local_has_hstop else None},
                       "nonlocal": {"x": x, "froude": 0.13 * x}, "ngf": {"x": 1.1 * x, "froude": 0.12 * x}}}


LINE = {"beta": 0.13, "offset": 0.0, "scatter": 0.05, "beta_err": 0.01, "scatter_err": 0.01}


def test_the_flow_rule_leaves_a_law_without_hstop_out_of_the_legend_and_says_why():
    data = {"points": [flow_point(22, 3.0), flow_point(24, 5.0)], "lines": {"dem": LINE, "nonlocal": LINE, "ngf": LINE}}
    fig = flow_rule.flow_rule_figure(data, LAWS, "calibrated")
    names = labels(fig.axes[0])
    assert "local" not in names and "nonlocal" in names and "ngf" in names
    caption = "\n".join(flow_rule.FlowRule().captions(data)["Flow rule"])
    assert "local: not drawn" in caption and "no h/hstop" in caption
    # a law that has an hstop is drawn and kept: the legend follows the data
    drawn = {"points": [flow_point(22, 3.0, local_has_hstop=True)], "lines": data["lines"]}
    assert "local" in labels(flow_rule.flow_rule_figure(drawn, LAWS, "calibrated").axes[0])
    assert "not drawn" not in "\n".join(flow_rule.FlowRule().captions(drawn)["Flow rule"])


def test_the_concave_profiles_draw_bagnold_behind_the_local_curve_and_cap_the_dem_bars():
    z = np.linspace(0.25, 9.75, 20)
    zeta = z / 10
    bag = 1 - (1 - zeta) ** 1.5
    model = {"u": bag.tolist(), "z": z.tolist(), "u_surface": 1.0, "shape_ratio": 0.65}
    test = {"theta": 24.0, "bagnold_shape_ratio": 0.646,
            "cases": [{"dem": {"h": 10.0, "u_surface": 1.0, "shape_ratio": 0.6, "shape_ratio_err": 0.01},
                       "z": z.tolist(), "u": bag.tolist(), "u_err": [0.005] * 20,
                       "models": {law: model for law in LAWS}}]}
    fig = concave.concave_figure(test, LAWS, "calibrated")
    ax, ax2 = fig.axes[:2]
    bagnold = next(line for line in ax.get_lines() if line.get_label().startswith("Bagnold"))
    local = next(line for line in ax.get_lines() if line.get_linestyle() == ":")
    assert bagnold.get_linewidth() <= local.get_linewidth() and bagnold.get_zorder() < local.get_zorder()
    for a in (ax, ax2):   # caps make a bar smaller than the marker visible
        assert all(len(c.lines[1]) > 0 for c in a.containers)


def test_model_figure4_draws_ngf_and_names_the_mu_s_lines():
    from rheo_model.figures import pouliquen_forterre_2009 as pf
    from rheo_model import SelfActivated
    import matplotlib.pyplot as plt

    rheology = SelfActivated()
    data = pf.figure4_data(rheology, pf.companions(rheology), 1.0)
    fig, ax = plt.subplots()
    pf.plot_figure4(data, [ax])
    names = [line.get_label() for line in ax.get_lines()]
    assert any("NGF" in n for n in names)
    ngf = next(line for line in ax.get_lines() if "NGF" in line.get_label() and "μs" not in line.get_label())
    assert np.allclose(ngf.get_ydata(), pf.companions(rheology)["ngf"].friction(np.asarray(data["I"])))
    assert sum(n.startswith("μs = ") for n in names) == 2
    plt.close(fig)


def fig6_curve(theta, h_max, ngf_max):
    h = np.linspace(5, h_max, 5)
    h_ngf = np.linspace(5, ngf_max, 5)
    return {"theta": theta, "h": h.tolist(), "u_mean": (0.1 * h).tolist(), "u_mean_local": (0.2 * h).tolist(),
            "h_ngf": h_ngf.tolist(), "u_mean_ngf": (0.3 * h_ngf).tolist(), "froude": [0.5] * 5, "hstop": 4.0,
            "hstop_ngf": 3.0, "froude_ngf": [0.4] * 5}


def test_model_figure6_limits_the_axis_to_the_non_local_range_and_says_so():
    from rheo_model.figures import pouliquen_forterre_2009 as pf
    import matplotlib.pyplot as plt

    data = {"curves": [fig6_curve(22, 40, 40), fig6_curve(24, 40, 68)], "flow_rule_beta": 0.136}
    fig, axes = plt.subplots(1, 2)
    pf.plot_figure6(data, axes)
    assert axes[0].get_xlim()[1] == pytest.approx(40)        # not 68
    assert "NGF runs to 68" in axes[0].get_xlabel()
    assert axes[0].get_ylim()[1] == pytest.approx(1.05 * 0.3 * 40, rel=0.05)   # the largest shown, not NGF's at 68
    # 6b against h/hstop: the local law has no finite hstop, so no line: its legend entry
    # said "local μ(I)" with a dashed line drawn nowhere in the panel; now it says why
    assert "local μ(I)" in labels(axes[0]) and "local μ(I)" not in labels(axes[1])
    assert "local μ(I): no hstop, not drawn" in labels(axes[1])
    assert not [line for line in axes[1].get_lines() if line.get_linestyle() == "--"]
    plt.close(fig)


def test_model_figure8_panels_a_and_its_tail_name_their_law():
    from rheo_model.figures import pouliquen_forterre_2009 as pf
    import matplotlib.pyplot as plt

    z = np.linspace(0, 15, 10)
    sweep = {"p0": 20.0, **{k: [0.4, 0.5] for k in ("mu0", "u_plate", "mu0_local", "u_plate_local", "band_width",
                                                    "band_width_local", "mu0_ngf", "u_plate_ngf", "band_width_ngf")}}
    data = {"profiles": [{"mu0": 0.4, "z": z.tolist(), "u_over_plate": np.exp(-z).tolist()}], "p0_profile": 20.0,
            "p0": [5.0, 20.0], "mu0_c": [0.4, 0.39], "mu0_c_ngf": [0.38, 0.37], "mu_s": 0.38, "sweeps": [sweep]}
    fig, axes = plt.subplots(1, 5)
    pf.plot_figure8(data, axes)
    assert "non-local" in axes[0].get_title() and "non-local" in axes[1].get_title()
    plt.close(fig)


def test_the_calibration_figure_names_a_fit_hidden_under_another():
    # the calibrated fits of the DEM material (calibration.json, dataset 2.0.0): the local
    # and non-local mu(I) differ by 2.7e-3 at most, one line on the figure
    fit = {"used": True, "mu_s": 0.34, "chi2": 9.0, "dof": 9}
    calibration = {"points": [{"I": 0.01, "I_err": 0.001, "mu": 0.35, "mu_err": 0.003}],
                   "laws": {"nonlocal": {**fit, "parameters": {"mu2": 0.50179, "i0": 0.51871, "alpha": 8.5376}},
                            "local": {**fit, "parameters": {"mu_s": 0.34019, "mu2": 0.54583, "i0": 0.58285}},
                            "ngf": {**fit, "parameters": {"mu_s": 0.34592, "b": 0.16227, "a": 0.72856}}}}
    fig = figures.calibration_figure(calibration, [])
    (ax,) = fig.axes
    local = next(line for line in ax.get_lines() if line.get_label().startswith("local"))
    nonlocal_ = next(line for line in ax.get_lines() if line.get_label().startswith("nonlocal"))
    assert "the same mu(I) as nonlocal" in local.get_label()
    assert local.get_linewidth() > nonlocal_.get_linewidth() and local.get_zorder() < nonlocal_.get_zorder()
    ngf = next(line for line in ax.get_lines() if line.get_label().startswith("ngf"))
    assert "the same mu(I)" not in ngf.get_label()            # NGF's curve is apart (0.05 at I = 1)


def arrest_fit(theta, box, hstop, resolved):
    trials = [{"h": h, "outcome": outcome, "seed": seed, "name": f"t{theta}_h{h}_s{seed}"}
              for h, outcome in ((1.5, "arrested"), (2.0, "flowing"), (2.5, "flowing")) for seed in (2, 3)]
    return {"theta": theta, "box": box, "hstop": hstop, "width": 0.1, "resolved": resolved,
            "intervals": {"68%": (1.6, 1.9), "95%": (1.5, 2.6 if resolved else 4.0)},
            "n_trials": len(trials), "n_arrested": 2, "n_undecided": 0, "trials": trials}


def test_the_arrest_figure_marks_an_unresolved_fit_and_names_an_angle_without_a_panel():
    """arrest_probability.png: an unresolved fit's panel says it is not scored (it looked like
    the resolved ones), and the caption names the angles with no panel (one outcome only)."""
    from validation.scoring.families import thresholds

    fits = [arrest_fit(24, 10, 1.75, True), arrest_fit(26, 10, 1.23, False)]
    fig = thresholds.arrest_figure(fits)
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert "unresolved" not in titles[0] and titles[1].endswith("unresolved: not scored")
    none = {**arrest_fit(19, 10, None, False), "intervals": None}
    data = {"fits": fits + [none], "t_max_check": {}, "ensembles": []}
    lines = thresholds.Thresholds().captions(data)["P(arrest | h)"]
    assert any(line.startswith("No panel for 19 deg (10 d box): every decided trial") for line in lines)
