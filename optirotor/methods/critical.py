"""Forward synchronous critical speeds: where a forward mode's damped frequency equals 1X.

Every route of the critical speeds lives here. The damped ones (the result's critical
speeds): a Newton iteration from the undamped ones, verified by counting the forward modes
below 1X, else the crossing scan of :mod:`optirotor.methods.scan` on
:class:`~optirotor.methods.forward.ForwardModes`; with tabulated supports the reduced scan
of :mod:`optirotor.methods.tabulated_critical`; with bearings or seals given against speed
(no single matrix pencil: the undamped seeds hold at rest only) secant iterations on the
model evaluated at each speed from those seeds, verified by the same counts, else the
crossing scan on the model evaluated at each speed. The undamped ones
(:func:`undamped_critical_speeds`): one solve of the synchronous pencil, the seeds of the
damped search and the curves of the critical speed map.

With damping removed, forward synchronous whirl q = Re(Q e^{i W t}) needs
(K - W^2 (M - i G)) Q = 0: a linear eigenproblem in mu = W^2 whose second matrix
M - i G is Hermitian but indefinite (thin disks), so a general (QZ) solver is used.
Eigenvectors are classified by their forward fraction; the backward synchronous roots
of the same pencil are left out.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from optirotor.methods.forward import ForwardModes, mac
from optirotor.methods.isotropic import Plane, plane_of
from optirotor.methods.scan import (
    ROOT_TOLERANCE,
    SCAN_INTERVALS,
    CriticalSpeed,
    scan_crossings,
    speed_grid,
)
from optirotor.methods.sparse_roots import sparse_synchronous_roots
from optirotor.methods.statespace import condense_static
from optirotor.methods.tabulated_critical import kd_grid, tabulated_critical_speeds
from optirotor.methods.whirl import forward_dominant, whirl_fractions
from optirotor.model.assembly import RotorModel
from optirotor.spec.errors import ProblemError

TWO_PI = 2.0 * math.pi


NEWTON_ACCEPT = 1e-6
"""A Newton step smaller than this (relative) ends the iteration."""
NEWTON_ITERATIONS = 20
"""Newton steps allowed per critical speed before the scan takes over."""


def critical_speeds(model: RotorModel, range_hz: tuple[float, float], step_hz: float,
                    damped: bool = True) -> tuple[list[CriticalSpeed], list[str]]:
    """Every forward synchronous critical speed in ``range_hz``, and any warnings.

    Fast path: the undamped forward synchronous criticals (one pencil solve, exact for the
    undamped model) seed a Newton iteration on h(W) = f(W) - W of the damped model with
    the exact eigenvalue slope. The result is then verified: the number of forward modes
    below 1X, counted at both ends of the range and between consecutive criticals, must
    equal what the crossings found imply. Any disagreement, or a Newton failure, hands the
    whole range to :func:`scan_critical_speeds`, so nothing is missed silently. A model
    whose bearings or seals depend on speed has no pencil that holds at every speed: its
    seeds at rest start secant iterations instead, verified the same way
    (:func:`_speed_dependent_critical_speeds`).

    Examples
    --------
    >>> import optirotor
    >>> model = optirotor.assemble(optirotor.load_problem("problems/jeffcott.toml"))
    >>> found, warnings = critical_speeds(model, (0.0, 100.0), 1.0)
    >>> [round(c.speed_hz, 2) for c in found]
    [29.08]
    """

    if model.speed_dependent:  # no single pencil: secants from seeds at rest, verified
        return _speed_dependent_critical_speeds(model, range_hz, step_hz, damped)
    if model.tabulated:  # K_D(W) changes with W: reduced scan, refined on the full model
        fast = tabulated_critical_speeds(model, range_hz, step_hz) if damped else None
        return fast if fast is not None else scan_critical_speeds(model, range_hz, step_hz,
                                                                  damped)
    modes = ForwardModes(model, damped)
    undamped = modes if not damped else ForwardModes(model, damped=False)
    hi = range_hz[1]

    def refine(seed: float):
        # the Newton follows the seed's own mode (its undamped shape at the seed, where its
        # frequency is 1X to rounding), not whichever is nearest 1X
        return _newton(modes, seed, hi, undamped.nearest_shape(seed))

    found = _verified(model, modes, range_hz, refine)
    return (found, []) if found is not None else scan_critical_speeds(model, range_hz,
                                                                      step_hz, damped)


def _verified(model: RotorModel, modes: ForwardModes, range_hz: tuple[float, float],
              refine) -> list[CriticalSpeed] | None:
    """The criticals in ``range_hz`` that ``refine`` reaches from each undamped critical
    below twice the range's top (seeds from half its bottom), ascending, once verified by
    the counts of forward modes below 1X (:func:`_disagreeing`); None when a refinement
    fails or the counts disagree (the caller's scan decides). ``refine(seed)``:
    (critical, direction), None on failure, or False for a seed that leads outside."""
    found: list[tuple[CriticalSpeed, int]] = []
    seeds = undamped_critical_speeds(model, 2.0 * range_hz[1] + 1.0, real_tolerance=0.2)
    if not _reach(refine, seeds, range_hz, found) or \
            _disagreeing(modes, found, *range_hz):
        return None
    return [c for c, _ in found]


def _reach(refine, seeds: list[float], range_hz: tuple[float, float],
           found: list[tuple[CriticalSpeed, int]], lenient: bool = False) -> bool:
    """Add to ``found`` (ascending, with its direction) each new critical in ``range_hz``
    that ``refine`` reaches from a seed (from half the range's bottom); False when a
    refinement fails, unless ``lenient`` (the seed is passed over: the counts between the
    criticals found then tell whether it led to one)."""
    lo, hi = range_hz
    for seed in seeds:
        if seed < 0.5 * lo:
            continue
        refined = refine(seed)
        if refined is None and not lenient:
            return False
        if refined is None or refined is False:
            continue
        critical, direction = refined
        if lo <= critical.speed_hz <= hi and not any(
                abs(critical.speed_hz - c.speed_hz) <= 1e-8 * hi for c, _ in found):
            found.append((critical, direction))
    found.sort(key=lambda pair: pair[0].speed_hz)
    return True


SECANT_ITERATIONS = 12
"""Secant steps allowed per critical of a model whose bearings or seals depend on speed."""


def _speed_dependent_critical_speeds(model: RotorModel, range_hz: tuple[float, float],
                                     step_hz: float, damped: bool
                                     ) -> tuple[list[CriticalSpeed], list[str]]:
    """:func:`critical_speeds` of a model whose bearings or seals depend on speed.

    Every speed needs its own eigen-solve (the model at that speed), so the fast path is
    the constant model's with a secant in the Newton's place: from each undamped
    critical of the model at rest (and, where the counts then disagree, of the model at
    the range's top: :func:`_top_seeds`), the iteration W <- f(W) (f: the forward mode at
    W most like the seed's shape, each step following the last one's), then secant steps
    on h(W) = f(W) - W until a step is below :data:`~optirotor.methods.scan.ROOT_TOLERANCE`
    of the range. The criticals found are
    verified by the same counts of forward modes below 1X (ends of the range and between
    criticals); an interval between those checkpoints whose counts disagree (an iteration
    that did not settle leaves its critical to them) is handed to the count-verified scan
    alone, whose criticals replace the secants' there."""
    modes = ForwardModes(model, damped)
    undamped = modes if not damped else ForwardModes(model, damped=False)
    hi = range_hz[1]
    reached: list[tuple[float, np.ndarray]] = []

    def refine(seed: float):
        try:
            shape = undamped.nearest_shape(seed)
        except ProblemError:  # the seed lies outside a "refuse" table: outside the range
            return False
        return None if shape is None else _secant(modes, seed, hi, shape, reached)

    found: list[tuple[CriticalSpeed, int]] = []
    seeds = undamped_critical_speeds(model, 2.0 * hi + 1.0, real_tolerance=0.2)
    _reach(refine, seeds, range_hz, found, lenient=True)
    disagreeing = _disagreeing(modes, found, *range_hz)
    if disagreeing:  # a critical no rest critical leads to: seeds at the range's top
        _reach(refine, _top_seeds(model, hi), range_hz, found, lenient=True)
        disagreeing = _disagreeing(modes, found, *range_hz)
    criticals, warnings = [c for c, _ in found], []
    for a, b in disagreeing:  # scanned alone: every other interval's count holds
        scanned, said = scan_critical_speeds(model, (a, b), step_hz, damped)
        criticals = [c for c in criticals if not a <= c.speed_hz <= b] + scanned
        warnings += said
    return sorted(criticals, key=lambda c: c.speed_hz), warnings


def _top_seeds(model: RotorModel, hi: float) -> list[float]:
    """The undamped criticals below twice the range's top of the model at the top, where
    the coefficients have moved furthest from rest (none when a table refuses that speed):
    seeds for a critical far from every critical at rest (a mode the speed-dependent
    coefficients reshape)."""
    try:
        at_top = model.at_spin(hi)
    except ProblemError:
        return []
    return list(undamped_critical_speeds(at_top, 2.0 * hi + 1.0, real_tolerance=0.2))


OUTSIDE = 1.25
"""An iteration at a speed above the range whose mode lies this far above the range's top
(both W and f(W)) is left: its critical, if any, is none of the range's."""
SAME_CRITICAL = (1e-3, 0.99)
"""A mode within this fraction of the range's top of a critical already reached, and of
MAC above this with its mode, is that critical (a second seed leading to it)."""


def _secant(modes: ForwardModes, seed: float, scale: float, shape: np.ndarray,
            reached: list[tuple[float, np.ndarray]]) -> tuple[CriticalSpeed, int] | bool | None:
    """The critical the mode of ``shape`` reaches from ``seed`` by the secant iteration of
    :func:`_speed_dependent_critical_speeds` and its direction (+1 when the count of forward
    modes below 1X rises through it), added to ``reached`` with its mode. False when the
    iteration leaves the range behind (W and f(W) above :data:`OUTSIDE` times its top, or
    W above twice it), leaves a table that refuses speeds outside it (outside the range,
    which the tables cover), or meets a critical already ``reached``: the counts see any
    critical of the range it lost. None when it does not settle.

    A secant's error after a step is ~|step| |previous step| / W (its superlinear rate),
    so it stops once that product is below the root tolerance, or the step alone is."""
    tolerance = ROOT_TOLERANCE * scale
    speed, previous = seed, None
    for _ in range(SECANT_ITERATIONS):
        try:
            near = modes.most_like(speed, shape)
        except ProblemError:
            return False
        if near is None:
            return None
        frequency, log_dec, fraction, shape = near
        if speed > scale and frequency > OUTSIDE * scale:
            return False
        if any(abs(frequency - c) <= SAME_CRITICAL[0] * scale
               and mac(shape, mode[:, None])[0] > SAME_CRITICAL[1] for c, mode in reached):
            return False
        gap = frequency - speed
        if previous is None or gap == previous[1]:
            step, slope = gap, None  # W <- f(W): the first step, or no secant to take
        else:
            slope = (gap - previous[1]) / (speed - previous[0])
            step = -gap / slope
        last = None if previous is None else speed - previous[0]
        if abs(step) <= tolerance or (last is not None and abs(step * last) <= tolerance * scale):
            reached.append((float(speed + step), shape))
            return CriticalSpeed(float(speed + step), float(log_dec), fraction), \
                (1 if (slope if slope is not None else -1.0) < 0 else -1)
        previous = (speed, gap)
        speed += step
        if speed < 0.0:
            return None
        if speed > 2.0 * scale + 1.0:
            return False
    return None


def _newton(modes: ForwardModes, seed: float, scale: float, shape: np.ndarray | None = None
            ) -> tuple[CriticalSpeed, int] | None:
    """Newton on f(W) - W from ``seed``, f the frequency of the forward mode nearest 1X or,
    given its ``shape``, of the mode most like it; the critical and its direction (+1 when
    the count of forward modes below 1X rises through it), or None when it does not
    converge."""
    speed = seed
    for _ in range(NEWTON_ITERATIONS):
        nearest = modes.nearest_with_slope(speed, shape)
        if nearest is None:
            return None
        frequency, slope, log_dec, fraction = nearest
        gap, derivative = frequency - speed, slope - 1.0
        if derivative == 0.0:
            return None
        step = -gap / derivative
        speed += step
        if speed < 0.0:
            return None
        # quadratic convergence: after a step below 1e-6 the error is ~1e-12, so accept
        # without another eigen-solve
        if abs(step) <= NEWTON_ACCEPT * max(speed, scale):
            return CriticalSpeed(float(speed), float(log_dec), fraction), \
                (1 if derivative < 0 else -1)
    return None


def unverified_intervals(model: RotorModel, speeds: list[float], rising: list[bool],
                         range_hz: tuple[float, float]) -> list[tuple[float, float]]:
    """The intervals of ``range_hz`` where the criticals ``speeds`` (ascending; ``rising``:
    whether the count of forward modes below 1X rises through each, i.e. d Im lambda / dW
    < 1 there) do not account for the change of that count (:func:`_disagreeing`, on the
    damped model); [] when they account for every change: then no critical in the range
    is missing. Criticals found some other way (the optimiser continues them from one
    design to the next) are proved complete by it."""
    found = [(CriticalSpeed(float(s), 0.0, 1.0), 1 if r else -1)
             for s, r in zip(speeds, rising, strict=True)]
    return _disagreeing(ForwardModes(model, True), found, *range_hz)


def _disagreeing(modes: ForwardModes, found: list[tuple[CriticalSpeed, int]], lo: float,
                 hi: float) -> list[tuple[float, float]]:
    """The intervals between checkpoints (lo, the midpoints between consecutive criticals
    of ``found``, (critical, direction) ascending, and hi) where the forward-mode counts
    below 1X do not step exactly as the crossings found in them say; [] when every one
    does. A critical at an end of the range makes the whole range disagree (let the scan
    decide)."""
    speeds = [c.speed_hz for c, _ in found]
    if any(abs(s - lo) <= 1e-9 * hi or abs(s - hi) <= 1e-9 * hi for s in speeds):
        return [(lo, hi)]
    checkpoints = [lo] + [0.5 * (a + b)
                          for a, b in zip(speeds[:-1], speeds[1:], strict=True)] + [hi]
    counts = [int(np.sum(modes(s)[0] < s)) for s in checkpoints]
    wrong = []
    for a, b, na, nb in zip(checkpoints[:-1], checkpoints[1:], counts[:-1], counts[1:],
                            strict=True):
        expected = sum(d for (c, d) in found if a < c.speed_hz < b)
        if nb - na != expected:
            wrong.append((a, b))
    return wrong


def scan_critical_speeds(model: RotorModel, range_hz: tuple[float, float], step_hz: float,
                         damped: bool = True) -> tuple[list[CriticalSpeed], list[str]]:
    """Every forward critical speed by scanning the forward-mode count (the robust route).

    See :func:`scan_crossings`; the frequencies scanned are the forward damped ones. With
    tabulated supports the grid is refined where K_D changes fast (crossings cluster there:
    :func:`~optirotor.methods.tabulated_critical.kd_grid`); with bearings or seals given
    against speed the table speeds inside the range join it (the interpolant's curvature
    changes there).
    """
    grid = None
    if model.tabulated:
        grid = kd_grid(model, range_hz, step_hz)
    if model.speed_dependent:
        lo, hi = range_hz
        base = grid if grid is not None else speed_grid(
            range_hz, max(step_hz, (hi - lo) / SCAN_INTERVALS))
        nodes = np.concatenate([b.table.speed_hz for b in model.kd.blocks])
        grid = np.union1d(base, nodes[(nodes > lo) & (nodes < hi)])
    return scan_crossings(ForwardModes(model, damped), range_hz, step_hz, grid)


REAL_TOLERANCE = 1e-8
"""|Im mu| / |mu| above this is not a real synchronous root."""
SPARSE_MIN_DOFS = 120
"""Pencils of at least this many dofs with a cut-off go the sparse route
(:mod:`~optirotor.methods.sparse_roots`) when it applies. Measured on the Jeffcott rotor cut
into N elements (complex coordinates, 2 (N + 1) dofs; one BLAS thread): the dense QZ solve
takes 5.3 ms at 102 dofs and 15.5 ms at 154, growing as n^3, the sparse route 7 to 10 ms
at either (ARPACK's iterations, nearly independent of n here), so they cross near 120
dofs; at 202 dofs the sparse route is 3 to 4 times faster. A two-plane pencil (complex
QZ, twice the dofs) crosses lower, so this bound is conservative there."""


def synchronous_roots(M: np.ndarray, K: np.ndarray, B: np.ndarray, vectors: bool = True,
                      real_tolerance: float = REAL_TOLERANCE, max_mu: float = math.inf,
                      lowest: int | None = None
                      ) -> tuple[np.ndarray, np.ndarray | None]:
    """Real positive roots mu = W^2 (ascending) of the synchronous pencil (K - mu B) x = 0,
    the dofs without mass (zero diagonal of ``M``) condensed statically, and x on every dof
    (None unless ``vectors``: LAPACK's eigenvalues alone, the same roots).

    The one solve behind every undamped critical: B = M - i G on the two planes, or
    m - g in an isotropic rotor's complex coordinates. A root is real when
    |Im mu| <= ``real_tolerance`` |mu| (cross-coupled stiffness makes them slightly complex);
    its real part is returned. Only the roots up to ``max_mu`` are returned, and with
    ``lowest`` only the ``lowest`` lowest of those; with either, a pencil of at least
    :data:`SPARSE_MIN_DOFS` dofs is solved on sparse matrices with the count of Sylvester's
    law of inertia proving no root below the cut-off missed
    (:func:`~optirotor.methods.sparse_roots.sparse_synchronous_roots`), and densely when
    that route cannot vouch for its answer (K or B not Hermitian, K not positive definite)."""
    mu, full = _complex_roots(M, K, B, vectors, real_tolerance, max_mu, lowest)
    return mu.real[:lowest], None if full is None else full[:, :lowest]


def forward_synchronous_roots(M: np.ndarray, K: np.ndarray, G: np.ndarray,
                              x_rows: np.ndarray, y_rows: np.ndarray,
                              real_tolerance: float = REAL_TOLERANCE,
                              max_mu: float = math.inf, lowest: int | None = None
                              ) -> tuple[np.ndarray, np.ndarray]:
    """The forward-dominant roots mu (ascending) of the two-plane synchronous pencil
    K - mu (M - i G) and their vectors on every dof (:func:`synchronous_roots`); those up
    to ``max_mu``, and with ``lowest`` only the ``lowest`` lowest forward ones.

    The pencil's backward synchronous roots are left out: each vector's forward fraction is
    taken on the shaft rows ``x_rows``/``y_rows``, a degenerate pair rotated into its
    backward and forward whirl first and a fraction near 1/2 recomputed from the pencil
    itself (:func:`~optirotor.methods.whirl.whirl_fractions`: the QZ vectors of a
    straight-line mode carry the other plane's mode at random). With ``lowest`` the sparse
    route is asked for the 2 ``lowest`` + 2 lowest roots (a forward and a backward one per
    forward whirl, and a pair at the top), every root within
    :data:`~optirotor.methods.sparse_roots.CUT_MARGIN` of the highest of them included (a
    degenerate cluster whole), and the pencil is solved again without ``lowest`` when fewer
    than ``lowest`` of them are forward."""
    B = M - 1j * G
    mu, full = _complex_roots(M, K, B, True, real_tolerance, max_mu,
                              None if lowest is None else 2 * lowest + 2)
    full, fraction = whirl_fractions(mu, full, x_rows, y_rows, lambda value: K - value * B)
    forward = forward_dominant(fraction)
    if lowest is not None and np.count_nonzero(forward) < lowest:
        mu, full = forward_synchronous_roots(M, K, G, x_rows, y_rows, real_tolerance, max_mu)
        return mu[:lowest], full[:, :lowest]
    return mu.real[forward][:lowest], full[:, forward][:, :lowest]


def _complex_roots(M: np.ndarray, K: np.ndarray, B: np.ndarray, vectors: bool,
                   real_tolerance: float, max_mu: float = math.inf,
                   lowest: int | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """:func:`synchronous_roots` with the roots as LAPACK gives them (complex), every one
    up to ``max_mu`` that the solve found (at least the ``lowest`` lowest)."""
    n = M.shape[0]
    massless = np.flatnonzero(np.diag(M) == 0.0)
    ranged = math.isfinite(max_mu) or lowest is not None
    if ranged and n >= SPARSE_MIN_DOFS and not np.any(B[massless]):
        # massless dofs stay in the sparse pencil: B's zero rows add infinite roots only
        sparse = sparse_synchronous_roots(K, B, max_mu, lowest)
        if sparse is not None:
            mu, full = sparse
            keep = mu <= max_mu
            return mu[keep].astype(complex), full[:, keep] if vectors else None
    kept = np.setdiff1d(np.arange(n), massless)
    K_kept, recovery = condense_static(K, massless.tolist(), kept.tolist())
    pencil = (K_kept, B[np.ix_(kept, kept)])
    if vectors:
        mu, modes = scipy.linalg.eig(*pencil, check_finite=False)
    else:
        mu, modes = scipy.linalg.eigvals(*pencil, check_finite=False), None
    real = np.isfinite(mu) & (np.abs(mu.imag) <= real_tolerance * np.abs(mu)) & (mu.real > 0)
    real &= mu.real <= max_mu
    mu = mu[real]
    order = np.argsort(mu.real)
    if modes is None:
        return mu[order], None
    modes = modes[:, real][:, order]
    full = np.zeros((n, len(order)), dtype=complex)
    full[kept] = modes
    if len(massless):
        full[massless] = recovery @ modes
    return mu[order], full


def undamped_critical_speeds(model: RotorModel, max_hz: float,
                             real_tolerance: float = REAL_TOLERANCE,
                             lowest: int | None = None) -> list[float]:
    """Forward synchronous critical speeds below ``max_hz`` of the undamped model, Hz
    (its matrices as they are: bearings and seals given against speed at rest); with
    ``lowest``, only the ``lowest`` lowest of them.

    Cross-coupled stiffness (kxy != kyx) makes the pencil non-Hermitian and its roots
    slightly complex; a larger ``real_tolerance`` keeps them (as seeds for the damped
    critical-speed search), with sqrt(Re mu) as the speed. An isotropic rotor is solved in
    its complex coordinates (:func:`~optirotor.methods.isotropic.plane_of`): forward
    synchronous whirl z = v e^{iWt} needs (k - W^2 (m - g)) v = 0, half the size and every
    root forward, no eigenvectors to classify (the same roots as the two-plane pencil's
    forward ones to its rounding). Both are :func:`synchronous_roots`, the solve the
    optimiser differentiates; a large model's goes the sparse route with its count (the cut-off
    ``max_hz`` or ``lowest`` bound the roots it must find)."""
    plane = plane_of(model)
    if plane is not None:
        return plane_critical_speeds(plane, max_hz, real_tolerance, lowest)
    mu, _ = forward_synchronous_roots(model.M, model.K, model.G, *model.dofs.shaft_rows(),
                                      real_tolerance=real_tolerance,
                                      max_mu=(TWO_PI * max_hz) ** 2, lowest=lowest)
    speeds = np.sqrt(mu) / TWO_PI
    return speeds[speeds <= max_hz].tolist()


def plane_critical_speeds(plane: Plane, max_hz: float, real_tolerance: float = REAL_TOLERANCE,
                          lowest: int | None = None) -> list[float]:
    """:func:`undamped_critical_speeds` of an isotropic rotor from its complex-coordinate
    model ``plane`` (a sweep that changes only K finds the plane once)."""
    synchronous = plane.synchronous()  # k - W^2 (m - g)
    mu, _ = synchronous_roots(plane.M, synchronous.K, np.real(synchronous.M), vectors=False,
                              real_tolerance=real_tolerance, max_mu=(TWO_PI * max_hz) ** 2,
                              lowest=lowest)
    speeds = np.sqrt(mu) / TWO_PI
    return speeds[speeds <= max_hz].tolist()
