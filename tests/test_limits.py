"""Long work is bounded: `optimize --max-iterations`, `--time-limit` and Ctrl-C end with the
best design of the searches so far written and exit code 4 (optimize/budget.py); a problem
whose dense routes would need more memory than the machine has is refused before any work,
with exit code 2 (methods/memory.py)."""

from __future__ import annotations

import json

import pytest
from builders import fine_jeffcott
from conftest import ROOT

import optirotor
from optirotor.cli import main
from optirotor.optimize import driver

pytestmark = pytest.mark.io  # input, output, what is printed: the native kernel only (.ci/run)

DESIGN = ROOT / "problems" / "jeffcott_design.toml"


def test_an_iteration_limit_stops_the_search_and_exits_4(tmp_path, capsys):
    # 3 starts x their splits planned; the limit is reached inside the first search, whose
    # design is verified and written, and no other search starts
    out = tmp_path / "out"
    code = main(["optimize", str(DESIGN), "--out", str(out), "--starts", "3",
                 "--max-iterations", "3", "--quiet"])
    printed = capsys.readouterr().out
    data = json.loads((out / "optimization.json").read_text())
    assert code == 4
    assert data["stopped"]["reason"] == "iteration limit reached (3 Ipopt iterations)"
    assert data["stopped"]["searches"] == len(data["starts"]) == 1
    assert data["stopped"]["planned"] > 1
    # Ipopt's callback sees iterations 0, 1, 2 and stops the solve at the third
    assert data["iterations"] <= 3
    assert "stopped early: iteration limit reached" in printed
    assert optirotor.load_problem(out / "optimized.toml").name == "jeffcott_design"


def test_a_time_limit_stops_after_the_search_running_when_it_passes(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["optimize", str(DESIGN), "--out", str(out), "--starts", "4",
                 "--time-limit", "1e-3", "--quiet"])
    data = json.loads((out / "optimization.json").read_text())
    assert code == 4 and data["stopped"]["reason"] == "time limit reached (0.001 s)"
    assert len(data["starts"]) == 1 and data["stopped"]["planned"] >= 4
    assert "stopped early: time limit reached" in capsys.readouterr().out


def test_without_a_limit_reached_the_run_is_the_unbounded_one(tmp_path):
    # generous limits change nothing: the same design, exit 0, no "stopped" field
    free = driver.optimize(optirotor.load_problem(DESIGN))
    bounded = driver.optimize(optirotor.load_problem(DESIGN), max_iterations=10_000,
                              time_limit_s=3600.0)
    assert bounded["stopped"] is None and free["stopped"] is None
    assert bounded["best"]["values"] == free["best"]["values"]
    out = tmp_path / "out"
    assert main(["optimize", str(DESIGN), "--out", str(out), "--time-limit", "3600",
                 "--quiet"]) == 0
    assert "stopped" not in json.loads((out / "optimization.json").read_text())


def test_ctrl_c_after_a_finished_search_writes_it_and_exits_4(tmp_path, monkeypatch, capsys):
    # the second search is interrupted: left out, the first one's design is the result
    original = driver._counted_search
    calls = []

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return original(*args, **kwargs)

    monkeypatch.setattr(driver, "_counted_search", interrupted)
    out = tmp_path / "out"
    code = main(["optimize", str(DESIGN), "--out", str(out), "--starts", "3", "--quiet"])
    data = json.loads((out / "optimization.json").read_text())
    assert code == 4 and data["stopped"]["reason"] == "interrupted (Ctrl-C)"
    assert len(data["starts"]) == 1 and data["status"] == "feasible"
    assert "stopped early: interrupted" in capsys.readouterr().out


def test_the_time_limit_holds_for_worker_processes(tmp_path):
    # the parent's deadline goes to each worker: the searches not started are skipped
    out = driver.optimize(optirotor.load_problem(DESIGN), starts=4, workers=2,
                          time_limit_s=1e-3)
    assert out["stopped"] == "time limit reached (0.001 s)"
    assert 1 <= len(out["runs"]) <= 2 < out["planned"]  # at most one per worker


@pytest.mark.parametrize("option, value, message", [
    ("--time-limit", "0", "must be a positive number of seconds"),
    ("--time-limit", "-5", "must be a positive number of seconds"),
    ("--time-limit", "inf", "must be a positive number of seconds"),
    ("--max-iterations", "0", "must be >= 1"),
])
def test_a_limit_that_cannot_be_met_is_refused(tmp_path, capsys, option, value, message):
    with pytest.raises(SystemExit) as exit_:
        main(["optimize", str(DESIGN), "--out", str(tmp_path / "out"), option, value])
    assert exit_.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("kwargs", [{"max_iterations": 0}, {"max_iterations": 2.5},
                                    {"time_limit_s": 0.0}, {"time_limit_s": float("nan")}])
def test_the_python_api_refuses_them_too(kwargs):
    with pytest.raises(ValueError, match="must be"):
        driver.optimize(optirotor.load_problem(DESIGN), **kwargs)


EXPLORE = ROOT / "problems" / "jeffcott_explore.toml"


def test_an_exploration_stopped_by_its_time_limit_is_resumed(tmp_path, capsys):
    # serial: the limit passes after the first stored search, the run exits 4 with the
    # points finished stored; the same command without the limit goes on from them
    store = tmp_path / "s.sqlite"
    command = ["explore", str(EXPLORE), "--optimize", "--samples", "6", "--workers", "1",
               "--store", str(store), "--quiet"]
    assert main(command + ["--time-limit", "1e-3"]) == 4
    assert "stopped early: time limit reached (0.001 s): 1 of 6 points stored" in \
        capsys.readouterr().err
    assert main(command) == 0
    import sqlite3

    with sqlite3.connect(store) as db:
        assert db.execute("select count(*) from designs").fetchone()[0] == 6


