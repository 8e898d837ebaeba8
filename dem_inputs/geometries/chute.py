"""The inclined chute (in.chute): a layer of thickness h (d) on a frozen rough base, tilted by
θ (degrees), flowing under gravity; its depth profiles are heights (d) above the base's top
layer."""
from rheo_model import InclinedPlane
from dem_inputs.geometries.base import BASE_FORCES, THERMO_COMMON, Column, Geometry, check_layer, require


class Chute(Geometry):
    """The inclined chute: deck ``in.chute``, tilted by ``theta`` (degrees), on a frozen
    base, profiles as heights above ``z_base`` (d); it can arrest. See :class:`Geometry`
    for the attributes."""
    deck, deck_file = "chute", "in.chute"
    thermo_columns = THERMO_COMMON + BASE_FORCES + (
        Column("elastic", "elastic energy per grain |F|^2/(2 kn) over the contacts, m g d (decks since session 3)"),)
    cli_name = kind = queue = "chute"
    with_base = True
    profile = ("z_base", 1)
    angle = "theta"
    reads_initial = True
    arrest_criteria = ("ke", "elastic")  # in.chute's thermo prints the elastic energy
    model = InclinedPlane
    tests = ("concave", "flow", "flowrule", "hstop")

    def check(self, p):
        """0 < theta < 90 degrees, and the layer's variables (check_layer).

        Parameters
        ----------
        p : dict
            Typed deck variables of in.chute.

        Raises
        ------
        ValueError
            The first variable out of its range.
        """
        require(0 < p["theta"] < 90, "theta", p["theta"], "0 < theta < 90 degrees")
        check_layer(p)

    def watched(self, rows, params):
        """The KE per grain.

        Parameters
        ----------
        rows : dict of str to numpy.ndarray
            Thermo columns by name.
        params : dict
            The run's typed deck variables (not used).

        Returns
        -------
        list of numpy.ndarray
            [``rows["ke"]``]: the translational KE per flowing grain, m g d.
        """
        return [rows["ke"]]

    def can_arrest(self, params):
        """A chute run can always arrest (a layer below hstop comes to rest).

        Parameters
        ----------
        params : dict
            The run's typed deck variables (not used).

        Returns
        -------
        bool
            True.
        """
        return True
