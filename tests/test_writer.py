"""Writing optimised design values back into problem files (optirotor.spec.writer)."""

from __future__ import annotations

import dataclasses
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from optirotor import load_problem
from optirotor.spec.errors import ProblemError
from optirotor.spec.writer import with_values

pytestmark = pytest.mark.io  # input, output, what is printed: the native kernel only (.ci/run)

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
MARK = "# optimised by optirotor:"
VALUE_LINE = re.compile(r"(\s*[^=]*=\s*)([^\s#]+)(.*)")
OPTIMIZE = """
[optimize]
objective = "min_support_mass"   # keep me
[[optimize.variable]]
target = "support.S1.k"
lower = 1.0e7
upper = 5.0e8
"""
BEARING = """name = "aniso"

[materials.steel]
E = 2.11e11
rho = 7810.0
G = 8.12e10

[rotor]
[[rotor.shaft]]
length = 1.0
outer_diameter = 0.05
material = "steel"
elements = 4

[[bearing]]
name = "B1"
position = 0.0
kxx = {kxx}
kyy = {kyy}
kxy = 1.5e5
cxx = 300.0
cyy = 300.0

[[bearing]]
name = "B2"
position = 1.0
k = 1.0e7

[analysis]
speed_range_hz = [0.0, 100.0]
"""


@pytest.fixture()
def problems(tmp_path: Path) -> Path:
    """A copy of problems/ (with data/, which tables name relative to the problem file)."""
    return Path(shutil.copytree(PROBLEMS, tmp_path / "problems"))


def _new_value(old: float, shaft_length: float, target: str) -> float:
    """A value with a long decimal expansion, different from ``old``, valid for the loader."""
    if target.endswith(".position"):
        return old * 0.987654321 + shaft_length * 0.0123456789
    return old * 1.2345678901234567 if old else 123.456789012345


def _targets(problem) -> dict[str, float]:
    """Every design variable the file can be written with, each set to a new value."""
    olds = {}
    for s in problem.supports:
        if not s.tabulated:
            olds |= {f"support.{s.name}.k": s.stiffness[0], f"support.{s.name}.mass": s.mass,
                     f"support.{s.name}.c": s.damping[0]}
    for b in problem.bearings:
        if b.coefficients is not None:  # given against speed: no single design value
            continue
        olds |= {f"bearing.{b.name}.k": b.stiffness[0][0], f"bearing.{b.name}.c": b.damping[0][0]}
    olds |= {f"disk.{d.name}.position": d.position for d in problem.disks}
    return {t: _new_value(old, problem.shaft_length, t) for t, old in olds.items()}


def _expected(problem, values: dict[str, float]):
    """The problem with the written values put in by hand."""
    supports = {s.name: s for s in problem.supports}
    bearings = {b.name: b for b in problem.bearings}
    disks = {d.name: d for d in problem.disks}
    unbalances = list(problem.unbalances)
    level1 = problem.level1
    for target, v in values.items():
        kind, name, quantity = re.fullmatch(r"(\w+)\.(.+)\.(\w+)", target).groups()
        if kind == "support":
            field = {"k": "stiffness", "c": "damping", "mass": "mass"}[quantity]
            supports[name] = dataclasses.replace(supports[name],
                                                 **{field: v if field == "mass" else (v, v)})
        elif kind == "bearing":
            field = {"k": "stiffness", "c": "damping"}[quantity]
            (_, xy), (yx, _) = getattr(bearings[name], field)
            bearings[name] = dataclasses.replace(bearings[name], **{field: ((v, xy), (yx, v))})
        else:
            disks[name] = dataclasses.replace(disks[name], position=v)
            unbalances = [dataclasses.replace(u, position=v) if u.disk == name else u
                          for u in unbalances]
            if level1 is not None and level1.disk == name:  # Q given by the disk's name
                level1 = dataclasses.replace(level1, location=v)
    return dataclasses.replace(problem, supports=tuple(supports.values()),
                               bearings=tuple(bearings.values()), disks=tuple(disks.values()),
                               unbalances=tuple(unbalances), level1=level1)


