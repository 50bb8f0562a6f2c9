"""Element matrices: closed forms against quadrature of their own shape functions, basic
invariants (symmetry, rigid-body mass, skew gyroscopics), and CasADi = float."""

from __future__ import annotations

import casadi
import numpy as np
import pytest

from optirotor.elements.shaft import (
    cowper_shear_coefficient,
    plane_rotary_mass,
    plane_stiffness,
    plane_translational_mass,
    shaft_element,
)


def interdependent_shape_functions(xi, L, phi):
    """Friedman-Kosmatka shape functions: w = N_w q, theta = N_t q, q = (w1, t1, w2, t2)."""
    f = 1.0 / (1.0 + phi)
    N_w = f * np.array([1 - 3 * xi**2 + 2 * xi**3 + phi * (1 - xi),
                        L * (xi - 2 * xi**2 + xi**3 + phi * (xi - xi**2) / 2),
                        3 * xi**2 - 2 * xi**3 + phi * xi,
                        L * (-xi**2 + xi**3 + phi * (-xi + xi**2) / 2)])
    N_t = f * np.array([6 * (-xi + xi**2) / L, 1 - 4 * xi + 3 * xi**2 + phi * (1 - xi),
                        6 * (xi - xi**2) / L, -2 * xi + 3 * xi**2 + phi * xi])
    dN_w = f * np.array([(-6 * xi + 6 * xi**2 - phi) / L,
                         1 - 4 * xi + 3 * xi**2 + phi * (1 - 2 * xi) / 2,
                         (6 * xi - 6 * xi**2 + phi) / L,
                         -2 * xi + 3 * xi**2 + phi * (-1 + 2 * xi) / 2])
    dN_t = f * np.array([6 * (-1 + 2 * xi) / L**2, (-4 + 6 * xi - phi) / L,
                         6 * (1 - 2 * xi) / L**2, (-2 + 6 * xi + phi) / L])
    return N_w, N_t, dN_w, dN_t


@pytest.mark.parametrize("phi", [0.0, 0.05, 0.8])
def test_plane_matrices_equal_quadrature_of_shape_functions(phi):
    # 6-point Gauss integrates the degree <= 6 products exactly: agreement to rounding. The
    # quadrature is six elementwise products and sums (no BLAS), the closed form a few
    # terms: each entry errs by a few eps of the matrix's scale (rhoA L ~ 2 kg, rhoI L ~
    # 3e-4 kg m^2, 12 EI / L^3 ~ 1.5e8 N/m), which atol (1e-14, 1e-6: ~20 eps of the scale)
    # and rtol 1e-12 (1e-11 for K, whose shear and bending parts cancel) cover; a wrong
    # coefficient in a closed form is off by percents.
    L, EI, rhoA, rhoI = 0.13, 2.7e4, 15.3, 2.1e-3
    kGA = 12 * EI / (phi * L**2) if phi else None
    points, weights = np.polynomial.legendre.leggauss(6)
    xi, w = (points + 1) / 2, weights / 2 * L
    Mt, Mr, Kb, Ks = (np.zeros((4, 4)) for _ in range(4))
    for x, wx in zip(xi, w, strict=True):
        N_w, N_t, dN_w, dN_t = interdependent_shape_functions(x, L, phi)
        Mt += wx * rhoA * np.outer(N_w, N_w)
        Mr += wx * rhoI * np.outer(N_t, N_t)
        Kb += wx * EI * np.outer(dN_t, dN_t)
        if kGA:
            gamma = dN_w - N_t
            Ks += wx * kGA * np.outer(gamma, gamma)
    np.testing.assert_allclose(plane_translational_mass(rhoA, L, phi), Mt, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(plane_rotary_mass(rhoI, L, phi), Mr, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(plane_stiffness(EI, L, phi), Kb + Ks, rtol=1e-11, atol=1e-6)


def test_shaft_element_invariants():
    e = shaft_element(0.2, 0.06, 0.02, 2.11e11, 8.12e10, 7810.0, 0.3)
    M, K, G = e["M"], e["K"], e["G"]
    np.testing.assert_allclose(M, M.T, atol=1e-14)
    np.testing.assert_allclose(K, K.T, rtol=1e-12)
    np.testing.assert_allclose(G, -G.T, atol=1e-14)
    # rigid translation in x carries the element mass rho A L; K annihilates rigid motions
    area = np.pi / 4 * (0.06**2 - 0.02**2)
    rigid_x = np.array([1, 0, 0, 0, 1, 0, 0, 0.0])
    assert rigid_x @ M @ rigid_x == pytest.approx(7810.0 * area * 0.2, rel=1e-12)
    rigid_tilt = np.array([-0.1, 0, 0, 1, 0.1, 0, 0, 1.0])  # rotation about y through the middle
    np.testing.assert_allclose(K @ rigid_tilt, 0, atol=1e-6 * np.abs(K).max())
    assert np.linalg.matrix_rank(K) == 4  # two rigid translations + two rigid tilts


def test_cowper_coefficient_of_thin_tube_tends_to_half():
    # thin-walled tube: kappa -> 2 (1 + nu) / (4 + 3 nu) (Cowper 1966)
    nu = 0.3
    assert cowper_shear_coefficient(nu, 0.999999, 1.0) == pytest.approx(2 * 1.3 / 4.9, rel=1e-6)


def test_casadi_symbols_give_the_float_matrices():
    L, D = casadi.SX.sym("L"), casadi.SX.sym("D")
    symbolic = shaft_element(L, D, 0.01, 2.11e11, 8.12e10, 7810.0, 0.3)
    numeric = shaft_element(0.15, 0.05, 0.01, 2.11e11, 8.12e10, 7810.0, 0.3)
    for name in ("M", "K", "G"):
        f = casadi.Function("f", [L, D], [symbolic[name]])
        # the same formulas evaluated by CasADi's virtual machine (its own operation order
        # and simplifications) against numpy: a few eps per entry, rtol 1e-13 (~450 eps),
        # atol 1e-9 against entries of 1e3-1e9; a formula the backend misses is O(1)
        np.testing.assert_allclose(np.array(f(0.15, 0.05)), numeric[name], rtol=1e-13, atol=1e-9)
