"""Declared parameters of a rheology: name, meaning and allowed range.

Each law lists its parameters in a class attribute ``PARAMETERS`` (a tuple of
:class:`Parameter`, in the order of its dataclass fields). The law checks itself with
:func:`check_parameters`; the CLI builds its options from the same list, and calibration
takes each fitted parameter's search range from it (``search``).
"""
import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Parameter:
    """One parameter: ``name`` (the law's attribute and, with ``_`` as ``-``, its CLI flag),
    ``help`` (meaning and units), and either a numeric range from ``low`` to ``high``
    (open ends unless ``low_closed`` / ``high_closed``) or a tuple of allowed ``choices``;
    ``search``: the (low, high) range calibration searches when it fits this parameter
    (narrower than the allowed range: where a fit to DEM data can meaningfully land)."""

    name: str
    help: str
    low: float = -math.inf
    high: float = math.inf
    low_closed: bool = False
    high_closed: bool = False
    choices: tuple = ()
    search: tuple | None = None

    @property
    def flag(self):
        """The CLI option: ``--`` and the name with ``_`` as ``-``."""
        return "--" + self.name.replace("_", "-")

    @property
    def range(self):
        """The numeric range as text: '> 0', '>= 4', 'in (0, 1]'."""
        if self.high == math.inf:
            return f"{'>=' if self.low_closed else '>'} {self.low:g}"
        left, right = "[" if self.low_closed else "(", "]" if self.high_closed else ")"
        return f"in {left}{self.low:g}, {self.high:g}{right}"

    @property
    def allowed(self):
        """The allowed range as text, e.g. 'be > 0', 'lie in (0, 1]', 'be one of ...'."""
        if self.choices:
            return "be one of " + ", ".join(self.choices)
        return ("be " if self.high == math.inf else "lie ") + self.range

    def contains(self, value):
        """Whether ``value`` is allowed: one of ``choices``, or within the numeric range.

        Parameters
        ----------
        value : float or str
            A candidate value, in the parameter's own unit.

        Returns
        -------
        bool
        """
        if self.choices:
            return value in self.choices
        above = value >= self.low if self.low_closed else value > self.low
        below = value <= self.high if self.high_closed else value < self.high
        return bool(above and below)

    def check(self, value):
        """Raise ValueError naming the parameter and its range unless ``value`` is allowed.

        Parameters
        ----------
        value : float or str
            A candidate value, in the parameter's own unit.

        Raises
        ------
        ValueError
            If :meth:`contains` refuses ``value``.
        """
        if not self.contains(value):
            raise ValueError(f"{self.name} must {self.allowed}, got {value!r}")


def check_parameters(rheology):
    """Check every declared parameter of ``rheology`` (ValueError on the first bad one).

    Parameters
    ----------
    rheology : Law
        An instance whose class declares ``PARAMETERS``.

    Raises
    ------
    ValueError
        From :meth:`Parameter.check`, for the first parameter out of its range.
    """
    for parameter in type(rheology).PARAMETERS:
        parameter.check(getattr(rheology, parameter.name))


PHI = Parameter("phi", "volume fraction converting stresses in rho g d to I = gammadot/sqrt(phi P)",
                low=0.0, high=1.0, high_closed=True)
"""φ, shared by every law: stresses are in ρgd with ρ = φρp."""
