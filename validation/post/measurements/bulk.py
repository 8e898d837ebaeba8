"""bulk.json: a homogeneous simple shear's bulk values (validation.post.bulk), written by
the campaign and by `rheo dem run simple-shear`: I and mu dimensionless, phi the box's volume
fraction, sigma_yy in ρgd, each with its 1σ block error, and the window's verdict."""
from validation.post.measurement import Measurement

EXPORTED = {"I": "1", "mu": "1", "phi": "1", "pressure": "rho g d"}
"""bulk.json's values in the tidy table, and their units."""


class Bulk(Measurement):
    """The bulk values over the steady window or, when only noisy, the tail. See
    :class:`Measurement` for the attributes."""

    kind, file, schema, indent = "bulk", "bulk.json", "bulk.schema.json", 1
    written_by_run = True
    quantities = tuple(f"bulk_{quantity}" for quantity in EXPORTED)

    def measure(self, run_dir, record, rows, tol):
        """A finished simple shear's bulk values (validation.post.bulk.steady_bulk) with its
        ``window_verdict``, which also goes into ``record["steady"]``; None for an unfinished
        run, a drifting window or one inside the start-up transient."""
        from validation.post.bulk import steady_bulk

        if record.get("status") != "finished":
            return None
        verdict, result = steady_bulk(run_dir, record, rows, tol)
        record["steady"]["window_verdict"] = verdict
        return None if result is None else {**result.to_dict(), "window_verdict": verdict}

    def warning(self, content):
        """A box that did not hold its p0 (validation.post.bulk.pressure_warning)."""
        from validation.post.bulk import pressure_warning

        return pressure_warning(content)

    def summary(self, content):
        """I, mu, phi with their errors, sigma_yy (ρgd) and the window's verdict."""
        c = content
        return (f"I = {c['I']:.4g} +- {c['I_err']:.2g}, mu = {c['mu']:.4f} +- {c['mu_err']:.4f}, "
                f"phi = {c['phi']:.4f} +- {c['phi_err']:.4f}, sigma_yy = {c['pressure']:.4g} rho g d "
                f"({c['window_verdict']} window)")

    def missing(self, run_dir, record, rows):
        """Why there is no bulk value (inside the start-up transient, or still drifting),
        with sigma_yy at the end against p0 (ρgd); exit status 3."""
        from dem_inputs.geometries.simple_shear import SIMPLE_SHEAR_TRANSIENT
        from rheo_model.units import from_lammps_stress

        parameters = record["parameters"]
        why = (f"the run ends inside the start-up transient (strain {SIMPLE_SHEAR_TRANSIENT:g})"
               if record["steady"].get("window_verdict") == "transient"
               else "mu or sigma_yy still drift after the start-up transient")
        return (f"{why}: no {self.file} (sigma_yy = {from_lammps_stress(rows['pyy'][-1], parameters['phi']):.3g} "
                f"rho g d at the end, p0 = {parameters['p0']:g}); run longer (--steps, --strain or "
                "--until-steady)", 3)

    def rows(self, content):
        """I, mu, phi and sigma_yy with their errors."""
        for quantity, unit in EXPORTED.items():
            yield {"quantity": f"bulk_{quantity}", "value": content[quantity],
                   "error": content[f"{quantity}_err"], "unit": unit}
