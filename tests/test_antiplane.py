"""The 2D anti-plane solver of the split-bottom cell (rheo_model.antiplane): the Newtonian
flow against its Fourier series, the uniform floor against the 1D plane-shear solvers, the
half cell against the whole periodic cell, grid convergence of W, the local law's W as
V → 0 and against ε, and the refusals (no 2D form, bad cell, narrow cell, coarse grid)."""
import dataclasses
import json

import numpy as np
import pytest

from rheo_cli.main import main
from rheo_model import (GeometryNotDefined, LocalMuI, ModelValidityError, NGF, PlaneShearGravity,
                        SelfActivated, SplitBottomCell, solve)
import rheo_model
from rheo_model import antiplane, geometries
from rheo_model.antiplane_mesh import TriangleMesh


def newtonian_series(s, z, H, L, V, terms=4000):
    """u of ∇²u = 0 on 0 ≤ s ≤ L, 0 ≤ z ≤ H with u(0, z) = 0, ∂u/∂s(L, z) = 0, u(s, 0) = V/2,
    ∂u/∂z(s, H) = 0: the modes sin(k s), k = (2n + 1)π/(2L), and cosh(k(H − z))/cosh(kH);
    V/2 = Σ 2V/((2n + 1)π) sin(k s) on (0, L)."""
    n = np.arange(terms)
    k = (2 * n + 1) * np.pi / (2 * L)
    depth = np.exp(-k[:, None] * z) * (1 + np.exp(-2 * k[:, None] * (H - z))) / (1 + np.exp(-2 * k[:, None] * H))
    return np.einsum("n,ns,nz->zs", 2 * V / ((2 * n + 1) * np.pi), np.sin(k[:, None] * s), depth)


def test_newtonian_flow_matches_its_fourier_series_to_second_order():
    # Constant viscosity: the discretisation alone (mesh, assembly, boundary conditions).
    # Away from the split's corner singularity (at the surface) the error must fall as dy²:
    # the base's jump is centred on the split node (u = 0 there), so no O(dy) shift.
    cell = SplitBottomCell(6.0, 16.0, 0.04)
    errors = []
    for resolution in (2, 4, 8):
        layer = antiplane.half_cell_layer(cell, resolution)
        mesh = layer.mesh
        u = antiplane._linear_solve(mesh.stiffness(np.ones(len(mesh.triangles))), layer.fixed,
                                    layer.boundary_velocity, layer.top_load)
        exact = newtonian_series(mesh.y - 4.0, mesh.z, 6.0, 4.0, 0.04)
        errors.append(np.max(np.abs(mesh.node_grid(u)[-1] - exact[-1])))
    order = np.log2(np.array(errors[:-1]) / errors[1:])
    assert np.all(order > 1.8), (errors, order)
    assert errors[-1] < 1e-4 * 0.02  # 0.01 % of V/2 at 8 points per d


def uniform_floor(law, resolution, p0=5.0, mu0=0.6, depth=6.0):
    """The floor at rest, a rough plate on top pulled by tau0 = mu0 p0 under p0: u(z) only,
    the 1D plane shear under gravity over a bed of that depth."""
    one = solve(PlaneShearGravity(p0, mu0, depth=depth), law, resolution=32)
    mesh = TriangleMesh.on_grid(0.0, 2.0, depth, int(2 * resolution), int(depth * resolution), periodic=True)
    layer = antiplane.AntiplaneLayer.build(mesh, np.zeros(mesh.y.size), depth, 1.0, one.u_plate, p_top=p0,
                                           top_traction=mu0 * p0)
    u = mesh.node_grid(antiplane.antiplane_form(law).solve(layer).u)
    return one, u


@pytest.mark.parametrize("law, mu0", [(LocalMuI(), 0.45), (NGF(), 0.6)], ids=["local", "ngf"])
def test_uniform_floor_reduces_to_the_1d_plane_shear(law, mu0):
    # An independent solver: rheo_model's 1D PlaneShearGravity (explicit for the local law,
    # banded Newton on the fluidity for NGF, both at 32 points per d). At 8 points per d the
    # 2D plate speed must agree to 0.5 % (measured: local 0.02 %, NGF 0.18 %, falling as
    # dz²), and u must not depend on y (the flow is 1D). NGF's plate needs mu0 = 0.6 to move
    # a 6 d bed at p0 = 5 (its rest state is stable at 0.45).
    one, u = uniform_floor(law, 8, mu0=mu0)
    assert one.u_plate > 0.1
    assert u[-1].mean() == pytest.approx(one.u_plate, rel=5e-3)
    depth_below_plate = 6.0 - np.linspace(0.0, 6.0, u.shape[0])
    u1 = np.interp(depth_below_plate, np.concatenate([[0], one.z, [6.0]]), np.concatenate([[one.u_plate], one.u, [0]]))
    assert np.max(np.abs(u[:, 0] - u1)) < 5e-3 * one.u_plate
    assert np.max(np.ptp(u, axis=1)) < 1e-3 * one.u_plate


