"""Bearings and seals whose coefficients depend on rotor speed: each analysis at the
coefficients of the rotor speed W, through the same terms (optirotor.model.kd) as the
supports' K_D.

Tiers: a constant table must reproduce the constant bearing; a Jeffcott rotor on bearings
that stiffen with speed must put its critical where W = f(k(W)) (closed form, solved by
brentq); ROSS 3.1.0 golden results for a rotor with speed-dependent cross-coupled bearings
and a seal (tests/ross/make_golden_speed.py); and the loader's refusals.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from builders import STEEL, assert_campbell_matches, rotor_data, section, segment
from scipy.optimize import brentq

import optirotor
from optirotor.elements.bearing import SpeedTable
from optirotor.methods.critical import critical_speeds
from optirotor.methods.modal import modal_analysis
from optirotor.methods.scan import ROOT_TOLERANCE
from optirotor.methods.unbalance import dynamic_stiffness_matrices, unbalance_sweep
from optirotor.methods.whirl import major_semi_axis
from optirotor.model.kd import FREQUENCY, CoefficientBlock, KDTerms
from optirotor.results.analysis import AnalysisResult
from optirotor.spec.errors import ProblemError
from optirotor.spec.loader import load_problem, problem_from_dict

ROSS = Path(__file__).parent / "ross"
SAME_MODEL = 1e-6
"""The golden tests' tolerance (tests/test_ross_crosscheck.py): both codes solve one model."""


def _rotor(bearings, seals=(), speed_range_hz=(0.0, 120.0), **tables):
    """A two-bearing rotor with a disk at midspan, as a problem dictionary."""
    data = rotor_data([segment(1.0, 0.05, 10)],
                      disks=[{"name": "disk", "position": 0.5, "mass": 30.0, "Id": 0.3,
                              "Ip": 0.5}],
                      bearings=bearings, unbalances=[{"disk": "disk", "magnitude": 1e-4}],
                      speed_range_hz=speed_range_hz, step_hz=0.5,
                      analysis_extra={"campbell_speeds_hz": [0.0, 30.0, 70.0, 110.0]},
                      **tables)
    if seals:
        data["seal"] = list(seals)
    return data


CONSTANT = {"isotropic": {"k": 3e7, "c": 800.0},
            "cross-coupled": {"kxx": 3e7, "kyy": 4e7, "kxy": 5e6, "kyx": -4e6, "cxx": 800.0,
                              "cyy": 900.0, "cxy": 50.0, "cyx": -50.0, "mxx": 0.2,
                              "myy": 0.3}}


def _bearings(coefficients, speeds_hz=None):
    table = {} if speeds_hz is None else {"speed_hz": list(speeds_hz)}
    return [{"name": name, "position": z, **coefficients, **table}
            for name, z in (("B1", 0.0), ("B2", 1.0))]


@pytest.mark.parametrize("kind", list(CONSTANT))
def test_a_constant_table_gives_the_constant_bearings_results(kind):
    """The same value at every speed is the constant bearing. The model at each speed holds
    the same matrices (the table's change from rest is exactly 0), so the modes and the
    Campbell diagram are equal to the bit; the critical speeds come from the scan (the
    constant model from Newton), equal to the scan's root tolerance; the response of the
    isotropic rotor is solved on both planes (the constant one in complex coordinates), equal
    to rounding amplified by the resonance (AF ~ 2400 here: 6e-11)."""
    table = optirotor.analyze(problem_from_dict(
        _rotor(_bearings(CONSTANT[kind], [0.0, 40.0, 80.0, 120.0])), "<t>")).to_dict()
    plain = optirotor.analyze(problem_from_dict(_rotor(_bearings(CONSTANT[kind])),
                                                "<t>")).to_dict()
    assert table["natural_frequencies_hz"] == plain["natural_frequencies_hz"]
    assert table["campbell"] == plain["campbell"]
    assert len(table["critical_speeds_hz"]) == len(plain["critical_speeds_hz"]) == 1
    np.testing.assert_allclose(table["critical_speeds_hz"], plain["critical_speeds_hz"],
                               rtol=0, atol=ROOT_TOLERANCE * 120.0)
    for name, curve in plain["unbalance_response"]["amplitude_m"].items():
        np.testing.assert_allclose(table["unbalance_response"]["amplitude_m"][name], curve,
                                   rtol=1e-9)
    for name, curve in plain["bearing_forces"]["amplitude_n"].items():
        np.testing.assert_allclose(table["bearing_forces"]["amplitude_n"][name], curve,
                                   rtol=1e-9)
    assert table["warnings"] == plain["warnings"] == []


