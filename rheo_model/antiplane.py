"""Steady anti-plane flow u_x(y, z) of a layer 0 ≤ z ≤ H under gravity, driven through its
base: the continuum solver of the linear split-bottom cell (:class:`SplitBottomCell`).

Equations (units: lengths in d, u in √(gd), rates in √(g/d), stresses in ρgd):

    0 = ∂τ_xy/∂y + ∂τ_xz/∂z,   P(z) = p_top + φ̂ (H − z)   (lithostatic, φ̂ = ``density``)

with τ = (τ_xy, τ_xz) along ∇u, |τ| = μ P, γ̇ = |∇u| (the equivalent shear rate of an
anti-plane flow, √(2D':D')), I = γ̇/√(φP). Each law's 2D form is an entry of
:data:`ANTIPLANE_FORMS`, registered by defining a subclass of :class:`AntiplaneForm`:

- ``local`` (:class:`LocalForm`): τ = μ(I) P ∇u/√(|∇u|² + ε²), μ(I) the law's own
  ``friction``. ε (√(g/d), :data:`DEFAULT_REGULARISATION` × V/d unless given) turns the
  rigid zones, where the law is undetermined, into a very viscous fluid (viscosity
  μs P/ε); below the zone the flow is independent of ε once ε ≪ V/W
  (tests/test_antiplane.py). τ = ∂Φ/∂(∇u) with Φ convex, so the discrete problem is a
  convex minimisation and Newton's method with its exact Hessian converges.
- ``ngf`` (:class:`FluidityForm`): NGF (:mod:`rheo_model.ngf`) in 2D, τ = (P/g)∇u
  (γ̇ = μg), and the fluidity equation A²∇²g − (μs − μ)g − bμg²/√(φP) = 0. With μg = γ̇
  it reads A²∇²g − (μs + bγ̇/√(φP)) g + γ̇ = 0, linear in g at given γ̇. Boundary
  conditions: the law's ``bc``, as in 1D: with dirichlet-base g = 0 on the rough base
  (the same rough base as the incline's, so A keeps the meaning it has where it is fitted,
  on hstop), g' = 0 with zero-flux; ∂g/∂n = 0 on the free surface (and under a plate)
  in both. The symmetry lines of the half cell get ∂g/∂y = 0 (g, like P and μ, is even
  about them): they are not a choice.
- ``nonlocal`` (:class:`UndefinedForm`): the self-activated model has no 2D form here; a
  solve raises :class:`GeometryNotDefined` with the reason.

Discretisation: linear triangles on the (y, z) grid (:mod:`rheo_model.antiplane_mesh`),
u (and g) at the nodes, γ̇, P and the coefficients per triangle (P at its centroid, exact
for P linear; for NGF the exact triangle mean of P^{-1/2}, finite where P = 0 on the free
surface, as in 1D); the lumped mass matrix for NGF's zeroth-order terms keeps its matrix an
M-matrix, so g ≥ 0. Dirichlet nodes: the base (the base velocity; a node on a split line
takes the mean of the two halves, 0) and, in the half cell, the split's vertical line u = 0.
The local law: Newton's method (exact Hessian; μ'(I) by a central difference of the law's
``friction``) with backtracking on the residual's 2-norm; NGF: Picard iteration. Both stop when the largest nodal residual is at most
``rtol`` times the largest sum of the absolute contributions to a nodal residual (the size of
its terms). The local law starts from the Newtonian flow (viscosity P) and lowers ε tenfold
per stage from V/d; NGF alternates its two linear problems (Picard) from the same start.
"""
from dataclasses import dataclass
import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from rheo_model.antiplane_mesh import TriangleMesh, mean_inverse_root
from rheo_model.errors import ConvergenceError, GeometryNotDefined, ModelValidityError
from rheo_model.ngf import DIRICHLET_BASE, NGF
from rheo_model.rheologies import LocalMuI, SelfActivated, check_stress_ratio
from rheo_model.split_bottom import SplitBottomField, zone_profile