@pytest.mark.parametrize("law", [LocalMuI(), NGF()], ids=["local", "ngf"])
def test_half_cell_is_the_whole_periodic_cell(law):
    # The reduction (odd about the splits, even about the midlines) against the whole cell,
    # both cells with their own Dirichlet data: equal to the solver's tolerance, and the
    # result's velocity_at unfolds the half cell onto every node of the whole one.
    cell = SplitBottomCell(4.0, 20.0, 0.04)
    form = antiplane.antiplane_form(law)
    half_layer, full_layer = antiplane.half_cell_layer(cell, 2), antiplane.full_cell_layer(cell, 2)
    half = half_layer.mesh.node_grid(form.solve(half_layer).u)
    full = full_layer.mesh.node_grid(form.solve(full_layer).u)
    quarter = full.shape[1] // 4
    assert np.max(np.abs(full[:, quarter:quarter + half.shape[1]] - half)) < 1e-8 * cell.V
    field = solve(cell, law, resolution=2)
    y, z = np.meshgrid(full_layer.mesh.y, full_layer.mesh.z)
    assert np.max(np.abs(field.velocity_at(y, z) - full)) < 1e-8 * cell.V


def test_ngf_zone_width_converges_with_the_grid():
    # W at the surface at 2, 4, 8 points per d: the differences shrink, and 4 -> 8 moves W
    # by less than 1 % (so the default of 8 is converged to well under 1 %).
    cell = SplitBottomCell(4.0, 20.0, 0.04)
    widths = [solve(cell, NGF(), resolution=r).zone_width for r in (2, 4, 8)]
    assert abs(widths[2] - widths[1]) < abs(widths[1] - widths[0])
    assert widths[2] == pytest.approx(widths[1], rel=1e-2)
    assert 1.5 < widths[2] < 4.0  # a few d: the cooperative zone of NGF


def test_local_zone_shrinks_to_the_grid_as_V_falls():
    # The local law's W comes from its rate dependence alone (W ~ V^(1/3) here): resolved and
    # grid-converged at V = 0.04 (4 -> 8 points per d within 5 %), narrower than half a cell
    # at V = 4e-5 (a step between two nodes), and falling in between.
    law, dy = LocalMuI(), 0.25
    widths = [solve(SplitBottomCell(4.0, 12.0, v), law, resolution=4).zone_width for v in (0.04, 4e-3, 4e-5)]
    assert widths[0] > 2 * dy and widths[2] < 0.5 * dy
    assert np.all(np.diff(widths) < 0)
    fine = solve(SplitBottomCell(4.0, 12.0, 0.04), law, resolution=8).zone_width
    assert widths[0] == pytest.approx(fine, rel=5e-2)


def test_local_zone_width_is_independent_of_the_regularisation():
    # eps = 1e-4 V/d (the default) against 1e-5 V/d: W within 1 % (measured 0.25 % at H = 8),
    # while eps = 1e-2 V/d widens the zone (the rigid parts creep): it must change W.
    cell = SplitBottomCell(4.0, 12.0, 0.04)
    w = {r: antiplane.solve_split_bottom(cell, LocalMuI(), 4, regularisation=r).zone_width
         for r in (1e-2, 1e-4, 1e-5)}
    assert w[1e-4] == pytest.approx(w[1e-5], rel=1e-2)
    assert abs(w[1e-2] - w[1e-5]) > 5 * abs(w[1e-4] - w[1e-5])


def test_field_records_its_numbers():
    field = solve(SplitBottomCell(4.0, 20.0, 0.04), NGF(), resolution=4)
    assert field.y[0] == 5.0 and field.y[-1] == 10.0 and field.z[-1] == 4.0
    assert np.all(field.u[0, 1:] == 0.02) and np.all(field.u[:, 0] == 0)
    assert field.profile.widths.size == field.z.size - 1
    assert np.all(np.diff(field.profile.widths) > 0)  # the zone widens upwards
    assert field.profile.fit_rms < 0.02 and 0 < field.profile.midline_deficit < 0.02  # ly/4 = 2.5 W
    data = field.to_dict()
    assert data["parameters"]["rheology"] == "ngf" and data["parameters"]["geometry"] == "split_bottom"
    assert data["zone_width"] == field.zone_width and len(data["u"]) == field.z.size


