"""Design variables on bearings given against rotor speed: ``bearing.NAME.k_scale`` and
``c_scale`` multiply a speed table's stiffness or damping at every speed.

The design model at a speed against the assembled model there, every derivative the NLP
takes (damped criticals, forces, log decrements) against central differences, the
continued criticals against a fresh search, the scaled table written back and re-read, an
optimisation verified, and the refusals.
"""

from __future__ import annotations

import numpy as np
import pytest
from builders import central_differences
from conftest import ROOT

import optirotor
from optirotor.elements.bearing import SpeedTable
from optirotor.methods.unbalance import unbalance_sweep
from optirotor.methods.whirl import major_semi_axis
from optirotor.optimize.design import affine_model, get_value, with_values
from optirotor.optimize.driver import optimize
from optirotor.optimize.forces import bearing_force_amplitudes
from optirotor.optimize.sensitivity import tracked_forward_criticals
from optirotor.optimize.stability import log_decrements
from optirotor.optimize.statement import transcribe
from optirotor.results.optimization import save
from optirotor.spec.errors import ProblemError
from optirotor.spec.writer import with_values as write_values

JEFFCOTT = ROOT / "problems" / "jeffcott.toml"
B1 = 'name = "B1"\nposition = 0.0\nk = 1.0e8\nc = 200.0'
B2 = 'name = "B2"\nposition = 1.0\nk = 1.0e8\nc = 200.0'
B1_TABLE = ('name = "B1"\nposition = 0.0\nspeed_rpm = [0.0, 2000.0, 4000.0, 6000.0]\n'
            'kxx = [2.0e6, 2.4e6, 3.0e6, 3.5e6]\nkyy = [3.0e6, 3.3e6, 3.8e6, 4.2e6]\n'
            'kxy = [0.0, 1.0e5, 2.0e5, 3.0e5]\nkyx = [0.0, -1.0e5, -2.0e5, -3.0e5]\n'
            'cxx = [900.0, 800.0, 700.0, 650.0]\ncyy = 800.0\noutside = "hold"')
B2_TABLE = ('name = "B2"\nposition = 1.0\nspeed_rpm = [0.0, 2000.0, 4000.0, 6000.0]\n'
            'kxx = [\n  2.0e6,  # at rest\n  2.4e6,\n  3.0e6,\n  3.5e6,\n]   # direct x\n'
            'kyy = [3.0e6, 3.3e6, 3.8e6, 4.2e6]\ncxx = 800.0\n'
            'cyy = [900.0, 800.0, 700.0, 650.0]\noutside = "hold"')
"""problems/jeffcott.toml's bearings made soft, anisotropic, cross-coupled (B1) and given
against speed (B2's kxx written over several lines, with comments)."""
SCALES = ["bearing.B1.k_scale", "bearing.B1.c_scale", "bearing.B2.k_scale",
          "bearing.B2.c_scale"]


def jeffcott_on_tables(tmp_path, variables=SCALES, objective="min_peak_force"):
    text = JEFFCOTT.read_text()
    assert B1 in text and B2 in text
    text = text.replace(B1, B1_TABLE).replace(B2, B2_TABLE)
    text += f'\n[optimize]\nobjective = "{objective}"\n' + "".join(
        f'[[optimize.variable]]\ntarget = "{t}"\nlower = 0.5\nupper = 2.0\n' for t in variables)
    path = tmp_path / "tables.toml"
    path.write_text(text)
    return path


VALUES = np.array([1.2, 0.8, 0.9, 1.3])


def test_a_scaled_table_is_the_factor_times_the_table_and_its_slopes_are_the_derivative():
    rng = np.random.default_rng(3)
    speeds = np.array([0.0, 10.0, 20.0, 35.0, 50.0])
    values = 1.0 + rng.random((5, 10))
    for outside in ("hold", "linear"):
        table = SpeedTable(speeds, values, outside=outside)
        w = np.array([-5.0, 3.0, 12.5, 20.0, 49.0, 55.0])
        scaled = table.scaled(2.0, 3.0)
        # PCHIP is homogeneous in its data: the factors come out to rounding
        np.testing.assert_allclose(scaled(w, False)[:, :4], 2.0 * table(w, False)[:, :4],
                                   rtol=1e-15)
        np.testing.assert_allclose(scaled(w, False)[:, 4:8], 3.0 * table(w, False)[:, 4:8],
                                   rtol=1e-15)
        np.testing.assert_array_equal(scaled(w, False)[:, 8:], table(w, False)[:, 8:])
        # relative to the values as written: scaling a scaled table replaces the factors
        np.testing.assert_array_equal(scaled.scaled(1.0, 1.0).values, table.values)
        # slopes against central differences, h = 1e-5 Hz: truncation h^2 |f'''| ~ 1e-9
        # on data of order 1 over 10 Hz; inside and outside (0 under hold, the end slope
        # under linear), at a table speed too (PCHIP is C1)
        x = np.array([-3.0, 5.0, 20.0, 49.0, 53.0])
        h = 1e-5
        fd = (table(x + h, False) - table(x - h, False)) / (2 * h)
        np.testing.assert_allclose(table.slopes(x), fd, rtol=0, atol=1e-7)


