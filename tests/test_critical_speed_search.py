"""The fast critical-speed search (pencil seeds + Newton + count verification) against the
robust scan, and its fallback when verification fails."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import optirotor
from optirotor.methods import critical
from optirotor.methods.critical import critical_speeds, scan_critical_speeds

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = ["problems/two_disk_rotor.toml", "problems/jeffcott.toml",
            "tests/ross/stepped_shaft.toml", "tests/ross/overhung_disk.toml",
            "tests/ross/support_mass.toml"]


def model_and_range(relative):
    problem = optirotor.load_problem(ROOT / relative)
    return optirotor.assemble(problem), problem.analysis


@pytest.mark.parametrize("relative", PROBLEMS)
def test_fast_search_equals_the_scan(relative):
    model, settings = model_and_range(relative)
    fast, _ = critical_speeds(model, settings.speed_range_hz, settings.speed_step_hz)
    slow, warnings = scan_critical_speeds(model, settings.speed_range_hz, settings.speed_step_hz)
    assert not warnings
    # Newton stops at 1e-10 relative steps, Brent at 1e-10 relative brackets
    np.testing.assert_allclose([c.speed_hz for c in fast], [c.speed_hz for c in slow], rtol=1e-9)


def test_a_missed_seed_is_caught_by_the_count_and_the_scan_takes_over(monkeypatch):
    model, settings = model_and_range("problems/two_disk_rotor.toml")
    expected, _ = critical_speeds(model, settings.speed_range_hz, settings.speed_step_hz)
    calls = []
    real_scan = critical.scan_critical_speeds

    def spy(*args, **kwargs):
        calls.append(args)
        return real_scan(*args, **kwargs)

    from optirotor.methods import csmap
    real_seeds = csmap.undamped_critical_speeds
    monkeypatch.setattr(csmap, "undamped_critical_speeds",
                        lambda *a, **k: real_seeds(*a, **k)[1:])  # lose the first seed
    monkeypatch.setattr(critical, "scan_critical_speeds", spy)
    found, _ = critical_speeds(model, settings.speed_range_hz, settings.speed_step_hz)
    assert calls, "the count check must have sent the search to the scan"
    np.testing.assert_allclose([c.speed_hz for c in found], [c.speed_hz for c in expected],
                               rtol=1e-9)
