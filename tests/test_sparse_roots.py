"""The sparse route of the undamped synchronous roots (methods/sparse_roots.py): Lanczos on
B x = nu K x for the roots below a cut-off, and Sylvester's count of them from an LDL^T
factorisation of K - c B, which proves none was missed.

What must be shown: the count is the number of roots below c (exactly: it is an integer);
the roots the route reports are the dense QZ solve's, to that solve's rounding; a root the
Lanczos part misses is caught by the count; and the route steps aside wherever its proof
does not hold (K or B not Hermitian, K not positive definite).

Tolerances: the dense QZ solve is backward stable, each root exact for a pencil within
~eps of (K, B) in norm, so a simple root mu with vector x moves by up to
eps kappa mu, kappa = (||K|| + mu ||B||) ||x||^2 / (mu |x^H B x|), the normwise condition
number of a simple eigenvalue of a pencil. On a finely meshed shaft kappa is large (its
stiffest element against its lowest mode: 6e7 at 200 elements), and measured differences
stay within a fifth of eps kappa; the tests allow 10 eps kappa per root. The sparse route
is the more accurate of the two (within 2e-11 of the symmetric-definite solve of
B x = nu K x at 200 elements, where QZ is 9e-10 off).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse
from builders import fine_jeffcott, rotor_problem, segment
from conftest import ROOT

import optirotor
from optirotor.methods import critical, sparse_roots
from optirotor.methods.critical import synchronous_roots, undamped_critical_speeds
from optirotor.methods.csmap import critical_speed_map, with_stiffness
from optirotor.methods.isotropic import plane_block, plane_of
from optirotor.methods.sparse_roots import (
    negative_pivots,
    roots_below,
    sparse_synchronous_roots,
)

TWO_PI = 2.0 * math.pi
EPS = np.finfo(float).eps
ISOTROPIC = ["aero_hp_rotor_design", "aero_hp_rotor_static", "compressor_level1", "jeffcott",
             "jeffcott_design", "jeffcott_support_mass", "jeffcott_support_massless",
             "two_disk_rotor"]
"""The bundled rotors with one constant pencil in complex coordinates and K positive
definite; aero_hp_rotor (K not positive definite) and compressor_tilting_pad (cross-coupled,
given against speed) are the fallback's cases."""


def pencil(name: str) -> tuple[np.ndarray, np.ndarray, float]:
    """(k, m - g, top of the speed range in Hz) of a bundled rotor in complex coordinates."""
    problem = optirotor.load_problem(ROOT / "problems" / f"{name}.toml")
    synchronous = plane_of(optirotor.assemble(problem)).synchronous()
    return synchronous.K, np.real(synchronous.M), problem.analysis.speed_range_hz[1]


def massless_marker(B: np.ndarray) -> np.ndarray:
    """A mass matrix whose zero diagonal marks the dofs of B without mass (B's zero rows),
    the dofs synchronous_roots condenses."""
    return np.diag(np.any(B != 0.0, axis=1).astype(float))