LIGHT_RHO = 0.1
"""Shaft density of the Jeffcott test, kg/m^3: 7.1e-5 kg of shaft against the 10 kg disk,
taken into the closed form at first order (as tests/test_closed_forms.py does)."""


def jeffcott_hz(k_bearing: float, length: float = 1.0, diameter: float = 0.03,
                disk_mass: float = 10.0) -> float:
    """First natural frequency of a midspan disk on a light uniform shaft and two bearings
    k_b: 1 / (2 k_b) + L^3 / (48 E I) of flexibility per unit load at the disk, the shaft's
    mass at first order (Rayleigh's quotient on the static deflection shape)."""
    area, inertia = section(diameter)
    d_b, d_s = 1.0 / (2.0 * k_bearing), length**3 / (48.0 * STEEL["E"] * inertia)
    a, b = d_b / (d_b + d_s), d_s / (d_b + d_s)
    shaft = LIGHT_RHO * area * length * (a * a + 2 * a * b * 5 / 8 + b * b * 17 / 35)
    return math.sqrt(1.0 / ((d_b + d_s) * (disk_mass + shaft))) / (2 * math.pi)


def test_jeffcott_on_bearings_stiffening_with_speed_meets_the_closed_form():
    """Bearings of stiffness k(W) rising tenfold over the range: the critical is the W with
    W = f(k(W)), f the Jeffcott frequency (no damping, no gyroscopics: f does not depend on
    W otherwise). Solved by brentq on the closed form with the table's own k(W), and on the
    model's forward frequency at W computed apart from the scan (modal_analysis, in complex
    coordinates, bearings at k(W)). The scan's root tolerance (1e-10 of the top speed,
    5e-9 Hz) is not what limits either: the light shaft's spectrum spans 25 Hz to 26 kHz,
    and the two eigen-solves (both planes, and complex coordinates) round its lowest root
    differently by 1e-9 (its gyroscopic forward/backward split is 4e-8 Hz, computed as
    3.9e-8 and 4.9e-8): measured 1.2e-9 from the second, asserted to 1e-8. The closed form
    leaves out the shaft's rotary inertia and gyroscopics (2e-9) and its mass beyond first
    order: measured 8e-10, asserted to its 1e-7 as in tests/test_closed_forms.py. A constant
    k would put the critical at 18.4 or 29.1 Hz."""
    light = {"light": {"E": STEEL["E"], "rho": LIGHT_RHO, "G": STEEL["G"]}}
    speeds, stiffness = [0.0, 10.0, 20.0, 30.0, 40.0, 50.0], [1e5, 1.5e5, 2.5e5, 4.5e5, 7e5, 1e6]
    bearings = [{"name": n, "position": z, "speed_hz": speeds, "k": stiffness}
                for n, z in (("A", 0.0), ("B", 1.0))]
    problem = problem_from_dict(rotor_data(
        [segment(1.0, 0.03, 8, "light")], disks=[{"name": "disk", "position": 0.5,
                                                 "mass": 10.0, "Id": 0.0, "Ip": 0.0}],
        bearings=bearings, materials=light, element="euler_bernoulli",
        speed_range_hz=(0.0, 50.0), step_hz=0.5), "<t>")
    model = optirotor.assemble(problem)
    found, warnings = critical_speeds(model, (0.0, 50.0), 0.5)
    assert not warnings and len(found) == 1
    k_of = problem.bearings[0].coefficients

    def closed_form(speed):
        return jeffcott_hz(float(k_of(speed)[0])) - speed

    def forward_mode(speed):  # the model's own: its forward whirl at W (complex coordinates)
        modes = modal_analysis(model, speed, damped=False, modes=4)
        return next(f for f, w in zip(modes.damped_hz, modes.whirl, strict=True)
                    if w == "forward") - speed

    exact = brentq(closed_form, 1.0, 49.0, xtol=1e-13, rtol=1e-15)
    own = brentq(forward_mode, 1.0, 49.0, xtol=1e-13, rtol=1e-15)
    assert found[0].speed_hz == pytest.approx(own, rel=1e-8)
    assert found[0].speed_hz == pytest.approx(exact, rel=1e-7)
    assert 20.0 < exact < 28.0  # between the constant-k criticals, far from both


