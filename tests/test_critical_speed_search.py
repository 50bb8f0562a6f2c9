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


class _RootLeavingFarBelow:
    """A scanner whose one genuine frequency 39 + 0.6 W crosses 1X at W = 97.5, while a
    near-real root at 0.01 Hz (of the kind tabulated supports have) leaves its list at
    W = 95, inside the same 10 Hz grid interval."""

    def __init__(self, from_top: bool) -> None:
        self.COUNT_FROM_TOP = from_top

    def __call__(self, speed: float):
        frequencies = np.array(([0.01] if speed < 95.0 else []) + [39.0 + 0.6 * speed])
        nothing = np.full(len(frequencies), np.nan)
        return frequencies, nothing, nothing


def test_a_root_leaving_far_below_does_not_hide_a_crossing_counted_from_the_top():
    # counted from below, the count is 1 at W = 90 (the near-real root) and 1 at W = 100
    # (the genuine root, now below 1X): the crossing cancels against the departure and is
    # lost; counted from the top (0.01 Hz is never at or above 1X here) it is 1 -> 0, and
    # Brent on the top-ranked frequency finds it to the scan's 1e-10
    found, warnings = critical.scan_crossings(_RootLeavingFarBelow(True), (10.0, 200.0), 10.0)
    assert warnings == []
    assert [c.speed_hz for c in found] == pytest.approx([97.5], rel=1e-9)
    lost, _ = critical.scan_crossings(_RootLeavingFarBelow(False), (10.0, 200.0), 10.0)
    assert lost == []  # the failure the top count exists for
