"""The DEM reference as a package (issue 33): the committed dataset verifies against its
datapackage.json and every file validates against its schema; a copy that a byte, a
deleted or stray file, or a broken field corrupts is refused by `rheo data verify` and
`rheo validate`, each file named; manifests bump the version by the stated rule; the
descriptor is a valid Frictionless Data Package (the `frictionless` package, an
implementation independent of ours)."""
import json
import shutil

import pytest

from rheo_cli.main import main
from validation.campaigns.dataset import DATA_DIR
from validation.dataset import package, schemas, verify

SMALL = ("simple_p17.45_I1", "shear_std_p20_u1", "hstop_t26_h1", "chute_std_t24_h2_u0.42")
"""One case of each kind with a short thermo series (a bulk, a plate profile, an arrest
trial, a chute): a package of them is built and corrupted in seconds."""


@pytest.fixture
def small_package(tmp_path):
    """A copy of SMALL's case folders and convergence.csv, packaged (rheo data manifest)."""
    folder = tmp_path / "data"
    folder.mkdir()
    for name in SMALL:
        shutil.copytree(DATA_DIR / name, folder / name)
    shutil.copyfile(DATA_DIR / "convergence.csv", folder / "convergence.csv")
    assert main(["data", "manifest", str(folder)]) == 0
    return folder


def run(capsys, *argv):
    """(exit status, stdout, stderr) of `rheo ARGV`."""
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_the_committed_dataset_verifies_and_has_a_version(capsys):
    status, out, err = run(capsys, "data", "verify", "--json")
    result = json.loads(out)
    assert (status, err, result["problems"]) == (0, "", [])
    assert verify._semver(result["version"]) and result["files"] == len(package.package_files(DATA_DIR))


def test_every_committed_file_validates_against_its_schema():
    """Every cell of every CSV and every JSON file (verify --full): what the campaign
    writes is what the schemas say."""
    assert verify.problems(DATA_DIR, full=True) == []


def test_the_schemas_are_valid_json_schemas_and_table_schemas():
    import frictionless
    import jsonschema

    for path in sorted(schemas.PROJECT_SCHEMAS.glob("*.json")):
        schema = json.loads(path.read_text())
        if "fields" in schema:   # a Table Schema
            assert list(frictionless.Schema.metadata_validate(schema)) == [], path.name
        else:
            jsonschema.Draft202012Validator.check_schema(schema)


def test_frictionless_accepts_the_descriptor_and_a_small_package(small_package):
    """The committed descriptor is valid Data Package metadata, and frictionless itself
    validates a packaged folder end to end: hashes, sizes, every CSV row against its
    Table Schema (the committed one's 150 thermo series take it minutes: that is what
    test_every_committed_file_validates_against_its_schema covers)."""
    import frictionless

    descriptor = json.loads((DATA_DIR / package.DESCRIPTOR).read_text())
    assert list(frictionless.Package.metadata_validate(descriptor)) == []
    report = frictionless.Package(str(small_package / package.DESCRIPTOR)).validate()
    assert report.valid, report.flatten(["resourcePath", "message"])[:5]


def flip_one_byte(path):
    data = bytearray(path.read_bytes())
    at = data.rindex(b"1")       # a digit of the last number: the file still parses
    data[at] = ord("2")
    path.write_bytes(bytes(data))


CORRUPTIONS = {
    "a flipped byte": (lambda f: flip_one_byte(f / "hstop_t26_h1" / "thermo.csv"),
                       "hstop_t26_h1/thermo.csv: changed"),
    "a deleted file": (lambda f: (f / "shear_std_p20_u1" / "profile.json").unlink(),
                       "shear_std_p20_u1/profile.json: missing"),
    "a stray file": (lambda f: (f / "simple_p17.45_I1" / "notes.txt").write_text("x"),
                     "simple_p17.45_I1/notes.txt: extra"),
    "a broken schema field": (lambda f: (f / "simple_p17.45_I1" / "bulk.json").write_text(json.dumps(
        {**json.loads((f / "simple_p17.45_I1" / "bulk.json").read_text()), "mu": "high"})),
        "simple_p17.45_I1/bulk.json: invalid (at mu: 'high' is not of type 'number')"),
}


@pytest.mark.parametrize("corruption", CORRUPTIONS)
def test_verify_names_each_corrupted_file(small_package, capsys, corruption):
    damage, named = CORRUPTIONS[corruption]
    assert run(capsys, "data", "verify", str(small_package))[0] == 0
    damage(small_package)
    status, out, err = run(capsys, "data", "verify", str(small_package))
    assert status == 2 and named in err, err
    assert err.count("\n") == len(verify.problems(small_package))  # one line per problem


def test_rheo_validate_refuses_a_corrupted_dataset_in_one_line(small_package, capsys, tmp_path):
    flip_one_byte(small_package / "hstop_t26_h1" / "thermo.csv")
    status, out, err = run(capsys, "validate", "--runs", str(small_package), "--out", str(tmp_path / "out"))
    assert status == 2 and err.count("\n") == 1 and "hstop_t26_h1/thermo.csv: changed" in err, err
    assert not (tmp_path / "out" / "results.json").exists()


def test_an_unpackaged_folder_is_said_to_be_unverified(small_package):
    (small_package / package.DESCRIPTOR).unlink()
    note = verify.check_before_scoring(small_package)
    assert "unverified" in note and "\n" not in note
    assert verify.check_before_scoring(DATA_DIR) is None


