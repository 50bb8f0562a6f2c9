"""The design-review content of `optirotor report` (API 684 practice): the per-critical
table, the keep-out zones, the static bearing loads, the speed unit, the figures of the
criticals, and a report of every bundled problem."""

from __future__ import annotations

import base64
import math
import re
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT

import optirotor
from optirotor.reporting.critical_modes import critical_modes
from optirotor.reporting.html import build_report, load_source
from optirotor.reporting.review import keep_out_zones
from optirotor.reporting.statics import (
    STANDARD_GRAVITY,
    rotor_mass_kg,
    static_bearing_loads_n,
    two_bearing_reactions_n,
)

pytestmark = pytest.mark.figures  # pages and figures: the native kernel only (.ci/run)

STEEL_RHO = 7810.0


class Tables(HTMLParser):
    """The text of every cell of every table with an id: {id: [[cell, ...], ...]}, data
    rows only (rows of <td>)."""

    def __init__(self, page: str) -> None:
        super().__init__()
        self.tables: dict[str, list[list[str]]] = {}
        self._table = self._row = self._cell = None
        self.feed(page)

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self._table = dict(attrs).get("id")
            if self._table:
                self.tables[self._table] = []
        elif tag == "tr":
            self._row = []
        elif tag == "td" and self._row is not None:
            self._cell = ""

    def handle_endtag(self, tag):
        if tag == "td" and self._cell is not None:
            self._row.append(self._cell.strip())
            self._cell = None
        elif tag == "tr" and self._table and self._row:
            self.tables[self._table].append(self._row)
            self._row = None
        elif tag == "table":
            self._table = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data


def jeffcott_variant(folder: Path, name: str, **replace: str) -> Path:
    """problems/jeffcott.toml with each ``old=new`` text replaced (each must occur)."""
    text = (ROOT / "problems" / "jeffcott.toml").read_text()
    for old, new in replace.values():
        assert old in text, old
        text = text.replace(old, new)
    path = folder / f"{name}.toml"
    path.write_text(text.replace('name = "jeffcott"', f'name = "{name}"'))
    return path


@pytest.fixture(scope="module")
def damped_rpm(tmp_path_factory) -> Path:
    """The Jeffcott rotor on soft, well damped bearings (its critical's AF 5.8 by half
    power: a required margin the API 684 rule does not cap), the file in rpm, its band
    3600-4500 rpm under api684 (the critical, 1369 rpm, lies below it)."""
    return jeffcott_variant(
        tmp_path_factory.mktemp("review"), "jeffcott_damped_rpm",
        bearings=("k = 1.0e8\nc = 200.0", "k = 1.0e6\nc = 3000.0"),
        range=("speed_range_hz = [0.0, 100.0]\nspeed_step_hz = 0.5",
               "speed_range_rpm = [0.0, 6000.0]\nspeed_step_rpm = 10.0"),
        band=("min_hz = 60.0\nmax_hz = 75.0\nmargin = 0.15",
              'min_rpm = 3600.0\nmax_rpm = 4500.0\nmargin = "api684"'))


@pytest.fixture(scope="module")
def reports(damped_rpm, tmp_path_factory) -> dict:
    """(source, page) of the reports the tests read: the damped rpm Jeffcott rotor, the
    two-disk rotor (Hz, a fixed 15 % margin, modal and half-power AFs) and the literature
    rotor on its K_D tables with an api684 band (criticals below, inside and above it,
    critically damped ones among them; two Campbell speeds keep its analysis short)."""
    text = (ROOT / "problems" / "aero_hp_rotor.toml").read_text()
    text = text.replace('file = "data/', f'file = "{(ROOT / "problems").as_posix()}/data/')
    fewer = text.replace("campbell_speeds_rpm = [0.0, 6000.0, 12000.0, 18000.0, 24000.0, "
                         "30000.0]", "campbell_speeds_rpm = [0.0, 30000.0]")
    assert fewer != text
    aero = tmp_path_factory.mktemp("aero") / "aero_api684.toml"
    aero.write_text(fewer + '\n[[operating_band]]\nname = "cruise"\nmin_hz = 200.0\n'
                    'max_hz = 280.0\nmargin = "api684"\n')
    out = {}
    for key, path in (("rpm", damped_rpm), ("two_disk", ROOT / "problems" / "two_disk_rotor.toml"),
                      ("aero", aero)):
        source = load_source(path)
        out[key] = (source, build_report(source))
    return out