def test_each_search_of_an_exploration_keeps_its_iteration_limit(tmp_path):
    from optirotor.exploration.run import explore

    problem = optirotor.load_problem(EXPLORE)
    db = explore(problem, samples=4, workers=1, store=str(tmp_path / "s.sqlite"),
                 optimize=True, max_iterations=2)
    rows = db.rows()
    db.close()
    assert len(rows) == 4
    # Ipopt's callback sees iterations 0 and 1 and stops the first solve at the second
    assert all(r["iterations"] <= 2 for r in rows)
    assert all(r["reason"].startswith("stopped: iteration limit reached (2 Ipopt") for r in rows)


def test_explore_refuses_an_iteration_limit_without_searches(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["explore", str(EXPLORE), "--max-iterations", "3",
              "--store", str(tmp_path / "s.sqlite")])
    assert exit_.value.code == 2 and "--max-iterations bounds the searches of --optimize" in \
        capsys.readouterr().err
    assert not (tmp_path / "s.sqlite").exists()


JEFFCOTT = ROOT / "problems" / "jeffcott.toml"


def machine_with(monkeypatch, gib: float) -> None:
    from optirotor.methods import memory

    monkeypatch.setattr(memory, "machine_memory_bytes", lambda: gib * 2.0 ** 30)


def test_the_memory_estimate_is_the_formula_of_its_docstring():
    # 200 elements: 4 x 201 = 804 dofs; 224 n^2 + 64 P n with P = 501
    from optirotor.methods.memory import lateral_dofs, machine_memory_bytes, peak_memory_bytes

    problem = fine_jeffcott(200, 501)
    assert lateral_dofs(problem) == optirotor.assemble(problem).dofs.size == 804
    assert peak_memory_bytes(804, 501) == 224 * 804 ** 2 + 64 * 501 * 804
    assert 0 < machine_memory_bytes() < float("inf")


def test_a_model_too_large_for_the_memory_is_refused_naming_the_elements(monkeypatch):
    # 804 dofs need 0.145 GB, 0.135 GiB (the n^2 term: the mesh); on a 0.1 GiB machine the
    # refusal names the shaft's elements and a count that fits
    from optirotor.methods.memory import lateral_dofs, peak_memory_bytes
    from optirotor.spec.errors import ProblemError

    machine_with(monkeypatch, 0.1)
    with pytest.raises(ProblemError) as caught:
        optirotor.analyze(fine_jeffcott(200, 11))
    error = caught.value
    assert (error.file, error.table, error.field) == (str(JEFFCOTT), "rotor.shaft[1]", "elements")
    assert "200 elements in all: 804 lateral dofs and 11 speed points need an estimated " \
        "0.135 GiB" in error.reason and "more than the 0.1 GiB" in error.reason
    most = int(error.reason.split("give at most ~")[1].split()[0])
    fits = fine_jeffcott(most, 11)
    assert peak_memory_bytes(lateral_dofs(fits), 11) <= 0.1 * 2.0 ** 30
    assert most > 150


def test_a_grid_too_large_for_the_memory_is_refused_naming_the_step(monkeypatch):
    # 44 dofs and ~10^6 speed points (the loader's largest grid) need 2.62 GiB, nearly all
    # of it the sweep's arrays: refused on a 1 GiB machine, naming the step and one that
    # fits, before the model is even assembled
    from optirotor.methods import analysis
    from optirotor.methods.memory import peak_memory_bytes
    from optirotor.spec.errors import ProblemError

    machine_with(monkeypatch, 1.0)
    monkeypatch.setattr(analysis, "assemble", lambda problem: pytest.fail("assembled"))
    with pytest.raises(ProblemError) as caught:
        analysis.analyze(fine_jeffcott(10, 999_999))
    error = caught.value
    assert (error.file, error.table, error.field) == (str(JEFFCOTT), "analysis", "speed_step_hz")
    assert "44 lateral dofs and 999999 speed points need an estimated 2.62 GiB" in error.reason
    step = float(error.reason.split("take a step of at least ")[1].split()[0])
    assert peak_memory_bytes(44, int(100.0 / step) + 1) <= 2.0 ** 30


def test_the_cli_refuses_it_with_exit_2_before_any_eigen_solve(monkeypatch, capsys, tmp_path):
    from optirotor.methods import statespace

    machine_with(monkeypatch, 5e-4)  # 537 kB: the bundled Jeffcott needs 1.0 MB, 57 % the sweep
    monkeypatch.setattr(statespace.scipy.linalg, "eig",
                        lambda *args, **kwargs: pytest.fail("an eigen-solve ran"))
    for command in (["analyze", str(JEFFCOTT)], ["check", str(JEFFCOTT)]):
        assert main(command) == 2
    out = capsys.readouterr()
    where = f"{JEFFCOTT}: [analysis] field 'speed_step_hz': step 0.5 Hz: 44 lateral dofs"
    assert out.err.startswith(f"error: {where}")  # analyze
    assert f"{JEFFCOTT}: INVALID" in out.out and where in out.out  # check's report
    assert "GiB (224 n^2 + 64 P n bytes)" in out.err


def test_the_optimiser_refuses_it_before_the_transcription(monkeypatch, tmp_path):
    from optirotor.spec.errors import ProblemError

    machine_with(monkeypatch, 1e-4)
    monkeypatch.setattr(driver, "transcribe", lambda *args: pytest.fail("transcribed"))
    with pytest.raises(ProblemError, match="GiB"):
        driver.optimize(optirotor.load_problem(DESIGN))
    out = tmp_path / "out"
    assert main(["optimize", str(DESIGN), "--out", str(out), "--quiet"]) == 2
    assert not out.exists()