def _golden():
    golden = json.loads((ROSS / "golden" / "speed_bearings.json").read_text())
    model = optirotor.assemble(optirotor.load_problem(ROSS / "speed_bearings.toml"))
    return golden, model


def test_ross_interpolates_the_tables_as_we_do():
    """ROSS 3.1.0's BearingCoefficient interpolates a speed table with
    scipy.interpolate.PchipInterpolator along the speed axis (rad/s) and continues it beyond
    the ends linearly with the end slopes (its _AxisInterpolator; two-point tables linearly,
    which PCHIP with two points also is). SpeedTable does the same on the speed in Hz
    (PCHIP is invariant under scaling the axis) with outside = "linear", so the two agree
    to rounding at table speeds, between them and below the table (0, 16.7, 20 Hz)."""
    golden, model = _golden()
    tables = {e.name: e.coefficients for e in model.problem.bearings + model.problem.seals}
    speeds = np.array(golden["coefficients_at_hz"])
    order = ["kxx", "kxy", "kyx", "kyy", "cxx", "cxy", "cyx", "cyy", "mxx", "myy"]
    for name, columns in golden["ross_coefficients"].items():
        ours = tables[name](speeds)
        for j, key in enumerate(order):
            np.testing.assert_allclose(ours[:, j], columns[key], rtol=1e-12, atol=1e-9)


def test_ross_natural_frequencies_at_rest():
    golden, model = _golden()
    np.testing.assert_allclose(model.mesh.nodes_z, golden["nodes_z_m"], atol=1e-12)
    expected = golden["natural_frequencies_hz"]
    ours = modal_analysis(model, 0.0, damped=False, modes=len(expected)).natural_hz
    np.testing.assert_allclose(ours, expected, rtol=SAME_MODEL)
    np.testing.assert_allclose(ours, golden["ross_run_modal_zero_speed_undamped_wn_hz"],
                               rtol=SAME_MODEL)


def test_ross_campbell_at_speeds_between_and_below_the_table_points():
    """ROSS run_modal at 0, 1000 (below the table: extrapolated), 3000, 5500, 9300 rpm
    (between table points) and 8000 rpm (a table point)."""
    golden, model = _golden()
    assert all("natural_hz" in row for row in golden["campbell"])
    assert_campbell_matches(model, golden["campbell"], SAME_MODEL)


def test_ross_critical_speeds():
    """The golden criticals are the forward crossings of the j-th damped frequency on ROSS's
    M(W), K(W), C(W), G confirmed by its k-th-forward-mode cross-check (see the golden
    file's critical_speeds_note: a pair of overdamped roots turning underdamped near 42 Hz
    makes the j-th branch jump twice; our scan reports no crossing there either)."""
    golden, model = _golden()
    settings = model.problem.analysis
    found, warnings = critical_speeds(model, settings.speed_range_hz, settings.speed_step_hz)
    assert not warnings
    np.testing.assert_allclose([c.speed_hz for c in found], golden["critical_speeds_hz"],
                               rtol=SAME_MODEL)