def api684_below(af: float) -> float:
    """API 684's margin below a band for a critical of amplification factor AF (fraction)."""
    return 0.0 if af < 2.5 else min(16.0, 17.0 * (1.0 - 1.0 / (af - 1.5))) / 100.0


@pytest.mark.parametrize("case", ["two_disk", "aero", "rpm"])
def test_the_critical_table_has_one_row_per_critical_with_its_af_and_method(reports, case):
    source, page = reports[case]
    result = source.result
    rows = Tables(page).tables["critical-speeds"]
    entries = result.extras["critical_speeds"]
    assert len(rows) == len(result.critical_speeds_hz) == len(entries) > 0
    grid = result.unbalance_response["frequency_hz"]
    step = grid[1] - grid[0]
    methods = set()
    rpm_first = source.problem.analysis.speed_unit == "rpm"  # the problem's unit first
    for order, (row, entry) in enumerate(zip(rows, entries, strict=True), 1):
        speed, af = entry["speed_hz"], entry["amplification_factor"]
        assert row[0] == str(order)
        both = [f"{60 * speed:.0f}", f"{speed:.2f}"]  # rpm and Hz
        assert row[1:3] == (both if rpm_first else both[::-1])
        assert row[5] == f"{af:.3g}"
        methods.add(entry["af_method"])
        if entry["af_method"] == "half_power":
            assert row[6] == "half power"
            n1, n2 = entry["half_power_hz"]
            assert n1 <= speed <= n2
            # AF = N_peak / (N2 - N1), N_peak the sweep's peak: a grid speed inside [N1, N2]
            peak = af * (n2 - n1)
            assert n1 <= peak <= n2
            assert (peak - grid[0]) / step == pytest.approx(round((peak - grid[0]) / step),
                                                            abs=1e-6)
        else:  # API 684's estimate from the log decrement
            assert row[6] == "modal (π / log dec)" and row[7] == "–"
            assert af == pytest.approx(math.pi / entry["log_dec"], rel=1e-12)
        assert row[9] == ("yes (AF < 2.5)" if af < 2.5 else "no")
        check = next(c for c in result.checks if c.get("order") == order)
        assert row[11:14] == [f"{100 * check['required']:.1f} %",
                              f"{100 * check['value']:.1f} %",
                              "PASS" if check["passed"] else "FAIL"]
        assert row[14] == row[13]  # one band: the verdict is its check's
    if case == "two_disk":
        assert methods == {"modal", "half_power"}
    if case == "aero":  # the support modes near 334 Hz: log dec ~100, AF ~0.03
        assert sum(r[9].startswith("yes") for r in rows) >= 3
        assert {r[13] for r in rows} == {"PASS", "FAIL"}


def test_a_fixed_margin_keeps_the_band_widened_by_it_clear(reports):
    # two_disk_rotor: cruise 150-200 Hz, margin 0.15: [150 * 0.85, 200 * 1.15]
    source, page = reports["two_disk"]
    (zone,) = keep_out_zones(source.result)
    assert (zone.lower_hz, zone.upper_hz) == pytest.approx((127.5, 230.0), rel=1e-15)
    assert Tables(page).tables["keep-out-zones"] == [
        ["cruise", "150–200 Hz", "15 %", "15.0 %", "15.0 %", "127.5–230 Hz"]]


