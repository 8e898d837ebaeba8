"""Cell-centred grid on a 1D domain [0, L] (lengths in d).

Nodes sit at cell centres, so no node lies on a boundary where the pressure may vanish
(the free surface of an incline); integrals use the midpoint rule, second-order for
smooth integrands.
"""
from dataclasses import dataclass

import numpy as np

MIN_RESOLUTION = 4.0
"""Fewest grid points per grain diameter accepted. The kernel of eq. 3.8 is a Gaussian in
(z − z')/d of standard deviation 1/√(2αb) with b = μ2 − |τ|/P the barrier; for the paper's
α = 3.3 and b down to ~0.1 it is ~1.2 d wide, and below 4 points per d the midpoint rule
misses its peak by more than 1 % (tests/test_solver_convergence.py measures the error)."""


@dataclass(frozen=True)
class Grid:
    """Cell centres ``z`` (in d) of ``n`` equal cells of width ``dz`` covering [0, length]."""

    length: float
    n: int

    @classmethod
    def with_resolution(cls, length, resolution):
        """At least ``resolution`` cells per d: n = ceil(length·resolution) cells, and never
        fewer than 2, so the cell width is length/n.

        Parameters
        ----------
        length : float
            The domain's length L, in d.
        resolution : float
            Grid points per d, at least ``MIN_RESOLUTION``.

        Returns
        -------
        Grid

        Raises
        ------
        ValueError
            If ``resolution`` is below ``MIN_RESOLUTION``.
        """
        if resolution < MIN_RESOLUTION:
            raise ValueError(
                f"resolution = {resolution} points per d is too coarse: it must be >= {MIN_RESOLUTION} "
                "to resolve the stress-fluctuation kernel of eq. 3.8")
        return cls(length, max(int(np.ceil(length * resolution - 1e-9)), 2))

    @property
    def dz(self):
        """The cell width length/n, in d."""
        return self.length / self.n

    @property
    def z(self):
        """The n cell centres (k + 1/2) dz, in d."""
        return (np.arange(self.n) + 0.5) * self.dz

    def integral_from_zero(self, f):
        """∫_0^{z_k} f dz at each cell centre z_k (midpoint rule, f given at centres).

        Parameters
        ----------
        f : numpy.ndarray
            The integrand at the n cell centres.

        Returns
        -------
        numpy.ndarray
            The n integrals, in f's unit times d.
        """
        return self.dz * (np.cumsum(f) - 0.5 * f)

    def integral_to_end(self, f):
        """∫_{z_k}^{L} f dz at each cell centre z_k.

        Parameters
        ----------
        f : numpy.ndarray
            The integrand at the n cell centres.

        Returns
        -------
        numpy.ndarray
            The n integrals, in f's unit times d.
        """
        return self.dz * (np.cumsum(f[::-1])[::-1] - 0.5 * f)
