"""Undamped forward synchronous critical speeds, and the critical speed map.

With damping removed, forward synchronous whirl q = Re(Q e^{i W t}) needs
(K - W^2 (M - i G)) Q = 0: a linear eigenproblem in mu = W^2 whose second matrix
M - i G is Hermitian but indefinite (thin disks), so a general (QZ) solver is used.
Eigenvectors are classified by their forward fraction; the backward synchronous roots
of the same pencil are left out.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.linalg

from optirotor.methods.modal import shaft_rows
from optirotor.methods.statespace import condense_static
from optirotor.methods.whirl import forward_fraction
from optirotor.model.assembly import RotorModel, assemble
from optirotor.spec.problem import Problem

TWO_PI = 2.0 * math.pi
REAL_TOLERANCE = 1e-8
"""|Im mu| / |mu| above this is not a real synchronous root."""


def undamped_critical_speeds(model: RotorModel, max_hz: float,
                             real_tolerance: float = REAL_TOLERANCE) -> list[float]:
    """Forward synchronous critical speeds below ``max_hz`` of the undamped model, Hz.

    Cross-coupled stiffness (kxy != kyx) makes the pencil non-Hermitian and its roots
    slightly complex; a larger ``real_tolerance`` keeps them (as seeds for the damped
    critical-speed search), with sqrt(Re mu) as the speed."""
    massless = model.massless.tolist()
    kept = [i for i in range(model.dofs.size) if i not in massless]
    K, _ = condense_static(model.K, massless, kept)
    pencil = model.M[np.ix_(kept, kept)] - 1j * model.G[np.ix_(kept, kept)]
    mu, vectors = scipy.linalg.eig(K, pencil)
    finite = np.isfinite(mu) & (np.abs(mu.imag) <= real_tolerance * np.abs(mu)) & (mu.real > 0)
    mu, vectors = mu[finite].real, vectors[:, finite]
    x_rows, y_rows = shaft_rows(model)  # shaft dofs come first, so kept indices equal them
    forward = forward_fraction(vectors[x_rows], vectors[y_rows]) > 0.5
    speeds = np.sort(np.sqrt(mu[forward]) / TWO_PI)
    return speeds[speeds <= max_hz].tolist()


def with_stiffness(problem: Problem, stiffness: float, parameter: str = "bearing") -> Problem:
    """The problem with every bearing (or every support) isotropic of ``stiffness`` and all
    damping removed."""
    iso = ((stiffness, 0.0), (0.0, stiffness))
    zero = ((0.0, 0.0), (0.0, 0.0))
    bearings = tuple(dataclasses.replace(b, damping=zero, **({"stiffness": iso}
                                         if parameter == "bearing" else {}))
                     for b in problem.bearings)
    supports = tuple(dataclasses.replace(s, damping=(0.0, 0.0), **({"stiffness": (stiffness,) * 2}
                                         if parameter == "support" else {}))
                     for s in problem.supports)
    return dataclasses.replace(problem, bearings=bearings, supports=supports)


def critical_speed_map(problem: Problem, stiffness_n_per_m: np.ndarray, max_hz: float,
                       count: int = 4, parameter: str = "bearing") -> list[list[float]]:
    """The lowest ``count`` undamped forward criticals (Hz) for each stiffness value of every
    bearing (``parameter="bearing"``) or every support (``"support"``).

    The matrices are affine in that stiffness: K(k) = K(0) + k (K(1) - K(0)), so the model is
    assembled twice, not once per stiffness value.
    """
    if parameter not in ("bearing", "support"):
        raise ValueError(f"parameter must be 'bearing' or 'support', got {parameter!r}")
    base = assemble(with_stiffness(problem, 0.0, parameter))
    unit = assemble(with_stiffness(problem, 1.0, parameter)).K - base.K
    rows = []
    for k in stiffness_n_per_m:
        model = dataclasses.replace(base, K=base.K + k * unit)
        rows.append(undamped_critical_speeds(model, max_hz)[:count])
    return rows
