"""Fixtures shared by the test files (pytest finds this file; tests/support holds the
code that builds their inputs)."""
import pytest

pytest_plugins = ("support.cpu_time",)   # opt-in: pytest --cpu-time=FILE (tests/support/cpu_time.py)


@pytest.fixture(scope="session")
def model_made_runs(tmp_path_factory):
    """A folder of run directories made by the paper's non-local model (support.synthetic:
    chute profiles, hstop brackets, plate shear and simple-shear points), written once per
    session: solving them takes tens of seconds. Read it; a test that changes run
    directories copies them first."""
    from rheo_model import SelfActivated
    from support.synthetic import write_model_made_runs

    return write_model_made_runs(tmp_path_factory.mktemp("model_made_runs"), SelfActivated())
