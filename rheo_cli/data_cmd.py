"""`rheo data`: the DEM reference dataset as a package (validation.dataset): verify a
folder against its datapackage.json, write or update the manifest of a processed folder,
export the tidy long table, list the cases."""
import sys
import time

from rheo_cli.output import EXIT_BAD_INPUT, emit


def _default(folder):
    from validation.campaigns.dataset import DATA_DIR

    return DATA_DIR if folder is None else folder


def _check_folder(folder, cases=False):
    """`folder` is a folder, and with `cases` it holds a processed case (as `rheo data
    manifest` requires): an empty one listed or exported nothing with exit status 0."""
    from pathlib import Path

    from rheo_cli.output import BadInput

    if not Path(folder).is_dir():
        raise NotADirectoryError(f"{folder}: not a folder (a processed dataset: one folder per case)")
    if cases and not any(Path(folder).glob("*/provenance.json")):
        raise BadInput(f"{folder}: no processed case in it (no <case>/provenance.json)")


def cmd_verify(args):
    """`rheo data verify [DIR]`: exit status 2 naming each missing, extra, changed or
    invalid file, 0 when DIR matches its datapackage.json."""
    from validation.dataset import package, verify

    folder = _default(args.dir)
    _check_folder(folder)
    start = time.perf_counter()
    found = verify.problems(folder, full=args.full)
    descriptor = package.read_descriptor(folder)
    result = {"dir": str(folder), "version": descriptor["version"], "files": len(descriptor["resources"]),
              "bytes": sum(r.get("bytes", 0) for r in descriptor["resources"]), "problems": found,
              "seconds": round(time.perf_counter() - start, 3)}
    emit(result, args.json, summary=lambda r: (
        f"{r['dir']}: version {r['version']}, {r['files']} files, {r['bytes'] / 1e6:.1f} MB: "
        + ("verified" if not r["problems"] else f"{len(r['problems'])} problem(s)") + f" ({r['seconds']:g} s)"))
    for line in found:
        print(f"rheo: error: {line}", file=sys.stderr)
    return EXIT_BAD_INPUT if found else 0


def cmd_manifest(args):
    """`rheo data manifest DIR`: write or update DIR/datapackage.json and CHANGELOG.md."""
    from validation.dataset import package

    result = package.write_manifest(args.dir)
    emit({"dir": args.dir, **result}, args.json, summary=lambda r: (
        f"{r['dir']}/{package.DESCRIPTOR}: version {r['version']}"
        + (" (unchanged: nothing differs from the manifest)" if r["level"] is None else
           f" ({r['level']} from {r['previous']}: {len(r['added'])} added, {len(r['changed'])} changed, "
           f"{len(r['removed'])} removed)" if r["previous"] else " (first release)")
        + f", {r['files']} files, {r['bytes'] / 1e6:.1f} MB"))


def cmd_export(args):
    """`rheo data export DIR --to OUT`: the tidy long table (CSV) and its Table Schema, both
    destinations checked before either is written."""
    from rheo_cli.output import check_file
    from validation.dataset.export import export, schema_path

    _check_folder(args.dir, cases=True)
    check_file("--to", args.to, beside=[("its Table Schema", schema_path(args.to))])
    result = export(args.dir, args.to)
    emit(result, args.json, summary=lambda r: f"{r['out']}: {r['rows']} rows of {r['cases']} cases "
                                              f"(schema {r['schema']})")


def cmd_list(args):
    """`rheo data list [DIR]`: the cases with kind, parameters, status and what scores them."""
    from validation.campaigns.catalogue import catalogue, catalogue_lines

    folder = _default(args.dir)
    _check_folder(folder, cases=True)
    entries = catalogue(folder)
    emit({"dir": str(folder), "cases": entries}, args.json, summary=lambda r: catalogue_lines(r["cases"]))


def register(commands):
    """Add `data` and its sub-commands to the sub-commands of `rheo`.

    Parameters
    ----------
    commands : argparse._SubParsersAction
        The sub-parsers of `rheo`.
    """
    data = commands.add_parser("data", help="the DEM reference dataset: verify, manifest, export, list").add_subparsers(
        dest="data_command", required=True, metavar="COMMAND")
    default = "(default: the committed dataset, validation/data/dem)"
    p = data.add_parser("verify", help="check a dataset against its datapackage.json",
                        description="Checksums, sizes, schemas and version: exit status 2 naming each missing, "
                                    "extra, changed or invalid file.")
    p.add_argument("dir", nargs="?", metavar="DIR", help=f"a packaged dataset {default}")
    p.add_argument("--full", action="store_true", help="validate every file and cell against its schema, "
                                                       "not only the changed ones (seconds)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_verify)
    p = data.add_parser("manifest", help="write or update DIR/datapackage.json and CHANGELOG.md",
                        description="Validates every file against its schema, hashes it, and bumps the version "
                                    "(major: a file retired or a schema changed; minor: files added; patch: "
                                    "files changed), with a CHANGELOG entry.")
    p.add_argument("dir", metavar="DIR", help="a processed dataset (the committed one, or your campaign's --data)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_manifest)
    p = data.add_parser("export", help="the dataset as one tidy long table (CSV + Table Schema)")
    p.add_argument("dir", metavar="DIR", help="a processed dataset")
    p.add_argument("--to", required=True, metavar="OUT", help="the CSV to write (OUT.schema.json beside it)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_export)
    p = data.add_parser("list", help="the cases: kind, parameters, status, what scores them")
    p.add_argument("dir", nargs="?", metavar="DIR", help=f"a processed dataset {default}")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_list)
