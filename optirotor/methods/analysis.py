"""`analyze`: every analysis of a problem, as one AnalysisResult."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from optirotor.methods.amplification import critical_amplifications
from optirotor.methods.checks import log_decrement_check, margin_checks, operating_mask
from optirotor.methods.critical import critical_speeds
from optirotor.methods.csmap import (
    bearing_stiffness_curves,
    critical_speed_map,
    dynamic_stiffness_curves,
    static_supports,
)
from optirotor.methods.level1 import level1_analysis, level1_check
from optirotor.methods.memory import check_memory
from optirotor.methods.modal import campbell, modal_analysis
from optirotor.methods.probes import probe_checks, probe_pkpk_um
from optirotor.methods.scan import speed_grid
from optirotor.methods.tabulated import (
    campbell_own_kd,
    campbell_running_speed_kd,
    modes_own_kd,
)
from optirotor.methods.unbalance import unbalance_sweep
from optirotor.methods.whirl import major_semi_axis
from optirotor.model.assembly import assemble
from optirotor.results.analysis import AnalysisResult
from optirotor.spec.problem import Problem, ShaftSegment
from optirotor.spec.suspicious import warnings as suspicious

MAP_STIFFNESS_N_PER_M = np.logspace(5, 10, 51)
"""Bearing (or support) stiffness values of the undamped critical speed maps."""
DYNAMIC_CURVE_NOTE = (
    "map curves: undamped forward criticals with every support a massless spring k; "
    "a support's Re K_D(f) curve meets them where that K_D makes a critical, exactly only "
    "when every support has the same K_D (otherwise an estimate); Re K_D <= 0 is not on the map")


SCOPES = ("full", "checks")
"""What :func:`analyze` computes: everything, or only what the checks need."""


def analyze(problem: Problem, progress=None, scope: str = "full") -> AnalysisResult:
    """Natural frequencies, Campbell diagram, critical speeds, unbalance response (with the
    probes' peak-to-peak readings, ``probe_pkpk_um``), bearing forces, margin checks, the API
    617 Level I screen (``extras["level1"]``, when ``[level1]`` is given) and the undamped
    critical speed map of a problem.

    ``progress``: called with the name of each stage as it starts (e.g. a terminal line).

    A problem whose dense routes would need more memory than the machine has is refused
    first (:func:`~optirotor.methods.memory.check_memory`, a ProblemError).

    ``scope="checks"``: only what the checks and ``passed`` need (critical speeds, the
    unbalance sweep and bearing forces, the log-decrement and Level I checks), bit for bit
    as the full analysis computes them, for callers that judge many designs (the optimiser's
    verification, `optirotor check`). The modes at rest, the Campbell diagrams, the static
    K_D comparison of tabulated supports and the critical speed maps are skipped: the result
    holds None for ``natural_frequencies_hz`` and ``campbell``, names what was skipped in
    ``extras["skipped"]``, says ``scope == "checks"``, and cannot be saved as a result file.

    Examples
    --------
    >>> import optirotor
    >>> result = analyze(optirotor.load_problem("problems/jeffcott.toml"))
    >>> [round(f, 2) for f in result.critical_speeds_hz]
    [29.08]
    >>> quick = analyze(optirotor.load_problem("problems/jeffcott.toml"), scope="checks")
    >>> quick.critical_speeds_hz == result.critical_speeds_hz, quick.campbell
    (True, None)
    """
    if scope not in SCOPES:
        raise ValueError(f"analyze: scope {scope!r} is not one of {', '.join(SCOPES)}")
    check_memory(problem)  # before any matrix is built
    step = progress or (lambda stage: None)
    model = assemble(problem)
    settings = problem.analysis
    full = scope == "full"
    extras: dict = {}
    rest = diagram = None
    warnings: list[str] = []
    if full:
        step("modes at rest and Campbell diagram")
        rest, diagram, warnings, comparison = _modes(model)
        extras.update(comparison)
    step("critical speeds")
    found, more = critical_speeds(model, settings.speed_range_hz, settings.speed_step_hz)
    warnings += more + suspicious(problem)
    criticals = [c.speed_hz for c in found]
    grid = speed_grid(settings.speed_range_hz, settings.speed_step_hz)
    step(f"unbalance response, {len(grid)} speeds")
    amplitude, phase, forces, probes = _response(problem, model, grid)
    factors = critical_amplifications(model, found, grid, amplitude, _response_points(problem))
    checks = margin_checks(problem, criticals, grid, forces, factors)
    checks += probe_checks(problem, grid, probes, operating_mask(problem, grid))
    stability = log_decrement_check(problem, model)
    if stability is not None:
        checks.append(stability)
    if problem.level1 is not None:
        step("Level I stability sweep")
        extras["level1"] = level1_analysis(problem, model)
        checks.append(level1_check(problem, extras["level1"]))
    peak_index = {name: int(np.argmax(f)) for name, f in forces.items()}
    extras.update({
        "model": {"element": problem.element, "nodes_z_m": model.mesh.nodes_z.tolist(),
                  "shaft_length_m": problem.shaft_length,
                  "elements": len(model.mesh.element_lengths),
                  "supports_condensed": [s.name for s in problem.supports if s.mass == 0.0],
                  **_geometry(problem), **_seal_geometry(problem)},
        "critical_speeds": [{"speed_hz": c.speed_hz, "speed_rpm": 60.0 * c.speed_hz,
                             "log_dec": c.log_dec, "forward_fraction": c.forward_fraction,
                             "support_resonance": nearest_resonance(problem, c.speed_hz),
                             **af.to_dict()}
                            for c, af in zip(found, factors, strict=True)],
        "warnings": list(dict.fromkeys(warnings)),  # x and y of a support warn alike
        "operating_bands": [{"name": b.name, "min_hz": b.min_hz, "max_hz": b.max_hz,
                             "margin": b.margin} for b in problem.operating_bands],
    })
    if full:
        extras["zero_speed_modes"] = rest.to_dict()
    tables = speed_tables(problem)
    if tables:
        extras["speed_tables"] = tables
    realised = {s.name: {axis: {**fit, "file": _portable(fit["file"], problem)}
                         if isinstance(fit, dict) else fit
                         for axis, fit in s.realisation.items()}
                for s in problem.supports if s.realisation}
    if realised:
        extras["realisations"] = realised
    if full:
        step("critical speed maps")
        extras.update(_maps(problem, model))
    else:
        extras["skipped"] = _skipped(problem, model)
    return AnalysisResult(
        name=problem.name, dof=model.lateral_dof_count,
        natural_frequencies_hz=rest.natural_hz if full else None, campbell=diagram,
        critical_speeds_hz=criticals,
        unbalance_response={"frequency_hz": grid.tolist(),
                            "amplitude_m": {k: v.tolist() for k, v in amplitude.items()},
                            "phase_deg": {k: v.tolist() for k, v in phase.items()},
                            **({"probe_pkpk_um": {k: v.tolist() for k, v in probes.items()}}
                               if problem.probes else {})},
        bearing_forces={"frequency_hz": grid.tolist(),
                        "amplitude_n": {k: v.tolist() for k, v in forces.items()},
                        "peak_n": {k: float(forces[k][i]) for k, i in peak_index.items()},
                        "peak_frequency_hz": {k: float(grid[i]) for k, i in peak_index.items()}},
        checks=checks, passed=all(c["passed"] for c in checks), extras=extras, scope=scope)


def _modes(model) -> tuple:
    """Modes at rest, the Campbell diagram, their warnings, and (tabulated supports) the
    static K_D comparison: what only the full analysis computes before the maps. Bearings
    and seals given against speed take their coefficients at each speed, at rest those of
    W = 0 (:func:`at_rest_warnings`)."""
    settings = model.problem.analysis
    warnings = at_rest_warnings(model.problem)
    if not model.tabulated:
        return (modal_analysis(model, 0.0, damped=False, modes=settings.modes),
                campbell(model, settings.campbell_speeds_hz, settings.modes), warnings, {})
    rest, more = modes_own_kd(model, 0.0, settings.modes, damped=False)
    diagram, most = campbell_own_kd(model, settings.campbell_speeds_hz, settings.modes)
    return rest, diagram, warnings + more + most, _static_comparison(model, settings)


def at_rest_warnings(problem: Problem) -> list[str]:
    """What the modes at rest (and a Campbell speed of 0) take for a bearing or seal whose
    speed table does not reach 0 rpm under outside = "refuse": the values at its lowest
    speed. The loader lets that one speed through (every other must lie in the table), so
    the natural frequencies exist; the warning says on what they rest."""
    return [f"natural frequencies at rest (and any Campbell speed 0): {kind} {e.name!r} "
            f"takes its coefficients at the table's lowest speed "
            f"{60.0 * e.coefficients.range_hz[0]:g} rpm (the table does not reach 0 rpm and "
            "outside = \"refuse\")"
            for kind, items in (("bearing", problem.bearings), ("seal", problem.seals))
            for e in items if e.coefficients is not None and not e.coefficients.reaches_rest()]


def _response(problem: Problem, model, grid: np.ndarray) -> tuple[dict, dict, dict, dict]:
    """Unbalance response amplitude (m) and x phase (deg; 0 where there is no motion) of
    every disk and bearing journal, the bearing force amplitudes (N) and every probe's
    peak-to-peak reading (um), on ``grid``."""
    sweep = unbalance_sweep(model, grid)
    amplitude, phase = {}, {}
    for name, z in _response_points(problem):
        x, y = sweep.displacement[:, model.dofs.translation(model.mesh.node_at(z))].T
        amplitude[name] = major_semi_axis(x, y)
        # no motion (at rest: no unbalance force) has no phase: 0, whatever the sign of
        # the solver's zero
        phase[name] = np.where(x == 0, 0.0, np.degrees(np.angle(x)))
    forces = {name: major_semi_axis(f[:, 0], f[:, 1]) for name, f in sweep.bearing_force.items()}
    return amplitude, phase, forces, probe_pkpk_um(problem, model, sweep.displacement)


def _response_points(problem: Problem) -> list[tuple[str, float]]:
    """(name, axial position) of every response curve: each disk, then each journal."""
    return [(d.name, d.position) for d in problem.disks] + \
        [(b.name, b.position) for b in problem.bearings]


def _has_support_map(problem: Problem) -> bool:
    return bool(problem.supports) and all(s.structure is None for s in problem.supports)


def _maps(problem: Problem, model) -> dict:
    """The bearing critical speed map, and the support map where the supports allow one."""
    static_hz = model.kd.range_hz[0] if model.tabulated else None
    maps = {"critical_speed_map": _map(problem, "bearing", static_hz)}
    if _has_support_map(problem):
        maps["support_critical_speed_map"] = _map(problem, "support", static_hz)
    return maps


def _skipped(problem: Problem, model) -> list[str]:
    """The result fields a full analysis of ``problem`` has and a checks-only one lacks."""
    skipped = ["natural_frequencies_hz", "campbell", "zero_speed_modes"]
    if model.tabulated:
        skipped += ["campbell_running_speed_kd", "campbell_static_kd",
                    "critical_speeds_static_kd_hz", "static_kd_frequency_hz", "support_tables"]
    skipped.append("critical_speed_map")
    if _has_support_map(problem):
        skipped.append("support_critical_speed_map")
    return skipped


RESONANCE_WINDOW = 0.05
"""A critical within this fraction of a support resonance is attributed to it."""


def nearest_resonance(problem: Problem, speed_hz: float) -> str | None:
    """"S1 x 335 Hz" when the critical lies within 5 % of a tabulated support's resonance
    (:data:`RESONANCE_WINDOW`), else None: the attribution :func:`analyze` records for each
    critical (``extras["critical_speeds"][i]["support_resonance"]``)."""
    best = None
    for s in problem.supports:
        for axis, table in zip("xy", s.dynamic_stiffness or (), strict=False):
            for f in table.resonances_hz():
                gap = abs(f - speed_hz) / f
                if gap <= RESONANCE_WINDOW and (best is None or gap < best[0]):
                    best = (gap, f"{s.name} {axis} {f:g} Hz")
    return best[1] if best else None


def _portable(path: str, problem: Problem) -> str:
    """A data file's path as the result files record it: relative to the problem file's
    folder (as a problem file names it; symbolic links not followed), not an absolute path
    of the machine that ran it; absolute when there is no problem file or no relative path
    (another drive)."""
    if problem.source is None:
        return os.path.abspath(path)
    try:
        return Path(os.path.relpath(os.path.abspath(path),
                                    os.path.dirname(os.path.abspath(problem.source)))
                    ).as_posix()
    except ValueError:
        return os.path.abspath(path)


def _support_tables(problem: Problem) -> dict:
    """The K_D curves of the tabulated supports (for plots from saved results)."""
    return {s.name: {axis: {"frequency_hz": t.frequency_hz.tolist(),
                            "real": t.dynamic_stiffness.real.tolist(),
                            "imag": t.dynamic_stiffness.imag.tolist(),
                            "file": _portable(t.file, problem),
                            "resonances_hz": t.resonances_hz()}
                     for axis, t in zip("xy", s.dynamic_stiffness, strict=True)}
            for s in problem.supports if s.tabulated}


def _static_comparison(model, settings) -> dict:
    """Campbell with K_D at the running speed (literature figure), and Campbell and critical
    speeds with the supports frozen at their static (lowest table frequency) K_D."""
    lowest = model.kd.range_hz[0]
    static = model.frozen(lowest)
    found, _ = critical_speeds(static, settings.speed_range_hz, settings.speed_step_hz)
    return {
        # one eigen-solve per speed: drawn on a fine grid so the dips near support
        # resonances show (at most 201 speeds over the range)
        "campbell_running_speed_kd": campbell_running_speed_kd(
            model, speed_grid(settings.speed_range_hz, max(settings.speed_step_hz,
                              (settings.speed_range_hz[1] - settings.speed_range_hz[0]) / 200)),
            settings.modes).to_dict(),
        "campbell_static_kd": campbell(static, settings.campbell_speeds_hz,
                                       settings.modes).to_dict(),
        "critical_speeds_static_kd_hz": [c.speed_hz for c in found],
        "static_kd_frequency_hz": lowest,
        "support_tables": _support_tables(model.problem),
    }


def _map(problem: Problem, parameter: str, static_hz: float | None = None) -> dict:
    """Undamped critical speed map over bearing or support stiffness, with the actual values.

    With tabulated supports (``static_hz`` their static-stiffness frequency) the bearing map
    holds them at Re K_D(static_hz), the support map sweeps them as springs and adds their
    Re K_D(f) curves; their actual stiffness is that static value."""
    held = problem if static_hz is None else static_supports(problem, static_hz)
    items = held.bearings if parameter == "bearing" else held.supports
    actual = {i.name: ([i.stiffness[0][0], i.stiffness[1][1]] if parameter == "bearing"
                       else list(i.stiffness)) for i in items}
    result = {"parameter": parameter, "stiffness_n_per_m": MAP_STIFFNESS_N_PER_M.tolist(),
              "critical_speeds_hz": critical_speed_map(held, MAP_STIFFNESS_N_PER_M, math.inf,
                                                       parameter=parameter),
              "actual_stiffness_n_per_m": actual}
    result.update(_speed_curves(problem, parameter))
    if static_hz is None:
        return result
    result["static_frequency_hz"] = static_hz
    if parameter == "bearing":
        result["supports_at"] = f"static stiffness Re K_D({static_hz:g} Hz)"
        return result
    result["actual_stiffness_is"] = (f"static stiffness Re K_D({static_hz:g} Hz) for tabulated "
                                     "supports")
    result["dynamic_stiffness_curves"] = dynamic_stiffness_curves(problem, static_hz)
    result["dynamic_stiffness_note"] = DYNAMIC_CURVE_NOTE
    return result


SPEED_CURVE_NOTE = (
    "bearings given against rotor speed: actual_stiffness_n_per_m is at rest (W = 0); "
    "bearing_stiffness_curves holds kxx(N) and kyy(N) over the speed range: where a curve "
    "meets a map curve at height N, that bearing's stiffness at N makes a critical at N "
    "(exactly so only when every bearing has that stiffness); seals are not on the map")


def _speed_curves(problem: Problem, parameter: str) -> dict:
    """The map fields of bearings and seals given against speed: on a bearing map the
    kxx(N), kyy(N) curves to overlay, and what the map holds them at (nothing when every
    coefficient is constant)."""
    if not any(e.coefficients is not None for e in problem.bearings + problem.seals) \
            and not problem.seals:
        return {}
    note = SPEED_CURVE_NOTE if parameter == "bearing" else (
        "bearings given against rotor speed are held at rest (W = 0); seals are not on the "
        "map")
    fields = {"speed_dependence_note": note}
    curves = bearing_stiffness_curves(problem)
    if parameter == "bearing" and curves:
        fields["bearing_stiffness_curves"] = curves
    return fields


def _right_diameters_m(outer: tuple[float, float], inner: tuple[float, float]) -> dict:
    """The right-end diameters of a section that tapers; nothing for one that does not."""
    if outer[0] == outer[1] and inner[0] == inner[1]:
        return {}
    return {"outer_diameter_right_m": outer[1], "inner_diameter_right_m": inner[1]}


def _section_summary(seg: ShaftSegment) -> dict:
    """What a tapered or layered segment adds to its row (whose outer and inner diameters
    are those at the left end, of the outermost and innermost layer): the right-end
    diameters, and every layer from the inside out. Nothing for a uniform segment."""
    entry = _right_diameters_m(seg.outer_diameters, seg.inner_diameters)
    if seg.layers:
        entry["layers"] = [{"outer_diameter_m": layer.outer_diameter[0],
                            "inner_diameter_m": layer.inner_diameter[0],
                            **_right_diameters_m(layer.outer_diameter, layer.inner_diameter),
                            "material": layer.material.name, "stiffness": layer.stiffness}
                           for layer in seg.layers]
    return entry


def _seal_geometry(problem: Problem) -> dict:
    """The seals for drawing the rotor, when there are any."""
    if not problem.seals:
        return {}
    return {"seals": [{"name": s.name, "position_m": s.position, "support": s.support,
                       "speed_dependent": s.coefficients is not None} for s in problem.seals]}


def speed_tables(problem: Problem) -> dict:
    """The coefficient tables of the bearings and seals given against rotor speed, as the
    file gave them (for plots and reports from saved results): the result's
    ``speed_tables``; empty when every coefficient is constant."""
    from optirotor.elements.bearing import COEFFICIENTS

    tables = {}
    for kind, items in (("bearing", problem.bearings), ("seal", problem.seals)):
        for e in items:
            if e.coefficients is not None:
                t = e.coefficients
                tables[e.name] = {"kind": kind, "speed_hz": t.speed_hz.tolist(),
                                  "outside": t.outside,
                                  **{c: t.values[:, j].tolist()
                                     for j, c in enumerate(COEFFICIENTS)}}
    return tables


def _geometry(problem: Problem) -> dict:
    """Shaft segments, disks, bearings and supports, for drawing the rotor (reports)."""
    segments, start = [], 0.0
    for seg in problem.shaft:
        segments.append({"start_m": start, "length_m": seg.length,
                         "outer_diameter_m": seg.outer_diameter,
                         "inner_diameter_m": seg.inner_diameter, **_section_summary(seg)})
        start += seg.length
    return {"segments": segments,
            "disks": [{"name": d.name, "position_m": d.position, "mass_kg": d.mass,
                       "diameter_m": math.sqrt(8.0 * d.Ip / d.mass) if d.Ip > 0 else None}
                      for d in problem.disks],
            "bearings": [{"name": b.name, "position_m": b.position, "support": b.support,
                          **({"speed_dependent": True} if b.coefficients is not None else {})}
                         for b in problem.bearings],
            "supports": [{"name": s.name, "mass_kg": s.mass,
                          "kind": "table" if s.tabulated else "realised table"
                          if s.structure is not None else "mass-spring"}
                         for s in problem.supports]}
