"""Design variables on real bearings: ``bearing.NAME.k_scale`` / ``c_scale`` (a factor on the
bearing's whole stiffness or damping matrix as written) and ``bearing.NAME.kxx`` / ``kyy``
(one direct term), on anisotropic and cross-coupled bearings.

Exact derivatives against central differences, a closed-form Jeffcott critical under a
scale, the written design re-read, and the refusals.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from builders import bearing, central_differences, rotor_problem, segment
from conftest import ROOT

import optirotor
from optirotor.cli import main
from optirotor.optimize.design import affine_model, get_value, set_value, with_values
from optirotor.optimize.driver import optimize
from optirotor.optimize.sensitivity import damped_forward_criticals, forward_criticals
from optirotor.optimize.statement import transcribe
from optirotor.results.optimization import save
from optirotor.spec.errors import ProblemError
from optirotor.spec.writer import with_values as write_values

DESIGN = ROOT / "problems" / "jeffcott_design.toml"
B2_ISOTROPIC = 'name = "B2"\nposition = 1.0\nk = 5.0e6\nc = 100.0'
B2_CROSS_COUPLED = ('name = "B2"\nposition = 1.0\nkxx = 5.0e6   # direct, x\nkyy = 3.0e6\n'
                    'kxy = 2.0e5\nkyx = -2.0e5\nc = 100.0')
"""B2 of problems/jeffcott_design.toml made anisotropic and cross-coupled."""
UNDAMPED = {'c = 100.0\nsupport = "S1"': 'support = "S1"', "k = 8.0e5\nc = 50.0\n": "k = 8.0e5\n",
            "\nc = 100.0\n\n[[support]]": "\n\n[[support]]"}
"""problems/jeffcott_design.toml without damping (B2's c is the line before [[support]])."""
MASS_VARIABLE = '[[optimize.variable]]\ntarget = "support.S1.mass"\nlower = 0.1\nupper = 100.0\n'


def design(tmp_path, replace: dict[str, str], variables: list[tuple[str, float, float]],
           name: str = "design.toml"):
    """problems/jeffcott_design.toml with ``replace`` applied and further variables."""
    text = DESIGN.read_text()
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    text += "".join(f'[[optimize.variable]]\ntarget = "{t}"\nlower = {lo!r}\nupper = {hi!r}\n'
                    for t, lo, hi in variables)
    path = tmp_path / name
    path.write_text(text)
    return path


def test_undamped_critical_derivatives_on_a_cross_coupled_bearing_are_exact(tmp_path):
    # jeffcott_design with B2 anisotropic and cross-coupled (kxy = -kyx): the synchronous
    # pencil is not Hermitian, so d mu / d v takes each root's left vector. Central
    # differences with h = 1e-4 v: truncation ~(h/v)^2 ~ 1e-8 of a slope; rounding ~ the
    # roots' eigen-solver noise (~2e-12 Hz measured on the split x/y pair) over h, below
    # 1e-7 of the smallest column's slope. 1e-6 of each column's largest slope leaves a
    # factor 10 and catches the right-vector formula (2 % off on kxx, kyy)
    path = design(tmp_path, {B2_ISOTROPIC: B2_CROSS_COUPLED},
                  [("bearing.B2.k_scale", 0.2, 5.0), ("bearing.B1.kxx", 1e5, 1e8),
                   ("bearing.B1.kyy", 1e5, 1e8)])
    statement = transcribe(optirotor.load_problem(path))
    values = np.array([8.0, 1.0, 5.0e6, 5.0e6])
    speeds, slopes = forward_criticals(statement.model, values)
    assert len(speeds) == 4  # the x and y criticals of the disk mode and the support mode
    for j in range(len(values)):
        central = central_differences(lambda v: forward_criticals(statement.model, v)[0],
                                      values, j, 1e-4 * values[j])
        np.testing.assert_allclose(slopes[:, j], central, rtol=0,
                                   atol=1e-6 * np.abs(slopes[:, j]).max())
    assert np.all(slopes[:, 1] > 0.0)  # a stiffer bearing raises every critical


def test_damped_critical_derivatives_by_scale_of_stiffness_and_damping(tmp_path):
    # the result's damped criticals up to 70 Hz (implicit-function theorem) with B2
    # cross-coupled in stiffness and damping, heavy enough that c_scale moves them (slopes
    # 0.05-0.2 Hz). The refined criticals carry ~1e-6 Hz of Newton noise (measured at
    # v (1 + 1e-12)), so h = 1e-2 v: noise / h ~ 1e-4 Hz, bounded by 3e-6 Hz / h;
    # truncation ~(h/v)^2 ~ 1e-4 of a slope, bounded by rtol 1e-3
    damped = B2_CROSS_COUPLED.replace("c = 100.0", "cxx = 2.0e4\ncyy = 1.5e4\ncxy = 500.0\n"
                                                   "cyx = -500.0")
    path = design(tmp_path, {B2_ISOTROPIC: damped},
                  [("bearing.B2.k_scale", 0.2, 5.0), ("bearing.B2.c_scale", 0.2, 5.0)])
    statement = transcribe(optirotor.load_problem(path))
    values = np.array([8.0, 1.0, 1.0])
    speeds, slopes = damped_forward_criticals(statement.model, values, 70.0, 1.0)
    assert len(speeds) == 4
    for j in (1, 2):
        h = 1e-2 * values[j]
        central = central_differences(
            lambda v: damped_forward_criticals(statement.model, v, 70.0, 1.0)[0], values,
            j, h)
        np.testing.assert_allclose(slopes[:, j], central, rtol=1e-3, atol=3e-6 / h)
    assert np.all(np.abs(slopes[:, 2]) > 0.04)  # the damping scale is felt


LIGHT = {"light": {"E": 2.11e11, "rho": 1.0e-3, "G": 8.12e10}}


def rigid_disk_jeffcott():
    """A 10 kg disk (no inertia) at mid-span of a light 1 m, 30 mm shaft on two anisotropic
    bearings to ground, kxx = 2e6 and kyy = 1e6 N/m each."""
    return rotor_problem([segment(1.0, 0.03, 8, "light")],
                         disks=[{"name": "disk", "position": 0.5, "mass": 10.0, "Id": 0.0,
                                 "Ip": 0.0}],
                         bearings=[bearing(n, z, None, kxx=2.0e6, kyy=1.0e6)
                                   for n, z in (("B1", 0.0), ("B2", 1.0))],
                         element="euler_bernoulli", materials=LIGHT)


@pytest.mark.parametrize("scale", [0.25, 1.0, 4.0])
def test_a_scale_on_both_bearings_gives_the_series_stiffness_critical(scale):
    # x and y decouple: each critical is sqrt(k / m) of the shaft (48 EI / L^3, exact for
    # Euler-Bernoulli elements under a point load at a node) in series with both bearings
    # scaled, 2 s k_b. The shaft's 7e-7 kg shifts them by ~2e-8 (measured); rtol 1e-6
    problem = rigid_disk_jeffcott()
    targets = ["bearing.B1.k_scale", "bearing.B2.k_scale"]
    speeds, _ = forward_criticals(affine_model(problem, targets), np.array([scale, scale]))
    k_shaft = 48 * 2.11e11 * math.pi * 0.03**4 / 64
    closed = [math.sqrt(1 / (1 / k_shaft + 1 / (2 * scale * k_b)) / 10.0) / (2 * math.pi)
              for k_b in (1.0e6, 2.0e6)]  # y first: the softer direction
    np.testing.assert_allclose(speeds[:2], closed, rtol=1e-6)


def test_scale_one_is_the_problem_as_written_and_a_scale_is_never_compounded():
    problem = rigid_disk_jeffcott()
    target = "bearing.B1.k_scale"
    assert get_value(problem, target) == 1.0
    assert set_value(problem, target, 1.0) == problem  # 1.0 * k is k, to the bit
    np.testing.assert_array_equal(optirotor.assemble(set_value(problem, target, 1.0)).K,
                                  optirotor.assemble(problem).K)
    twice = set_value(set_value(problem, target, 3.0), target, 3.0)  # relative to as written
    assert twice.bearings[0].stiffness == ((6.0e6, 0.0), (0.0, 3.0e6))
    assert get_value(twice, target) == 3.0
    # the affine model's base holds every target at 0; its rotor model at 1 is the problem
    model = affine_model(problem, [target, "bearing.B2.kyy"])
    rotor = model.rotor_model(np.array([1.0, 1.0e6]))
    assert rotor.problem == problem
    # K0 + dK (dK = K(1) - K(0)) is K(1) to the rounding of that difference: an ulp of the
    # shaft entries the bearing adds to
    np.testing.assert_allclose(rotor.K, optirotor.assemble(problem).K, rtol=0,
                               atol=4 * np.finfo(float).eps * np.abs(rotor.K).max())


def test_the_written_design_of_a_k_scale_holds_the_scaled_coefficients(tmp_path):
    # min_support_mass with B2's scale free in [0.5, 2]: the softest B2 pulls the first
    # critical down with the least support mass
    path = design(tmp_path, {B2_ISOTROPIC: B2_CROSS_COUPLED, **UNDAMPED},
                  [("bearing.B2.k_scale", 0.5, 2.0)])
    problem = optirotor.load_problem(path)
    out = optimize(problem)
    assert out["feasible"]
    scale = out["best"]["values"][1]
    assert scale == pytest.approx(0.5, rel=1e-6)  # on its bound
    toml, _ = save(out, tmp_path / "out")
    assert "design_refused" not in out
    written = optirotor.load_problem(toml)
    b2 = next(b for b in written.bearings if b.name == "B2")
    as_written = ((5.0e6, 2.0e5), (-2.0e5, 3.0e6))
    assert b2.stiffness == tuple(tuple(scale * k for k in row) for row in as_written)
    assert get_value(written, "bearing.B2.k_scale") == 1.0  # a problem as written
    text = toml.read_text()
    assert re.search(r"\nkxx = [0-9.e+]+   # direct, x\n", text)  # layout and comment kept
    assert text.count("# optimised by optirotor: bearing.B2.k_scale") == 4
    # the same coefficients and mass as the best design: the same analysis, to the bit
    # but for summation order (none differs here); 1e-12 is far below any model change
    after = optirotor.analyze(written, scope="checks").critical_speeds_hz
    np.testing.assert_allclose(after, out["best"]["result"].critical_speeds_hz, rtol=1e-12)


def test_an_optimisation_over_one_direct_term_is_verified(tmp_path):
    # B2 stiff in x (5e6) and soft in y (5e5): the y critical already lies below the band's
    # margin, and lowering kxx pulls the x critical there too
    aniso = B2_ISOTROPIC.replace("k = 5.0e6", "kxx = 5.0e6\nkyy = 5.0e5")
    path = design(tmp_path, {B2_ISOTROPIC: aniso, **UNDAMPED}, [("bearing.B2.kxx", 1e5, 1e7)])
    out = optimize(optirotor.load_problem(path))
    assert out["feasible"] and out["best"]["result"].passed
    mass, kxx = out["best"]["values"]
    assert kxx < 5.0e6
    criticals = out["best"]["result"].critical_speeds_hz
    assert len(criticals) == 2 and max(criticals) < 31.0 * 0.9  # x and y, below the band


def test_kxx_on_a_bearing_written_with_k_is_written_as_kxx_and_kyy():
    text = DESIGN.read_text()
    out = write_values(text, {"bearing.B2.kxx": 4.0e6}, "design.toml")
    assert "kxx = 4000000.0\nkyy = 5000000.0\nc = 100.0" in out
    problem = optirotor.load_problem(DESIGN)
    expected = set_value(problem, "bearing.B2.kxx", 4.0e6)
    assert expected.bearings[1].stiffness == ((4.0e6, 0.0), (0.0, 5.0e6))
    inline = 'bearing = [{ name = "B1", position = 0.0, k = 2.0e6 }]\n'
    assert write_values(inline, {"bearing.B1.kyy": 1.5e6}).endswith(
        'bearing = [{ name = "B1", position = 0.0, kyy = 1500000.0, kxx = 2000000.0 }]\n')


SPEED_TABLE = 'name = "B2"\nposition = 1.0\nspeed_rpm = [0.0, 6000.0]\nk = [5.0e6, 6.0e6]\n' \
    'c = 100.0'


def test_a_single_value_on_a_speed_table_exits_2_naming_the_bearing(tmp_path, capsys):
    path = design(tmp_path, {B2_ISOTROPIC: SPEED_TABLE}, [("bearing.B2.kyy", 1e5, 1e7)])
    problem = optirotor.load_problem(path)  # a valid problem: analyze and check take it
    with pytest.raises(ProblemError, match=r"bearing B2 is given against rotor speed.*"
                                           r"one value of kyy cannot replace a table") as info:
        transcribe(problem)
    assert info.value.table == "optimize.variable[2]" and info.value.field == "target"
    assert main(["optimize", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert "bearing B2 is given against rotor speed" in capsys.readouterr().err


@pytest.mark.parametrize("variables, field, phrase", [
    ([("bearing.B2.k_scale", 0.0, 2.0)], "lower", "must stay > 0, got 0"),
    ([("bearing.B2.c_scale", -1.0, 2.0)], "lower", "must stay > 0, got -1"),
    ([("bearing.B2.kxx", -1.0, 2.0)], "lower", "kxx must be >= 0 N/m"),
    ([("bearing.B2.kxy", 1.0, 2.0)], "target", "valid: bearing.B1.c, bearing.B1.c_scale, "
                                               "bearing.B1.cxx"),
    ([("bearing.B2.kxx", 1e5, 1e7), ("bearing.B2.k_scale", 0.5, 2.0)], "target",
     "both move bearing B2's stiffness: a scale of a matrix another variable also sets is "
     "not affine"),
    ([("bearing.B2.k", 1e5, 1e7), ("bearing.B2.kyy", 1e5, 1e7)], "target",
     "would set the same entry twice"),
])
def test_bad_bearing_variables_are_refused_naming_the_variable(tmp_path, variables, field,
                                                               phrase):
    path = design(tmp_path, {}, variables)
    index = len(variables) + 1  # after jeffcott_design's own support.S1.mass
    with pytest.raises(ProblemError, match=rf"\[optimize\.variable\[{index}\]\] field "
                                           rf"'{field}': .*{re.escape(phrase)}"):
        optirotor.load_problem(path)


def test_a_scale_of_a_zero_matrix_is_refused(tmp_path):
    path = design(tmp_path, UNDAMPED, [("bearing.B2.c_scale", 0.5, 2.0)])
    with pytest.raises(ProblemError, match=r"scales bearing B2's damping, which the problem "
                                           r"gives as zero"):
        optirotor.load_problem(path)


def test_an_exploration_point_sets_the_scale_on_the_problem_as_written(tmp_path):
    # explore evaluates with_values(problem, targets, values) on the loaded problem: the
    # point's bearing is the written one times the point's scale
    path = design(tmp_path, {B2_ISOTROPIC: B2_CROSS_COUPLED}, [("bearing.B2.k_scale", 0.5, 2.0)])
    problem = optirotor.load_problem(path)
    point = with_values(problem, ["support.S1.mass", "bearing.B2.k_scale"], np.array([8.0, 2.0]))
    assert point.bearings[1].stiffness == ((1.0e7, 4.0e5), (-4.0e5, 6.0e6))
    assert point.bearings[1].damping == problem.bearings[1].damping
