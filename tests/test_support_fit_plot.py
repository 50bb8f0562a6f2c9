"""The realised support's figure: its K_D table against the modal fit (plotting/supports.py)
and the report section that shows one per realised support direction
(reporting/support_fit.py).

Problems: problems/aero_hp_rotor_design.toml (S1 and S2, each one table for x and y, fitted
to rounding) as a problem-file report, and a small rotor written here
whose support S1 has a table that a one-mode fit cannot follow (so the fit and the table
differ visibly, and the error over the speed range differs from the one over the whole
table): for x and y (isotropic.toml), or with a y table of its own (anisotropic.toml).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from builders import LIGHT_JEFFCOTT
from conftest import ROOT

import optirotor
from optirotor.plotting import support_fit_figure
from optirotor.plotting.supports import realised_directions
from optirotor.reporting.html import build_report, load_source, write_report
from optirotor.reporting.support_fit import SECTION, support_fit_figures
from optirotor.supports.realisation import dynamic_stiffness_error

pytestmark = pytest.mark.figures  # pages and figures: the native kernel only (.ci/run)

FREQUENCY_HZ = np.arange(0.0, 250.5, 0.5)
PROBLEM = 'name = "realised_support"\n' + LIGHT_JEFFCOTT + """
[[support]]
name = "S1"
dynamic_stiffness = { file = "s1_x.csv" }
dynamic_stiffness_y = { file = "s1_y.csv" }
realisation_modes = 1

[[unbalance]]
disk = "disk"
magnitude = 1.0e-4

[analysis]
speed_range_hz = [0.0, 100.0]
speed_step_hz = 0.5
campbell_speeds_rpm = [0.0, 3000.0]
modes = 6
"""
CAPTION_ERROR = re.compile(r"max ([0-9.e+-]+) %, rms ([0-9.e+-]+) %")


def housing(frequency_hz: np.ndarray, mass: float, natural_hz: float,
            absorber_mass: float, absorber_hz: float) -> np.ndarray:
    """K_D of a housing (``mass`` on a spring, 2 % damping) carrying a lightly damped mass
    on a spring (0.5 %): two resonances, of which a one-mode fit follows one."""
    w = 2 * math.pi * frequency_hz
    k = mass * (2 * math.pi * natural_hz) ** 2
    base = k * (1 + 1j * w * 2 * 0.02 / (2 * math.pi * natural_hz)) - w**2 * mass
    ka = absorber_mass * (2 * math.pi * absorber_hz) ** 2
    attached = ka * (1 + 1j * w * 2 * 0.005 / (2 * math.pi * absorber_hz))
    return base - w**2 * absorber_mass * attached / (attached - w**2 * absorber_mass)


def write_table(path: Path, kd: np.ndarray) -> None:
    path.write_text("frequency_hz,real,imag\n" + "".join(
        f"{float(f)!r},{float(k.real)!r},{float(k.imag)!r}\n"
        for f, k in zip(FREQUENCY_HZ, kd, strict=True)))


@pytest.fixture(scope="module")
def two_tables(tmp_path_factory) -> Path:
    """The small problem with S1's own x and y tables, written beside it (and beside that
    isotropic.toml, the x table for both directions)."""
    folder = tmp_path_factory.mktemp("two_tables")
    write_table(folder / "s1_x.csv", housing(FREQUENCY_HZ, 8.0, 50.0, 0.5, 28.5))
    # y: stiffer by half (the same chain, every spring and mass scaled)
    write_table(folder / "s1_y.csv", 1.5 * housing(FREQUENCY_HZ, 8.0, 50.0, 0.5, 28.5))
    (folder / "isotropic.toml").write_text(
        PROBLEM.replace('dynamic_stiffness_y = { file = "s1_y.csv" }\n', ""))
    path = folder / "anisotropic.toml"
    path.write_text(PROBLEM)
    return path


@pytest.fixture(scope="module")
def aero_source():
    """The aero HP design problem as a report source (its supports realised), with its
    report built. (The committed optimisation directory's optimized.toml has its
    realisation lines commented out: the design is judged on the tables, so its report
    has no fit section.)"""
    source = load_source(ROOT / "problems" / "aero_hp_rotor_design.toml")
    return source, build_report(source)


def lines(figure, gid: str) -> list:
    """The lines with ``gid`` of each panel (magnitude, then phase)."""
    return [line for ax in figure.axes for line in ax.get_lines() if line.get_gid() == gid]


def section(html: str) -> str:
    """The realised supports' section of a report ("" when it has none)."""
    start = html.find(f"<h2>{SECTION}</h2>")
    if start < 0:
        return ""
    end = html.find("<h2>", start + 1)
    return html[start:end if end > 0 else None]


