"""What every case kind derives the same way, for the kinds of validation.campaigns.cases
and those the descriptors own (Geometry.case): the timestep, the settling steps of a
layer, the realization a seed draws. Units: lengths in d, times in √(d/g); steps are
LAMMPS timesteps."""

DT = 1e-4
"""√(d/g): the decks' default timestep."""

DEFAULT_SEED = 12345
"""The decks' default ``seed`` (in.chute, in.shear_gravity): the realization every case
was run on before issue #29. A seed draws one realization: the base (seed + 2), the
packing (seed) and the diameters (seed) in in.build and in.base_standard."""


def settle_steps(h):
    """Settling steps: the top grains fall ~2h d from the pour, t ≈ 2√h + 4 √(d/g) at
    dt = 1e-4, with a 1.5 safety factor.

    Parameters
    ----------
    h : float
        The layer's nominal thickness, d.

    Returns
    -------
    int
        LAMMPS timesteps (of DT).
    """
    return int(1.5 * (2 * h ** 0.5 + 4) / DT)


def realization(seed):
    """The name tag and deck variables of realization ``seed``: ("", {}) for DEFAULT_SEED
    (the names and set-ups of the cases run before realizations were an axis), else
    ("_s{seed}", {"seed": seed}).

    Parameters
    ----------
    seed : int
        A positive integer (LAMMPS random seeds).

    Returns
    -------
    tuple of (str, dict)
    """
    return ("", {}) if seed == DEFAULT_SEED else (f"_s{seed}", {"seed": seed})
