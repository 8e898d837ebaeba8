"""A DEM geometry is one descriptor (dem_inputs.geometries) plus its deck: defining the
class registers it, and its name reaches the command line, the input checks and the case
table with no other file changed."""
import sys
import textwrap

import pytest

from dem_inputs import decks
from dem_inputs.engine.checks import check
from dem_inputs.geometries import GEOMETRIES, Geometry, geometry_of
from dem_inputs.geometries.base import require
from dem_inputs.engine.errors import BadInput
from rheo_cli.main import main
from validation.campaigns import cases

# Every variable the shared checks (dem_inputs.engine.checks.check) read, plus the toy's own.
TOY_DECK = """\
variable width         index 8.0           # the toy's own variable, d
variable phi           index 0.6
variable poly          index 0.2
variable contact       index hooke
variable damping       index mass_velocity
variable kn            index 200000.0
variable kt_kn         index 0.285714285714
variable gamman        index 50.0
variable gammat_gamman index 0.5
variable mu            index 0.5
variable dt            index 0.0001
variable seed          index 12345
variable steps         index 1000
variable thermo_every  index 100
variable profile_every index 1000
variable profile_sample index 100
variable restart_every index 1000
"""


@pytest.fixture
def toy(tmp_path):
    """A toy geometry, a 'split-bottom' stand-in, with its deck in a temporary folder."""
    deck_path = tmp_path / "in.toy_cell"
    deck_path.write_text(TOY_DECK)

    class ToyCell(Geometry):
        deck, deck_file = "toy_cell", str(deck_path)
        cli_name, kind, queue = "toy-cell", "toy", "toys"

        def check(self, p):
            require(p["width"] >= 4, "width", p["width"], "width >= 4 d (the toy's own check)")

    yield GEOMETRIES["toy_cell"]
    del GEOMETRIES["toy_cell"]


def test_defining_the_class_registers_it(toy):
    assert geometry_of("toy_cell") is toy and list(GEOMETRIES)[:3] == ["chute", "shear_gravity", "simple_shear"]
    assert decks.deck_path("toy_cell").name == "in.toy_cell"
    assert decks.defaults("toy_cell")["width"] == "8.0"


def test_its_checks_run_beside_the_shared_ones(toy):
    p = decks.defaults("toy_cell")
    assert check("toy_cell", p)["width"] == 8.0
    with pytest.raises(ValueError, match=r"width = 2.0 is outside the allowed range: width >= 4 d"):
        check("toy_cell", {**p, "width": 2})
    with pytest.raises(ValueError, match=r"dt = -1.0 is outside the allowed range"):   # a shared check
        check("toy_cell", {**p, "dt": -1})


def test_its_name_reaches_the_command_line(toy, tmp_path, capsys):
    # `rheo dem run toy-cell`: its variables are known to --set, and its check refuses before
    # LAMMPS is looked for (exit 2, one line)
    assert main(["dem", "run", "toy-cell", "--set", "width=2", "--out", str(tmp_path / "run")]) == 2
    assert capsys.readouterr().err.strip() == (
        "rheo: error: width = 2.0 is outside the allowed range: width >= 4 d (the toy's own check)")
    assert main(["dem", "run", "toy-cell", "--set", "height=2", "--out", str(tmp_path / "run")]) == 2
    assert "toy-cell has no variable height" in capsys.readouterr().err


def test_its_kind_and_queue_reach_the_case_table(toy, tmp_path, capsys):
    table = tmp_path / "toys.toml"
    table.write_text(textwrap.dedent("""\
        [[case]]
        kind = "toy"
        name = "toy_w{width}"
        purpose = "a toy case"
        overrides = {width = 6.0}

        [[case]]
        kind = "chute"
        theta = 22
        h = 10
        steps = 1000
        purpose = "not a toy"
        """).replace("{width}", "6"))
    table_cases = cases.load(table)
    assert [c["deck"] for c in table_cases] == ["toy_cell", "chute"]
    assert [c["name"] for c in cases.select(table_cases, "toys")] == ["toy_w6"]
    assert main(["dem", "campaign", "--cases", str(table), "--queue", "toys", "--list"]) == 0
    listed = capsys.readouterr().out
    assert "toy_w6" in listed and "chute" not in listed


TOY_MODULE = '''\
"""A toy geometry with its own case kind: a module of dem_inputs.geometries, nothing else."""
import math

from rheo_model.parameters import Parameter
from dem_inputs.geometries.base import Geometry
from dem_inputs.geometries.derivations import DEFAULT_SEED, realization


class ToyRing(Geometry):
    deck, deck_file = "toy_ring", {deck_file!r}
    cli_name, kind, queue = "toy-ring", "ring", "rings"
    case_numbers = (Parameter("width", "d", low=0.0, high=math.inf),)

    def case(self, width, purpose, seed=DEFAULT_SEED):
        tag, seeded = realization(seed)
        return {{"name": f"ring_w{{width:g}}{{tag}}", "deck": self.deck, "purpose": purpose,
                 "steady_window": 10.0 * width, "overrides": {{"width": width, **seeded}}}}
'''


