"""The registry of rheologies: a law class registers itself by defining a ``name``.

Following MDAnalysis's readers (a class attribute fills the registry when the class is
defined), every subclass of :class:`Law` with a ``name`` of its own is entered in
:data:`LAWS` under that name. A law owns its facts:

- ``PARAMETERS``: its :class:`~rheo_model.parameters.Parameter` list (ranges, and the
  ``search`` range of those that calibration fits);
- ``HOMOGENEOUS``: the parameters of its homogeneous μ(I) that calibration fits on the DEM
  material's simple shear (their starting values are the dataclass defaults);
- ``FREE_LENGTH``: a length that the homogeneous μ(I) may leave undetermined, fitted
  instead on the held-out observable (the DEM stopping height), or None.

A new law is one module defining such a class; importing it registers it.
"""

LAWS = {}
"""Every registered rheology class by its ``name``, in the order they were defined."""


class Law:
    """Base of the rheologies: registers each subclass that defines ``name``."""

    name = None
    PARAMETERS = ()
    HOMOGENEOUS = ()
    FREE_LENGTH = None

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "name" in cls.__dict__ and cls.name:
            LAWS[cls.name] = cls

    @classmethod
    def parameter(cls, name):
        """The declared Parameter called ``name`` (KeyError naming the law otherwise)."""
        for parameter in cls.PARAMETERS:
            if parameter.name == name:
                return parameter
        raise KeyError(f"{cls.name} has no parameter {name!r}")

    @classmethod
    def search_range(cls, name):
        """(low, high) that calibration searches for parameter ``name``."""
        search = cls.parameter(name).search
        if search is None:
            raise ValueError(f"{cls.name}: parameter {name} has no search range (Parameter.search)")
        return search

    @classmethod
    def default(cls, name):
        """The dataclass default of parameter ``name``: calibration's starting value."""
        return cls.__dataclass_fields__[name].default
