"""Long LAMMPS runs, on demand (`pytest -m dem_long`, ~0.1 core-hour): a committed
ladder point reproduced from scratch with the campaign's own case, so that a change of the
deck, the runner or the processing that moves the material's mu(I) is caught."""
import json

import pytest

from validation.campaigns import cases, dataset, jobs

pytestmark = pytest.mark.dem_long

MU_REPRODUCED = 0.005
"""The convergence study's tolerance (validation.campaigns.convergence.MU_CONVERGED): another
run of the same case differs by its noise, within this plus 2 sigma."""


def test_the_ladder_point_at_i_0_19_is_reproduced(tmp_path):
    (case,) = cases.select(cases.project_cases(), "simple", ["simple_p17.45_I0.19"])
    record = jobs.run_case(case, tmp_path / "runs", progress=None)
    assert record["status"] == "finished", record.get("message")
    jobs.process(case, tmp_path / "runs", tmp_path / "data", [case])
    new = json.loads((tmp_path / "data" / case["name"] / "bulk.json").read_text())
    committed = json.loads((dataset.DATA_DIR / case["name"] / "bulk.json").read_text())
    sigma = (new["mu_err"] ** 2 + committed["mu_err"] ** 2) ** 0.5
    assert abs(new["mu"] - committed["mu"]) <= MU_REPRODUCED + 2 * sigma, (new["mu"], committed["mu"])
    assert new["pressure_reached"]