def test_manifest_bumps_the_version_by_the_rule(small_package, capsys, tmp_path, monkeypatch):
    """minor for an added case, patch for a changed file, major for a retired case and for
    a schema change; nothing changed, nothing written; each bump a CHANGELOG entry."""
    def manifest():
        status, out, _ = run(capsys, "data", "manifest", str(small_package), "--json")
        assert status == 0
        return json.loads(out)

    assert manifest()["level"] is None
    shutil.copytree(DATA_DIR / "hstop_t26_h1_s2", small_package / "hstop_t26_h1_s2")
    assert (manifest()["version"], manifest()["version"]) == ("1.1.0", "1.1.0")
    flip_one_byte(small_package / "hstop_t26_h1_s2" / "thermo.csv")
    assert manifest()["version"] == "1.1.1"
    shutil.rmtree(small_package / "hstop_t26_h1_s2")
    assert manifest()["version"] == "2.0.0"
    project = shutil.copytree(schemas.PROJECT_SCHEMAS, tmp_path / "project_schemas")  # the project's, edited
    monkeypatch.setattr(schemas, "PROJECT_SCHEMAS", project)
    (project / "bulk.schema.json").write_text((project / "bulk.schema.json").read_text().replace(
        '"homogeneous"', '"homogeneous_shear"', 1))
    assert manifest()["version"] == "3.0.0"
    log = (small_package / package.CHANGELOG).read_text()
    assert [line.split()[1] for line in log.splitlines() if line.startswith("## ")] == [
        "3.0.0", "2.0.0", "1.1.1", "1.1.0", "1.0.0"]
    assert "- Removed (2): hstop_t26_h1_s2 (provenance.json, thermo.csv)" in log
    assert "- Changed (1): schemas (bulk.schema.json)" in log


def test_manifest_refuses_an_invalid_file(small_package, capsys):
    bulk = small_package / "simple_p17.45_I1" / "bulk.json"
    bulk.write_text(json.dumps({**json.loads(bulk.read_text()), "n_blocks": 8.5}))
    status, _, err = run(capsys, "data", "manifest", str(small_package))
    assert status == 2 and "simple_p17.45_I1/bulk.json" in err and "n_blocks" in err


def _with_nan_friction(folder):
    """bulk.json with "mu": NaN, as Python's json.dumps writes it (no JSON reader reads it)."""
    bulk = folder / "simple_p17.45_I1" / "bulk.json"
    bulk.write_text(json.dumps({**json.loads(bulk.read_text()), "mu": float("nan")}))
    return bulk


def test_manifest_refuses_nan_naming_the_file_and_key(small_package, capsys):
    _with_nan_friction(small_package)
    status, out, err = run(capsys, "data", "manifest", str(small_package), "--json")
    assert status == 2 and out == "" and err.count("\n") == 1, err
    assert "simple_p17.45_I1/bulk.json: at mu: NaN is not a JSON number" in err


def test_verify_full_refuses_nan_in_a_manifested_file(small_package, capsys):
    # a file manifested before NaN was refused: its hash matches, --full still reads it
    bulk = _with_nan_friction(small_package)
    descriptor = json.loads((small_package / package.DESCRIPTOR).read_text())
    entry = next(r for r in descriptor["resources"] if r["path"] == "simple_p17.45_I1/bulk.json")
    entry.update(bytes=bulk.stat().st_size, hash=f"sha256:{package.sha256(bulk)}")
    (small_package / package.DESCRIPTOR).write_text(json.dumps(descriptor))
    assert run(capsys, "data", "verify", str(small_package))[0] == 0  # (hashes only)
    status, _, err = run(capsys, "data", "verify", str(small_package), "--full")
    assert status == 2 and "simple_p17.45_I1/bulk.json: invalid (at mu: NaN is not a JSON number" in err, err


def test_nan_is_allowed_only_where_the_dataset_writes_it():
    # an undefined steady-state drift is NaN by design (monitor.drift, UNDEFINED_NUMBERS);
    # any other non-finite number of provenance.json is refused, as bulk.json's mu is
    record = json.loads((DATA_DIR / "simple_p17.45_I1" / "provenance.json").read_text())
    record["steady"].update(drift=[float("nan")], ke_drift=float("inf"), ke_drift_err=float("nan"))

    def problems(value):
        return schemas.file_problems("provenance.json", json.dumps(value), schemas.PROJECT_SCHEMAS,
                                     "provenance.schema.json")

    assert problems(record) == []
    assert problems({**record, "dt": float("-inf")}) == [
        "at dt: -Infinity is not a JSON number (null is an undefined value)"]


def test_the_campaign_refuses_to_write_a_file_its_schema_refuses():
    """jobs.process_case calls check_case_files before it swaps a case in."""
    files = {name: (DATA_DIR / "simple_p17.45_I1" / name).read_text()
             for name in ("provenance.json", "thermo.csv", "bulk.json")}
    schemas.check_case_files(files, "simple_shear")
    files["thermo.csv"] = files["thermo.csv"].replace("step,", "stpe,", 1)
    with pytest.raises(package.BadInput, match="thermo.csv does not validate.*'stpe'"):
        schemas.check_case_files(files, "simple_shear")
