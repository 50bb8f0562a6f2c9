"""Rotating shaft element, 2 nodes x 4 dofs (u_x, u_y, phi_x, phi_y) per node.

The element is written first in one bending plane, with coordinates (w1, theta1, w2, theta2)
where theta is the cross-section rotation (= dw/dz for Euler-Bernoulli), using the
interdependent interpolation of Timoshenko beams (Friedman & Kosmatka 1993; Nelson 1980,
the formulation ROSS uses). Phi = 12 E I / (kappa G A L^2) is the shear parameter
(0 gives Euler-Bernoulli with rotary inertia). The x-z plane carries (u_x, phi_y) and the
y-z plane (u_y, -phi_x), because phi_y = du_x/dz and phi_x = -du_y/dz for small rotations.

The gyroscopic matrix follows from the spin kinetic energy rho J Omega int phi_x' phi_y dz
(J = 2 I): with L_g = qdot^T A q the equations of motion get Omega G qdot, G = A - A^T.
"""

from __future__ import annotations

import math
from typing import Any

from optirotor.elements.backend import matrix

# plane dof a -> (global dof within the 8-dof element, sign)
XZ_PLANE = ((0, 1.0), (3, 1.0), (4, 1.0), (7, 1.0))
YZ_PLANE = ((1, 1.0), (2, -1.0), (5, 1.0), (6, -1.0))


def cowper_shear_coefficient(nu: float, inner_diameter: Any, outer_diameter: Any) -> Any:
    """Cowper's shear coefficient of a hollow circular section.

    kappa = 6 (1 + nu)(1 + r^2)^2 / ((7 + 6 nu)(1 + r^2)^2 + (20 + 12 nu) r^2), r = d/D.

    Examples
    --------
    >>> round(cowper_shear_coefficient(0.3, 0.0, 1.0), 6)  # solid: 6(1+nu)/(7+6nu)
    0.886364
    """
    r2 = (inner_diameter / outer_diameter) ** 2
    return 6.0 * (1.0 + nu) * (1.0 + r2) ** 2 / ((7.0 + 6.0 * nu) * (1.0 + r2) ** 2
                                                 + (20.0 + 12.0 * nu) * r2)


def section_properties(outer_diameter: Any, inner_diameter: Any) -> tuple[Any, Any]:
    """Area and second moment of area (A, I) of an annulus."""
    area = math.pi / 4.0 * (outer_diameter ** 2 - inner_diameter ** 2)
    inertia = math.pi / 64.0 * (outer_diameter ** 4 - inner_diameter ** 4)
    return area, inertia


def shear_parameter(E: Any, G: Any, kappa: Any, area: Any, inertia: Any, length: Any) -> Any:
    """Phi = 12 E I / (kappa G A L^2)."""
    return 12.0 * E * inertia / (kappa * G * area * length ** 2)


def plane_stiffness(EI: Any, length: Any, phi: Any) -> Any:
    """Bending + shear stiffness in one plane, coordinates (w1, theta1, w2, theta2)."""
    L = length
    f = EI / (L ** 3 * (1.0 + phi))
    a, b, c = 12.0 * f, 6.0 * L * f, (4.0 + phi) * L ** 2 * f
    d = (2.0 - phi) * L ** 2 * f
    return matrix([[a, b, -a, b], [b, c, -b, d], [-a, -b, a, -b], [b, d, -b, c]])


def plane_translational_mass(rhoA: Any, length: Any, phi: Any) -> Any:
    """Consistent translational mass rho A int N_w^T N_w dz in one plane."""
    L, p = length, phi
    f = rhoA * L / (1.0 + p) ** 2
    m1 = (13.0 / 35 + 7.0 * p / 10 + p ** 2 / 3) * f
    m2 = (11.0 / 210 + 11.0 * p / 120 + p ** 2 / 24) * L * f
    m3 = (9.0 / 70 + 3.0 * p / 10 + p ** 2 / 6) * f
    m4 = -(13.0 / 420 + 3.0 * p / 40 + p ** 2 / 24) * L * f
    m5 = (1.0 / 105 + p / 60 + p ** 2 / 120) * L ** 2 * f
    m6 = -(1.0 / 140 + p / 60 + p ** 2 / 120) * L ** 2 * f
    return matrix([[m1, m2, m3, m4], [m2, m5, -m4, m6], [m3, -m4, m1, -m2], [m4, m6, -m2, m5]])


