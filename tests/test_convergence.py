"""The simple shear's numerical convergence: which cases are convergence rows and which
calibrate, the rows' arithmetic, and (on the committed data) that the ladder's settings
are converged while the old box-update cadence is not."""
import csv
import json
from dataclasses import replace

import numpy as np
import pytest

from dem_inputs import decks
from validation.campaigns import convergence, dataset
from validation.campaigns.dem_case import DemCase
from validation.scoring.law_sets import calibration_sources
from validation.scoring.pipeline import convergence_table, load_cases
from support.synthetic import model_provenance


def bulk(I, mu, phi, err=0.002, pressure=17.45, reached=True):
    return {"I": I, "I_err": 0.01 * I, "mu": mu, "mu_err": err, "phi": phi, "phi_err": err / 2,
            "pressure": pressure, "stiffness": 1e4, "pressure_reached": reached, "steps": [0, 1]}


def case(name, I, knobs=None, **values):
    provenance = model_provenance("simple_shear", "finished", {})
    provenance["parameters"].update({"p0": 17.45, "inertial_number": I, **(knobs or {})})
    provenance["campaign"] = {"cpu_time_s": 3600.0}
    return DemCase(name, provenance), bulk(I, **values)


def write(tmp_path, cases):
    for case, values in cases:
        (tmp_path / case.name).mkdir()
        (tmp_path / case.name / "provenance.json").write_text(json.dumps(case.provenance))
        (tmp_path / case.name / "bulk.json").write_text(json.dumps(values))
    return [replace(case, folder=tmp_path / case.name, bulk=values) for case, values in cases]


def test_each_varied_knob_is_a_row_against_the_reference_at_its_own_I():
    cases = [case("ref", 0.2, mu=0.387, phi=0.580), case("ref_low", 0.014, mu=0.348, phi=0.590),
             case("c10", 0.2, {"deform_every": 10}, mu=0.348, phi=0.580),
             case("dt", 0.014, {"dt": 5e-5}, mu=0.349, phi=0.5905),
             case("box", 0.2, {"n_grains": 5200, "seed": 7}, mu=0.389, phi=0.581),
             case("cv", 0.2, {"control": "volume", "phi_target": 0.58}, mu=0.386, phi=0.580),
             case("orphan", 0.5, {"dt": 5e-5}, mu=0.45, phi=0.55)]   # no reference at I = 0.5
    rows = {r["name"]: r for r in convergence.convergence_rows(cases)}
    assert set(rows) == {"c10", "dt", "box", "cv"}
    assert (rows["c10"]["knob"], rows["c10"]["value"]) == ("deform_every", "10")
    assert rows["c10"]["d_mu"] == pytest.approx(-0.039) and not rows["c10"]["converged"]
    assert rows["dt"]["mu_ref"] == 0.348 and rows["dt"]["converged"]       # against I = 0.014's
    assert (rows["box"]["knob"], rows["box"]["value"]) == ("box", "5200 grains, seed 7")
    assert rows["cv"]["value"] == "constant volume" and rows["cv"]["converged"]
    assert rows["dt"]["core_h"] == pytest.approx(1.0)


def test_converged_means_within_the_tolerance_plus_two_sigma():
    # d mu = 0.005 + 2 sigma exactly is converged; 0.001 more is not (sigma = 0.002 sqrt 2)
    sigma = 0.002 * 2 ** 0.5
    edge = convergence.MU_CONVERGED + 2 * sigma
    for d_mu, expected in ((edge - 1e-6, True), (edge + 1e-3, False), (-(edge + 1e-3), False)):
        cases = [case("ref", 0.2, mu=0.38, phi=0.58), case("v", 0.2, {"dt": 5e-5}, mu=0.38 + d_mu, phi=0.58)]
        (row,) = convergence.convergence_rows(cases)
        assert row["converged"] is expected
    cases = [case("ref", 0.2, mu=0.38, phi=0.58), case("v", 0.2, {"dt": 5e-5}, mu=0.38, phi=0.58 + 0.006)]
    assert not convergence.convergence_rows(cases)[0]["converged"]    # phi off by 0.006 > 0.003 + 2 sigma


def test_only_the_ladder_at_its_p0_calibrates(tmp_path):
    cases = write(tmp_path, [case("a", 0.05, mu=0.36, phi=0.59), case("b", 0.2, mu=0.387, phi=0.58),
                             case("c", 0.5, mu=0.45, phi=0.55),
                             case("c10", 0.2, {"deform_every": 10}, mu=0.348, phi=0.58),
                             case("box", 0.2, {"n_grains": 5200, "seed": 7}, mu=0.389, phi=0.581),
                             case("loose", 0.1, mu=0.2, phi=0.4, pressure=0.02, reached=False)])
    assert [p.name for p in calibration_sources(cases)] == ["a", "b", "c"]


