"""The measurement descriptor and its registry: what a finished run of a geometry is
processed into (a geometry's ``measurement``, dem_inputs.geometries.base.Geometry), and what
every place that handles processed cases needs to know of it.

Following validation.scoring.families (and MDAnalysis's readers), a subclass of
:class:`Measurement` that defines ``kind`` is entered in :data:`MEASUREMENTS` under it when
the class is defined; the kinds are the modules of validation.post.measurements, which
importing validation.post registers. Its callers loop over the registry or look a kind up in it:
the campaign (validation.campaigns.jobs.process_case) and `rheo dem run` (rheo_cli.dem_cmd)
measure and write its file, the cases (validation.campaigns.dem_case.DemCase,
dataset.load_case, validation.scoring.pipeline.load_cases) read it, the dataset's index and
its tidy table (validation.campaigns.dataset, validation.dataset.export) and its schemas
(validation.dataset.schemas) take what it declares, a run's dump is opened with its
messages (validation.post.dumps), and `rheo dem` gets its command (rheo_cli.post_cmd).

Nothing here imports MDAnalysis: a kind's module imports its processing (which does) where
it is used. Units as in the data: lengths in d, velocities in √(gd), stresses in ρgd.
"""
from collections.abc import Callable
from dataclasses import dataclass

MEASUREMENTS = {}
"""Every registered measurement (an instance) by its kind, in definition order."""


@dataclass(frozen=True)
class Option:
    """One option of a measurement's `rheo dem` command.

    Attributes
    ----------
    flags : tuple of str
        Its flags, e.g. ("--bin",); the first names it in messages and gives its
        attribute of the parsed arguments (``--from-step``: ``from_step``).
    settings : dict
        argparse's add_argument keywords (type, default, action, help with its unit).
    limits : dict or None
        rheo_cli.output.check_number's range keywords (low, high, low_closed, integer,
        unit), checked before anything is read; None: no range.
    """

    flags: tuple
    settings: dict
    limits: dict | None = None

    @property
    def dest(self):
        """The option's attribute of the parsed arguments (argparse's dest)."""
        return self.flags[0].lstrip("-").replace("-", "_")


@dataclass(frozen=True)
class Command:
    """A measurement's own `rheo dem <reader>` command, built by rheo_cli.post_cmd: a
    positional RUN_DIR, its options, and --json (one JSON object on stdout).

    Attributes
    ----------
    help, description : str
        argparse's (the description with the units).
    options : tuple of Option
        In the order of the help and of the checks.
    run : callable
        ``run(args)``: the result (a dict) of the parsed arguments, once every option is
        within its limits.
    summary : callable
        ``summary(result)``: the text printed without --json.
    """

    help: str
    description: str
    options: tuple
    run: Callable
    summary: Callable


class Measurement:
    """What a finished run of a geometry is processed into. A subclass that defines ``kind``
    is registered (one instance) in :data:`MEASUREMENTS` when it is defined.

    Attributes
    ----------
    kind : str
        Its key: a geometry's ``measurement``, and the DemCase attribute that holds the
        file's content (``case.<kind>``).
    file : str
        The processed case's file (profile.json, bulk.json, field.json).
    schema : str
        Its JSON Schema in the dataset's schemas/ folder (validation.dataset.schemas).
    indent : int or None
        The JSON file's indentation (None: one line).
    reader : str or None
        The `rheo dem` sub-command that measures a run directory's dump into the file's
        content ("profile": `rheo dem profile`), named in messages; None: no dump is read.
    foreign_dumps : bool
        The reader also reads a dump without provenance, its geometry given (--geometry).
    origin : str or None
        For geometries without a depth profile (Geometry.profile None): the provenance
        geometry key of the LAMMPS z its heights are measured from (the base's top layer,
        ``z_base``); None: the geometry's profile gives it.
    written_by_run : bool
        `rheo dem run` writes the file after a finished run (:meth:`summary`,
        :meth:`missing`); otherwise the reader does.
    velocity : bool
        The content holds ``n_frames`` and a velocity ``u`` with its error ``u_err`` (lists,
        nested for a field): the dataset index's frames and error columns.
    quantities : tuple of str
        The quantities :meth:`rows` exports (the tidy table's ``quantity``).
    command : Command or None
        `rheo dem <reader>` as rheo_cli.post_cmd builds it; None: the CLI registers its
        own (`rheo dem profile`, rheo_cli.post_cmd.register_profile) or there is none.

    A second class of another module or qualified name taking a registered ``kind`` is a
    ValueError when it is defined.
    """

    kind = None
    file = None
    schema = None
    indent = None
    reader = None
    foreign_dumps = False
    origin = None
    written_by_run = False
    velocity = False
    quantities = ()
    command = None

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("kind"):
            taken = MEASUREMENTS.get(cls.kind)
            if taken is not None and _origin(type(taken)) != _origin(cls):
                raise ValueError(f"measurement kind {cls.kind!r} of {_origin(cls)} is taken by {_origin(type(taken))}")
            MEASUREMENTS[cls.kind] = cls()

    def measure(self, run_dir, record, rows, tol):
        """The file's content of a finished or arrested run, or None when it has none.

        Parameters
        ----------
        run_dir : str or pathlib.Path
            The run directory.
        record : dict
            Its provenance (a measure may add its verdict to ``record["steady"]``).
        rows : dict of str to numpy.ndarray
            Its thermo columns.
        tol : float
            The steady-state drift tolerance (a relative drift).

        Returns
        -------
        dict or None
            JSON-able by rheo_model.results.to_jsonable; None: not steady, or a drifting
            window.
        """
        raise NotImplementedError(f"measurement {self.kind} has no measure")

    def warning(self, content):
        """One sentence on what makes `content` suspect though written (the campaign and
        `rheo dem run` say it; the run's exit status is then 3), None by default."""
        return None

    def summary(self, content):
        """The one line `rheo dem run` prints of the content it wrote (after "<kind>: ")."""
        raise NotImplementedError(f"measurement {self.kind} is written by the run but has no summary")

    def missing(self, run_dir, record, rows):
        """(warning, exit status) of `rheo dem run` when :meth:`measure` gave no content:
        by default the run was not steady, its reader averages it anyway (status 0).

        Parameters
        ----------
        run_dir : pathlib.Path
        record : dict
            The run's provenance, as :meth:`measure` left it.
        rows : dict of str to numpy.ndarray
            Its thermo columns.

        Returns
        -------
        tuple of (str, int)
        """
        return (f"the run did not reach steady state: no {self.file} (run longer, --until-steady, "
                f"or `rheo dem {self.reader} {run_dir} --allow-unsteady`)", 0)

    def rows(self, content):
        """The tidy table's rows of one case's content (validation.dataset.export): dicts
        with ``quantity`` (one of :attr:`quantities`), ``value``, ``error``, ``unit`` and, for
        a quantity along a coordinate, ``coordinate`` and ``z`` (d); none by default."""
        return ()

    def __repr__(self):
        return f"<measurement {self.kind}: {self.file}>"


def steady_start(record):
    """The steady window's first step (LAMMPS timestep) of a finished steady run, else None.

    Parameters
    ----------
    record : dict
        A run's provenance.

    Returns
    -------
    int or None
    """
    steady = record.get("steady") or {}
    return steady.get("from_step") if record.get("status") == "finished" and steady.get("reached") else None


def _origin(cls):
    return f"{cls.__module__}.{cls.__qualname__}"
