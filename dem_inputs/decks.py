"""Where the decks live, their default variables, and their hash."""
import hashlib
import re
from pathlib import Path

DECK_DIR = Path(__file__).resolve().parent
DECKS = {"chute": "in.chute", "shear_gravity": "in.shear_gravity"}
INCLUDES = ("in.build", "in.settings", "in.output", "in.plate")
# Variables the runner sets itself (file names, restart bookkeeping), not physics.
RUNNER_VARIABLES = ("inc", "restart_from", "append", "thermo_file", "px", "py")

_VARIABLE = re.compile(r"^variable\s+(\w+)\s+index\s+(\S+)", re.MULTILINE)


def deck_path(deck):
    """Path of the deck file for `deck` ('chute' or 'shear_gravity')."""
    if deck not in DECKS:
        raise ValueError(f"deck must be one of {sorted(DECKS)}, got {deck!r}")
    return DECK_DIR / DECKS[deck]


def defaults(deck):
    """The deck's `index` variables and their default values, as strings, in deck order."""
    return dict(_VARIABLE.findall(deck_path(deck).read_text()))


def sha256(deck):
    """SHA-256 of the deck and every shared include, in a fixed order."""
    digest = hashlib.sha256()
    for name in (DECKS[deck],) + INCLUDES:
        digest.update((DECK_DIR / name).read_bytes())
    return digest.hexdigest()