def test_an_api684_zone_takes_each_sides_required_margin(reports):
    # the critical (AF ~5.8, below the band) needs 17 (1 - 1/(AF - 1.5)) % = 13.0 % below;
    # no critical lies above, so the zone shows the rule's widest there, 26 %
    source, page = reports["rpm"]
    result = source.result
    (entry,) = result.extras["critical_speeds"]
    below = api684_below(entry["amplification_factor"])
    assert 0.10 < below < 0.16  # not capped: the test can tell the rule from its cap
    (zone,) = keep_out_zones(result)
    assert zone.below == pytest.approx(below, rel=1e-12) and zone.above == 0.26
    assert zone.lower_hz == pytest.approx(60.0 * (1 - below), rel=1e-12)
    assert zone.upper_hz == pytest.approx(75.0 * 1.26, rel=1e-12)
    (row,) = Tables(page).tables["keep-out-zones"]
    assert row[-1] == f"{3600 * (1 - below):.0f}–{4500 * 1.26:.0f} rpm " \
        f"({60 * (1 - below):.4g}–{75 * 1.26:.4g} Hz)"
    # the Campbell diagram shades the same zone, in rpm
    from optirotor import plotting

    ax = plotting.campbell_figure(result).axes[0]
    spans = sorted((p.get_x(), p.get_x() + p.get_width()) for p in ax.patches)
    assert spans[0] == pytest.approx((3600 * (1 - below), 4500 * 1.26), rel=1e-12)
    assert spans[1] == pytest.approx((3600.0, 4500.0), rel=1e-12)  # the band itself


def test_the_api684_zone_of_the_literature_rotor_is_capped_on_both_sides(reports):
    # below the band: the 160 Hz critical (AF 439) needs the cap 16 %; above it, the
    # 321 Hz critical (AF 52) needs 26 % (10 + 17 (1 - 1/50.4) capped); the critically
    # damped ones need nothing and widen nothing
    (zone,) = keep_out_zones(reports["aero"][0].result)
    assert (zone.lower_hz, zone.upper_hz) == pytest.approx((200 * 0.84, 280 * 1.26), rel=1e-12)


def shaft_mass(length: float, outer: float, inner: float = 0.0) -> float:
    return STEEL_RHO * math.pi / 4 * (outer ** 2 - inner ** 2) * length


def overhung_rotor(folder: Path, bearings: list[float]) -> Path:
    """A 1 m, 40 mm steel shaft with a 20 kg disk overhung at 0.95 m, on stiff bearings at
    ``bearings`` (m)."""
    text = (ROOT / "problems" / "jeffcott.toml").read_text()
    text = text.split("[[rotor.disk]]")[0] + (
        '[[rotor.disk]]\nname = "disk"\nposition = 0.95\nmass = 20.0\nId = 0.1\nIp = 0.2\n')
    for i, z in enumerate(bearings, 1):
        text += f'\n[[bearing]]\nname = "B{i}"\nposition = {z}\nk = {1e8 * i}\nc = 0.0\n'
    text += "\n[analysis]\nspeed_range_hz = [0.0, 10.0]\nspeed_step_hz = 1.0\n" \
        "campbell_speeds_hz = [0.0]\n"
    path = folder / f"overhung_{len(bearings)}.toml"
    path.write_text(text)
    return path


def test_two_bearings_carry_the_simply_supported_reactions(tmp_path):
    # moments about each bearing: the shaft's weight at its middle (0.5 m), the disk's at
    # 0.95 m, bearings at 0.1 and 0.8 m (both overhangs); the beam is statically
    # determinate, so the stiffness solve must give these to its rounding (bearing stiffness
    # 1e8 N/m against a shaft ~1e6 N/m: condition ~1e4, 1e-10 is ample)
    model = optirotor.assemble(optirotor.load_problem(overhung_rotor(tmp_path, [0.1, 0.8])))
    shaft = shaft_mass(1.0, 0.04)
    assert rotor_mass_kg(model) == pytest.approx(shaft + 20.0, rel=1e-12)
    r1, r2 = two_bearing_reactions_n([(shaft, 0.5), (20.0, 0.95)], 0.1, 0.8)
    loads = static_bearing_loads_n(model)
    assert loads["B1"] == pytest.approx(r1, rel=1e-10)
    assert loads["B2"] == pytest.approx(r2, rel=1e-10)
    assert r1 < 0 < r2  # the overhung disk lifts the shaft off B1: B1 must hold it down