def dense(K: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Every finite positive real root of the pencil (massless dofs condensed), from QZ."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(critical, "SPARSE_MIN_DOFS", math.inf)
        return synchronous_roots(massless_marker(B), K, B, vectors=False)[0]


def condition(K: np.ndarray, B: np.ndarray, mu: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """kappa of each simple root (see the module docstring)."""
    quotient = np.abs(np.einsum("ij,ij->j", vectors.conj(), B @ vectors))
    norms = np.linalg.norm(vectors, axis=0) ** 2
    return (np.linalg.norm(K, 2) + mu * np.linalg.norm(B, 2)) * norms / (mu * quotient)


def assert_dense_roots(K: np.ndarray, B: np.ndarray, found: tuple,
                       below: float | None = None) -> None:
    """The sparse route's roots are the dense roots below ``below`` (None: the dense route's
    lowest as many), each to 10 eps kappa. The lowest n are compared by rank, not by a cut
    at the sparse n-th root: the near-massless shaft modes of jeffcott_design (mu ~ 1e13)
    have kappa ~ 1e8, so the two routes put them ~1e-7 apart (another BLAS kernel moves the
    dense one across any cut closer than that)."""
    mu, vectors = found
    reference = dense(K, B)
    reference = reference[reference < below] if below is not None else reference[:len(mu)]
    assert len(mu) == len(reference)
    tolerance = 10.0 * EPS * condition(K, B, mu, vectors)
    np.testing.assert_array_less(np.abs(mu - reference), tolerance * mu)


@pytest.mark.parametrize("name", ISOTROPIC)
def test_the_count_is_the_number_of_roots_below_the_cut(name):
    # Sylvester's law: an integer, exactly; cuts midway between the dense roots (no root
    # within rounding of one)
    K, B, _ = pencil(name)
    roots = dense(K, B)
    cuts = np.sqrt(roots[:-1] * roots[1:])[:6]
    counts = [roots_below(scipy.sparse.csc_matrix(K), scipy.sparse.csc_matrix(B), c)
              for c in np.r_[roots[0] / 2, cuts]]
    assert counts == list(range(len(cuts) + 1))


def test_the_inertia_is_the_eigenvalue_signs_of_an_indefinite_matrix():
    # a shifted 1-D Laplacian: eigenvalues 2 - 2 cos(k pi / (n + 1)) - shift, known in
    # closed form; LDL^T without pivoting is exact in its signs (no pivot below 1e-3)
    n, shift = 50, 1.3
    laplacian = scipy.sparse.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n, n), format="csc")
    counted, _ = negative_pivots((laplacian - shift * scipy.sparse.identity(n)).tocsc())
    eigenvalues = 2.0 - 2.0 * np.cos(np.arange(1, n + 1) * np.pi / (n + 1))
    assert counted == np.count_nonzero(eigenvalues < shift)


@pytest.mark.parametrize("name", ISOTROPIC)
def test_sparse_roots_are_the_dense_ones_on_the_bundled_rotors(name):
    K, B, top_hz = pencil(name)
    max_mu = (TWO_PI * 4.0 * top_hz) ** 2
    below = sparse_synchronous_roots(K, B, max_mu=max_mu)
    assert below is not None
    assert_dense_roots(K, B, below, max_mu)
    lowest = sparse_synchronous_roots(K, B, lowest=4)
    assert lowest is not None and len(lowest[0]) >= 4
    assert_dense_roots(K, B, lowest)


def map_condition(problem, stiffness: np.ndarray) -> float:
    """The largest kappa of the lowest four roots over the map's rows (the stiffest bearings
    condition them worst: eps kappa up to 4e-9 on the bundled rotors at 1e10 N/m)."""
    base = optirotor.assemble(with_stiffness(problem, 0.0))
    unit = optirotor.assemble(with_stiffness(problem, 1.0)).K - base.K
    plane = plane_of(base)
    unit = plane_block(unit, plane.x, plane.y, plane.sign)
    worst = 0.0
    for k in stiffness:
        synchronous = dataclasses.replace(plane, K=plane.K + k * unit).synchronous()
        K, B = synchronous.K, np.real(synchronous.M)
        mu, vectors = sparse_synchronous_roots(K, B, lowest=4)
        worst = max(worst, condition(K, B, mu[:4], vectors[:, :4]).max())
    return worst


@pytest.mark.parametrize("name", ["jeffcott", "jeffcott_support_massless", "two_disk_rotor"])
def test_the_analysis_criticals_and_map_are_the_same_on_either_route(name, monkeypatch):
    # the public functions, the sparse route forced at every size against the dense one, to
    # 10 eps kappa of the worst conditioned root (a speed's relative error is half its mu's)
    problem = optirotor.load_problem(ROOT / "problems" / f"{name}.toml")
    model = optirotor.assemble(problem)
    top_hz = 4 * problem.analysis.speed_range_hz[1]
    stiffness = np.logspace(5, 10, 6)
    routes = {}
    for route, smallest in (("dense", math.inf), ("sparse", 0)):
        monkeypatch.setattr(critical, "SPARSE_MIN_DOFS", smallest)
        routes[route] = (undamped_critical_speeds(model, top_hz),
                         critical_speed_map(problem, stiffness, math.inf))
    K, B, _ = pencil(name)
    mu, vectors = sparse_synchronous_roots(K, B, max_mu=(TWO_PI * top_hz) ** 2)
    rtol = 10 * EPS * condition(K, B, mu, vectors).max()
    np.testing.assert_allclose(routes["sparse"][0], routes["dense"][0], rtol=rtol)
    rtol = 10 * EPS * map_condition(problem, stiffness)
    for sparse_row, dense_row in zip(routes["sparse"][1], routes["dense"][1], strict=True):
        np.testing.assert_allclose(sparse_row, dense_row, rtol=rtol)


