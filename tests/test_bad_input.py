"""Invalid problem files are refused by the loader with a ProblemError naming file, table, field.

Every bad case is the minimal valid problem below with one small edit; the test asserts the
table (``rotor.disk[1]`` is the first ``[[rotor.disk]]``), the field and a key phrase of the
reason. The CLI tests run the real console script and check exit code 2 and a one-line message.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from optirotor.spec.errors import ProblemError
from optirotor.spec.loader import load_problem

pytestmark = pytest.mark.io  # input, output, what is printed: the native kernel only (.ci/run)

DISK_GEOMETRY = 'width = 0.07\nouter_diameter = 0.28\ninner_diameter = 0.04\nmaterial = "steel"\n'
ANALYSIS = "[analysis]\nspeed_range_hz = [0.0, 100.0]\nspeed_step_hz = 0.5\n"

VALID = f"""\
name = "mini"

[materials.steel]
E = 2.11e11
rho = 7810.0
G = 8.12e10

[rotor]
element = "timoshenko"

[[rotor.shaft]]
length = 1.0
outer_diameter = 0.04
material = "steel"
elements = 4

[[rotor.disk]]
name = "disk"
position = 0.5
{DISK_GEOMETRY}
[[bearing]]
name = "B1"
position = 0.0
k = 1.0e8
c = 200.0
support = "S1"

[[bearing]]
name = "B2"
position = 1.0
k = 2.0e8

[[support]]
name = "S1"
mass = 20.0
k = 5.0e7

[[unbalance]]
disk = "disk"
magnitude = 1.0e-4

{ANALYSIS}
[[operating_band]]
name = "running"
min_hz = 60.0
max_hz = 75.0
margin = 0.15

