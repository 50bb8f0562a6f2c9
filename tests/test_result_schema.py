"""A result file is checked field by field before a report or a figure is drawn from it."""

from __future__ import annotations

import copy
import json
import subprocess
import sys

import pytest
from conftest import ROOT

import optirotor
from optirotor.results.analysis import AnalysisResult
from optirotor.results.schema import OPTIMIZATION, LayoutError, validate

pytestmark = pytest.mark.io  # input, output, what is printed: the native kernel only (.ci/run)

COMMITTED = sorted(p for p in (ROOT / "results").rglob("*.json")
                   if json.loads(p.read_text()).get("schema") == "optirotor.result/1")


@pytest.mark.parametrize("path", COMMITTED, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_committed_result_fits_the_layout(path):
    validate(json.loads(path.read_text()))


@pytest.mark.parametrize("name", ["jeffcott", "jeffcott_support_mass", "two_disk_rotor"])
def test_a_fresh_analysis_fits_the_layout(name):
    # what analyze writes now, through JSON (as a file holds it)
    result = optirotor.analyze(optirotor.load_problem(ROOT / "problems" / f"{name}.toml"))
    validate(json.loads(json.dumps(result.to_dict())))


def test_the_committed_optimisation_fits_its_layout():
    path = ROOT / "results" / "aero_hp_rotor_design" / "optimization.json"
    validate(json.loads(path.read_text()), OPTIMIZATION)


def _jeffcott() -> dict:
    return json.loads((ROOT / "results" / "jeffcott.json").read_text())


@pytest.mark.parametrize(("change", "message"), [
    (lambda d: d.update(dof="<script>"), "dof: must be an integer, not a string"),
    (lambda d: d.update(dof=True), "dof: must be an integer, not a boolean"),
    (lambda d: d["critical_speeds_hz"].append("1"),
     r"critical_speeds_hz\[\d+\]: must be a finite number, not a string"),
    (lambda d: d["checks"][0].update(value=float("nan")),
     r"checks\[0\].value: must be a finite number, not a number"),
    (lambda d: d["unbalance_response"]["amplitude_m"].update(disk={"x": 1}),
     "unbalance_response.amplitude_m.disk: must be a list, not a table"),
    (lambda d: d.update(name="x" * 10_001), "name: is 10001 characters long; at most 10000"),
    (lambda d: d.update(injected=1), "injected: is not a result field here; valid: "),
    (lambda d: d.pop("checks"), "checks: is missing"),
    (lambda d: d["model"].update(element=["<b>"]), "model.element: must be a string"),
    (lambda d: d["checks"][0].update(extra={"a": 1}),
     r"checks\[0\].extra: must be a number, a string, true/false, null or a list"),
    (lambda d: d["checks"][0].update(extra=[[[[[[[[[1]]]]]]]]]),
     r"checks\[0\].extra\[0\]\[0\]\[0\]\[0\]\[0\]\[0\]\[0\]\[0\]: nests lists deeper than 8"),
])
def test_a_field_out_of_layout_is_named(change, message):
    data = _jeffcott()
    change(data)
    with pytest.raises(LayoutError, match=message):
        validate(data)
    validate(_jeffcott())  # the unchanged file fits: the change is what is refused


def test_a_crafted_result_is_refused_by_report_naming_the_file_and_field(tmp_path):
    crafted = ROOT / "tests" / "data" / "bad" / "report_crafted_result_xss.json"
    run = subprocess.run([sys.executable, "-m", "optirotor.cli", "report", str(crafted),
                          "--out", str(tmp_path / "r.html")], capture_output=True, text=True)
    assert run.returncode == 2 and not (tmp_path / "r.html").exists()
    assert str(crafted) in run.stderr and "dof: must be an integer" in run.stderr


def test_json_that_is_not_a_table_is_not_a_result():
    with pytest.raises(ValueError, match="not an optirotor result"):
        AnalysisResult.from_dict([1, 2])
    data = copy.deepcopy(_jeffcott())
    data["schema"] = "optirotor.result/0"
    with pytest.raises(ValueError, match="schema 'optirotor.result/0'"):
        AnalysisResult.from_dict(data)


def test_a_tampered_optimisation_directory_is_refused_naming_the_field(tmp_path):
    import shutil

    folder = tmp_path / "design"
    shutil.copytree(ROOT / "results" / "aero_hp_rotor_design", folder)
    path = folder / "optimization.json"
    data = json.loads(path.read_text())
    data["variables"][0]["after"] = "<script>"
    path.write_text(json.dumps(data))
    run = subprocess.run([sys.executable, "-m", "optirotor.cli", "report", str(folder),
                          "--out", str(tmp_path / "r.html")], capture_output=True, text=True,
                         cwd=ROOT)
    assert run.returncode == 2 and not (tmp_path / "r.html").exists()
    assert "variables[0].after: must be a finite number, not a string" in run.stderr


@pytest.mark.figures
def test_report_takes_the_problem_of_a_result_file(tmp_path):
    # a result JSON alone has no speed unit or input data; --problem gives them, and a
    # problem of another rotor is refused
    problem = ROOT / "problems" / "compressor_level1.toml"
    result = tmp_path / "r.json"
    optirotor.analyze(optirotor.load_problem(problem)).save(result)
    run = subprocess.run([sys.executable, "-m", "optirotor.cli", "report", str(result),
                          "--problem", str(problem), "--out", str(tmp_path / "r.html")],
                         capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    page = (tmp_path / "r.html").read_text()
    assert "rpm" in page and "made from a result file alone" not in page
    other = subprocess.run([sys.executable, "-m", "optirotor.cli", "report", str(result),
                            "--problem", str(ROOT / "problems" / "jeffcott.toml"),
                            "--out", str(tmp_path / "x.html")], capture_output=True,
                           text=True, cwd=ROOT)
    assert other.returncode == 2 and "the problem is 'jeffcott'" in other.stderr
