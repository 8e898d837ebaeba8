"""The dataset's Frictionless Data Package descriptor (``datapackage.json``): every file with
its SHA-256, size, format, media type, schema and licence, the package's semver version,
and its CHANGELOG (``CHANGELOG.md`` beside it, newest entry first).

Versions: VERSIONING (`bump_level`).
JSON files carry their JSON Schema as ``jsonSchema`` (frictionless reserves ``schema``
for Table Schemas, and has no validator of its own for JSON resources); CSV files their
Table Schema as ``schema``. Both are paths into the package's ``schemas/`` folder.
"""
import hashlib
import json
import time
from pathlib import Path

from dem_inputs.engine import rundir
from dem_inputs.engine.errors import BadInput
from validation.dataset import schemas

DESCRIPTOR = "datapackage.json"
CHANGELOG = "CHANGELOG.md"
METADATA = (DESCRIPTOR, CHANGELOG)
"""The package's own files: not resources of it."""
NAME = "rheo-dem-reference"
TITLE = "DEM reference of one granular material: chutes, hstop trials, plane and simple shear"
LICENCE = {"name": "CC-BY-4.0", "title": "Creative Commons Attribution 4.0",
           "path": "https://creativecommons.org/licenses/by/4.0/"}
FIRST_VERSION = "1.0.0"
VERSIONING = ("semver; each manifest compares the folder's files with the previous descriptor's resources "
              "and bumps by the largest change: major for a file retired (a case removed, or a file of a case "
              "gone) or a schema added, changed or removed; minor for files added (a new case); patch for files "
              "changed (a case re-processed, the index or a table regenerated). Nothing changed: the version "
              "and CHANGELOG stay. The first manifest is 1.0.0.")
LEVELS = ("patch", "minor", "major")
FORMATS = {".json": ("json", "application/json", "json"), ".csv": ("csv", "text/csv", "table"),
           ".md": ("md", "text/markdown", "text")}
"""suffix -> (format, mediatype, frictionless resource type): the type is given, not left to
frictionless, which otherwise reads a JSON file's keys as a descriptor's (bulk.json's
`steps` as a pipeline's, a *schema.json as a Table Schema)."""
HASH_CHUNK = 1 << 20


def sha256(path):
    """The SHA-256 of a file, hex.

    Parameters
    ----------
    path : str or pathlib.Path

    Returns
    -------
    str
    """
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(HASH_CHUNK), b""):
            digest.update(chunk)
    return digest.hexdigest()


def package_files(folder):
    """Every file of a dataset folder that is a resource: "/"-separated paths, sorted;
    hidden files and folders (a case being swapped in by the campaign) and METADATA left out.

    Parameters
    ----------
    folder : str or pathlib.Path

    Returns
    -------
    list of str
    """
    folder = Path(folder)
    found = []
    for path in folder.rglob("*"):
        rel = path.relative_to(folder)
        if path.is_file() and not any(part.startswith(".") for part in rel.parts) and rel.as_posix() not in METADATA:
            found.append(rel.as_posix())
    return sorted(found)


def deck_reader(folder):
    """case folder name -> its deck (provenance.json), read once per case.

    Parameters
    ----------
    folder : str or pathlib.Path
        The dataset.

    Returns
    -------
    callable
        Raises BadInput for a case without a readable provenance.json.
    """
    decks = {}

    def deck_of(case):
        if case not in decks:
            path = Path(folder) / case / "provenance.json"
            try:
                decks[case] = json.loads(path.read_text())["deck"]
            except (OSError, ValueError, KeyError, TypeError):
                raise BadInput(f"{path}: no readable provenance with a deck: the case's thermo.csv has no schema") from None
        return decks[case]
    return deck_of


