"""The NLP's constraint rows g(x) <= 0 and their exact Jacobian: the band rows (the
smooth maxima of :mod:`optirotor.optimize.clusters` against each band's margins), the force
rows and the log-decrement rows, each kept a hair inside its requirement (the backoffs)."""

from __future__ import annotations

import numpy as np

from optirotor.optimize.clusters import band_rows, edge_clusters
from optirotor.optimize.statement import Statement

MARGIN_BACKOFF = 1e-8
"""The NLP keeps each separation margin this much (a fraction) above its requirement. The
NLP's criticals are the analysis' undamped ones (one solve:
:func:`~optirotor.methods.critical.synchronous_roots`), but the analysis reports the damped
route's, read from state-space eigenvalues: on an undamped design they are the same roots
to that solve's rounding, up to 6e-9 relative on jeffcott_design undamped (its near-massless
shaft puts roots at 28 Hz and 8e7 Hz in one model), so a design on the margin would miss it
by that and cost a tightening round (see FORCE_BACKOFF)."""
LOG_DEC_BACKOFF = 1e-7
"""The NLP keeps each log decrement this much above the floor (see FORCE_BACKOFF)."""
FORCE_BACKOFF = 1e-7
"""The NLP keeps each force this fraction under its cap, so a design on the cap passes the
analysis' check (peak <= cap) despite Ipopt's 1e-10 constraint tolerance."""


def constraints(statement: Statement, x: np.ndarray, splits: list[int],
                margins: list[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """g(x) <= 0 and its Jacobian; x = [z, t] (t only for max_margin, where ``margins``
    are extras on top of t)."""
    nz = len(statement.targets)
    z = x[:nz]
    speeds, dz = statement.criticals(z)
    rows, jac = [], []
    t = x[nz] if statement.margin_variable else 0.0
    dt = [1.0] if statement.margin_variable else []
    if statement.objective == "min_peak_force":
        t, dt = 0.0, [0.0]  # the extra variable is the force bound, not a margin
    for (b, k, side), cluster in zip(band_rows(statement, splits, len(speeds)),
                                     edge_clusters(statement, splits, speeds, dz), strict=True):
        (_, lo, _, _), (below, above) = statement.bands[b], margins[b]
        if side == "above":  # the next critical above the band (a smooth minimum)
            rows.append(1.0 + t + above + cluster.value + MARGIN_BACKOFF)
            jac.append(np.r_[cluster.gradient, dt])
        elif k is not None:  # the n-th critical below it (a smooth maximum)
            rows.append(cluster.value - 1.0 + t + below + MARGIN_BACKOFF)
            jac.append(np.r_[cluster.gradient, dt])
        else:  # the damped search (finite range) lost it: it left above the range,
            # past the band, so the row is violated (taken at the top of the search)
            rows.append(statement.search_top_hz() / lo - 1.0 + t + below)
            jac.append(np.zeros(len(x)))
    for (_, _, cap), (a, da) in zip(statement.forces, statement.force_amplitudes(z),
                                    strict=True):  # a / cap - 1 <= 0 at every speed
        rows += list(a / cap - 1.0 + FORCE_BACKOFF)
        jac += [np.r_[row / cap, dt and [0.0]] for row in da]
        if statement.objective == "min_peak_force":  # a / cap <= s
            rows += list(a / cap - x[nz])
            jac += [np.r_[row / cap, [-1.0]] for row in da]
    if statement.min_log_dec is not None:  # floor - delta_k <= 0 for the modes in range
        delta, ddelta = statement.log_decrements(z)
        for k in range(statement.stability_rows):
            if k < len(delta):
                rows.append(statement.min_log_dec + LOG_DEC_BACKOFF - delta[k])
                jac.append(np.r_[-ddelta[k], dt and [0.0]])
            else:  # fewer modes in range than at the start: nothing to hold
                rows.append(-1.0)
                jac.append(np.zeros(len(x)))
    return np.array(rows), np.array(jac).reshape(len(rows), len(x))


def row_count(statement: Statement, splits: list[int]) -> int:
    """How many rows g has with these splits (a vanished "above" row padded)."""
    forces = sum(len(speeds) for _, speeds, _ in statement.forces)
    forces *= 2 if statement.objective == "min_peak_force" else 1
    return sum((n >= 1) + 1 for n in splits) + forces + statement.stability_rows


def constraint_rows(statement: Statement, splits: list[int], count: int) -> tuple:
    """What identifies a solve's constraint rows apart from their margins: the splits, the
    row count, the model (undamped or damped criticals), the log-decrement rows."""
    return (tuple(splits), count, statement.damped, statement.stability_rows,
            len(statement.targets) + statement.margin_variable)