def plane_rotary_mass(rhoI: Any, length: Any, phi: Any) -> Any:
    """Rotary inertia rho I int N_theta^T N_theta dz in one plane."""
    L, p = length, phi
    f = rhoI / (L * (1.0 + p) ** 2)
    r1 = 6.0 / 5 * f
    r2 = (1.0 / 10 - p / 2) * L * f
    r3 = (2.0 / 15 + p / 6 + p ** 2 / 3) * L ** 2 * f
    r4 = (-1.0 / 30 - p / 6 + p ** 2 / 6) * L ** 2 * f
    return matrix([[r1, r2, -r1, r2], [r2, r3, -r2, r4], [-r1, -r2, r1, -r2], [r2, r4, -r2, r3]])


def _both_planes(plane: Any) -> Any:
    """The 8 x 8 element matrix that applies ``plane`` in the x-z and the y-z plane."""
    rows = [[0.0] * 8 for _ in range(8)]
    for mapping in (XZ_PLANE, YZ_PLANE):
        for a, (i, si) in enumerate(mapping):
            for b, (j, sj) in enumerate(mapping):
                rows[i][j] = rows[i][j] + si * sj * plane[a, b]
    return matrix(rows)


def _gyroscopic(rotary: Any) -> Any:
    """G = A - A^T with A[yz_a, xz_b] = -2 s_a Mr[a, b] (spin energy, J = 2 I)."""
    rows = [[0.0] * 8 for _ in range(8)]
    for a, (i, si) in enumerate(YZ_PLANE):
        for b, (j, sj) in enumerate(XZ_PLANE):
            value = -2.0 * si * sj * rotary[a, b]
            rows[i][j] = rows[i][j] + value
            rows[j][i] = rows[j][i] - value
    return matrix(rows)


def shaft_element(length: Any, outer_diameter: Any, inner_diameter: Any, E: Any, G: Any,
                  rho: Any, nu: float, shear: bool = True) -> dict[str, Any]:
    """Mass, stiffness and gyroscopic matrices (per unit spin speed) of one shaft element.

    Parameters
    ----------
    length, outer_diameter, inner_diameter : float or casadi expression
        Element geometry, m.
    E, G, rho : float or casadi expression
        Young's modulus, shear modulus (Pa), density (kg/m^3).
    nu : float
        Poisson's ratio (for the shear coefficient).
    shear : bool
        Timoshenko (True) or Euler-Bernoulli (False); rotary inertia and gyroscopics are
        kept in both.

    Returns
    -------
    dict with "M", "K", "G": 8 x 8 matrices in dofs (u_x, u_y, phi_x, phi_y) of node 1
    then node 2; the gyroscopic force is Omega G qdot.

    Examples
    --------
    >>> e = shaft_element(0.1, 0.05, 0.0, 2.11e11, 8.12e10, 7810.0, 0.3)
    >>> import numpy as np
    >>> bool(np.allclose(e["G"], -e["G"].T)), bool(np.allclose(e["K"], e["K"].T))
    (True, True)
    """
    area, inertia = section_properties(outer_diameter, inner_diameter)
    if shear:
        kappa = cowper_shear_coefficient(nu, inner_diameter, outer_diameter)
        phi = shear_parameter(E, G, kappa, area, inertia, length)
    else:
        phi = 0.0
    stiffness = plane_stiffness(E * inertia, length, phi)
    translational = plane_translational_mass(rho * area, length, phi)
    rotary = plane_rotary_mass(rho * inertia, length, phi)
    return {"M": _both_planes(translational + rotary), "K": _both_planes(stiffness),
            "G": _gyroscopic(rotary)}