def _comparable(problem):
    """The problem with support tables as plain lists (numpy arrays do not compare with ==)."""
    def plain(support):
        if support.structure is not None:  # a realised support: its chain's arrays
            chains = tuple((s.mass.tolist(), s.stiffness.tolist(), s.damping.tolist())
                           for s in support.structure)
            support = dataclasses.replace(support, structure=chains, realisation=None)
        def lists(tables):
            return None if tables is None else tuple(
                (t.file, t.frequency_hz.tolist(), t.dynamic_stiffness.tolist(), t.support)
                for t in tables)
        return dataclasses.replace(support, dynamic_stiffness=lists(support.dynamic_stiffness),
                                   tables=lists(support.tables))
    def listed(element):  # a bearing's or seal's table against speed: its arrays as lists
        table = element.coefficients
        if table is None:
            return element
        fields = tuple((f.name, np.asarray(getattr(table, f.name)).tolist())
                       for f in dataclasses.fields(table)
                       if not f.name.startswith("_") and f.name != "file")  # derived, provenance
        return dataclasses.replace(element, coefficients=fields)
    return dataclasses.replace(problem, supports=tuple(map(plain, problem.supports)),
                               bearings=tuple(map(listed, problem.bearings)),
                               seals=tuple(map(listed, problem.seals)))


def _loadable(path: Path):
    try:
        return load_problem(path)
    except ProblemError as exc:
        pytest.skip(f"the loader refuses {path.name}: {exc}")


@pytest.mark.parametrize("name", sorted(p.name for p in PROBLEMS.glob("*.toml")))
def test_bundled_problem_round_trips_with_new_values(problems: Path, name: str):
    path = problems / name
    original = _loadable(path)
    values = _targets(original)
    assert values
    written = path.with_name("optimized_" + name)
    written.write_text(with_values(path.read_text(), values, str(path)), encoding="utf-8")
    reloaded = load_problem(written)
    # exact: the written numbers are repr()s that read back to the same doubles, and a
    # realised support's chain is refitted by the same function from the same table file in
    # this process (identical by construction); a value written lossily would differ
    assert _comparable(reloaded) == _comparable(_expected(original, values))
    assert _comparable(reloaded) != _comparable(original)


@pytest.mark.parametrize("name", sorted(p.name for p in PROBLEMS.glob("*.toml")))
def test_only_the_changed_lines_differ_and_comments_survive(name: str):
    text = (PROBLEMS / name).read_text()
    values = _targets(load_problem(PROBLEMS / name))
    original, out = text.split("\n"), with_values(text, values, name).split("\n")
    j, replaced, inserted, i = 0, 0, 0, 0
    aligned = ""  # the last output line that stands for a line of the original
    while i < len(out):
        if not out[i].startswith(MARK):
            assert out[i] == original[j]  # every other line, comments included, as written
            aligned, i, j = out[i], i + 1, j + 1
            continue
        edited = VALUE_LINE.fullmatch(out[i + 1])
        before = VALUE_LINE.fullmatch(original[j])
        if before and edited.group(1, 3) == before.group(1, 3):  # key, spacing, inline comment
            aligned, replaced, j = out[i + 1], replaced + 1, j + 1
        else:  # a new line right under the table's name (after any others inserted there)
            assert edited.group(1).split("=")[0].strip() in {"mass", "c"}
            assert aligned.startswith("name = ")
            inserted += 1
        assert float(edited.group(2)) in values.values()
        i += 2
    assert j == len(original)
    assert replaced + inserted == sum(1 for line in out if line.startswith(MARK)) > 0


