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

A new law is one module defining such a class; importing it registers it. A law from
another package is found through its entry point in the group ``rheo.laws``
(:func:`load_installed_laws`), or named as ``package.module:Class`` or
``path/to/file.py:Class`` (:func:`load_law`).
"""
import importlib
import importlib.metadata
import importlib.util
import sys
from pathlib import Path

ENTRY_POINT_GROUP = "rheo.laws"
"""The entry-point group of laws from other packages: ``name = "package.module:Class"``."""

LAWS = {}
"""Every registered rheology class by its ``name``, in the order they were defined."""


class Law:
    """Base of the rheologies: registers each subclass that defines ``name``.

    Attributes
    ----------
    name : str or None
        The law's key in :data:`LAWS`; None on a class that does not register.
    PARAMETERS : tuple of Parameter
        The declared parameters, in the order of the dataclass fields.
    HOMOGENEOUS : tuple of str
        The parameters that calibration fits on the homogeneous μ(I).
    FREE_LENGTH : str or None
        The parameter fitted on the held-out observable instead, or None.

    Raises
    ------
    ValueError
        When a subclass is defined with a ``name`` that a class of another module or
        qualified name already holds.
    """

    name = None
    PARAMETERS = ()
    HOMOGENEOUS = ()
    FREE_LENGTH = None

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "name" in cls.__dict__ and cls.name:
            taken = LAWS.get(cls.name)
            if taken is not None and _origin(taken) != _origin(cls):
                raise ValueError(f"law name {cls.name!r} of {_origin(cls)} is taken by {_origin(taken)}")
            LAWS[cls.name] = cls

    @classmethod
    def parameter(cls, name):
        """The declared Parameter called ``name`` (KeyError naming the law otherwise).

        Parameters
        ----------
        name : str
            The parameter's name, as in ``PARAMETERS``.

        Returns
        -------
        Parameter

        Raises
        ------
        KeyError
            If the law declares no parameter of that name.
        """
        for parameter in cls.PARAMETERS:
            if parameter.name == name:
                return parameter
        raise KeyError(f"{cls.name} has no parameter {name!r}")

    @classmethod
    def search_range(cls, name):
        """(low, high) that calibration searches for parameter ``name``.

        Parameters
        ----------
        name : str
            The parameter's name.

        Returns
        -------
        tuple of float
            ``Parameter.search``, in the parameter's own unit.

        Raises
        ------
        KeyError
            If the law declares no parameter of that name.
        ValueError
            If the parameter has no search range.
        """
        search = cls.parameter(name).search
        if search is None:
            raise ValueError(f"{cls.name}: parameter {name} has no search range (Parameter.search)")
        return search

    @classmethod
    def default(cls, name):
        """The dataclass default of parameter ``name``: calibration's starting value.

        Parameters
        ----------
        name : str
            A dataclass field of the law.

        Returns
        -------
        object
            The field's default, in the parameter's own unit.

        Raises
        ------
        KeyError
            If the law has no dataclass field of that name.
        """
        return cls.__dataclass_fields__[name].default


def _origin(cls):
    return f"{cls.__module__}.{cls.__qualname__}"


def load_law(spec):
    """Import the law named by ``spec`` (which registers it) and return its class: spec is
    ``package.module:Class`` or ``path/to/file.py:Class``. ValueError naming the spec for
    anything else.

    Parameters
    ----------
    spec : str
        ``package.module:Class`` or ``path/to/file.py:Class``.

    Returns
    -------
    type
        The :class:`Law` subclass, registered in :data:`LAWS`.

    Raises
    ------
    ValueError
        If the spec is malformed, names no module or file, its import raises, or the
        name is not a :class:`Law` with a ``name`` of its own.
    ImportError
        Left to the caller when the law's module imports a package that is not installed
        (a file's own folder is searched too, last: a module beside it is found).
    """
    where, sep, name = spec.rpartition(":")
    if not sep or not where or not name.isidentifier():
        raise ValueError(f"--law {spec}: expected package.module:Class or path/to/file.py:Class")
    module = _import_file(where, spec) if where.endswith(".py") else _import_module(where, spec)
    cls = getattr(module, name, None)
    if not (isinstance(cls, type) and issubclass(cls, Law) and cls.__dict__.get("name")):
        raise ValueError(f"--law {spec}: {where} has no class {name} that is a "
                         "rheo_model.law.Law with a name of its own")
    return cls


def _import_module(name, spec):
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as err:
        if err.name and name.startswith(err.name):
            raise ValueError(f"--law {spec}: no module named {err.name}") from None
        raise _needs(spec, name, err) from None
    except ImportError as err:
        raise _needs(spec, name, err) from None
    except Exception as err:
        raise _failed(spec, name, err) from None


def _needs(spec, where, err):
    """The ImportError of a law module that needs a package not installed, saying whose
    (``needed_by``: the CLI's environment message, exit 4, names it before the package)."""
    missing = ImportError(str(err), name=err.name)
    missing.needed_by = f"--law {spec}: {where} imports"
    return missing


def _failed(spec, where, err):
    """The one-line refusal of a law module that raised while it was imported."""
    return ValueError(f"--law {spec}: importing {where} failed: {type(err).__name__}: {err}")


def _import_file(path, spec):
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"--law {spec}: no such file {path}")
    module_name = f"rheo_law_{path.stem}"
    if module_name in sys.modules:
        return sys.modules[module_name]
    loader = importlib.util.spec_from_file_location(module_name, path)
    module = importlib.util.module_from_spec(loader)
    sys.modules[module_name] = module
    # its own folder is searched last (as a script's is first): a module beside the file
    # imports, without shadowing an installed one
    folder = str(path.resolve().parent)
    added = folder not in sys.path
    if added:
        sys.path.append(folder)
    try:
        loader.loader.exec_module(module)
    except ImportError as err:  # a package the law's module needs: the CLI says which is not installed
        del sys.modules[module_name]
        raise _needs(spec, path, err) from None
    except Exception as err:
        del sys.modules[module_name]
        raise _failed(spec, path, err) from None
    finally:
        if added:
            sys.path.remove(folder)
    return module


def load_installed_laws(warn=None):
    """Register the laws that installed packages declare in the entry-point group
    ``rheo.laws``. A plugin that fails to load is reported through ``warn(line)`` (the
    CLI's stderr) and skipped, so that one broken package does not stop every command.

    Parameters
    ----------
    warn : callable or None, optional
        Called with one line per plugin that failed; None skips failures silently.
    """
    for entry in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        try:
            loaded = entry.load()
            if isinstance(loaded, type) and not (issubclass(loaded, Law) and loaded.__dict__.get("name")):
                raise ValueError(f"{entry.value} is not a rheo_model.law.Law with a name of its own")
        except Exception as err:  # a third party's bug: said, not raised
            if warn is not None:
                warn(f"law {entry.name!r} ({entry.value}, entry point {ENTRY_POINT_GROUP}) "
                     f"not loaded: {type(err).__name__}: {err}")
