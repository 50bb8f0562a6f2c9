"""The critical speed map: the undamped forward synchronous critical speeds
(:func:`~optirotor.methods.critical.undamped_critical_speeds`) against a bearing's or a
support's stiffness.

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

from optirotor.methods.critical import plane_critical_speeds, undamped_critical_speeds
from optirotor.methods.isotropic import plane_block, plane_of
from optirotor.model.assembly import assemble
from optirotor.spec.problem import Problem

TWO_PI = 2.0 * math.pi


CURVE_POINTS = 401
"""Evenly spaced frequencies added to the table nodes when sampling Re K_D(f)."""


def with_stiffness(problem: Problem, stiffness: float, parameter: str = "bearing") -> Problem:
    """The problem with every bearing (or every support) isotropic of ``stiffness`` and all
    damping removed; with ``parameter="support"`` a tabulated support becomes a massless
    spring of ``stiffness`` (its table dropped). A bearing given against speed loses its
    table: on a bearing map it is the swept spring, on a support map it keeps its
    coefficients at rest. Seals are left out (the map is the rotor on its bearings)."""
    iso = ((stiffness, 0.0), (0.0, stiffness))
    zero = ((0.0, 0.0), (0.0, 0.0))
    bearings = tuple(dataclasses.replace(b, damping=zero, coefficients=None, **(
                         {"stiffness": iso, "mass": zero} if parameter == "bearing" else {}))
                     for b in problem.bearings)
    supports = tuple(dataclasses.replace(s, damping=(0.0, 0.0), **(
                         {"stiffness": (stiffness,) * 2, "dynamic_stiffness": None}
                         if parameter == "support" else {}))
                     for s in problem.supports)
    return dataclasses.replace(problem, bearings=bearings, supports=supports, seals=())


def critical_speed_map(problem: Problem, stiffness_n_per_m: np.ndarray, max_hz: float,
                       count: int = 4, parameter: str = "bearing") -> list[list[float]]:
    """The lowest ``count`` undamped forward criticals (Hz) for each stiffness value of every
    bearing (``parameter="bearing"``) or every support (``"support"``).

    The matrices are affine in that stiffness: K(k) = K(0) + k (K(1) - K(0)), so the model is
    assembled twice, not once per stiffness value, and an isotropic rotor's complex-coordinate
    blocks are found twice as well. Tabulated supports become springs of the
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
    plane = plane_of(base)
    unit_plane = None if plane is None else plane_block(unit, plane.x, plane.y, plane.sign)
    rows = []
    for k in stiffness_n_per_m:
        if unit_plane is not None:  # the same K(k) blocks, without the isotropy check per k
            swept = dataclasses.replace(plane, K=plane.K + k * unit_plane)
            rows.append(plane_critical_speeds(swept, max_hz, lowest=count))
            continue
        model = dataclasses.replace(base, K=base.K + k * unit)
        rows.append(undamped_critical_speeds(model, max_hz, lowest=count))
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


def bearing_stiffness_curves(problem: Problem, points: int = CURVE_POINTS) -> dict[str, dict]:
    """kxx(N) and kyy(N) of every bearing given against rotor speed, to overlay on a bearing
    map (the classic overlay: where a bearing's curve meets a map curve at height N, its
    stiffness at speed N makes a critical at N).

    Sampled at the table speeds inside the analysis speed range and ``points`` evenly
    spaced speeds over that range (where the loader let the table answer).
    """
    lo, hi = problem.analysis.speed_range_hz
    curves = {}
    for bearing in problem.bearings:
        table = bearing.coefficients
        if table is None:
            continue
        nodes = table.speed_hz[(table.speed_hz > lo) & (table.speed_hz < hi)]
        speeds = np.union1d(np.linspace(lo, hi, points), nodes)
        K, _, _ = table.matrices(speeds)
        curves[bearing.name] = {"speed_hz": speeds.tolist(),
                                "kxx_n_per_m": K[:, 0, 0].tolist(),
                                "kyy_n_per_m": K[:, 1, 1].tolist()}
    return curves
