"""Where the decks live, their default variables, their hash, and their contact sets."""
import hashlib
import re
import shutil
from pathlib import Path

from dem_inputs.geometries import geometry_of

DECK_DIR = Path(__file__).resolve().parent
INCLUDES = ("in.build", "in.base_sparse", "in.base_standard", "in.read_initial", "in.settings", "in.contact", "in.output",
            "in.plate", "in.simple_shear_build")
# Variables the runner sets itself (file names, restart bookkeeping), not physics.
RUNNER_VARIABLES = ("inc", "restart_from", "append", "thermo_file", "px", "py")

CONTACT_SETS = {
    "project": {"gammat_gamman": 0.5},
    "silbert": {"gammat_gamman": 0.0},
    "ondem": {"gammat_gamman": 1.0},
}
"""Named contact sets: the deck variables each sets over the shared Hookean law (kn = 2e5
m g/d, kt = 2/7 kn, gamman = 50 sqrt(g/d) per reduced mass, mu = 0.5, dt = 1e-4 sqrt(d/g)).
They differ in the tangential damping gammat/gamman: `project` 0.5 (this project's runs
before the contact sets were named), `silbert` 0 (`gran/hooke/history 200000.0 NULL 50.0
NULL 0.5 0`, LAMMPS bench/in.chute, Silbert et al. 2001: the final 0 switches tangential
damping off), `ondem` 1 (MercuryDPM's SilbertPeriodic driver: tangential dissipation equal
to the normal one)."""

CONTACT_LAW = ("contact", "kn", "kt_kn", "gamman", "gammat_gamman", "mu", "damping")
"""The deck variables of the contact law (in.contact's pair_coeff): a run's contact set is
named only when every one of them is the set's, its own variables as CONTACT_SETS says and
the others at the decks' defaults (the shared law); any other value is "custom"."""

_VARIABLE = re.compile(r"^variable\s+(\w+)\s+index\s+(\S+)", re.MULTILINE)


def deck_path(deck):
    """Path of the deck file of `deck`: its deck_file in this folder, or where an absolute
    deck_file says.

    Parameters
    ----------
    deck : str
        A geometry's deck name (dem_inputs.geometries), e.g. "chute".

    Returns
    -------
    pathlib.Path
        The deck file.

    Raises
    ------
    ValueError
        `deck` is no registered geometry (the message names the choices).
    """
    return DECK_DIR / geometry_of(deck).deck_file


def defaults(deck):
    """The deck's `index` variables and their default values, as strings, in deck order.

    Parameters
    ----------
    deck : str
        A geometry's deck name.

    Returns
    -------
    dict of str to str
        {variable: default value as written in the deck}, in the deck's order; the units
        are the deck's (its comments: d, sqrt(d/g), steps, degrees, ...).

    Raises
    ------
    ValueError
        `deck` is no registered geometry.
    """
    return dict(_VARIABLE.findall(deck_path(deck).read_text()))


def contact_set(name):
    """The deck variables of a named contact set.

    Parameters
    ----------
    name : str
        A key of CONTACT_SETS ("project", "silbert", "ondem").

    Returns
    -------
    dict of str to float
        A copy of the set's deck variables, e.g. {"gammat_gamman": 0.5}.

    Raises
    ------
    ValueError
        `name` is not a contact set (the message names the choices).
    """
    if name not in CONTACT_SETS:
        raise ValueError(f"contact = {name!r} is not a contact set: one of {', '.join(CONTACT_SETS)}")
    return dict(CONTACT_SETS[name])


def contact_set_of(params, deck):
    """The name of the contact set that `params` match, or 'custom'.

    Parameters
    ----------
    params : dict
        Deck variables (typed, or strings as the deck writes them); a variable of the
        contact law (CONTACT_LAW) that is missing matches nothing.
    deck : str
        A geometry's deck name, whose defaults are the shared law.

    Returns
    -------
    str
        The first set in CONTACT_SETS whose every contact-law variable (its own, and the
        deck's defaults for the others: kn, gamman, mu, ...) equals its value in `params`,
        else "custom" (e.g. ``--contact ondem --set kn=1000``).
    """
    shared = defaults(deck)
    for name, values in CONTACT_SETS.items():
        law = {k: values.get(k, shared.get(k)) for k in CONTACT_LAW}
        if all(k in params and _same(params[k], v) for k, v in law.items()):
            return name
    return "custom"


def _same(value, other):
    """Whether two deck values are equal: as numbers when both read as one, else as text."""
    try:
        return float(value) == float(other)
    except (TypeError, ValueError):
        return str(value) == str(other)


def snapshot(deck, folder):
    """Copy the deck and its includes into `folder` and return the copied deck's path. A
    run reads its own copy: LAMMPS reads an input file as it goes, so editing the
    project's deck under a live run changed the lines it had not reached yet (seen: a
    simple-shear run failed at its end on a shifted `run ${steps} upto`).

    Parameters
    ----------
    deck : str
        A geometry's deck name.
    folder : str or pathlib.Path
        Where the copies go (created if missing); files of the same names are replaced.

    Returns
    -------
    pathlib.Path
        The copied deck (its includes beside it: pass the folder as ``-var inc``).

    Raises
    ------
    ValueError
        `deck` is no registered geometry.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(deck_path(deck), folder / deck_path(deck).name)
    for name in INCLUDES:
        shutil.copyfile(DECK_DIR / name, folder / name)
    return folder / deck_path(deck).name


def sha256(deck):
    """SHA-256 of the deck and every shared include, in a fixed order.

    Parameters
    ----------
    deck : str
        A geometry's deck name.

    Returns
    -------
    str
        The hex digest over the deck's bytes, then those of each of INCLUDES in order.

    Raises
    ------
    ValueError
        `deck` is no registered geometry.
    """
    digest = hashlib.sha256()
    for path in [deck_path(deck)] + [DECK_DIR / name for name in INCLUDES]:
        digest.update(path.read_bytes())
    return digest.hexdigest()
