"""Support dynamic stiffness K_D(w) = F(w) / X(w) at the bearing dof, from data or a structure.

A bearing support (casing, frame, housing) pushes back on the bearing with a complex,
frequency-dependent dynamic stiffness. This module gets K_D three ways:

* from a measured or computed frequency response in another quantity
  (:func:`dynamic_stiffness_from` and the small converters below);
* from an impact (hammer) test: force and acceleration records of several hits
  (:func:`from_hammer_test`);
* from a lumped or finite-element model of the support (:func:`from_structure`).

Conventions: SI units (N, m, kg, s); a name ending ``_hz`` is a frequency in Hz and
w = 2 pi f is in rad/s; time dependence exp(i w t), so a damper c adds +i w c to K_D.
With the receptance H = X/F,

===============  ===============  ==================
quantity         definition       dynamic stiffness
===============  ===============  ==================
receptance       H = X/F          K_D = 1 / H
mobility         V/F = i w H      K_D = i w / (V/F)
accelerance      A/F = -w^2 H     K_D = -w^2 / (A/F)
===============  ===============  ==================

Mobility and accelerance say nothing about K_D at w = 0 (both vanish there for any finite
stiffness): the conversion returns NaN at 0 Hz rather than guess.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import eigh
from scipy.signal import get_window

from optirotor.spec.errors import NumericalError, ProblemError

TWO_PI = 2.0 * math.pi
QUANTITIES = ("dynamic_stiffness", "receptance", "accelerance", "mobility")
"""Frequency-response quantities :func:`dynamic_stiffness_from` understands."""
WINDOWS = ("rectangular", "hann", "force-exponential")
"""Windows :func:`from_hammer_test` applies to the records."""


# --------------------------------------------------------------------------- conversions

def _frequency_table(frequency_hz: ArrayLike, field: str = "frequency_hz") -> np.ndarray:
    """``frequency_hz`` as a float array, refused unless finite and >= 0."""
    f = np.asarray(frequency_hz, dtype=float)
    if not np.all(np.isfinite(f)):
        raise ProblemError("must be finite (no NaN or infinity)", field=field)
    if np.any(f < 0):
        raise ProblemError(f"must be >= 0 Hz, got {float(f.min()):g}", field=field)
    return f


def _paired_values(frequency_hz: ArrayLike, values: ArrayLike, field: str,
                   nonzero: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(w in rad/s, complex values), refused unless same shape, finite (and non-zero)."""
    f = _frequency_table(frequency_hz)
    v = _nonzero_values(values, field) if nonzero else _finite_values(values, field)
    if f.shape != v.shape:
        raise ProblemError(f"has shape {v.shape} but frequency_hz has shape {f.shape}; "
                           "give one value per frequency", field=field)
    return TWO_PI * f, v


def _finite_values(values: ArrayLike, field: str) -> np.ndarray:
    """``values`` as a complex array, refused unless finite."""
    v = np.asarray(values, dtype=complex)
    if not np.all(np.isfinite(v)):
        bad = int(np.flatnonzero(~np.isfinite(v.ravel()))[0])
        raise ProblemError(f"value {bad} is NaN or infinite; every value must be finite",
                           field=field)
    return v


def _nonzero_values(values: ArrayLike, field: str) -> np.ndarray:
    """``values`` as a complex array, refused unless finite and non-zero."""
    v = _finite_values(values, field)
    if np.any(v == 0):
        bad = int(np.flatnonzero(v.ravel() == 0)[0])
        raise ProblemError(f"value {bad} is 0, which makes the support rigid or free "
                           "there (infinite K_D or receptance); values must be non-zero",
                           field=field)
    return v