def test_inline_comment_and_spacing_are_kept():
    text = (PROBLEMS / "aero_hp_rotor_static.toml").read_text()
    out = with_values(text, {"support.S1.c": 400.0, "support.S2.c": 234.0})
    assert "c = 400.0      # Im K_D / w of the S1 table at 162 Hz (the same" in out
    assert f"{MARK} support.S1.c 349.4 -> 400.0\nc = 400.0" in out
    assert "c = 234.0      # Im K_D / w of the S2 table at 162 Hz" in out  # unchanged: no note
    assert out.count(MARK) == 1


@pytest.mark.parametrize("line", ["k=1.0e8#stiff", "  k   =   100_000_000   # pedestal",
                                  '"k" = 1e8', "k = +1.0E8\t# tab"])
def test_keys_written_with_other_spacing(line: str):
    text = f'[[support]]\nname = "S1"\n{line}\n[[bearing]]\nname = "B1"\nk = 1.0\n'
    out = with_values(text, {"support.S1.k": 0.1 + 0.2})
    edited = out.split("\n")[3]
    assert edited.startswith(line[:len(line) - len(line.lstrip())])
    assert repr(0.1 + 0.2) in edited
    assert "#" not in line or edited.endswith(line[line.index("#"):])
    assert out.split("\n")[2].lstrip() == f"{MARK} support.S1.k 100000000.0 -> {0.1 + 0.2!r}"


def test_crlf_file_keeps_its_line_endings():
    text = '[[support]]\r\nname = "S1"\r\nk = 1.0e8\r\n'
    out = with_values(text, {"support.S1.k": 2.0e8, "support.S1.mass": 3.0})
    assert "\n" not in out.replace("\r\n", "")
    assert out == ('[[support]]\r\nname = "S1"\r\n'
                   f"{MARK} support.S1.mass 0.0 -> 3.0\r\nmass = 3.0\r\n"
                   f"{MARK} support.S1.k 100000000.0 -> 200000000.0\r\nk = 200000000.0\r\n")


def test_absent_keys_are_inserted_after_the_name_line(problems: Path):
    path = problems / "aero_hp_rotor.toml"  # bearings without c
    out = with_values(path.read_text(), {"bearing.B1.c": 75.5}, str(path))
    lines = out.split("\n")
    at = lines.index('name = "B1"')
    assert lines[at + 1:at + 3] == [f"{MARK} bearing.B1.c 0.0 -> 75.5", "c = 75.5"]
    path.write_text(out)
    assert load_problem(path).bearings[0].damping == ((75.5, 0.0), (0.0, 75.5))


def test_mass_absent_means_zero_and_is_inserted(problems: Path):
    text = (problems / "jeffcott_support_mass.toml").read_text()
    text = text.replace('name = "S1"\nmass = 8.0\n', 'name = "S1"\n')
    out = with_values(text, {"support.S1.mass": 5.0})
    assert f'name = "S1"\n{MARK} support.S1.mass 0.0 -> 5.0\nmass = 5.0\nk = 8.0e5' in out


def test_anisotropic_bearing_raises_naming_the_target():
    text = BEARING.format(kxx="1.0e7", kyy="2.0e7")
    with pytest.raises(ValueError, match=r"aniso\.toml.*'bearing\.B1\.k'.*anisotropic"):
        with_values(text, {"bearing.B1.k": 3.0e7}, "aniso.toml")


def test_equal_direct_terms_are_both_set_and_cross_terms_kept(tmp_path: Path):
    text = BEARING.format(kxx="1.0e7", kyy="1e7")
    out = with_values(text, {"bearing.B1.k": 3.0e7, "bearing.B1.c": 450.0})
    assert out.count(MARK) == 4  # kxx, kyy, cxx, cyy
    path = tmp_path / "p.toml"
    path.write_text(out)
    bearing = load_problem(path).bearings[0]
    assert bearing.stiffness == ((3.0e7, 1.5e5), (0.0, 3.0e7))
    assert bearing.damping == ((450.0, 0.0), (0.0, 450.0))


