"""Banded solves of the unbalance sweep and of the optimiser's force responses
(methods/banded.py) against the dense route they replace, on every bundled problem, its
real and complex-coordinate forms, and a finely meshed Jeffcott rotor.

The two routes build the same entries of Z(W) = K - W^2 M + i W (C + W G) + K_D in the same
floating-point operations and differ only in the LU: the banded one pivots within the band
of a reordered Z, the dense one over whole columns. Both are backward stable, so what is
compared is what rounding allows:

* each solution's backward error ||Z x - F|| / (||Z|| ||x||) is below 1e-13, Wilkinson's
  n eps for the ~400 dofs of the largest model here with a growth factor of one (observed:
  below 6e-17, half an eps);
* the solutions differ by at most (||r_banded|| + ||r_dense||) / sigma_min(Z), an exact
  inequality (x - y = Z^-1 (r_x - r_y)); 1 % over it for the rounding of the residuals'
  own evaluation (observed: at most 0.4 of it);
* relative to the solution, by at most 16 eps cond(Z): first order, each solution is
  within cond(Z) times its backward error of the exact one. Near a lightly damped
  resonance cond(Z) reaches 1e9 (the aero rotor), so the solutions there agree to ~1e-9
  only, as any two correct solvers would; away from resonance (cond ~1e5) to ~1e-12.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from builders import fine_jeffcott
from conftest import ROOT

import optirotor
from optirotor.methods import banded
from optirotor.methods.banded import banded_pencil, sparsity
from optirotor.methods.isotropic import plane_of
from optirotor.methods.scan import speed_grid
from optirotor.methods.unbalance import (
    dynamic_stiffness_matrices,
    solve_sweep,
    unbalance_forces,
    unbalance_sweep,
)
from optirotor.optimize import forces
from optirotor.optimize.design import affine_model, get_value

TWO_PI = 2.0 * math.pi
EPS = np.finfo(float).eps
BACKWARD = 1e-13
PROBLEMS = sorted(p.name for p in (ROOT / "problems").glob("*.toml"))
CHECKED_SPEEDS = 40
"""Speeds whose Z is decomposed (SVD) for the bounds: evenly spread over the grid, and the
resonance peak (the largest response)."""


def routes(model):
    """The systems a sweep solves: the real model, and an isotropic rotor's
    complex-coordinate one."""
    plane = plane_of(model)
    yield "real", model, slice(None)
    if plane is not None:
        yield "complex", plane.synchronous(), plane.x


def checked(displacement: np.ndarray) -> np.ndarray:
    count = len(displacement)
    spread = np.linspace(0, count - 1, min(count, CHECKED_SPEEDS)).round().astype(int)
    peak = np.argmax(np.linalg.norm(displacement, axis=1))
    return np.union1d(spread, [peak])


def assert_same_solutions(system, omega: np.ndarray, rhs: np.ndarray, x_banded: np.ndarray,
                          x_dense: np.ndarray) -> None:
    """The three bounds of the module docstring at the :func:`checked` speeds."""
    index = checked(x_dense)
    Z = dynamic_stiffness_matrices(system, omega[index])
    singular = np.linalg.svd(Z, compute_uv=False)
    largest, smallest = singular[:, 0], singular[:, -1]
    size = np.linalg.norm(x_dense[index], axis=1)
    moving = size > 0.0  # at rest (W = 0) an unbalance has no force
    residual = {name: np.linalg.norm(np.einsum("sij,sj->si", Z, x[index]) - rhs[index], axis=1)
                for name, x in (("banded", x_banded), ("dense", x_dense))}
    for name, r in residual.items():
        backward = r[moving] / (largest[moving] * size[moving])
        assert np.all(backward < BACKWARD), (name, backward.max())
    difference = np.linalg.norm(x_banded[index] - x_dense[index], axis=1)
    assert np.all(difference <= 1.01 * (residual["banded"] + residual["dense"]) / smallest)
    relative = difference[moving] / size[moving]
    assert np.all(relative <= 16 * EPS * largest[moving] / smallest[moving])


@pytest.mark.parametrize("name", PROBLEMS)
def test_banded_solves_are_the_dense_solves_on_every_bundled_problem(name):
    # the real model of every problem (tabulated supports, massless support dofs, the
    # compressor's bearings and seals against speed) and every isotropic one's complex
    # coordinates, forced onto both routes whatever their size
    problem = optirotor.load_problem(ROOT / "problems" / name)
    model = optirotor.assemble(problem)
    grid = speed_grid(problem.analysis.speed_range_hz, problem.analysis.speed_step_hz)
    omega = TWO_PI * grid
    for _, system, dofs in routes(model):
        rhs = unbalance_forces(model, omega)[:, dofs]
        kd = system.kd.values(grid)
        x_banded = solve_sweep(system, omega, rhs, kd, banded=True)
        x_dense = solve_sweep(system, omega, rhs, kd, banded=False)
        assert_same_solutions(system, omega, rhs, x_banded, x_dense)


@pytest.mark.parametrize("elements, points, route", [(200, 41, "complex"), (100, 21, "real")])
def test_banded_solves_are_the_dense_solves_on_a_finely_meshed_rotor(elements, points, route):
    problem = fine_jeffcott(elements, points)
    model = optirotor.assemble(problem)
    grid = speed_grid(problem.analysis.speed_range_hz, problem.analysis.speed_step_hz)
    omega = TWO_PI * grid
    _, system, dofs = next(r for r in routes(model) if r[0] == route)
    rhs = unbalance_forces(model, omega)[:, dofs]
    assert banded_pencil(system) is not None  # large enough for the banded route by default
    x_banded = solve_sweep(system, omega, rhs, system.kd.values(grid))
    x_dense = solve_sweep(system, omega, rhs, system.kd.values(grid), banded=False)
    assert_same_solutions(system, omega, rhs, x_banded, x_dense)


def test_the_sweep_takes_the_banded_route_where_it_pays():
    # the compressor (216 real dofs, bearings and seals against speed) goes banded; its
    # displacements and bearing forces are the dense route's to 16 eps cond(Z) of each
    # speed's largest (cond(Z) <= 4e6 over its grid: ~1e-8 of the peak at worst)
    problem = optirotor.load_problem(ROOT / "problems" / "compressor_tilting_pad.toml")
    model = optirotor.assemble(problem)
    assert plane_of(model) is None and banded_pencil(model) is not None
    grid = speed_grid(problem.analysis.speed_range_hz, problem.analysis.speed_step_hz)
    default, dense = unbalance_sweep(model, grid), unbalance_sweep(model, grid, banded=False)
    np.testing.assert_array_equal(default.displacement,
                                  unbalance_sweep(model, grid, banded=True).displacement)
    bound = 16 * EPS * 4e6
    scale = np.abs(dense.displacement).max(axis=1, keepdims=True)
    assert np.all(np.abs(default.displacement - dense.displacement) <= bound * scale)
    for bearing, force in dense.bearing_force.items():
        error = np.abs(default.bearing_force[bearing] - force)
        assert np.all(error <= bound * np.abs(force).max(axis=1, keepdims=True)), bearing


def test_small_models_and_wide_bands_stay_dense():
    jeffcott = optirotor.assemble(optirotor.load_problem(ROOT / "problems" / "jeffcott.toml"))
    assert jeffcott.dofs.size < banded.MIN_DOFS and banded_pencil(jeffcott) is None
    # a shaft element couples the 8 dofs of two nodes: 7 sub- and super-diagonals
    model = optirotor.assemble(fine_jeffcott(100, 2))
    pencil = banded_pencil(model)
    assert (pencil.lower, pencil.upper) == (7, 7)


def test_the_ordering_brings_far_support_dofs_into_the_band():
    # the aero rotor's support dofs are numbered after every shaft node, so the natural
    # order's band spans the model (76 of 84 dofs); reordered, a support's mass sits next
    # to its journal and the band is the shaft's 7 widened by the support's 2 x 2 blocks
    model = optirotor.assemble(optirotor.load_problem(ROOT / "problems" / "aero_hp_rotor.toml"))
    rows, columns = sparsity(model).nonzero()
    assert np.max(np.abs(rows - columns)) == 76
    pencil = banded_pencil(model, force=True)
    assert (pencil.lower, pencil.upper) == (10, 10)
    # without far dofs the natural order is kept: reverse Cuthill-McKee would widen it by one
    two_disk = optirotor.assemble(optirotor.load_problem(ROOT / "problems" / "two_disk_rotor.toml"))
    pencil = banded_pencil(two_disk, force=True)
    assert (pencil.lower, pencil.upper) == (7, 7)
    np.testing.assert_array_equal(pencil.order, np.arange(two_disk.dofs.size))


def test_a_singular_system_is_refused_as_the_dense_route_refuses_it():
    # Z = 0: no pivot at all; both routes raise numpy's error rather than return nan
    model = optirotor.assemble(fine_jeffcott(20, 2))
    plane = plane_of(model).synchronous()
    zero = type(plane)(0 * plane.M, 0 * plane.K, 0 * plane.C, 0 * plane.G, plane.kd)
    omega, rhs = np.array([10.0]), np.ones((1, plane.K.shape[0]), dtype=complex)
    for route in (True, False):
        with pytest.raises(np.linalg.LinAlgError, match="Singular"):
            solve_sweep(zero, omega, rhs, zero.kd.values(omega / TWO_PI), banded=route)


DESIGNS = {  # problem, targets, grid (Hz)
    "aero_hp": (ROOT / "problems" / "aero_hp_rotor_design.toml", None, np.arange(5.0, 400.0, 9.0)),
    "two_disk": (ROOT / "problems" / "two_disk_rotor.toml",
                 ["support.S1.k", "support.S1.mass", "support.S1.c", "bearing.B1.k",
                  "bearing.B1.c", "bearing.B2.c"], np.arange(1.0, 501.0, 7.0)),
}


def design(case):
    path, targets, grid = DESIGNS[case]
    problem = optirotor.load_problem(path)
    if targets is None:
        targets = [v.target for v in problem.optimize.variables]
    values = np.array([get_value(problem, t) for t in targets])
    return problem, affine_model(problem, targets), values, TWO_PI * grid


@pytest.mark.parametrize("plane", [True, False])
@pytest.mark.parametrize("case", DESIGNS)
def test_force_responses_and_their_derivatives_match_the_dense_route(case, plane, monkeypatch):
    # u to the bounds above; du = -Z^-1 dZ u solves with the same factors, so its
    # difference is bounded the same way with dZ u's own rounding added: cond(Z) times
    # 16 eps relative to the largest du of the speed, per variable
    problem, model, values, omega = design(case)
    if not plane:
        monkeypatch.setattr(forces, "isotropic_plane", lambda *args: None)
    u_banded, du_banded = forces.responses(model, values, omega, banded=True)
    u_dense, du_dense = forces.responses(model, values, omega, banded=False)
    rotor = model.rotor_model(values)
    rhs = unbalance_forces(rotor, omega)
    assert_same_solutions(rotor, omega, rhs, u_banded, u_dense)
    condition = np.linalg.cond(dynamic_stiffness_matrices(rotor, omega))
    scale = np.abs(du_dense).max(axis=1, keepdims=True)
    bound = 16 * EPS * condition[:, None, None] * scale
    assert np.all(np.abs(du_banded - du_dense) <= bound)


def test_bearing_force_amplitudes_and_gradients_match_the_dense_route(monkeypatch):
    # the optimiser's public amplitudes on either route (the aero rotor's 44 complex dofs,
    # under the size threshold, forced banded by lowering it): amplitudes to 16 eps cond(Z)
    # of the largest, gradients to that of each speed's largest entry
    problem, model, values, omega = design("aero_hp")
    names = [b.name for b in problem.bearings]
    monkeypatch.setattr(banded, "MIN_DOFS", 10**9)
    dense = forces.bearing_force_amplitudes(model, values, omega / TWO_PI, names)
    monkeypatch.setattr(banded, "MIN_DOFS", 0)
    monkeypatch.setattr(banded, "MAX_BAND_FRACTION", math.inf)
    ours = forces.bearing_force_amplitudes(model, values, omega / TWO_PI, names)
    condition = np.linalg.cond(dynamic_stiffness_matrices(model.rotor_model(values), omega))
    for name in names:
        (a, da), (b, db) = ours[name], dense[name]
        assert np.all(np.abs(a - b) <= 16 * EPS * condition * np.abs(b).max())
        gradient = np.abs(db).max(axis=1, keepdims=True)
        assert np.all(np.abs(da - db) <= 16 * EPS * condition[:, None] * gradient)