RTOL = 1e-9
"""Default relative residual of the Newton solves (module doc)."""
DEFAULT_REGULARISATION = 1e-4
"""ε of the local form over V/d (ε = 1e-4 V/d). Measured at H = 8 d, ly = 32 d, V = 0.04,
8 points per d: W = 1.078 d, against 1.075 at 1e-5 (0.25 %) and 1.103 at 1e-3 (2.6 %);
tests/test_antiplane.py checks 1e-4 against 1e-5 within 1 %."""
MIN_RESOLUTION = 2.0
"""Fewest grid points per d (a cell of half a grain): NGF's cooperativity length
A d/√|μ − μs| is ≥ A d ≈ 0.5 d at |μ − μs| ~ 1. Measured (ly = 48 d, V = 0.04): NGF's W
at 4 points per d is within 0.4 % of 8 for H = 4-12 d; the local law's within 3 % (it is
narrower, ~1 d)."""
MIN_CELLS = 8
"""Fewest grid cells across H and across the half cell ly/4."""
ZONE_SEPARATION = 2.0
"""The two zones are separate when the half cell holds this many surface widths, ly/4 ≥ 2 W
(the DEM cell's criterion, dem_inputs/geometries/split_bottom.py): an erf profile is then
within 0.5 % of V/2 at the midline. ``midline_deficit`` records how far it really is (NGF's
creeping tail is longer than an erf's: 1.4 % at H = 8 d, ly = 32 d, W = 3.2 d)."""
MAX_PICARD = 400
CONTINUATION = 100.0
"""The local law's ε falls by this factor per stage, from V/d to its value."""
STAGE_RTOL = 1e-3
"""Relative residual of an intermediate stage: it only has to start the next one."""
MAX_NEWTON = 60


@dataclass(frozen=True)
class AntiplaneLayer:
    """The discretised problem: ``mesh``; per triangle ``pressure`` P (ρgd, its mean) and
    ``inverse_root_pressure`` (the mean of P^{-1/2}); per node ``fixed`` (Dirichlet) and
    ``boundary_velocity`` (√(gd), used where fixed); ``base`` the nodes of the rough base;
    ``top_load`` the nodal loads of the traction on z = H (ρgd d); ``velocity_scale`` V
    (√(gd)), which scales ε and the continuation."""

    mesh: TriangleMesh
    pressure: np.ndarray
    inverse_root_pressure: np.ndarray
    fixed: np.ndarray
    boundary_velocity: np.ndarray
    base: np.ndarray
    top_load: np.ndarray
    velocity_scale: float

    @classmethod
    def build(cls, mesh, base_velocity, height, density, velocity_scale, p_top=0.0, top_traction=0.0,
              odd_line=False):
        """A layer over ``mesh``, base row fixed at ``base_velocity`` (per y node, √(gd)),
        P = p_top + density (H − z); ``odd_line``: the first y column is fixed at u = 0 too.

        Returns
        -------
        AntiplaneLayer
        """
        n_y = mesh.y.size
        fixed = np.zeros(mesh.n_nodes, bool)
        fixed[:n_y] = True
        if odd_line:
            fixed[::n_y] = True
        velocity = np.zeros(mesh.n_nodes)
        velocity[:n_y] = base_velocity
        # at least 0: the mesh's top level may lie a rounding error above `height` (10.14 d
        # at 4 points per d gave P = -1e-15 there, a NaN in P^(-1/2) and a singular matrix)
        pressure_at = lambda z: np.maximum(p_top + density * (height - z), 0.0)
        base_p, apex_p = pressure_at(mesh.base_level), pressure_at(mesh.apex_level)
        return cls(mesh, (2.0 * base_p + apex_p) / 3.0, mean_inverse_root(base_p, apex_p), fixed,
                   velocity, np.arange(mesh.n_nodes) < n_y, mesh.top_load(top_traction), velocity_scale)


@dataclass(frozen=True)
class AntiplaneSolution:
    """Nodal ``u`` (√(gd)), the stress ratio μ = |τ|/P and I per triangle, the solve's
    relative ``residual`` and ``iterations``, and the ``numerics`` it used (recorded)."""

    u: np.ndarray
    mu: np.ndarray
    inertial_number: np.ndarray
    residual: float
    iterations: int
    numerics: dict


ANTIPLANE_FORMS = {}
"""The anti-plane form of each law, by the law's registry name (rheo_model.law.LAWS)."""


class AntiplaneForm:
    """Base of the laws' 2D forms: a subclass with a ``law`` (a Law class) registers itself
    in :data:`ANTIPLANE_FORMS` under the law's name. An instance holds the rheology and
    solves an :class:`AntiplaneLayer` (``solve(layer, rtol)``)."""

    law = None

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("law") is not None:
            ANTIPLANE_FORMS[cls.law.name] = cls

    def __init__(self, rheology, regularisation=None):
        if regularisation is not None:
            raise ValueError(f"regularisation applies to the local law only, not to {rheology.name}")
        self.rheology = rheology


