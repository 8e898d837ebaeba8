"""The split-bottom family (validation.scoring.families.split_bottom) on synthetic DEM
fields: the NGF model's own field (which NGF must pass and the local law, whose zone is
about 3 times narrower at H = 4 d, must fail), error-function fields of a known W(H) ∝
H^(2/3) (the exponent metric must recover 2/3), the self-activated model's "not defined",
and `rheo validate --runs` on a run folder holding one split-bottom run."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.special import erf

from rheo_model import LocalMuI, SelfActivated, SplitBottomCell
from rheo_model.ngf import NGF
from validation.campaigns.dem_case import DemCase
from validation.scoring.families import FAMILIES
from validation.scoring.families.split_bottom import model_field, split_bottom_test

ROOT = Path(__file__).resolve().parents[1]
LY, V, BIN = 28.0, 0.04, 0.5
U_ERR = 0.01 * V / 2   # 1 % of V/2 per bin: the pilot's block errors are of this order
W_ERR = 0.1            # d, the synthetic W errors (the pilot's fit error is 0.07 d)


def synthetic_field(h, velocity, widths, v=V):
    """A field.json dict on 0.5 d bins: u = velocity(y', z) with U_ERR, W(z) = widths(z)."""
    y = np.arange(-LY / 4 + BIN / 2, LY / 4, BIN)
    z = np.arange(BIN / 2, h, BIN)
    yy, zz = np.meshgrid(y, z, indexing="ij")
    w_z = widths(z)
    return {"y": y.tolist(), "z": z.tolist(), "u": velocity(yy, zz).tolist(),
            "u_err": np.full(yy.shape, U_ERR).tolist(), "W_surface": float(widths(np.array([h]))[0]),
            "W_surface_err": W_ERR, "W_surface_blocks_err": W_ERR / 2, "W_z": w_z.tolist(),
            "W_z_err": np.full(z.shape, W_ERR).tolist(), "h": h, "z_surface": h, "v": v, "ly": LY, "lx": 8.0, "bin": BIN}


def case_of(name, field):
    provenance = {"deck": "split_bottom", "status": "finished", "steady": {"reached": True, "from_step": 0},
                  "geometry": {"h": field["h"], "ly": LY, "lx": 8.0, "v": field["v"]},
                  "parameters": {"h": field["h"], "v": field["v"]}}
    return DemCase(name, provenance, None, {"step": [0, 100]}, None, None, field)


def ngf_field(h, v=V):
    """NGF's own solution as a DEM field: u at the bin centres, its W(z)."""
    model = model_field(SplitBottomCell(h, LY, v, 1.0), NGF())
    return synthetic_field(h, lambda y, z: model.velocity_at(y + LY / 4, z),
                           lambda z: np.interp(z, model.profile.heights, model.profile.widths), v)


def erf_field(h, prefactor=0.8):
    """u = (V/2) erf(y'/W), W = prefactor H^(2/3) at every height."""
    w = prefactor * h ** (2 / 3)
    return synthetic_field(h, lambda y, z: V / 2 * erf(y / w), lambda z: np.full(np.shape(z), w))


def by_name(metrics):
    return {(m.subject, m.quantity, m.law): m for m in metrics}


def test_the_family_is_registered_by_its_definition():
    family = FAMILIES["split_bottom"]
    assert family.title == "split-bottom shear zones" and family.headline == ("W_surface", "W")


def test_ngf_passes_on_its_own_field_and_the_local_law_fails():
    metrics, data = split_bottom_test([case_of("sb_h4", ngf_field(4.0))],
                                      {"ngf": NGF(), "local": LocalMuI(), "nonlocal": SelfActivated()})
    m = by_name(metrics)
    for quantity in ("W_surface", "W_z_chi2", "field_chi2"):
        assert m["sb_h4", quantity, "ngf"].passed, m["sb_h4", quantity, "ngf"]
        assert not m["sb_h4", quantity, "local"].passed, m["sb_h4", quantity, "local"]
    # the local law's zone is far narrower than NGF's (~0.7 d against ~2 d at H = 4 d)
    assert m["sb_h4", "W_surface", "local"].model < 0.5 * m["sb_h4", "W_surface", "ngf"].dem
    # the self-activated model: every metric recorded, model None, the reason given
    undefined = [x for x in metrics if x.law == "nonlocal"]
    assert len(undefined) == 3
    assert all(x.model is None and not x.passed and x.missing.startswith("not defined for this geometry: ")
               and "eq. 3.8" in x.missing for x in undefined)
    assert data["cases"][0]["models"]["nonlocal"]["missing"].startswith("not defined")
    captions = FAMILIES["split_bottom"].captions(data)["Split-bottom shear zones"]
    assert any(line.startswith("- nonlocal: not drawn, not defined") for line in captions)
    assert FAMILIES["split_bottom"].phrase([x.to_dict() for x in metrics if x.law == "ngf"]).startswith("W model/DEM 1.0")


def test_the_exponent_of_w_of_h_is_recovered_from_three_depths(tmp_path):
    cases = [case_of(f"sb_h{h:g}", erf_field(h)) for h in (2.0, 3.0, 4.0)]
    metrics, data = split_bottom_test(cases, {"ngf": NGF(), "nonlocal": SelfActivated()})
    exponent = by_name(metrics)
    dem = exponent["v_0.04", "W_exponent", "ngf"]
    # the synthetic W is exactly 0.8 H^(2/3): the least-squares slope is 2/3 to round-off
    assert dem.dem == pytest.approx(2 / 3, abs=1e-9) and dem.dem_err > 0
    # NGF's own exponent, from its W at the three depths, is positive and below 1 (a zone
    # that widens with H, slower than H itself)
    assert 0 < dem.model < 1
    undefined = exponent["v_0.04", "W_exponent", "nonlocal"]
    assert undefined.model is None and undefined.missing.startswith("not defined for this geometry")
    figures = FAMILIES["split_bottom"].figure(json.loads(json.dumps(data)), tmp_path, _drawing())
    assert all(Path(p).stat().st_size > 10_000 for p in figures.values())


def test_two_seeds_at_one_depth_are_one_ensemble_with_their_spread():
    """Seeds 2 and 3 at H = 4 d whose surface widths differ by 5 % (one W_ERR): one ensemble,
    one W metric on the mean with an error no smaller than the block errors' standard error
    of the mean (the seeds' spread adds to it, validation.scoring.realizations.combine), one
    point of W(H) at H = 4 beside the single-seed depths 2 and 3: the exponent still comes
    from three depths, between the two seeds' exponents."""
    def seeded(field, seed):
        case = case_of(f"sb_h{field['h']:g}" + (f"_s{seed}" if seed else ""), field)
        if seed:
            case.provenance["parameters"]["seed"] = seed
        return case

    cases = [seeded(erf_field(2.0), None), seeded(erf_field(3.0), None),
             seeded(erf_field(4.0, 0.8), 2), seeded(erf_field(4.0, 0.84), 3)]
    metrics, data = split_bottom_test(cases, {"ngf": NGF()})
    rows = {row["case"]: row for row in data["cases"]}
    assert set(rows) == {"sb_h2", "sb_h3", "sb_h4"} and rows["sb_h4"]["cases"] == ["sb_h4_s2", "sb_h4_s3"]
    width = by_name(metrics)["sb_h4", "W_surface", "ngf"]
    assert width.dem == pytest.approx(0.82 * 4 ** (2 / 3)) and width.n_realizations == 2
    assert width.dem_err >= W_ERR / np.sqrt(2) and "over 2 realizations" in width.reason
    assert width.spread_source == "measured on this ensemble (2 realizations)"
    assert rows["sb_h2"]["n_realizations"] == 1
    exponent = by_name(metrics)["v_0.04", "W_exponent", "ngf"].dem
    low, high = (np.polyfit(np.log([2, 3, 4]), np.log([0.8 * 2 ** (2 / 3), 0.8 * 3 ** (2 / 3), f * 4 ** (2 / 3)]), 1)[0]
                 for f in (0.8, 0.84))
    assert low < exponent < high


def test_the_rate_check_separates_a_rate_independent_zone_from_the_local_law():
    """H = 4 d at V and 2V, each NGF's own field: the DEM ratio W(2V)/W(V) is NGF's (1.01),
    which NGF passes; the regularised local law's zone widens as V^(1/3) (ratio 1.24, the
    rate dependence its W comes from), beyond 2 sigma of the ratio (0.07 from W_ERR on each W):
    it fails. Two speeds are two ensembles, never one."""
    cases = [case_of("sb_h4", ngf_field(4.0)), case_of("sb_h4_fast", ngf_field(4.0, 2 * V))]
    metrics, data = split_bottom_test(cases, {"ngf": NGF(), "local": LocalMuI(), "nonlocal": SelfActivated()})
    assert len(data["cases"]) == 2
    m = by_name(metrics)
    subject = f"h4_v{2 * V:g}_over_v{V:g}"
    ngf, local = m[subject, "W_rate_ratio", "ngf"], m[subject, "W_rate_ratio", "local"]
    assert ngf.dem == pytest.approx(ngf.model, rel=1e-3) and ngf.passed
    assert local.model == pytest.approx(1.24, abs=0.03) and not local.passed
    assert ngf.dem_err == pytest.approx(ngf.dem * np.hypot(W_ERR / 2.0, W_ERR / 2.0), rel=0.05)
    undefined = m[subject, "W_rate_ratio", "nonlocal"]
    assert undefined.model is None and undefined.missing.startswith("not defined for this geometry")


def _drawing():
    from validation.scoring.families import Drawing

    return Drawing(["ngf", "nonlocal"], "paper")


def test_rheo_validate_scores_every_law_on_a_split_bottom_run(tmp_path):
    from rheo_model.law import LAWS

    runs = tmp_path / "runs"
    run = runs / "split_h4_v0.04"
    run.mkdir(parents=True)
    field = erf_field(4.0)
    case = case_of(run.name, field)
    (run / "provenance.json").write_text(json.dumps(case.provenance))
    (run / "field.json").write_text(json.dumps(field))
    (run / "thermo.csv").write_text("step,ke\n0,1.0\n100,1.0\n")
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "rheo_cli.main", "validate", "--runs", str(runs), "--out", str(out),
                           "--no-model-figures", "--json"], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT)}, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    mine = [m for m in json.loads((out / "results.json").read_text())["metrics"] if m["family"] == "split_bottom"]
    assert {m["law"] for m in mine} == set(LAWS)
    assert all(len([m for m in mine if m["law"] == law]) == 3 for law in LAWS)
    nonlocal_ = [m for m in mine if m["law"] == "nonlocal"]
    assert all(m["model"] is None and m["missing"].startswith("not defined") for m in nonlocal_)
    assert "split_bottom.png" in (out / "report.md").read_text()