def caption_errors(caption: str) -> tuple[float, float]:
    """(max, rms) K_D error a caption or legend states, as fractions."""
    found = CAPTION_ERROR.search(caption)
    assert found, caption
    return float(found.group(1)) / 100, float(found.group(2)) / 100


@pytest.mark.parametrize("axis", ["x", "y"])
def test_the_fit_line_is_the_realised_structure_and_the_markers_the_table(two_tables, axis):
    problem = optirotor.load_problem(two_tables)
    support = problem.supports[0]
    i = "xy".index(axis)
    table, structure = support.tables[i], support.structure[i]
    figure = support_fit_figure(support, axis, problem.analysis.speed_range_hz)
    magnitude, phase = lines(figure, "fit")
    f = magnitude.get_xdata()
    fitted = structure.dynamic_stiffness(f)
    assert np.allclose(magnitude.get_ydata(), np.abs(fitted), rtol=1e-12, atol=0)
    assert np.allclose(phase.get_xdata(), f)
    assert np.allclose(phase.get_ydata(), np.degrees(np.angle(fitted)), rtol=0, atol=1e-9)
    assert f[0] == table.frequency_hz[0] and f[-1] == table.frequency_hz[-1]
    assert np.isin(table.frequency_hz, f).all() and len(f) > 2 * len(table.frequency_hz)
    markers = lines(figure, "table")
    assert [m.get_linestyle() for m in markers] == ["None", "None"]
    assert all(np.array_equal(m.get_xdata(), table.frequency_hz) for m in markers)
    assert np.array_equal(markers[0].get_ydata(), np.abs(table.dynamic_stiffness))
    assert np.allclose(markers[1].get_ydata(), np.degrees(np.angle(table.dynamic_stiffness)))
    # the one-mode fit misses one of the table's two resonances: the curves differ, so the
    # checks above tell the fit from the table
    at_lines = structure.dynamic_stiffness(table.frequency_hz)
    assert np.max(np.abs(at_lines / table.dynamic_stiffness - 1)) > 0.05


def test_legend_and_caption_state_the_error_over_the_speed_range(two_tables):
    problem = optirotor.load_problem(two_tables)
    support, speed_range = problem.supports[0], problem.analysis.speed_range_hz
    figures = support_fit_figures(problem, "rpm")
    assert [caption.split(")")[0] for _, caption, _ in figures] == [
        "K_D table of support S1 (x: " + str(two_tables.with_name("s1_x.csv")),
        "K_D table of support S1 (y: " + str(two_tables.with_name("s1_y.csv"))]
    for (name, caption, figure), structure, table in zip(figures, support.structure,
                                                         support.tables, strict=True):
        assert name == SECTION
        in_range = dynamic_stiffness_error(structure, table, speed_range)
        whole = dynamic_stiffness_error(structure, table)
        assert whole.rms > 1.1 * in_range.rms  # the range is what is stated, not the table
        legend = " ".join(t.get_text() for t in figure.legends[0].get_texts())
        for stated in (caption, legend):
            assert caption_errors(stated) == pytest.approx((in_range.max, in_range.rms),
                                                           rel=5e-3)
        assert "0–6000 rpm (0–100 Hz)" in caption and "0–100 Hz" in legend
        axis = "x" if table is support.tables[0] else "y"
        for hz in support.realisation[axis]["natural_hz"]:
            assert f"{hz:.4g} Hz" in caption and f"{hz:.4g} Hz" in legend
        residual = f"residual mode {support.realisation[axis]['residual_mode_hz']:.4g} Hz"
        assert residual in caption and residual in legend