@pytest.fixture
def toy_module(tmp_path, monkeypatch):
    """A toy geometry module in a folder put on dem_inputs.geometries' path, imported by
    the package's own discovery (geometries.import_all)."""
    from dem_inputs import geometries

    (tmp_path / "in.toy_ring").write_text(TOY_DECK)
    (tmp_path / "toy_ring.py").write_text(TOY_MODULE.format(deck_file=str(tmp_path / "in.toy_ring")))
    monkeypatch.setattr(geometries, "__path__", [*geometries.__path__, str(tmp_path)])
    geometries.import_all()
    yield GEOMETRIES["toy_ring"]
    del GEOMETRIES["toy_ring"], sys.modules["dem_inputs.geometries.toy_ring"]


def test_a_new_module_is_discovered_and_owns_its_case_kind(toy_module, tmp_path):
    assert list(GEOMETRIES)[:4] == ["chute", "shear_gravity", "simple_shear", "split_bottom"]
    assert cases.kinds()["ring"] == toy_module.case and list(cases.kinds())[-1] == "deck"
    table = tmp_path / "rings.toml"
    table.write_text('[[case]]\nkind = "ring"\nwidth = [6, 7.5]\nseed = 2\npurpose = "ring {width}"\n')
    assert [(c["name"], c["steady_window"], c["overrides"]) for c in cases.load(table)] == [
        ("ring_w6_s2", 60.0, {"width": 6, "seed": 2}), ("ring_w7.5_s2", 75.0, {"width": 7.5, "seed": 2})]
    table.write_text('[[case]]\nkind = "ring"\nwidth = -1\npurpose = "p"\n')
    with pytest.raises(BadInput, match=r"case 1: width = -1 is outside the allowed range: a finite number > 0 d$"):
        cases.load(table)


def test_the_split_bottom_descriptor_owns_its_case_kind():
    split = geometry_of("split_bottom")
    assert cases.kinds()["split_bottom"] == split.case and "split_bottom" not in cases.KINDS
    assert {"v", "lx", "ly"} <= {p.name for p in cases.numbers()} and not {"v", "lx", "ly"} & {
        p.name for p in cases.NUMBERS}



def test_every_descriptor_names_the_model_geometry_that_solves_its_flow():
    import rheo_model
    from rheo_model import geometries as model_geometries

    assert all(g.model is getattr(rheo_model, g.model.__name__) and g.model.__name__ in model_geometries.__all__
               for g in GEOMETRIES.values())


def test_every_deck_writes_the_thermo_columns_its_descriptor_declares():
    """The descriptor's thermo_columns (from which the dataset's thermo schema is made) are
    the deck's own `fix print ... title` columns, in order: read from the deck file itself,
    so that a column added to a deck without its descriptor (or the reverse) fails here."""
    import re

    from dem_inputs.decks import deck_path

    for name, geometry in GEOMETRIES.items():
        text = deck_path(name).read_text()
        titles = re.findall(r"title\s+([\w,]+)", text)
        assert len(titles) == 1, f"{name}: one thermo title line expected, found {titles}"
        assert titles[0].split(",") == [c.name for c in geometry.thermo_columns], name


def test_thermo_schemas_are_made_from_the_descriptors(tmp_path, monkeypatch):
    """The committed thermo schemas are exactly what the descriptors make (nothing to write
    into a copy of them), and a new geometry's schema is written without a file by hand:
    a toy descriptor registered in a test gets thermo.<deck>.schema.json with its columns."""
    import json
    import shutil

    import dem_inputs.geometries.base as base
    from dem_inputs.geometries.base import BASE_FORCES, THERMO_COMMON, Column
    from validation.dataset import schemas

    copy = tmp_path / "schemas"
    shutil.copytree(schemas.PROJECT_SCHEMAS, copy)
    assert schemas.write_thermo_schemas(copy) == []
    registry = dict(GEOMETRIES)   # the toy registers here only
    monkeypatch.setattr(base, "GEOMETRIES", registry)
    monkeypatch.setattr(schemas, "GEOMETRIES", registry)

    class Toy(Geometry):
        deck, deck_file = "toy_cell", "in.toy_cell"
        thermo_columns = THERMO_COMMON + BASE_FORCES + (Column("toy_vx", "a toy speed, sqrt(g d)"),)

    assert schemas.write_thermo_schemas(copy) == ["thermo.toy_cell.schema.json"]
    made = json.loads((copy / "thermo.toy_cell.schema.json").read_text())
    assert [f["name"] for f in made["fields"]][-2:] == ["base_fz", "toy_vx"]
    assert made["fields"][0] == {"name": "step", "type": "integer", "description": "LAMMPS timestep"}
