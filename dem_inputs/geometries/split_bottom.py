"""The linear split-bottom cell (in.split_bottom): a layer of depth h (d) on a rough frozen
base cut into two halves that slide past each other at the relative speed v (√(gd)),
doubly periodic (x the shear direction, y across the splits at ly/4 and 3 ly/4), gravity
vertical, free surface. Its result is a field u_x(y, z) (validation.post.split_field), not a
depth profile; heights z are above the base's top layer."""
from dem_inputs.geometries.base import Geometry, check_layer, require


class SplitBottom(Geometry):
    """The linear split-bottom cell: deck ``in.split_bottom``, base halves moving at ±v/2
    (√(gd)) along x, splits at y = ly/4 and 3 ly/4 (d); steady when the drag on one half
    and the KE are. See :class:`Geometry` for the attributes."""
    deck, deck_file = "split_bottom", "in.split_bottom"
    cli_name, kind, queue = "split-bottom", "split_bottom", "split"
    with_base = True
    measurement = "field"
    tests = ("split_bottom",)

    ZONE_CELL = 4.0
    """Each zone owns ly/2 of the box; its half-cell ly/4 (split to midway) must hold
    ZONE_CELL grain diameters at least and the base-free gap, before any zone is measured
    (the measured zone's own criterion, ly/4 ≥ 2 W, is checked on its fit:
    validation.post.split_field)."""

    def check(self, p):
        """v > 0 (√(gd)); 0 ≤ gap (d); ly/4 ≥ gap + ZONE_CELL (d); and the layer's variables
        (check_layer).

        Parameters
        ----------
        p : dict
            Typed deck variables of in.split_bottom.

        Raises
        ------
        ValueError
            The first variable out of its range.
        """
        require(p["v"] > 0, "v", p["v"], "v > 0 sqrt(g d) (the halves' relative speed)")
        require(p["gap"] >= 0, "gap", p["gap"], "gap >= 0 d")
        require(p["ly"] / 4 >= p["gap"] + self.ZONE_CELL, "ly", p["ly"],
                f"ly >= 4 (gap + {self.ZONE_CELL:g}) = {4 * (p['gap'] + self.ZONE_CELL):g} d "
                "(two zones, each in a half-cell of ly/4 beside its split)")
        check_layer(p)

    def watched(self, rows, params):
        """The mean x velocity of the grains above the +v/2 half, ``half_vx`` (√(gd)):
        it settles as the field u_x(y, z) does. Runs of the deck before it had that column
        are judged on the drag on that half, -split_fx (m g), and the KE per grain (m g d),
        which in quasi-static flow fluctuate too much for the steadiness test (the pilot's
        drag drifted -31 ± 23 % over its last 150 √(d/g)).

        Parameters
        ----------
        rows : dict of str to numpy.ndarray
            Thermo columns by name: ``half_vx`` (√(gd)), or ``split_fx`` (the x force of the
            grains on the +v/2 half, m g) and ``ke``.
        params : dict
            The run's typed deck variables (not used).

        Returns
        -------
        list of numpy.ndarray
        """
        if "half_vx" in rows:
            return [rows["half_vx"]]
        return [-rows["split_fx"], rows["ke"]]
