"""A modal fit of a support's dynamic stiffness table, and its mass-spring-damper realisation.

:func:`fit_modal` fits the receptance H = 1 / K_D of a table by

    H(w) ~ sum_r a_r / (w_r^2 - w^2 + 2 i zeta_r w_r w)            (modes in the table)
           + a_u / (w_u^2 - w^2 + 2 i zeta_u w_u w)                (the residual mode)
           + R                                                     (residual flexibility)

modes r with natural frequency w_r, damping ratio zeta_r and real modal constant
a_r = phi_r^2 >= 0 (1/kg; 1/a_r is the modal mass seen at the bearing). The residues are
real (b_r = 0 in (a_r + i w b_r)): that is the driving-point receptance of a structure with
proportional (modal) damping, and with every a >= 0, R >= 0 it is exactly what
:func:`realise` can build from positive masses, springs and dampers (a passive support).

The residual: what the modes above the table contribute. A receptance measured at a bearing
housing sees the housing itself as the lowest of those modes: its mass on the stiff direct
path to ground, typically a few times above the top of the table, carrying most of the
static flexibility (in the literature supports of problems/data/make_aero_supports.py, a
2 kg housing at 1178 Hz (S1) and 900 Hz (S2) carries 94 % and 96 % of it, over tables that
end at 600 Hz). Inside the table that mode's term grows like 1 / (1 - (w/w_u)^2), by 35 %
and 80 % at 600 Hz there, and carries damping: a constant flexibility (the classical upper
residual) cannot follow it, and one in-table mode plus a constant fits those tables only to
10 % and 31 %. So the residual is a fitted *residual mode* above the table, w_u between the
top of the table and RESIDUAL_MODE_RANGE[1] times it, with its own damping ratio, plus a
constant R >= 0 for what lies further up (massless compliance). This is the passive closure
of the upper residual's Taylor series R + S w^2 + ...: the term S w^2 > 0 alone is not the
receptance of any passive structure, but a mass on a spring above the table is, and it is
the physics (the housing mass) that causes the curvature. A mode beyond the upper bound is
followed by R plus the residual mode at the bound to (w_max / w_bound)^4 <= 1e-4 of its term.

No lower residual (mass line -1 / (m w^2)): it stands for rigid-body modes or modes below the
table, and makes H(0) infinite. A support bolted to ground has a finite static stiffness (the
static join gives it exactly) and no mode below its lowest line, and its inertia shows as
-1 / (m w^2) only above its highest mode, far above any table. Modes below the table have to
be asked for as ``modes`` (their peak must be in the table).

Method: separable nonlinear least squares (variable projection). For given poles (w_r,
zeta_r), the residual mode's among them, the model is linear in (a_r, a_u, R), which are
solved exactly by non-negative least squares (scipy.optimize.nnls);
scipy.optimize.least_squares moves the 2 x (modes + 1) pole parameters (log w_r, log zeta_r)
to minimise the absolute misfit |H_fit - H|, the measure that ``relative_error`` reports.
Starting poles of the modes in the table are peak-picked: the ``modes`` most prominent
maxima of |H|, damping from their half-power bandwidths above each peak's base; the residual
mode starts from each of RESIDUAL_MODE_STARTS times the top of the table, and the best of
those fits is kept. Why this and not vector fitting: vector fitting relocates poles robustly
but returns general complex residues, so the realisability constraints (real a >= 0, R >= 0)
would have to be imposed afterwards, changing the fit; here they hold at every iterate, and
only 2 x (modes + 1) parameters are iterated.

Limits: every mode in the table must show as its own peak of |H| (closely spaced or
heavily damped modes that merge into one peak are not separated; ask for fewer modes);
non-proportional damping or measurement phase errors (complex residues) cannot be matched
exactly and show up in ``relative_error``; the optimum is local, from the peak-picked start.
The residual mode's frequency and damping are known only as well as its curvature over the
table shows them (a mode ten times above the table bends H by 1 %); on a noisy table with
nothing above it, it takes up noise like any spare term (1 % noise on a three-mode table put
it at the table's top, critically damped, at the noise level), passive all the same.
Unweighted absolute errors in H favour the resonances: where |H| is small (near
antiresonances, K_D large) the relative error of K_D can be much larger than
``relative_error``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import least_squares, nnls
from scipy.signal import find_peaks, peak_widths

from optirotor.spec.errors import NumericalError, ProblemError
from optirotor.supports.measurement import from_structure

TWO_PI = 2.0 * math.pi
STATIC_WEIGHT = 100.0
"""The static-stiffness equation weighs STATIC_WEIGHT^2 times the whole table."""
DAMPING_BOUNDS = (1e-6, 2.0)
"""Damping ratios the fit may use."""
RESIDUAL_MODE_RANGE = (1.0, 10.0)
"""The residual mode's natural frequency, in multiples of the table's top frequency: above
the table, and not so far up that its curvature (at most (1/10)^2 = 1 % of its term over the
table) is lost in R."""
NEGLIGIBLE_TERM = 1e-9
"""A residue or R whose term stays below this fraction of max|H| everywhere in the table is
set to 0 (and the others re-solved): it is least-squares rounding, below what any table
resolves, and realised it would be a near-rigid massless spring or a near-infinite mass that
only spoils the conditioning of the model it joins."""
RESIDUAL_MODE_DAMPING_MAX = 1.0
"""The residual mode's largest damping ratio: up to critical damping its poles
-zeta w_u +- i w_u sqrt(1 - zeta^2) lie at |lambda| = w_u, above the table; an overdamped
"mode" would have a real pole (zeta - sqrt(zeta^2 - 1)) w_u inside it."""
RESIDUAL_MODE_STARTS = (2.0, 4.0, 8.0)
"""Starting frequencies of the residual mode, in multiples of the table's top frequency: one
fit from each, the best kept (a residue that NNLS sets to 0 on the way leaves its pole
without gradient, so one start can end stuck with the mode unused)."""


@dataclass(frozen=True)
class RelativeError:
    """A fit's misfit over a table's lines: largest and root-mean-square. Of a
    :class:`ModalFit`: |H_fit - H| / max|H| (what the fit minimises); of
    :func:`dynamic_stiffness_error`: |K_D,fit - K_D| / |K_D| line by line (what a critical
    speed sees)."""

    max: float
    rms: float


@dataclass(frozen=True)
class ResidualMode:
    """The fitted mode above the table: a_u / (w_u^2 - w^2 + 2 i zeta_u w_u w)."""

    natural_hz: float
    """w_u / 2 pi, Hz, above the table's top frequency."""
    damping_ratio: float
    """zeta_u."""
    residue: float
    """a_u >= 0, 1/kg (0: the table needs no more than R above it)."""