def test_the_design_model_at_a_speed_is_the_model_assembled_there(tmp_path):
    # the compressor: tilting-pad bearings and cross-coupled seals against speed, "hold"
    # above 13,000 rpm; K(v, W) = K(v) + s (K_b(W) - K_b(0)) is affine in the scales, so
    # it equals the assembly of the scaled problem at W to the rounding of a sum
    problem = optirotor.load_problem(ROOT / "problems" / "compressor_tilting_pad.toml")
    model = affine_model(problem, SCALES)
    for speed in (0.0, 75.0, 160.0, 230.0):
        M, K, C, _ = model.matrices(VALUES, speed)
        rotor = optirotor.assemble(with_values(problem, SCALES, VALUES)).at_spin(speed)
        for ours, theirs in ((M, rotor.M), (K, rotor.K), (C, rotor.C)):
            np.testing.assert_allclose(ours, theirs, rtol=0,
                                       atol=8 * np.finfo(float).eps * np.abs(theirs).max())
        dM, dK, dC, _ = model.derivatives(VALUES, speed)
        for j in range(len(SCALES)):  # exact for an affine model: any step gives them
            up, down = (model.matrices(VALUES + s * np.eye(4)[j], speed) for s in (0.5, -0.5))
            for k, derivative in ((1, dK), (2, dC)):
                np.testing.assert_allclose(up[k] - down[k], derivative[j], rtol=0,
                                           atol=1e-10 * np.abs(K).max())


def test_damped_critical_and_log_decrement_derivatives_on_speed_tables_are_exact(tmp_path):
    statement = transcribe(optirotor.load_problem(jeffcott_on_tables(tmp_path)))
    assert statement.damped and statement.speed_dependent  # no single pencil: damped rows
    top, step = statement.search_top_hz(), statement.problem.analysis.speed_step_hz
    speeds, slopes, track = tracked_forward_criticals(statement.model, VALUES, top, step)
    assert len(speeds) == 2  # the x and y criticals of the disk mode
    for j in range(len(VALUES)):
        # continued from the central point's roots: Newton-converged criticals (error
        # ~ step^2, below 1e-12 Hz), so h = 1e-4 v leaves noise < 1e-8 Hz / unit and
        # truncation (h/v)^2 ~ 1e-8 of a slope; 1e-6 of the largest slope bounds both
        fd = central_differences(lambda v: tracked_forward_criticals(statement.model, v, top, step,
                                                         track)[0], VALUES, j, 1e-4 * VALUES[j])
        np.testing.assert_allclose(slopes[:, j], fd, rtol=1e-6, atol=1e-6 * np.abs(slopes).max())
    assert np.all(slopes[:, [0, 2]] > 0.0)  # stiffer bearings raise both criticals
    mcs = statement.problem.mcs_hz
    _, delta, ddelta = log_decrements(statement.model, VALUES, mcs, top)
    for j in range(len(VALUES)):
        # eigenvalues of a fixed-speed model: rounding ~1e-13 of |lambda| over h = 1e-4 v,
        # truncation 1e-8; measured 1e-7 of each column's largest slope
        fd = central_differences(lambda v: log_decrements(statement.model, v, mcs, top)[1],
                                 VALUES, j, 1e-4 * VALUES[j])
        np.testing.assert_allclose(ddelta[:, j], fd, rtol=0,
                                   atol=1e-5 * np.abs(ddelta[:, j]).max())
    assert np.all(ddelta[:, [1, 3]] > 0.0)  # more bearing damping, more log decrement


def test_continued_criticals_are_those_of_a_fresh_search(tmp_path):
    statement = transcribe(optirotor.load_problem(jeffcott_on_tables(tmp_path)))
    model, top = statement.model, statement.search_top_hz()
    step = statement.problem.analysis.speed_step_hz
    _, _, track = tracked_forward_criticals(model, VALUES, top, step)
    moved = VALUES * np.array([1.3, 0.7, 1.2, 1.4])  # criticals move by ~10 %: halved steps
    continued, dc, _ = tracked_forward_criticals(model, moved, top, step, track, recount=True)
    searched, ds, _ = tracked_forward_criticals(model, moved, top, step)
    # both Newton-converged on the same equations (the search's roots refined by the same
    # bordered Newton): 1e-9 relative is the search's own acceptance, far above rounding
    np.testing.assert_allclose(continued, searched, rtol=1e-9)
    np.testing.assert_allclose(dc, ds, rtol=1e-6, atol=1e-9)
    # and the analysis of the scaled problem reports the same criticals
    analysed = optirotor.analyze(with_values(statement.problem, SCALES, moved),
                                 scope="checks").critical_speeds_hz
    np.testing.assert_allclose(continued, analysed, rtol=1e-9)