def committed_bulk(folder):
    """(DemCase, bulk dict or None) of a committed simple-shear case folder."""
    provenance, values = convergence.read_bulk(folder)
    return DemCase(folder.name, provenance), values


COMMITTED = convergence.convergence_rows(
    [committed_bulk(f) for f in sorted(dataset.DATA_DIR.glob("simple_*")) if f.is_dir()])


def _rows(knob, value=None, near=None):
    return [r for r in COMMITTED if r["knob"] == knob and (value is None or r["value"] == value)
            and (near is None or abs(r["I"] / near - 1) < 0.2)]


def test_the_study_holds_every_knob_at_i_0_2():
    # an empty study would pass the next test vacuously
    for knob, value in (("deform_every", "2"), ("deform_every", "10"), ("dt", "5e-05"),
                        ("control", "constant volume"), ("box", "5200 grains, seed 7"),
                        ("seed", "7")):
        assert _rows(knob, value, near=0.19), (knob, value)


def test_the_study_holds_the_cadence_dt_and_box_at_i_0_014():
    # the second point, I ~ 0.01 (the ladder's 0.014): cadence 2 and 10, half the
    # time step, 4 times the grains. (Its constant-volume box at the pressure box's phi,
    # 0.5943, jams and unjams: sigma_yy 1.5-40 rho g d, no steady bulk, so no row.)
    for knob, value in (("deform_every", "2"), ("deform_every", "10"), ("dt", "5e-05"),
                        ("box", "5200 grains, seed 7")):
        assert _rows(knob, value, near=0.014), (knob, value)


def test_the_ladders_settings_are_converged():
    """Every knob varied away from the ladder's settings (box updated every step, dt 1e-4,
    1300 grains, seed 12345, sigma_yy held at p0) gives the same mu within MU_CONVERGED +
    2 sigma and phi within PHI_CONVERGED + 2 sigma, except the box updated every 10 steps,
    the artefact this study found."""
    for row in COMMITTED:
        if (row["knob"], row["value"]) != ("deform_every", "10"):
            assert row["converged"], row


def test_the_decks_default_cadence_is_the_one_the_committed_table_measured_against():
    """The committed table (convergence.csv, written from the DEM runs when they were
    processed) varied the box-update cadence against the cadence the ladder ran with: the
    deck's default must be that cadence, and finer than every cadence the table finds
    unconverged (every 10 steps: mu 0.04 low)."""
    with open(dataset.DATA_DIR / convergence.FILE, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["knob"] == "deform_every"]
    default = int(decks.defaults("simple_shear")["deform_every"])
    assert rows and {int(r["reference"]) for r in rows} == {default}
    unconverged = [int(r["value"]) for r in rows if r["converged"] == "False"]
    assert unconverged and min(unconverged) > default


def test_the_box_updated_every_10_steps_is_the_artefact():
    # mu 0.04 low at I ~ 0.2 (0.348 against 0.387 in the issue): resolved at > 5 sigma
    (row,) = _rows("deform_every", "10", near=0.19)
    assert row["d_mu"] < -0.02 and row["d_mu"] + 5 * row["d_mu_err"] < 0


def test_constant_volume_holds_p0_at_the_pressure_boxs_phi():
    """The independent drive (fix deform at constant volume, no pressure control, so no
    ly rate for remap v to misuse: upstream LAMMPS PR 5191) at two volumes bracketing the
    pressure-controlled run's: ln sigma_yy(phi), interpolated linearly to p0, puts the
    constant-volume box's phi at p0 within PHI_CONVERGED of the pressure-held box's (their
    mu agree: test_the_ladders_settings_are_converged). Measured: at phi 0.5858 sigma_yy =
    20.4, at 0.5846 18.1, so p0 = 17.45 at phi ~0.5843, 0.0015 below the pressure-held
    box's 0.5858."""
    rows = sorted(_rows("control", "constant volume", near=0.19), key=lambda r: r["phi"])
    assert len(rows) >= 2
    phi, log_p = [r["phi"] for r in rows], [np.log(r["pressure"]) for r in rows]
    slope, intercept = np.polyfit(phi, log_p, 1)
    phi_at_p0 = (np.log(17.45) - intercept) / slope
    assert slope > 0 and abs(phi_at_p0 - rows[0]["phi_ref"]) <= convergence.PHI_CONVERGED


def test_the_committed_convergence_table_is_the_one_the_data_give():
    rows = convergence_table(load_cases())
    committed = (dataset.DATA_DIR / convergence.FILE).read_text()
    assert committed == convergence.to_csv(rows), "regenerate: rheo dem convergence --write"


