"""Critical speeds with tabulated supports: a reduced scan, refined exactly on the full model.

With K_D(W) the state matrix changes with every speed, so the count-verified scan of
:mod:`optirotor.methods.critical` needs a full eigen-solve per evaluation (~240 of them).
Here that scan runs on a Ritz reduction of the same model, and only its results touch the
full model:

1. Reduction. The dofs S of every tabulated support and every massless dof stay physical,
   so K_D(W) enters exactly as in the full model. The rotor dofs R are spanned by the
   rotor's modes with S clamped, up to :data:`CUTOFF_FACTOR` times the top of the range,
   and by the static shapes for unit displacements of S (Craig-Bampton constraint modes):
   q = T p, T = [[V, 0], [0, I]].
2. The scan (:func:`scan_crossings`) on the reduced model brackets and estimates every
   crossing, with the same count bookkeeping, curvature guard and resonance handling.
3. Each estimate is refined on the full model: Newton on the quadratic eigenproblem
   Z(lambda, W) x = 0 for fixed W (inner), and on Im lambda(W) = W (outer) with the exact
   slope d lambda / dW = -y^H (dZ/dW) x / y^H (dZ/dlambda) x, dZ/dW including dK_D/dW.
4. Verification: at both ends of the range the full and reduced forward frequencies below
   1X agree (count and values), every refined root lies next to its estimate and is forward.
   Any failure returns None and the caller scans the full model.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from optirotor.methods.modal import shaft_rows
from optirotor.methods.statespace import StateSpace
from optirotor.methods.whirl import forward_fraction, separate_degenerate
from optirotor.model.assembly import RotorModel

TWO_PI = 2.0 * math.pi
CUTOFF_FACTOR = 4.0
"""Rotor modes (supports clamped) below this times the top speed, or times |lambda| of a
crossing root when that is larger, span the reduced basis."""
AGREEMENT = 1e-3
"""Reduced and full forward frequencies at the range ends must agree to this (relative)."""
WINDOW = 0.01
"""Half-width (relative) of the window rescanned with a wider basis."""
SHIFT_LIMIT = 1e-2
"""A refined critical further than this (relative) from its reduced estimate is refused."""
KD_CHANGE = 0.1
"""The scan grid is refined until K_D of every table changes by at most this fraction
between neighbouring speeds: crossings cluster where K_D dips at a support resonance."""
NEWTON_TOLERANCE = 1e-11
"""Relative step size that ends the inner (lambda) and outer (speed) Newton iterations."""
NEWTON_ITERATIONS = 30


class ReducedModel:
    """The Ritz reduction T^T (M, K, C, G) T of a model, with K_D(W) added on the S block.

    ``cutoff_hz``: rotor modes (S clamped) below it span the rotor part of the basis. The
    tables are checked once for ``range_hz`` (the scan then evaluates them unchecked).
    """

    def __init__(self, model: RotorModel, range_hz: tuple[float, float],
                 cutoff_hz: float) -> None:
        n = model.dofs.size
        tabulated = [dof for dofs, _ in model.tabulated for dof in dofs]
        S = np.union1d(model.massless, np.array(tabulated, dtype=int))
        R = np.setdiff1d(np.arange(n), S)
        K_rr, M_rr = model.K[np.ix_(R, R)], model.M[np.ix_(R, R)]
        values, modes = scipy.linalg.eigh(K_rr, M_rr)
        keep = values < (TWO_PI * cutoff_hz) ** 2
        constraint = -np.linalg.solve(K_rr, model.K[np.ix_(R, S)])
        basis = scipy.linalg.orth(np.column_stack([modes[:, keep], constraint]))
        r = basis.shape[1]
        T = np.zeros((n, r + len(S)))
        T[R, :r] = basis
        T[S, r:] = np.eye(len(S))
        self.model, self.T, self.cutoff_hz = model, T, cutoff_hz
        self.M, self.K, self.C, self.G = (T.T @ A @ T for A in (model.M, model.K, model.C,
                                                                  model.G))
        massless = r + np.flatnonzero(np.diag(model.M)[S] == 0.0)
        self.M[massless, :] = self.M[:, massless] = 0.0  # exactly as in the model
        row = {int(dof): r + j for j, dof in enumerate(S)}
        self.tables = [(row[dof], table) for dofs, tables in model.tabulated
                       for dof, table in zip(dofs, tables, strict=True)]
        for _, table in self.tables:
            table(np.asarray(range_hz, dtype=float))  # outside its range: the table refuses
        self.x_rows, self.y_rows = shaft_rows(model)
        self.T_shaft = T[np.r_[self.x_rows, self.y_rows]]
        self.evaluations = 0

    def state(self, speed_hz: float) -> StateSpace:
        """The reduced state space with K_D at ``speed_hz`` on the support rows."""
        K, C = self.K.copy(), self.C.copy()
        w = TWO_PI * speed_hz
        for row, table in self.tables:
            value = complex(table.unchecked(speed_hz))
            K[row, row] += value.real
            if w > 0.0:
                C[row, row] += value.imag / w
        return StateSpace.of_matrices(self.M, K, C, self.G)

    def roots(self, speed_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Forward damped roots (rad/s) at ``speed_hz``, ascending, with their reduced
        displacement vectors and forward fractions."""
        self.evaluations += 1
        roots = self.state(speed_hz).roots(TWO_PI * speed_hz)
        nx = len(self.x_rows)
        stacked = separate_degenerate(roots.eigenvalues,
                                      np.vstack([self.T_shaft @ roots.vectors, roots.vectors]),
                                      np.arange(nx), nx + np.arange(nx))
        x, y, vectors = stacked[:nx], stacked[nx:2 * nx], stacked[2 * nx:]
        fraction = forward_fraction(x, y)
        forward = fraction > 0.5
        return roots.eigenvalues[forward], vectors[:, forward], fraction[forward]

    def __call__(self, speed_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(damped frequencies Hz, log decrements, forward fractions) of forward modes: the
        interface :func:`~optirotor.methods.critical.scan_crossings` scans."""
        values, _, fraction = self.roots(speed_hz)
        return values.imag / TWO_PI, -TWO_PI * values.real / values.imag, fraction


def kd_grid(model: RotorModel, range_hz: tuple[float, float], step_hz: float) -> np.ndarray:
    """Scan speeds: steps of the default grid's width (at most SCAN_INTERVALS intervals, or
    ``step_hz``), shortened wherever a table's K_D changes by more than :data:`KD_CHANGE`
    per interval (down to 1e-4 of the range).

    Examples
    --------
    >>> import optirotor
    >>> model = optirotor.assemble(optirotor.load_problem("problems/aero_hp_rotor.toml"))
    >>> grid = kd_grid(model, (0.0, 500.0), 1.0)
    >>> len(grid), float(np.diff(grid).max()), round(float(np.diff(grid).min()), 2)
    (177, 5.0, 0.33)
    """
    from optirotor.methods.critical import SCAN_INTERVALS

    lo, hi = range_hz
    widest = max(step_hz, (hi - lo) / SCAN_INTERVALS)
    finest = 1e-4 * (hi - lo)
    fine = np.linspace(lo, hi, int(round((hi - lo) / finest)) + 1)
    tables = [t for _, pair in model.tabulated for t in pair]
    scale = np.min([np.abs(t.unchecked(fine)) / np.maximum(np.abs(t.unchecked(fine, 1)), 1e-300)
                    for t in tables], axis=0)  # f-distance over which K_D changes by 100 %
    steps = np.clip(KD_CHANGE * scale, finest, widest)
    points, speed = [lo], lo
    while speed < hi:
        speed = min(speed + steps[int((speed - lo) / finest)], hi)
        points.append(speed)
    return np.array(points)


def _support_derivatives(model: RotorModel, speed_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """d K / d omega and d C / d omega of the model at ``speed_hz`` (K_D's Re and Im / w)."""
    n = model.dofs.size
    dK, dC = np.zeros((n, n)), np.zeros((n, n))
    w = TWO_PI * speed_hz
    for dofs, tables in model.tabulated:
        for dof, table in zip(dofs, tables, strict=True):
            value, slope = complex(table(speed_hz)), complex(table(speed_hz, 1)) / TWO_PI
            dK[dof, dof] += slope.real
            dC[dof, dof] += slope.imag / w - value.imag / w**2
    return dK, dC


def _eigenpair(model: RotorModel, speed_hz: float, value: complex, vector: np.ndarray
               ) -> tuple[complex, np.ndarray, complex]:
    """Newton on Z(lambda) x = 0, c^H x = 1 at fixed speed from (value, vector); returns
    lambda, x and d lambda / d omega (exact: left vector from the same bordered matrix)."""
    full = model.at_frequency(speed_hz)
    w = TWO_PI * speed_hz
    M, D, K = full.M, full.C + w * full.G, full.K
    n = len(vector)
    c = vector / np.vdot(vector, vector)
    x, lam = vector / np.vdot(c, vector), complex(value)
    J = np.zeros((n + 1, n + 1), dtype=complex)
    J[n, :n] = c.conj()
    for _ in range(NEWTON_ITERATIONS):
        Z = lam**2 * M + lam * D + K
        J[:n, :n], J[:n, n] = Z, (2 * lam * M + D) @ x
        factors = scipy.linalg.lu_factor(J, check_finite=False)
        step = scipy.linalg.lu_solve(factors, -np.r_[Z @ x, np.vdot(c, x) - 1.0])
        x, lam = x + step[:n], lam + step[n]
        if abs(step[n]) <= NEWTON_TOLERANCE * abs(lam):
            break
    else:
        raise ArithmeticError("eigenpair Newton did not converge")
    Z = lam**2 * M + lam * D + K
    J[:n, :n], J[:n, n] = Z, (2 * lam * M + D) @ x
    left = scipy.linalg.lu_solve(scipy.linalg.lu_factor(J, check_finite=False),
                                 np.r_[np.zeros(n), 1.0], trans=2)[:n]
    dK, dC = _support_derivatives(model, speed_hz)
    dZ = lam * (full.G + dC) + dK
    return lam, x, -(left.conj() @ dZ @ x)


def refine(model: RotorModel, speed_hz: float, value: complex, vector: np.ndarray
           ) -> tuple[float, complex, np.ndarray]:
    """The full model's critical speed (Hz) next to a reduced estimate, with its root and
    displacement vector: Newton on Im lambda(W) - W with the exact slope."""
    w = TWO_PI * speed_hz
    for _ in range(NEWTON_ITERATIONS):
        value, vector, slope = _eigenpair(model, w / TWO_PI, value, vector)
        derivative = slope.imag - 1.0
        if derivative == 0.0:
            raise ArithmeticError("critical-speed Newton: zero slope")
        step = -(value.imag - w) / derivative
        w += step
        if abs(step) <= NEWTON_TOLERANCE * w:
            value, vector, _ = _eigenpair(model, w / TWO_PI, value, vector)
            return w / TWO_PI, value, vector
    raise ArithmeticError("critical-speed Newton did not converge")


def _ends_agree(model: RotorModel, reduced: ReducedModel, lo: float, hi: float) -> bool:
    """At both ends of the range the full and reduced models have the same number of
    forward modes up to 1.5 hi, with the same frequencies from half the speed up (below,
    a table's negative Re K_D can make a slow mode whose value is ill-conditioned and
    irrelevant to crossings of 1X: only its presence is compared)."""
    from optirotor.methods.critical import ForwardModes

    full = ForwardModes(model)
    for speed in (lo, hi):
        a, b = full(speed)[0], reduced(speed)[0]
        a, b = a[a <= 1.5 * hi], b[b <= 1.5 * hi]
        if len(a) != len(b):
            return False
        near = a >= 0.5 * speed
        if np.any(np.abs(a - b)[near] > AGREEMENT * a[near]):
            return False
    return True


def _estimates(model: RotorModel, range_hz: tuple[float, float], step_hz: float):
    """[(speed Hz, the reduced model that found it)] of every crossing, or None.

    A crossing whose root |lambda| is not well inside the basis cutoff (a heavily damped
    root next to a support resonance can have |lambda| ten times 1X) is scanned again, in a
    window around it, with a basis whose cutoff covers that root.
    """
    from optirotor.methods.critical import scan_crossings

    lo, hi = range_hz
    reduced = ReducedModel(model, range_hz, CUTOFF_FACTOR * hi)
    grid = kd_grid(model, range_hz, step_hz)
    found, warnings = scan_crossings(reduced, range_hz, step_hz, grid)
    if warnings or not _ends_agree(model, reduced, lo, hi):
        return None
    windows, wide = [], 0.0  # speeds whose root is too large for the basis
    for critical in found:
        values, _, _ = reduced.roots(critical.speed_hz)
        size_hz = abs(values[np.argmin(np.abs(values.imag / TWO_PI - critical.speed_hz))]) \
            / TWO_PI  # |lambda| of the crossing root
        if size_hz > reduced.cutoff_hz / CUTOFF_FACTOR:
            windows.append((max(lo, critical.speed_hz * (1 - WINDOW)),
                            min(hi, critical.speed_hz * (1 + WINDOW))))
            wide = max(wide, CUTOFF_FACTOR * size_hz)
    estimates = [(c.speed_hz, reduced) for c in found
                 if not any(a <= c.speed_hz <= b for a, b in windows)]
    if windows:
        wider = ReducedModel(model, range_hz, wide)
        for a, b in _merged(windows):
            inside = grid[(grid > a) & (grid < b)]
            local, warnings = scan_crossings(wider, (a, b), step_hz, np.r_[a, inside, b])
            if warnings:
                return None
            estimates += [(c.speed_hz, wider) for c in local]
    return sorted(estimates, key=lambda e: e[0])


def _merged(windows: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Overlapping intervals joined.

    Examples
    --------
    >>> _merged([(3.0, 4.0), (1.0, 2.0), (1.5, 2.5)])
    [(1.0, 2.5), (3.0, 4.0)]
    """
    joined: list[tuple[float, float]] = []
    for a, b in sorted(windows):
        if joined and a <= joined[-1][1]:
            joined[-1] = (joined[-1][0], max(b, joined[-1][1]))
        else:
            joined.append((a, b))
    return joined


def tabulated_critical_speeds(model: RotorModel, range_hz: tuple[float, float],
                              step_hz: float):
    """Every forward critical speed of a model with tabulated supports (see the module), or
    None when the reduced route cannot vouch for its answer (the caller then scans)."""
    from optirotor.methods.critical import CriticalSpeed

    lo, hi = range_hz
    try:
        estimates = _estimates(model, range_hz, step_hz)
    except (np.linalg.LinAlgError, ValueError):
        return None
    if estimates is None:
        return None
    found: list[CriticalSpeed] = []
    for i, (estimate, reduced) in enumerate(estimates):
        if i and abs(estimate - estimates[i - 1][0]) <= 1e-6 * hi:
            found.append(found[-1])  # a multiple root, listed as often as the scan says
            continue
        values, vectors, _ = reduced.roots(estimate)
        k = int(np.argmin(np.abs(values.imag / TWO_PI - estimate)))
        try:
            speed, value, vector = refine(model, estimate, values[k], reduced.T @ vectors[:, k])
        except (ArithmeticError, np.linalg.LinAlgError):
            return None
        x, y = vector[reduced.x_rows], vector[reduced.y_rows]
        fraction = float(forward_fraction(x[:, None], y[:, None])[0])
        if abs(speed - estimate) > SHIFT_LIMIT * max(estimate, 0.01 * hi) \
                or not lo < speed < hi or fraction <= 0.5:
            return None
        found.append(CriticalSpeed(speed, -TWO_PI * value.real / value.imag, fraction))
    return found, []