def test_bearing_forces_on_speed_tables_are_the_analysis_and_their_derivatives_exact(tmp_path):
    problem = optirotor.load_problem(ROOT / "problems" / "compressor_tilting_pad.toml")
    model = affine_model(problem, SCALES)
    speeds = np.array([40.0, 120.0, 150.0, 200.0, 230.0])
    forces = bearing_force_amplitudes(model, VALUES, speeds, ["B1", "B2"])
    sweep = unbalance_sweep(optirotor.assemble(with_values(problem, SCALES, VALUES)), speeds)
    for name in ("B1", "B2"):
        amplitude, gradient = forces[name]
        force = sweep.bearing_force[name]
        # the same coefficients and solves as the analysis: to a few ulps
        np.testing.assert_allclose(amplitude, major_semi_axis(force[:, 0], force[:, 1]),
                                   rtol=1e-12)
        for j in range(len(VALUES)):
            # h = 1e-4 v: truncation (h/v)^2 ~ 1e-8, rounding 1e-16 / 1e-4; measured below
            # 2e-8 of each column's largest slope
            fd = central_differences(
                lambda v, n=name: bearing_force_amplitudes(model, v, speeds, [n])[n][0],
                VALUES, j, 1e-4 * VALUES[j])
            np.testing.assert_allclose(gradient[:, j], fd, rtol=0,
                                       atol=1e-6 * np.abs(gradient[:, j]).max())


def test_a_scale_of_a_speed_table_is_written_into_its_arrays_and_reads_back(tmp_path):
    path = jeffcott_on_tables(tmp_path)
    text = path.read_text()
    written = write_values(text, {"bearing.B2.k_scale": 1.5, "bearing.B1.c_scale": 0.5})
    assert "kxx = [3000000.0, 3600000.0, 4500000.0, 5250000.0]   # direct x\n" in written
    assert "\ncxx = [450.0, 400.0, 350.0, 325.0]\n" in written and "\ncyy = 400.0\n" in written
    assert "# optimised by optirotor: bearing.B2.k_scale = 1.5, kxx" in written
    problem = optirotor.load_problem(path)
    design = with_values(problem, ["bearing.B2.k_scale", "bearing.B1.c_scale"],
                         np.array([1.5, 0.5]))
    again = tmp_path / "again.toml"
    again.write_text(written)
    read = optirotor.load_problem(again)
    for name in ("B1", "B2"):
        ours = next(b for b in design.bearings if b.name == name).coefficients
        theirs = next(b for b in read.bearings if b.name == name).coefficients
        np.testing.assert_array_equal(ours.values, theirs.values)  # the same floats
    assert get_value(read, "bearing.B2.k_scale") == 1.0  # a problem as written


def test_an_optimisation_over_speed_table_scales_is_verified_and_written(tmp_path):
    path = jeffcott_on_tables(tmp_path)
    out = optimize(optirotor.load_problem(path))
    assert out["feasible"] and out["best"]["result"].passed
    start = optirotor.analyze(optirotor.load_problem(path), scope="checks")
    peak = max(c["value"] for c in out["best"]["result"].checks if c["kind"] == "bearing_force")
    before = max(c["value"] for c in start.checks if c["kind"] == "bearing_force")
    assert peak < before  # min_peak_force lowered the largest bearing force
    toml, _ = save(out, tmp_path / "out")
    assert "design_refused" not in out
    again = optirotor.analyze(optirotor.load_problem(toml), scope="checks")
    # the written arrays are the design's coefficients to repr: the same analysis
    np.testing.assert_allclose(again.critical_speeds_hz,
                               out["best"]["result"].critical_speeds_hz, rtol=1e-12)


def test_single_values_and_file_tables_cannot_be_scaled_design_variables(tmp_path):
    path = jeffcott_on_tables(tmp_path, ["bearing.B2.kxx"])
    with pytest.raises(ProblemError, match=r"bearing B2 is given against rotor speed .*one "
                                           r"value of kxx cannot replace a table; "
                                           r"bearing.B2.k_scale"):
        transcribe(optirotor.load_problem(path))
    csv = tmp_path / "b2.csv"
    csv.write_text("speed_rpm,kxx,kxy,kyx,kyy,cxx,cxy,cyx,cyy\n"
                   "0,2e6,0,0,3e6,800,0,0,900\n2000,2.4e6,0,0,3.3e6,800,0,0,800\n"
                   "4000,3e6,0,0,3.8e6,800,0,0,700\n6000,3.5e6,0,0,4.2e6,800,0,0,650\n")
    text = path.read_text().replace(B2_TABLE.replace("outside = \"hold\"", ""),
                                    'name = "B2"\nposition = 1.0\n'
                                    'coefficients = { file = "b2.csv" }\n')
    text = text.replace('target = "bearing.B2.kxx"', 'target = "bearing.B2.k_scale"')
    path.write_text(text)
    with pytest.raises(ProblemError, match=r"bearing B2 reads its coefficients from a file"):
        transcribe(optirotor.load_problem(path))
