"""field.json: the split-bottom cell's steady field u_x(y, z) and zone widths
(validation.post.split_field), written by the campaign and by `rheo dem run split-bottom`;
`rheo dem field` measures it from a run's dump. y is the signed distance from the split, z
the height above the base's top layer, W the erf width, all in d; u in √(gd); p and
sigma_zz in ρgd."""
from validation.post.measurement import Command, Measurement, Option, steady_start


def _run(args):
    """`rheo dem field`'s result: the field of the run directory ``args.path`` (a dict)."""
    from validation.post.split_field import field_run

    return field_run(args.path, bin=args.bin, from_step=args.from_step, n_blocks=args.blocks,
                     allow_unsteady=args.allow_unsteady, allow_truncated=args.allow_truncated,
                     check_insitu=args.check_insitu).to_dict()


def _summary(r):
    """`rheo dem field`'s text: the window, the surface's line (split_field.summary_line),
    the flags, W(z), y_c(z) and p(z) against the weight per height, and the in-situ check."""
    from validation.post.split_field import summary_line

    lines = [f"{r['source']}: {r['n_frames']} frames, steps {r['steps'][0]}-{r['steps'][1]}, "
             f"bin {r['bin']} d, v = {r['v']:g}, h = {r['h']:g} d, ly = {r['ly']:g} d",
             summary_line(r)]
    lines += [f"FLAG: {f}" for f in r["flags"]]
    lines.append(f"{'z':>6} {'W':>7} {'W_err':>7} {'y_c':>7} {'chi2/dof':>8} {'p':>7} "
                 f"{'weight':>7} {'phi':>6}")
    for row in zip(r["z"], r["W_z"], r["W_z_err"], r["y_c_z"], r["chi2_dof_z"], r["pressure"],
                   r["p_lithostatic"], r["phi"]):
        lines.append("{:6.2f} {:7.3f} {:7.3f} {:+7.3f} {:8.2f} {:7.3f} {:7.3f} {:6.3f}".format(*row))
    if r.get("insitu_check"):
        c = r["insitu_check"]
        lines.append(f"in-situ check (profile_yz.chunk): chi2/dof {c['chi2_dof']:.2f} over "
                     f"{c['n_bins']} bins, max |z-score| {c['max_z_score']:.2f}")
    return "\n".join(lines)


COMMAND = Command(
    help="split-bottom field u_x(y, z) and zone width W from a run's dump",
    description="The split-bottom cell's steady field, folded onto one zone: y is the "
    "signed distance from the split (positive on the +v/2 side), z the height above the "
    "base's top layer, in d; u in sqrt(g d); W and y_c of u/(v/2) = erf((y - y_c)/W) at "
    "the surface and at each height, in d; p(z) and sigma_zz(z) against the weight above, "
    "in rho g d (validation/post/split_field.py). Errors from block averages in time. "
    "Exit status 2 for a folder that is not a run directory, a run of another geometry, "
    "or a run not finished or not steady (without --allow-unsteady).",
    options=(
        Option(("--bin",), dict(type=float, default=0.5, help="bin width in y and z, d"),
               dict(low=0.0, unit="d")),
        Option(("--from-step",), dict(type=int, help="start of the window (default: the "
                                      "provenance's steady.from_step)"),
               dict(low=0, low_closed=True, integer=True)),
        Option(("--blocks",), dict(type=int, default=10, help="blocks in time for error bars "
                                   "(default 10: validation.post.split_field.FIELD_BLOCKS)"),
               dict(low=2, low_closed=True, integer=True, unit="(error bars need 2 blocks)")),
        Option(("--allow-unsteady",), dict(action="store_true", help="average a run that is "
                                           "unfinished or not steady; the result carries 'flags'")),
        Option(("--allow-truncated",), dict(action="store_true", help="drop an incomplete "
                                            "last frame (flagged)")),
        Option(("--check-insitu",), dict(action="store_true", help="add the cross-check "
                                         "against the run's profile_yz.chunk"))),
    run=_run, summary=_summary)
"""`rheo dem field`."""


class Field(Measurement):
    """The split-bottom field over the steady window, with its in-situ cross-check. See
    :class:`Measurement` for the attributes."""

    kind, file, schema = "field", "field.json", "field.schema.json"
    reader, origin, command = "field", "z_base", COMMAND
    written_by_run, velocity = True, True
    quantities = ("split_W_surface", "split_W_z")

    def measure(self, run_dir, record, rows, tol):
        """The field's fields over the steady window (validation.post.split_field.field_run,
        with check_insitu), None for a run not finished steady."""
        from validation.post.split_field import field_run

        start = steady_start(record)
        return None if start is None else field_run(run_dir, from_step=start, check_insitu=True,
                                                    record=record).to_dict()

    def summary(self, content):
        """W at the surface, y_c, p against the weight, the zones' separation
        (validation.post.split_field.summary_line)."""
        from validation.post.split_field import summary_line

        return summary_line(content)

    def rows(self, content):
        """W at the surface, and W at each height z above the base (d)."""
        yield {"quantity": "split_W_surface", "value": content["W_surface"], "error": content["W_surface_err"],
               "unit": "d"}
        for z, w, e in zip(content["z"], content["W_z"], content.get("W_z_err") or [None] * len(content["z"])):
            yield {"quantity": "split_W_z", "coordinate": "height above the split-bottom base", "z": z,
                   "value": w, "error": e, "unit": "d"}
