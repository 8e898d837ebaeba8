"""Every processed number that can be recomputed from the committed files is (issue 33,
item 4): the simple shears' bulk values from their thermo.csv (exactly: they were computed
from it), the chutes' steady-window KE drift recorded in provenance from the thinned
series, and the plane-shear profiles' origin (the plate's mean height) from the plate_z
column. The depth profiles themselves come from dumps, which are not committed."""
import json

import numpy as np
import pytest

from dem_inputs.engine import rundir
from dem_inputs.geometries import geometry_of
from validation.campaigns.dataset import DATA_DIR
from validation.dataset.recompute import THERMO_BULK, bulk_from_thermo, steady_drift_from_thermo

BULK = sorted(p.parent.name for p in DATA_DIR.glob("*/bulk.json"))
STEADY_CHUTES = sorted(p.parent.name for p in DATA_DIR.glob("*/provenance.json")
                       if json.loads(p.read_text())["steady"]["reached"]
                       and geometry_of(json.loads(p.read_text())["deck"]).angle)
PLATES = sorted(p.parent.name for p in DATA_DIR.glob("*/profile.json")
                if geometry_of(json.loads((p.parent / "provenance.json").read_text())["deck"]).origin_series)


@pytest.mark.parametrize("case", BULK)
def test_bulk_values_recompute_from_the_committed_thermo(case):
    """To 1e-12 relative (float summation order; the numbers are the same computation on
    the same rows)."""
    stored = json.loads((DATA_DIR / case / "bulk.json").read_text())
    again = bulk_from_thermo(DATA_DIR / case)
    for key in THERMO_BULK:
        np.testing.assert_allclose(again[key], stored[key], rtol=1e-12, atol=0, err_msg=f"{case} {key}")


@pytest.mark.parametrize("case", STEADY_CHUTES)
def test_chute_ke_drift_recomputes_from_the_thinned_series(case):
    """The runner judged the KE on every row (100 steps); thermo.csv keeps every 1000th.
    Chute KE decorrelates over 2-6 sqrt(d/g) (monitor.STEADY_WINDOW), 20-60 times the 0.1
    of a thinned row, so the block means, and the drift through them, must agree to a
    small fraction of the drift's error: 0.1 sigma (measured: at most 0.02)."""
    steady = json.loads((DATA_DIR / case / "provenance.json").read_text())["steady"]
    again = steady_drift_from_thermo(DATA_DIR / case)
    assert abs(again["ke_drift"] - steady["ke_drift"]) <= 0.1 * steady["ke_drift_err"]
    assert again["ke_drift_err"] == pytest.approx(steady["ke_drift_err"], rel=0.1)


@pytest.mark.parametrize("case", PLATES)
def test_plate_profile_origin_is_the_plates_mean_height(case):
    """profile.json's z_ref (depth 0: the plate's bottom-row centres) against the mean of
    the thinned plate_z over the profile's steps: within 0.01 d (2 % of a 0.5 d bin; the
    plate rises and falls by ~0.02 d rms as it shears, measured difference at most 0.009)."""
    profile = json.loads((DATA_DIR / case / "profile.json").read_text())
    rows = rundir.read_thermo(DATA_DIR / case / "thermo.csv")
    window = (rows["step"] >= profile["steps"][0]) & (rows["step"] <= profile["steps"][1])
    assert abs(rows["plate_z"][window].mean() - profile["z_ref"]) <= 0.01
