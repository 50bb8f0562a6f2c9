"""Forward synchronous critical speeds: where a forward mode's damped frequency equals 1X.

Tracking-free and count-verified: on the speed grid, N(W) = number of forward-dominant modes
whose damped frequency is below W. Every change of N between grid points is a crossing;
an interval whose N changes by more than one is bisected until each change is one, and
each crossing is refined by Brent's method on h(W) = f_k(W) - W, f_k the k-th forward
damped frequency in ascending order (continuous in W). A root where h jumps instead of
crossing zero (a mode changing its forward/backward class) is reported as a warning, not
as a critical speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from optirotor.methods.modal import shaft_rows
from optirotor.methods.statespace import StateSpace
from optirotor.methods.whirl import forward_fraction, separate_degenerate
from optirotor.model.assembly import RotorModel

TWO_PI = 2.0 * math.pi
ROOT_TOLERANCE = 1e-10
"""Relative tolerance of the refined critical speed."""
JUMP_TOLERANCE = 1e-6
"""|h| above this fraction of W at a converged root means h jumped: not a crossing."""


@dataclass(frozen=True)
class CriticalSpeed:
    """One forward synchronous critical speed."""

    speed_hz: float
    """Critical speed, Hz."""
    log_dec: float
    """Logarithmic decrement of the critical mode at the critical speed."""
    forward_fraction: float
    """Forward fraction of the critical mode."""


class ForwardModes:
    """Forward-dominant damped frequencies of a model as a function of spin speed."""

    def __init__(self, model: RotorModel, damped: bool = True) -> None:
        self.state = StateSpace(model, damped)
        self.x_rows, self.y_rows = shaft_rows(model)
        self.evaluations = 0

    def __call__(self, speed_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(damped frequencies Hz, log decrements, forward fractions) of forward modes."""
        self.evaluations += 1
        roots = self.state.roots(TWO_PI * speed_hz)
        vectors = separate_degenerate(roots.eigenvalues, roots.vectors, self.x_rows, self.y_rows)
        fraction = forward_fraction(vectors[self.x_rows], vectors[self.y_rows])
        forward = fraction > 0.5
        values = roots.eigenvalues[forward]
        return values.imag / TWO_PI, -TWO_PI * values.real / values.imag, fraction[forward]


def speed_grid(range_hz: tuple[float, float], step_hz: float) -> np.ndarray:
    """lo, lo + step, ..., with hi included (CONTRACT grid).

    Examples
    --------
    >>> speed_grid((0.0, 1.0), 0.375).tolist()
    [0.0, 0.375, 0.75, 1.0]
    """
    lo, hi = range_hz
    count = int(math.floor((hi - lo) / step_hz * (1 + 1e-12))) + 1
    grid = lo + step_hz * np.arange(count)
    return grid if math.isclose(grid[-1], hi, rel_tol=1e-12, abs_tol=1e-12) \
        else np.append(grid, hi)


SCAN_INTERVALS = 100
"""The bracketing grid has at most this many intervals (or the speed step, if coarser)."""


def critical_speeds(model: RotorModel, range_hz: tuple[float, float], step_hz: float,
                    damped: bool = True) -> tuple[list[CriticalSpeed], list[str]]:
    """Every forward synchronous critical speed in ``range_hz``, and any warnings.

    The forward-mode count is taken on a grid of at most :data:`SCAN_INTERVALS` intervals
    (``step_hz`` if that is coarser). An interval whose count does not change can still hide
    two crossings if the mode nearest 1X dips across it and back; a parabola through that
    mode's 1X-distance at three neighbouring grid points flags such an interval, which is
    then bisected. Every change of count is refined by Brent's method.

    Examples
    --------
    >>> import optirotor
    >>> model = optirotor.assemble(optirotor.load_problem("problems/jeffcott.toml"))
    >>> found, warnings = critical_speeds(model, (0.0, 100.0), 1.0)
    >>> [round(c.speed_hz, 2) for c in found]
    [29.08]
    """
    modes = ForwardModes(model, damped)
    lo, hi = range_hz
    grid = speed_grid(range_hz, max(step_hz, (hi - lo) / SCAN_INTERVALS))
    forward = [modes(s)[0] for s in grid]
    counts = [int(np.sum(f < s)) for f, s in zip(forward, grid)]
    found: list[CriticalSpeed] = []
    warnings: list[str] = []
    for i, (a, b, na, nb) in enumerate(zip(grid[:-1], grid[1:], counts[:-1], counts[1:])):
        if na == nb and _may_hide_crossings(grid, forward, counts, i):
            mid = 0.5 * (a + b)
            nm = int(np.sum(modes(mid)[0] < mid))
            _resolve(modes, a, mid, na, nm, found, warnings, hi)
            _resolve(modes, mid, b, nm, nb, found, warnings, hi)
        elif na != nb:
            _resolve(modes, a, b, na, nb, found, warnings, hi)
    found.sort(key=lambda c: c.speed_hz)
    return found, warnings


def _may_hide_crossings(grid: np.ndarray, forward: list[np.ndarray], counts: list[int],
                        i: int) -> bool:
    """True when the forward mode just above (or below) 1X in interval i could cross 1X
    twice inside it: a parabola through three neighbouring grid values of f_k - W reaches
    the other side of zero within the interval."""
    n = counts[i]
    for k in (n, n - 1):
        for window in (range(i - 1, i + 2), range(i, i + 3)):
            if window.start < 0 or window.stop > len(grid):
                continue
            points = list(window)
            if any(len(forward[j]) <= k or k < 0 for j in points):
                continue
            speeds = grid[points]
            gaps = np.array([forward[j][k] - grid[j] for j in points])
            a, b, c = np.polyfit(speeds, gaps, 2)
            if a == 0.0:
                continue
            vertex = -b / (2 * a)
            if grid[i] < vertex < grid[i + 1] and np.sign(np.polyval([a, b, c], vertex)) \
                    != np.sign(gaps[points.index(i)]):
                return True
    return False


def _resolve(modes: ForwardModes, a: float, b: float, na: int, nb: int,
             found: list[CriticalSpeed], warnings: list[str], scale: float) -> None:
    """Find the |nb - na| crossings in [a, b], bisecting until each is alone."""
    if abs(nb - na) > 1 and b - a > ROOT_TOLERANCE * scale:
        mid = 0.5 * (a + b)
        nm = int(np.sum(modes(mid)[0] < mid))
        _resolve(modes, a, mid, na, nm, found, warnings, scale)
        _resolve(modes, mid, b, nm, nb, found, warnings, scale)
        return
    if na == nb:
        return
    k = min(na, nb)

    def h(speed: float) -> float:
        frequencies = modes(speed)[0]
        return (frequencies[k] if len(frequencies) > k else -np.inf) - speed

    try:
        root = brentq(h, a, b, xtol=ROOT_TOLERANCE * scale, rtol=4 * np.finfo(float).eps)
    except ValueError:
        warnings.append(f"forward-mode count changed between {a:g} and {b:g} Hz without a "
                        "sign change of the frequency-speed difference")
        return
    frequencies, log_dec, fraction = modes(root)
    residual = h(root)
    if not abs(residual) <= JUMP_TOLERANCE * max(root, 1.0):
        warnings.append(f"near {root:.3f} Hz a mode changed its whirl class (forward <-> "
                        "backward/mixed) instead of crossing 1X; not counted as a critical")
        return
    index = int(np.argmin(np.abs(frequencies - root)))
    found.append(CriticalSpeed(float(root), float(log_dec[index]), float(fraction[index])))
