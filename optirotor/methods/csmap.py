"""Undamped forward synchronous critical speeds, and the critical speed map.

With damping removed, forward synchronous whirl q = Re(Q e^{i W t}) needs
(K - W^2 (M - i G)) Q = 0: a linear eigenproblem in mu = W^2 whose second matrix
M - i G is Hermitian but indefinite (thin disks), so a general (QZ) solver is used.
Eigenvectors are classified by their forward fraction; the backward synchronous roots
of the same pencil are left out.

A support given by K_D(f) tables has no single stiffness. Its support map sweeps a constant
support stiffness (the tables replaced by massless springs) and carries the curves
Re K_D(f) (:func:`dynamic_stiffness_curves`) to overlay: where a map curve meets them, the
support's K_D at that frequency makes a critical, exactly so only when every support has
that same K_D. Its bearing map holds the tables at their static stiffness
(:func:`static_supports`).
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


def undamped_critical_speeds(model: RotorModel, max_hz: float,
                             real_tolerance: float = REAL_TOLERANCE) -> list[float]:
    """Forward synchronous critical speeds below ``max_hz`` of the undamped model, Hz.

    Cross-coupled stiffness (kxy != kyx) makes the pencil non-Hermitian and its roots
    slightly complex; a larger ``real_tolerance`` keeps them (as seeds for the damped
    critical-speed search), with sqrt(Re mu) as the speed."""
    massless = model.massless.tolist()
    kept = [i for i in range(model.dofs.size) if i not in massless]
    K, _ = condense_static(model.K, massless, kept)
    pencil = model.M[np.ix_(kept, kept)] - 1j * model.G[np.ix_(kept, kept)]
    mu, vectors = scipy.linalg.eig(K, pencil)
    finite = np.isfinite(mu) & (np.abs(mu.imag) <= real_tolerance * np.abs(mu)) & (mu.real > 0)
    mu, vectors = mu[finite].real, vectors[:, finite]
    x_rows, y_rows = shaft_rows(model)  # shaft dofs come first, so kept indices equal them
    forward = forward_fraction(vectors[x_rows], vectors[y_rows]) > 0.5
    speeds = np.sort(np.sqrt(mu[forward]) / TWO_PI)
    return speeds[speeds <= max_hz].tolist()


CURVE_POINTS = 401
"""Evenly spaced frequencies added to the table nodes when sampling Re K_D(f)."""


def with_stiffness(problem: Problem, stiffness: float, parameter: str = "bearing") -> Problem:
    """The problem with every bearing (or every support) isotropic of ``stiffness`` and all
    damping removed; with ``parameter="support"`` a tabulated support becomes a massless
    spring of ``stiffness`` (its table dropped)."""
    iso = ((stiffness, 0.0), (0.0, stiffness))
    zero = ((0.0, 0.0), (0.0, 0.0))
    bearings = tuple(dataclasses.replace(b, damping=zero, **({"stiffness": iso}
                                         if parameter == "bearing" else {}))
                     for b in problem.bearings)
    supports = tuple(dataclasses.replace(s, damping=(0.0, 0.0), **(
                         {"stiffness": (stiffness,) * 2, "dynamic_stiffness": None}
                         if parameter == "support" else {}))
                     for s in problem.supports)
    return dataclasses.replace(problem, bearings=bearings, supports=supports)


def critical_speed_map(problem: Problem, stiffness_n_per_m: np.ndarray, max_hz: float,
                       count: int = 4, parameter: str = "bearing") -> list[list[float]]:
    """The lowest ``count`` undamped forward criticals (Hz) for each stiffness value of every
    bearing (``parameter="bearing"``) or every support (``"support"``).

    The matrices are affine in that stiffness: K(k) = K(0) + k (K(1) - K(0)), so the model is
    assembled twice, not once per stiffness value. Tabulated supports become springs of the
    swept stiffness in a support map; a bearing map needs them held constant first
    (:func:`static_supports`).

    Raises
    ------
    ValueError
        An unknown ``parameter``, or a bearing map of a problem with tabulated supports.
    """
    if parameter not in ("bearing", "support"):
        raise ValueError(f"parameter must be 'bearing' or 'support', got {parameter!r}")
    tabulated = [s.name for s in problem.supports if s.tabulated]
    if parameter == "bearing" and tabulated:
        raise ValueError(f"a bearing map needs constant supports; {', '.join(tabulated)} "
                         "are tabulated: hold them with static_supports(problem, frequency_hz)")
    base = assemble(with_stiffness(problem, 0.0, parameter))
    unit = assemble(with_stiffness(problem, 1.0, parameter)).K - base.K
    rows = []
    for k in stiffness_n_per_m:
        model = dataclasses.replace(base, K=base.K + k * unit)
        rows.append(undamped_critical_speeds(model, max_hz)[:count])
    return rows


def static_supports(problem: Problem, frequency_hz: float) -> Problem:
    """The problem with every tabulated support replaced by an undamped spring of
    Re K_D(``frequency_hz``) in x and y (plus any added stiffness, with any added mass): its
    static stiffness when ``frequency_hz`` is the lowest table frequency (0 Hz, or where a
    ``static_stiffness`` is joined).

    Examples
    --------
    >>> import optirotor
    >>> problem = optirotor.load_problem("problems/aero_hp_rotor.toml")
    >>> [s.stiffness for s in static_supports(problem, 0.0).supports]
    [(104000000.0, 104000000.0), (62000000.0, 62000000.0)]
    """
    def spring(support):
        if not support.tabulated:
            return support
        stiffness = tuple(float(np.real(t(frequency_hz))) + added for t, added in
                          zip(support.dynamic_stiffness, support.stiffness, strict=True))
        return dataclasses.replace(support, stiffness=stiffness, damping=(0.0, 0.0),
                                   dynamic_stiffness=None)

    return dataclasses.replace(problem, supports=tuple(spring(s) for s in problem.supports))


def dynamic_stiffness_curves(problem: Problem, static_hz: float,
                             points: int = CURVE_POINTS) -> dict[str, dict]:
    """Re K_D(f) in x and y of every tabulated support, to overlay on a support map.

    Sampled at the nodes of the support's tables and ``points`` evenly spaced frequencies
    over the range both its tables cover; ``static_n_per_m`` is Re K_D at ``static_hz``.
    Only where Re K_D > 0 can a curve meet the map (a spring of negative stiffness is not
    on it).
    """
    curves = {}
    for support in problem.supports:
        if not support.tabulated:
            continue
        x, y = support.dynamic_stiffness
        lo, hi = max(x.range_hz[0], y.range_hz[0]), min(x.range_hz[1], y.range_hz[1])
        f = np.union1d(np.union1d(x.frequency_hz, y.frequency_hz), np.linspace(lo, hi, points))
        f = f[(f >= lo) & (f <= hi)]
        curves[support.name] = {
            "frequency_hz": f.tolist(), "real_n_per_m_x": np.real(x(f)).tolist(),
            "real_n_per_m_y": np.real(y(f)).tolist(),
            "static_n_per_m": [float(np.real(t(static_hz))) for t in (x, y)]}
    return curves
