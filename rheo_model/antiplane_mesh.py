"""Linear triangles (P1 finite elements) on a regular (y, z) grid, for anti-plane flows
u_x(y, z) of a layer 0 ≤ z ≤ H: the mesh, the per-triangle gradient, and sparse assembly.

Nodes sit on the grid's vertices (the base z = 0 and the free surface z = H included, so
the surface profile is read off the top row). Each cell is cut along one diagonal, the
direction alternating like a chessboard ("union jack"), so that the mesh is its own mirror
image about every grid line: a solution that is odd or even about a vertical grid line in
the continuum is so on the mesh too, which is what makes the half-cell reduction of the
split-bottom cell exact (tests/test_antiplane.py). On right triangles the P1 stiffness of
the Laplacian is the five-point finite-difference stencil, an M-matrix.

Units: lengths in d; P in ρgd.
"""
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp


@dataclass(frozen=True)
class TriangleMesh:
    """``y`` (n_y nodes) and ``z`` (n_z nodes) in d; ``periodic``: y wraps (node n_y ≡ 0,
    period n_y·dy); ``triangles`` (n_t, 3) node indices, node index = j·n_y + i for (z_j, y_i);
    ``gradient`` (n_t, 2, 3): ∂φ_a/∂y and ∂φ_a/∂z of each triangle's three hat functions,
    d⁻¹; ``area`` of every triangle, d²; ``base_level`` and ``apex_level`` (n_t,): the z
    shared by two of a triangle's vertices and the z of the third, d."""

    y: np.ndarray
    z: np.ndarray
    periodic: bool
    triangles: np.ndarray
    gradient: np.ndarray
    area: float
    base_level: np.ndarray
    apex_level: np.ndarray

    @classmethod
    def on_grid(cls, y0, width, height, n_cells_y, n_cells_z, periodic=False, parity_origin=0):
        """The mesh of n_cells_y × n_cells_z cells over [y0, y0 + width] × [0, height].

        Parameters
        ----------
        y0, width, height : float
            The first node's y, the y extent (the period when ``periodic``), the layer's
            depth; in d.
        n_cells_y, n_cells_z : int
            Cells across y and z (at least 1 each; an even n_cells_y when periodic, so the
            diagonal pattern closes on itself).
        periodic : bool, optional
            Wrap y.
        parity_origin : int, optional
            The cell column whose diagonals start the pattern: the chessboard is
            (i − parity_origin + j) mod 2, so two meshes with the same origin line share
            their triangles there.

        Returns
        -------
        TriangleMesh
        """
        dy, dz = width / n_cells_y, height / n_cells_z
        n_y = n_cells_y if periodic else n_cells_y + 1
        i, j = np.meshgrid(np.arange(n_cells_y), np.arange(n_cells_z))
        i, j = i.ravel(), j.ravel()
        right = (i + 1) % n_y
        sw, se, nw, ne = j * n_y + i, j * n_y + right, (j + 1) * n_y + i, (j + 1) * n_y + right
        rising = (i - parity_origin + j) % 2 == 0  # diagonal from the cell's sw to its ne corner
        first = np.where(rising[:, None], np.stack([sw, se, ne], 1), np.stack([sw, se, nw], 1))
        second = np.where(rising[:, None], np.stack([sw, ne, nw], 1), np.stack([se, ne, nw], 1))
        triangles = np.concatenate([first, second])
        # local coordinates of the vertices (periodic wrap undone: offsets within one cell)
        cell_y = np.concatenate([i, i]) * dy
        cell_z = np.concatenate([j, j]) * dz
        offset_y = np.stack([_column_offset(triangles[:, a], n_y, np.concatenate([i, i])) for a in range(3)], 1) * dy
        offset_z = (triangles // n_y - np.concatenate([j, j])[:, None]) * dz
        gradient = _hat_gradients(cell_y[:, None] + offset_y, cell_z[:, None] + offset_z)
        zs = cell_z[:, None] + offset_z
        shared = np.median(zs, axis=1)  # two vertices share a level: the median is it
        apex = zs.sum(axis=1) - 2.0 * shared
        return cls(y0 + dy * np.arange(n_y), dz * np.arange(n_cells_z + 1), periodic, triangles,
                   gradient, 0.5 * dy * dz, shared, apex)

    @property
    def n_nodes(self):
        return self.y.size * self.z.size

    @property
    def dy(self):
        return float(self.y[1] - self.y[0])

    @property
    def dz(self):
        return float(self.z[1] - self.z[0])

    def node_grid(self, values):
        """Nodal values as an (n_z, n_y) array: row j is the height z_j."""
        return np.asarray(values).reshape(self.z.size, self.y.size)

    def gradients(self, values):
        """(n_t, 2): the constant gradient (∂/∂y, ∂/∂z) of the P1 field on each triangle."""
        return np.einsum("tka,ta->tk", self.gradient, values[self.triangles])

    def vertex_mean(self, values):
        """(n_t,): the mean of a nodal field over each triangle (the mean of its vertices)."""
        return values[self.triangles].mean(axis=1)

    def load(self, per_vertex):
        """Sum per-triangle, per-vertex contributions (n_t, 3) onto the nodes."""
        return np.bincount(self.triangles.ravel(), weights=per_vertex.ravel(), minlength=self.n_nodes)

    def flux_load(self, flux):
        """∫ flux·∇φ_i over the mesh for a per-triangle vector (n_t, 2): the weak divergence."""
        return self.load(self.area * np.einsum("tk,tka->ta", flux, self.gradient))

    @cached_property
    def _pattern(self):
        """The CSR structure of an assembled matrix and, for each of the n_t·9 local
        entries, its place in the CSR data array (so assembly is one bincount)."""
        rows = np.repeat(self.triangles, 3, axis=1).ravel()
        cols = np.tile(self.triangles, (1, 3)).ravel()
        n = self.n_nodes
        order = sp.csr_matrix((np.arange(1, rows.size + 1, dtype=float), (rows, cols)), shape=(n, n))
        order.sum_duplicates()
        key = rows * n + cols
        csr_keys = np.repeat(np.arange(n), np.diff(order.indptr)) * n + order.indices
        return order.indices, order.indptr, np.searchsorted(csr_keys, key)

    @cached_property
    def gradient_norm(self):
        """(n_t, 3): |∇φ_a| of each triangle's hat functions, d⁻¹."""
        return np.hypot(self.gradient[:, 0], self.gradient[:, 1])

    @cached_property
    def _products(self):
        """(n_t, 4, 9): ∂_kφ_a ∂_lφ_b for k, l in (y, z) and a, b the vertices."""
        g = self.gradient
        return np.einsum("tka,tlb->tklab", g, g).reshape(-1, 4, 9)

    def matrix(self, local):
        """The sparse n × n matrix assembled from per-triangle (n_t, 3, 3) blocks."""
        indices, indptr, place = self._pattern
        data = np.bincount(place, weights=local.ravel(), minlength=indices.size)
        return sp.csr_matrix((data, indices, indptr), shape=(self.n_nodes, self.n_nodes))

    def stiffness(self, tensor):
        """Σ_T |T| Bᵀ C B: the matrix of −∇·(C∇·) for a per-triangle coefficient C, a
        scalar (n_t,) or a 2 × 2 tensor (n_t, 2, 2)."""
        products = self._products
        if tensor.ndim == 1:
            local = tensor[:, None] * (products[:, 0] + products[:, 3])
        else:
            local = np.matmul(tensor.reshape(-1, 1, 4), products)[:, 0]
        return self.matrix(self.area * local)

    def lumped(self, per_triangle):
        """The diagonal Σ_{T∋i} |T|/3 c_T of a lumped mass matrix with coefficient c_T."""
        return self.load(np.repeat((self.area / 3.0) * per_triangle[:, None], 3, axis=1))

    def top_load(self, traction):
        """∫_{z=H} traction φ_i dy: a uniform traction (ρgd) on the top row, as nodal loads."""
        out = np.zeros(self.n_nodes)
        top = np.full(self.y.size, self.dy * traction)
        if not self.periodic:
            top[[0, -1]] *= 0.5
        out[-self.y.size:] = top
        return out


def _column_offset(nodes, n_y, column):
    """A vertex's y offset (0 or 1 cell) from its cell's left column, across a periodic wrap."""
    return (nodes % n_y - column) % n_y


def _hat_gradients(y, z):
    """(n_t, 2, 3) gradients of the three P1 hat functions of triangles with vertex
    coordinates y, z (n_t, 3)."""
    y1, y2, y3 = y.T
    z1, z2, z3 = z.T
    twice_area = (y2 - y1) * (z3 - z1) - (y3 - y1) * (z2 - z1)
    dy = np.stack([z2 - z3, z3 - z1, z1 - z2], 1) / twice_area[:, None]
    dz = np.stack([y3 - y2, y1 - y3, y2 - y1], 1) / twice_area[:, None]
    return np.stack([dy, dz], 1)


def mean_inverse_root(pressure_base, pressure_apex):
    """The mean of P^{-1/2} over a triangle on which P is linear, P = pressure_base on the
    edge shared by two vertices and pressure_apex at the third: 4(2a + b)/(3(a + b)²) with
    a = √P_apex, b = √P_base (exact; finite when P = 0 on one level, as on a free surface).

    Parameters
    ----------
    pressure_base, pressure_apex : numpy.ndarray
        P (ρgd) on the two levels, not both 0.

    Returns
    -------
    numpy.ndarray
        The mean of P^{-1/2}, (ρgd)^{-1/2}.
    """
    a, b = np.sqrt(pressure_apex), np.sqrt(pressure_base)
    return 4.0 * (2.0 * a + b) / (3.0 * (a + b) ** 2)
