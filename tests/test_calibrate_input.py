"""`rheo calibrate` on bad or thin input: one line naming the file and the field, too few
points refused, parameters at their search bounds flagged, readable text output."""
import json

import numpy as np
import pytest

from rheo_cli.main import main
from rheo_model import SelfActivated
from support.synthetic import model_provenance

LAW = SelfActivated()


def simple_case(folder, I, **change):
    folder.mkdir(parents=True)
    provenance = model_provenance("simple_shear", "finished", {})
    provenance["parameters"].update(p0=17.45, inertial_number=I)
    (folder / "provenance.json").write_text(json.dumps(provenance))
    bulk = {"I": I, "I_err": 0.01 * I, "mu": float(LAW.friction(I)), "mu_err": 0.003, "phi": 0.59,
            "phi_err": 0.001, "pressure": 17.45, **change}
    (folder / "bulk.json").write_text(change.pop("raw", None) or json.dumps(bulk))
    return str(folder)


def ladder(tmp_path, n=6, bad=None):
    return [simple_case(tmp_path / f"s{k}", float(I), **(bad if k == 2 and bad else {}))
            for k, I in enumerate(np.geomspace(1e-3, 0.5, n))]


@pytest.mark.parametrize("bad, words", [
    ({"mu_err": -1}, "mu_err = -1 is outside the allowed range"),
    ({"mu": float("nan")}, "mu = nan is outside the allowed range"),
    ({"phi_err": "0.1"}, "phi_err = '0.1' is outside the allowed range"),
])
def test_a_bad_bulk_value_is_refused_with_its_file_and_field(tmp_path, capsys, bad, words):
    assert main(["calibrate", *ladder(tmp_path, bad=bad)]) == 2
    err = capsys.readouterr().err
    assert words in err and "s2/bulk.json" in err and err.count("\n") == 1


def test_a_bulk_file_without_its_fields_says_which_are_missing(tmp_path, capsys):
    # bulk.json = {}: "no I, I_err, ...", not "I = None is outside the allowed range"
    runs = ladder(tmp_path)
    (tmp_path / "s3" / "bulk.json").write_text("{}")
    assert main(["calibrate", *runs]) == 2
    err = capsys.readouterr().err
    assert "s3/bulk.json: no I, I_err, mu, mu_err, phi, phi_err (a calibration point needs" in err, err
    assert "None" not in err and err.count("\n") == 1


def test_a_bulk_file_that_is_not_json_is_named(tmp_path, capsys):
    runs = ladder(tmp_path)
    (tmp_path / "s3" / "bulk.json").write_text("{not json")
    assert main(["calibrate", *runs]) == 2
    assert "s3/bulk.json: not a JSON bulk file" in capsys.readouterr().err


def test_fewer_points_than_a_fit_needs_are_refused(tmp_path, capsys):
    # the self-activated and local laws fit 3 parameters: 3 points leave no degree of freedom
    assert main(["calibrate", *ladder(tmp_path, n=3)]) == 2
    assert "3 run(s) to calibrate on: at least 4 are needed" in capsys.readouterr().err


def test_parameters_at_a_search_bound_are_flagged_and_the_text_is_readable(tmp_path, capsys):
    # four points on a nearly flat mu(I) over a narrow range cannot pin mu2 and I0
    runs = [simple_case(tmp_path / f"f{k}", I) for k, I in enumerate((0.01, 0.012, 0.014, 0.016))]
    assert main(["calibrate", *runs]) == 0
    out = capsys.readouterr().out
    assert out.startswith("calibrated on 4 point(s), I = 0.01-0.016")
    assert "{" not in out                                      # no raw Python dicts
    assert "nonlocal: mu2 = " in out and "chi2/dof = " in out
    result = json.loads((main(["calibrate", *runs, "--json"]), capsys.readouterr().out)[1])
    loose = [law for law, fit in result["laws"].items() if not fit["constrained"]]
    assert loose                                                # some law is not pinned here
    for law in loose:                                           # and each such law is flagged
        assert any(f.startswith(f"{law}: ") for f in result["flags"]), (law, result["flags"])