def test_three_bearings_share_the_rotor_weight(tmp_path):
    # statically indeterminate: the shares follow the stiffness, their sum is the weight
    model = optirotor.assemble(optirotor.load_problem(overhung_rotor(tmp_path,
                                                                     [0.0, 0.5, 0.9])))
    loads = static_bearing_loads_n(model)
    weight = STANDARD_GRAVITY * (shaft_mass(1.0, 0.04) + 20.0)
    assert sum(loads.values()) == pytest.approx(weight, rel=1e-10)


@pytest.mark.parametrize("problem", ["two_disk_rotor", "aero_hp_rotor_design"])
def test_the_report_shows_the_static_loads_of_the_bundled_rotors(problem, tmp_path):
    # two_disk_rotor: equal disks at 0.3 and 0.7 m on bearings at 0 and 1 m: half each;
    # the design rotor (a hollow shaft with two disks on bearings at 0.05 and 0.85 m):
    # moments about B1
    source = load_source(ROOT / "problems" / f"{problem}.toml")
    rows = Tables(build_report(source)).tables["static-loads"]
    p = source.problem
    masses = [(shaft_mass(s.length, s.outer_diameter, s.inner_diameter),
               sum(x.length for x in p.shaft[:i]) + s.length / 2) for i, s in enumerate(p.shaft)]
    masses += [(d.mass, d.position) for d in p.disks]
    (b1, b2) = p.bearings
    expected = two_bearing_reactions_n(masses, b1.position, b2.position)
    assert [r[0] for r in rows] == ["B1", "B2"]
    for row, load in zip(rows, expected, strict=True):
        assert float(row[1]) == pytest.approx(load, rel=5e-4)  # shown to 4 digits
    assert sum(float(r[2].rstrip(" %")) for r in rows) == pytest.approx(100.0, abs=0.1)


def test_an_rpm_problem_is_reported_in_rpm_and_a_hz_problem_in_hz(reports):
    source, page = reports["rpm"]
    critical = source.result.critical_speeds_hz[0]
    as_rpm = f"{60 * critical:.0f} rpm ({critical:.4g} Hz)"
    assert "Speeds in rpm with Hz in brackets (the unit of the problem file)" in page
    checks = Tables(page).tables["checks"]
    assert checks[0][1].startswith(f"running: critical 1 at {as_rpm}")
    assert as_rpm in page.split("<h2>Critical speeds</h2>")[0]  # the summary's list
    labels = [ax.get_xlabel() for section, _, f in source.figures for ax in f.axes
              if section in ("Campbell diagram", "Unbalance response and bearing forces")
              and ax.get_xlabel()]
    assert len(labels) == 3 and set(labels) == {"rotor speed (rpm)"}
    hz_source, hz_page = reports["two_disk"]
    summary = hz_page.split("<h2>Critical speeds</h2>")[0]
    assert "35.45 Hz, 109.8 Hz, 255.6 Hz" in summary and " rpm" not in summary
    assert Tables(hz_page).tables["checks"][0][1] == "cruise: critical 1 at 35.45 Hz"
    assert {f[2].axes[0].get_xlabel() for f in hz_source.figures
            if f[0] == "Campbell diagram"} == {"rotor speed (Hz)"}


