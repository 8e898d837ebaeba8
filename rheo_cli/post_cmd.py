"""`rheo dem profile`: depth profiles of a DEM run from its dump (validation.post.profiles), or
of any LAMMPS dump with its geometry given (--geometry); each measurement's own command
(validation.post.MEASUREMENTS: `rheo dem field`, the split-bottom cell's field u_x(y, z) and
zone widths, validation.post.split_field); `rheo dem convergence`: the
simple shear's numerical-convergence table (validation.campaigns.convergence); `rheo dem
hstop`: the hstop(theta) bisections' brackets and trials (validation.campaigns.bisection).
"""
import functools

from rheo_cli.output import BadInput, check_file, check_number, emit
from rheo_model.units import PHI_UNITS



def profiled_geometries():
    """{command-line name (as `rheo dem run`): geometry} of the geometries with depth profiles.

    Returns
    -------
    dict
        Command-line name -> dem_inputs.geometries Geometry.
    """
    from dem_inputs.geometries import with_profiles

    return {g.cli_name: g for g in with_profiles()}


def register_dem(dem_commands):
    """Add `profile`, the measurements' own commands (`field`: register_measured),
    `convergence` and `hstop` to the sub-commands of `rheo dem`.

    Parameters
    ----------
    dem_commands : argparse._SubParsersAction
        The sub-parsers of `rheo dem`.
    """
    register_profile(dem_commands)
    register_measured(dem_commands)
    register_convergence(dem_commands)
    register_hstop(dem_commands)


def register_profile(dem_commands):
    """Add `profile` to the sub-commands of `rheo dem`.
    """
    p = dem_commands.add_parser(
        "profile", help="steady depth profile (u, phi, P, tau, I, mu) from a run's dump",
        description="Depth profile over the steady window: z is the height above the base "
        "(chute) or the depth below the plate (plane shear), in d; u in sqrt(g d); "
        "stresses in rho g d with rho = phi * rho_p; errors from block averages in time. "
        "A run directory of `rheo dem run` is read with its provenance.json; any other "
        "LAMMPS dump (columns id type radius x y z vx vy vz, optionally per-atom stress) "
        "with --geometry.")
    p.add_argument("path", metavar="RUN_DIR_OR_DUMP")
    p.add_argument("--bin", type=float, default=0.5, help="bin width or kernel spacing, d")
    p.add_argument("--from-step", type=int, help="start of the window (default: the "
                   "provenance's steady.from_step; with --geometry the first frame)")
    p.add_argument("--width", type=float, help="Gaussian coarse-graining width (std), d; "
                   "default: box bins")
    p.add_argument("--blocks", type=int, default=5, help="blocks in time for error bars")
    p.add_argument("--phi", type=float, help="volume fraction of the stress unit rho g d (a "
                   "convention, not the measured phi; default: the run's phi_for_stress_units, "
                   f"{PHI_UNITS:g} for a dump without provenance)")
    p.add_argument("--z-max", type=float, help="extent of the profile, d")
    p.add_argument("--allow-unsteady", action="store_true", help="average a run that is "
                   "unfinished or not steady; the result carries 'flags'")
    p.add_argument("--allow-truncated", action="store_true", help="drop an incomplete "
                   "last frame (flagged)")
    p.add_argument("--check-insitu", action="store_true", help="add the cross-check "
                   "against the run's profile.chunk")
    p.add_argument("--stress", choices=("auto", "contacts", "virial"), default="auto",
                   help="contact stress of a run: contacts (its pair dump, dump.pairs: each "
                   "force along its branch vector, exact up to the walls), virial (per-atom "
                   "virials spread over grain volumes), auto (contacts when the pair dump "
                   "covers the window; default); the result's stress_method says which")
    _add_foreign_dump_options(p)
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=profile)


def _add_foreign_dump_options(p):
    foreign = p.add_argument_group(
        "a dump without provenance (not written by `rheo dem run`)")
    foreign.add_argument("--geometry", choices=sorted(profiled_geometries()),
                         help="read the dump alone: chute (z above the base's top layer) or "
                              "shear-gravity (z below the plate's bottom row); the window is "
                              "not checked for steadiness (flagged)")
    foreign.add_argument("--base-type", type=int, default=2,
                         help="atom type of the frozen base (default 2, the project's decks)")
    foreign.add_argument("--plate-type", type=int, default=3,
                         help="atom type of the plate (default 3, the project's decks)")
    foreign.add_argument("--theta", type=float,
                         help="chute inclination, degrees (recorded with the profile, and "
                              "tan(theta) beside mu)")
    foreign.add_argument("--stress-columns", default="c_sa", metavar="PREFIX",
                         help="per-atom stress columns PREFIX[1..6] (compute stress/atom, "
                              "xx yy zz xy xz yz; default c_sa); without them no stress")


