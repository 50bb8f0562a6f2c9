"""Rigid disk at one node: dofs (u_x, u_y, phi_x, phi_y)."""

from __future__ import annotations

from typing import Any

from optirotor.elements.backend import matrix


def disk_element(mass: Any, Id: Any, Ip: Any) -> dict[str, Any]:
    """Mass and gyroscopic matrices of a rigid disk.

    The spin kinetic energy 1/2 Ip (Omega + phidot_x phi_y)^2 gives the gyroscopic moments
    Ip Omega phidot_y (about x) and -Ip Omega phidot_x (about y): forward whirl stiffens.

    Examples
    --------
    >>> float(disk_element(10.0, 0.1, 0.2)["G"][2, 3])
    0.2
    """
    M = matrix([[mass, 0.0, 0.0, 0.0], [0.0, mass, 0.0, 0.0], [0.0, 0.0, Id, 0.0],
                [0.0, 0.0, 0.0, Id]])
    G = matrix([[0.0] * 4, [0.0] * 4, [0.0, 0.0, 0.0, Ip], [0.0, 0.0, -Ip, 0.0]])
    return {"M": M, "G": G}