def test_a_result_file_alone_is_reported_in_rpm_and_says_what_it_lacks(reports, tmp_path):
    source, _ = reports["two_disk"]
    path = tmp_path / "two_disk.json"
    source.result.save(path)
    alone = load_source(path)
    page = build_report(alone)
    assert "Speeds in rpm with Hz in brackets (the result file does not record the unit of " \
        "its problem)" in page
    assert "static-loads" not in Tables(page).tables
    assert "the report was made from a result file alone" in page
    assert not any("at each critical speed" in caption for _, caption, _ in alone.figures)
    with_problem = load_source(path, ROOT / "problems" / "two_disk_rotor.toml")
    assert "static-loads" in Tables(build_report(with_problem)).tables
    with pytest.raises(optirotor.ProblemError, match="the problem is 'jeffcott' but the "
                       "result is of 'two_disk_rotor'"):
        load_source(path, ROOT / "problems" / "jeffcott.toml")


def test_the_campbell_diagram_marks_every_critical_when_fewer_modes_are_computed(tmp_path):
    # two modes: the curves stop at the first pair (~35 Hz); the criticals at 110 and
    # 256 Hz still sit on the 1X line, and the axes hold them
    text = (ROOT / "problems" / "two_disk_rotor.toml").read_text().replace("modes = 12",
                                                                           "modes = 2")
    (tmp_path / "two.toml").write_text(text)
    result = optirotor.analyze(optirotor.load_problem(tmp_path / "two.toml"))
    from optirotor import plotting

    ax = plotting.campbell_figure(result, unit="rpm").axes[0]
    assert max(max(row) for row in result.campbell.damped_hz) < 50.0
    marked = [(x, y) for line in ax.get_lines() if line.get_marker() == "o"
              for x, y in zip(line.get_xdata(), line.get_ydata(), strict=True)]
    expected = [(60 * c, c) for c in result.critical_speeds_hz]
    assert len(expected) == 3
    assert np.ravel(sorted(marked)) == pytest.approx(np.ravel(expected), rel=1e-12)
    assert ax.get_ylim()[1] > max(result.critical_speeds_hz)
    assert ax.get_xlim()[1] > 60 * max(result.critical_speeds_hz)


def test_the_mode_at_a_critical_is_the_critical_speed_searchs_mode(reports):
    # the shape is computed anew from the model at the critical speed: its root must be the
    # one the critical-speed search refined (damped frequency = speed to the search's 1e-10
    # relative tolerance, well within 1e-8; the same log decrement and forward fraction)
    for key in ("two_disk", "aero"):
        source = reports[key][0]
        model = optirotor.assemble(source.problem)
        entries = source.result.extras["critical_speeds"]
        modes = critical_modes(model, source.result.critical_speeds_hz)
        for mode, entry in zip(modes, entries, strict=True):
            assert mode["damped_hz"] == pytest.approx(entry["speed_hz"], rel=1e-8)
            # log dec = -2 pi Re / Im: two eigen-solver paths agree to ~1e-9 |lambda|, so
            # to ~1e-8 in log dec whatever its size
            assert mode["log_dec"] == pytest.approx(entry["log_dec"], abs=1e-7)
            assert mode["forward_fraction"] == pytest.approx(entry["forward_fraction"],
                                                             abs=1e-6)


def test_a_symmetric_rotors_first_critical_mode_is_symmetric():
    # the Jeffcott rotor (disk at mid-span, equal bearings): a circular forward mode,
    # symmetric about the middle, largest there (= 1 by the scaling), y a quarter period
    # behind x; both journals move equally
    model = optirotor.assemble(optirotor.load_problem(ROOT / "problems" / "jeffcott.toml"))
    result = optirotor.analyze(optirotor.load_problem(ROOT / "problems" / "jeffcott.toml"),
                               scope="checks")
    (mode,) = critical_modes(model, result.critical_speeds_hz)
    x = np.array(mode["shape_x"]["real"]) + 1j * np.array(mode["shape_x"]["imag"])
    y = np.array(mode["shape_y"]["real"]) + 1j * np.array(mode["shape_y"]["imag"])
    np.testing.assert_allclose(np.abs(x), np.abs(x)[::-1], atol=1e-9)
    assert np.argmax(np.abs(x)) == len(x) // 2 and abs(x[len(x) // 2]) == pytest.approx(1.0)
    np.testing.assert_allclose(y, -1j * x, atol=1e-9)  # forward: y = Re(-i X e^{iwt})
    j1, j2 = (b["journal"]["real"][0] for b in mode["bearings"])
    assert j1 == pytest.approx(j2, rel=1e-9) and 0 < j1 < 0.1


