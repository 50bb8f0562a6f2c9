"""Logarithmic decrements of the damped modes at one speed and their exact derivatives.

At spin W the roots lambda = sigma + i omega of Z(lambda) = lambda^2 M + lambda (C + W G) + K
come from the state space (:class:`~optirotor.methods.statespace.StateSpace`, massless dofs
handled exactly). For a simple root with right and left vectors x, y on every dof
(Z x = 0, y^H Z = 0; y from the bordered matrix of the root, as in
:mod:`optirotor.methods.tabulated_critical`):

    d lambda / d v = -y^H (lambda^2 dM + lambda (dC + W dG) + dK) x / y^H (2 lambda M + C + W G) x

and the log decrement delta = -2 pi sigma / omega has
d delta = -2 pi (d sigma omega - sigma d omega) / omega^2.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from optirotor.methods.statespace import StateSpace
from optirotor.methods.tabulated_critical import eigenpair

TWO_PI = 2.0 * math.pi


def left_vector(Z: np.ndarray, Zl: np.ndarray, x: np.ndarray) -> np.ndarray:
    """y with y^H Z = 0 and y^H Zl x = 1, from the bordered matrix [[Z, Zl x], [x^H, 0]]."""
    n = len(x)
    J = np.zeros((n + 1, n + 1), dtype=complex)
    J[:n, :n], J[:n, n], J[n, :n] = Z, Zl @ x, x.conj() / np.vdot(x, x)
    return scipy.linalg.lu_solve(scipy.linalg.lu_factor(J, check_finite=False),
                                 np.r_[np.zeros(n), 1.0], trans=2)[:n]


def log_decrements(model, values: np.ndarray, speed_hz: float, max_hz: float,
                   previous: list | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(damped frequencies Hz, log decrements, d log dec / d v) of every root with damped
    frequency up to ``max_hz`` at spin ``speed_hz``, ascending by frequency.

    ``model``: a design model (:class:`~optirotor.optimize.design.AffineModel` interface);
    bearings and seals given against rotor speed are taken at ``speed_hz``. ``previous``:
    the roots of :func:`continued_log_decrements` at another point, continued from instead
    of the dense eigen-solve.
    """
    frequency, delta, slope, _ = continued_log_decrements(model, values, speed_hz, max_hz,
                                                          previous)
    return frequency, delta, slope


CONTINUATION_STEP = 0.05
"""A continued root whose damped frequency moves by more than this fraction is not trusted
(Newton may have changed modes): the roots are solved afresh."""


def continued_log_decrements(model, values: np.ndarray, speed_hz: float, max_hz: float,
                             previous: list | None = None
                             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    """:func:`log_decrements` and its roots [(lambda, x)], for the next point to continue
    from. With ``previous`` each root is continued by Newton on Z(lambda) x = 0 at the new
    values (:func:`~optirotor.methods.tabulated_critical.eigenpair`: the same root, exact at
    convergence) instead of the dense eigen-solve; when a Newton fails, a root moves by
    more than :data:`CONTINUATION_STEP` or leaves ``max_hz``, or two reach one root, the
    roots are solved afresh. A mode entering the range is not seen by a continuation: the
    optimiser fixes its log-decrement rows per solve at a dense solve
    (:meth:`~optirotor.optimize.statement.Statement.fix_stability_rows`), and its
    verification judges every mode."""
    at = speed_hz if getattr(model, "speed_dependent", False) else None
    M, K, C, G = model.matrices(values, at) if at is not None else model.matrices(values)
    dM, dK, dC, dG = model.derivatives(values, at) if at is not None else \
        model.derivatives(values)
    W = TWO_PI * speed_hz
    roots = _continued(model, values, speed_hz, max_hz, previous) if previous else None
    if roots is None:
        state = StateSpace.of_matrices(M, K, C, G)
        found = state.roots(W)
        keep = found.eigenvalues.imag / TWO_PI <= max_hz
        roots = list(zip(found.eigenvalues[keep], found.vectors[:, keep].T, strict=True))
    D = C + W * G
    frequency, delta, slope = [], [], []
    for value, x in roots:
        Z = value**2 * M + value * D + K
        y = left_vector(Z, 2 * value * M + D, x)
        dZ = value**2 * dM + value * (dC + W * dG) + dK
        dlam = -np.einsum("i,vij,j->v", y.conj(), dZ, x)
        sigma, omega = value.real, value.imag
        frequency.append(omega / TWO_PI)
        delta.append(-TWO_PI * sigma / omega)
        slope.append(-TWO_PI * (dlam.real * omega - sigma * dlam.imag) / omega**2)
    return (np.array(frequency), np.array(delta), np.array(slope).reshape(len(roots), -1),
            roots)


def _continued(model, values: np.ndarray, speed_hz: float, max_hz: float,
               previous: list) -> list | None:
    """The ``previous`` roots continued to ``values`` (see :func:`continued_log_decrements`),
    ascending by frequency, or None."""
    rotor = model.rotor_model(values)
    roots = []
    for value, x in previous:
        try:
            new, vector, _ = eigenpair(rotor, speed_hz, value, x)
        except (ArithmeticError, np.linalg.LinAlgError, ZeroDivisionError):
            return None
        if not (0.0 < new.imag / TWO_PI <= max_hz) or \
                abs(new.imag - value.imag) > CONTINUATION_STEP * abs(value.imag) or \
                any(abs(new - r) <= 1e-8 * abs(new) for r, _ in roots):
            return None
        roots.append((new, vector))
    return sorted(roots, key=lambda r: r[0].imag)
