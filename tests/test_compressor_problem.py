"""problems/compressor_tilting_pad.toml, the bundled industrial rotor: what it holds, and its
committed analysis (results/compressor_tilting_pad.json, `python results/make_results.py`)
against the critical-speed definition on the current code.

The full analysis takes about ten seconds (a state space per speed it solves: bearings and
seals change with speed; tests/test_report_review.py runs it), so these tests check the
committed result with a few eigen-solves instead of repeating it: each critical W is a root
of the definition (a forward damped frequency of the model at spin W equals W), and the
count of forward modes below 1X across the range equals the number of criticals (a lost or
extra critical changes it).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from builders import assert_campbell_matches
from conftest import ROOT

import optirotor
from optirotor.methods.forward import ForwardModes

PROBLEM = ROOT / "problems" / "compressor_tilting_pad.toml"
RESULT = ROOT / "results" / "compressor_tilting_pad.json"


@pytest.fixture(scope="module")
def problem():
    return optirotor.load_problem(PROBLEM)


@pytest.fixture(scope="module")
def model(problem):
    return optirotor.assemble(problem)


def test_it_is_an_industrial_rotor_with_speed_dependent_anisotropic_bearings(problem, model):
    assert model.dofs.size >= 200  # lateral dofs
    impellers = [d for d in problem.disks if d.name.startswith("impeller")]
    assert len(impellers) == 6
    for bearing in problem.bearings:
        table = bearing.coefficients
        assert table is not None and len(table.speed_hz) >= 4
        K, C, _ = table.matrices(table.speed_hz)
        assert np.all(K[:, 0, 0] < K[:, 1, 1])  # anisotropic: the load direction stiffer
        assert np.all(np.diff(K[:, 0, 0]) > 0) and np.all(np.diff(C[:, 0, 0]) < 0)
    assert len(problem.seals) == 2
    for seal in problem.seals:
        K, _, _ = seal.coefficients.matrices(seal.coefficients.speed_hz)
        assert np.all(K[:, 0, 1] > 0) and np.allclose(K[:, 1, 0], -K[:, 0, 1])  # kyx = -kxy
    assert [b.margin for b in problem.operating_bands] == ["api684"]
    assert len(problem.force_limits) == 2 and problem.min_log_dec == 0.1


@pytest.fixture(scope="module")
def committed():
    return json.loads(RESULT.read_text())


def test_each_committed_critical_is_a_root_of_the_definition(model, committed):
    # the scan refines each crossing of a forward damped frequency with 1X to 1e-10 of the
    # range (brentq's xtol); the frequency moves with W at a slope below 1, so the root's
    # residual f(W) - W is below that too: 1e-8 relative is the committed JSON's rounding
    # of a float with margin, while a critical of another mode or a stale file is off by Hz
    modes = ForwardModes(model)
    speeds = [c["speed_hz"] for c in committed["critical_speeds"]]
    assert len(speeds) >= 2
    for w in speeds:
        frequencies, _, _ = modes(w)
        assert np.min(np.abs(frequencies - w)) <= 1e-8 * w


def test_the_forward_modes_below_1x_count_the_committed_criticals(problem, model, committed):
    # N(W): forward modes whose damped frequency is below W, at W. Each critical in the
    # range adds one (a frequency falls below 1X as W passes it); these rotors have no
    # mode crossing back, so N(top) - N(bottom) is the number of criticals
    modes = ForwardModes(model)
    lo, hi = problem.analysis.speed_range_hz
    below = [int(np.sum(modes(w)[0] < w)) for w in (max(lo, 1.0), hi)]
    assert below[1] - below[0] == len(committed["critical_speeds"])


def test_the_committed_verdicts_are_the_rules(problem, committed):
    # api684 from each critical's AF, the force caps, the log-decrement floor at MCS
    from optirotor.methods.checks import api684_required

    (band,) = problem.operating_bands
    by_hz = {c["speed_hz"]: c for c in committed["critical_speeds"]}
    for check in committed["checks"]:
        if check["kind"] == "separation_margin":
            critical = by_hz[check["critical_hz"]]
            below = critical["speed_hz"] < band.min_hz
            assert check["required"] == api684_required(critical["amplification_factor"],
                                                        below)
            assert check["passed"] == (check["value"] >= check["required"]
                                       or critical["critically_damped"])
        elif check["kind"] == "bearing_force":
            assert check["passed"] == (check["value"] <= check["required"] == 3000.0)
        else:
            assert check["kind"] == "log_decrement"
            assert check["passed"] == (check["value"] >= check["required"] == 0.1)


def test_the_bearing_map_overlays_each_bearings_stiffness_against_speed(problem, committed):
    # the map's kxx(N), kyy(N) curves are the tables' PCHIP at the map's speeds
    from optirotor import plotting
    from optirotor.results.analysis import AnalysisResult

    result = AnalysisResult.load(RESULT)
    figure = plotting.critical_speed_map_figure(result)
    lines = {line.get_label(): line for line in figure.axes[0].get_lines()}
    for bearing in problem.bearings:
        line = lines[f"{bearing.name} kxx(N)"]
        speed = np.asarray(line.get_ydata(), dtype=float)
        drawn = speed > 0  # N = 0 cannot be drawn on the log axis
        assert drawn.sum() >= len(speed) - 1
        K, _, _ = bearing.coefficients.matrices(speed[drawn])
        np.testing.assert_allclose(np.asarray(line.get_xdata())[drawn], K[:, 0, 0],
                                   rtol=1e-12)
        assert f"{bearing.name} kyy(N)" in lines


GOLDEN = ROOT / "tests" / "ross" / "golden" / "compressor_tilting_pad.json"
SAME_MODEL = 1e-6
"""The golden tests' tolerance (tests/test_ross_crosscheck.py): both codes solve one model."""


def _linear(tmp_path):
    """The problem with its tables continued linearly: ROSS's extrapolation, which the golden
    file was made with (tests/ross/make_golden_compressor.py)."""
    text = PROBLEM.read_text()
    assert 'outside = "hold"' in text
    path = tmp_path / "linear.toml"
    path.write_text(text.replace('outside = "hold"', 'outside = "linear"'))
    return optirotor.load_problem(path)


def test_ross_campbell_at_two_running_speeds(tmp_path):
    # ROSS 3.1.0 run_modal at 6000 and 10,000 rpm (inside the tables: hold and linear agree)
    golden = json.loads(GOLDEN.read_text())
    assert "natural_hz" not in golden["campbell"][0]  # damped frequencies and log decs
    assert_campbell_matches(optirotor.assemble(_linear(tmp_path)), golden["campbell"],
                            SAME_MODEL)

def test_the_committed_criticals_inside_the_tables_are_rosss(committed, problem):
    # the bundled file holds its tables' end values above 13,000 rpm, ROSS continues them
    # linearly: the criticals inside the tables' speeds are the same roots in both
    golden = json.loads(GOLDEN.read_text())
    top = max(max(b.coefficients.speed_hz) for b in problem.bearings)
    ours = [c["speed_hz"] for c in committed["critical_speeds"] if c["speed_hz"] < top]
    theirs = [w for w in golden["critical_speeds_hz"] if w < top]
    assert len(ours) == len(theirs) >= 1
    np.testing.assert_allclose(ours, theirs, rtol=SAME_MODEL)