def friction_slope(rheology, inertial_number):
    """dμ/dI of the law's ``friction`` by a central difference (one-sided at I = 0)."""
    step = 1e-6 * (1.0 + inertial_number)
    lower = np.maximum(inertial_number - step, 0.0)
    upper = inertial_number + step
    return (rheology.friction(upper) - rheology.friction(lower)) / (upper - lower)


def _relative(residual, scale, free):
    return float(np.max(np.abs(residual[free]), initial=0.0) / max(np.max(scale[free], initial=0.0), 1e-300))


def _absolute_load(mesh, flux):
    """Σ_T |T| |flux_T| |∇φ_i|: the size of the terms of the nodal residual."""
    return mesh.load(mesh.area * np.hypot(flux[:, 0], flux[:, 1])[:, None] * mesh.gradient_norm)


def newton(terms, x, free, rtol, max_iter=MAX_NEWTON):
    """Newton's method on the free entries of x: ``terms(x)`` → (residual, jacobian, relative
    residual); backtracking halves the step until the residual's 2-norm falls. Returns
    (x, relative residual, iterations).

    Raises
    ------
    ConvergenceError
        After ``max_iter`` steps, or when no step length lowers the residual.
    """
    residual, jacobian, relative = terms(x)
    for it in range(max_iter + 1):
        if relative <= rtol:
            return x, relative, it
        step = np.zeros_like(x)
        step[free] = _sparse_solve(jacobian[free][:, free], -residual[free])
        norm, alpha = np.linalg.norm(residual[free]), 1.0
        while True:
            trial = x + alpha * step
            trial_terms = terms(trial)
            if np.linalg.norm(trial_terms[0][free]) < (1.0 - 1e-4 * alpha) * norm:
                break
            alpha *= 0.5
            if alpha < 1e-6:
                raise ConvergenceError("anti-plane Newton: no step lowers the residual", relative)
        x, (residual, jacobian, relative) = trial, trial_terms
    raise ConvergenceError(f"anti-plane Newton did not converge in {max_iter} iterations", relative)


class LocalForm(AntiplaneForm):
    """The local law μ(I), regularised: τ = μ(I) P ∇u/√(|∇u|² + ε²) (module doc)."""

    law = LocalMuI

    def __init__(self, rheology, regularisation=None):
        self.rheology = rheology
        self.ratio = DEFAULT_REGULARISATION if regularisation is None else regularisation
        if not (np.isfinite(self.ratio) and self.ratio > 0):
            raise ValueError(f"regularisation must be > 0 (eps over V/d), got {self.ratio}")

    def terms(self, layer, u, eps):
        """(residual, jacobian, relative residual) at u for the regularisation ε (√(g/d))."""
        mesh, pressure = layer.mesh, layer.pressure
        grad = mesh.gradients(u)
        rate = np.hypot(grad[:, 0], grad[:, 1])
        root = np.sqrt(self.rheology.phi * pressure)
        inertial = rate / root
        mu = self.rheology.friction(inertial)
        smooth = np.sqrt(rate ** 2 + eps ** 2)
        viscosity = pressure * mu / smooth
        flux = viscosity[:, None] * grad
        residual = mesh.flux_load(flux) - layer.top_load
        curvature = pressure * (friction_slope(self.rheology, inertial) / root * rate / smooth
                                + mu * eps ** 2 / smooth ** 3)  # d|τ|/dγ̇
        normal = np.where(rate[:, None] > 0, grad / np.where(rate > 0, rate, 1.0)[:, None], 0.0)
        tensor = (viscosity[:, None, None] * np.eye(2)
                  + (curvature - viscosity)[:, None, None] * normal[:, :, None] * normal[:, None, :])
        scale = _absolute_load(mesh, flux) + np.abs(layer.top_load)
        return residual, mesh.stiffness(tensor), _relative(residual, scale, ~layer.fixed)

    def solve(self, layer, rtol=RTOL):
        """Newton with continuation in ε, from the Newtonian flow (viscosity P).

        Returns
        -------
        AntiplaneSolution
        """
        mesh, free = layer.mesh, ~layer.fixed
        eps = self.ratio * layer.velocity_scale
        u = _linear_solve(mesh.stiffness(layer.pressure), layer.fixed, layer.boundary_velocity, layer.top_load)
        stages = layer.velocity_scale * CONTINUATION ** -np.arange(int(np.ceil(-np.log(self.ratio) / np.log(CONTINUATION))))
        iterations = 0
        for stage in [s for s in stages if s > eps] + [eps]:
            u, relative, steps = newton(lambda x: self.terms(layer, x, stage), u, free,
                                        rtol if stage == eps else max(rtol, STAGE_RTOL))
            iterations += steps
        rate = np.linalg.norm(mesh.gradients(u), axis=1)
        inertial = rate / np.sqrt(self.rheology.phi * layer.pressure)
        mu = self.rheology.friction(inertial) * rate / np.sqrt(rate ** 2 + eps ** 2)
        return AntiplaneSolution(u, mu, inertial, relative, iterations,
                                 {"regularisation": self.ratio, "eps": eps})


