"""Modes of a model whose supports are given by K_D(f) tables (frequency-dependent).

The free-vibration roots are not eigenvalues of one matrix pair: a root at frequency f
needs K_D(f). Following the CONTRACT, a mode's K_D is evaluated at that mode's own
frequency: the roots are the f at which some frequency of the model built with K_D(f)
equals f, found by the same count-and-Brent scan as the critical speeds
(:func:`optirotor.methods.critical.scan_crossings`). The literature's Campbell diagram with
K_D at the running speed is the cheap extra :func:`campbell_running_speed_kd`.
"""

from __future__ import annotations

import math

import numpy as np

from optirotor.methods.critical import scan_crossings
from optirotor.methods.modal import modes_at, tracked_campbell
from optirotor.methods.statespace import StateSpace
from optirotor.model.assembly import RotorModel
from optirotor.results.modal import CampbellResult, ModalResult

TWO_PI = 2.0 * math.pi


class _ModesWithOwnKD:
    """f -> frequencies of the model with K_D(f), at a fixed spin speed."""

    def __init__(self, model: RotorModel, speed_hz: float, damped: bool) -> None:
        self.model, self.speed_hz, self.damped = model, speed_hz, damped

    def state(self, frequency_hz: float) -> StateSpace:
        return StateSpace(self.model.at_frequency(frequency_hz), self.damped)

    def __call__(self, frequency_hz: float):
        values = self.state(frequency_hz).eigenvalues(TWO_PI * self.speed_hz)
        frequencies = values.imag / TWO_PI
        return frequencies, -TWO_PI * values.real / values.imag, np.full(len(values), np.nan)


def table_range_hz(model: RotorModel) -> tuple[float, float]:
    """The frequencies every table of the model answers for."""
    ranges = [t.range_hz for _, tables in model.tabulated for t in tables]
    return max(r[0] for r in ranges), min(r[1] for r in ranges)


def modes_own_kd(model: RotorModel, speed_hz: float, modes: int, damped: bool = True,
                 step_hz: float = 1.0) -> tuple[ModalResult, list[str]]:
    """The lowest ``modes`` roots at ``speed_hz`` with each K_D at its root's frequency."""
    scanner = _ModesWithOwnKD(model, speed_hz, damped)
    lo, hi = table_range_hz(model)
    roots, warnings = scan_crossings(scanner, (max(lo, 1e-6), hi), step_hz)
    picked = []
    for root in roots[:modes]:
        f = root.speed_hz
        at = modes_at(scanner.state(f), model, speed_hz)
        picked.append((at, int(np.argmin(np.abs(np.array(at.damped_hz) - f)))))
    return _combine(picked, model, speed_hz), warnings


def _combine(picked: list[tuple[ModalResult, int]], model: RotorModel,
             speed_hz: float) -> ModalResult:
    """One ModalResult made of mode k of each (result, k)."""
    def column(name):
        return [getattr(r, name)[k] for r, k in picked]

    n = len(model.mesh.nodes_z)
    return ModalResult(speed_hz=float(speed_hz), natural_hz=column("natural_hz"),
                       damped_hz=column("damped_hz"), log_dec=column("log_dec"),
                       whirl=column("whirl"), forward_fraction=column("forward_fraction"),
                       nodes_z=model.mesh.nodes_z.tolist(),
                       shape_x=np.array(column("shape_x")).reshape(-1, n),
                       shape_y=np.array(column("shape_y")).reshape(-1, n))


def campbell_own_kd(model: RotorModel, speeds_hz, modes: int) -> tuple[CampbellResult, list[str]]:
    """Campbell diagram with every mode's K_D at its own frequency (the CONTRACT field)."""
    rows, warnings = [], []
    for speed in speeds_hz:
        row, more = modes_own_kd(model, speed, modes)
        rows.append(row)
        warnings += more
    return tracked_campbell(rows), warnings


def campbell_running_speed_kd(model: RotorModel, speeds_hz, modes: int) -> CampbellResult:
    """Campbell diagram with K_D evaluated at the running speed (the literature's figure)."""
    rows = [modes_at(StateSpace(model.at_frequency(s)), model, s, modes) for s in speeds_hz]
    return tracked_campbell(rows)
