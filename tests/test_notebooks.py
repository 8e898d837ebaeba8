"""The validation notebooks run headless, top to bottom, without a cell error.

Each notebook in validation/notebooks/ is executed (nbclient, kernel "python3", working
directory the notebooks folder) from a temporary copy, on three datasets:

- the committed reference data (whatever validation/data/dem/ holds right now);
- an empty runs folder, injected into the cell tagged "parameters" (RUNS = ...): the
  notebooks must say the data is missing and still run their model-only part;
- a folder of model-made runs (the non-local model's own steady states, written in the
  run-directory form load_cases(runs=...) reads), so that the DEM branches of every
  notebook — calibration, metrics, DEM curves — run even while the committed dataset is
  still being produced.
"""
import shutil
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

NOTEBOOKS = Path(__file__).resolve().parents[1] / "validation" / "notebooks"
NAMES = tuple(sorted(path.stem for path in NOTEBOOKS.glob("*.ipynb")))
"""Every notebook of the folder: a new one is run with no edit here."""
ON_MODEL_MADE_RUNS = {
    "concave_profile": ("within tolerance",),  # the metrics table was printed
    "shear_band": ("within tolerance",),
    "uncertainty": ("computed here over 2000 draws", "verdicts are decided"),  # RUNS given: computed here
    "split_bottom": ("The split-bottom DEM is missing",),  # the model-made runs hold no split-bottom case
}
"""What a notebook prints on the model-made runs beyond every notebook's lines (none for a
notebook not named)."""
CELL_TIMEOUT = 300  # s per cell; the whole notebook takes seconds on the current data

def _kernel_available():
    try:
        from jupyter_client.kernelspec import KernelSpecManager, NoSuchKernel

        KernelSpecManager().get_kernel_spec("python3")
        return True
    except (ImportError, NoSuchKernel):
        return False


pytestmark = pytest.mark.skipif(not _kernel_available(), reason="no 'python3' Jupyter kernel spec")


def execute(tmp_path, name, runs=None):
    """Execute a temporary copy of notebook ``name``, RUNS injected when given; returns
    the executed notebook (also written next to the copy for inspection)."""
    copy = tmp_path / f"{name}.ipynb"
    shutil.copy(NOTEBOOKS / f"{name}.ipynb", copy)
    nb = nbformat.read(copy, as_version=4)
    if runs is not None:
        parameters = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
        assert len(parameters) == 1, f"{name}: needs exactly one cell tagged 'parameters'"
        parameters[0].source += f"\nRUNS = {str(runs)!r}  # injected by the test"
    client = nbclient.NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                                     resources={"metadata": {"path": str(NOTEBOOKS)}})
    try:
        client.execute()
    finally:
        nbformat.write(nb, tmp_path / f"{name}.executed.ipynb")
    return nb


def text_of(nb):
    return "\n".join(out.get("text", "") for cell in nb.cells if cell.cell_type == "code"
                     for out in cell.get("outputs", []) if out.get("output_type") == "stream")


def figures_in(nb):
    return sum("image/png" in out.get("data", {}) for cell in nb.cells if cell.cell_type == "code"
               for out in cell.get("outputs", []))


def test_notebooks_are_committed_clean():
    assert set(ON_MODEL_MADE_RUNS) <= set(NAMES)  # no expectation left behind by a renamed notebook
    for name in NAMES:
        nb = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
        nbformat.validate(nb)
        assert nb.metadata.kernelspec["name"] == "python3"
        code = [c for c in nb.cells if c.cell_type == "code"]
        assert all(not c.outputs and c.execution_count is None for c in code), f"{name}: outputs committed"
        assert [c for c in code if "parameters" in c.metadata.get("tags", [])], name


@pytest.mark.parametrize("name", NAMES)
def test_notebook_runs_on_the_committed_data(tmp_path, name):
    nb = execute(tmp_path, name)
    assert figures_in(nb) >= 1


@pytest.mark.parametrize("name", NAMES)
def test_notebook_runs_without_any_data(tmp_path, name):
    empty = tmp_path / "empty_runs"
    empty.mkdir()
    nb = execute(tmp_path, name, runs=empty)
    text = text_of(nb)
    assert "0 DEM case(s)" in text and "No DEM data" in text
    assert "NOT calibrated" in text
    assert figures_in(nb) >= 1  # the model-only part still draws


# ----------------------------------------------------------------- model-made run folder (conftest.py)

@pytest.mark.parametrize("name", NAMES)
def test_notebook_runs_on_model_made_runs(tmp_path, name, model_made_runs):
    nb = execute(tmp_path, name, runs=model_made_runs)
    text = text_of(nb)
    assert "36 DEM case(s)" in text  # 6 chutes, 20 arrest trials, 2 plate cases, 8 simple-shear points
    assert "calibrated on the DEM material (" in text
    assert [line for line in ON_MODEL_MADE_RUNS.get(name, ()) if line not in text] == []
    assert figures_in(nb) >= 1
