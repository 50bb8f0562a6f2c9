"""The second derivatives of the band rows, for Ipopt's exact Hessian of the Lagrangian:
from the criticals' Hessians through the smooth maximum, or by differences of the exact
Jacobian where two criticals of a row nearly coincide."""

from __future__ import annotations

import numpy as np

from optirotor.optimize.clusters import EdgeCluster, edge_clusters
from optirotor.optimize.statement import Statement


def constraint_hessian(statement: Statement, x: np.ndarray, splits: list[int],
                       multipliers: np.ndarray) -> np.ndarray:
    """sum_r multipliers_r d^2 g_r / d x^2 of the band rows of
    :func:`~optirotor.optimize.rows.constraints` (in its row order; ``multipliers`` may be
    padded): each row is a smooth maximum of criticals over a band edge
    (:class:`EdgeCluster`) plus terms linear in x, so its Hessian is the smooth maximum's,
    from the criticals' Hessians. Where two criticals of one row nearly coincide
    (COINCIDENT_GAP) those are exact but huge, ~1 / the gap, and their sum loses every
    digit; the rows' Hessian is then taken by differences of their exact Jacobian instead
    (:func:`_differenced_hessian`)."""
    nz = len(statement.targets)
    terms = _weighted_clusters(statement, splits, multipliers, x[:nz])
    if any(cluster.coincident() for _, cluster in terms):
        return _differenced_hessian(statement, x, splits, multipliers)
    H = np.zeros((len(x), len(x)))
    indices = sorted({int(k) for _, cluster in terms for k in cluster.hessian_criticals})
    if indices:
        hessians = dict(zip(indices, statement.critical_hessians(x[:nz], indices),
                            strict=True))
        for multiplier, cluster in terms:
            H[:nz, :nz] += multiplier * cluster.hessian(hessians)
    return H


def _weighted_clusters(statement: Statement, splits: list[int], multipliers: np.ndarray,
                       z: np.ndarray) -> list[tuple[float, EdgeCluster]]:
    """(multiplier, :class:`EdgeCluster`) of the band rows at z with a nonzero multiplier."""
    speeds, dz = statement.criticals(z)
    return [(multipliers[row], cluster) for row, cluster in
            enumerate(edge_clusters(statement, splits, speeds, dz))
            if cluster is not None and multipliers[row] != 0.0]


DIFFERENCE_STEP = 3e-5
"""Step in z of :func:`_differenced_hessian`. At a crossing the exact Jacobian carries ~1e-8
of rounding (the two criticals' vectors are any mix of the pair's), so the differences'
error is ~1e-8 / h + h^2 J^(3) / 6: on the line shaft's crossing, against steps from 1e-7 to
1e-4, 1e-6 gave 6e-4 of the largest entry, 2e-5 to 3e-5 agreed to 3e-6, 1e-4 to 4e-5."""


def _differenced_hessian(statement: Statement, x: np.ndarray, splits: list[int],
                         multipliers: np.ndarray) -> np.ndarray:
    """:func:`constraint_hessian` by differences of the band rows' exact Jacobian (the rows
    are smooth where criticals cross, so the differences are as accurate there as
    elsewhere): central ones, one-sided (second order, 3 points away from z) within a step
    of a bound of z, so no physical value leaves its range by more than rounding; 2 or 3
    model evaluations per variable that moves the criticals (a damping coefficient does
    not: its column is 0). The point's cache is kept."""
    nz = len(statement.targets)
    z = x[:nz]

    def gradient(point: np.ndarray) -> np.ndarray:
        return sum((multiplier * cluster.gradient for multiplier, cluster in
                    _weighted_clusters(statement, splits, multipliers, point)), np.zeros(nz))

    h = DIFFERENCE_STEP
    H = np.zeros((len(x), len(x)))
    with statement.cache_kept():
        moving = np.any(statement.criticals(z)[1] != 0.0, axis=0)
        for j in np.flatnonzero(moving):
            step = np.zeros(nz)
            step[j] = h if z[j] - h < 0.0 else -h if z[j] + h > 1.0 else 0.0
            if step[j]:  # one-sided, not at z (where the criticals coincide):
                # (-5 g(z + h) + 8 g(z + 2h) - 3 g(z + 3h)) / 2h, h of either sign
                H[:nz, j] = (-5.0 * gradient(z + step) + 8.0 * gradient(z + 2.0 * step)
                             - 3.0 * gradient(z + 3.0 * step)) / (2.0 * step[j])
            else:
                step[j] = h
                H[:nz, j] = (gradient(z + step) - gradient(z - step)) / (2.0 * h)
    return 0.5 * (H + H.T)