def test_the_mode_shapes_figure_has_a_panel_per_critical(reports):
    source, _ = reports["aero"]
    (figure,) = [f for _, caption, f in source.figures if "at each critical speed" in caption]
    panels = [ax for ax in figure.axes if ax.get_title()]
    assert len(panels) == len(source.result.critical_speeds_hz) == 8
    assert panels[0].get_title().startswith("1: 160.2 Hz, log dec")  # a Hz problem
    assert all(not t.get_parse_math() for ax in panels for t in [ax.title])


MARKUP = ("<script", "<img", "<b ", "<i>")


def test_every_new_cell_is_escaped(tmp_path):
    # names with markup in the material, disk, bearing and band: they appear in the input
    # tables, the per-critical table's band heading, the static-load table and the checks
    text = (ROOT / "problems" / "two_disk_rotor.toml").read_text()
    for old, new in (("[materials.steel]", '[materials."<i>st$e$l</i>"]'),
                     ('material = "steel"', 'material = "<i>st$e$l</i>"'),
                     ('name = "disk1"', 'name = "<b onclick=x>d1</b>"'),
                     ('name = "B1"', 'name = "<img src=x onerror=alert(1)>"'),
                     ('name = "cruise"', 'name = "<script>alert(2)</script>"')):
        assert old in text
        text = text.replace(old, new)
    (tmp_path / "bad.toml").write_text(text)
    source = load_source(tmp_path / "bad.toml")
    page = build_report(source)
    body = page.split("<style>")[0] + page.split("</style>")[1]
    body = re.sub(r"<img alt='[^'<>]*' src='data:image/png;base64,[^']*'>", "", body)
    assert not any(bad in body for bad in MARKUP)
    tables = Tables(page).tables
    assert tables["static-loads"][0][0] == "<img src=x onerror=alert(1)>"  # shown as text
    assert tables["bearings"][0][0] == "<img src=x onerror=alert(1)>"
    assert "band &lt;script&gt;alert(2)&lt;/script&gt;" in page
    assert "&lt;i&gt;st$e$l&lt;/i&gt;" in page


PROBLEMS = sorted(p.name for p in (ROOT / "problems").glob("*.toml"))


@pytest.mark.parametrize("name", PROBLEMS)
def test_every_bundled_problem_is_reported(name):
    try:
        source = load_source(ROOT / "problems" / name)
    except optirotor.ProblemError as exc:  # a problem analyze refuses has no report
        pytest.skip(f"analyze refuses {name}: {exc}")
    page = build_report(source)
    result = source.result
    tables = Tables(page).tables
    assert len(tables["critical-speeds"]) == max(1, len(result.critical_speeds_hz))
    assert len(tables["checks"]) == max(1, len(result.checks))
    assert len(tables["static-loads"]) == len(source.problem.bearings)
    images = re.findall(r"src='data:image/png;base64,([^']*)'", page)
    assert len(images) == len(source.figures) >= 7
    assert all(base64.b64decode(i)[:8] == b"\x89PNG\r\n\x1a\n" for i in images)
    for heading in ("Summary", "Critical speeds", "Margins", "Input data", "Campbell diagram",
                    "Stability and mode shapes"):
        assert f"<h2>{heading}</h2>" in page