STIFFENING = {"kxx": [2e7, 3e7, 4e7, 5e7], "kyy": [3e7, 4e7, 5e7, 6e7],
              "kxy": [0.0, 2e6, 4e6, 6e6], "kyx": [0.0, -2e6, -4e6, -6e6],
              "cxx": [900.0, 800.0, 700.0, 600.0], "cyy": [1000.0, 900.0, 800.0, 700.0]}
"""Anisotropic bearings stiffening with speed, their cross-coupling growing with it (at
0, 40, 80, 120 Hz)."""


def _the_two_routes(monkeypatch):
    """(the fast route's criticals, the scan's) on the rotor on STIFFENING bearings, the
    fast route run with the scan disabled."""
    from optirotor.methods import critical

    model = optirotor.assemble(problem_from_dict(
        _rotor(_bearings(STIFFENING, [0.0, 40.0, 80.0, 120.0])), "<t>"))
    settings = model.problem.analysis
    args = (model, settings.speed_range_hz, settings.speed_step_hz)
    scanned, _ = critical.scan_critical_speeds(*args)
    with monkeypatch.context() as patch:
        patch.setattr(critical, "scan_critical_speeds", lambda *a, **k: pytest.fail(
            "the secant route fell back to the scan"))
        fast, warnings = critical.critical_speeds(*args)
    assert not warnings
    return args, [c.speed_hz for c in fast], [c.speed_hz for c in scanned]


def test_the_secant_route_finds_the_scans_criticals(monkeypatch):
    """The count-verified secants from the seeds at rest answer on their own (no scan) and
    give the scan's criticals: both end when a step is below ROOT_TOLERANCE of the top
    speed, so they agree to a few times that (asserted to 1e-8 relative). (The ROSS golden
    rotor goes to the scan: a pair of its overdamped roots turns underdamped near 42 Hz
    and changes the count of forward modes below 1X without a crossing.)"""
    _, fast, scanned = _the_two_routes(monkeypatch)
    assert len(fast) == len(scanned) >= 1
    np.testing.assert_allclose(fast, scanned, rtol=1e-8)


def test_a_critical_the_seeds_miss_is_found_by_the_scan(monkeypatch):
    """Without the seed of the critical, the counts at the ends of the range see it and the
    range goes to the scan: the same critical as with every seed."""
    from optirotor.methods import critical

    args, every, _ = _the_two_routes(monkeypatch)
    seeds = critical.undamped_critical_speeds
    monkeypatch.setattr(critical, "undamped_critical_speeds",
                        lambda *a, **k: [s for s in seeds(*a, **k)
                                         if abs(s - every[0]) > 0.3 * every[0]])
    scans = []
    scan = critical.scan_critical_speeds
    monkeypatch.setattr(critical, "scan_critical_speeds",
                        lambda *a, **k: scans.append(1) or scan(*a, **k))
    found = [c.speed_hz for c in critical.critical_speeds(*args)[0]]
    assert scans and found == pytest.approx(every, rel=1e-8)


