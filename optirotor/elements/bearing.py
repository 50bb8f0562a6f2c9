"""Bearing (journal to support or ground) and support (mass on spring/damper to ground)."""

from __future__ import annotations

from typing import Any

from optirotor.elements.backend import matrix


def link_element(coefficients: Any) -> Any:
    """4 x 4 matrix of a 2 x 2 link between journal (x, y) and support (x, y).

    Force on the journal -S (u_j - u_s), on the support +S (u_j - u_s), for S = K or C.

    Examples
    --------
    >>> link_element([[1.0, 2.0], [3.0, 4.0]])[0].tolist()
    [1.0, 2.0, -1.0, -2.0]
    """
    s = coefficients
    return matrix([[s[0][0], s[0][1], -s[0][0], -s[0][1]],
                   [s[1][0], s[1][1], -s[1][0], -s[1][1]],
                   [-s[0][0], -s[0][1], s[0][0], s[0][1]],
                   [-s[1][0], -s[1][1], s[1][0], s[1][1]]])


def ground_element(coefficients: Any) -> Any:
    """2 x 2 matrix of a link from (x, y) to ground."""
    s = coefficients
    return matrix([[s[0][0], s[0][1]], [s[1][0], s[1][1]]])


def support_mass(mass: Any) -> Any:
    """2 x 2 mass matrix of a support in (x, y)."""
    return matrix([[mass, 0.0], [0.0, mass]])


def diagonal(pair: Any) -> list[list[Any]]:
    """[[a, 0], [0, b]] from (a, b)."""
    return [[pair[0], 0.0], [0.0, pair[1]]]