def resource(folder, relpath, deck_of):
    """A file's resource entry: name, type, path, format, mediatype, bytes, hash, licence and its
    schema (``schema`` for CSV, ``jsonSchema`` for JSON, a path under schemas/).

    Parameters
    ----------
    folder : str or pathlib.Path
    relpath : str
    deck_of : callable
        deck_reader's.

    Returns
    -------
    dict
    """
    path = Path(folder) / relpath
    fmt, mediatype, kind = FORMATS.get(path.suffix, (path.suffix.lstrip("."), "application/octet-stream", "file"))
    entry = {"name": relpath.lower(), "type": kind, "path": relpath, "format": fmt, "mediatype": mediatype,
             "encoding": "utf-8", "bytes": path.stat().st_size, "hash": f"sha256:{sha256(path)}",
             "licenses": [LICENCE]}
    schema = schemas.schema_name(relpath, deck_of)
    if schema is not None and (Path(folder) / schemas.SCHEMA_FOLDER / schema).is_file():  # (a user's deck: none)
        entry["schema" if fmt == "csv" else "jsonSchema"] = f"{schemas.SCHEMA_FOLDER}/{schema}"
    if fmt == "csv":
        entry["dialect"] = {"delimiter": ",", "header": True}
    return entry


def read_descriptor(folder):
    """The folder's datapackage.json, or None when it has none.

    Parameters
    ----------
    folder : str or pathlib.Path

    Returns
    -------
    dict or None

    Raises
    ------
    BadInput
        A datapackage.json that is not JSON, or has no version or resources.
    """
    path = Path(folder) / DESCRIPTOR
    if not path.is_file():
        return None
    try:
        descriptor = json.loads(path.read_text())
    except ValueError as err:
        raise BadInput(f"{path}: not JSON ({err})") from None
    if not isinstance(descriptor, dict) or not isinstance(descriptor.get("version"), str) \
            or not isinstance(descriptor.get("resources"), list):
        raise BadInput(f"{path}: not a data package descriptor (no version or no resources)")
    return descriptor


def changes(old_resources, new_resources):
    """(added, changed, removed) paths between two resource lists (by hash and size).

    Parameters
    ----------
    old_resources, new_resources : list of dict

    Returns
    -------
    tuple of list of str
    """
    old = {r["path"]: (r.get("hash"), r.get("bytes")) for r in old_resources}
    new = {r["path"]: (r.get("hash"), r.get("bytes")) for r in new_resources}
    return (sorted(set(new) - set(old)), sorted(p for p in set(new) & set(old) if new[p] != old[p]),
            sorted(set(old) - set(new)))


def bump_level(added, changed, removed):
    """The version bump of a set of changes (VERSIONING), None for none.

    Parameters
    ----------
    added, changed, removed : list of str
        Paths (changes).

    Returns
    -------
    str or None
        "major", "minor", "patch" or None.
    """
    schema_touched = any(p.startswith(f"{schemas.SCHEMA_FOLDER}/") for p in added + changed + removed)
    if removed or schema_touched:
        return "major"
    return "minor" if added else "patch" if changed else None


def bumped(version, level):
    """A semver version bumped at `level`.

    Parameters
    ----------
    version : str
        "MAJOR.MINOR.PATCH".
    level : str
        One of LEVELS.

    Returns
    -------
    str
    """
    major, minor, patch = (int(v) for v in version.split("."))
    return {"major": f"{major + 1}.0.0", "minor": f"{major}.{minor + 1}.0",
            "patch": f"{major}.{minor}.{patch + 1}"}[level]


def _by_case(paths):
    """Paths grouped as "case (file, file)" for the CHANGELOG."""
    groups = {}
    for p in paths:
        head, _, tail = p.partition("/")
        groups.setdefault(head if tail else "", []).append(tail or head)
    return ", ".join(f"{case} ({', '.join(files)})" if case else ", ".join(files) for case, files in groups.items())


def previous_entries(log):
    """The CHANGELOG's text below its title and blank line, which a new entry goes above;
    the whole file when it does not start with the title the manifest writes (a file of the
    user's, kept whole; a file of one line or two was an IndexError); "" without one."""
    if not Path(log).is_file():
        return ""
    text = Path(log).read_text()
    title, _, rest = text.partition("\n")
    return rest.lstrip("\n") if title.startswith("# CHANGELOG of ") else text


