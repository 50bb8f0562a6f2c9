"""Shared builders: problems are made through the real loader from plain dictionaries."""

from __future__ import annotations

import math

from optirotor.spec.loader import problem_from_dict
from optirotor.spec.problem import Optimize

STEEL = {"E": 2.11e11, "rho": 7810.0, "G": 8.12e10}


def rotor_problem(shaft, disks=(), bearings=(), supports=(), unbalances=(), element="timoshenko",
                  materials=None, speed_range_hz=(0.0, 100.0), step_hz=1.0,
                  campbell_hz=(0.0,), modes=12):
    """A problem dictionary in the problem-file form, validated by the loader (support
    tables that tests write to their temporary folders are allowed wherever they are)."""
    data = {"name": "test", "materials": materials or {"steel": STEEL},
            "rotor": {"element": element, "shaft": list(shaft), "disk": list(disks)},
            "bearing": list(bearings), "support": list(supports), "unbalance": list(unbalances),
            "analysis": {"speed_range_hz": list(speed_range_hz), "speed_step_hz": step_hz,
                         "campbell_speeds_hz": list(campbell_hz), "modes": modes}}
    return problem_from_dict(data, "<test>", allow_outside_tables=True)


def segment(length, diameter, elements, material="steel", inner=0.0):
    """One [[rotor.shaft]] table."""
    return {"length": length, "outer_diameter": diameter, "inner_diameter": inner,
            "material": material, "elements": elements}


def bearing(name, position, k, c=0.0, support=None, **extra):
    """One [[bearing]] table (isotropic unless kxx/kyy... are given in ``extra``)."""
    table = {"name": name, "position": position, **extra}
    if "kxx" not in extra:
        table["k"] = k
    if "cxx" not in extra:
        table["c"] = c
    if support:
        table["support"] = support
    return table


def section(diameter):
    """(A, I) of a solid circle."""
    return math.pi * diameter ** 2 / 4, math.pi * diameter ** 4 / 64



def rotor_data(shaft, disks=(), bearings=(), unbalances=(), element="timoshenko",
               materials=None, speed_range_hz=(0.0, 100.0), step_hz=1.0, **tables):
    """The problem dictionary of :func:`rotor_problem`, not yet loaded, with any further
    top-level tables given by keyword (``level1={...}``, ``probe=[...]``,
    ``operating_band=[...]``); ``analysis`` entries beyond the range and step go in
    ``analysis_extra``. Load it with ``problem_from_dict(data, "<test>")``."""
    analysis = {"speed_range_hz": list(speed_range_hz), "speed_step_hz": step_hz,
                **tables.pop("analysis_extra", {})}
    return {"name": "test", "materials": materials or {"steel": STEEL},
            "rotor": {"element": element, "shaft": list(shaft), "disk": list(disks)},
            "bearing": list(bearings), "unbalance": list(unbalances), "analysis": analysis,
            **tables}


def closed_form_mass() -> float:
    """problems/jeffcott_design.toml's closed-form optimum (its header): the lightest
    support mass that puts the first critical 10 % below the band plus the default reserve
    ([optimize] reserve), which the optimiser keeps beyond every margin."""
    EI = 2.11e11 * math.pi * 0.03**4 / 64
    k_shaft, k_b, k_t, m_d = 48 * EI, 5.0e6, 8.0e5, 10.0
    k_l = 1 / (1 / k_shaft + 1 / (2 * k_b))
    w = 2 * math.pi * 31.0 * (1 - 0.1 - Optimize.reserve)
    return (k_t + k_l / 4 - (k_l**2 / 4) / (k_l - w**2 * m_d)) / w**2


LIGHT_JEFFCOTT = """
[materials.light]
E = 2.11e11
rho = 1.0e-3
G = 8.12e10

[rotor]
element = "euler_bernoulli"

[[rotor.shaft]]
length = 1.0
outer_diameter = 0.03
material = "light"
elements = 8

[[rotor.disk]]
name = "disk"
position = 0.5
mass = 10.0
Id = 0.0
Ip = 0.0

[[bearing]]
name = "B1"
position = 0.0
k = 5.0e6
c = 100.0
support = "S1"

[[bearing]]
name = "B2"
position = 1.0
k = 5.0e6
c = 100.0
"""
"""problems/jeffcott_design.toml's rotor as problem-file text (a 10 kg disk at mid-span of a
light 1 m shaft, bearing B1 on a support "S1" the caller declares, B2 on ground), for tests
that write a support of their own under it."""


def assert_campbell_matches(model, rows: list[dict], tolerance: float) -> None:
    """optirotor's Campbell rows of ``model`` at each golden row's ``speed_rpm`` against the
    row's ROSS ``damped_hz``, ``natural_hz`` (where the row has them; relative) and
    ``log_dec`` (absolute), over the modes both list (at least 10)."""
    import numpy as np

    from optirotor.methods.modal import campbell

    ours = campbell(model, [row["speed_rpm"] / 60.0 for row in rows],
                    modes=len(rows[0]["damped_hz"]))
    for i, row in enumerate(rows):
        count = min(len(row["damped_hz"]), len(ours.damped_hz[i]))
        assert count >= 10
        for key in ("damped_hz", "natural_hz"):
            if key in row:
                np.testing.assert_allclose(getattr(ours, key)[i][:count], row[key][:count],
                                           rtol=tolerance)
        np.testing.assert_allclose(ours.log_dec[i][:count], row["log_dec"][:count],
                                   atol=tolerance)


def central_differences(function, values, j: int, h: float):
    """(f(v + h e_j) - f(v - h e_j)) / 2h: a central difference of ``function`` in value j."""
    up, down = values.copy(), values.copy()
    up[j] += h
    down[j] -= h
    return (function(up) - function(down)) / (2.0 * h)


def fine_jeffcott(elements: int, points: int):
    """problems/jeffcott.toml with its shaft cut into ``elements`` elements and ``points``
    sweep speeds, loaded from its own file (so messages name it): the model
    ``benchmarks/bench_scaling.py`` times."""
    import sys
    from pathlib import Path

    benchmarks = str(Path(__file__).resolve().parent.parent / "benchmarks")
    if benchmarks not in sys.path:
        sys.path.insert(0, benchmarks)
    from bench_scaling import problem

    return problem(elements, points)