@dataclass(frozen=True, eq=False)
class ModalFit:
    """H(w) = sum_r residue_r / (w_r^2 - w^2 + 2 i zeta_r w_r w) + (the residual mode's term)
    + residual_flexibility."""

    natural_hz: np.ndarray
    """Undamped natural frequencies w_r / 2 pi, Hz, ascending."""
    damping_ratio: np.ndarray
    """Modal damping ratios zeta_r."""
    residue: np.ndarray
    """Real modal constants a_r >= 0, 1/kg (0: the mode was not needed)."""
    residual_flexibility: float
    """R >= 0, m/N: the constant flexibility of what lies above the table (and above the
    residual mode), a massless spring in series."""
    relative_error: RelativeError
    """Misfit over the fitted table."""
    residual_mode: ResidualMode | None = None
    """The mode above the table standing for the out-of-band mass and flexibility (the
    bearing housing on its direct path); None when not fitted."""

    @property
    def all_modes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(natural_hz, damping_ratio, residue) of the table's modes and the residual mode."""
        extra = self.residual_mode
        if extra is None:
            return self.natural_hz, self.damping_ratio, self.residue
        return (np.r_[self.natural_hz, extra.natural_hz],
                np.r_[self.damping_ratio, extra.damping_ratio], np.r_[self.residue, extra.residue])

    @property
    def modal_mass(self) -> np.ndarray:
        """m_r = 1 / a_r, kg, the modal mass at the bearing (inf for a_r = 0)."""
        with np.errstate(divide="ignore"):
            return 1.0 / self.residue

    @property
    def static_stiffness(self) -> float:
        """K_D(0) = 1 / (sum a_r / w_r^2 + a_u / w_u^2 + R), N/m."""
        return float(1.0 / self.receptance([0.0])[0].real)

    def receptance(self, frequency_hz: ArrayLike) -> np.ndarray:
        """Fitted H = X/F (m/N, complex) at ``frequency_hz``."""
        w = TWO_PI * np.atleast_1d(np.asarray(frequency_hz, dtype=float))
        natural_hz, damping_ratio, residue = self.all_modes
        basis = _modal_basis(w, TWO_PI * natural_hz, damping_ratio)
        return basis @ np.r_[residue, self.residual_flexibility]

    def dynamic_stiffness(self, frequency_hz: ArrayLike) -> np.ndarray:
        """Fitted K_D = 1 / H (N/m, complex) at ``frequency_hz``.

        Examples
        --------
        >>> fit = ModalFit(np.array([10.0]), np.array([0.01]), np.array([0.5]), 0.0,
        ...                RelativeError(0.0, 0.0))
        >>> k = fit.dynamic_stiffness([0.0])    # k_r = w_r^2 / a_r
        >>> bool(np.isclose(k[0], (2 * np.pi * 10) ** 2 / 0.5))
        True
        """
        return 1.0 / self.receptance(frequency_hz)