def test_support_given_by_kxx_kyy():
    text = '[[support]]\nname = "S1"\nkxx = 5e7  # x\nkyy = 5e7  # y\n'
    out = with_values(text, {"support.S1.k": 6e7})
    assert "kxx = 60000000.0  # x\n" in out and "kyy = 60000000.0  # y\n" in out
    with pytest.raises(ValueError, match="anisotropic"):
        with_values(text.replace("kyy = 5e7", "kyy = 4e7"), {"support.S1.k": 6e7})


def test_optimize_section_is_kept_and_the_file_can_be_written_again(problems: Path):
    path = problems / "two_disk_rotor.toml"
    path.write_text(path.read_text() + OPTIMIZE)
    original = load_problem(path)
    once = with_values(path.read_text(), {"support.S1.k": 7.5e7}, str(path))
    twice = with_values(once, {"support.S1.k": 8.25e7}, str(path))
    assert OPTIMIZE in twice
    assert f"{MARK} support.S1.k 50000000.0 -> 75000000.0\n" \
           f"{MARK} support.S1.k 75000000.0 -> 82500000.0\nk = 82500000.0\n" in twice
    path.write_text(twice)
    reloaded = load_problem(path)
    assert reloaded.optimize == original.optimize
    assert reloaded == _expected(original, {"support.S1.k": 8.25e7})


def test_unchanged_value_leaves_the_text_alone():
    text = (PROBLEMS / "two_disk_rotor.toml").read_text()
    assert with_values(text, {"support.S1.k": 5.0e7, "support.S1.c": 1000}) == text
    assert with_values(text, {}) == text


def test_table_names_inside_strings_and_arrays_are_not_headers(tmp_path: Path):
    text = (PROBLEMS / "two_disk_rotor.toml").read_text().replace(
        'name = "two_disk_rotor"',
        'name = """two_disk_rotor\n[[support]]\nname = "S1"\nk = 1.0\n"""')
    text = text.replace("speed_range_hz = [1.0, 500.0]", "speed_range_hz = [\n  1.0,\n  500.0,\n]")
    out = with_values(text, {"support.S1.k": 6e7})
    assert '[[support]]\nname = "S1"\nk = 1.0\n"""' in out
    path = tmp_path / "p.toml"
    path.write_text(out)
    assert load_problem(path).supports[0].stiffness == (6e7, 6e7)


@pytest.mark.parametrize(("target", "message"), [
    ("support.S1.x", "'support.S1.x' is not a design variable; valid: support.NAME.k"),
    ("rotor.S1.k", "'rotor.S1.k' is not a design variable"),
    ("disk.disk1.k", "'disk.disk1.k' is not a design variable"),
    ("support..k", "'support..k' is not a design variable"),
    ("support.S9.k", r"'support.S9.k': no \[\[support\]\] named 'S9' \(declared: 'S1'\)"),
    ("disk.S1.position", r"no \[\[rotor.disk\]\] named 'S1' \(declared: 'disk1', 'disk2'\)"),
])
def test_unknown_target_or_name_raises(target: str, message: str):
    text = (PROBLEMS / "two_disk_rotor.toml").read_text()
    with pytest.raises(ValueError, match="two_disk_rotor.toml: .*" + message):
        with_values(text, {target: 1.0}, "problems/two_disk_rotor.toml")


def test_tabulated_support_gets_its_added_modification_and_bad_values_raise(tmp_path):
    # a tabulated support's k/mass are the added modification (absent: 0): inserted
    text = (PROBLEMS / "aero_hp_rotor.toml").read_text()
    written = with_values(text, {"support.S1.k": 1e7, "support.S1.mass": 3.5}, "aero.toml")
    assert "k = 10000000.0" in written and "mass = 3.5" in written
    shutil.copytree(PROBLEMS / "data", tmp_path / "data")
    (tmp_path / "aero.toml").write_text(written)
    s1 = load_problem(tmp_path / "aero.toml").supports[0]
    assert s1.tabulated and s1.stiffness == (1e7, 1e7) and s1.mass == 3.5
    with pytest.raises(ValueError, match="'bearing.B1.k': value nan is not finite"):
        with_values(text, {"bearing.B1.k": float("nan")}, "aero.toml")
    with pytest.raises(ValueError, match="not valid TOML"):
        with_values("k = = 1", {"support.S1.k": 2.0}, "bad.toml")


