"""``analyze(problem, scope="checks")``: the same checks, bit for bit, without the maps,
Campbell diagrams and modes at rest, and never written or reported as a full result."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import ROOT

import optirotor
from optirotor.reporting.html import load_source
from optirotor.results.analysis import AnalysisResult
from optirotor.spec.errors import ProblemError

PROBLEMS = ["problems/jeffcott.toml", "problems/two_disk_rotor.toml",
            "problems/aero_hp_rotor_design.toml", "benchmarks/multi_support_design.toml"]
"""Mass-spring supports with mass, realised support tables, five pedestals (each declares
checks); the K_D tables (their own Campbell and static comparison) and the log-decrement
floor are the ``variants``'."""
_ANALYSED: dict = {}


@pytest.fixture(scope="module")
def variants(tmp_path_factory) -> dict[str, Path]:
    """``stable``: jeffcott_design with ``[stability] min_log_dec`` (no bundled problem
    declares one); ``tabulated``: aero_hp_rotor (K_D tables) on two Campbell speeds instead
    of six (its own-K_D Campbell is ~20 s of its analysis; the checks do not use it), with
    an api684 band and a force limit (it declares no checks)."""
    folder = tmp_path_factory.mktemp("scope")
    text = (ROOT / "problems" / "jeffcott_design.toml").read_text()
    (folder / "stable.toml").write_text(text + "\n[stability]\nmin_log_dec = 0.05\n")
    text = (ROOT / "problems" / "aero_hp_rotor.toml").read_text()
    text = text.replace('file = "data/', f'file = "{(ROOT / "problems").as_posix()}/data/')
    fewer = text.replace("campbell_speeds_rpm = [0.0, 6000.0, 12000.0, 18000.0, 24000.0, "
                         "30000.0]", "campbell_speeds_rpm = [0.0, 30000.0]")
    assert fewer != text
    checks = ('\n[[operating_band]]\nname = "cruise"\nmin_hz = 200.0\nmax_hz = 280.0\n'
              'margin = "api684"\n\n[[force_limit]]\nbearing = "B2"\nmax_n = 500.0\n'
              'over = "range"\n')
    (folder / "tabulated.toml").write_text(fewer + checks)
    return {name: folder / f"{name}.toml" for name in ("stable", "tabulated")}


def both(path: Path) -> tuple[AnalysisResult, AnalysisResult]:
    """The full and the checks-only analysis of a problem file (each file analysed once;
    the checks-only one first, so it can lean on nothing the full one left behind)."""
    if path not in _ANALYSED:
        problem = optirotor.load_problem(path)
        quick = optirotor.analyze(problem, scope="checks")
        _ANALYSED[path] = optirotor.analyze(problem), quick
    return _ANALYSED[path]


@pytest.mark.parametrize("name", PROBLEMS + ["stable", "tabulated"])
def test_checks_scope_gives_the_full_analysis_checks_bit_for_bit(name, variants):
    full, quick = both(variants.get(name, ROOT / name))
    assert full.checks
    assert quick.scope == "checks" and full.scope == "full"
    # floats compared exactly: not two routes. analyze runs the very same calls for both
    # scopes (assemble, critical_speeds, the unbalance sweep, margin_checks,
    # log_decrement_check) on the same problem in this process and thread setting; the full
    # scope only adds _modes and _maps, which write nothing back into the model (no caches):
    # identical by construction. A checks scope that skipped or changed a stage the checks
    # use would move these numbers, not just their last bits.
    assert quick.checks == full.checks
    assert quick.passed == full.passed
    assert quick.critical_speeds_hz == full.critical_speeds_hz
    assert quick.bearing_forces == full.bearing_forces
    assert quick.unbalance_response == full.unbalance_response
    assert quick.extras["critical_speeds"] == full.extras["critical_speeds"]
    if name == "stable":
        assert [c["kind"] for c in quick.checks].count("log_decrement") == 1


@pytest.mark.parametrize("name", ["problems/jeffcott.toml", "tabulated"])
def test_checks_scope_holds_nothing_for_what_it_skipped(name, variants):
    full, quick = both(variants.get(name, ROOT / name))
    assert quick.natural_frequencies_hz is None and quick.campbell is None
    skipped = quick.extras["skipped"]
    assert "campbell" in skipped and "critical_speed_map" in skipped
    for key in skipped:  # every skipped field is one the full analysis has
        assert key in full.to_dict()
        assert key not in quick.extras
    if name == "tabulated":
        assert "campbell_running_speed_kd" in skipped
    assert set(quick.extras) == set(full.extras) - set(skipped) | {"skipped"}


def test_a_checks_only_result_is_marked_and_never_saved_or_reported(tmp_path):
    quick = optirotor.analyze(optirotor.load_problem(ROOT / "problems" / "jeffcott.toml"),
                              scope="checks")
    data = quick.to_dict()
    assert data["scope"] == "checks" and data["campbell"] is None
    assert AnalysisResult.from_dict(data).to_dict() == data
    with pytest.raises(ValueError, match="'checks'-only analysis lacks natural_freq"):
        quick.save(tmp_path / "result.json")
    assert not (tmp_path / "result.json").exists()
    written = tmp_path / "by_hand.json"  # a checks-only dict written some other way
    written.write_text(json.dumps(data))
    with pytest.raises(ProblemError, match="'checks'-only analysis"):
        load_source(written)
    assert "scope" not in optirotor.analyze(
        optirotor.load_problem(ROOT / "problems" / "jeffcott.toml")).to_dict()


def test_unknown_scope_is_refused():
    with pytest.raises(ValueError, match="scope 'maps' is not one of full, checks"):
        optirotor.analyze(optirotor.load_problem(ROOT / "problems" / "jeffcott.toml"),
                          scope="maps")


def test_optimised_design_is_reported_with_a_full_analysis(tmp_path):
    from optirotor.optimize.driver import optimize
    from optirotor.results.optimization import save

    out = optimize(optirotor.load_problem(ROOT / "problems" / "jeffcott_design.toml"))
    assert all(r["result"].scope == "checks" for r in out["runs"] if r is not out["best"])
    assert out["best"]["result"].scope == "full" and out["before"].scope == "full"
    save(out, tmp_path)
    after = AnalysisResult.load(tmp_path / "analysis_after.json")
    assert after.scope == "full" and after.campbell is not None
    assert "critical_speed_map" in after.extras
