"""The linear split-bottom cell (in.split_bottom): a layer of depth h (d) on a rough frozen
base cut into two halves that slide past each other at the relative speed v (√(gd)),
doubly periodic (x the shear direction, y across the splits at ly/4 and 3 ly/4), gravity
vertical, free surface. Its result is a field u_x(y, z) (validation.post.split_field), not a
depth profile; heights z are above the base's top layer."""
import math

from rheo_model import SplitBottomCell
from rheo_model.parameters import Parameter
from dem_inputs.geometries.base import BASE_FORCES, THERMO_COMMON, Column, Geometry, check_layer, require
from dem_inputs.geometries.derivations import DEFAULT_SEED, realization, settle_steps

SPLIT_TRAVEL = 16.0
"""d: the split-bottom's shortest steady window, in the halves' relative travel. The
watched half_vx fluctuates per distance sheared: in the H = 4 pilots (seeds 12345 and 2,
t = 25-400 at v = 0.04) its block means scatter by 4.8 % over 5 √(d/g) blocks, 3.7 % over
25 and 3.0 % over 50 (slow, partly anticorrelated wandering of the zone), so a window of
6 d (150 √(d/g), 19 per block) resolved its drift to about ±5 %, not the test's 2.5 %, and
a chance excursion read as 'drifting' (seed 2: +11.7 ± 2.2 % over its last 150). Over
16 d each of the test's 8 blocks spans 2 d of travel, beyond the wandering's scale."""


class SplitBottom(Geometry):
    """The linear split-bottom cell: deck ``in.split_bottom``, base halves moving at ±v/2
    (√(gd)) along x, splits at y = ly/4 and 3 ly/4 (d); steady when the drag on one half
    and the KE are. See :class:`Geometry` for the attributes."""
    deck, deck_file = "split_bottom", "in.split_bottom"
    thermo_columns = THERMO_COMMON + BASE_FORCES + (
        Column("split_fx", "x force of the grains on the +v/2 base half, m g"),
        Column("half_vx", "mean x velocity of the flowing grains above the +v/2 base half (ly/4 < y < 3 ly/4), sqrt(g d)"))
    cli_name, kind, queue = "split-bottom", "split_bottom", "split"
    case_numbers = tuple(Parameter(key, unit, low=0.0, high=math.inf) for key, unit in (
        ("v", "sqrt(g d)"), ("lx", "d"), ("ly", "d")))
    with_base = True
    measurement = "field"
    model = SplitBottomCell
    tests = ("split_bottom",)
    fluctuating = True
    """half_vx's block means scatter by 3-4 % at every block length from 2 to 40 d of travel
    (H = 4 d, seed 12345 over 48 d of travel at v = 0.04: no transient after the first 1 d,
    then excursions of -8 % over the last 8 d; v = 0.08 over 48 d: the drift's error 3.4 %):
    no run of the series resolves a drift to 2.5 %. A window is steady when it does not
    drift beyond 5 % by 2σ; the field's W over its blocks is the check on the scored
    quantity itself (validation.post.split_field W_surface_drift)."""

    FORMATION_DEPTHS = 1.0
    """The halves' travel before a steady window may start, in layer depths h: the zone forms
    over a travel of about the depth (the surface W per 2 d of travel, from the in-situ
    field: at H = 10 d it narrows from 5.0 to ~3.7 d over the first 8 d, at H = 6 over 2-4 d,
    at H = 4 no transient after the first 1 d)."""

    def judged_rows(self, rows, params):
        """The rows after FORMATION_DEPTHS h of the halves' travel, t ≥ FORMATION_DEPTHS h / v.

        Parameters
        ----------
        rows : dict of str to numpy.ndarray
            Thermo columns by name, with ``time`` (√(d/g)).
        params : dict
            The run's typed deck variables: ``h`` (d), ``v`` (√(gd)).

        Returns
        -------
        dict of str to numpy.ndarray
        """
        formed = rows["time"] >= self.FORMATION_DEPTHS * float(params["h"]) / float(params["v"])
        return {k: v[formed] for k, v in rows.items()}

    ZONE_CELL = 4.0
    """Each zone owns ly/2 of the box; its half-cell ly/4 (split to midway) must hold
    ZONE_CELL grain diameters at least and the base-free gap, before any zone is measured
    (the measured zone's own criterion, ly/4 ≥ 2 W, is checked on its fit:
    validation.post.split_field)."""

    def case(self, h, v, ly, steps, purpose, lx=8.0, seed=DEFAULT_SEED):
        """A case of kind ``split_bottom``: a layer of depth h (d) over base halves sliding
        at the relative speed v (√(gd)), in an lx × ly d doubly periodic box (two zones,
        ly/2 apart), realization ``seed`` (derivations.realization). Its steady window
        spans SPLIT_TRAVEL of the halves' relative travel, at least 30 √(d/g). Name
        split_h{h}_v{v}_L{ly}[_s{seed}].

        Parameters
        ----------
        h, v, ly : float
            d; √(gd); d.
        steps : int
            LAMMPS timesteps of the sheared stage (settling: settle_steps(h)).
        purpose : str
        lx : float, optional
            The box along the shear, d.
        seed : int, optional
            The realization.

        Returns
        -------
        dict
            The case.
        """
        tag, seeded = realization(seed)
        return {"name": f"split_h{h:g}_v{v:g}_L{ly:g}{tag}", "deck": self.deck, "purpose": purpose,
                "steady_window": max(30.0, SPLIT_TRAVEL / v),
                "overrides": {"h": h, "v": v, "lx": lx, "ly": ly, "settle_steps": settle_steps(h),
                              "steps": steps, **seeded}}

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
