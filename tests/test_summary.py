"""The terminal summary of an analysis (reporting/summary), full and checks-only."""

from __future__ import annotations

import pytest
from conftest import ROOT

import optirotor
from optirotor.reporting.summary import analysis_summary

pytestmark = pytest.mark.io  # input, output, what is printed: the native kernel only (.ci/run)


def test_the_summary_of_a_checks_only_analysis_says_what_it_skipped():
    # a checks-only analysis has no natural frequencies (it raised TypeError here); its
    # critical speeds (the Jeffcott rotor's 29.08 Hz, as the critical-speed doctest) and
    # checks are still summarised
    problem = optirotor.load_problem(ROOT / "problems" / "jeffcott.toml")
    text = analysis_summary(optirotor.analyze(problem, scope="checks"))
    assert "natural frequencies at rest: not computed ('checks'-only analysis)" in text
    assert "29.08 Hz" in text and "checks:" in text
    full = analysis_summary(optirotor.analyze(problem))
    assert "natural frequencies at rest, undamped (Hz):" in full and "29.08 Hz" in full


def test_the_summary_gives_each_critical_its_amplification_factor():
    # the literature case: the 160 Hz critical's peak is not resolved on the 1 Hz grid
    # (modal AF ~ pi / 0.00715 = 439), the 334-337 Hz crossings are critically damped
    problem = optirotor.load_problem(ROOT / "problems" / "aero_hp_rotor.toml")
    text = analysis_summary(optirotor.analyze(problem, scope="checks"))
    assert "160.22 Hz (9613 rpm, log dec 0.007, AF 439 (modal)" in text
    assert text.count("critically damped") >= 3
