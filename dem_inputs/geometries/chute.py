"""The inclined chute (in.chute): a layer of thickness h on a frozen rough base, tilted by θ,
flowing under gravity; its depth profiles are heights above the base's top layer."""
from rheo_model import InclinedPlane
from dem_inputs.geometries.base import Geometry, check_layer, require


class Chute(Geometry):
    deck, deck_file = "chute", "in.chute"
    cli_name = kind = queue = "chute"
    with_base = True
    profile = ("z_base", 1)
    angle = "theta"
    reads_initial = True
    model = InclinedPlane
    tests = ("concave", "flow", "flowrule", "hstop")

    def check(self, p):
        require(0 < p["theta"] < 90, "theta", p["theta"], "0 < theta < 90 degrees")
        check_layer(p)

    def watched(self, rows, params):
        """The KE per grain."""
        return [rows["ke"]]

    def can_arrest(self, params):
        return True
