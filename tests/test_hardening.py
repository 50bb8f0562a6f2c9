"""Reproducers of false verdicts and internal errors on hostile or careless input.

Each file under tests/data/bad/ is one reported case, committed as it was found; the test
asserts the exact outcome: the problem is refused with a ProblemError naming file, table and
field (exit 2 from the CLI, one line, no traceback), never a PASS on something unchecked or a
FEASIBLE design that the loader itself would refuse.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from builders import closed_form_mass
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
    # 1e-300 .. 1e300: the log scaling overflowed (internal error)
    ("optimize_bounds_1e-300_1e300_internal", "optimize.variable[1]", "upper",
     "1e+300 is beyond 1e+20 in magnitude"),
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


# one change each of more/base.toml (a small rotor whose 29.5 Hz critical lies in its band)
REFUSED += [
    ("more/k_1e300", "bearing[1]", "k", "1e+300 is beyond 1e+20"),  # LAPACK geev error
    ("more/k_1e50", "bearing[1]", "k", "1e+50 is beyond 1e+20"),  # ran, on nonsense
    ("more/unb_1e300", "unbalance[1]", "magnitude", "1e+300 is beyond 1e+20"),  # NaN in JSON
    # 1e8 sweep points tried to allocate 65.6 GiB
    ("more/step_1e-6", "analysis", "speed_step_hz", "gives 1e+08 sweep points"),
    ("more/elements_1e5", "rotor.shaft[1]", "elements", "at most 1000 in all"),  # 1.16 TiB
    ("more/elements_2p63", "rotor.shaft[1]", "elements", "at most 1000 in all"),  # IndexError
    ("more/free_rotor", "bearing[2]", "k", "at no position"),
    ("more/ip_gt_2id", "rotor.disk[1]", "Ip", "is more than 2 Id"),
    ("more/band_outside_range", "operating_band[1]", "max_hz", "above the top of"),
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


def test_a_control_character_in_a_name_leaves_the_junit_xml_parseable(tmp_path):
    # a band named "run\u0001ning": XML 1.0 cannot carry U+0001 even escaped, and the
    # report did not parse; the character is written as the text \u0001 instead
    import xml.etree.ElementTree as ET

    target = tmp_path / "checks.xml"
    run = run_cli("check", BAD / "junit_control_char_invalid_xml.toml", "--junit", target)
    assert run.returncode in (0, 1) and "Traceback" not in run.stderr
    root = ET.parse(target).getroot()
    names = [case.get("name") for case in root.iter("testcase")]
    assert "run\\u0001ning/critical-1" in names  # the stable id: band and mode order


def tabulated_problem(folder, s1_file, allow=False):
    """The literature rotor with S1's table at ``s1_file`` (as written in the file) and S2's
    by its absolute path in the repository (inside the working directory)."""
    text = (ROOT / "problems" / "aero_hp_rotor.toml").read_text()
    s1 = 'file = "data/aero_S1_dynamic_stiffness.csv"'
    assert s1 in text
    text = text.replace(s1, f'file = "{s1_file}"')
    text = text.replace('file = "data/', f'file = "{(ROOT / "problems").as_posix()}/data/')
    path = folder / "p.toml"
    path.write_text(text)
    return load_problem(path, allow_outside_tables=allow)


@pytest.mark.parametrize("target", ["/etc/passwd", "../../../../../../etc/passwd",
                                    "/proc/self/environ"])
def test_a_table_path_outside_the_problem_folder_is_refused_without_reading_it(target,
                                                                             tmp_path):
    with pytest.raises(ProblemError) as caught:
        tabulated_problem(tmp_path, target)
    error = caught.value
    assert error.field == "file" and "--allow-outside-tables" in error.reason
    assert "root:" not in str(error) and "PATH=" not in str(error)


def test_an_allowed_outside_file_that_is_no_table_is_refused_without_echoing_it(tmp_path):
    with pytest.raises(ProblemError, match="the header must be") as caught:
        tabulated_problem(tmp_path, "/etc/passwd", allow=True)
    assert "root" not in str(caught.value)


@pytest.mark.parametrize("kind", ["device", "fifo", "folder"])
def test_a_table_that_is_not_a_regular_file_is_refused_at_once(kind, tmp_path):
    import os

    if kind == "device":
        target = "/dev/zero"  # was read to 2.7 GB before failing
    elif kind == "fifo":  # a reader would wait forever for a writer
        os.mkfifo(tmp_path / "pipe.csv")
        target = "pipe.csv"
    else:
        (tmp_path / "dir.csv").mkdir()
        target = "dir.csv"
    with pytest.raises(ProblemError, match="is not a regular file"):
        tabulated_problem(tmp_path, target, allow=True)


def test_a_table_with_a_megabyte_cell_is_refused_naming_the_file(tmp_path):
    # csv's field limit (128 kB) raised csv.Error: an internal error
    (tmp_path / "big.csv").write_text("frequency_hz,real,imag\n" + "1" * 2**20 + ",1,0\n")
    with pytest.raises(ProblemError, match="is not a CSV table") as caught:
        tabulated_problem(tmp_path, "big.csv")
    assert caught.value.file.endswith("big.csv")


def test_a_byte_order_mark_before_the_header_is_accepted(tmp_path):
    table = (ROOT / "problems" / "data" / "aero_S1_dynamic_stiffness.csv").read_text()
    (tmp_path / "bom.csv").write_text("\ufeff" + table, encoding="utf-8")
    problem = tabulated_problem(tmp_path, "bom.csv")
    assert problem.supports[0].tabulated


def test_a_malformed_uff_record_is_refused_naming_the_file(tmp_path):
    # 121 frequencies, 120 values: zip(..., strict=True) raised ValueError, exit 3
    pytest.importorskip("pyuff")
    import shutil

    shutil.copy(BAD / "mdata" / "2844_S1.uff", tmp_path / "s1.uff")
    with pytest.raises(ProblemError, match="121 abscissa values but 120 ordinate values") as \
            caught:
        tabulated_problem(tmp_path, "s1.uff")
    assert caught.value.file.endswith("s1.uff")


def test_debug_prints_the_traceback_of_the_error(tmp_path):
    run = run_cli("--debug", "analyze", tmp_path / "missing.toml")
    assert run.returncode == 2
    assert "Traceback (most recent call last)" in run.stderr and "NoneType: None" not in \
        run.stderr


MARKUP = ("<script", "<img src=x", "<b onmouseover", "\"><img")


@pytest.mark.figures
@pytest.mark.parametrize("source", ["xss_support_name.toml", "report_crafted_result_xss.json"])
def test_the_report_shows_markup_from_its_input_as_text(source, tmp_path):
    # names with <script> and onerror= in a problem file; a result file with markup in
    # model.element and a support's kind (its markup in dof, where a number belongs, is
    # refused by the layout check: tests/test_result_schema.py): every value is escaped
    import json

    out, path = tmp_path / "r.html", BAD / source
    if source.endswith(".json"):
        data = json.loads(path.read_text())
        assert "<script>" in data["model"]["element"] and "<img" in data["dof"]
        data["dof"] = 4 * len(data["model"]["nodes_z_m"])
        path = tmp_path / source
        path.write_text(json.dumps(data))
    run = run_cli("report", path, "--out", out)
    assert run.returncode == 0, run.stderr
    page = out.read_text()
    assert not any(bad in page for bad in MARKUP)
    assert ("&lt;script&gt;alert(2)" if source.endswith(".json") else
            "&lt;img src=x onerror=alert") in page


@pytest.mark.figures
def test_a_dollar_in_a_name_is_text_in_the_figures(tmp_path):
    # "d$^$" and "$\frac{1}{$" were parsed as mathtext: the report failed with exit 3
    out = tmp_path / "r.html"
    run = run_cli("report", BAD / "report_dollar_name_crash.toml", "--out", out)
    assert run.returncode == 0, run.stderr
    assert out.read_text().count("src='data:image/png;base64,") >= 3


@pytest.mark.figures
def test_a_problem_name_never_leads_written_figures_out_of_their_folder(tmp_path):
    # name = "../../escaped/pwn": explore --figures wrote PNGs two folders up
    figures = tmp_path / "a" / "b" / "figs"
    run = run_cli("explore", BAD / "explore_figures_name_path_traversal.toml", "--samples",
                  "4", "--method", "grid", "--workers", "1", "--store", tmp_path / "s.sqlite",
                  "--figures", figures, "--quiet")
    assert run.returncode == 0, run.stderr
    written = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*.png"))
    assert written and all(p.parent == figures.relative_to(tmp_path) for p in written)
    assert all(p.name.startswith("escaped_pwn_") for p in written)


def test_a_symbolic_link_out_of_the_problem_folder_is_followed_and_refused(tmp_path):
    # a pull request can commit a link data -> /etc: the target decides, not the name
    (tmp_path / "data").symlink_to("/etc", target_is_directory=True)
    with pytest.raises(ProblemError, match="points outside the problem file's folder"):
        tabulated_problem(tmp_path, "./data/passwd")


def test_a_deeply_nested_array_is_refused_naming_the_file():
    # tomllib recursed until RecursionError: a traceback
    path = BAD / "more" / "deep.toml"
    with pytest.raises(ProblemError, match="nested too deeply") as caught:
        load_problem(path)
    assert caught.value.file == str(path)


def test_bounds_within_the_magnitude_cap_may_still_span_too_many_decades(tmp_path):
    text = (BAD / "optimize_bounds_1e-300_1e300_internal.toml").read_text()
    text = text.replace("lower = 1e-300", "lower = 1e-6").replace("upper = 1e+300",
                                                                   "upper = 1e+10")
    path = tmp_path / "p.toml"
    path.write_text(text)
    with pytest.raises(ProblemError, match="spans more than 12 decades"):
        load_problem(path)


def test_a_result_with_a_nan_is_not_written(tmp_path):
    from optirotor.results.files import write_json_atomic
    from optirotor.spec.errors import NumericalError

    target = tmp_path / "r.json"
    with pytest.raises(NumericalError, match=r"field campbell.log_dec\[0\]\[1\] is NaN"):
        write_json_atomic(target, {"campbell": {"log_dec": [[0.1, float("nan")]]}})
    assert list(tmp_path.iterdir()) == []  # nothing, not even the temporary


def test_result_files_get_the_users_umask(tmp_path):
    import os

    from optirotor.results.files import write_json_atomic

    old = os.umask(0o027)
    try:
        write_json_atomic(tmp_path / "r.json", {"a": 1.0})
    finally:
        os.umask(old)
    assert (tmp_path / "r.json").stat().st_mode & 0o777 == 0o640


@pytest.mark.parametrize("where", ["file", "under_file"])
def test_an_output_folder_that_cannot_be_is_refused_before_the_search(where, tmp_path):
    # the whole search ran, then FileExistsError / NotADirectoryError and nothing was saved
    (tmp_path / "taken").write_text("")
    out = tmp_path / "taken" if where == "file" else tmp_path / "taken" / "design"
    run = run_cli("optimize", ROOT / "problems" / "jeffcott_design.toml", "--out", out)
    assert run.returncode == 2 and run.stdout == ""  # no search: nothing printed
    assert run.stderr.startswith(f"error: {out}: cannot be the output folder")


def test_a_design_in_an_inline_array_of_tables_is_written_and_reads_back(tmp_path):
    # support = [{ ... }] (an inline array of tables) loaded, was searched, and then the
    # writer failed: the result was lost. The writer edits inline tables too; the design is
    # the undamped closed-form optimum of the file's comment with the first critical 10 %
    # plus the default reserve below the band (tests/test_optimize.py's closed_form_mass),
    # moved by the bearings' damping by O(zeta^2), ~1e-3 relative
    out = tmp_path / "design"
    run = run_cli("optimize", BAD / "optimize_inline_support_lost_result.toml", "--out", out)
    assert run.returncode == 0, run.stderr
    written = (out / "optimized.toml").read_text()
    assert 'support = [{ name = "S1", mass = 14.' in written
    mass = load_problem(out / "optimized.toml").support("S1").mass
    assert mass == pytest.approx(closed_form_mass(), rel=1e-3)
    assert run_cli("check", out / "optimized.toml").returncode == 0


def test_names_are_plain_text_but_the_log_axes_keep_their_mathtext_ticks():
    # the plain-text rule is for names; log-scale tick labels are "$\mathdefault{10^{3}}$"
    # and must still be typeset (turned off, they printed as that source text)
    from optirotor import plotting
    from optirotor.results.analysis import AnalysisResult

    result = AnalysisResult.load(ROOT / "results" / "jeffcott.json")
    figure = plotting.unbalance_figure(result)
    for ax in figure.axes:
        assert not ax.title.get_parse_math() and not ax.yaxis.label.get_parse_math()
        ticks = ax.yaxis.get_major_ticks()
        assert ticks and all(t.label1.get_parse_math() for t in ticks)


DESIGN = ROOT / "problems" / "jeffcott_design.toml"


def test_another_programs_database_is_refused_and_left_untouched(tmp_path):
    # --store on another program's SQLite file added tables and switched it to WAL
    import sqlite3

    from optirotor.exploration.run import explore

    other = tmp_path / "app.sqlite"
    with sqlite3.connect(other) as db:
        db.execute("CREATE TABLE users (name TEXT)")
    before = other.read_bytes()
    with pytest.raises(ProblemError, match="another program's SQLite database"):
        explore(load_problem(DESIGN), method="lhs", samples=2, store=other, workers=1)
    assert other.read_bytes() == before


@pytest.mark.parametrize("content", [b"garbage, not SQLite" * 100, b"SQLite format 3\x00"])
def test_a_garbage_or_truncated_store_is_refused_naming_the_file(content, tmp_path):
    # "internal error: DatabaseError ... malformed" without the file's name
    from optirotor.exploration.run import explore

    store = tmp_path / "s.sqlite"
    store.write_bytes(content)
    with pytest.raises(ProblemError) as caught:
        explore(load_problem(DESIGN), method="lhs", samples=2, store=store, workers=1)
    assert caught.value.file == str(store) and "not an optirotor store" in caught.value.reason


def test_a_store_in_use_by_another_exploration_is_refused(tmp_path):
    # two explorations on one store at once left rows of two problem keys in one table
    from optirotor.exploration.run import explore
    from optirotor.exploration.store import Store

    store = tmp_path / "s.sqlite"
    first = Store(store, {"format": 0}, ["support.S1.mass"])
    try:
        with pytest.raises(ProblemError, match="is in use by another exploration"):
            explore(load_problem(DESIGN), method="lhs", samples=2, store=store, workers=1)
    finally:
        first.close()
    done = explore(load_problem(DESIGN), method="lhs", samples=2,
                   store=tmp_path / "free.sqlite", workers=1)
    assert len(done.rows()) == 2


@pytest.mark.parametrize("shear, ratio", [("1e20", "-1"), ("1.2e11", "-0.121")])
def test_a_shear_modulus_no_shaft_material_has_is_refused(shear, ratio, tmp_path):
    # G = 1e20 Pa (Poisson's ratio -1 + 1e-9) was accepted; E / (2G) - 1 < 0 is no metal
    text = (ROOT / "problems" / "jeffcott.toml").read_text()
    assert "G = 8.12e10" in text
    path = tmp_path / "p.toml"
    path.write_text(text.replace("G = 8.12e10", f"G = {shear}"))
    with pytest.raises(ProblemError, match=f"Poisson's ratio E/\\(2G\\)-1 = {ratio}"):
        load_problem(path)


def design_variant(tmp_path, old, new):
    text = (ROOT / "problems" / "aero_hp_rotor_design.toml").read_text()
    assert old in text
    text = text.replace(old, new).replace('file = "data/',
                                          f'file = "{(ROOT / "problems").as_posix()}/data/')
    path = tmp_path / "p.toml"
    path.write_text(text)
    return path


def test_a_realised_support_is_held_to_its_tables_range(tmp_path):
    # the realisation of a 0-600 Hz table was evaluated up to 50 kHz without a word
    path = design_variant(tmp_path, "speed_range_hz = [0.0, 500.0]",
                          "speed_range_hz = [0.0, 50000.0]")
    with pytest.raises(ProblemError, match="covers 0-600 Hz but the analysis needs 0-50000 Hz"):
        load_problem(path)


def test_a_band_without_a_margin_has_margin_0(tmp_path):
    # the documented default was not applied: 'margin' was reported as required
    path = design_variant(tmp_path, "margin = 0.05\n", "")
    assert load_problem(path).operating_bands[0].margin == 0.0


def test_a_zero_in_a_table_is_refused_naming_the_file_and_its_line(tmp_path):
    # the message had neither the file nor the line, and counted rows from 0
    table = (ROOT / "problems" / "data" / "aero_S1_dynamic_stiffness.csv").read_text()
    lines = table.splitlines()
    lines[3] = lines[3].split(",")[0] + ",0.0,0.0"
    (tmp_path / "zero.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(ProblemError) as caught:
        tabulated_problem(tmp_path, "zero.csv")
    assert caught.value.file.endswith("zero.csv")
    assert caught.value.reason.startswith("line 4: the dynamic_stiffness is 0")


def test_check_on_a_problem_without_checks_is_an_error_not_a_pass():
    # "PASS (0 of 0 checks passed)" let a CI gate pass on a file that declares nothing
    path = ROOT / "problems" / "aero_hp_rotor.toml"
    run = run_cli("check", path)
    assert run.returncode == 2 and "PASS" not in run.stdout
    assert f"error: {path}: no checks defined" in run.stdout


def children_of(pid: int) -> set[int]:
    """Pids whose parent is ``pid`` (Linux /proc)."""
    found = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.add(int(stat.parent.name))
    return found


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_pool_workers_die_with_a_killed_exploration(tmp_path):
    # after SIGKILL of `explore` its two workers (~85 MB each) lived on for 30 s or more
    import signal
    import time

    command = [sys.executable, "-m", "optirotor.cli", "explore", str(DESIGN), "--samples",
               "4096", "--method", "sobol", "--workers", "2", "--store",
               str(tmp_path / "s.sqlite"), "--quiet"]
    process = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    try:
        deadline, workers = time.time() + 60, set()
        while time.time() < deadline and len(workers) < 2 and process.poll() is None:
            time.sleep(0.1)
            workers = children_of(process.pid)
        assert len(workers) >= 2, "the pool's workers never started"
        time.sleep(1.0)  # past the workers' initializer, into the chunks
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait()
    deadline = time.time() + 10  # the kernel kills them at once; 10 s for a busy machine
    while time.time() < deadline and any(alive(pid) for pid in workers):
        time.sleep(0.1)
    assert not any(alive(pid) for pid in workers)


def test_a_returned_design_is_a_problem_file_the_loader_accepts(tmp_path):
    # every design written is loaded back as a problem file: one the loader refuses (here a
    # negative mass, as a negative bound once produced) or that reads back other values is
    # not feasible, and says why
    from optirotor.optimize.design import get_value
    from optirotor.results.optimization import refusal
    from optirotor.spec.writer import with_values

    text = DESIGN.read_text()
    problem = load_problem(DESIGN)
    good = with_values(text, {"support.S1.mass": 13.9}, str(DESIGN))
    assert refusal(good, DESIGN.parent, {"support.S1.mass": 13.9}) is None
    assert get_value(problem, "support.S1.mass") == 8.0
    bad = with_values(text, {"support.S1.mass": -5.61}, str(DESIGN))
    why = refusal(bad, tmp_path, {"support.S1.mass": -5.61})
    assert why.startswith("the loader refuses the design: optimized.toml: [support[1]] "
                          "field 'mass'")
    assert refusal(good, tmp_path, {"support.S1.mass": 14.0}) == \
        "the written design does not read back support.S1.mass"
    assert list(tmp_path.iterdir()) == []  # the trial file is gone


def test_a_force_cap_over_the_operating_bands_needs_a_band(tmp_path):
    # with no [[operating_band]], a cap over "operating" (the default) judged no speed and
    # passed at 0 N: a false PASS
    text = (ROOT / "problems" / "two_disk_rotor.toml").read_text()
    text = text[:text.index("[[operating_band]]")] + \
        '[[force_limit]]\nbearing = "B2"\nmax_n = 1.0\n'
    path = tmp_path / "cap.toml"
    path.write_text(text)
    with pytest.raises(ProblemError) as caught:
        load_problem(path)
    error = caught.value
    assert (error.table, error.field) == ("force_limit[1]", "over")
    assert "has no [[operating_band]]" in error.reason
    (tmp_path / "range.toml").write_text(text + 'over = "range"\n')
    result = __import__("optirotor").analyze(load_problem(tmp_path / "range.toml"),
                                             scope="checks")
    (check,) = result.checks
    assert not check["passed"] and check["value"] > 1.0  # judged over the whole range


def test_a_closed_output_pipe_ends_the_command_quietly():
    # `optirotor analyze ... | head -1`: the reader goes away; no "internal error", exit
    # 141 (128 + SIGPIPE) as a shell reports for a Unix tool
    process = subprocess.Popen([sys.executable, "-m", "optirotor.cli", "analyze",
                                str(ROOT / "problems" / "two_disk_rotor.toml")],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)
    process.stdout.close()  # before the command writes anything: its first write fails
    stderr = process.stderr.read().decode()
    assert process.wait(timeout=120) == 141 and stderr == ""