def _linear_solve(matrix, fixed, x, rhs):
    """Solve matrix·x = rhs on the free nodes, x kept where ``fixed``."""
    free = ~fixed
    out = np.where(fixed, x, 0.0)
    out[free] = _sparse_solve(matrix[free][:, free], rhs[free] - matrix[free][:, fixed] @ out[fixed])
    return out


def _sparse_solve(matrix, rhs):
    """SuperLU with the minimum-degree ordering of A + Aᵀ (the matrices here have a
    symmetric pattern) and diagonal pivots: 4 times faster than the default on the NGF
    Jacobian, and exact for the local law's positive definite Hessian; if the solution's
    relative residual exceeds 1e-8 (a small pivot), or a diagonal pivot is exactly zero
    (seen: NGF on a 10 d deep cell with the calibrated parameters), solved again with
    partial pivoting; ConvergenceError if the matrix itself is singular."""
    matrix = matrix.tocsc()
    try:
        x = splu(matrix, permc_spec="MMD_AT_PLUS_A", options={"DiagPivotThresh": 0.0}).solve(rhs)
        if np.linalg.norm(matrix @ x - rhs) <= 1e-8 * np.linalg.norm(rhs):
            return x
    except RuntimeError:   # SuperLU: "Factor is exactly singular" at a zero diagonal pivot
        pass
    try:
        return splu(matrix).solve(rhs)
    except RuntimeError as err:
        raise ConvergenceError(f"the 2D solver's linear system is singular ({err}): no field on this cell", np.inf) from None


class FluidityForm(AntiplaneForm):
    """NGF in 2D: τ = (P/g)∇u with A²∇²g − (μs + bγ̇/√(φP)) g + γ̇ = 0 (module doc)."""

    law = NGF

    def fluidity_fixed(self, layer):
        """Nodes where g = 0: the rough base under dirichlet-base, none under zero-flux."""
        return layer.base if self.rheology.bc == DIRICHLET_BASE else np.zeros_like(layer.base)

    def fluidity_matrix(self, layer, rate):
        """The g equation's matrix A²S + lumped(μs + bγ̇⟨P^{-1/2}⟩/√φ) and its source."""
        law, mesh = self.rheology, layer.mesh
        growth = law.mu_s + law.b * rate * layer.inverse_root_pressure / np.sqrt(law.phi)
        matrix = law.a ** 2 * mesh.stiffness(np.ones(rate.size)) + sp.diags(mesh.lumped(growth))
        return matrix, mesh.lumped(rate)

    def relative_residual(self, layer, u, g, fixed_g):
        """The larger of the momentum and fluidity equations' relative residuals (module doc)."""
        mesh = layer.mesh
        grad = mesh.gradients(u)
        rate = np.hypot(grad[:, 0], grad[:, 1])
        flux = (layer.pressure / mesh.vertex_mean(g))[:, None] * grad
        g_matrix, source = self.fluidity_matrix(layer, rate)
        momentum = mesh.flux_load(flux) - layer.top_load
        fluidity = g_matrix @ g - source
        g_size = np.abs(g_matrix) @ np.abs(g) + source
        return max(_relative(momentum, _absolute_load(mesh, flux) + np.abs(layer.top_load), ~layer.fixed),
                   _relative(fluidity, g_size, ~fixed_g))

    def solve(self, layer, rtol=RTOL):
        """Picard iteration from the Newtonian flow (viscosity P): g from its linear equation
        at the current γ̇, then u from the momentum balance with viscosity P/g, until the
        relative residual is at most ``rtol``. (Newton on the coupled system, from the same
        start, stalls in backtracking on deep layers, H = 12 d; the Picard map contracts by
        about 0.7 per step there, at every resolution tried.)

        Returns
        -------
        AntiplaneSolution

        Raises
        ------
        ConvergenceError
            After MAX_PICARD steps.
        """
        mesh, n = layer.mesh, layer.mesh.n_nodes
        fixed_g = self.fluidity_fixed(layer)
        u = _linear_solve(mesh.stiffness(layer.pressure), layer.fixed, layer.boundary_velocity, layer.top_load)
        for it in range(1, MAX_PICARD + 1):
            rate = np.linalg.norm(mesh.gradients(u), axis=1)
            g_matrix, source = self.fluidity_matrix(layer, rate)
            g = _linear_solve(g_matrix, fixed_g, np.zeros(n), source)
            u = _linear_solve(mesh.stiffness(layer.pressure / mesh.vertex_mean(g)), layer.fixed, u, layer.top_load)
            relative = self.relative_residual(layer, u, g, fixed_g)
            if relative <= rtol:
                rate = np.linalg.norm(mesh.gradients(u), axis=1)
                return AntiplaneSolution(u, rate / mesh.vertex_mean(g),
                                         rate / np.sqrt(self.rheology.phi * layer.pressure), relative, it, {})
        raise ConvergenceError(f"NGF anti-plane Picard iteration did not converge in {MAX_PICARD} steps", relative)