def _modal_basis(w: np.ndarray, wr: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """Columns 1 / (w_r^2 - w^2 + 2 i zeta_r w_r w), then a column of ones (residual)."""
    modal = 1.0 / (wr**2 - w[:, None] ** 2 + 2j * zeta * wr * w[:, None])
    return np.hstack([modal, np.ones((len(w), 1))])


def _table(frequency_hz: ArrayLike, dynamic_stiffness: ArrayLike, modes: int,
           residual_mode: bool) -> tuple[np.ndarray, np.ndarray]:
    """(f, H = 1/K_D) of a table, refused unless fit for ``modes`` modes (and the
    residual mode)."""
    if int(modes) != modes or modes < 1:
        raise ValueError(f"modes must be an integer >= 1, got {modes}")
    f = np.asarray(frequency_hz, dtype=float)
    k = np.asarray(dynamic_stiffness, dtype=complex)
    if f.ndim != 1 or k.shape != f.shape:
        raise ProblemError(f"needs one dynamic stiffness per frequency (1-D, equal length), "
                           f"got shapes {f.shape} and {k.shape}", field="dynamic_stiffness")
    if not np.all(np.isfinite(f)) or np.any(f < 0) or np.any(np.diff(f) <= 0):
        raise ProblemError("must be finite, >= 0 Hz and strictly increasing",
                           field="frequency_hz")
    bad = np.flatnonzero(~np.isfinite(k) | (k == 0))
    if bad.size:
        raise ProblemError(f"is {k[bad[0]]} at {f[bad[0]]:g} Hz; every value must be finite "
                           "and non-zero (drop lines without information, e.g. 0 Hz of a "
                           "hammer test, or lines of low coherence)", field="dynamic_stiffness")
    parameters = 3 * (modes + residual_mode) + 1
    if 2 * len(f) < parameters + 1:
        also = " and a residual mode" if residual_mode else ""
        raise ProblemError(f"{len(f)} lines cannot determine {modes} modes{also} "
                           f"({parameters} real parameters)", field="frequency_hz")
    return f, 1.0 / k


def _half_power_damping(f: np.ndarray, magnitude: np.ndarray,
                        peaks: np.ndarray) -> np.ndarray:
    """zeta_r ~ (f2 - f1) / (2 f_r) of each peak, its half-power band measured on the peak
    above its own base (scipy.signal.peak_widths at 1 - 1/sqrt(2) of the prominence).

    A weak mode rides on the receptance of the others: its |H| need never fall to 0.707 of
    its peak, and the band measured from the peak value alone spans the neighbours (a mode
    with zeta 0.02 and 2.5 % of the stronger mode's residue read as zeta 0.39, a start from
    which the fit left the mode at the box's edge). Above the base, the peak is the mode's
    own term to first order, whose half-power width is 2 zeta f_r. Clipped to [1e-4, 0.5].
    """
    widths = peak_widths(magnitude, peaks, rel_height=1.0 - 1.0 / math.sqrt(2.0))
    index = np.arange(len(f), dtype=float)
    band_hz = np.interp(widths[3], index, f) - np.interp(widths[2], index, f)
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(f[peaks] > 0, band_hz / (2.0 * f[peaks]), 0.05)
    return np.clip(np.nan_to_num(zeta, nan=0.05), 1e-4, 0.5)


def _peak_picked(f: np.ndarray, receptance: np.ndarray, modes: int) -> tuple[np.ndarray, ...]:
    """Starting (natural_hz, damping_ratio) of the ``modes`` most prominent peaks of |H|."""
    magnitude = np.abs(receptance)
    peaks, properties = find_peaks(magnitude, prominence=0.0)
    if len(peaks) < modes:
        found = ", ".join(f"{f[p]:g}" for p in peaks) or "none"
        raise ProblemError(f"asked for {modes} modes but |H| = 1/|K_D| has {len(peaks)} "
                           f"resonance peak(s) inside the table (at {found} Hz); ask for "
                           "fewer modes (those above the table are the residual mode's) or "
                           "give a table that resolves each resonance",
                           field="modes")
    chosen = np.sort(peaks[np.argsort(properties["prominences"])[::-1][:modes]])
    zeta = _half_power_damping(f, magnitude, chosen)
    return f[chosen], zeta


def _projected(poles: np.ndarray, w: np.ndarray, target: np.ndarray, w_ref: float,
               static_flexibility: float | None,
               active: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Optimal (a_r, R) >= 0 for poles = (log(w_r/w_ref), log zeta_r), and the residuals;
    coefficients outside ``active`` (a mask, default all) are held at 0."""
    modes = len(poles) // 2
    wr, zeta = w_ref * np.exp(poles[:modes]), np.exp(poles[modes:])
    basis = _modal_basis(w, wr, zeta)
    if active is not None:
        basis = basis * active
    a = np.vstack([basis.real, basis.imag])
    y = np.r_[target.real, target.imag]
    if static_flexibility is not None:
        weight = STATIC_WEIGHT * math.sqrt(len(y))
        static_row = np.r_[1.0 / wr**2, 1.0] * (1.0 if active is None else active)
        a = np.vstack([a, weight * static_row])
        y = np.r_[y, weight * static_flexibility]
    norms = np.linalg.norm(a, axis=0)
    norms[norms == 0] = 1.0
    coefficients = nnls(a / norms, y, maxiter=50 * a.shape[1])[0] / norms
    return coefficients, a @ coefficients - y


def _negligible_terms(poles: np.ndarray, w: np.ndarray, w_ref: float,
                      coefficients: np.ndarray) -> np.ndarray:
    """Mask of the terms (modes, then R) whose largest contribution to H over the table is
    below NEGLIGIBLE_TERM times max|H| (= 1 for the scaled target)."""
    modes = len(poles) // 2
    basis = _modal_basis(w, w_ref * np.exp(poles[:modes]), np.exp(poles[modes:]))
    return coefficients * np.abs(basis).max(axis=0) < NEGLIGIBLE_TERM


def _pole_box(f: np.ndarray, target: np.ndarray, modes: int,
              residual_mode: bool) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """(starts, lower, upper) of the pole parameters (log(f_r / f_max), log zeta_r): the
    ``modes`` peak-picked table modes, then the residual mode above the table (one start
    per RESIDUAL_MODE_STARTS)."""
    f0, zeta0 = _peak_picked(f, target, modes)
    lower_hz, upper_hz = np.full(modes, 0.5 * f[f > 0][0] / f[-1]), np.full(modes, 1.5)
    starts_hz = [f0]
    if residual_mode:
        starts_hz = [np.r_[f0, factor * f[-1]] for factor in RESIDUAL_MODE_STARTS]
        zeta0 = np.r_[zeta0, min(np.mean(zeta0), 0.5 * RESIDUAL_MODE_DAMPING_MAX)]
        lower_hz = np.r_[lower_hz, RESIDUAL_MODE_RANGE[0]]
        upper_hz = np.r_[upper_hz, RESIDUAL_MODE_RANGE[1]]
    lower = np.log(np.r_[lower_hz, np.full(len(zeta0), DAMPING_BOUNDS[0])])
    upper = np.log(np.r_[upper_hz, np.full(modes, DAMPING_BOUNDS[1]),
                         np.full(len(zeta0) - modes, RESIDUAL_MODE_DAMPING_MAX)])
    starts = [np.clip(np.r_[np.log(hz / f[-1]), np.log(zeta0)], lower + 1e-9, upper - 1e-9)
              for hz in starts_hz]
    return starts, lower, upper


def fit_modal(frequency_hz: ArrayLike, dynamic_stiffness: ArrayLike, modes: int,
              static_stiffness: float | None = None, *,
              residual_mode: bool = True) -> ModalFit:
    """Fit ``modes`` proportionally damped modes plus a residual to a K_D table.

    See the module docstring for the model, the method (variable projection from
    peak-picked poles, every residue >= 0 and R >= 0 enforced), why the residual is a mode
    above the table plus a constant flexibility, and the limits.

    Parameters
    ----------
    frequency_hz
        Table frequencies, Hz, >= 0, strictly increasing.
    dynamic_stiffness
        Complex K_D (N/m) at those frequencies, finite and non-zero.
    modes
        Number of modes in the table: each must show as a peak of |1/K_D| inside it.
    static_stiffness
        K_D(0), N/m, if known (tests give none near 0 Hz): matched as an extra equation
        H(0) = 1/static_stiffness weighted STATIC_WEIGHT^2 = 10^4 times the whole table.
    residual_mode
        True (default): the residual is a fitted mode between 1 and 10 times the table's
        top frequency plus a constant flexibility R. False: R alone (the classical upper
        residual; right only when every mode above the table is far above it).

    Returns
    -------
    ModalFit
        Table modes sorted by frequency, the residual mode, R; check ``relative_error``.

    Raises
    ------
    ProblemError
        A bad table, too few lines or peaks for ``modes``, static_stiffness <= 0.
    ValueError
        ``modes`` not an integer >= 1.

    Examples
    --------
    One mode (m = 2 kg, k = 8e5 N/m, zeta = 0.02) and R = 1e-7 m/N, fitted back:

    >>> f = np.linspace(10.0, 200.0, 400); w = 2 * np.pi * f
    >>> h = 0.5 / (4e5 - w**2 + 2j * 0.02 * np.sqrt(4e5) * w) + 1e-7
    >>> fit = fit_modal(f, 1 / h, modes=1)
    >>> fit.natural_hz.round(3).tolist(), fit.damping_ratio.round(4).tolist()
    ([100.658], [0.02])
    >>> fit.relative_error.max < 1e-8
    True
    >>> fit.residual_mode.residue    # no mode above the table: R alone, the residual mode unused
    0.0
    """
    f, target = _table(frequency_hz, dynamic_stiffness, modes, residual_mode)
    static = _static_flexibility(static_stiffness)
    key = (f.tobytes(), target.tobytes(), modes, static, residual_mode)
    if key not in _FITS:
        if len(_FITS) >= FIT_CACHE_SIZE:
            del _FITS[next(iter(_FITS))]  # the oldest
        _FITS[key] = _fitted(f, target, modes, static, residual_mode)
    return _FITS[key]


FIT_CACHE_SIZE = 64
"""Fits kept per process (:func:`fit_modal` is a pure function of its table and options):
a problem loaded again, by an exploration's workers, a repeated check or a report, reuses
its supports' fits instead of repeating the least-squares searches (~0.5 s per table)."""
_FITS: dict = {}


def _fitted(f: np.ndarray, target: np.ndarray, modes: int, static: float | None,
            residual_mode: bool) -> ModalFit:
    """:func:`fit_modal` on a checked table; its arrays read-only (the fit is shared)."""
    starts, lower, upper = _pole_box(f, target, modes, residual_mode)
    scale = float(np.max(np.abs(target)))
    w, w_ref = TWO_PI * f, TWO_PI * float(f[-1])
    unit_static = None if static is None else static / scale
    solution = min((least_squares(
        lambda p: _projected(p, w, target / scale, w_ref, unit_static)[1], start,
        bounds=(lower, upper), xtol=1e-12, ftol=1e-12, gtol=1e-12,
        max_nfev=200 * (len(start) + 1)) for start in starts), key=lambda result: result.cost)
    coefficients = _projected(solution.x, w, target / scale, w_ref, unit_static)[0]
    negligible = _negligible_terms(solution.x, w, w_ref, coefficients)
    if np.any(negligible & (coefficients > 0)):
        coefficients = _projected(solution.x, w, target / scale, w_ref, unit_static,
                                  ~negligible)[0]
    coefficients = coefficients * scale
    n = len(lower) // 2
    natural_hz, damping_ratio = f[-1] * np.exp(solution.x[:n]), np.exp(solution.x[n:])
    extra = ResidualMode(float(natural_hz[-1]), float(damping_ratio[-1]),
                         float(coefficients[n - 1])) if residual_mode else None
    order = np.argsort(natural_hz[:modes])
    fit = ModalFit(natural_hz[order], damping_ratio[order], coefficients[order],
                   float(coefficients[n]), RelativeError(0.0, 0.0), extra)
    error = np.abs(fit.receptance(f) - target) / scale
    for array in (fit.natural_hz, fit.damping_ratio, fit.residue):
        array.setflags(write=False)
    return replace(fit, relative_error=RelativeError(float(error.max()),
                                                     float(np.sqrt(np.mean(error**2)))))


def _static_flexibility(static_stiffness: float | None) -> float | None:
    if static_stiffness is None:
        return None
    if not (math.isfinite(static_stiffness) and static_stiffness > 0):
        raise ProblemError(f"must be finite and > 0 N/m, got {static_stiffness}",
                           field="static_stiffness")
    return 1.0 / static_stiffness


# --------------------------------------------------------------------------- realisation

@dataclass(frozen=True, eq=False)
class RealisedSupport:
    """A support as an ordinary structure; dof 0 is the bearing (attachment) dof."""

    mass: np.ndarray
    """M, kg: diagonal, >= 0."""
    stiffness: np.ndarray
    """K, N/m: symmetric positive definite, tridiagonal (a chain of springs)."""
    damping: np.ndarray
    """C, N s/m: symmetric positive semi-definite."""
    massless_dofs: tuple[int, ...]
    """Dofs with zero mass: (0,) when there is a residual spring, else ()."""

    bearing_dof = 0

    def dynamic_stiffness(self, frequency_hz: ArrayLike) -> np.ndarray:
        """K_D at the bearing dof, 1 / [(K + i w C - w^2 M)^-1]_00, N/m."""
        return from_structure(self.mass, self.stiffness, self.damping, 0, frequency_hz)


def dynamic_stiffness_error(support: RealisedSupport, table,
                            range_hz: tuple[float, float] | None = None) -> RelativeError:
    """|K_D,realised - K_D| / |K_D| of a realised support against the table it was fitted
    to (a :class:`~optirotor.supports.tables.DynamicStiffnessTable`), at the table's lines
    inside ``range_hz`` (default: all; at the range's ends, interpolated, when no line lies
    inside it): largest and root-mean-square.

    The fit minimises the receptance's misfit relative to its largest value, which favours
    the resonances: where |K_D| is large (near an antiresonance of H) the relative error of
    K_D can be much larger than ``ModalFit.relative_error``. A critical speed moves by at
    most half the relative error of the support stiffness it strains (w^2 is linear in the
    stiffness, weighted by the share of the mode's strain energy in the support), so this
    is the measure a separation margin is judged against.

    Examples
    --------
    >>> from optirotor.supports.tables import DynamicStiffnessTable
    >>> fit = ModalFit(np.array([10.0]), np.array([0.01]), np.array([0.5]), 0.0,
    ...                RelativeError(0.0, 0.0))
    >>> f = np.linspace(0.0, 30.0, 31)
    >>> table = DynamicStiffnessTable("t.csv", f, 1.02 * fit.dynamic_stiffness(f))
    >>> error = dynamic_stiffness_error(realise(fit), table, (5.0, 20.0))
    >>> round(error.max, 6), round(error.rms, 6)
    (0.019608, 0.019608)
    """
    f = np.asarray(table.frequency_hz, dtype=float)
    measured = np.asarray(table.dynamic_stiffness, dtype=complex)
    if range_hz is not None:
        inside = (f >= range_hz[0]) & (f <= range_hz[1])
        if np.any(inside):
            f, measured = f[inside], measured[inside]
        else:
            f = np.array([float(range_hz[0]), float(range_hz[1])])
            measured = np.asarray(table(f), dtype=complex)
    error = np.abs(support.dynamic_stiffness(f) - measured) / np.abs(measured)
    return RelativeError(float(error.max()), float(np.sqrt(np.mean(error**2))))


def _krylov_basis(b: np.ndarray, eigenvalues: np.ndarray) -> np.ndarray:
    """Orthonormal Q with Q[:, 0] = b/|b| and Q^T diag(eigenvalues) Q tridiagonal (Lanczos,
    fully re-orthogonalised)."""
    n = len(b)
    q = np.zeros((n, n))
    q[:, 0] = b / np.linalg.norm(b)
    for j in range(1, n):
        v = eigenvalues * q[:, j - 1]
        for _ in range(2):
            v -= q[:, :j] @ (q[:, :j].T @ v)
        size = np.linalg.norm(v)
        if size <= 1e-10 * np.max(eigenvalues):
            raise NumericalError("two fitted modes share one natural frequency (to rounding); "
                                 "the chain realisation needs distinct ones: refit with "
                                 "fewer modes")
        q[:, j] = v / size
    return q


def _modal_chain(a: np.ndarray, wr: np.ndarray,
                 zeta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, K, C) of a grounded spring-mass chain whose dof 0 has the receptance
    sum a_r / (w_r^2 - w^2 + 2 i zeta_r w_r w)."""
    b = np.sqrt(a)
    q = _krylov_basis(b, wr**2)
    t = np.triu(np.tril(q.T @ (wr[:, None] ** 2 * q), 1), -1)
    signs = np.ones(len(a))
    for j in range(1, len(a)):                       # make every coupling negative
        signs[j] = -signs[j - 1] * np.sign(t[j - 1, j])
    q, t = q * signs, t * np.outer(signs, signs)
    u = np.linalg.solve(t, np.ones(len(a)))          # t is an M-matrix: u > 0
    if np.any(u <= 0):
        raise NumericalError("the chain realisation lost positivity to rounding; refit with "
                             "fewer or better separated modes")
    s = np.linalg.norm(b) * u[0] / u                 # coordinates x_j = s_j z_j, x_0 = b^T q
    damping = q.T @ ((2.0 * zeta * wr)[:, None] * q)
    scale = np.outer(s, s)
    return np.diag(1.0 / s**2), t / scale, damping / scale


def realise(fit: ModalFit) -> RealisedSupport:
    """Mass-spring-damper structure whose bearing dof 0 has the fitted K_D exactly.

    Structure built (modes with a_r = 0 are dropped; n = the modes kept, the residual mode
    among them):

    * a chain of n masses (dofs 1..n; dofs 0..n-1 when R = 0), each joined to its
      neighbours and to ground by positive springs: K is tridiagonal with negative
      off-diagonal terms and positive row sums (the springs to ground), M is diagonal
      and positive. Its first mass, 1 / (sum a_r + a_u), is the modes' high-frequency mass
      seen at the bearing: with the residual mode fitted, the bearing housing's own mass.
      It is the Lanczos (Cauer-ladder) form of the fitted modes: the chain's undamped
      modes are w_r with driving-point modal constants a_r.
    * C = M Phi diag(2 zeta_r w_r) Phi^T M with the chain's mass-normalised modes Phi
      (the fitted modal damping): symmetric positive semi-definite, generally full.
    * if R > 0, the bearing dof 0 is massless and undamped, joined to the chain's first
      mass by a spring 1/R in series (the residual flexibility).

    So 1 / [(K + i w C - w^2 M)^-1]_00 = 1 / (sum_r a_r / (w_r^2 - w^2 + 2 i zeta_r w_r w)
    + R) = ``fit.dynamic_stiffness``, the sum over the table's modes and the residual mode.
    Positive masses, springs and a PSD damping matrix: the realised support is passive.
    For use as extra dofs of a rotor model, dof 0 is where the bearing attaches and every
    other dof is internal; ``massless_dofs`` lists the zero-mass dofs, which must be
    condensed (they have stiffness, so that is exact).

    Raises
    ------
    ValueError
        If the fit has no flexibility at all (every a_r = 0 and R = 0: a rigid support).
    NumericalError
        If two kept modes have the same natural frequency.

    Examples
    --------
    >>> fit = ModalFit(np.array([10.0, 30.0]), np.array([0.01, 0.02]), np.array([0.5, 0.2]),
    ...                1e-6, RelativeError(0.0, 0.0))
    >>> support = realise(fit)
    >>> support.mass.shape, support.massless_dofs
    ((3, 3), (0,))
    >>> f = [0.0, 12.0, 25.0]
    >>> bool(np.allclose(support.dynamic_stiffness(f), fit.dynamic_stiffness(f), rtol=1e-10))
    True
    """
    natural_hz, damping_ratio, residue = fit.all_modes
    keep = residue > 0
    a, zeta = residue[keep], damping_ratio[keep]
    wr, flexibility = TWO_PI * natural_hz[keep], fit.residual_flexibility
    if a.size == 0 and flexibility <= 0:
        raise ValueError("the fit has no flexibility (every residue and the residual "
                         "flexibility are 0): a rigid support has no structure to realise")
    if a.size == 0:
        return RealisedSupport(np.zeros((1, 1)), np.full((1, 1), 1.0 / flexibility),
                               np.zeros((1, 1)), (0,))
    mass, stiffness, damping = _modal_chain(a, wr, zeta)
    if flexibility <= 0:
        return RealisedSupport(mass, stiffness, damping, ())
    spring = 1.0 / flexibility
    n = len(a) + 1
    full = [np.zeros((n, n)) for _ in range(3)]
    for matrix, chain in zip(full, (mass, stiffness, damping), strict=True):
        matrix[1:, 1:] = chain
    full[1][:2, :2] += spring * np.array([[1.0, -1.0], [-1.0, 1.0]])
    return RealisedSupport(full[0], full[1], full[2], (0,))