# Every form in which TOML (and so the loader) lets a file write the arrays of tables that hold
# design-variable targets: one [[...]] header per table, or an inline array at the top, under
# [rotor], as a dotted key, over several lines, with quoted keys and CRLF line ends.
_SUPPORTS = {
    "headers": '[[support]]\nname = "S1"\nk = 8.0e5\n',
    "inline": 'support = [{ name = "S1", k = 8.0e5 }]\n',
    "inline, lines and comments": 'support = [   # pedestals\n  { name = "S1", k = 8.0e5 },\n]\n',
    "inline, quoted keys": 'support = [{ "name" = "S1", \'k\' = 8.0e5, mass = 0.0 }]\n',
    "inline, anisotropic spelling": 'support = [{ name = "S1", kxx = 8.0e5, kyy = 8.0e5 }]\n',
}
_DISKS = {
    "headers": ('[rotor]\n[[rotor.disk]]\nname = "disk"\nposition = 0.5\nmass = 10.0\n'
                'Id = 0.0\nIp = 0.0\n'),
    "under [rotor]":
        '[rotor]\ndisk = [{ name = "disk", position = 0.5, mass = 10.0, Id = 0, Ip = 0 }]\n',
    "dotted key": 'rotor.disk = [{ name = "disk", position = 0.5, mass = 10.0, Id = 0, Ip = 0 }]\n',
}
_REST = """
[materials.light]
E = 2.11e11
rho = 1.0e-3
G = 8.12e10

[[rotor.shaft]]
length = 1.0
outer_diameter = 0.03
material = "light"
elements = 8

[[bearing]]
name = "B1"
position = 0.0
k = 5.0e6
support = "S1"

[[bearing]]
name = "B2"
position = 1.0
k = 5.0e6

[analysis]
speed_range_hz = [0.0, 100.0]
"""


@pytest.mark.parametrize("disks", sorted(_DISKS))
@pytest.mark.parametrize("supports", sorted(_SUPPORTS))
@pytest.mark.parametrize("newline", ["\n", "\r\n"])
def test_every_form_the_loader_accepts_round_trips(tmp_path, supports: str, disks: str,
                                                   newline: str):
    # write the design into each form, load it back: the loader sees exactly the new values
    # and nothing else changed (compared with the same values set on the loaded problem)
    from optirotor.optimize.design import get_value
    from optirotor.optimize.design import with_values as set_values

    parts = sorted([_SUPPORTS[supports], _DISKS[disks]], key=lambda p: p.startswith("["))
    text = 'name = "forms"\n' + "".join(parts) + _REST  # top-level keys before any header
    text = text.replace("\n", newline)
    new = {"support.S1.k": 2.5e6, "support.S1.mass": 13.906, "support.S1.c": 40.0,
           "disk.disk.position": 0.4375, "bearing.B1.k": 7.0e6}
    (tmp_path / "before.toml").write_text(text, newline="")
    before = load_problem(tmp_path / "before.toml")
    (tmp_path / "after.toml").write_text(with_values(text, new, "forms.toml"), newline="")
    after = load_problem(tmp_path / "after.toml")
    assert {t: get_value(after, t) for t in new} == new
    expected = set_values(before, list(new), list(new.values()))
    for field in ("supports", "bearings", "disks", "shaft", "analysis"):
        assert getattr(after, field) == getattr(expected, field), field
