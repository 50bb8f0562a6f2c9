"""Critical speeds with tabulated supports: a reduced scan, refined exactly on the full model.

With K_D(W) the state matrix changes with every speed, so the count-verified scan of
:mod:`optirotor.methods.critical` needs a full eigen-solve per evaluation (~240 of them).
Here that scan runs on a Ritz reduction of the same model, and only its results touch the
full model:

1. Reduction. The dofs S of every tabulated support and every massless dof stay physical,
   so K_D(W) enters exactly as in the full model. The rotor dofs R are spanned by the
   rotor's modes with S clamped, up to :data:`CUTOFF_FACTOR` times the top of the range,
   and by the static shapes for unit displacements of S (Craig-Bampton constraint modes):
   q = T p, T = [[V, 0], [0, I]] (:mod:`optirotor.methods.reduction`, whose names this
   module also exports).
2. The scan (:func:`~optirotor.methods.scan.count_changes`, as in
   :func:`~optirotor.methods.scan.scan_crossings`) on the reduced model brackets
   every crossing, with the same count bookkeeping and curvature guard. Its grid is
   evaluated in one batch of small eigen-solves, every speed once. A count that jumps at
   a zero of Re K_D (a slow mode entering far below 1X) is recognised there directly
   instead of by bisecting to it.
3. Each bracket is refined on the full model: Newton on the quadratic eigenproblem
   Z(lambda, W) x = 0 and Im lambda = W together (:func:`refine`), dZ/dW including
   dK_D/dW, from the reduced model's regula falsi estimate in the bracket, or where h is
   steep from regula falsi in the part of the bracket where the count steps among
   :data:`STEEP_SAMPLES` reduced samples (every steep bracket's in one batch); where the
   refined root leaves its bracket, Brent's method to 1e-10 with the scan's jump test.
4. Verification: at both ends of the range the full and reduced forward frequencies below
   1X agree (count and values); every refined root is forward and lies in its bracket (from
   a regula falsi estimate) or next to Brent's estimate; a steep bracket whose samples
   count more than one crossing hands the range to the full scan.
   Any failure returns None and the caller scans the full model.

An isotropic rotor (:mod:`optirotor.methods.isotropic`) is reduced, scanned and refined in
complex coordinates instead: the same basis on one plane, half the size, and the forward
roots are those with Im lambda > 0, so the batch needs eigenvalues only.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
from scipy.optimize import brentq

from optirotor.methods.isotropic import Plane, plane_of
from optirotor.methods.reduction import PlaneReducedModel, ReducedModel, synchronous_pencil
from optirotor.methods.scan import (
    JUMP_STEP,
    SCAN_INTERVALS,
    CriticalSpeed,
    count_changes,
    crossing_count,
    mode_enters_far_below,
    resolve_crossings,
)
from optirotor.methods.whirl import forward_dominant, whirl_fractions
from optirotor.model.assembly import RotorModel
from optirotor.spec.errors import ProblemError

TWO_PI = 2.0 * math.pi
CUTOFF_FACTOR = 4.0
"""Rotor modes (supports clamped) below this times the top speed span the reduced basis;
around a crossing root with |lambda| above the top speed a window is rescanned with modes
up to :data:`WIDE_FACTOR` times |lambda|."""
WINDOW = 0.01
"""Half-width (relative) of the window rescanned with a wider basis."""
WIDE_FACTOR = 2.0
"""The window's basis spans rotor modes up to this times the largest |lambda| of the
crossing roots in it. On the literature rotor (|lambda| up to 5.8 kHz at 334-337 Hz) it
places the estimates within 2e-5 of the refined criticals (4: within 1e-7, on a basis of
36 dofs instead of 26), 500 times inside :data:`SHIFT_LIMIT`, and finds the same three
crossings."""
SHIFT_LIMIT = 1e-2
"""A refined critical further than this (relative) from its reduced estimate is refused."""
KD_CHANGE = 0.1
"""The scan grid is refined until K_D of every table changes by at most this fraction
between neighbouring speeds: crossings cluster where K_D dips at a support resonance."""
DIRECT_SLOPE = 50.0
"""Above this mean |dh/dW| across a bracket its regula falsi estimate is replaced by one
on a sampled part of it (:data:`STEEP_SAMPLES`): next to a support resonance the heavily
damped roots have |dh/dW| ~ 1000, and their Newton from the regula falsi estimate across
the whole bracket (2e-4 off; measured on the literature rotor) left the bracket for two of
three, converging 47-48 Hz away; elsewhere |dh/dW| is 1.6-36 there."""
STEEP_SAMPLES = 4
"""Equally spaced interior speeds at which a steep bracket (:data:`DIRECT_SLOPE`) is
evaluated on its reduced model, every steep bracket's in one batch; regula falsi in the
sample interval where the count steps starts the full model's Newton. On the literature
rotor the three steep crossings (334-337 Hz) are then estimated within 1.7e-5 (1 sample:
5.8e-5, 2: 5.1e-5; the reduced roots themselves lie 1e-5 to 4e-5 from the full model's)
and all three Newtons converge in their brackets, to the criticals of Brent's route;
12 reduced eigen-solves in one batch where Brent's method to 1e-5 took 16 one by one."""
NEWTON_TOLERANCE = 1e-11
"""Relative step that ends the Newton iterations: in W (:func:`refine`), in lambda
(:func:`eigenpair`)."""
NEWTON_ITERATIONS = 30


def sampled_tables(model: RotorModel, range_hz: tuple[float, float]
                   ) -> tuple[np.ndarray, list, list[np.ndarray]]:
    """The finest grid of :func:`kd_grid` and :func:`stiffness_zeros` (10 001 speeds, 1e-4
    of the range apart), the model's distinct tables and each one's K_D there, unchecked:
    both functions start from these values, so a caller of both evaluates them once."""
    lo, hi = range_hz
    fine = np.linspace(lo, hi, 10_001)
    tables = list(model.kd.distinct)
    return fine, tables, [t.unchecked(fine) for t in tables]


def kd_grid(model: RotorModel, range_hz: tuple[float, float], step_hz: float,
            sampled: tuple | None = None) -> np.ndarray:
    """Scan speeds: steps of the default grid's width (at most SCAN_INTERVALS intervals, or
    ``step_hz``), shortened wherever a table's K_D changes by more than :data:`KD_CHANGE`
    per interval (down to 1e-4 of the range). ``sampled``: :func:`sampled_tables` of the
    same model and range, when the caller has them.

    Examples
    --------
    >>> import optirotor
    >>> model = optirotor.assemble(optirotor.load_problem("problems/aero_hp_rotor.toml"))
    >>> grid = kd_grid(model, (0.0, 500.0), 1.0)
    >>> len(grid), float(np.diff(grid).max()), round(float(np.diff(grid).min()), 2)
    (177, 5.0, 0.33)
    """
    lo, hi = range_hz
    widest = max(step_hz, (hi - lo) / SCAN_INTERVALS)
    finest = 1e-4 * (hi - lo)
    fine, tables, values = sampled or sampled_tables(model, range_hz)
    scale = np.min([np.abs(value) / np.maximum(np.abs(t.unchecked(fine, 1)), 1e-300)
                    for t, value in zip(tables, values, strict=True)],
                   axis=0)  # f-distance over which K_D changes by 100 %
    steps = np.clip(KD_CHANGE * scale, finest, widest)
    points, speed = [lo], lo
    while speed < hi:
        speed = min(speed + steps[int((speed - lo) / finest)], hi)
        points.append(speed)
    return np.array(points)


def eigenpair(model: RotorModel, speed_hz: float, value: complex, vector: np.ndarray
               ) -> tuple[complex, np.ndarray, complex]:
    """Newton on Z(lambda) x = 0, c^H x = 1 at fixed speed from (value, vector); returns
    lambda, x and d lambda / d omega (exact: left vector from the same bordered matrix).
    The model is taken at the synchronous speed ``speed_hz``: K_D there (Re K_D in K,
    Im K_D / w in C, as :meth:`~optirotor.model.assembly.RotorModel.at_frequency`) and
    every bearing and seal given against speed at its coefficients there, so d lambda /
    d omega holds dK_D/dw and the coefficient tables' slopes with the gyroscopic term.
    Public: the optimiser's critical-speed derivatives
    (:mod:`optirotor.optimize.sensitivity`) call it."""
    dofs = np.asarray(model.kd.rows, dtype=int)
    kd, dkd = model.kd.values_and_slopes(speed_hz)
    w = TWO_PI * speed_hz
    K, C = model.kd.add(model.K, model.C, speed_hz, values=kd, omega=w)
    M = model.M
    if model.kd.blocks:
        M, K, C = model.kd.add_blocks(M, K, C, model.kd.block_values(speed_hz))
    D = C + w * model.G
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
    if w == 0.0:
        raise ZeroDivisionError("K_D's damping enters as Im K_D / w: no slope at rest")
    # dZ/domega = lambda (G + dC) + dK, dK and dC diagonal on the support dofs, and each
    # coefficient block's lambda^2 dM + lambda dC + dK on its dofs
    dZx = lam * (model.G @ x)
    dZx[dofs] += (lam * (dkd.imag / w - kd.imag / w**2) + dkd.real) * x[dofs]
    for block in model.kd.blocks:
        dK, dC, dM = (slope / TWO_PI for slope in block.slopes(speed_hz))
        index = list(block.dofs)
        dZx[index] += (lam**2 * dM + lam * dC + dK) @ x[index]
    return lam, x, -(left.conj() @ dZx)


def refine(model: RotorModel, speed_hz: float, value: complex, vector: np.ndarray,
           spin_hz: float | None = None) -> tuple[float, complex, np.ndarray]:
    """The full model's critical speed (Hz) next to a reduced estimate, with its root and
    displacement vector: Newton on (x, lambda, W) together for Z(lambda, W) x = 0,
    c^H x = 1 and Im lambda = W. Each step solves the bordered system once for two
    right-hand sides, the step at fixed W and its change with W (the exact slope, with
    dK_D/dW), and takes the W step that makes Im lambda = W to first order. It ends when
    the W and lambda steps are below :data:`NEWTON_TOLERANCE`: the error is then of the
    order of the step squared, below rounding. An iterate outside the tables' range raises
    ArithmeticError (the caller falls back), not the tables' input error. ``model`` may
    also be an isotropic rotor's complex-coordinate system
    (:meth:`~optirotor.methods.isotropic.Plane.system`; ``vector`` then on its dofs): the
    same equations on half the dofs. Bearings and seals given against speed are taken at
    the iterate's W, and dZ/dW holds their tables' slopes (the critical of a model that
    depends on speed; the tables of supports, if any, also bound W).

    With ``spin_hz`` the spin is fixed and W is the frequency at which K_D is taken: the
    own-K_D root |Im lambda| = W of :mod:`optirotor.methods.tabulated` (dZ/dW then without
    the gyroscopic term; a root with Im lambda < 0, a backward one in complex coordinates,
    is held to -Im lambda = W)."""
    n = len(vector)
    sign = -1.0 if spin_hz is not None and complex(value).imag < 0.0 else 1.0
    c = vector / np.vdot(vector, vector)
    x, lam, w = vector / np.vdot(c, vector), complex(value), TWO_PI * speed_hz
    J = np.zeros((n + 1, n + 1), dtype=complex)
    J[n, :n] = c.conj()
    rhs = np.zeros((n + 1, 2), dtype=complex)
    lo, hi = model.kd.range_hz if model.kd.rows else (0.0, math.inf)
    dofs = np.asarray(model.kd.rows, dtype=int)
    blocks = model.kd.blocks if spin_hz is None else ()
    for _ in range(NEWTON_ITERATIONS):
        if not (w > 0.0 and lo <= w / TWO_PI <= hi):
            raise ArithmeticError("critical-speed Newton left the tables' range")
        kd, dkd = model.kd.values_and_slopes(w / TWO_PI)
        K, C = model.kd.add(model.K, model.C, w / TWO_PI, values=kd, omega=w)
        M = model.M
        if blocks:  # bearings and seals given against speed, at the synchronous speed
            try:
                M, K, C = model.kd.add_blocks(M, K, C, model.kd.block_values(w / TWO_PI))
            except ProblemError:
                raise ArithmeticError("critical-speed Newton left a coefficient table "
                                      "that refuses speeds outside it") from None
        D = C + (w if spin_hz is None else TWO_PI * spin_hz) * model.G
        Z = lam**2 * M + lam * D + K
        J[:n, :n], J[:n, n] = Z, (2 * lam * M + D) @ x
        rhs[:n, 0], rhs[n, 0] = -(Z @ x), 1.0 - np.vdot(c, x)
        # dZ/domega x = lambda (G + dC) x + dK x, dK and dC diagonal on the support dofs,
        # and each coefficient block's (lambda^2 dM + lambda dC + dK) x on its dofs
        rhs[:n, 1] = -lam * (model.G @ x) if spin_hz is None else 0.0
        rhs[dofs, 1] -= (lam * (dkd.imag / w - kd.imag / w**2) + dkd.real) * x[dofs]
        for block in blocks:
            dK, dC, dM = (slope / TWO_PI for slope in block.slopes(w / TWO_PI))
            index = list(block.dofs)
            rhs[index, 1] -= (lam**2 * dM + lam * dC + dK) @ x[index]
        (u, v) = scipy.linalg.lu_solve(scipy.linalg.lu_factor(J, check_finite=False), rhs,
                                       check_finite=False).T
        denominator = 1.0 - sign * v[n].imag
        if denominator == 0.0:
            raise ArithmeticError("critical-speed Newton: zero slope")
        step = (sign * (lam.imag + u[n].imag) - w) / denominator
        change = u[n] + v[n] * step
        x, lam, w = x + u[:n] + v[:n] * step, lam + change, w + step
        if abs(step) <= NEWTON_TOLERANCE * w and abs(change) <= NEWTON_TOLERANCE * abs(lam):
            return w / TWO_PI, lam, x
    raise ArithmeticError("critical-speed Newton did not converge")


def crossing_estimates(model: RotorModel, range_hz: tuple[float, float], step_hz: float):
    """[(bracket (a, b, count at a, count at b), the reduced model that found it)] of every
    change of the forward-mode count in the range, or None.

    A bracket whose crossing root has |lambda| not well inside the basis cutoff (a heavily
    damped root next to a support resonance can have |lambda| ten times 1X) is scanned
    again, in a window around it, with a basis whose cutoff covers that root. Public: the
    first stage of :func:`tabulated_critical_speeds`, whose brackets the tests inspect.
    """
    lo, hi = range_hz
    plane = plane_of(model)
    reduced = reduction(model, plane, range_hz, CUTOFF_FACTOR * hi)
    if not reduced.ends_agree(lo, hi):
        return None
    sampled = sampled_tables(model, range_hz)
    grid = kd_grid(model, range_hz, step_hz, sampled)
    zeros = stiffness_zeros(model, range_hz, sampled)
    reduced.evaluate(np.r_[grid, _beside(zeros, range_hz)])  # one batch: see jump_at_zero
    brackets = _brackets(reduced, range_hz, step_hz, grid, zeros)
    windows, wide = [], 0.0  # brackets whose root is too large for the basis
    for a, b, na, nb in brackets:
        size_hz = max(_root_size(reduced, a, min(na, nb)), _root_size(reduced, b, min(na, nb)))
        if size_hz > reduced.cutoff_hz / CUTOFF_FACTOR:
            windows.append((max(lo, a * (1 - WINDOW)), min(hi, b * (1 + WINDOW))))
            wide = max(wide, WIDE_FACTOR * size_hz)
    windows = _covering(windows, brackets)
    estimates = [(bracket, reduced) for bracket in brackets
                 if not any(a <= bracket[0] and bracket[1] <= b for a, b in windows)]
    if windows:
        wider = reduction(model, plane, range_hz, wide)
        for a, b in windows:
            local_grid = np.r_[a, grid[(grid > a) & (grid < b)], b]
            wider.evaluate(local_grid)
            estimates += [(bracket, wider)
                          for bracket in _brackets(wider, (a, b), step_hz, local_grid, zeros)]
    return sorted(estimates, key=lambda e: e[0][0])


def reduction(model: RotorModel, plane: Plane | None, range_hz: tuple[float, float],
               cutoff_hz: float):
    """The reduced model of the scan: on the complex-coordinate ``plane`` of an isotropic
    rotor (:mod:`optirotor.methods.isotropic`), otherwise on both planes."""
    if plane is not None:
        return PlaneReducedModel(model, plane, range_hz, cutoff_hz)
    return ReducedModel(model, range_hz, cutoff_hz)


def _root_size(reduced: ReducedModel, speed_hz: float, k: int) -> float:
    """|lambda| (Hz) of forward root k at ``speed_hz`` (0 when there are fewer)."""
    values = reduced.values(speed_hz)
    return abs(values[k]) / TWO_PI if len(values) > k else 0.0


def _brackets(reduced: ReducedModel, range_hz: tuple[float, float], step_hz: float,
              grid: np.ndarray, zeros: np.ndarray) -> list[tuple[float, float, int, int]]:
    """The intervals of :func:`~optirotor.methods.scan.count_changes` on the reduced
    model whose count changes, except where a zero of Re K_D explains the change
    (:func:`jump_at_zero`): on a jump of h, Brent's method is bisection, ~20 evaluations
    to find the zero that the spline gives for free, to the same verdict."""
    return [(a, b, na, nb) for a, b, na, nb in count_changes(reduced, range_hz, step_hz, grid)
            if na != nb and not jump_at_zero(reduced, a, b, na, nb, zeros)]


def direct_refinement(model: RotorModel, reduced: ReducedModel, a: float, b: float,
                      na: int, nb: int) -> tuple[float, complex, np.ndarray] | None:
    """A bracket with one crossing refined on the full model straight from an estimate on
    the reduced model, or None: the regula falsi estimate of h = f_k - W across [a, b], or
    where h is steep across the bracket (:data:`DIRECT_SLOPE`) across the interval of its
    :data:`STEEP_SAMPLES` where the count steps (samples that count more than one
    crossing raise ArithmeticError: the scan's bracket hid some). It counts only if the
    full model's critical lies inside [a, b]: then the full model has a crossing where the
    reduced count changes once, the verdict of the scan's Brent iterations to 1e-10 and
    its jump test with fewer solves. Public: the refinement step of
    :func:`tabulated_critical_speeds`, whose guards are tested directly."""
    h = _sign_change(reduced, a, b, na, nb)
    if h is None:
        return None
    bracket = a, b
    if _steep(h, a, b):
        speeds = np.r_[a, _samples(a, b), b].tolist()
        reduced.evaluate(np.array(speeds))  # one batch (already done by _refined)
        counts = [crossing_count(reduced, reduced(s)[0], s) for s in speeds]
        steps = np.flatnonzero(np.diff(counts))
        if len(steps) != 1:
            raise ArithmeticError(f"the samples of {a:g}-{b:g} Hz count {len(steps)} crossings")
        j = int(steps[0])
        a, b = speeds[j], speeds[j + 1]
        h = _sign_change(reduced, a, b, counts[j], counts[j + 1])  # the same k: one step
        if h is None:
            return None
    k, ha, hb = h
    estimate = a - ha * (b - a) / (hb - ha)
    values, vectors, _ = reduced.roots(estimate)
    if len(values) <= k:
        return None
    try:  # from mode k, the one whose h changes sign across the bracket
        speed, value, vector = refine(reduced.system, estimate, values[k],
                                      reduced.basis @ vectors[:, k])
    except (ArithmeticError, np.linalg.LinAlgError):
        return None
    inside = bracket[0] <= speed <= bracket[1]
    return (speed, value, reduced.lift @ vector) if inside else None


def _sign_change(reduced: ReducedModel, a: float, b: float, na: int, nb: int
                 ) -> tuple[int, float, float] | None:
    """(k, h_k(a), h_k(b)) of a bracket whose count changes by one and whose h_k = f_k - W
    changes sign across it (k the lower count), else None."""
    if abs(nb - na) != 1:
        return None
    k = min(na, nb)
    fa, fb = reduced(a)[0], reduced(b)[0]
    if len(fa) <= k or len(fb) <= k:
        return None
    ha, hb = fa[k] - a, fb[k] - b
    return (k, ha, hb) if ha * hb < 0.0 else None


def _steep(h: tuple[int, float, float], a: float, b: float) -> bool:
    """True when the mean |dh/dW| of :func:`_sign_change`'s ``h`` across [a, b] exceeds
    :data:`DIRECT_SLOPE`."""
    return abs(h[2] - h[1]) > DIRECT_SLOPE * (b - a)


def _samples(a: float, b: float) -> np.ndarray:
    """The :data:`STEEP_SAMPLES` interior speeds of a steep bracket."""
    return np.linspace(a, b, STEEP_SAMPLES + 2)[1:-1]


def _sample_steep(estimates: list) -> None:
    """Every steep bracket's :func:`_samples` evaluated, one batch per reduced model."""
    batches: dict[int, tuple] = {}
    for (a, b, na, nb), reduced in estimates:
        h = _sign_change(reduced, a, b, na, nb)
        if h is not None and _steep(h, a, b):
            batches.setdefault(id(reduced), (reduced, []))[1].append(_samples(a, b))
    for reduced, samples in batches.values():
        reduced.evaluate(np.concatenate(samples))


def stiffness_zeros(model: RotorModel, range_hz: tuple[float, float],
                    sampled: tuple | None = None) -> np.ndarray:
    """Speeds in ``range_hz`` where Re K_D of a table is zero, ascending.

    There the model at W gains or loses a near-zero-frequency mode (the rotor on a support
    of vanishing stiffness), so the count of forward modes below 1X jumps without a
    crossing (:func:`~optirotor.methods.scan.mode_enters_far_below`). Sign changes on
    the finest spacing of :func:`kd_grid` (1e-4 of the range; ``sampled`` as there),
    refined by Brent's method on the spline.

    Examples
    --------
    >>> import optirotor
    >>> model = optirotor.assemble(optirotor.load_problem("problems/aero_hp_rotor.toml"))
    >>> np.round(stiffness_zeros(model, (0.0, 500.0)), 6).tolist()  # both at S1 (325 Hz)
    [327.678647, 333.532208]
    """
    lo, hi = range_hz
    fine, tables, values = sampled or sampled_tables(model, range_hz)
    zeros = []
    for table, value in zip(tables, values, strict=True):
        stiffness = value.real
        zeros += fine[stiffness == 0.0].tolist()
        for i in np.flatnonzero(np.sign(stiffness[:-1]) * np.sign(stiffness[1:]) < 0):
            zeros.append(brentq(lambda f, t=table: t.unchecked(f).real, fine[i],
                                fine[i + 1], xtol=1e-12 * max(hi, 1.0)))
    return np.sort(np.array(zeros, dtype=float))


def _beside(zeros: np.ndarray, range_hz: tuple[float, float]) -> np.ndarray:
    """The speeds just below and above each zero of Re K_D at which :func:`jump_at_zero`
    (and :func:`~optirotor.methods.scan.mode_enters_far_below`) compare the counts,
    the same floats, inside the range."""
    step = JUMP_STEP * np.maximum(zeros, 1.0)
    points = np.r_[zeros - step, zeros + step]
    return points[(points > range_hz[0]) & (points < range_hz[1])]


def jump_at_zero(reduced: ReducedModel, a: float, b: float, na: int, nb: int,
                 zeros: np.ndarray) -> bool:
    """True when the count's change from ``na`` at ``a`` to ``nb`` at ``b`` is a jump at a
    zero z of Re K_D and nothing else: the forward-mode list changes length there, the
    count is ``na`` just below z and ``nb`` just above (by the step across which
    :func:`~optirotor.methods.scan.mode_enters_far_below` looks, whose verdict it
    takes), and h = f_k - W keeps its sign from a to z and from z to b. Brent's method
    would converge to z (its only sign change) and reach the same verdict there. Public:
    the shortcut of :func:`tabulated_critical_speeds`, tested against that Brent verdict."""
    if abs(nb - na) != 1 or len(reduced(a)[0]) == len(reduced(b)[0]):
        return False
    k = min(na, nb)

    def count(speed: float) -> int:
        return int(np.sum(reduced(speed)[0] < speed))

    def side(speed: float) -> float:  # sign of h = f_k - W
        frequencies = reduced(speed)[0]
        return float(np.sign((frequencies[k] if len(frequencies) > k else -np.inf) - speed))

    for z in zeros[(zeros > a) & (zeros < b)]:
        below, above = z - JUMP_STEP * max(z, 1.0), z + JUMP_STEP * max(z, 1.0)
        if a < below and above < b and (count(below), count(above)) == (na, nb) \
                and side(a) == side(below) != side(above) == side(b) \
                and mode_enters_far_below(reduced, z):
            return True
    return False


def _covering(windows: list[tuple[float, float]], brackets: list[tuple]
              ) -> list[tuple[float, float]]:
    """The windows merged and widened until every bracket lies inside one or outside all.

    Examples
    --------
    >>> _covering([(1.0, 2.0)], [(0.5, 1.2, 0, 1), (1.9, 3.0, 1, 2), (4.0, 5.0, 2, 3)])
    [(0.5, 3.0)]
    """
    joined = _merged(windows)
    while True:
        widened = _merged([(min([a] + [p for p, q, *_ in brackets if p < b and q > a]),
                            max([b] + [q for p, q, *_ in brackets if p < b and q > a]))
                           for a, b in joined])
        if widened == joined:
            return joined
        joined = widened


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
    try:
        estimates = crossing_estimates(model, range_hz, step_hz)
        return None if estimates is None else _refined(model, range_hz, estimates)
    except (np.linalg.LinAlgError, ValueError, ArithmeticError):
        return None


def _refined(model: RotorModel, range_hz: tuple[float, float], estimates: list):
    """The full model's criticals of every bracket of :func:`crossing_estimates`, or None."""
    lo, hi = range_hz
    found: list[CriticalSpeed] = []
    _sample_steep(estimates)
    for (a, b, na, nb), reduced in estimates:
        direct = direct_refinement(model, reduced, a, b, na, nb)
        if direct is not None and any(abs(direct[0] - c.speed_hz) <= 1e-8 * hi for c in found):
            return None  # two brackets refined to one root: let the full scan decide
        if direct is not None:
            refined = [direct]
        else:  # Brent's method on the reduced model, each root refined as before
            local: list = []
            warnings: list[str] = []
            resolve_crossings(reduced, a, b, na, nb, local, warnings, hi)
            if warnings:
                return None
            local.sort(key=lambda c: c.speed_hz)
            refined = []
            for i, critical in enumerate(local):
                estimate = critical.speed_hz
                if i and abs(estimate - local[i - 1].speed_hz) <= 1e-6 * hi:
                    refined.append(refined[-1])  # a multiple root, listed as often as found
                    continue
                values, vectors, _ = reduced.roots(estimate)
                k = int(np.argmin(np.abs(values.imag / TWO_PI - estimate)))
                speed, value, vector = refine(reduced.system, estimate, values[k],
                                              reduced.basis @ vectors[:, k])
                vector = reduced.lift @ vector
                if abs(speed - estimate) > SHIFT_LIMIT * max(estimate, 0.01 * hi):
                    return None
                refined.append((speed, value, vector))
        for speed, value, vector in refined:
            # a whirl near a straight line from the full model's pencil (optirotor.methods.
            # whirl); the plane's circular modes are 1 to rounding
            _, fractions = whirl_fractions(np.array([value]), vector[:, None], reduced.x_rows,
                                           reduced.y_rows, synchronous_pencil(model, speed))
            fraction = float(fractions[0])
            if not lo < speed < hi or not forward_dominant(fraction):
                return None
            found.append(CriticalSpeed(speed, -TWO_PI * value.real / value.imag, fraction))
    return sorted(found, key=lambda c: c.speed_hz), []
