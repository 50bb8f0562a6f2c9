"""Round trips (problem -> model -> result JSON -> loaded result) and the CLI as a user runs it."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from builders import STEEL, bearing, rotor_problem, section, segment
from conftest import ROOT

import optirotor
from optirotor.methods.csmap import critical_speed_map
from optirotor.results.analysis import SCHEMA, AnalysisResult
from optirotor.spec.errors import NumericalError

pytestmark = pytest.mark.io  # input, output, what is printed: the native kernel only (.ci/run)

JEFFCOTT = ROOT / "problems" / "jeffcott.toml"
CONTRACT_FIELDS = {"schema", "name", "dof", "natural_frequencies_hz", "campbell",
                   "critical_speeds_hz", "unbalance_response", "bearing_forces", "checks",
                   "passed"}


@pytest.fixture(scope="module")
def jeffcott_result():
    return optirotor.analyze(optirotor.load_problem(JEFFCOTT))


def test_result_json_round_trip_is_exact(jeffcott_result, tmp_path):
    path = tmp_path / "result.json"
    jeffcott_result.save(path)
    loaded = AnalysisResult.load(path)
    assert loaded.to_dict() == json.loads(path.read_text())
    # floats survive JSON exactly by construction: json writes repr(float), the shortest
    # string that reads back as the same double, and reads it back correctly rounded; the
    # same numbers, no computation between (a lossy writer, e.g. %.6g, would fail here)
    assert loaded.to_dict() == jeffcott_result.to_dict()
    assert CONTRACT_FIELDS <= set(json.loads(path.read_text()))
    assert loaded.to_dict()["schema"] == SCHEMA


def test_loading_a_problem_twice_builds_the_same_model():
    a, b = (optirotor.assemble(optirotor.load_problem(JEFFCOTT)) for _ in range(2))
    # the same function on the same file in one process: identical by construction (a model
    # that depended on state left by the first load would differ)
    for name in ("M", "K", "C", "G"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_result_fields_are_consistent(jeffcott_result):
    r = jeffcott_result.to_dict()
    assert r["dof"] == 4 * 11  # 11 shaft nodes, no supports
    assert r["natural_frequencies_hz"] == sorted(r["natural_frequencies_hz"])
    assert len(r["campbell"]["damped_hz"]) == len(r["campbell"]["speed_rpm"])
    peak = r["bearing_forces"]["peak_n"]["B1"]
    # the peak is the stored amplitude at its argmax: the same float, exact by construction
    assert peak == max(r["bearing_forces"]["amplitude_n"]["B1"])
    # the unbalance response peaks at the critical speed (0.5 Hz grid, light damping)
    amplitude = np.array(r["unbalance_response"]["amplitude_m"]["disk"])
    at = r["unbalance_response"]["frequency_hz"][int(np.argmax(amplitude))]
    assert at == pytest.approx(r["critical_speeds_hz"][0], abs=0.5)


def test_saving_never_leaves_a_half_written_file(jeffcott_result, tmp_path):
    path = tmp_path / "result.json"
    jeffcott_result.save(path)
    before = path.read_text()
    broken = AnalysisResult(**{**jeffcott_result.__dict__, "extras": {"bad": math.nan}})
    with pytest.raises(NumericalError, match="field bad is NaN"):
        broken.save(path)  # NaN is not JSON: refused, old file intact, no temporary left
    assert path.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["result.json"]


def test_critical_speed_map_follows_the_jeffcott_series_formula():
    light = {"steel": STEEL, "light": {"E": STEEL["E"], "rho": 1e-4, "G": STEEL["G"]}}
    problem = rotor_problem([segment(1.0, 0.03, 8, "light")], materials=light,
                            disks=[{"name": "d", "position": 0.5, "mass": 10.0, "Id": 0.0,
                                    "Ip": 0.0}],
                            bearings=[bearing("A", 0.0, 1e6), bearing("B", 1.0, 1e6)],
                            element="euler_bernoulli")
    k_shaft = 48 * STEEL["E"] * section(0.03)[1]
    stiffness = np.logspace(4, 9, 6)
    rows = critical_speed_map(problem, stiffness, math.inf, count=1)
    expected = [math.sqrt(1 / (1 / k_shaft + 1 / (2 * k)) / 10.0) / (2 * math.pi)
                for k in stiffness]
    # light shaft: 7e-8 kg against 10 kg, so ~1e-8
    np.testing.assert_allclose([r[0] for r in rows], expected, rtol=1e-7)


def run_cli(*args, cwd=ROOT):
    script = Path(sys.executable).with_name("optirotor")
    command = [str(script)] if script.exists() else [sys.executable, "-m", "optirotor.cli"]
    return subprocess.run(command + list(args), capture_output=True, text=True, cwd=cwd,
                          timeout=300)


def test_cli_analyze_prints_a_summary_and_writes_the_contract_json(tmp_path):
    out = tmp_path / "r.json"
    done = run_cli("analyze", str(JEFFCOTT), "--json", str(out))
    assert done.returncode == 0, done.stderr
    assert "forward critical speeds in 0-100 Hz: 29.08 Hz" in done.stdout
    assert "44 lateral dofs" in done.stdout
    data = json.loads(out.read_text())
    assert CONTRACT_FIELDS <= set(data)


def test_cli_check_exit_codes(tmp_path):
    assert run_cli("check", str(JEFFCOTT)).returncode == 0
    failing = tmp_path / "fail.toml"
    failing.write_text(JEFFCOTT.read_text().replace("min_hz = 60.0", "min_hz = 25.0"))
    done = run_cli("check", str(failing))
    assert done.returncode == 1
    # the failing line names the band and the critical, with value, required, margin left
    line = next(x for x in done.stdout.splitlines() if "running: critical 29.08 Hz" in x)
    assert line.rstrip().endswith("FAIL") and " pp" in line
    # several files: the exit code is the worst of them
    assert run_cli("check", str(JEFFCOTT), str(failing)).returncode == 1
    broken = tmp_path / "broken.toml"
    broken.write_text(JEFFCOTT.read_text().replace("k = ", "k = -", 1))
    done = run_cli("check", str(JEFFCOTT), str(failing), str(broken))
    assert done.returncode == 2 and "Traceback" not in done.stdout + done.stderr
    assert "field 'k'" in done.stdout


def test_cli_check_junit_has_one_case_per_check(tmp_path):
    import xml.etree.ElementTree as ET

    failing = tmp_path / "fail.toml"
    failing.write_text(JEFFCOTT.read_text().replace("min_hz = 60.0", "min_hz = 25.0"))
    report = tmp_path / "ci" / "margins.xml"
    done = run_cli("check", str(JEFFCOTT), str(failing), "--junit", str(report))
    assert done.returncode == 1
    root = ET.parse(report).getroot()
    assert root.tag == "testsuites"
    suites = root.findall("testsuite")
    assert len(suites) == 2
    for suite, path in zip(suites, (JEFFCOTT, failing), strict=True):
        result = optirotor.analyze(optirotor.load_problem(path))
        cases = suite.findall("testcase")
        # test names are the checks' stable ids (band and mode order), not their values
        assert [c.get("name") for c in cases] == [c["id"] for c in result.checks]
        assert int(suite.get("tests")) == len(cases)
        assert int(suite.get("failures")) == sum(not c["passed"] for c in result.checks)
        assert [c.find("failure") is not None for c in cases] == \
            [not c["passed"] for c in result.checks]
    assert int(root.get("tests")) == sum(int(s.get("tests")) for s in suites)


def test_modal_result_round_trips_through_json():
    from optirotor.methods.modal import modal_analysis
    from optirotor.results.modal import ModalResult

    modes = modal_analysis(optirotor.assemble(optirotor.load_problem(JEFFCOTT)), 50.0, modes=4)
    loaded = ModalResult.from_dict(json.loads(json.dumps(modes.to_dict())))
    # the same numbers through JSON (repr, read back correctly rounded): exact by construction
    np.testing.assert_array_equal(loaded.shape_x, modes.shape_x)
    np.testing.assert_array_equal(loaded.shape_y, modes.shape_y)
    assert loaded.damped_hz == modes.damped_hz and loaded.whirl == modes.whirl


def test_support_stiffness_map_tends_to_the_rigid_support_jeffcott_value():
    light = {"steel": STEEL, "light": {"E": STEEL["E"], "rho": 1e-4, "G": STEEL["G"]}}
    supports = [{"name": n, "mass": 0.0, "k": 1e6} for n in ("S1", "S2")]
    problem = rotor_problem([segment(1.0, 0.03, 8, "light")], materials=light,
                            disks=[{"name": "d", "position": 0.5, "mass": 10.0, "Id": 0.0,
                                    "Ip": 0.0}], supports=supports,
                            bearings=[bearing("A", 0.0, 2e6, support="S1"),
                                      bearing("B", 1.0, 2e6, support="S2")],
                            element="euler_bernoulli")
    k_shaft = 48 * STEEL["E"] * section(0.03)[1]
    stiffness = np.logspace(5, 9, 5)
    rows = critical_speed_map(problem, stiffness, math.inf, count=1, parameter="support")
    # massless supports in series with the bearings: 1/k = 1/k_shaft + 1/(2 k_b) + 1/(2 k_s)
    expected = [math.sqrt(1 / (1 / k_shaft + 1 / 4e6 + 1 / (2 * k)) / 10.0) / (2 * math.pi)
                for k in stiffness]
    np.testing.assert_allclose([r[0] for r in rows], expected, rtol=1e-7)


@pytest.mark.parametrize("first, environment, expected", [
    ("import optirotor", {}, 1),                      # before numpy: environment variables
    ("import numpy, scipy.linalg; import optirotor", {}, 1),  # after: threadpoolctl
    ("import optirotor", {"OPENBLAS_NUM_THREADS": "2"}, 2),  # the user's setting wins
])
def test_blas_runs_single_threaded_whatever_the_import_order(first, environment, expected):
    # measured: a 2-thread OpenBLAS with the other core busy made one eigen-solve 90x slower
    import os

    code = (f"{first}\nfrom threadpoolctl import threadpool_info\n"
            "print(sorted({i['num_threads'] for i in threadpool_info() "
            "if i['user_api'] == 'blas'}))")
    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS")}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**env, **environment}, timeout=120, check=True)
    threads = json.loads(done.stdout.strip().splitlines()[-1])
    assert threads == [min(expected, os.cpu_count() or 1)]


def test_result_files_name_data_tables_relative_to_the_problem_file(tmp_path):
    # a result file must not carry the absolute paths of the machine that wrote it: the
    # support tables (and their realisations) are named as the problem file names them,
    # relative to its folder, wherever the problem and the analysis run from (its data
    # folder a symbolic link here: not followed). The link leads out of the problem's
    # folder, which the loader refuses unless allowed: a trusted set-up, so allowed here
    import shutil

    folder = tmp_path / "case"
    folder.mkdir()
    shutil.copytree(ROOT / "problems" / "data", tmp_path / "elsewhere")
    (folder / "data").symlink_to(tmp_path / "elsewhere", target_is_directory=True)
    for name in ("aero_hp_rotor_design.toml", "aero_hp_rotor.toml"):
        shutil.copy(ROOT / "problems" / name, folder / name)
    load = lambda name: optirotor.load_problem(folder / name,  # noqa: E731
                                               allow_outside_tables=True)
    realised = optirotor.analyze(load("aero_hp_rotor_design.toml"), scope="checks").to_dict()
    tabulated = optirotor.analyze(load("aero_hp_rotor.toml")).to_dict()
    files = [fit["file"] for fits in realised["realisations"].values()
             for fit in fits.values() if isinstance(fit, dict)] + \
        [table["file"] for tables in tabulated["support_tables"].values()
         for table in tables.values()]
    assert len(files) == 8 and all(f.startswith("data/") for f in files)
    assert all((folder / f).is_file() for f in files)
    assert str(tmp_path) not in json.dumps(realised) + json.dumps(tabulated)


def test_ctrl_c_in_an_optimisation_exits_130_without_a_traceback(monkeypatch, capsys,
                                                                 tmp_path):
    # Ctrl-C inside Ipopt's callbacks is raised once Ipopt returns; the CLI reports it in
    # one line, as it does its other errors
    from optirotor.cli import main
    from optirotor.optimize import rows

    calls = [0]
    original = rows.constraints

    def interrupted(*args):
        calls[0] += 1
        if calls[0] == 3:
            raise KeyboardInterrupt
        return original(*args)

    monkeypatch.setattr(rows, "constraints", interrupted)
    code = main(["optimize", str(ROOT / "problems" / "jeffcott_design.toml"), "--out",
                 str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 130 and "interrupted" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()  # nothing half-written