class UndefinedForm(AntiplaneForm):
    """The self-activated model (eq. 3.8): no 2D form (``REASON``)."""

    law = SelfActivated
    REASON = ("its eq. 3.8 is a 1D integral over z' of the activation that rearrangements at "
              "other heights send to z, with the barriers mu2 P(z) -+ tau(z) of forward and backward "
              "jumps along the one shear direction; in the anti-plane cell the shear direction "
              "grad u/|grad u| turns in the (y, z) plane, and the paper gives neither the kernel over "
              "the plane nor which stress component a fluctuation from r' must overcome at r, so a "
              "2D form would be a new model, not the paper's")

    def solve(self, layer, rtol=RTOL):
        raise GeometryNotDefined(self.rheology.name, "split-bottom", self.REASON)


def antiplane_form(rheology, regularisation=None):
    """The registered 2D form of ``rheology`` (GeometryNotDefined if its law has none).

    Parameters
    ----------
    rheology : Law
    regularisation : float, optional
        ε over V/d, for the local law only (ValueError for another law).

    Returns
    -------
    AntiplaneForm
    """
    form = ANTIPLANE_FORMS.get(rheology.name)
    if form is None:
        raise GeometryNotDefined(rheology.name, "split-bottom",
                                 "no anti-plane form is registered for it (rheo_model.antiplane.ANTIPLANE_FORMS)")
    return form(rheology, regularisation)


def check_grid(cell, resolution):
    """Grid points per d and cells across H and ly/4 (ValueError naming the criterion)."""
    if not (np.isfinite(resolution) and resolution >= MIN_RESOLUTION):
        raise ValueError(f"resolution = {resolution} points per d is too coarse for the split-bottom "
                         f"cell: it must be >= {MIN_RESOLUTION:g}")
    for name, length in (("H", cell.H), ("ly/4", cell.ly / 4)):
        if length * resolution < MIN_CELLS:
            raise ValueError(f"the grid is too coarse: {name} = {length:g} d holds {length * resolution:.3g} "
                             f"cells at {resolution:g} points per d; it needs >= {MIN_CELLS} (raise the "
                             "resolution)")


def half_cell_layer(cell, resolution):
    """The reduced problem on ly/4 ≤ y ≤ ly/2: u odd about the split (u = 0 on y = ly/4),
    even about the midline (∂u/∂y = 0 at ly/2, natural), base at +V/2 for y > ly/4."""
    n_y, n_z = (int(np.ceil(length * resolution - 1e-9)) for length in (cell.ly / 4, cell.H))
    mesh = TriangleMesh.on_grid(cell.ly / 4, cell.ly / 4, cell.H, n_y, n_z)
    base = np.where(np.arange(mesh.y.size) > 0, 0.5 * cell.V, 0.0)
    return AntiplaneLayer.build(mesh, base, cell.H, cell.density, cell.V, odd_line=True)