@pytest.fixture(scope="module")
def fine():
    """The Jeffcott rotor cut into 200 elements (402 complex-coordinate dofs)."""
    return fine_jeffcott(200, 500)


def test_the_fine_mesh_roots_are_the_dense_ones(fine):
    model = optirotor.assemble(fine)
    synchronous = plane_of(model).synchronous()
    K, B = synchronous.K, np.real(synchronous.M)
    assert K.shape == (402, 402)
    max_mu = (TWO_PI * 3000.0) ** 2
    found = sparse_synchronous_roots(K, B, max_mu=max_mu)
    assert found is not None and len(found[0]) >= 5
    assert_dense_roots(K, B, found, max_mu)
    # the symmetric-definite solve of B x = nu K x agrees to 1e-10 (its error on the largest
    # nu is eps times the spread of the spectrum it resolves, and Lanczos' the same)
    nu = scipy.linalg.eigh(B, K, eigvals_only=True)
    np.testing.assert_allclose(found[0], np.sort(1.0 / nu[nu > 1.0 / max_mu]), rtol=1e-10)


def test_the_fine_mesh_analysis_goes_the_sparse_route(fine, monkeypatch):
    # the size is above the crossover: undamped_critical_speeds and the map solve sparsely
    # (every solve counted), with the dense answers to 10 eps kappa of the worst conditioned
    # root (kappa 6e7 at this mesh: the QZ roots are the less accurate ones)
    model = optirotor.assemble(fine)
    calls = []
    solve = sparse_roots.sparse_synchronous_roots
    monkeypatch.setattr(critical, "sparse_synchronous_roots",
                        lambda *a, **k: calls.append(1) or solve(*a, **k))
    stiffness = np.array([1e6, 1e8, 1e10])
    sparse = (undamped_critical_speeds(model, 100.0), critical_speed_map(fine, stiffness, math.inf))
    assert len(calls) == 1 + len(stiffness)
    monkeypatch.setattr(critical, "SPARSE_MIN_DOFS", math.inf)
    reference = (undamped_critical_speeds(model, 100.0), critical_speed_map(fine, stiffness,
                                                                             math.inf))
    assert len(calls) == 1 + len(stiffness)
    synchronous = plane_of(model).synchronous()
    K, B = synchronous.K, np.real(synchronous.M)
    mu, vectors = solve(K, B, max_mu=(TWO_PI * 100.0) ** 2)
    np.testing.assert_allclose(sparse[0], reference[0],
                               rtol=10 * EPS * condition(K, B, mu, vectors).max())
    rtol = 10 * EPS * map_condition(fine, stiffness)
    for sparse_row, dense_row in zip(sparse[1], reference[1], strict=True):
        assert len(sparse_row) == len(dense_row) == 4
        np.testing.assert_allclose(sparse_row, dense_row, rtol=rtol)


def thin_disk_rotor(polar_ratio: float):
    """A 1 m shaft on two bearings with a large disk at mid-span, Ip = ``polar_ratio`` Id:
    at 2 the disk's m - g entry is -Id, so m - g is indefinite."""
    return rotor_problem([segment(1.0, 0.05, 40)],
                         disks=[{"name": "disk", "position": 0.5, "mass": 40.0, "Id": 2.0,
                                 "Ip": polar_ratio * 2.0}],
                         bearings=[{"name": "B1", "position": 0.0, "k": 1e8},
                                   {"name": "B2", "position": 1.0, "k": 1e8}])


