"""Numerics of the discretised eq. 3.8: grid convergence, Newton vs plain iteration,
stopping rule, non-convergence reported."""
import numpy as np
import pytest

from rheo_model import ConvergenceError, InclinedPlane, PlaneShearGravity, SelfActivated, solve
from rheo_model.grid import Grid
from rheo_model.kernel import rest_scale, self_activated_kernel
from rheo_model.solvers import perron_root, solve_newton, solve_plain, supersolution
from rheo_model.steady_flow import DEFAULT_RESOLUTION


@pytest.mark.parametrize("geometry, quantity", [
    (InclinedPlane(24.0, 10.0), "u_surface"), (PlaneShearGravity(20.0, 0.5), "u_plate")])
def test_error_falls_as_grid_is_refined(geometry, quantity):
    # Richardson reference from the two finest grids; errors must fall monotonically and
    # at better than first order (the √(h−z) surface behaviour gives ~dz^1.5), and be
    # below 0.2 % at the default resolution (the accuracy DEFAULT_RESOLUTION promises).
    resolutions = [4, 8, 16, 32]
    values = np.array([getattr(solve(geometry, resolution=r), quantity) for r in resolutions])
    reference = values[-1] + (values[-1] - values[-2]) / (2 ** 1.5 - 1)
    errors = np.abs(values[:-1] - reference) / reference
    assert np.all(np.diff(errors) < 0)
    assert errors[0] / errors[1] > 2.0
    default = getattr(solve(geometry, resolution=DEFAULT_RESOLUTION), quantity)
    assert abs(default - reference) / reference < 2e-3


def _incline_system(theta, h, resolution=DEFAULT_RESOLUTION):
    r = SelfActivated()
    grid = Grid.with_resolution(h, resolution)
    pressure = np.cos(np.radians(theta)) * (h - grid.z)
    K = self_activated_kernel(r, grid, pressure, np.tan(np.radians(theta)) * pressure)
    return K, rest_scale(r, pressure)


def test_newton_and_plain_iteration_agree_near_threshold():
    # Both stop on max|x − G(x)| ≤ 1e-10 max x; near threshold the plain iteration's
    # contraction is ~1 − O(1e-2), so their answers may differ by ~1e-10/(1e-2) relative.
    K, c = _incline_system(24.0, 4.0)
    x0 = supersolution(K, c, perron_root(K).vector)
    newton = solve_newton(K, c, x0)
    plain = solve_plain(K, c, x0)
    assert newton.x == pytest.approx(plain.x, rel=1e-6)
    assert newton.iterations < 20 < plain.iterations


def test_non_convergence_raises_with_residual():
    K, c = _incline_system(24.0, 4.0)
    x0 = supersolution(K, c, perron_root(K).vector)
    with pytest.raises(ConvergenceError, match="residual") as err:
        solve_newton(K, c, x0, max_iter=1)
    assert err.value.residual > 1e-10


def test_reported_residual_meets_stopping_rule():
    flow = solve(InclinedPlane(24.0, 12.0))
    assert flow.residual <= 1e-10 and flow.iterations > 0
    assert np.all(flow.gamma_dot > 0) and np.all(np.isfinite(flow.u))


def test_perron_root_matches_dense_eigensolver():
    K, _ = _incline_system(24.0, 20.0)  # large enough for the ARPACK path
    assert perron_root(K).value == pytest.approx(np.max(np.linalg.eigvals(K).real), rel=1e-9)