[[force_limit]]
bearing = "B1"
max_n = 500.0
"""

# (id, text to replace, replacement, table, field, key phrase of the reason)
CASES = [
    ("unknown-key-top", 'name = "mini"\n', 'name = "mini"\ncolour = "red"\n',
     "top level", "colour", "is not a known field here"),
    ("unknown-key-shaft", "elements = 4\n", "elements = 4\nlenght = 1.0\n",
     "rotor.shaft[1]", "lenght", "is not a known field here"),
    ("unknown-key-bearing", "c = 200.0\n", "c = 200.0\nkx = 1.0\n",
     "bearing[1]", "kx", "is not a known field here"),
    ("missing-name", 'name = "mini"\n', "", "top level", "name", "is required"),
    ("empty-name", 'name = "mini"\n', 'name = ""\n', "top level", "name", "must not be empty"),
    ("disk-without-inertia", DISK_GEOMETRY, "", "rotor.disk[1]", "mass",
     "or the geometry width"),
    ("missing-shaft-material", 'outer_diameter = 0.04\nmaterial = "steel"\n',
     "outer_diameter = 0.04\n", "rotor.shaft[1]", "material", "is required"),
    ("missing-unbalance-magnitude", "magnitude = 1.0e-4\n", "",
     "unbalance[1]", "magnitude", "is required"),
    ("missing-bearing-k", "k = 1.0e8\n", "", "bearing[1]", "k", "or 'kxx' and 'kyy'"),
    ("missing-analysis", ANALYSIS, "", "top level", "analysis", "is required"),
    ("negative-length", "length = 1.0", "length = -1.0", "rotor.shaft[1]", "length",
     "must be > 0, got -1"),
    ("negative-disk-mass", DISK_GEOMETRY, "mass = -1.0\nId = 0.2\nIp = 0.4\n",
     "rotor.disk[1]", "mass", "must be > 0, got -1"),
    ("zero-disk-mass", DISK_GEOMETRY, "mass = 0.0\nId = 0.2\nIp = 0.4\n",
     "rotor.disk[1]", "mass", "must be > 0, got 0"),
    ("negative-bearing-k", "k = 1.0e8", "k = -1.0e8", "bearing[1]", "k", "must be >= 0"),
    ("negative-support-k", "k = 5.0e7", "k = -5.0e7", "support[1]", "k", "must be >= 0"),
    ("zero-support-k", "k = 5.0e7", "k = 0.0", "support[1]", "k", "must be > 0"),
    ("negative-support-mass", "mass = 20.0", "mass = -20.0", "support[1]", "mass",
     "must be >= 0"),
    ("disk-outside-shaft", "position = 0.5", "position = 1.5", "rotor.disk[1]", "position",
     "is outside the shaft (0 to 1 m)"),
    ("bearing-outside-shaft", "position = 1.0", "position = 1.2", "bearing[2]", "position",
     "is outside the shaft (0 to 1 m)"),
    ("bearing-before-shaft", "position = 0.0", "position = -0.1", "bearing[1]", "position",
     "is outside the shaft"),
    ("unknown-material", 'material = "steel"\nelements', 'material = "iron"\nelements',
     "rotor.shaft[1]", "material", "'iron' is not declared; declared materials: steel"),
    ("unknown-support", 'support = "S1"', 'support = "S9"', "bearing[1]", "support",
     "'S9' is not a declared [[support]] (declared: S1)"),
    ("shaft-inner-equals-outer", "outer_diameter = 0.04\n",
     "outer_diameter = 0.04\ninner_diameter = 0.04\n", "rotor.shaft[1]", "inner_diameter",
     "must be smaller than outer_diameter"),
    ("disk-inner-above-outer", "inner_diameter = 0.04", "inner_diameter = 0.3",
     "rotor.disk[1]", "inner_diameter", "must be smaller than outer_diameter"),
    ("speed-range-reversed", "[0.0, 100.0]", "[100.0, 0.0]", "analysis", "speed_range_hz",
     "high > low"),
    ("speed-range-equal-ends", "[0.0, 100.0]", "[50.0, 50.0]", "analysis", "speed_range_hz",
     "high > low"),
    ("string-for-number", "length = 1.0", 'length = "1.0"', "rotor.shaft[1]", "length",
     "must be a number, got a string"),
    ("boolean-for-number", "k = 1.0e8", "k = true", "bearing[1]", "k",
     "must be a number, got a boolean"),
    ("speed-range-hz-and-rpm", "speed_step_hz", "speed_range_rpm = [0.0, 6000.0]\nspeed_step_hz",
     "analysis", "speed_range_hz", "'speed_range_rpm' are both given; give exactly one"),
    ("band-min-hz-and-rpm", "min_hz = 60.0\n", "min_hz = 60.0\nmin_rpm = 3600.0\n",
     "operating_band[1]", "min_hz", "'min_rpm' are both given; give exactly one"),
    ("band-rpm-reversed", "min_hz = 60.0\nmax_hz = 75.0", "min_rpm = 4500.0\nmax_rpm = 3600.0",
     "operating_band[1]", "max_rpm", "must be above its bottom"),
    ("nan", "mass = 20.0", "mass = nan", "support[1]", "mass", "must be finite, got nan"),
    ("inf", "k = 1.0e8", "k = inf", "bearing[1]", "k", "must be finite, got inf"),
    ("inf-in-list", "[0.0, 100.0]", "[0.0, inf]", "analysis", "speed_range_hz",
     "must be finite"),
    ("duplicate-disk-bearing-name", 'name = "disk"', 'name = "B1"', "bearing[1]", "name",
     "'B1' is already used by rotor.disk[1]"),
    ("support-serves-two-bearings", "k = 2.0e8\n", 'k = 2.0e8\nsupport = "S1"\n',
     "bearing[2]", "support", "already serves bearing 'B1'; a support serves one bearing"),
    ("disk-geometry-and-mass", "width = 0.07\n", "width = 0.07\nmass = 30.0\n",
     "rotor.disk[1]", "mass", "give either the geometry"),
    ("bearing-k-and-kxx", "k = 1.0e8\n", "k = 1.0e8\nkxx = 1.0e8\n", "bearing[1]", "k",
     "give either 'k' (isotropic) or 'kxx' and 'kyy', not both"),
    ("kxx-without-kyy", "k = 1.0e8\n", "kxx = 1.0e8\n", "bearing[1]", "kyy",
     "is required when 'kxx' is given"),
    ("invalid-toml", 'name = "mini"', 'name = "mini', None, None, "is not valid TOML"),
    ("zero-elements", "elements = 4", "elements = 0", "rotor.shaft[1]", "elements",
     "must be >= 1, got 0"),
    ("float-elements", "elements = 4", "elements = 2.5", "rotor.shaft[1]", "elements",
     "must be an integer, got a float"),
    ("margin-string", "margin = 0.15", 'margin = "api"', "operating_band[1]", "margin",
     "valid: 'api684'"),
    ("force-limit-unknown-bearing", 'bearing = "B1"', 'bearing = "B7"', "force_limit[1]",
     "bearing", "'B7' is not a bearing; bearings: B1, B2"),
    ("unknown-element", 'element = "timoshenko"', 'element = "rayleigh"', "rotor", "element",
     "valid: 'timoshenko', 'euler_bernoulli'"),
]


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "problem.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _edited(old: str, new: str) -> str:
    assert VALID.count(old) == 1, f"edit anchor {old!r} is not unique in VALID"
    return VALID.replace(old, new)


def test_minimal_problem_is_valid(tmp_path):
    problem = load_problem(_write(tmp_path, VALID))
    assert [b.name for b in problem.bearings] == ["B1", "B2"]
    assert problem.bearings[0].support == "S1"


@pytest.mark.parametrize("old, new, table, field, phrase",
                         [case[1:] for case in CASES], ids=[case[0] for case in CASES])
def test_invalid_problem_is_refused(tmp_path, old, new, table, field, phrase):
    path = _write(tmp_path, _edited(old, new))
    with pytest.raises(ProblemError, match=re.escape(phrase)) as info:
        load_problem(path)
    exc = info.value
    assert (exc.file, exc.table, exc.field) == (str(path), table, field)
    assert phrase in exc.reason
    assert str(exc).startswith(f"{path}: ")


def test_missing_file_is_refused(tmp_path):
    path = tmp_path / "nowhere.toml"
    with pytest.raises(ProblemError, match="cannot read the problem file") as info:
        load_problem(path)
    assert (info.value.file, info.value.table, info.value.field) == (str(path), None, None)


def test_non_utf8_file_is_refused(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(VALID.replace('"mini"', '"m\xfcller"').encode("latin-1"))
    with pytest.raises(ProblemError, match="not UTF-8") as info:
        load_problem(path)
    assert (info.value.file, info.value.table, info.value.field) == (str(path), None, None)


def _run_cli(path: Path) -> subprocess.CompletedProcess:
    script = Path(sys.executable).with_name("optirotor")
    command = [str(script)] if script.exists() else [sys.executable, "-m", "optirotor.cli"]
    return subprocess.run([*command, "analyze", str(path)], capture_output=True, text=True,
                          timeout=120)


@pytest.mark.parametrize("old, new, where", [
    ("length = 1.0", "length = -1.0", "[rotor.shaft[1]] field 'length': must be > 0"),
    ('support = "S1"', 'support = "S9"', "[bearing[1]] field 'support': 'S9' is not"),
], ids=["negative-length", "unknown-support"])
def test_cli_exits_2_with_one_line(tmp_path, old, new, where):
    path = _write(tmp_path, _edited(old, new))
    run = _run_cli(path)
    assert run.returncode == 2
    assert "Traceback" not in run.stderr
    assert run.stderr.count("\n") == 1
    assert run.stderr.startswith(f"error: {path}: {where}")
    assert run.stdout == ""


def test_cli_missing_file_exits_2(tmp_path):
    path = tmp_path / "nowhere.toml"
    run = _run_cli(path)
    assert run.returncode == 2
    assert "Traceback" not in run.stderr
    assert run.stderr.count("\n") == 1
    assert run.stderr.startswith(f"error: {path}: cannot read the problem file")


def test_a_problem_error_keeps_its_parts_through_a_process_pool():
    # errors raised in worker processes come back pickled: rebuilt from its composed
    # message, it said "<problem>: p.toml: ..." (the file prefix twice)
    import pickle

    error = ProblemError("must be > 0, got -1.0", file="p.toml", table="rotor.shaft[1]",
                         field="length")
    again = pickle.loads(pickle.dumps(error))
    assert str(again) == str(error) == \
        "p.toml: [rotor.shaft[1]] field 'length': must be > 0, got -1.0"
    assert (again.reason, again.file, again.table, again.field) == \
        ("must be > 0, got -1.0", "p.toml", "rotor.shaft[1]", "length")