def changelog_entry(version, level, added, changed, removed, today):
    """The CHANGELOG's Markdown section of one version.

    Returns
    -------
    str
    """
    lines = [f"## {version} ({today}, {level})", ""]
    if level == "first release":
        cases = {p.split("/")[0] for p in added if p.endswith("/provenance.json")}
        return "\n".join(lines + [f"- {len(added)} files, {len(cases)} cases"]) + "\n"
    for word, paths in (("Added", added), ("Changed", changed), ("Removed", removed)):
        if paths:
            lines.append(f"- {word} ({len(paths)}): {_by_case(paths)}")
    return "\n".join(lines) + "\n"


def schema_folder(folder, schema):
    """Where the manifest reads the schema `schema` from: the project's schemas folder for
    one of the project's schemas (the file copy_schemas puts into the package, so that the
    package's files are validated against it before it is copied in), else the package's
    own schemas/ (a user's deck's thermo schema); None for no schema, or one the package
    does not have.

    Parameters
    ----------
    folder : str or pathlib.Path
        The dataset.
    schema : str or None
        The schema's file name (schemas.schema_name).

    Returns
    -------
    pathlib.Path or None
    """
    if schema is None:
        return None
    return next((where for where in (schemas.PROJECT_SCHEMAS, Path(folder) / schemas.SCHEMA_FOLDER)
                 if (where / schema).is_file()), None)


def invalid_files(folder, paths, deck_of):
    """{path: problems} of the files that do not validate against their schemas
    (schema_folder's; every cell of the CSV files).

    Parameters
    ----------
    folder : str or pathlib.Path
    paths : list of str
    deck_of : callable

    Returns
    -------
    dict
    """
    folder = Path(folder)
    found = {}
    for relpath in paths:
        schema = schemas.schema_name(relpath, deck_of)
        where = schema_folder(folder, schema)
        if where is not None:
            problems = schemas.file_problems(relpath, (folder / relpath).read_text(), where, schema)
            if problems:
                found[relpath] = problems
    return found


def refuse_invalid(folder, paths, deck_of):
    """BadInput naming every file of `paths` that does not validate (invalid_files).

    Raises
    ------
    BadInput
    """
    bad = invalid_files(folder, paths, deck_of)
    if bad:
        raise BadInput("invalid files, not manifested: " + "; ".join(
            f"{p}: {problems[0]}" for p, problems in bad.items()))


def schemas_to_copy(folder, descriptor):
    """The project's schemas (file names) that a user's dataset folder lacks or holds in
    another version: what copy_schemas puts in, a package carrying its schemas (the
    committed dataset holds them: none). A schema file that differs from the project's is
    replaced only when it is the one the folder's datapackage.json records (an older
    project schema a manifest copied in); any other is the user's own, and refused. The
    project's thermo schemas are first brought up to date with the geometry descriptors
    (schemas.write_thermo_schemas).

    Parameters
    ----------
    folder : str or pathlib.Path
        The dataset.
    descriptor : dict or None
        Its datapackage.json (read_descriptor), None without one.

    Returns
    -------
    list of str

    Raises
    ------
    BadInput
        schemas/ is not a folder, or one of its files differs from the project's schema of
        that name and is not the file the descriptor records (named; nothing is written).
    """
    schemas.write_thermo_schemas()  # the project's thermo schemas, from the geometry descriptors
    target = Path(folder) / schemas.SCHEMA_FOLDER
    if target.resolve() == schemas.PROJECT_SCHEMAS.resolve():
        return []
    if target.exists() and not target.is_dir():
        raise BadInput(f"{target}: not a folder, where the package's schemas go: move or rename it")
    recorded = {r.get("path"): r.get("hash") for r in (descriptor or {}).get("resources", [])}
    names = []
    for source in sorted(schemas.PROJECT_SCHEMAS.glob("*.json")):
        path = target / source.name
        if path.is_file() and path.read_bytes() == source.read_bytes():
            continue
        written = path.is_file() and recorded.get(f"{schemas.SCHEMA_FOLDER}/{source.name}") == f"sha256:{sha256(path)}"
        if path.exists() and not written:
            raise BadInput(f"{path}: differs from the project's {source.name} and is not the file "
                           f"{DESCRIPTOR} records (a file of yours?): move or rename it, and rheo data "
                           "manifest copies the project's schema in")
        names.append(source.name)
    return names