def test_an_indefinite_mass_matrix_keeps_the_count():
    # a disk with Ip = 2 Id: its tilting whirl has no forward synchronous root (the pencil
    # loses one against Ip = 0), and the count, the found roots and QZ agree on that
    counts = {}
    for ratio in (0.0, 2.0):
        synchronous = plane_of(optirotor.assemble(thin_disk_rotor(ratio))).synchronous()
        K, B = synchronous.K, np.real(synchronous.M)
        if ratio:
            assert np.linalg.eigvalsh(B).min() < 0.0
        max_mu = (TWO_PI * 2000.0) ** 2
        found = sparse_synchronous_roots(K, B, max_mu=max_mu)
        assert found is not None
        assert_dense_roots(K, B, found, max_mu)
        counts[ratio] = roots_below(scipy.sparse.csc_matrix(K), scipy.sparse.csc_matrix(B),
                                    max_mu)
        assert counts[ratio] == len(found[0])
    assert counts[2.0] == counts[0.0] - 1


def test_the_count_enlarges_a_short_request():
    # two Lanczos pairs asked for five roots below the cut: the count sees three missing and
    # the second request, twice the count plus the extra pairs, finds all five
    K, B, _ = pencil("two_disk_rotor")
    roots = dense(K, B)
    cut = float(np.sqrt(roots[4] * roots[5]))
    requests = []
    solve = sparse_roots.lanczos_roots
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(sparse_roots, "lanczos_roots",
                      lambda K, B, lu, pairs: requests.append(pairs) or solve(K, B, lu, pairs))
        found = sparse_synchronous_roots(K, B, max_mu=cut, pairs=2)
    assert requests == [2, 2 * 5 + 2 * sparse_roots.EXTRA_PAIRS]
    assert_dense_roots(K, B, found, cut)


@pytest.mark.parametrize("mode", ["cut", "lowest"])
def test_a_missed_root_is_caught_by_the_count(mode, monkeypatch):
    # a Lanczos that loses its second root every time: the count disagrees with what was
    # found, the route refuses, and synchronous_roots answers densely (the same roots)
    K, B, top_hz = pencil("two_disk_rotor")
    solve = sparse_roots.lanczos_roots

    def lossy(*args):
        mu, vectors = solve(*args)
        return np.delete(mu, 1), np.delete(vectors, 1, axis=1)

    monkeypatch.setattr(sparse_roots, "lanczos_roots", lossy)
    options = {"max_mu": (TWO_PI * 4.0 * top_hz) ** 2} if mode == "cut" else {"lowest": 4}
    assert sparse_synchronous_roots(K, B, **options) is None
    monkeypatch.setattr(critical, "SPARSE_MIN_DOFS", 0)
    answered = synchronous_roots(massless_marker(B), K, B, vectors=False, **options)[0]
    reference = dense(K, B)
    np.testing.assert_allclose(answered, reference[:len(answered)], rtol=1e-13)
    assert len(answered) == (4 if mode == "lowest" else np.count_nonzero(
        reference <= options.get("max_mu", 0.0)))


def test_the_route_steps_aside_where_its_proof_does_not_hold(monkeypatch):
    # K not positive definite (a massless support without static stiffness: aero_hp_rotor at
    # rest), cross-coupled bearings (K not symmetric: compressor_tilting_pad on its two
    # planes), and the undamped criticals are still the dense ones
    K, B, _ = pencil("aero_hp_rotor")
    assert sparse_synchronous_roots(K, B, lowest=4) is None
    problem = optirotor.load_problem(ROOT / "problems" / "compressor_tilting_pad.toml")
    model = optirotor.assemble(problem)
    assert not np.array_equal(model.K, model.K.T)
    assert sparse_synchronous_roots(model.K, model.M - 1j * model.G, lowest=4) is None
    top = 2 * problem.analysis.speed_range_hz[1]
    expected = undamped_critical_speeds(model, top, real_tolerance=0.2)
    monkeypatch.setattr(critical, "SPARSE_MIN_DOFS", 0)
    assert undamped_critical_speeds(model, top, real_tolerance=0.2) == expected


