"""profile.json: the steady depth profile of a layer (chute, plane shear under gravity),
validation.post.profiles; `rheo dem profile` (rheo_cli.post_cmd) measures it from a run's
dump, or from a dump without provenance with its geometry given. Heights above the base or
depths below the plate in d, u in √(gd), stresses in ρgd."""
from validation.post.measurement import Measurement, steady_start

EXPORTED = {"u": "sqrt(g d)", "phi": "1", "I": "1", "mu": "1", "pressure": "rho g d"}
"""profile.json's per-bin quantities in the tidy table, and their units."""


class Profile(Measurement):
    """The depth profile over the steady window. See :class:`Measurement` for the attributes."""

    kind, file, schema = "profile", "profile.json", "profile.schema.json"
    reader, foreign_dumps, velocity = "profile", True, True
    quantities = tuple(f"profile_{quantity}" for quantity in EXPORTED)

    def measure(self, run_dir, record, rows, tol):
        """The depth profile's fields over the steady window (validation.post.profiles), None
        for a run not finished steady."""
        from validation.post.profiles import profile_run

        start = steady_start(record)
        return None if start is None else profile_run(run_dir, from_step=start, record=record).to_dict()

    def rows(self, content):
        """Per bin, at z along the profile's coordinate (d): u, phi, I, mu, pressure."""
        for quantity, unit in EXPORTED.items():
            errors = content.get(f"{quantity}_err") or [None] * len(content["z"])
            for z, value, error in zip(content["z"], content[quantity], errors):
                yield {"quantity": f"profile_{quantity}", "coordinate": content["coordinate"], "z": z,
                       "value": value, "error": error, "unit": unit}
