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


def undamped_critical_speeds(model: RotorModel, max_hz: float) -> list[float]:
    """Forward synchronous critical speeds below ``max_hz`` of the undamped model, Hz."""
    massless = model.massless.tolist()
    kept = [i for i in range(model.dofs.size) if i not in massless]
    K, _ = condense_static(model.K, massless, kept)
    pencil = model.M[np.ix_(kept, kept)] - 1j * model.G[np.ix_(kept, kept)]
    mu, vectors = scipy.linalg.eig(K, pencil)
    finite = np.isfinite(mu) & (np.abs(mu.imag) <= REAL_TOLERANCE * np.abs(mu)) & (mu.real > 0)
    mu, vectors = mu[finite].real, vectors[:, finite]
    x_rows, y_rows = shaft_rows(model)  # shaft dofs come first, so kept indices equal them
    forward = forward_fraction(vectors[x_rows], vectors[y_rows]) > 0.5
    speeds = np.sort(np.sqrt(mu[forward]) / TWO_PI)
    return speeds[speeds <= max_hz].tolist()


def with_bearing_stiffness(problem: Problem, stiffness: float) -> Problem:
    """The problem with every bearing isotropic of ``stiffness`` and all damping removed."""
    bearings = tuple(dataclasses.replace(b, stiffness=((stiffness, 0.0), (0.0, stiffness)),
                                         damping=((0.0, 0.0), (0.0, 0.0)))
                     for b in problem.bearings)
    return dataclasses.replace(problem, bearings=bearings)


def critical_speed_map(problem: Problem, stiffness_n_per_m: np.ndarray, max_hz: float,
                       count: int = 4) -> list[list[float]]:
    """The lowest ``count`` undamped forward criticals (Hz) for each bearing stiffness.

    The matrices are affine in the bearing stiffness: K(k) = K(0) + k (K(1) - K(0)), so the
    model is assembled twice, not once per stiffness value.
    """
    base = assemble(with_bearing_stiffness(problem, 0.0))
    unit = assemble(with_bearing_stiffness(problem, 1.0)).K - base.K
    rows = []
    for k in stiffness_n_per_m:
        model = dataclasses.replace(base, K=base.K + k * unit)
        rows.append(undamped_critical_speeds(model, max_hz)[:count])
    return rows