def register_measured(dem_commands):
    """Add the command of each measurement that declares one (validation.post.MEASUREMENTS,
    Measurement.command: `rheo dem field`), named by its reader, to the sub-commands of
    `rheo dem`.
    """
    from validation.post import MEASUREMENTS

    for measured in MEASUREMENTS.values():
        if measured.command is not None:
            _register_command(dem_commands, measured.reader, measured.command)


def _register_command(dem_commands, name, command):
    """`rheo dem <name> RUN_DIR [options] [--json]` of a measurement's Command."""
    p = dem_commands.add_parser(name, help=command.help, description=command.description)
    p.add_argument("path", metavar="RUN_DIR")
    for option in command.options:
        p.add_argument(*option.flags, **option.settings)
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=functools.partial(measure_command, command))


def measure_command(command, args):
    """A measurement's `rheo dem` command: its options within their limits (each named),
    then its result printed (--json: one JSON object; else its summary).

    Parameters
    ----------
    command : validation.post.Command
    args : argparse.Namespace

    Returns
    -------
    int
        The exit status, 0.

    Raises
    ------
    BadInput
        For an option out of its range.
    """
    for option in command.options:
        if option.limits is not None:
            check_number(option.flags[0], getattr(args, option.dest), **option.limits)
    emit(command.run(args), args.json, summary=command.summary)
    return 0


def register_convergence(dem_commands):
    """Add `convergence` to the sub-commands of `rheo dem`.
    """
    c = dem_commands.add_parser(
        "convergence", help="the simple shear's numerical-convergence table",
        description="Each simple-shear case that varies one numerical knob (box update "
        "cadence, dt, box size, seed, constant volume) against the ladder case at its I, and "
        "the thermo cadence of the stress averages: mu and phi, their differences (1 sigma), "
        "core-hours, converged or not (validation/campaigns/convergence.py).")
    c.add_argument("--runs", metavar="DIR", help="run directories or processed cases to read "
                   "(default: the committed dataset, validation/data/dem)")
    c.add_argument("--write", action="store_true", help="write the table to the dataset's "
                   "convergence.csv (the committed one, or DIR/convergence.csv)")
    c.add_argument("--json", action="store_true", help="one JSON object on stdout")
    c.set_defaults(func=convergence_table)


def register_hstop(dem_commands):
    """Add `hstop` to the sub-commands of `rheo dem`.
    """
    c = dem_commands.add_parser(
        "hstop", help="the hstop(theta) bisections' brackets and trials",
        description="Per hstop table of the case file (kind hstop): its bracket, its state "
        "(resolved, or the trial it waits for) and its trials with their outcomes, arrest "
        "times and core-hours, read off the processed data (validation/campaigns/bisection.py).")
    c.add_argument("--cases", metavar="FILE", help="a case file (default the project's, "
                   "validation/campaigns/cases.toml)")
    c.add_argument("--data", metavar="DIR", help="processed cases (default: the committed "
                   "dataset, validation/data/dem)")
    c.add_argument("--write", action="store_true", help=f"write the table to DIR/hstop_bisection.json")
    c.add_argument("--json", action="store_true", help="one JSON object on stdout")
    c.set_defaults(func=hstop_table)


def check_options(args):
    """Every number of the command, named by its option, before any file is read.

    Also the options that need, or do not apply to, --geometry.

    Raises
    ------
    BadInput
        For a number out of its range.
    ValueError
        For a foreign-dump option without --geometry, or --theta, --check-insitu,
        --allow-unsteady or --stress where --geometry excludes them.
    """
    check_number("--bin", args.bin, 0.0, unit="d")
    check_number("--width", args.width, 0.0, unit="d")
    check_number("--z-max", args.z_max, 0.0, unit="d")
    check_number("--from-step", args.from_step, 0, low_closed=True, integer=True)
    check_number("--blocks", args.blocks, 2, low_closed=True, integer=True,
                 unit="(error bars need 2 blocks)")
    if args.phi is not None:
        check_number("--phi", args.phi, 0.0, 1.0, high_closed=True)
    if args.geometry is None:
        given = [flag for flag, value, default in (
            ("--base-type", args.base_type, 2), ("--plate-type", args.plate_type, 3),
            ("--theta", args.theta, None), ("--stress-columns", args.stress_columns, "c_sa"))
            if value != default]
        if given:
            raise ValueError(f"{', '.join(given)} {'is' if len(given) == 1 else 'are'} for a dump "
                             "without provenance: give --geometry chute|shear-gravity with "
                             f"{'it' if len(given) == 1 else 'them'}")
        return
    check_number("--base-type", args.base_type, 1, low_closed=True, integer=True)
    check_number("--plate-type", args.plate_type, 1, low_closed=True, integer=True)
    check_number("--theta", args.theta, 0.0, 90.0, unit="degrees")
    if args.theta is not None and not profiled_geometries()[args.geometry].angle:
        tilted = " or ".join(n for n, g in profiled_geometries().items() if g.angle)
        raise ValueError(f"--theta applies to --geometry {tilted} only")
    if args.check_insitu:
        raise ValueError("--check-insitu compares with a run's profile.chunk: it needs a run "
                         "directory, not --geometry")
    if args.allow_unsteady:
        raise ValueError("--allow-unsteady applies to a run with provenance; with --geometry "
                         "the window is never checked (the result is flagged)")
    if args.stress != "auto":
        raise ValueError("--stress applies to a run directory (its pair dump); with --geometry "
                         "the stress is the dump's per-atom columns")


