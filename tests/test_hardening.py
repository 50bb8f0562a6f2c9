"""Reproducers of false verdicts and internal errors on hostile or careless input.

Each file under tests/data/bad/ is one reported case, committed as it was found; the test
asserts the exact outcome: the problem is refused with a ProblemError naming file, table and
field (exit 2 from the CLI, one line, no traceback), never a PASS on something unchecked or a
FEASIBLE design that the loader itself would refuse.
"""

from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import ROOT

from optirotor.spec.errors import ProblemError
from optirotor.spec.loader import load_problem

BAD = ROOT / "tests" / "data" / "bad"

REFUSED = [
    # the speed range is 0-20 Hz and the band 25-35 Hz: no critical of the band was ever
    # computed, and `check` said PASS (1 of 1)
    ("band_outside_speed_range_false_pass", "operating_band[1]", "max_hz",
     "reaches 40.25 Hz, above the top of [analysis] speed_range (20 Hz)"),
    # a lower bound of -50 kg returned support.S1.mass = -5.61 as FEASIBLE
    ("optimize_negative_mass_bound_FEASIBLE", "optimize.variable[1]", "lower",
     "mass must be >= 0 kg, got -50"),
    # the same with a negative bearing damping
    ("optimize_negative_damping_bound_FEASIBLE", "optimize.variable[2]", "lower",
     "c must be >= 0 N s/m, got -10000"),
    # 1e-300 .. 1e300: 600 decades, the log scaling overflowed (internal error)
    ("optimize_bounds_1e-300_1e300_internal", "optimize.variable[1]", "upper",
     "spans more than 12 decades"),
    # an [optimize] table without variables: internal error in the transcription
    ("optimize_no_variables_internal_error", "optimize", "variable",
     "at least one [[optimize.variable]]"),
    # the same target twice was accepted (two NLP variables for one quantity)
    ("optimize_duplicate_target_accepted", "optimize.variable[2]", "target",
     "'support.S1.mass' is already a design variable"),
    # both bearings at x = 0: the rotor tilts freely about them (a 0 Hz mode), and `check`
    # passed
    ("all_bearings_one_position_passes", "bearing[2]", "position",
     "with kxx > 0 at one position only (0 m)"),
    # every bearing k = 0: a free rotor, NaN whirl fractions, and `check` passed
    ("free_rotor_all_bearings_k0_passes", "bearing[2]", "k", "with kxx > 0 at no position"),
    # Ip = 100 Id: no rigid body has Ip > Id_x + Id_y = 2 Id
    ("disk_Ip_100x_Id_accepted", "rotor.disk[1]", "Ip", "is more than 2 Id = 0.02"),
]


@pytest.mark.parametrize("name, table, field, reason", REFUSED, ids=[r[0] for r in REFUSED])
def test_reproducer_is_refused_naming_file_table_and_field(name, table, field, reason):
    path = BAD / f"{name}.toml"
    with pytest.raises(ProblemError) as caught:
        load_problem(path)
    error = caught.value
    assert (error.file, error.table, error.field) == (str(path), table, field)
    assert reason in error.reason


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "optirotor.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)


@pytest.mark.parametrize("command", ["analyze", "optimize", "check"])
def test_the_cli_refuses_the_unchecked_band_with_exit_2(command, tmp_path):
    path = BAD / "band_outside_speed_range_false_pass.toml"
    out = ["--out", tmp_path / "out"] if command == "optimize" else []
    run = run_cli(command, path, *out)
    where = f"error: {path}: [operating_band[1]] field 'max_hz'"
    assert run.returncode == 2 and "Traceback" not in run.stderr + run.stdout
    if command == "check":  # check's report names the file INVALID, then the error
        assert run.stdout.startswith(f"{path}: INVALID\n  {where}")
        assert "PASS" not in run.stdout
    else:
        assert run.stderr.startswith(where) and run.stderr.count("\n") == 1
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("margin, top", [("0.1", 38.5), ('"api684"', 44.1)])
def test_a_band_whose_margin_zone_reaches_past_the_range_is_refused(margin, top, tmp_path):
    # 25-35 Hz in a 0-40 Hz range: the band fits, its keep-out zone (35 x 1.1 = 38.5 Hz)
    # too; api684 may require 26 % above the band (35 x 1.26 = 44.1 Hz), which does not
    text = (BAD / "band_outside_speed_range_false_pass.toml").read_text()
    text = text.replace("speed_range_hz = [0.0, 20.0]", "speed_range_hz = [0.0, 40.0]")
    text = text.replace("margin = 0.15", f"margin = {margin}")
    assert "speed_range_hz = [0.0, 40.0]" in text and f"margin = {margin}" in text
    path = tmp_path / "p.toml"
    path.write_text(text)
    if top < 40.0:
        assert load_problem(path).operating_bands[0].max_hz == 35.0
    else:
        with pytest.raises(ProblemError, match=f"reaches {top:g} Hz"):
            load_problem(path)
