"""Homogeneous simple shear (in.simple_shear): a periodic Lees-Edwards box sheared at the
rate of a requested inertial number (γ̇ = I sqrt(φu p0) in sqrt(g/d), φu = 0.6 the stress
unit's volume fraction: rheo_model.units.shear_rate), σyy held at p0 (rho g d; or its
volume held); it measures the material's bulk μ(I) and φ(I) (validation.post.bulk), not a
depth profile."""
import numpy as np

from rheo_model import PlaneShear
from dem_inputs.geometries.base import THERMO_COMMON, Column, Geometry, require

MAX_INERTIAL_NUMBER = 1.0
"""Above I ~ 1 a sheared packing is a dilute gas, not a dense flow."""
MIN_GRAINS = 200
"""A periodic box of fewer grains is only ~5 d wide: narrower than the correlation length
of dense shear (a few d)."""
SIMPLE_SHEAR_TRANSIENT = 2.0
"""Strain of a simple-shear run's start-up transient, left out of every steady window: the
isotropically compacted box first shows a friction peak (dense-packing overshoot) that
softens over ~1 strain unit (a window from strain 0.38 gave mu = 0.326 at I = 0.014, above
mu(I = 0.08))."""
SIMPLE_SHEAR_MIN_TIME = 40.0
"""√(d/g): shortest simple-shear run. The box holds σyy with a response time 1/gain = 2
√(d/g); from the compacted state it needs ~20 of them at I >= 0.2 (seen: σyy = 4 p0 at
t = 3 for I = 0.5, 1.45 p0 at t = 7 for I = 0.21)."""


def friction_series(rows):
    """mu = tau_xy / sigma_yy of a simple-shear thermo series. LAMMPS's pressure tensor is
    positive in compression and pxy < 0 when vx grows with y, so tau_xy = -pxy.

    Parameters
    ----------
    rows : dict of str to numpy.ndarray
        Thermo columns with ``pxy`` and ``pyy`` (LAMMPS stresses, m g/d^2: their ratio
        needs no conversion).

    Returns
    -------
    numpy.ndarray
        -pxy / pyy, row by row (dimensionless).
    """
    return -rows["pxy"] / rows["pyy"]


class SimpleShear(Geometry):
    """Homogeneous simple shear: deck ``in.simple_shear``, no base, no depth profile (a bulk
    measurement), its length given as a strain; it calibrates the material. See
    :class:`Geometry` for the attributes."""
    deck, deck_file = "simple_shear", "in.simple_shear"
    thermo_columns = THERMO_COMMON + (
        Column("pxx", "pressure tensor xx (streaming velocity removed), LAMMPS units m g/d^2 (divide by phi_u rho_p for rho g d)"),
        Column("pyy", "pressure tensor yy, m g/d^2"),
        Column("pzz", "pressure tensor zz, m g/d^2"),
        Column("pxy", "pressure tensor xy, m g/d^2 (tau_xy = -pxy)"),
        Column("shear_rate", "asked shear rate, sqrt(g/d)"),
        Column("phi", "volume fraction of the box"),
        Column("lx", "box x length, d"),
        Column("ly", "box y length, d"),
        Column("xy", "box tilt (flips at |xy| = lx/2), d"))
    cli_name, kind, queue = "simple-shear", "simple_shear", "simple"
    homogeneous = True
    measurement = "bulk"
    model = PlaneShear
    tests = ("calibration",)

    def check(self, p):
        """p0 > 0 (rho g d), 0 < inertial_number <= MAX_INERTIAL_NUMBER, n_grains >=
        MIN_GRAINS, gain > 0 (sqrt(g/d)), compact_steps and deform_every >= 1 (steps),
        thermo_every a multiple of deform_every, and under ``control = volume`` 0.3 <
        phi_target < 0.74.

        Parameters
        ----------
        p : dict
            Typed deck variables of in.simple_shear.

        Raises
        ------
        ValueError
            The first variable out of its range.
        """
        require(p["p0"] > 0, "p0", p["p0"], "p0 > 0 (rho g d)")
        require(0 < p["inertial_number"] <= MAX_INERTIAL_NUMBER, "inertial_number",
                p["inertial_number"], f"0 < I <= {MAX_INERTIAL_NUMBER:g}")
        require(p["n_grains"] >= MIN_GRAINS, "n_grains", p["n_grains"], f">= {MIN_GRAINS}")
        require(p["gain"] > 0, "gain", p["gain"], "gain > 0 (1/sqrt(d/g))")
        for name in ("compact_steps", "deform_every"):
            require(p[name] >= 1, name, p[name], ">= 1")
        require(p["thermo_every"] % p["deform_every"] == 0, "thermo_every", p["thermo_every"],
                f"a multiple of deform_every = {p['deform_every']}")
        if p["control"] == "volume":
            require(0.3 < p["phi_target"] < 0.74, "phi_target", p["phi_target"],
                    "0.3 < phi_target < 0.74 with control = volume (the pressure-controlled run's mean phi)")

    def watched(self, rows, params):
        """The friction coefficient mu = tau_xy / sigma_yy and sigma_yy itself: the box's
        pressure control needs ~20 of its response times 1/gain to reach p0 from the
        compacted state (seen: mu steady over strains 1.8-4.8 at I = 0.5 while sigma_yy was
        still 4 times p0).

        Parameters
        ----------
        rows : dict of str to numpy.ndarray
            Thermo columns by name (``pxy``, ``pyy``: LAMMPS stresses, m g/d^2).
        params : dict
            The run's typed deck variables (not used).

        Returns
        -------
        list of numpy.ndarray
            [mu (friction_series), sigma_yy = ``rows["pyy"]`` (m g/d^2)].
        """
        return [friction_series(rows), rows["pyy"]]

    def judged_rows(self, rows, params):
        """The rows after SIMPLE_SHEAR_TRANSIENT of strain (the trapezoid integral of the
        thermo's shear_rate over time).

        Parameters
        ----------
        rows : dict of str to numpy.ndarray
            Thermo columns by name, with ``shear_rate`` (sqrt(g/d)) and ``time`` (sqrt(d/g)).
        params : dict
            The run's typed deck variables (not used: the rate is measured).

        Returns
        -------
        dict of str to numpy.ndarray
            Every column, cut to the rows whose strain from the first row is at least
            SIMPLE_SHEAR_TRANSIENT.
        """
        rate, time = rows["shear_rate"], rows["time"]
        strain = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(time))])
        return {k: v[strain >= SIMPLE_SHEAR_TRANSIENT] for k, v in rows.items()}