def profile(args):
    """`rheo dem profile`: the depth profile (and with --check-insitu its cross-check).
    """
    check_options(args)
    from validation.post.dumps import stress_columns_for
    from validation.post.profiles import profile_dump, profile_run

    common = dict(bin=args.bin, from_step=args.from_step, width=args.width,
                  n_blocks=args.blocks, phi_units=args.phi, z_max=args.z_max,
                  allow_truncated=args.allow_truncated)
    if args.geometry is None:
        _check_run_dir(args.path)
        result = profile_run(args.path, allow_unsteady=args.allow_unsteady, stress=args.stress,
                             **common).to_dict()
    else:
        _refuse_geometry_beside_provenance(args.path)
        geometry = profiled_geometries()[args.geometry]
        found, missing = profile_dump(args.path, geometry.deck, args.base_type,
                                      args.plate_type,
                                      stress_columns=stress_columns_for(args.stress_columns),
                                      **{**common, "phi_units": args.phi or PHI_UNITS})
        result = found.to_dict()
        result["geometry"] = {"geometry": geometry.deck, "theta": args.theta,
                              "base_type": args.base_type, "plate_type": args.plate_type,
                              "z_ref_from": "base's top layer, first frame" if geometry.profile[1] > 0
                              else "plate's bottom row, window mean"}
        if args.theta is not None:
            import math

            result["geometry"]["tan_theta"] = math.tan(math.radians(args.theta))
        result["missing"] = missing
    if args.check_insitu:
        from validation.post.insitu import cross_check

        result["insitu_check"] = cross_check(
            args.path, from_step=args.from_step, n_blocks=args.blocks,
            allow_unsteady=args.allow_unsteady,
            allow_truncated=args.allow_truncated).to_dict()
    emit(result, args.json, summary=_summary)
    return 0


def _refuse_geometry_beside_provenance(path):
    """ValueError for --geometry on a run's dump: its provenance.json says the geometry and
    the steady window, which --geometry would silently set aside (and flag as missing)."""
    from validation.post.dumps import PROVENANCE_NAME, find_dump

    dump = find_dump(path)
    if dump.with_name(PROVENANCE_NAME).is_file():
        raise ValueError(f"--geometry is for a dump without provenance: {dump} has "
                         f"{dump.with_name(PROVENANCE_NAME)} beside it, which gives its geometry and "
                         f"steady window; drop --geometry (rheo dem profile {path})")


def _check_run_dir(path):
    """A run directory's record is a file: IsADirectoryError for a provenance.json that is
    a folder (before the profile reads it, which would ask for the dump's geometry)."""
    from pathlib import Path

    path = Path(path)
    record = path / "provenance.json"
    if path.is_dir() and record.exists() and not record.is_file():
        raise IsADirectoryError(f"RUN_DIR_OR_DUMP {path}: its provenance.json is a folder, not the "
                                "run's record (a JSON file written by `rheo dem run`)")


def _summary(r):
    lines = [f"{r['source']}: {r['n_frames']} frames, steps {r['steps'][0]}-{r['steps'][1]}, "
             f"{r['coordinate']}, bin {r['bin']}" + (f", Gaussian {r['width']}" if r['width']
                                                     else "")]
    if "geometry" in r:
        g = r["geometry"]
        lines.append(f"geometry {g['geometry']} (z_ref = {r['z_ref']:.4g} d from the "
                     f"{g['z_ref_from']}; base type {g['base_type']}, plate type "
                     f"{g['plate_type']})" + (f", theta {g['theta']:g} deg, tan(theta) = "
                                               f"{g['tan_theta']:.4f}" if g["theta"] is not None
                                               else ""))
    if r.get("stress_method"):
        lines.append(f"contact stress: {r['stress_method']}")
    lines += [f"FLAG: {f}" for f in r["flags"]]
    lines += [f"MISSING: {m}" for m in r.get("missing", [])]
    lines.append(f"{'z':>6} {'u':>9} {'u_err':>8} {'phi':>6} {'P':>8} {'tau':>8} "
                 f"{'I':>8} {'mu':>6}")
    for row in zip(r["z"], r["u"], r["u_err"], r["phi"], r["pressure"], r["shear_stress"],
                   r["I"], r["mu"]):
        lines.append("{:6.2f} {:9.4f} {:8.4f} {:6.3f} {:8.3f} {:8.3f} {:8.4f} {:6.3f}"
                     .format(*row))
    if "insitu_check" in r:
        c = r["insitu_check"]
        lines.append(f"in-situ check: max |z-score| {c['max_z_score']:.2f}, max density "
                     f"rel. diff {c['max_density_rel_diff']:.3g}")
    return "\n".join(lines)


