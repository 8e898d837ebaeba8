"""The measurement registry (validation.post.MEASUREMENTS, issue 31's count of the cost of
the split-bottom field): a kind registered by defining its class, here a toy one in this
file, is read into the cases (dataset.load_case, the pipeline's run directories), the
dataset's index and tidy table, its schemas, the dump messages, `rheo dem run`'s writer and
its own `rheo dem` command, with no edit to any of them."""
import json
import shutil

import pytest

from dem_inputs.geometries import GEOMETRIES
from rheo_cli.main import main
from validation.campaigns import dataset
from validation.dataset import export, schemas
from validation.post import MEASUREMENTS, Command, Measurement, Option
from validation.post.dumps import find_dump
from validation.scoring.pipeline import load_cases

CONTENT = {"n_frames": 7, "z": [0.5, 1.5], "u": [2.0, 4.0], "u_err": [0.1, 0.2]}
"""The toy kind's file: a velocity u (sqrt(g d)) at heights z (d), over 7 frames."""
TOY_SCHEMA = {"$schema": "https://json-schema.org/draft/2020-12/schema", "$id": "toy.schema.json",
              "type": "object", "required": ["n_frames", "u"]}


@pytest.fixture
def toy(monkeypatch):
    """A kind "toy" (toy.json, read by `rheo dem toy`), registered for one test."""
    monkeypatch.setitem(MEASUREMENTS, "toy", None)   # undone after the test: the registry as it was

    class Toy(Measurement):
        kind, file, schema = "toy", "toy.json", "toy.schema.json"
        reader, written_by_run, velocity = "toy", True, True
        quantities = ("toy_u",)
        command = Command(help="a toy", description="the toy's u, scaled",
                          options=(Option(("--scale",), dict(type=float, default=1.0, help="factor"),
                                          dict(low=0.0)),),
                          run=lambda args: {**CONTENT, "u": [args.scale * u for u in CONTENT["u"]]},
                          summary=lambda result: f"toy u = {result['u']}")

        def measure(self, run_dir, record, rows, tol):
            return CONTENT

        def summary(self, content):
            return f"u_max = {max(content['u']):g}"

        def rows(self, content):
            for z, u, e in zip(content["z"], content["u"], content["u_err"]):
                yield {"quantity": "toy_u", "coordinate": "height", "z": z, "value": u, "error": e,
                       "unit": "sqrt(g d)"}

    return MEASUREMENTS["toy"]


@pytest.fixture
def toy_case(tmp_path):
    """A processed case (a committed arrested chute's provenance and thermo) with a toy.json."""
    folder = tmp_path / "data" / "toy_case"
    shutil.copytree(dataset.DATA_DIR / "chute_std_t19_h3_u0.46", folder)
    (folder / "toy.json").write_text(json.dumps(CONTENT))
    return folder


def test_a_new_kind_is_read_into_the_cases_index_table_and_schemas(toy, toy_case):
    data = toy_case.parent
    case = dataset.load_case("toy_case", data)
    assert case.toy == CONTENT and case.measured["toy"] == CONTENT and case.profile is None
    assert [c.toy for c in load_cases(data)] == [CONTENT]   # a run directory's, too
    dataset.write_index(data, cases=[])
    row = next(line for line in (data / "README.md").read_text().splitlines() if line.startswith("| toy_case |"))
    assert row.split(" | ")[7:9] == ["7", "0.05"]   # frames; max u_err / max u
    rows = [r for r in export.case_rows(data, "toy_case") if r["quantity"] == "toy_u"]
    assert [(r["z"], r["value"], r["source"]) for r in rows] == [(0.5, 2.0, "toy_case/toy.json"),
                                                                 (1.5, 4.0, "toy_case/toy.json")]
    assert "toy_u" in export.table_schema()["description"]
    assert schemas.schema_name("toy_case/toy.json", lambda _: "chute") == "toy.schema.json"
    folder = data / "schemas"
    folder.mkdir()
    (folder / "toy.schema.json").write_text(json.dumps(TOY_SCHEMA))
    with pytest.raises(ValueError, match="toy.json does not validate against toy.schema.json"):
        schemas.check_case_files({"toy.json": json.dumps({"u": []})}, "chute", folder)


def test_a_new_kind_has_its_command_its_messages_and_the_runs_writer(toy, toy_case, tmp_path, capsys, monkeypatch):
    assert main(["dem", "toy", str(toy_case), "--scale", "2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["u"] == [4.0, 8.0]
    assert main(["dem", "toy", str(toy_case), "--scale", "-1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--scale = -1 is outside the allowed range" in err
    with pytest.raises(FileNotFoundError, match=r"\(toy.json, no dump\).*`rheo dem toy` reads a run directory"):
        find_dump(toy_case, "toy")
    from rheo_cli.dem_cmd import write_measurement

    monkeypatch.setattr(GEOMETRIES["chute"], "measurement", "toy")
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    shutil.copy(toy_case / "thermo.csv", run_dir)
    assert write_measurement({"deck": "chute", "run_dir": str(run_dir)}, 0.05) == 0
    assert json.loads((run_dir / "toy.json").read_text()) == CONTENT
    assert capsys.readouterr().err == f"toy: u_max = 4 -> {run_dir / 'toy.json'}\n"