def full_cell_layer(cell, resolution):
    """The whole periodic cell 0 ≤ y < ly, base at +V/2 on (ly/4, 3ly/4), −V/2 elsewhere, 0
    on the split lines; the same grid lines as :func:`half_cell_layer`'s."""
    n_quarter = int(np.ceil(cell.ly / 4 * resolution - 1e-9))
    n_z = int(np.ceil(cell.H * resolution - 1e-9))
    mesh = TriangleMesh.on_grid(0.0, cell.ly, cell.H, 4 * n_quarter, n_z, periodic=True,
                                parity_origin=n_quarter)
    i = np.arange(mesh.y.size)
    base = np.where((i > n_quarter) & (i < 3 * n_quarter), 0.5, -0.5) * cell.V
    base[[n_quarter, 3 * n_quarter]] = 0.0
    return AntiplaneLayer.build(mesh, base, cell.H, cell.density, cell.V)


def solve_split_bottom(cell, rheology, resolution, rtol=RTOL, regularisation=None):
    """The steady field of ``rheology`` in the split-bottom ``cell``, on the half cell.

    Parameters
    ----------
    cell : SplitBottomCell
    rheology : Law
        A law with an anti-plane form (:data:`ANTIPLANE_FORMS`).
    resolution : float
        Grid points per d (≥ MIN_RESOLUTION).
    rtol : float, optional
        Relative residual of the Newton solve.
    regularisation : float, optional
        The local law's ε over V/d (default DEFAULT_REGULARISATION).

    Returns
    -------
    SplitBottomField

    Raises
    ------
    GeometryNotDefined
        For a law without a 2D form (the self-activated model).
    ModelValidityError
        If |τ|/P reaches the law's limit, or ly is too narrow for two separate zones.
    ValueError
        For a grid coarser than MIN_RESOLUTION or MIN_CELLS.
    ConvergenceError
        If Newton fails.
    """
    form = antiplane_form(rheology, regularisation)
    check_grid(cell, resolution)
    layer = half_cell_layer(cell, resolution)
    solution = form.solve(layer, rtol)
    check_stress_ratio(rheology, float(np.max(solution.mu)))
    mesh = layer.mesh
    u = mesh.node_grid(solution.u)
    profile = zone_profile(mesh.y - cell.ly / 4, mesh.z, u, 0.5 * cell.V)
    check_zone_separation(cell, rheology, profile)
    return SplitBottomField(
        y=mesh.y, z=mesh.z, u=u, profile=profile,
        zone_inertial_number=mid_depth_inertial_number(cell, layer, solution),
        residual=solution.residual, iterations=solution.iterations, resolution=resolution,
        parameters={**rheology.parameters(), **cell.parameters(), **solution.numerics})


def check_zone_separation(cell, rheology, profile):
    """Raise ModelValidityError unless the two zones are apart: ly/4 ≥ ZONE_SEPARATION·W, with
    W the surface width (d) of ``profile``."""
    if cell.ly / 4 >= ZONE_SEPARATION * profile.width:
        return
    # a zone that fills the half cell has no resolved width: only W >= ly/4 is known
    need = (f"ly >= {4 * ZONE_SEPARATION * profile.width:.3g} d" if profile.width < cell.ly / 4 else
            f"the zone fills the half cell (W >= ly/4, its width not resolved), so ly must be more than "
            f"{ZONE_SEPARATION * cell.ly:g} d; try {2 * ZONE_SEPARATION * cell.ly:g} d, and the message "
            "then gives the least ly if that is still too narrow")
    raise ModelValidityError(
        f"ly = {cell.ly:g} d is too narrow for two separate zones with the {rheology.name} law at "
        f"H = {cell.H:g} d: the zone is W = {profile.width:.3g} d wide at the surface (u at the midline "
        f"y = ly/2 is {100 * profile.midline_deficit:.3g} % below V/2), and ly/4 must be >= "
        f"{ZONE_SEPARATION:g} W: {need}")


def mid_depth_inertial_number(cell, layer, solution):
    """The largest inertial number I of the triangles nearest mid-depth z = H/2: the zone's I."""
    mesh = layer.mesh
    centroid_z = (2.0 * mesh.base_level + mesh.apex_level) / 3.0
    distance = np.abs(centroid_z - cell.H / 2)
    middle = distance <= np.min(distance) + 1e-12
    return float(np.max(solution.inertial_number[middle]))
