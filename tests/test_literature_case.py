"""The literature case of DESIGN.md, reproduced with synthetic support tables
(problems/data/make_aero_supports.py): what the issue asks the bundled problems to show."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import optirotor
from optirotor.methods.analysis import _nearest_resonance
from optirotor.methods.critical import critical_speeds

ROOT = Path(__file__).resolve().parent.parent


def criticals(name):
    problem = optirotor.load_problem(ROOT / "problems" / f"{name}.toml")
    found, warnings = critical_speeds(optirotor.assemble(problem), (0.0, 500.0), 1.0)
    return problem, np.array([c.speed_hz for c in found]), warnings


def test_static_support_stiffness_gives_162_and_418_hz():
    _, speeds, warnings = criticals("aero_hp_rotor_static")
    assert not warnings
    np.testing.assert_allclose(speeds, [162.0, 418.0], rtol=0.02)  # the issue's +-2 %


def test_dynamic_support_stiffness_gives_the_literature_pattern():
    problem, speeds, _ = criticals("aero_hp_rotor")
    # the first critical barely moves (support near static at low frequency) ...
    assert speeds[0] == pytest.approx(162.0, rel=0.02)
    # ... a critical appears near 320 Hz and one near 392 Hz (literature: 320 and 392), each
    # at a support resonance; with 1 % damping more crossings cluster there (DESIGN.md),
    # all of them between the two static criticals or at the static second one
    for target in (320.0, 392.0):
        assert np.min(np.abs(speeds - target)) <= 0.02 * target
    assert np.all((speeds[1:] > 300.0) & (speeds[1:] < 425.0))
    assert len(speeds) > 2
    # every critical within 5 % of a support resonance is attributed to it
    attributed = {s: _nearest_resonance(problem, s) for s in speeds}
    assert attributed[speeds[0]] is None
    near_320 = speeds[np.argmin(np.abs(speeds - 320.0))]
    assert attributed[near_320].startswith("S1")
    near_392 = speeds[np.argmin(np.abs(speeds - 392.0))]
    assert attributed[near_392].startswith("S2")


def test_tables_are_what_the_generator_writes(tmp_path, monkeypatch):
    # the committed CSVs are regenerated exactly by the committed script
    import importlib.util

    spec = importlib.util.spec_from_file_location("gen",
                                                  ROOT / "problems/data/make_aero_supports.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    monkeypatch.setattr(gen, "HERE", tmp_path)
    gen.main()
    for path in tmp_path.glob("*.csv"):
        assert path.read_text() == (ROOT / "problems" / "data" / path.name).read_text()