def test_a_geometry_with_its_own_solve_is_solved_by_it():
    # rheo_model.solve holds no list of geometries: a new one brings its solve, and
    # rheo_model exports it (and its result type) through geometries.__all__
    @dataclasses.dataclass(frozen=True)
    class Ring:
        def solve(self, rheology, resolution, rtol):
            return "ring", rheology.name, resolution, rtol

    assert solve(Ring(), NGF(), resolution=3, rtol=1e-6) == ("ring", "ngf", 3, 1e-6)
    cell = SplitBottomCell(4.0, 20.0, 0.04)
    assert np.array_equal(solve(cell, NGF(), 4, rtol=1e-8).u, antiplane.solve_split_bottom(cell, NGF(), 4, 1e-8).u)
    assert {"SplitBottomCell", "SplitBottomField"} <= set(geometries.__all__) <= set(rheo_model.__all__)


def test_self_activated_model_is_not_defined_here():
    with pytest.raises(GeometryNotDefined, match="not defined for the split-bottom geometry: its eq. 3.8"):
        solve(SplitBottomCell(4.0), SelfActivated())


class OverLimit(LocalMuI):
    """A local law whose friction passes its own mu2 (no name: not registered)."""

    def friction(self, inertial_number):
        return self.mu2 + np.asarray(inertial_number, dtype=float)


@pytest.mark.parametrize("make, error, message", [
    (lambda: SplitBottomCell(0.0), ValueError, "H must be > 0"),
    (lambda: SplitBottomCell(4.0, V=-0.1), ValueError, "V must be > 0"),
    (lambda: SplitBottomCell(4.0, ly=-1.0), ValueError, "ly must be > 0"),
    (lambda: solve(SplitBottomCell(4.0, 12.0), NGF(), resolution=4), ModelValidityError, "too narrow for two"),
    (lambda: solve(SplitBottomCell(4.0, 16.0), NGF(), resolution=1.5), ValueError, "too coarse"),
    (lambda: solve(SplitBottomCell(1.0, 16.0), NGF(), resolution=4), ValueError, "H = 1 d holds 4 cells"),
    (lambda: solve(SplitBottomCell(4.0, 16.0), OverLimit(), resolution=2), ModelValidityError, "reaches mu2"),
    (lambda: antiplane.solve_split_bottom(SplitBottomCell(4.0), NGF(), 4, regularisation=1e-3), ValueError,
     "local law only"),
])
def test_bad_input_is_refused_in_one_line(make, error, message):
    with pytest.raises(error, match=message) as caught:
        make()
    assert "\n" not in str(caught.value)


def test_cli_split_bottom(capsys):
    assert main(["model", "split-bottom", "--H", "4", "--ly", "20", "--resolution", "4", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["parameters"]["rheology"] == "ngf"  # the default here: nonlocal has no 2D form
    assert len(data["zone_widths"]) == len(data["zone_heights"]) == 16
    assert data["zone_width"] == pytest.approx(data["zone_widths"][-1])
    assert main(["model", "split-bottom", "--H", "4", "--ly", "12", "--resolution", "4", "--rheology", "local"]) == 0
    text = capsys.readouterr().out
    assert "zone width at the surface W =" in text and "array of" not in text


@pytest.mark.parametrize("argv, message", [
    (["--H", "0"], "--H = 0 is outside the allowed range"),
    (["--H", "4", "--V", "0"], "--V = 0 is outside the allowed range"),
    (["--H", "4", "--ly", "12", "--resolution", "4"], "too narrow for two separate zones"),
    # a zone that fills the half cell: the least ly it can tell, and no '1e+02 %'
    (["--H", "4", "--ly", "6", "--resolution", "8"], "the zone fills the half cell (W >= ly/4, its width "
                                                      "not resolved), so ly must be more than 12 d; try 24 d"),
    # the deepest --H that fits, and a coarser grid only where it can help
    (["--H", "1e5"], "here --H must stay <= 384.5 d (it is 5882 d at the coarsest --resolution 2)"),
    (["--H", "500"], "here --H must stay <= 384.5 d, or lower --resolution (at 2: --H <= 5882 d)"),
    (["--H", "4", "--rheology", "nonlocal"], "not defined for the split-bottom geometry"),
    (["--H", "4", "--resolution", "1"], "--resolution = 1 is outside the allowed range"),
])
def test_cli_split_bottom_bad_input(capsys, argv, message):
    assert main(["model", "split-bottom", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_a_depth_whose_top_level_rounds_above_it_still_solves():
    """The DEM's measured surfaces (10.14 d, 8.17 d) put the mesh's top level a rounding
    error above H: P = -1e-15 there gave a NaN in P^(-1/2) and a singular NGF matrix (session
    16: NGF had no field at H = 6.22, 8.17 and 10.14 d). P is now at least 0, and W at 10.14 d
    lies between W at 10 and at 10.5 d (a zone that widens with H)."""
    from rheo_model.ngf import NGF

    w = {h: solve(SplitBottomCell(h, 40.0, 0.04), NGF(), resolution=4).zone_width for h in (10.0, 10.14, 10.5)}
    assert w[10.0] < w[10.14] < w[10.5]