def test_a_chute_at_another_dt_is_a_row_against_its_twin_and_judged_on_I_and_phi():
    """Two steady chutes, the same layer (22 deg, h = 9) at dt = 1e-4 and 5e-5 with the
    timing variables scaled: one row, judged on the bulk I (mu = tan theta in both), and a
    chute of another layer is no one's reference."""
    from rheo_model import SelfActivated
    from support.synthetic import model_chute_profile, model_provenance

    def chute(name, dt, h=9.0, scale=1.0):
        p = model_provenance("chute", "finished", {"theta": 22.0, "h": h})
        p["parameters"].update(theta=22.0, h=h, dt=dt, steps=int(8e6 / scale), settle_steps=int(150000 / scale),
                               u_init=6.19)
        p["dt"] = dt
        return DemCase(name, p, model_chute_profile(22.0, h, SelfActivated()))

    cases = [chute("ref", 1e-4), chute("half", 5e-5, scale=0.5), chute("other", 5e-5, h=12.0, scale=0.5)]
    (row,) = convergence.chute_rows(cases)
    assert (row["name"], row["knob"], row["value"]) == ("half", "chute dt, another base", "5e-05")
    assert row["d_mu"] == pytest.approx(0.0) and row["converged"]  # the same profile
    # the bulk I here is 0.087 +- 0.010 (its spread over the bulk bins): 10 % faster is within
    # CHUTE_I_CONVERGED + 2 sigma = 0.02 + 0.029, twice as fast (0.087 > 0.02 + 0.047) is not
    for factor, converged in ((1.1, True), (2.0, False)):
        shifted = dict(cases[1].profile, gamma_dot=[factor * g for g in cases[1].profile["gamma_dot"]])
        (row,) = convergence.chute_rows([cases[0], replace(cases[1], profile=shifted)])
        assert row["converged"] is converged


def test_chute_pairs_separate_the_time_step_from_the_bases_realization():
    """A run at dt = 5e-5 on base B, its twin at 1e-4 on the same base B (started from its
    settled state) and the original at 1e-4 on base A: the dt row on the same base, the dt
    row across bases, and one base-realization row at 1e-4."""
    from rheo_model import SelfActivated
    from support.synthetic import model_chute_profile, model_provenance

    def chute(name, dt, base, initial=None):
        p = model_provenance("chute", "finished", {"theta": 22.0, "h": 9.0})
        p["parameters"].update(theta=22.0, h=9.0 if initial is None else 8.99, dt=dt, u_init=6.19,
                               **({"initial": initial} if initial else {}))
        p["dt"], p["base"] = dt, {"grains_per_area": base[0], "probe_height_std": base[1]}
        return DemCase(name, p, model_chute_profile(22.0, 9.0, SelfActivated()))

    a, b = (1.47, 0.185), (1.41, 0.205)
    rows = convergence.chute_rows([chute("ref", 1e-4, a), chute("half", 5e-5, b),
                                   chute("twin", 1e-4, b, initial="settled.data")])
    knobs = sorted((r["name"], r["knob"], r["reference"].split(" ")[0]) for r in rows)
    assert knobs == [("half", "chute dt", "twin"), ("half", "chute dt, another base", "ref"),
                     ("twin", "chute base", "ref")]
    assert all(r["d_u_surface"] == 0.0 for r in rows)  # the same synthetic profile


def test_core_hours_count_each_rank_once():
    """LAMMPS's loop time is summed over ranks already (T x N per segment): a 2-rank run of
    3600 core-seconds is 1 core-hour; without it, the wall time counts once per rank."""
    from validation.campaigns.costs import core_hours

    assert core_hours({"cores": 2, "wall_time_s": 1800.0, "campaign": {"cpu_time_s": 3600.0}}) == 1.0
    assert core_hours({"cores": 2, "wall_time_s": 1800.0}) == 1.0
    assert core_hours({}) == 0.0


def test_the_report_puts_the_chute_pairs_in_a_table_of_their_own():
    from validation.scoring.report import convergence_lines

    chute = {"name": "half", "knob": "chute dt", "value": "5e-05", "reference": "twin (0.0001, base b)",
             "I": 0.25, "d_I": 0.005, "d_I_err": 0.02, "phi": 0.57, "d_phi": -0.002, "d_phi_err": 0.006,
             "u_surface": 3.6, "d_u_surface": 0.01, "d_u_surface_err": 0.02, "core_h": 1.0, "converged": True}
    lines = convergence_lines([chute])
    header = [l for l in lines if l.startswith("| case | knob | value | against |")]
    assert header and any(l.startswith("| half | chute dt | 5e-05 |") and "+0.010 ± 0.020" in l for l in lines)
