"""Entry point of the `rheo` console script.

Each part of the project registers its own sub-commands; this module wires them and is
the CLI's error boundary: no traceback reaches the user. Every error is one line on
stderr, ``rheo: error: ...`` (what was wrong, which parameter or file, the allowed
range), and an exit status (README.md, "Exit status"):

    0  done
    1  an internal error (a bug): one line, and RHEO_TRACEBACK=1 shows the traceback
    2  bad input: a parameter out of range, a file or folder that is missing, of the
       wrong kind or not writable, a file that cannot be read as what it should be
    3  a run or computation failed (a DEM run failed, a solver did not converge) or was
       interrupted (Ctrl-C, SIGTERM or SIGUSR2, a SLURM job's time-limit warning: every
       command stops as on Ctrl-C, keeping the previous output; `rheo dem run --resume`
       continues a run)
    4  the environment: a missing optional dependency (LAMMPS, MDAnalysis: the [dem]
       extra), not enough memory, a disk error
"""
import argparse
import errno
import os
import signal
import sys
from pathlib import Path

from rheo_cli.status import EXIT_BAD_INPUT, EXIT_ENVIRONMENT, EXIT_FAILED, EXIT_INTERNAL

# Only the standard library above: main() holds the stopping signals before the parts
# (numpy, scipy, matplotlib: seconds on a loaded machine) are imported.


class _StoreOnce(argparse._StoreAction):
    """argparse's "store" for an option that may be given once: a second ``--h 5`` after
    ``--h 10`` is a usage error, not the last one silently kept."""

    def __call__(self, parser, namespace, values, option_string=None):
        given = parser.__dict__.setdefault("_given", set())
        if self.option_strings and self.dest in given:
            def shown(value):
                return " ".join(map(str, value)) if isinstance(value, (list, tuple)) else str(value)
            old, new = shown(getattr(namespace, self.dest)), shown(values)
            several = f", with every value after it ({option_string} {old} {new})" if self.nargs in ("+", "*") else ""
            raise argparse.ArgumentError(self, f"given twice ({old}, then {new}): give it once{several}")
        given.add(self.dest)
        super().__call__(parser, namespace, values, option_string)


def _float(text):
    """float(text), without Python's digit separators: "--theta 2_4" is a typo (2.4?), not
    24 ("invalid float value: '2_4'")."""
    if "_" in text:
        raise ValueError(text)
    return float(text)


def _int(text):
    """int(text), without digit separators, as `_float`: "--steps 10_00" is a typo, not
    1000 ("invalid int value: '10_00'"); case tables (TOML) keep 1_000_000."""
    if "_" in text:
        raise ValueError(text)
    return int(text)


