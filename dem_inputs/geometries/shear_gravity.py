"""Plane shear under gravity (in.shear_gravity): a rough plate at pressure p0 (rho g d) on a
layer of thickness h (d) over a frozen base, driven at a set speed us (sqrt(g d)) or a set
stress ratio mu0 = tau0/p0; its depth profiles are depths (d) below the plate's bottom row."""
from rheo_model import PlaneShearGravity
from dem_inputs.geometries.base import BASE_FORCES, THERMO_COMMON, Column, Geometry, check_layer, require


class ShearGravity(Geometry):
    """Plane shear under gravity: deck ``in.shear_gravity``, a frozen base, profiles as
    depths below ``z_plate`` (d, the mean of the thermo's ``plate_z`` over the steady window,
    or the last window); it can arrest under a stress drive. See :class:`Geometry` for the
    attributes."""
    deck, deck_file = "shear_gravity", "in.shear_gravity"
    thermo_columns = THERMO_COMMON + BASE_FORCES + (
        Column("plate_z", "height of the plate's bottom-row centres, d"),
        Column("plate_vx", "plate x speed, sqrt(g d)"),
        Column("plate_fz", "z force of the grains on the plate, m g"),
        Column("plate_fx", "x force of the grains on the plate, m g"))
    cli_name, kind, queue = "shear-gravity", "shear", "shear"
    with_base = True
    profile = ("z_plate", -1)
    origin_series = "plate_z"
    model = PlaneShearGravity
    tests = ("shear",)

    def check(self, p):
        """p0 > 0 (rho g d); under ``drive = stress`` 0 <= mu0 < 1, else us >= 0 (sqrt(g
        d)); and the layer's variables (check_layer).

        Parameters
        ----------
        p : dict
            Typed deck variables of in.shear_gravity.

        Raises
        ------
        ValueError
            The first variable out of its range.
        """
        require(p["p0"] > 0, "p0", p["p0"], "p0 > 0 (rho g d)")
        if p["drive"] == "stress":
            require(0 <= p["mu0"] < 1, "mu0", p["mu0"], "0 <= mu0 < 1 with a stress drive")
        else:
            require(p["us"] >= 0, "us", p["us"], "us >= 0 (sqrt(g d))")
        check_layer(p)

    def watched(self, rows, params):
        """At a set speed, the shear force the bed exerts on the plate, -plate_fx (under the
        set normal load its relative drift is the plate friction's, and unlike the ratio
        -plate_fx/plate_fz it is defined when the plate loses contact for an instant, fz = 0,
        seen at P0 = 5, u = 3); under a set stress, the plate speed and the KE.

        The KE of plate-driven shear is not watched: at u_plate <= 0.1 it is a train of
        rearrangement bursts (1e-5 to 7e-4 m g d per grain at u = 0.01), whose drift over a
        60-150 sqrt(d/g) window has a 1-sigma error of 60-100 % of its mean, so no window the
        runs can afford bounds it; its drift is recorded (campaign) but does not decide.

        Parameters
        ----------
        rows : dict of str to numpy.ndarray
            Thermo columns by name: ``plate_fx`` (m g: the x component of the bed's total
            contact force on the plate, fix aveforce; negative against the drive),
            ``plate_vx`` (sqrt(g d)), ``ke`` (m g d per flowing grain).
        params : dict
            The run's typed deck variables; ``drive`` selects the series.

        Returns
        -------
        list of numpy.ndarray
            [``plate_vx``, ``ke``] under ``drive = stress``, else [``-plate_fx``].
        """
        if params.get("drive") == "stress":
            return [rows["plate_vx"], rows["ke"]]
        return [-rows["plate_fx"]]

    def can_arrest(self, params):
        """Only a stress-driven plate run can arrest (and be stopped there).

        Parameters
        ----------
        params : dict
            The run's typed deck variables.

        Returns
        -------
        bool
            ``params["drive"] == "stress"``.
        """
        return params.get("drive") == "stress"
