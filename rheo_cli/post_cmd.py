"""`rheo dem profile`: depth profiles of a DEM run from its dump (validation.profiles)."""
from rheo_cli.output import emit


def register_dem(dem_commands):
    """Add `profile` to the sub-commands of `rheo dem`."""
    p = dem_commands.add_parser(
        "profile", help="steady depth profile (u, phi, P, tau, I, mu) from a run's dump",
        description="Depth profile over the steady window: z is the height above the base "
        "(chute) or the depth below the plate (plane shear), in d; u in sqrt(g d); "
        "stresses in rho g d with rho = phi * rho_p; errors from block averages in time.")
    p.add_argument("path", metavar="RUN_DIR_OR_DUMP")
    p.add_argument("--bin", type=float, default=0.5, help="bin width or kernel spacing, d")
    p.add_argument("--from-step", type=int, help="start of the window (default: the "
                   "provenance's steady.from_step)")
    p.add_argument("--width", type=float, help="Gaussian coarse-graining width (std), d; "
                   "default: box bins")
    p.add_argument("--blocks", type=int, default=5, help="blocks in time for error bars")
    p.add_argument("--phi", type=float, default=0.6, help="volume fraction of the stress "
                   "unit rho g d (a convention, not the measured phi)")
    p.add_argument("--z-max", type=float, help="extent of the profile, d")
    p.add_argument("--allow-unsteady", action="store_true", help="average a run that is "
                   "unfinished or not steady; the result carries 'flags'")
    p.add_argument("--allow-truncated", action="store_true", help="drop an incomplete "
                   "last frame (flagged)")
    p.add_argument("--check-insitu", action="store_true", help="add the cross-check "
                   "against the run's profile.chunk")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=profile)


def profile(args):
    from validation.profiles import profile_run

    result = profile_run(args.path, bin=args.bin, from_step=args.from_step,
                         width=args.width, n_blocks=args.blocks, phi_units=args.phi,
                         z_max=args.z_max, allow_unsteady=args.allow_unsteady,
                         allow_truncated=args.allow_truncated).to_dict()
    if args.check_insitu:
        from validation.insitu import cross_check

        result["insitu_check"] = cross_check(
            args.path, from_step=args.from_step, n_blocks=args.blocks,
            allow_unsteady=args.allow_unsteady,
            allow_truncated=args.allow_truncated).to_dict()
    emit(result, args.json, summary=_summary)
    return 0


def _summary(r):
    lines = [f"{r['source']}: {r['n_frames']} frames, steps {r['steps'][0]}-{r['steps'][1]}, "
             f"{r['coordinate']}, bin {r['bin']}" + (f", Gaussian {r['width']}" if r['width']
                                                     else "")]
    lines += [f"FLAG: {f}" for f in r["flags"]]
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