def convergence_table(args):
    """`rheo dem convergence`: the simple shear's convergence table (and with --write its CSV).
    """
    from pathlib import Path

    from validation.campaigns import convergence, dataset
    from dem_inputs.engine.rundir import write_atomic
    from validation.scoring.pipeline import convergence_table as table
    from validation.scoring.pipeline import load_cases

    if args.runs is not None and not Path(args.runs).is_dir():
        raise ValueError(f"--runs {args.runs}: no such folder" if not Path(args.runs).exists()
                         else f"--runs {args.runs}: not a folder")
    target = (Path(args.runs) if args.runs else dataset.DATA_DIR) / convergence.FILE
    if args.write:  # before the table is computed
        check_file("--runs", target, value=str(target.parent))
    rows = table(load_cases(args.runs))
    if not rows:
        raise BadInput(f"--runs {args.runs}: no convergence row: it holds no processed simple-shear "
                       "case that varies one numerical knob against a ladder case at its I (bulk.json), "
                       "and no pair of steady chutes at two dt or on two bases" if args.runs else
                       "the committed dataset holds no convergence case (validation/data/dem)")
    if args.write:
        write_atomic(target, convergence.to_csv(rows))
    emit({"rows": rows}, args.json, summary=lambda r: "\n".join(convergence_lines(r["rows"])))
    return 0


def _difference(row, key):
    """'+0.0031 +- 0.0029' for a row's d_<key> and its 1 sigma, '' when the row has none."""
    value, error = row.get(f"d_{key}"), row.get(f"d_{key}_err")
    if not isinstance(value, (int, float)) or value != value:
        return ""
    return f"{value:+.4f}" + (f" +- {error:.4f}" if isinstance(error, (int, float)) else "")


def convergence_lines(rows):
    """The convergence table as aligned text: per row the case, the knob and its value
    against the reference, I, the differences of mu, phi and (chutes) the surface speed
    u_s (sqrt(g d)) from the reference with their 1 sigma, core-hours and the verdict.

    Parameters
    ----------
    rows : list of dict
        validation.scoring.report.convergence_table rows (validation.campaigns.convergence.COLUMNS).

    Returns
    -------
    list of str
    """
    header = ("case", "knob", "value (reference)", "I", "d_mu", "d_phi", "d_u_s", "core-h", "converged")
    table = [header] + [(
        str(r["name"]), str(r["knob"]), f"{r['value']} ({r['reference']})",
        f"{r['I']:.3g}" if isinstance(r.get("I"), (int, float)) else "",
        _difference(r, "mu"), _difference(r, "phi"), _difference(r, "u_surface"),
        f"{r['core_h']:.3g}" if isinstance(r.get("core_h"), (int, float)) else "",
        "yes" if r.get("converged") else "no") for r in rows]
    widths = [max(len(line[k]) for line in table) for k in range(len(header))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(line, widths)).rstrip() for line in table]
    return ([lines[0], "  ".join("-" * w for w in widths)] + lines[1:]
            + ["d_x = x - x of the reference, +- 1 sigma; mu, phi dimensionless, u_s in sqrt(g d); "
               "--json or --write (CSV) for every column"])


def hstop_table(args):
    """`rheo dem hstop`: the hstop bisections' table (and with --write its JSON file).
    """
    from pathlib import Path

    from validation.campaigns import bisection, cases, dataset, jobs

    data = Path(args.data) if args.data else dataset.DATA_DIR
    if not data.is_dir():
        raise ValueError(f"--data {data}: no such folder" if not data.exists() else f"--data {data}: not a folder")
    if args.write:  # before the table is computed
        check_file("--data", data / bisection.FILE, value=str(data))
    found = cases.load(args.cases or cases.PROJECT_CASES, bisection.outcome_in(data))
    table = bisection.bisection_table(bisection.bisections(found), data)
    if args.write:
        jobs.write_bisection_table(found, data)
    emit(table, args.json, summary=lambda t: "\n".join(bisection.table_lines(t)) or "no hstop table")
    return 0