def _zero_frequency_is_nan(w: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``values`` with NaN wherever w = 0 (mobility and accelerance carry no K_D there)."""
    return np.where(w == 0, complex(np.nan, np.nan), values)


def receptance_to_dynamic_stiffness(receptance: ArrayLike) -> np.ndarray:
    """K_D = 1 / H from the receptance H = X/F (m/N).

    Examples
    --------
    >>> receptance_to_dynamic_stiffness([1e-6, 1e-6j]).tolist()
    [(1000000+0j), -1000000j]
    """
    return 1.0 / _nonzero_values(receptance, "receptance")


def dynamic_stiffness_to_receptance(dynamic_stiffness: ArrayLike) -> np.ndarray:
    """H = 1 / K_D, the receptance X/F (m/N), from the dynamic stiffness (N/m).

    Examples
    --------
    >>> dynamic_stiffness_to_receptance([2e6]).tolist()
    [(5e-07+0j)]
    """
    return 1.0 / _nonzero_values(dynamic_stiffness, "dynamic_stiffness")


def mobility_to_dynamic_stiffness(frequency_hz: ArrayLike, mobility: ArrayLike) -> np.ndarray:
    """K_D = i w / (V/F) from the mobility V/F (m/(N s)); NaN at 0 Hz.

    Examples
    --------
    >>> k = mobility_to_dynamic_stiffness([0.0, 1.0], [1.0, 1j * 2 * np.pi * 1e-6])
    >>> bool(np.isnan(k[0])), bool(np.isclose(k[1], 1e6))
    (True, True)
    """
    w, v = _paired_values(frequency_hz, mobility, "mobility")
    return _zero_frequency_is_nan(w, 1j * w / v)


def dynamic_stiffness_to_mobility(frequency_hz: ArrayLike,
                                  dynamic_stiffness: ArrayLike) -> np.ndarray:
    """V/F = i w / K_D, the mobility (m/(N s)), from the dynamic stiffness (N/m).

    Examples
    --------
    >>> bool(np.isclose(dynamic_stiffness_to_mobility([1.0], [1e6])[0], 2j * np.pi * 1e-6))
    True
    """
    w, k = _paired_values(frequency_hz, dynamic_stiffness, "dynamic_stiffness")
    return 1j * w / k


def accelerance_to_dynamic_stiffness(frequency_hz: ArrayLike,
                                     accelerance: ArrayLike) -> np.ndarray:
    """K_D = -w^2 / (A/F) from the accelerance A/F (1/kg); NaN at 0 Hz.

    Examples
    --------
    >>> k = accelerance_to_dynamic_stiffness([1.0], [-(2 * np.pi) ** 2 * 1e-6])
    >>> bool(np.isclose(k[0], 1e6))
    True
    """
    w, a = _paired_values(frequency_hz, accelerance, "accelerance")
    return _zero_frequency_is_nan(w, -w**2 / a)


def dynamic_stiffness_to_accelerance(frequency_hz: ArrayLike,
                                     dynamic_stiffness: ArrayLike) -> np.ndarray:
    """A/F = -w^2 / K_D, the accelerance (1/kg), from the dynamic stiffness (N/m).

    Examples
    --------
    >>> a = dynamic_stiffness_to_accelerance([0.0, 1.0], [1e6, 1e6])
    >>> bool(a[0] == 0), bool(np.isclose(a[1], -(2 * np.pi) ** 2 * 1e-6))
    (True, True)
    """
    w, k = _paired_values(frequency_hz, dynamic_stiffness, "dynamic_stiffness")
    return -w**2 / k


def _identity(frequency_hz: ArrayLike, dynamic_stiffness: ArrayLike) -> np.ndarray:
    return _paired_values(frequency_hz, dynamic_stiffness, "dynamic_stiffness", False)[1]


def _from_receptance(frequency_hz: ArrayLike, receptance: ArrayLike) -> np.ndarray:
    return receptance_to_dynamic_stiffness(_paired_values(frequency_hz, receptance,
                                                          "receptance")[1])


def _to_receptance(frequency_hz: ArrayLike, dynamic_stiffness: ArrayLike) -> np.ndarray:
    return dynamic_stiffness_to_receptance(_paired_values(frequency_hz, dynamic_stiffness,
                                                          "dynamic_stiffness")[1])


_TO_DYNAMIC_STIFFNESS: dict[str, Callable[[ArrayLike, ArrayLike], np.ndarray]] = {
    "dynamic_stiffness": _identity, "receptance": _from_receptance,
    "accelerance": accelerance_to_dynamic_stiffness, "mobility": mobility_to_dynamic_stiffness}
_FROM_DYNAMIC_STIFFNESS: dict[str, Callable[[ArrayLike, ArrayLike], np.ndarray]] = {
    "dynamic_stiffness": _identity, "receptance": _to_receptance,
    "accelerance": dynamic_stiffness_to_accelerance, "mobility": dynamic_stiffness_to_mobility}


def _known_quantity(quantity: str) -> None:
    if quantity not in QUANTITIES:
        raise ProblemError(f"unknown quantity {quantity!r}; valid: {', '.join(QUANTITIES)}",
                           field="quantity")


def dynamic_stiffness_from(quantity: str, frequency_hz: ArrayLike,
                           values: ArrayLike) -> np.ndarray:
    """K_D (N/m, complex) from ``values`` of ``quantity`` at ``frequency_hz``.

    Parameters
    ----------
    quantity
        One of :data:`QUANTITIES`: ``dynamic_stiffness`` (N/m), ``receptance`` X/F (m/N),
        ``accelerance`` A/F (1/kg) or ``mobility`` V/F (m/(N s)).
    frequency_hz
        Frequencies, Hz, >= 0, one per value (same shape as ``values``).
    values
        Complex frequency-response values, finite and non-zero.

    Returns
    -------
    numpy.ndarray
        Complex K_D, same shape; NaN at 0 Hz for ``accelerance`` and ``mobility``, which
        carry no stiffness information there.

    Raises
    ------
    ProblemError
        For an unknown quantity (naming the valid ones), mismatched shapes, negative or
        non-finite frequencies, non-finite or zero values.

    Examples
    --------
    >>> f = np.array([5.0, 50.0]); k = np.array([1e6 + 1e4j, 2e6 + 3e4j])
    >>> w = 2 * np.pi * f
    >>> bool(np.allclose(dynamic_stiffness_from("mobility", f, 1j * w / k), k))
    True
    """
    _known_quantity(quantity)
    return _TO_DYNAMIC_STIFFNESS[quantity](frequency_hz, values)


def dynamic_stiffness_to(quantity: str, frequency_hz: ArrayLike,
                         dynamic_stiffness: ArrayLike) -> np.ndarray:
    """The inverse of :func:`dynamic_stiffness_from`: ``quantity`` from K_D (N/m).

    Examples
    --------
    >>> dynamic_stiffness_to("receptance", [10.0], [4e6]).tolist()
    [(2.5e-07+0j)]
    """
    _known_quantity(quantity)
    return _FROM_DYNAMIC_STIFFNESS[quantity](frequency_hz, dynamic_stiffness)


# --------------------------------------------------------------------------- hammer test

@dataclass(frozen=True, eq=False)
class HammerTestFRF:
    """Frequency response of a support estimated from an impact test (H1 estimator)."""

    frequency_hz: np.ndarray
    """Spectral lines, Hz: 0, fs/n, ..., fs/2 for records of n samples."""
    accelerance: np.ndarray
    """H1 = G_fa / G_ff, complex, (m/s^2)/N; NaN where the force has no spectral content."""
    coherence: np.ndarray
    """gamma^2 = |G_fa|^2 / (G_ff G_aa) in [0, 1]; identically 1 for a single average."""
    dynamic_stiffness: np.ndarray
    """K_D = -w^2 / H1, complex, N/m; NaN at 0 Hz, where an impact test carries no
    stiffness information (an accelerometer does not see the static deflection): join a
    static stiffness from elsewhere below the lowest trustworthy line."""
    averages: int
    """Number of spectra averaged (hits x segments per hit)."""
    added_decay_rate: float
    """sigma, 1/s, added to every pole by an exponential window (0 otherwise): a mode
    estimated with damping ratio zeta_est has zeta = zeta_est - sigma / w_r."""


def _hammer_records(force: ArrayLike, acceleration: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Force and acceleration as (hits, samples) float arrays, validated."""
    records = []
    for name, data in (("force", force), ("acceleration", acceleration)):
        x = np.asarray(data)
        if np.iscomplexobj(x):
            raise ProblemError("must be real time records, got complex values", field=name)
        x = np.atleast_2d(np.asarray(x, dtype=float))
        if x.ndim != 2:
            raise ProblemError(f"must have shape (hits, samples) or (samples,), got {x.shape}",
                               field=name)
        if not np.all(np.isfinite(x)):
            hit, sample = np.argwhere(~np.isfinite(x))[0]
            raise ProblemError(f"hit {hit}, sample {sample} is NaN or infinite; every "
                               "sample must be finite", field=name)
        records.append(x)
    f, a = records
    if f.shape != a.shape:
        raise ProblemError(f"shape {a.shape} differs from the force's {f.shape}; each hit "
                           "needs a force and an acceleration record of equal length",
                           field="acceleration")
    if f.shape[1] < 2:
        raise ProblemError(f"records have {f.shape[1]} sample(s); at least 2 are needed",
                           field="force")
    silent = np.flatnonzero(~np.any(f != 0, axis=1))
    if silent.size:
        raise ProblemError(f"hit {int(silent[0])} has an all-zero force record (no impact)",
                           field="force")
    return f, a


def _windows(window: str, n: int, fs: float, force_window_s: float | None,
             exponential_end: float) -> tuple[np.ndarray, np.ndarray, float]:
    """(force window, response window, added decay rate 1/s) for records of n samples."""
    if window == "rectangular":
        return np.ones(n), np.ones(n), 0.0
    if window == "hann":
        hann = get_window("hann", n)
        return hann, hann, 0.0
    if not 0 < exponential_end < 1:
        raise ValueError(f"exponential_end must be in (0, 1), got {exponential_end}")
    t = np.arange(n) / fs
    decay = -math.log(exponential_end) / t[-1]
    exponential = np.exp(-decay * t)
    cut = 0.1 * t[-1] if force_window_s is None else force_window_s
    if not cut > 0:
        raise ValueError(f"force_window_s must be > 0 s, got {force_window_s}")
    return exponential * (t <= cut), exponential, decay


def _segments(x: np.ndarray, length: int) -> np.ndarray:
    """(hits, segments, length) views of x with 50 % overlap (one segment if length = n)."""
    step = max(length // 2, 1) if length < x.shape[1] else length
    return np.lib.stride_tricks.sliding_window_view(x, length, axis=1)[:, ::step, :]


def _check_hammer_arguments(n: int, fs: float, segment_length: int | None, window: str,
                            force_window_s: float | None) -> int:
    """The record length used per spectrum; refuses bad fs, window, segment_length."""
    if not (math.isfinite(fs) and fs > 0):
        raise ProblemError(f"must be a finite sample rate > 0 Hz, got {fs}", field="fs")
    if window not in WINDOWS:
        raise ValueError(f"unknown window {window!r}; valid: {', '.join(WINDOWS)}")
    if force_window_s is not None and window != "force-exponential":
        raise ValueError("force_window_s applies only to window='force-exponential'")
    if segment_length is None:
        return n
    if window == "force-exponential":
        raise ValueError("window 'force-exponential' needs one record per hit "
                         "(segment_length=None); use 'hann' or 'rectangular' with segments")
    if int(segment_length) != segment_length or not 2 <= segment_length <= n:
        raise ValueError(f"segment_length must be an integer in [2, {n}] (the record "
                         f"length), got {segment_length}")
    return int(segment_length)


def from_hammer_test(force: ArrayLike, acceleration: ArrayLike, fs: float,
                     segment_length: int | None = None, window: str = "rectangular", *,
                     force_window_s: float | None = None,
                     exponential_end: float = 0.01) -> HammerTestFRF:
    """Accelerance, coherence and K_D of a support from hammer-test records (H1 estimator).

    Each hit's force (N) and acceleration (m/s^2) records are Fourier transformed, the
    auto- and cross-spectra G_ff, G_aa, G_fa are averaged over hits (and segments), and
    H1 = G_fa / G_ff, gamma^2 = |G_fa|^2 / (G_ff G_aa). H1 is unbiased by noise on the
    response; noise on the force biases it low. Where the response sinks into the noise
    (antiresonances, above the hammer's bandwidth) the coherence drops: trust lines with
    gamma^2 close to 1 only.

    Parameters
    ----------
    force, acceleration
        Records of shape (hits, samples), or (samples,) for a single hit, sampled at
        ``fs``; the impact should lie near the start of each record.
    fs
        Sample rate, Hz.
    segment_length
        None (default): each hit is one record, the impact-test practice. An integer:
        cut every hit into segments of this many samples with 50 % overlap (Welch), for
        long records of random or burst excitation.
    window
        ``"rectangular"`` (default; right when the response has died out within the
        record), ``"hann"`` (for segments; it would zero an impact at t = 0), or
        ``"force-exponential"``: both channels times exp(-sigma t), decaying to
        ``exponential_end`` at the record end, and the force also set to zero after
        ``force_window_s`` (default 10 % of the record), which removes force-channel
        noise. The exponential adds sigma to every pole's decay rate; see
        :attr:`HammerTestFRF.added_decay_rate`.

    Returns
    -------
    HammerTestFRF

    Raises
    ------
    ProblemError
        Mismatched shapes, fewer than 2 samples, an all-zero force record, non-finite
        data, fs <= 0, or an impact after the force window.
    ValueError
        Unknown window, bad ``segment_length``/``force_window_s``/``exponential_end``.

    Examples
    --------
    A unit impulse into a 1 kg rigid mass: the accelerance is 1/m at every line.

    >>> force = np.zeros(8); force[0] = 1.0
    >>> result = from_hammer_test(force, force / 1.0, fs=100.0)
    >>> result.accelerance.real.round(12).tolist(), result.averages
    ([1.0, 1.0, 1.0, 1.0, 1.0], 1)
    """
    f, a = _hammer_records(force, acceleration)
    n = _check_hammer_arguments(f.shape[1], fs, segment_length, window, force_window_s)
    w_force, w_response, decay = _windows(window, n, fs, force_window_s, exponential_end)
    if window == "force-exponential":
        _check_impacts_inside(f, w_force, fs)
    spectra_f = np.fft.rfft(_segments(f, n) * w_force, axis=-1).reshape(-1, n // 2 + 1)
    spectra_a = np.fft.rfft(_segments(a, n) * w_response, axis=-1).reshape(-1, n // 2 + 1)
    g_ff = np.mean(np.abs(spectra_f) ** 2, axis=0)
    g_aa = np.mean(np.abs(spectra_a) ** 2, axis=0)
    g_fa = np.mean(np.conj(spectra_f) * spectra_a, axis=0)
    frequency_hz = np.fft.rfftfreq(n, 1.0 / fs)
    w = TWO_PI * frequency_hz
    with np.errstate(divide="ignore", invalid="ignore"):
        h1 = np.where(g_ff > 0, g_fa / g_ff, np.nan)
        coherence = np.minimum(np.abs(g_fa) ** 2 / (g_ff * g_aa), 1.0)
        stiffness = _zero_frequency_is_nan(w, -w**2 / h1)
    return HammerTestFRF(frequency_hz, h1, coherence, stiffness, len(spectra_f), decay)


def _check_impacts_inside(force: np.ndarray, force_window: np.ndarray, fs: float) -> None:
    """Refuse a hit whose force peak lies where the force window is zero."""
    peaks = np.argmax(np.abs(force), axis=1)
    outside = np.flatnonzero(force_window[peaks] == 0)
    if outside.size:
        hit = int(outside[0])
        raise ProblemError(f"hit {hit} peaks at {peaks[hit] / fs:g} s, after the force "
                           f"window ends ({np.flatnonzero(force_window)[-1] / fs:g} s); "
                           "lengthen force_window_s or trigger earlier", field="force")


# --------------------------------------------------------------------------- structures

def _structure_matrices(M: ArrayLike, K: ArrayLike,
                        C: ArrayLike | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M, K, C as real square float arrays of one size (C = 0 when None)."""
    named = {"M": M, "K": K, "C": np.zeros_like(np.asarray(K, dtype=float)) if C is None else C}
    out = {}
    for name, matrix in named.items():
        x = np.asarray(matrix)
        if np.iscomplexobj(x):
            raise ProblemError("must be real; give hysteretic damping as loss_factor",
                               field=name)
        x = np.asarray(x, dtype=float)
        if x.ndim != 2 or x.shape[0] != x.shape[1] or x.shape[0] == 0:
            raise ProblemError(f"must be a non-empty square matrix, got shape {x.shape}",
                               field=name)
        if not np.all(np.isfinite(x)):
            raise ProblemError("must be finite (no NaN or infinity)", field=name)
        out[name] = x
    if not out["M"].shape == out["K"].shape == out["C"].shape:
        raise ProblemError(f"M, K, C must have one shape, got {out['M'].shape}, "
                           f"{out['K'].shape}, {out['C'].shape}", field="M")
    return out["M"], out["K"], out["C"]


def modal_damping_matrix(M: np.ndarray, K: np.ndarray,
                         damping_ratio: float | Sequence[float]) -> np.ndarray:
    """C = M Phi diag(2 zeta_r w_r) Phi^T M from the undamped, mass-normalised modes Phi.

    Every undamped mode r (w_r^2 the eigenvalues of K Phi = M Phi diag(w_r^2)) then gets
    the damping ratio zeta_r; modes with w_r = 0 (rigid-body) get none. ``damping_ratio``
    is one value for all modes or one per mode, lowest mode first.

    Raises
    ------
    ProblemError
        Unless M is symmetric positive definite and K symmetric (a massless dof has no
        undamped modes: use ``loss_factor`` or an explicit C), or ratios are negative.

    Examples
    --------
    One mass m = 2 kg on k = 8 N/m (w = 2 rad/s): c = 2 zeta w m = 0.4 N s/m.

    >>> modal_damping_matrix(np.eye(1) * 2.0, np.eye(1) * 8.0, 0.05).round(12).tolist()
    [[0.4]]
    """
    n = len(M)
    zeta = np.asarray(damping_ratio, dtype=float)
    if zeta.shape not in ((), (n,)) or not np.all(np.isfinite(zeta)) or np.any(zeta < 0):
        raise ProblemError(f"must be one finite ratio >= 0 or {n} of them (one per mode), "
                           f"got {damping_ratio!r}", field="modal_damping")
    for name, x in (("M", M), ("K", K)):
        if not np.allclose(x, x.T, rtol=1e-12, atol=0.0):
            raise ProblemError("must be symmetric for modal_damping", field=name)
    try:
        values, phi = eigh(K, M)
    except np.linalg.LinAlgError:
        raise ProblemError("modal_damping needs a positive definite M (every dof with mass); "
                           "use loss_factor or C for structures with massless dofs",
                           field="M") from None
    w = np.sqrt(np.clip(values, 0.0, None))
    mp = M @ phi
    return (mp * (2.0 * zeta * w)) @ mp.T


def from_structure(M: ArrayLike, K: ArrayLike, C: ArrayLike | None, dof: int,
                   frequency_hz: ArrayLike, *, loss_factor: float = 0.0,
                   modal_damping: float | Sequence[float] | None = None) -> np.ndarray:
    """K_D at ``dof`` of a lumped or finite-element support structure.

    K_D(w) = 1 / [(K_c + i w C_t - w^2 M)^-1]_{dof,dof}, computed as the exact condensation
    of the other dofs (Schur complement Z_dd - Z_do Z_oo^-1 Z_od), which stays finite at
    resonances of the whole structure (there K_D = 0 undamped).

    Damping, all additive: ``C`` (viscous, may be None); ``loss_factor`` eta, hysteretic,
    K_c = K (1 + i eta) at every frequency; ``modal_damping`` zeta (one or one per mode),
    C_t = C + :func:`modal_damping_matrix` (M, K, zeta), built from the undamped modes of
    M and K (not of K (1 + i eta)).

    Parameters
    ----------
    M, K, C
        Real square mass (kg), stiffness (N/m) and damping (N s/m) matrices of one size.
    dof
        Index of the bearing (attachment) dof, 0 <= dof < len(M).
    frequency_hz
        Frequencies, Hz, >= 0.

    Returns
    -------
    numpy.ndarray
        Complex K_D, N/m, one per frequency (1-D).

    Raises
    ------
    ProblemError
        Bad matrices, frequencies or damping values.
    ValueError
        ``dof`` out of range.
    NumericalError
        At a frequency where the structure with ``dof`` held fixed is undamped-resonant
        (K_D infinite there).

    Examples
    --------
    One mass on a spring and damper to ground: K_D = k - m w^2 + i w c.

    >>> k = from_structure([[1.0]], [[100.0]], [[2.0]], 0, [0.0, 1.0])
    >>> k.round(6).tolist()
    [(100+0j), (60.521582+12.566371j)]
    """
    mass, stiffness, damping = _structure_matrices(M, K, C)
    n = len(mass)
    if int(dof) != dof or not 0 <= dof < n:
        raise ValueError(f"dof must be an integer index in [0, {n - 1}], got {dof}")
    if not (math.isfinite(loss_factor) and loss_factor >= 0):
        raise ProblemError(f"must be finite and >= 0, got {loss_factor}", field="loss_factor")
    if modal_damping is not None:
        damping = damping + modal_damping_matrix(mass, stiffness, modal_damping)
    f = np.atleast_1d(_frequency_table(frequency_hz)).ravel()
    w = TWO_PI * f[:, None, None]
    z = stiffness * complex(1.0, loss_factor) + 1j * w * damping - w**2 * mass
    return _condensed_to_dof(z, int(dof), f)


def _condensed_to_dof(z: np.ndarray, dof: int, frequency_hz: np.ndarray) -> np.ndarray:
    """Z_dd - Z_do Z_oo^-1 Z_od for every frequency of the stack z (frequencies, n, n)."""
    others = [i for i in range(z.shape[1]) if i != dof]
    direct = z[:, dof, dof]
    if not others:
        return direct
    z_oo = z[:, others][:, :, others]
    z_od = z[:, others, dof][:, :, None]
    try:
        solved = np.linalg.solve(z_oo, z_od)[:, :, 0]
    except np.linalg.LinAlgError:
        for i, block in enumerate(z_oo):
            if np.linalg.matrix_rank(block) < len(block):
                raise NumericalError(
                    f"at {frequency_hz[i]:g} Hz the structure with dof {dof} held fixed is "
                    "undamped-resonant: K_D is infinite there; add damping or avoid that "
                    "frequency") from None
        raise
    return direct - np.einsum("fi,fi->f", z[:, dof, others], solved)