def test_a_report_has_a_figure_per_realised_direction(two_tables, tmp_path):
    isotropic = two_tables.with_name("isotropic.toml")
    html = write_report(isotropic, tmp_path / "report.html").read_text()
    found = section(html)
    assert found.count("<figure") == 1 and "support S1 (x and y, one table: " in found
    # a result file reports them with the problem given, and without it has no section
    result = tmp_path / "result.json"
    optirotor.analyze(optirotor.load_problem(isotropic)).save(result)
    given = write_report(result, tmp_path / "given.html", problem=isotropic).read_text()
    assert section(given) == found
    assert section(write_report(result, tmp_path / "alone.html").read_text()) == ""
    # x and y tables of their own: a figure each. The section is drawn from the problem
    # alone, so the isotropic design's result serves
    source = load_source(result, two_tables)
    assert source.problem.supports[0].tables[1] is not source.problem.supports[0].tables[0]
    found = section(build_report(source))
    assert found.count("<figure") == 2
    assert found.index("support S1 (x: ") < found.index("support S1 (y: ")


def test_the_aero_design_report_has_one_figure_per_realised_support(aero_source):
    source, html = aero_source
    supports = [s for s in source.problem.supports if s.structure is not None]
    assert [s.name for s in supports] == ["S1", "S2"]
    # each support's y table is its x table: one figure each, not two
    assert all(realised_directions(s) == ["x"] for s in supports)
    found = section(html)
    assert found.count("<figure") == 2 and found.count("<img") == 2
    for s in supports:
        assert f"support {s.name} (x and y, one table: " in found
    # the report's figures are drawn from the problem's realised structures
    drawn = [(caption, figure) for name, caption, figure in source.figures if name == SECTION]
    speed_range = source.problem.analysis.speed_range_hz
    for s, (caption, figure) in zip(supports, drawn, strict=True):
        magnitude = lines(figure, "fit")[0]
        assert np.allclose(magnitude.get_ydata(), np.abs(
            s.structure[0].dynamic_stiffness(magnitude.get_xdata())), rtol=1e-12, atol=0)
        error = dynamic_stiffness_error(s.structure[0], s.tables[0], speed_range)
        assert caption_errors(caption) == pytest.approx((error.max, error.rms), rel=5e-3)
        assert f"{s.realisation['x']['natural_hz'][0]:.4g} Hz" in caption
        assert f"K_D table of support {s.name}" in caption
        assert caption.replace("&", "&amp;") in html or caption in html


@pytest.mark.parametrize("name", ["jeffcott_design.toml", "aero_hp_rotor.toml"])
def test_problems_without_realised_supports_have_no_fit_figure(name, tmp_path):
    # jeffcott_design: a mass-spring support; aero_hp_rotor: K_D tables, not realised
    problem = optirotor.load_problem(ROOT / "problems" / name)
    assert support_fit_figures(problem, "rpm") == []
    if name == "jeffcott_design.toml":
        html = write_report(ROOT / "problems" / name, tmp_path / "report.html").read_text()
        assert SECTION not in html and "K_D table of support" not in html


def test_a_support_that_is_not_realised_is_refused():
    problem = optirotor.load_problem(ROOT / "problems" / "aero_hp_rotor.toml")
    with pytest.raises(ValueError, match="has no realised direction 'x'"):
        support_fit_figure(problem.supports[0], "x")