class Parser(argparse.ArgumentParser):
    """argparse with usage errors on one line (exit status 2, as argparse's own), an option
    that takes a value refused when it is given twice (_StoreOnce: every "store" option of
    every sub-command, whose parsers are Parsers too), and numbers without '_' (_float, _int)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.register("action", None, _StoreOnce)
        self.register("action", "store", _StoreOnce)
        self.register("type", float, _float)  # every type=float option (argparse's registry)
        self.register("type", int, _int)

    def parse_known_args(self, args=None, namespace=None):
        """argparse's, each parse starting with no option given (see _StoreOnce).

        Parameters
        ----------
        args : list of str, optional
        namespace : argparse.Namespace, optional

        Returns
        -------
        (argparse.Namespace, list of str)
        """
        self._given = set()
        return super().parse_known_args(args, namespace)

    def error(self, message):
        """Print the usage error as one line and exit with status 2.

        Parameters
        ----------
        message : str
            argparse's message.

        Raises
        ------
        SystemExit
            With EXIT_BAD_INPUT.
        """
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser():
    """The `rheo` parser, with every part's sub-commands registered.

    Returns
    -------
    Parser
    """
    from rheo_cli import campaign_cmd, data_cmd, dem_cmd, model_cmd, post_cmd, validate_cmd

    parser = Parser(
        prog="rheo",
        description="Non-local rheology of dense granular flows: model, DEM runs, validation. "
                    "Exit status: 0 done, 1 internal error, 2 bad input, 3 a run failed or "
                    "was interrupted, 4 environment (missing LAMMPS/MDAnalysis, memory).",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    model_cmd.register(commands)
    dem = dem_cmd.register(commands)
    post_cmd.register_dem(dem)
    campaign_cmd.register(dem)
    validate_cmd.register(commands)
    data_cmd.register(commands)
    return parser


def _chosen_actions(parser, args):
    """The argparse actions of the sub-command that `args` were parsed for."""
    actions = []
    while parser is not None:
        nxt = None
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                nxt = action.choices.get(getattr(args, action.dest, None))
            else:
                actions.append(action)
        parser = nxt
    return actions


def _label(action):
    return action.option_strings[-1] if action.option_strings else (action.metavar or action.dest)


def _path_parameter(filename, parser, args):
    """(label, value) of the command-line path that `filename` is or lies inside (the
    most specific one), e.g. ('--out', 'runs/x'); None if it is none of them."""
    if filename is None or args is None:
        return None
    try:
        target = Path(os.fsdecode(filename)).absolute()
    except (TypeError, ValueError):
        return None
    best = None
    for action in _chosen_actions(parser, args):
        values = getattr(args, action.dest, None)
        for value in values if isinstance(values, (list, tuple)) else [values]:
            if not isinstance(value, (str, os.PathLike)):
                continue
            given = Path(value).absolute()
            if (given == target or given in target.parents) and (
                    best is None or len(given.parts) > len(best[2].parts)):
                best = (_label(action), os.fsdecode(value), given)
    return best[:2] if best else None


WHAT = {errno.ENOTDIR: "not a folder", errno.EISDIR: "a folder, not a file",
        errno.EACCES: "permission denied", errno.EPERM: "operation not permitted",
        errno.EROFS: "read-only file system", errno.ENOENT: "no such file or folder",
        errno.EEXIST: "already exists", errno.ENOSPC: "no space left on the device"}


def _os_message(err, parser, args):
    """One line for an OSError: the parameter it comes from, the path, what is wrong."""
    if err.strerror is None or err.filename is None:  # the project's own message
        return str(err)
    name = os.fsdecode(err.filename)
    what = WHAT.get(err.errno, err.strerror)
    if err.errno == errno.ENOTDIR:
        blocker = next((p for p in Path(name).parents if p.is_file()), None)
        if blocker is not None:
            what = f"{blocker} is a file, not a folder"
    found = _path_parameter(name, parser, args)
    if found is None:
        return f"{name}: {what}"
    label, value = found
    where = "" if Path(value).absolute() == Path(name).absolute() else f" (at {name})"
    return f"{label} {value}: {what}{where}"


def classify(err, parser=None, args=None):
    """(exit status, one-line message) for an exception that reached the boundary: by its
    project type (dem_inputs.engine.errors, rheo_model.errors), an OSError by its errno, and a
    builtin ValueError or RuntimeError only when the project raised it on purpose
    (errors.deliberate); anything else is a bug (status 1, with the hint to report it).

    Parameters
    ----------
    err : BaseException
        The exception, with its traceback.
    parser : argparse.ArgumentParser, optional
        The parser, to name the option a path came from.
    args : argparse.Namespace, optional
        The parsed arguments.

    Returns
    -------
    status : int
        One of the exit statuses of the module doc.
    message : str
    """
    if isinstance(err, KeyboardInterrupt):  # before the parts' imports, which it may have cut short
        return EXIT_FAILED, f"interrupted ({err or 'SIGINT'})"
    from dem_inputs.engine.errors import BadInput, RunFailed, Unavailable, deliberate
    from rheo_model.errors import ConvergenceError, ModelValidityError

    if isinstance(err, Unavailable):
        return EXIT_ENVIRONMENT, str(err)
    if isinstance(err, ImportError):
        return EXIT_ENVIRONMENT, _missing_package(err)
    if isinstance(err, MemoryError):
        return EXIT_ENVIRONMENT, (f"not enough memory for this input ({err or 'MemoryError'}): "
                                  "ask for a smaller problem (a thinner layer, a coarser grid)")
    if isinstance(err, (FileNotFoundError, FileExistsError, NotADirectoryError,
                        IsADirectoryError, PermissionError)):
        return EXIT_BAD_INPUT, _os_message(err, parser, args)
    if isinstance(err, OSError):
        return EXIT_ENVIRONMENT, _os_message(err, parser, args)
    if isinstance(err, (BadInput, ModelValidityError)):
        return EXIT_BAD_INPUT, str(err)
    if isinstance(err, (RunFailed, ConvergenceError)):
        return EXIT_FAILED, str(err)
    if deliberate(err):  # a module that still raises the builtin types on purpose
        return (EXIT_BAD_INPUT if isinstance(err, ValueError) else EXIT_FAILED), str(err)
    return EXIT_INTERNAL, (f"internal error (a bug: please report it; RHEO_TRACEBACK=1 shows "
                           f"the traceback): {type(err).__name__}: {err}")


def _missing_package(err):
    """The message of an ImportError: the package not installed (with the extra that brings
    LAMMPS, MPICH or MDAnalysis), and whose import needed it where that is known (a --law
    plug-in's: rheo_model.law sets ``needed_by``)."""
    name = getattr(err, "name", None) or str(err)
    extra = " (pip install -e '.[dem]')" if name and name.split(".")[0] in (
        "MDAnalysis", "lammps", "mpich") else ""
    if getattr(err, "needed_by", None):
        return f"{err.needed_by} a package that is not installed: {name}{extra}"
    return f"a required package is not installed: {name}{extra}"


def one_line(text):
    """`text` with every run of whitespace (newlines included) as one space.

    Parameters
    ----------
    text : object
        Converted with str().

    Returns
    -------
    str
    """
    return " ".join(str(text).split())


STOPPING_SIGNALS = (signal.SIGTERM, signal.SIGUSR2)
"""Signals every command stops on as on Ctrl-C (a KeyboardInterrupt that names them):
SIGTERM (`kill`, a session ending; background jobs ignore SIGINT) and SIGUSR2 (a SLURM
job's time-limit warning). The DEM runner installs its own while it watches LAMMPS."""

RETRY_S = 0.05
"""How soon a signal that came during an import is delivered again (s)."""

_finished = []
"""Non-empty once the sub-command has returned its status: a signal then is too late to
stop anything (its output is complete) and is ignored, in the interpreter's exit too."""


def _importing(frame):
    """Whether `frame` or a caller is the import machinery: a module (numpy's or scipy's C
    extensions included) is half-initialised, and an exception raised there can leave the
    interpreter unable to report it, or to exit with its status."""
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


def _interrupt(signum, frame):
    """A stopping signal (or Ctrl-C) raises KeyboardInterrupt naming it, once no import
    is under way (else it comes again RETRY_S later); after the first, the stopping signals
    are ignored so that the clean-up it starts (a stage removed, jobs stopped) is not cut
    short (a second Ctrl-C still raises)."""
    import threading

    if _finished:
        return
    if _importing(frame):
        later = threading.Timer(RETRY_S, os.kill, (os.getpid(), signum))
        later.daemon = True
        later.start()
        return
    if signum != signal.SIGINT:
        for other in STOPPING_SIGNALS:
            signal.signal(other, signal.SIG_IGN)
    raise KeyboardInterrupt(signal.Signals(signum).name)


def main(argv=None):
    """Run the `rheo` command line: parse, run the sub-command, turn any error into one line
    on stderr and an exit status.

    Parameters
    ----------
    argv : list of str, optional
        The arguments; default sys.argv[1:].

    Returns
    -------
    int
        The exit status (module doc): the sub-command's, 0 when it returns None.
    """
    import threading

    held = threading.current_thread() is threading.main_thread()  # signal handlers: main thread only
    _finished.clear()
    previous = ({signum: signal.signal(signum, _interrupt) for signum in (signal.SIGINT, *STOPPING_SIGNALS)}
                if held else {})
    try:
        return _run(argv)
    finally:  # main(argv) called in-process (tests, a notebook) leaves the caller's handlers;
        if argv is not None:
            for signum, handler in previous.items():
                signal.signal(signum, handler)
        elif held:  # the command line's own process: its work is over, so a signal from here
            # to its exit (when Python resets every handler to the default) stays pending
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, *STOPPING_SIGNALS})


def _run(argv):
    """main() inside its signal handlers: parse, run, and the error boundary."""
    parser, args = None, None
    try:
        from rheo_model.law import load_installed_laws

        load_installed_laws(warn=lambda line: print(f"rheo: warning: {line}", file=sys.stderr))
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as done:  # --help (0) or a usage error (2, printed by Parser.error)
            return done.code if isinstance(done.code, int) else EXIT_BAD_INPUT
        status = args.func(args) or 0
        _finished.append(status)
        return status
    except BaseException as err:  # the boundary: everything, Ctrl-C included
        if isinstance(err, SystemExit):
            raise
        if isinstance(err, BrokenPipeError):  # the reader of stdout left (`| head`): not an error
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second one at exit
            return 0
        if os.environ.get("RHEO_TRACEBACK"):
            import traceback

            traceback.print_exc()
        code, message = classify(err, parser, args)
        print(f"rheo: error: {one_line(message)}", file=sys.stderr)
        return code


if __name__ == "__main__":
    sys.exit(main())
