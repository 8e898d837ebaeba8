"""A test family: one comparison of every law with the DEM (the concave profile, the
stopping height, ...), its cases, metrics, figure, report section and verdict phrase in
one class.

Following rheo_model.law, a subclass of :class:`Family` that defines ``name`` is entered
in :data:`FAMILIES` when the class is defined; a family from another package is found
through its entry point in the group ``rheo.families`` (:func:`load_installed_families`).
The pipeline (validation.scoring.pipeline) hands each family its cases, the laws and the
DEM evidence it declares it needs; the family returns metrics and the data its figure and
section are drawn from (comparison.json: JSON types only). Units as in the data: lengths
in d, velocities in √(gd), stresses in ρgd, angles in degrees.
"""
import importlib.metadata
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dem_inputs.geometries import geometry_of
from validation.scoring.realizations import Realizations

FAMILIES = {}
"""Every registered family (an instance) by its name, the metric family key
(Metric.family), in definition order."""
ENTRY_POINT_GROUP = "rheo.families"
"""The entry-point group of families from other packages: ``name = "package.module:Class"``."""


@dataclass(frozen=True)
class Dataset:
    """The DEM cases as the families choose from them.

    Attributes
    ----------
    every : list of DemCase
        Every case loaded.
    series : list of DemCase
        The scored series: the chute and plate cases of one material and one base
        (validation.scoring.law_sets.series).
    """

    every: list
    series: list


@dataclass(frozen=True)
class Scoring:
    """What a family's score gets beside its cases and laws.

    Attributes
    ----------
    density : callable
        density(μ) = φ/φu of the material's layers at stress ratio μ (tanθ on a chute; no
        argument: the material's at its own state), 1 off the calibration's material.
    evidence : dict
        {family name: its DEM evidence (Family.evidence)} for the names in its ``needs``.
    realizations : validation.scoring.realizations.Realizations
        The realization axis: a family groups its cases into ensembles and takes each
        ensemble's value with its realization term there (default: no hstop known, so
        the spread model, where fitted, is read at its reference h/hstop).
    """

    density: Callable
    evidence: dict = field(default_factory=dict)
    realizations: Realizations = field(default_factory=lambda: Realizations({}))


@dataclass(frozen=True)
class Drawing:
    """How a family's figures draw the laws: ``laws`` (their names, legend order),
    ``parameters`` (their set's label, "calibrated" or "paper") and ``held_out`` (the names
    of the metrics that fitted a parameter, marked on the figures)."""

    laws: list
    parameters: str
    held_out: list = field(default_factory=list)


class Family:
    """A test family. A subclass that defines ``name`` is registered (one instance) in
    :data:`FAMILIES` when it is defined.

    Attributes
    ----------
    name : str
        The metric family key (Metric.family), in results.json, the leaderboard and the
        report.
    title : str
        The test as the verdict and the leaderboard name it, e.g. "concave profiles (fig. 7)".
    headline : tuple
        (Metric.quantity, short name) of the quantity whose model/DEM ratio the verdict
        quotes; quantity None: every non-trend metric of the family.
    needs : tuple of str
        The families whose DEM evidence (:meth:`evidence`) its :meth:`score` reads.

    A second class of another module or qualified name taking a registered ``name`` is a
    ValueError when it is defined.
    """

    name = None
    title = None
    headline = (None, None)
    needs = ()

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("name"):
            taken = FAMILIES.get(cls.name)
            if taken is not None and _origin(type(taken)) != _origin(cls):
                raise ValueError(f"family name {cls.name!r} of {_origin(cls)} is taken by {_origin(type(taken))}")
            FAMILIES[cls.name] = cls()

    def cases(self, dataset):
        """The cases this family scores: by default those of the scored series whose
        geometry lists it (dem_inputs Geometry.tests).

        Parameters
        ----------
        dataset : Dataset

        Returns
        -------
        list of DemCase
        """
        return [case for case in dataset.series if scored_by(case, self.name)]

    def evidence(self, cases):
        """The DEM side of the test that other families (and the calibration's held-out
        fit) may read, from its `cases` alone: None by default.

        Parameters
        ----------
        cases : list of DemCase
            :meth:`cases`'.
        """
        return None

    def score(self, cases, rheologies, scoring):
        """(metrics, data) of every law on `cases`.

        Parameters
        ----------
        cases : list of DemCase
            :meth:`cases`'.
        rheologies : dict
            {law: rheology}.
        scoring : Scoring

        Returns
        -------
        metrics : list of Metric
        data : dict or list
            What its figure and section are drawn from (JSON types).
        """
        raise NotImplementedError(f"family {self.name} has no score")

    def figure(self, data, folder, drawing):
        """Draw its PNGs into `folder` from `data` (as read back from comparison.json);
        {title: path} of those drawn, none by default.

        Parameters
        ----------
        data : dict or list
            :meth:`score`'s data.
        folder : pathlib.Path
        drawing : Drawing

        Returns
        -------
        dict
        """
        return {}

    def captions(self, data):
        """{figure title: Markdown lines under it}; none by default."""
        return {}

    def section(self, data, figures):
        """Its report section: each figure of `figures` ({title: path}, :meth:`figure`'s)
        under a heading, with its captions.

        Returns
        -------
        list of str
        """
        captions = self.captions(data)
        return [line for title, path in figures.items() for line in
                [f"## {title}", "", f"![{title}](figures/{Path(path).name})", ""] + captions.get(title, [])]

    def phrase(self, metrics):
        """'<headline> model/DEM median (range)' of a law's metrics of this family (those
        with a tolerance, a model value and a non-zero DEM value), '' without one.

        Parameters
        ----------
        metrics : list of dict
            One law's, one parameter set's.

        Returns
        -------
        str
        """
        quantity, label = self.headline
        ratios = [m["model"] / m["dem"] for m in metrics if m["tolerance"] is not None and m["model"] is not None
                  and m["dem"] and (quantity is None or m["quantity"] == quantity)]
        if not ratios:
            return ""
        lo, mid, hi = np.percentile(ratios, [0, 50, 100])
        return f"{label or self.name} model/DEM {mid:.2f}" + (f" ({lo:.2f}-{hi:.2f})" if len(ratios) > 1 else "")


def scored_by(case, family):
    """Whether the metric family is measured on the geometry of a run (its deck).

    Parameters
    ----------
    case : DemCase
        A run (validation.campaigns.dem_case).
    family : str
        A metric family (a key of FAMILIES).

    Returns
    -------
    bool
    """
    return geometry_of(case.deck).scored_by(family)


def _origin(cls):
    return f"{cls.__module__}.{cls.__qualname__}"


def load_installed_families():
    """Register the families that installed packages declare in the entry-point group
    ``rheo.families`` (importing a family's module registers it).

    Raises
    ------
    ValueError
        One line naming the first plug-in that failed to load, its entry point and why
        (the CLI's exit status 2): a report silently without an installed family would
        pass for a complete one.
    """
    for entry in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        try:
            loaded = entry.load()
            if isinstance(loaded, type) and not (issubclass(loaded, Family) and loaded.__dict__.get("name")):
                raise ValueError(f"{entry.value} is not a validation.scoring.families.Family with a name of its own")
        except Exception as err:  # a third party's bug: one line, not a traceback
            raise ValueError(f"family plug-in {entry.name!r} ({entry.value}, entry point {ENTRY_POINT_GROUP}) "
                             f"failed to load: {type(err).__name__}: {err}") from None