def copy_schemas(folder, names):
    """Copy the project's schemas `names` (schemas_to_copy's) into the folder's schemas/,
    each file whole (written atomically).

    Parameters
    ----------
    folder : str or pathlib.Path
    names : list of str
    """
    target = Path(folder) / schemas.SCHEMA_FOLDER
    target.mkdir(exist_ok=True)
    for name in names:
        rundir.write_atomic(target / name, (schemas.PROJECT_SCHEMAS / name).read_text())


def _descriptor(folder, version, resources):
    """The package descriptor of a folder's resources at `version`."""
    committed = Path(folder).resolve() == schemas.PROJECT_SCHEMAS.parent.resolve()
    return {"name": NAME if committed else Path(folder).resolve().name.lower(), "title": TITLE,
            "version": version, "licenses": [LICENCE],
            "description": "Processed LAMMPS DEM runs of one material (README.md): per case its provenance, "
                           "thinned thermo series and, for flowing runs, its depth profile (profile.json), bulk "
                           "values (bulk.json) or velocity field (field.json). Units in each schema's descriptions.",
            "changelog": CHANGELOG, "versioning": VERSIONING,
            "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "resources": resources}


def _dataset_folder(folder):
    """`folder` as a Path, once it is a folder holding a processed case (BadInput)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise BadInput(f"{folder}: not a folder (a processed dataset: one folder per case with its provenance.json)")
    if not any(folder.glob("*/provenance.json")):
        raise BadInput(f"{folder}: no processed case in it (no <case>/provenance.json)")
    return folder


def write_manifest(folder):
    """Write (or update) ``folder/datapackage.json`` and its CHANGELOG: every file hashed,
    the added and changed ones validated against their schemas (every cell; every file
    on a first manifest or a major bump, as when a schema changed), and the version bumped
    by VERSIONING when anything changed. The project's schemas are copied in
    (schemas_to_copy) once every file has validated against them: a refusal writes
    nothing.

    Parameters
    ----------
    folder : str or pathlib.Path
        A processed dataset (the committed one, or a user's campaign folder).

    Returns
    -------
    dict
        ``version``, ``previous`` (None for a first manifest), ``level`` ("major",
        "minor", "patch", "first release", or None: nothing changed and nothing
        written), ``added``, ``changed``, ``removed`` (paths), ``files``, ``bytes``.

    Raises
    ------
    BadInput
        Not a folder, no case in it, a datapackage.json that is not a descriptor, a user's
        schema file where the project's goes, files that do not validate, clashing names.
    """
    folder = _dataset_folder(folder)
    old = read_descriptor(folder)
    new_schemas = schemas_to_copy(folder, old)
    deck_of = deck_reader(folder)
    paths = sorted(set(package_files(folder)) | {f"{schemas.SCHEMA_FOLDER}/{name}" for name in new_schemas})
    if len({p.lower() for p in paths}) != len(paths):  # the resources' names
        raise BadInput(f"{folder}: two files differ only in letter case: resource names would clash")
    if new_schemas:  # schemas come in or change (a first manifest, a major bump): every file, before they do
        refuse_invalid(folder, paths, deck_of)
        copy_schemas(folder, new_schemas)
    resources = [resource(folder, p, deck_of) for p in paths]
    added, changed, removed = changes(old["resources"] if old else [], resources)
    level = bump_level(added, changed, removed) if old else "first release"
    if not new_schemas:  # an unchanged file under unchanged schemas: validated before
        refuse_invalid(folder, paths if level in ("major", "first release") else added + changed, deck_of)
    version = FIRST_VERSION if old is None else bumped(old["version"], level) if level else old["version"]
    descriptor = _descriptor(folder, version, resources)
    if level:
        entry, log = changelog_entry(version, level, added, changed, removed, time.strftime("%Y-%m-%d", time.gmtime())), folder / CHANGELOG
        rundir.write_atomic(log, f"# CHANGELOG of {descriptor['name']}\n\n{entry}\n{previous_entries(log)}")
        rundir.write_atomic(folder / DESCRIPTOR, json.dumps(descriptor, indent=1) + "\n")
    return {"version": version, "previous": old["version"] if old else None, "level": level,
            "added": added, "changed": changed, "removed": removed, "files": len(resources),
            "bytes": sum(r["bytes"] for r in resources)}