def anisotropic_rotor():
    """A two-disk rotor with gyroscopics on bearings of kxx = 2 kyy: no complex coordinates,
    the two-plane Hermitian pencil K - mu (M - i G)."""
    return rotor_problem([segment(1.2, 0.05, 30)],
                         disks=[{"name": "d1", "position": 0.3, "mass": 20.0, "Id": 0.3,
                                 "Ip": 0.5},
                                {"name": "d2", "position": 0.9, "mass": 15.0, "Id": 0.2,
                                 "Ip": 0.35}],
                         bearings=[{"name": "B1", "position": 0.0, "kxx": 2e7, "kyy": 1e7},
                                   {"name": "B2", "position": 1.2, "kxx": 2e7, "kyy": 1e7}])


TWO_PLANE_TOP_HZ = 2000.0
"""Fourteen roots of the two-plane pencil below it, six of them forward."""


def test_the_two_plane_hermitian_pencil_goes_the_same_route(monkeypatch):
    # complex Hermitian B = M - i G with K real symmetric positive definite: the same count
    # (a Hermitian congruence), and the same forward roots, each vector classified by its
    # whirl as the QZ ones are
    model = optirotor.assemble(anisotropic_rotor())
    assert plane_of(model) is None
    B = model.M - 1j * model.G
    max_mu = (TWO_PI * TWO_PLANE_TOP_HZ) ** 2
    found = sparse_synchronous_roots(model.K, B, max_mu=max_mu)
    assert found is not None and found[1].dtype == complex
    assert_dense_roots(model.K, B, found, max_mu)
    rtol = 10 * EPS * condition(model.K, B, *found).max()
    routes = {}
    for route, smallest in (("dense", math.inf), ("sparse", 0)):
        monkeypatch.setattr(critical, "SPARSE_MIN_DOFS", smallest)
        routes[route] = (undamped_critical_speeds(model, TWO_PLANE_TOP_HZ),
                         undamped_critical_speeds(model, math.inf, lowest=3))
    assert len(routes["dense"][0]) >= 3
    np.testing.assert_allclose(routes["sparse"][0], routes["dense"][0], rtol=rtol)
    np.testing.assert_allclose(routes["sparse"][1], routes["dense"][1], rtol=rtol)


@pytest.mark.parametrize("parameter", ["bearing", "support"])
def test_a_map_row_is_the_model_at_that_stiffness(parameter):
    # the map's complex-coordinate blocks, found once, are those of the model with
    # K(k) = K(0) + k (K(1) - K(0)): the same floats, so the same criticals exactly
    problem = optirotor.load_problem(ROOT / "problems" / "jeffcott_support_mass.toml")
    k = 3e7
    row = critical_speed_map(problem, np.array([k]), math.inf, parameter=parameter)[0]
    base = optirotor.assemble(with_stiffness(problem, 0.0, parameter))
    unit = optirotor.assemble(with_stiffness(problem, 1.0, parameter)).K - base.K
    model = dataclasses.replace(base, K=base.K + k * unit)
    assert row == undamped_critical_speeds(model, math.inf)[:4]


@pytest.mark.parametrize(("lowest", "solves"), [(6, 1), (7, 2)])
def test_the_lowest_forward_roots_are_solved_again_when_the_first_set_falls_short(
        lowest, solves, monkeypatch):
    # the lowest 2 n + 2 roots of the anisotropic rotor hold its lowest 6 forward ones, not
    # its lowest 7 (backward whirls crowd below them): the second solve takes every root,
    # and both answers are the dense route's to 10 eps kappa
    model = optirotor.assemble(anisotropic_rotor())
    calls = []
    solve = critical.forward_synchronous_roots
    monkeypatch.setattr(critical, "forward_synchronous_roots",
                        lambda *a, **k: calls.append(1) or solve(*a, **k))
    monkeypatch.setattr(critical, "SPARSE_MIN_DOFS", 0)
    sparse = undamped_critical_speeds(model, math.inf, lowest=lowest)
    assert len(calls) == solves
    monkeypatch.setattr(critical, "SPARSE_MIN_DOFS", math.inf)
    reference = undamped_critical_speeds(model, math.inf, lowest=lowest)
    assert len(sparse) == len(reference) == lowest
    B = model.M - 1j * model.G
    found = sparse_synchronous_roots(model.K, B, max_mu=(TWO_PI * 1.01 * reference[-1]) ** 2)
    rtol = 10 * EPS * condition(model.K, B, *found).max()
    np.testing.assert_allclose(sparse, reference, rtol=rtol)
