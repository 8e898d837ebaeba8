"""The `rheo model` commands of the continuum geometries that bring their own: one module a
geometry, each with ``register_cli(sub)``, which adds its command (its options, its checks,
its output) to ``sub``, the sub-parsers of `rheo model`. Every module of this package is
registered, in the order of their names, so that a new geometry's command is one new module
here and nothing else (as the laws, the DEM geometries and the test families are)."""
import importlib
import pkgutil


def register_all(sub):
    """Add every module's commands to `sub` (argparse's sub-parsers of `rheo model`), in the
    order of the modules' names.

    Parameters
    ----------
    sub : argparse._SubParsersAction
    """
    for name in sorted(m.name for m in pkgutil.iter_modules(__path__)):
        importlib.import_module(f"{__name__}.{name}").register_cli(sub)
