"""Margin rules: separation of critical speeds from operating bands, bearing force caps.

API 684 style rule (see DESIGN.md): amplification factor by the half-power method,
AF = N_c / (N_2 - N_1); AF < 2.5 needs no margin; a critical below the band needs
SM = min(16, 17 (1 - 1/(AF - 1.5))) %, above it min(26, 10 + 17 (1 - 1/(AF - 1.5))) %.
When the half-power points are not inside the sweep, AF is unknown and the largest
margin of the rule (16 % / 26 %) is required.
"""

from __future__ import annotations

import numpy as np

from optirotor.spec.problem import OperatingBand, Problem


def separation(critical_hz: float, band: OperatingBand) -> float:
    """Signed separation margin: (min - Nc)/min below the band, (Nc - max)/max above it,
    negative inside it (the larger of the two)."""
    return max((band.min_hz - critical_hz) / band.min_hz if band.min_hz > 0 else -np.inf,
               (critical_hz - band.max_hz) / band.max_hz)


def amplification_factor(frequency_hz: np.ndarray, amplitude: np.ndarray,
                         critical_hz: float) -> float | None:
    """Half-power amplification factor of the response peak nearest ``critical_hz``.

    Examples
    --------
    >>> f = np.linspace(50, 150, 2001)
    >>> zeta = 0.05
    >>> r = f / 100.0
    >>> amp = r**2 / np.sqrt((1 - r**2)**2 + (2 * zeta * r)**2)
    >>> round(amplification_factor(f, amp, 100.0), 1)  # about 1 / (2 zeta)
    9.9
    """
    i = int(np.argmin(np.abs(frequency_hz - critical_hz)))
    while 0 < i < len(amplitude) - 1 and amplitude[i] < max(amplitude[i - 1], amplitude[i + 1]):
        i += 1 if amplitude[i + 1] > amplitude[i - 1] else -1
    peak, half = amplitude[i], amplitude[i] / np.sqrt(2.0)
    left = np.flatnonzero(amplitude[:i] < half)
    right = np.flatnonzero(amplitude[i:] < half)
    if not len(left) or not len(right):
        return None
    l0, r0 = left[-1], i + right[0]
    n1 = np.interp(half, [amplitude[l0], amplitude[l0 + 1]], frequency_hz[l0:l0 + 2])
    n2 = np.interp(half, [amplitude[r0], amplitude[r0 - 1]],
                   [frequency_hz[r0], frequency_hz[r0 - 1]])
    return float(frequency_hz[i] / (n2 - n1)) if n2 > n1 and peak > 0 else None


def api684_required(af: float | None, below: bool) -> float:
    """Required separation margin (fraction) of the API 684 style rule."""
    if af is not None and af < 2.5:
        return 0.0
    if af is None:
        return 0.16 if below else 0.26
    term = 17.0 * (1.0 - 1.0 / (af - 1.5))
    return min(16.0, term) / 100.0 if below else min(26.0, 10.0 + term) / 100.0


def log_decrement_check(problem: Problem, model) -> dict | None:
    """``[stability] min_log_dec``: every mode whose damped frequency lies in the speed range,
    at the range's top speed (state-space roots of ``model``; tabulated supports with K_D at
    that speed), or None when not declared."""
    if problem.min_log_dec is None:
        return None
    from optirotor.methods.statespace import StateSpace

    top = problem.analysis.speed_range_hz[1]
    state = StateSpace(model.at_frequency(top) if model.tabulated else model)
    roots = state.roots(2 * np.pi * top).eigenvalues
    roots = roots[roots.imag / (2 * np.pi) <= top]
    delta = -2 * np.pi * roots.real / roots.imag
    smallest = float(delta.min()) if len(delta) else float("inf")
    return {"name": f"log decrement of every mode up to {top:g} Hz at {top:g} Hz",
            "kind": "log_decrement", "passed": bool(smallest >= problem.min_log_dec),
            "value": smallest, "required": float(problem.min_log_dec)}


def margin_checks(problem: Problem, criticals_hz: list[float], frequency_hz: np.ndarray,
                  responses: dict[str, np.ndarray], forces: dict[str, np.ndarray]) -> list[dict]:
    """CONTRACT checks: one per (band, critical) and one per force limit."""
    checks = []
    for band in problem.operating_bands:
        for critical in criticals_hz:
            value = separation(critical, band)
            if band.margin == "api684":
                af = max((amplification_factor(frequency_hz, amp, critical) or 0.0)
                         for amp in responses.values()) if responses else None
                required = api684_required(af or None, critical < band.min_hz)
            else:
                required = float(band.margin)
            checks.append({"name": f"{band.name}: critical {critical:.2f} Hz",
                           "kind": "separation_margin", "passed": bool(value >= required),
                           "value": float(value), "required": float(required)})
    in_bands = np.zeros(len(frequency_hz), dtype=bool)
    for band in problem.operating_bands:
        in_bands |= (frequency_hz >= band.min_hz) & (frequency_hz <= band.max_hz)
    for limit in problem.force_limits:
        mask = in_bands if limit.over == "operating" else np.ones_like(in_bands)
        values = forces[limit.bearing][mask]
        peak = float(values.max()) if len(values) else 0.0
        checks.append({"name": f"{limit.bearing}: force over {limit.over}",
                       "kind": "bearing_force", "passed": bool(peak <= limit.max_n),
                       "value": peak, "required": float(limit.max_n)})
    return checks