@pytest.mark.parametrize("case", ["stiffening", "golden"])
def test_a_count_from_below_is_the_full_calls_lowest_modes(case):
    """ForwardModes counted from below classifies the roots from the lowest up, each vector
    by inverse iteration on the pencil at its eigenvalue, until three forward modes lie
    above 1X: those modes are the full call's lowest (eigenvalues of the same matrix by
    another LAPACK driver: 1e-9 relative; fractions to 1e-6, the inverse iteration's
    residue after three steps being far below), and so is the count below 1X."""
    from optirotor.methods.forward import ABOVE_1X, ForwardModes

    model = _golden()[1] if case == "golden" else optirotor.assemble(problem_from_dict(
        _rotor(_bearings(STIFFENING, [0.0, 40.0, 80.0, 120.0])), "<t>"))
    modes = ForwardModes(model)
    for speed in np.linspace(0.0, model.problem.analysis.speed_range_hz[1], 7):
        lowest = modes(speed)
        modes.COUNT_FROM_TOP = True  # the full call
        full = modes(speed)
        modes.COUNT_FROM_TOP = False
        n = len(lowest[0])
        assert np.sum(lowest[0] > speed) == min(ABOVE_1X, np.sum(full[0] > speed))
        np.testing.assert_allclose(lowest[0], full[0][:n], rtol=1e-9)
        np.testing.assert_allclose(lowest[1], full[1][:n], rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(lowest[2], full[2][:n], atol=1e-6)


@pytest.mark.parametrize("case", ["stiffening", "golden"])
def test_the_mode_a_secant_follows_is_the_full_solves(case, monkeypatch):
    """The shape a seed's iteration follows and the mode most like it at each step come
    from the roots near 1X alone (eigenvalues, vectors by inverse iteration): the same
    mode as from the full eigen-solve with vectors (MAC 1 to 1e-9, frequency to 1e-9
    relative, as the roots of one matrix by two LAPACK drivers)."""
    from optirotor.methods.forward import ForwardModes, mac

    model = _golden()[1] if case == "golden" else optirotor.assemble(problem_from_dict(
        _rotor(_bearings(STIFFENING, [0.0, 40.0, 80.0, 120.0])), "<t>"))
    near, full = ForwardModes(model), ForwardModes(model)
    monkeypatch.setattr(full, "_near", lambda *a: None)
    for speed in np.linspace(10.0, model.problem.analysis.speed_range_hz[1], 5):
        shape = near.nearest_shape(speed)
        assert mac(shape, full.nearest_shape(speed)[:, None])[0] == pytest.approx(1, abs=1e-9)
        ours, theirs = near.most_like(speed, shape), full.most_like(speed, shape)
        assert ours[0] == pytest.approx(theirs[0], rel=1e-9)
        assert mac(ours[3], theirs[3][:, None])[0] == pytest.approx(1, abs=1e-9)


def test_ross_unbalance_response():
    """ROSS run_unbalance_response at 20 Hz (below the table), 50 and 150 Hz (between
    table points) and 100 Hz (a table point), at the disks, journals and the pedestal."""
    golden, model = _golden()
    reference = golden["unbalance_response"]
    sweep = unbalance_sweep(model, np.array(reference["frequencies_hz"]))
    for point in reference["points"]:
        x_ref = np.array(point["x_re"]) + 1j * np.array(point["x_im"])
        y_ref = np.array(point["y_re"]) + 1j * np.array(point["y_im"])
        dofs = model.dofs.support(point["name"]) if point["kind"] == "support" \
            else model.dofs.translation(model.mesh.node_at(point["z_m"]))
        x, y = sweep.displacement[:, dofs].T
        scale = np.max(np.abs(np.r_[x_ref, y_ref]))
        np.testing.assert_allclose(x, x_ref, atol=SAME_MODEL * scale)
        np.testing.assert_allclose(y, y_ref, atol=SAME_MODEL * scale)
        np.testing.assert_allclose(major_semi_axis(x, y), major_semi_axis(x_ref, y_ref),
                                   rtol=SAME_MODEL)


def test_every_analysis_takes_the_coefficients_at_the_rotor_speed():
    """The unbalance solve's dynamic stiffness at W is that of the model at W (every block
    added through KDTerms), and the bearing force uses the coefficients at W."""
    _, model = _golden()
    speeds = np.array([25.0, 80.0, 160.0])
    Z = dynamic_stiffness_matrices(model, 2 * math.pi * speeds)
    for i, f in enumerate(speeds):
        at = model.at_spin(f)
        assert not at.speed_dependent and at.problem.seals[0].coefficients is None
        np.testing.assert_allclose(Z[i], dynamic_stiffness_matrices(at, np.array([2 * math.pi
                                                                                  * f]))[0],
                                   rtol=0, atol=1e-6 * np.abs(Z[i]).max())
    sweep = unbalance_sweep(model, speeds)
    for name in ("B1", "B2", "seal1"):
        table = next(e for e in model.problem.bearings + model.problem.seals
                     if e.name == name).coefficients
        K, C, M = table.matrices(speeds)
        w = 2 * math.pi * speeds[:, None, None]
        relative = sweep.displacement[:, model.journal(name)]
        if name == "B2":
            relative = relative - sweep.displacement[:, model.dofs.support("S1")]
        expected = np.einsum("fij,fj->fi", K + 1j * w * C - w**2 * M, relative)
        np.testing.assert_allclose(sweep.bearing_force[name], expected, rtol=1e-12)


def test_kd_terms_evaluate_blocks_at_their_own_argument():
    """A block evaluated at the whirl frequency takes ``frequency_hz``, one at the rotor
    speed ``speed_hz``; a plane or reduced model cannot carry blocks (``on`` refuses)."""
    table = SpeedTable(np.array([0.0, 100.0]), np.array([[1.0] + [0.0] * 9,
                                                          [3.0] + [0.0] * 9]), "hold")
    rest = (np.array([[1.0, 0.0], [0.0, 0.0]]), np.zeros((2, 2)), np.zeros((2, 2)))
    zeros = np.zeros((2, 2))
    for argument, expected in ((FREQUENCY, 2.0), ("speed", 1.5)):
        terms = KDTerms(blocks=(CoefficientBlock("B", (0, 1), table, rest, argument),))
        _, K, _ = terms.evaluate(zeros, np.diag([1.0, 0.0]), zeros, 50.0, speed_hz=25.0)
        assert K[0, 0] == pytest.approx(expected)
        with pytest.raises(ValueError, match="blocks"):
            terms.on([0])


def test_at_rest_a_refuse_table_holds_its_lowest_speed_and_warns():
    """A "refuse" table from 40 Hz with a speed range from 40 Hz: the modes at rest take its
    values at 40 Hz (the result says so); every other analysis stays inside the table."""
    bearings = _bearings({"k": [3e7, 4e7, 5e7], "c": 800.0}, [40.0, 80.0, 120.0])
    data = _rotor(bearings, speed_range_hz=(40.0, 120.0))
    data["analysis"]["campbell_speeds_hz"] = [0.0, 50.0]
    problem = problem_from_dict(data, "<t>")
    result = optirotor.analyze(problem)
    held = problem_from_dict(_rotor(_bearings({"k": 3e7, "c": 800.0}),
                                    speed_range_hz=(40.0, 120.0)), "<t>")
    assert result.natural_frequencies_hz == modal_analysis(
        optirotor.assemble(held), 0.0, damped=False, modes=12).natural_hz
    assert any("lowest speed 2400 rpm" in w and "'B1'" in w for w in result.extras["warnings"])
    with pytest.raises(ProblemError, match="outside the table") as info:
        modal_analysis(optirotor.assemble(problem), 20.0)
    assert (info.value.table, info.value.field) == ("bearing[1]", "speed_hz")


def test_the_map_carries_the_bearing_curves_and_the_result_file_holds_them(tmp_path):
    _, model = _golden()
    result = optirotor.analyze(model.problem)
    curves = result.extras["critical_speed_map"]["bearing_stiffness_curves"]
    assert set(curves) == {"B1", "B2"}
    table = model.problem.bearings[0].coefficients
    assert curves["B1"]["kxx_n_per_m"] == table(np.array(curves["B1"]["speed_hz"]))[:, 0].tolist()
    assert result.extras["speed_tables"]["seal1"]["kind"] == "seal"
    assert [s["name"] for s in result.extras["model"]["seals"]] == ["seal1"]
    assert "seal1" in result.bearing_forces["peak_n"]
    path = tmp_path / "result.json"
    result.save(path)
    again = AnalysisResult.from_dict(json.loads(path.read_text()))
    assert again.extras["critical_speed_map"]["bearing_stiffness_curves"] == curves


def test_csv_table_equals_the_arrays(tmp_path):
    rows = [(2000.0, 2.0e7, 2.0e6, -1.5e6, 3.0e7, 4.0e4, 1.0e3, -1.0e3, 5.0e4),
            (4000.0, 2.6e7, 4.5e6, -4.0e6, 3.5e7, 3.4e4, 1.5e3, -1.5e3, 4.3e4),
            (6000.0, 3.1e7, 7.0e6, -6.5e6, 4.1e7, 3.0e4, 1.8e3, -1.8e3, 3.8e4)]
    header = "speed_rpm,kxx,kxy,kyx,kyy,cxx,cxy,cyx,cyy"
    (tmp_path / "b1.csv").write_text(header + "\n" + "\n".join(
        ",".join(f"{v:g}" for v in row) for row in rows) + "\n")
    names = header.split(",")
    arrays = {key: [row[j] for row in rows] for j, key in enumerate(names)}
    inline = {"name": "B1", "position": 0.0, "outside": "hold", **arrays}
    from_file = {"name": "B1", "position": 0.0, "outside": "hold",
                 "coefficients": {"file": "b1.csv"}}
    other = {"name": "B2", "position": 1.0, "k": 3e7}
    a = problem_from_dict(_rotor([inline, other]), "<t>").bearings[0].coefficients
    b = problem_from_dict(_rotor([from_file, other]), str(tmp_path / "p.toml")
                          ).bearings[0].coefficients
    np.testing.assert_array_equal(a.speed_hz, b.speed_hz)
    np.testing.assert_array_equal(a.values, b.values)


def test_a_single_value_cannot_replace_a_speed_table_in_the_optimiser():
    """A bearing given against speed carries its scales as design variables (every speed's
    coefficients times the factor: tests/test_speed_dependent_design.py); one value of a
    coefficient would replace its table, and is refused naming the variable."""
    from optirotor.optimize.design import affine_model, set_value

    data = _rotor(_bearings({"k": [3e7, 4e7], "c": 800.0}, [0.0, 120.0]),
                  optimize={"objective": "max_margin",
                            "variable": [{"target": "bearing.B1.c", "lower": 100.0,
                                          "upper": 1e4}]})
    problem = problem_from_dict(data, "<t>")
    with pytest.raises(ProblemError, match="given against rotor speed") as info:
        affine_model(problem, ["bearing.B1.c"])
    assert info.value.table == "optimize.variable[1]" and "bearing B1" in str(info.value)
    with pytest.raises(ProblemError, match="given against rotor speed"):
        set_value(problem, "bearing.B1.k", 1e7)
    model = affine_model(problem, ["bearing.B1.c_scale"])  # a scale is a design variable
    assert model.speed_dependent


BAD = {
    "lengths": ({"kxy": [1.0, 2.0]}, "bearing[1]", "kxy", "has 2 values but speed_hz gives 3"),
    "not-increasing": ({"speed_hz": [0.0, 80.0, 80.0]}, "bearing[1]", "speed_hz",
                       "strictly increase"),
    "outside-refused": ({"speed_hz": [10.0, 60.0, 120.0]}, "bearing[1]", "speed_hz",
                        "covers 600-7200 rpm but the analysis needs 0-7200 rpm"),
    "negative-bearing-stiffness": ({"kxx": [3e7, -1e6, 3e7], "kyy": 3e7}, "bearing[1]", "kxx",
                                   "direct stiffness must be >= 0"),
    "unknown-key": ({"kzz": 1.0}, "bearing[1]", "kzz", "not a known field"),
    "unknown-outside-rule": ({"outside": "clamp"}, "bearing[1]", "outside", "valid: 'refuse'"),
    "linear-below-zero": ({"speed_hz": [10.0, 60.0, 120.0], "k": [1e6, 3e7, 4e7],
                           "outside": "linear"}, "bearing[1]", "outside",
                          "extrapolates kxx to"),
}


@pytest.mark.parametrize("change", list(BAD))
def test_bad_speed_tables_are_refused_naming_file_table_and_field(change):
    edit, table, field, reason = BAD[change]
    first = {"name": "B1", "position": 0.0, "speed_hz": [0.0, 60.0, 120.0],
             "k": [3e7, 3.5e7, 4e7], "c": 800.0}
    for key in edit:  # an edit of kxx or k replaces the isotropic k
        if key in ("kxx", "kyy"):
            first.pop("k", None)
    first.update(edit)
    with pytest.raises(ProblemError, match=reason) as info:
        problem_from_dict(_rotor([first, {"name": "B2", "position": 1.0, "k": 3e7}]), "p.toml")
    assert (info.value.file, info.value.table, info.value.field) == ("p.toml", table, field)


def test_seals_may_have_negative_direct_stiffness_but_sit_at_a_node():
    seal = {"name": "S", "position": 0.5, "speed_hz": [0.0, 120.0], "kxx": [-1e5, -4e5],
            "kyy": -2e5, "kxy": [1e5, 5e5], "kyx": [-1e5, -5e5]}
    problem = problem_from_dict(_rotor(_bearings({"k": 3e7}), seals=[seal]), "<t>")
    assert problem.seals[0].stiffness[0][0] == -1e5
    with pytest.raises(ProblemError, match="not a node of the shaft mesh") as info:
        problem_from_dict(_rotor(_bearings({"k": 3e7}), seals=[{**seal, "position": 0.55}]),
                          "p.toml")
    assert (info.value.table, info.value.field) == ("seal[1]", "position")
    with pytest.raises(ProblemError, match="already used by bearing") as info:
        problem_from_dict(_rotor(_bearings({"k": 3e7}), seals=[{**seal, "name": "B1"}]),
                          "p.toml")
    assert (info.value.table, info.value.field) == ("seal[1]", "name")


def test_coefficient_files_follow_the_table_rules(tmp_path):
    inside = tmp_path / "case"
    inside.mkdir()
    (inside / "wrong.csv").write_text("speed_rpm,kxx\n0,1\n")
    (inside / "text.csv").write_text("speed_rpm,kxx,kxy,kyx,kyy,cxx,cxy,cyx,cyy\n"
                                     "0,1,0,0,1,0,0,0,0\n60,secret,0,0,1,0,0,0,0\n")
    for name, reason in (("wrong.csv", "line 1: the header must be"),
                         ("text.csv", "line 3: the kxx cell is not a number"),
                         ("../elsewhere.csv", "points outside the problem file's folder")):
        body = {"name": "B1", "position": 0.0, "coefficients": {"file": name}}
        with pytest.raises(ProblemError, match=reason) as info:
            problem_from_dict(_rotor([body, {"name": "B2", "position": 1.0, "k": 3e7}]),
                              str(inside / "p.toml"))
        assert "secret" not in str(info.value)


def test_cli_exits_2_on_a_bad_speed_table(tmp_path):
    text = (ROSS / "speed_bearings.toml").read_text().replace(
        "kxy = [2.0e6, 4.5e6, 7.0e6, 9.0e6, 1.1e7]", "kxy = [2.0e6, 4.5e6]")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    script = Path(sys.executable).with_name("optirotor")
    command = [str(script)] if script.exists() else [sys.executable, "-m", "optirotor.cli"]
    run = subprocess.run([*command, "analyze", str(path)], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 2
    assert run.stderr.startswith(f"error: {path}: [bearing[1]] field 'kxy': has 2 values")
    assert "Traceback" not in run.stderr
    with pytest.raises(ProblemError):
        load_problem(path)
