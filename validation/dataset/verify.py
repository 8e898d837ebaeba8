"""The check of a dataset folder against its datapackage.json: every resource present with
its size and SHA-256, no file that is not a resource, a version, and the files whose
hash differs validated against their schemas (so that a changed file is also said to be
invalid when it is). A file whose hash matches is the file the manifest validated (the
manifest refuses invalid files, and the schemas are resources too), so it is not parsed
again; `full` re-validates every file, every cell.
"""
from pathlib import Path

from validation.dataset import package, schemas


def problems(folder, full=False):
    """Every way a dataset folder differs from its manifest: one line per file.

    Parameters
    ----------
    folder : str or pathlib.Path
        A dataset with a datapackage.json.
    full : bool, optional
        Validate every file against its schema, not only the changed ones.

    Returns
    -------
    list of str
        "<path>: missing", "<path>: extra (not in datapackage.json)", "<path>: changed
        (...)", "<path>: invalid (...)", "datapackage.json: ..."; empty when it verifies.

    Raises
    ------
    BadInput
        No datapackage.json, or one that is not a descriptor.
    """
    folder = Path(folder)
    descriptor = package.read_descriptor(folder)
    if descriptor is None:
        raise package.BadInput(f"{folder}: no {package.DESCRIPTOR} (not a packaged dataset: "
                               f"rheo data manifest {folder} writes one)")
    found = []
    if not _semver(descriptor["version"]):
        found.append(f"{package.DESCRIPTOR}: version {descriptor['version']!r} is not MAJOR.MINOR.PATCH")
    listed = {r.get("path"): r for r in descriptor["resources"]}
    present = set(package.package_files(folder))
    found += [f"{p}: missing" for p in sorted(set(listed) - present)]
    found += [f"{p}: extra (not in {package.DESCRIPTOR})" for p in sorted(present - set(listed))]
    deck_of = package.deck_reader(folder)
    for relpath in sorted(present & set(listed)):
        entry, path = listed[relpath], folder / relpath
        size = path.stat().st_size
        changed = size != entry.get("bytes") or f"sha256:{package.sha256(path)}" != entry.get("hash")
        if changed:
            found.append(f"{relpath}: changed ({size} bytes, manifest {entry.get('bytes')}; sha256 differs)")
        if changed or full:
            found += _invalid(folder, relpath, deck_of)
    return found


def _invalid(folder, relpath, deck_of):
    """["<path>: invalid (...)"] when the file does not validate against its schema."""
    try:
        schema = schemas.schema_name(relpath, deck_of)
    except package.BadInput as err:
        return [f"{relpath}: invalid ({err})"]
    if schema is None or not (Path(folder) / schemas.SCHEMA_FOLDER / schema).is_file():
        return []  # no schema (README.md, the schemas, a user's own deck's thermo.csv)
    try:
        text = (Path(folder) / relpath).read_text()
    except UnicodeDecodeError:
        return [f"{relpath}: invalid (not UTF-8 text)"]
    try:
        bad = schemas.file_problems(relpath, text, Path(folder) / schemas.SCHEMA_FOLDER, schema)
    except (OSError, ValueError) as err:  # the schema itself not readable JSON (named as changed too)
        return [f"{relpath}: invalid (its schema {schema} cannot be read: {type(err).__name__})"]
    return [f"{relpath}: invalid ({'; '.join(bad[:3])})"] if bad else []


def _semver(version):
    parts = version.split(".")
    return len(parts) == 3 and all(p.isdigit() for p in parts)


def check_before_scoring(folder):
    """What `rheo validate` does first: BadInput naming the first problem of a packaged
    dataset (the others: `rheo data verify`), or a one-line note when the folder has no
    datapackage.json (a user's own runs: unverified), else None.

    Parameters
    ----------
    folder : str or pathlib.Path
        The committed dataset, or the folder given to --runs.

    Returns
    -------
    str or None
        The note for an unpackaged folder.

    Raises
    ------
    BadInput
        The dataset differs from its manifest.
    """
    if package.read_descriptor(folder) is None:
        return (f"note: {folder} has no {package.DESCRIPTOR}: its files are unverified "
                f"(rheo data manifest {folder} packages them)")
    found = problems(folder)
    if found:
        more = f" and {len(found) - 1} more" if len(found) > 1 else ""
        raise package.BadInput(f"dataset {folder} is corrupt: {found[0]}{more} (rheo data verify {folder} "
                               "lists them; rheo validate --no-verify scores it anyway)")
    return None
