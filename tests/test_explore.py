"""Design-space exploration (optirotor.exploration): samples, store, backends, resume."""

from __future__ import annotations

import dataclasses
import json
import os
import re
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT

import optirotor
from optirotor.exploration.samples import design_points

pytestmark = pytest.mark.io  # input, output, what is printed: the native kernel only (.ci/run)

DESIGN = ROOT / "problems" / "jeffcott_design.toml"
EXPLORE = ROOT / "problems" / "jeffcott_explore.toml"


def rows(store) -> list[dict]:
    return store.rows()


STORE_RTOL = 1e-6
"""Floats of two stores whose points were analysed in different processes (a pool worker, a
Dask worker, a resumed CLI run against this one): such a process may run its BLAS with
another thread count (or kernel) than this one, so its floats are the same only to the
methods' own tolerances, not bit for bit. The loosest in a record is the critical speed's
Newton, which stops after a step below NEWTON_ACCEPT = 1e-6 of the range (its error at most
that step); margins follow the criticals, and the swept forces are linear solves whose
rounding (cond x eps) lies far below it. A pool that mixed up, lost or repeated points
differs by O(1) (the designs spread over decades) or in the ids and statuses, compared
exactly. For stores of searches the design is Ipopt's to tol 1e-10 on a margin tightened by
TIGHTENING_SLACK = 1e-6 (see test_a_search_from_every_sample_reaches_the_optimum_of_optimize),
the same 1e-6."""


def same_stores(a: list[dict], b: list[dict], rtol: float = STORE_RTOL,
                skip: tuple[str, ...] = ()) -> None:
    """Two stores' rows are the same designs with the same outcomes: ids, statuses, reasons,
    pass/fail, check names and kinds exactly (integers and strings), every float to
    ``rtol``; the JSON columns are compared value by value. The sampled points themselves
    are made once, in this process, by the same function (design_points) for both: equal
    to the bit by construction. Columns in ``skip`` are not compared."""
    def same(x, y, where):
        if isinstance(x, str) and x[:1] in "[{" and isinstance(y, str):
            x, y = json.loads(x), json.loads(y)
        if isinstance(x, float) or isinstance(y, float):
            assert x == pytest.approx(y, rel=rtol, abs=0.0), where
        elif isinstance(x, dict):
            assert isinstance(y, dict) and x.keys() == y.keys(), where
            for k in x:
                same(x[k], y[k], f"{where}.{k}")
        elif isinstance(x, list):
            assert isinstance(y, list) and len(x) == len(y), where
            for i, (u, v) in enumerate(zip(x, y, strict=True)):
                same(u, v, f"{where}[{i}]")
        else:
            assert x == y, where

    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        assert ra.keys() == rb.keys()
        for k in ra:
            if k not in skip:
                same(ra[k], rb[k], f"row {ra['id']}: {k}")


def test_lhs_and_sobol_cover_the_scaled_box_and_repeat_with_the_seed():
    problem = optirotor.load_problem(DESIGN)
    for method in ("lhs", "sobol"):
        a, b = (design_points(problem, method, 16, seed=3) for _ in range(2))
        # the same seed, the same points, to the bit: the same function on the same inputs
        # in one process (scipy.stats.qmc's integer-seeded generators), identical by
        # construction
        np.testing.assert_array_equal(a, b)
        z = np.log(a[:, 0] / 0.1) / np.log(100.0 / 0.1)  # log-scaled mass in [0.1, 100]
        # Latin hypercube: one point in each of the 16 strata of z
        if method == "lhs":
            assert sorted(np.floor(z * 16).astype(int)) == list(range(16))
        assert z.min() >= 0.0 and z.max() <= 1.0
    scatter = design_points(problem, "montecarlo", 200, seed=1, spread=0.2)
    assert np.all(np.abs(scatter[:, 0] / 8.0 - 1.0) <= 0.2)  # +-20 % around the file's 8 kg


def test_pool_and_serial_give_identical_stores(tmp_path):
    problem = optirotor.load_problem(DESIGN)
    serial = optirotor.explore(problem, method="lhs", samples=6, store=tmp_path / "s.sqlite",
                               workers=1)
    pool = optirotor.explore(problem, method="lhs", samples=6, store=tmp_path / "p.sqlite",
                             workers=2)
    # the pool's workers are other processes (their BLAS not pinned to this one's threads):
    # the same designs and outcomes, floats to the methods' tolerance (STORE_RTOL)
    assert len(rows(pool)) == 6
    same_stores(rows(pool), rows(serial))


def test_dask_local_cluster_gives_the_same_store(tmp_path):
    pytest.importorskip("dask.distributed", reason="the dask extra is not installed "
                        "(pip install 'optirotor[dask]')")
    problem = optirotor.load_problem(DESIGN)
    serial = optirotor.explore(problem, method="sobol", samples=4, store=tmp_path / "s.sqlite",
                               workers=1)
    dask = optirotor.explore(problem, method="sobol", samples=4, store=tmp_path / "d.sqlite",
                             scheduler="local")
    same_stores(rows(dask), rows(serial))  # other processes: see STORE_RTOL


def test_a_point_that_cannot_be_analysed_is_stored_as_failed(tmp_path):
    # bearing B1's stiffness can be 0 at a grid edge: the rotor is then held at one
    # position only (B2), free to tilt; such a design is refused as the loader refuses the
    # file, stored as failed with that reason, and the run goes on
    text = (ROOT / "problems" / "jeffcott_support_massless.toml").read_text() + (
        '\n[optimize]\nobjective = "min_support_mass"\n'
        '[[optimize.variable]]\ntarget = "bearing.B1.k"\nlower = 0.0\nupper = 5.0e6\n'
        '[[optimize.variable]]\ntarget = "support.S1.k"\nlower = 1.0e5\nupper = 8.0e5\n')
    path = tmp_path / "corner.toml"
    path.write_text(text)
    store = optirotor.explore(optirotor.load_problem(path), method="grid", samples=4,
                              store=tmp_path / "g.sqlite", workers=1)
    stored = rows(store)
    assert len(stored) == 4
    failed = [r for r in stored if r["status"] == "failed"]
    assert len(failed) == 2 and all(r["bearing.B1.k"] == 0.0 for r in failed)
    assert all("at one position only" in r["reason"] for r in failed)
    assert all(r["status"] == "done" for r in stored if r["bearing.B1.k"] > 0.0)


def test_a_support_stiffness_bound_at_0_is_refused_before_the_run(tmp_path):
    # a support's stiffness to ground must be > 0 (the loader's own rule for the field), so
    # bounds that reach 0 are refused up front instead of giving failed corners
    text = (ROOT / "problems" / "jeffcott_support_massless.toml").read_text() + (
        '\n[optimize]\nobjective = "min_support_mass"\n'
        '[[optimize.variable]]\ntarget = "support.S1.k"\nlower = 0.0\nupper = 8.0e5\n')
    path = tmp_path / "zero.toml"
    path.write_text(text)
    with pytest.raises(optirotor.ProblemError, match="support stiffness to ground must be > 0"):
        optirotor.load_problem(path)


def test_killed_run_resumes_without_loss_or_duplicates(tmp_path):
    # a subprocess exploration killed with SIGKILL after a few points, then the same command
    # again: every point exactly once, equal to an uninterrupted run's
    store = tmp_path / "killed.sqlite"
    command = [sys.executable, "-m", "optirotor.cli", "explore", str(DESIGN), "--samples", "12",
               "--method", "lhs", "--seed", "5", "--workers", "1", "--store", str(store)]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    count = 0
    while time.time() < deadline and process.poll() is None:
        time.sleep(0.02)  # a design takes ~20 ms: polling every 0.2 s once missed all 12
        try:
            with sqlite3.connect(store, timeout=5) as db:
                count = db.execute("SELECT COUNT(*) FROM designs").fetchone()[0]
        except sqlite3.OperationalError:
            continue
        if count >= 3:
            break
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert 3 <= count < 12, "the run must be killed mid-way"
    assert subprocess.run(command, capture_output=True).returncode == 0
    resumed = optirotor.explore(optirotor.load_problem(DESIGN), method="lhs", samples=12,
                                seed=5, store=store, workers=1)
    whole = optirotor.explore(optirotor.load_problem(DESIGN), method="lhs", samples=12, seed=5,
                              store=tmp_path / "whole.sqlite", workers=1)
    assert [r["id"] for r in rows(resumed)] == list(range(12))
    # the first points were analysed by the killed CLI process: see STORE_RTOL
    same_stores(rows(resumed), rows(whole))


def test_a_store_of_another_exploration_is_refused(tmp_path):
    problem = optirotor.load_problem(DESIGN)
    optirotor.explore(problem, method="lhs", samples=2, store=tmp_path / "x.sqlite", workers=1)
    with pytest.raises(optirotor.ProblemError, match=r"holds another exploration \(samples 2 "
                       r"there, 3 here\)"):
        optirotor.explore(problem, method="lhs", samples=3, store=tmp_path / "x.sqlite",
                          workers=1)


def test_a_store_written_by_another_optirotor_version_is_not_resumed(tmp_path, monkeypatch):
    # its designs were analysed by other code: resuming would mix two codes' results
    problem = optirotor.load_problem(DESIGN)
    optirotor.explore(problem, method="lhs", samples=2, store=tmp_path / "x.sqlite", workers=1)
    version = optirotor.__version__
    monkeypatch.setattr(optirotor, "__version__", "99.0")
    with pytest.raises(optirotor.ProblemError, match=r"holds another exploration \(optirotor "
                       rf"{re.escape(version)} there, 99.0 here\)"):
        optirotor.explore(problem, method="lhs", samples=2, store=tmp_path / "x.sqlite",
                          workers=1)


def test_a_local_cluster_has_the_workers_asked_for(tmp_path, monkeypatch):
    # and they start with the analysis imported, without what a design does not need
    # (the sampling, CasADi, plotting)
    distributed = pytest.importorskip("dask.distributed", reason="the dask extra is not "
                                      "installed (pip install 'optirotor[dask]')")
    started, on_workers = [], []

    class Recording(distributed.LocalCluster):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            started.append(len(self.workers))
            with distributed.Client(self) as client:  # a lambda: sent by value, so the
                # worker need not import this test module (and the sampling it imports)
                loaded = client.run(lambda: sorted({"scipy.stats", "casadi", "matplotlib",
                                                    "optirotor.methods.analysis"}
                                                   & set(sys.modules)))
            on_workers.extend(loaded.values())

    monkeypatch.setattr(distributed, "LocalCluster", Recording)
    problem = optirotor.load_problem(DESIGN)
    dask = optirotor.explore(problem, method="sobol", samples=2, store=tmp_path / "d.sqlite",
                             scheduler="local", workers=1)
    serial = optirotor.explore(problem, method="sobol", samples=2,
                               store=tmp_path / "s.sqlite", workers=1)
    # the analysis imported once, by the forkserver the workers are forked from
    assert started == [1] and on_workers == [["optirotor.methods.analysis"]]
    same_stores(rows(dask), rows(serial))  # another process: see STORE_RTOL


def test_the_cli_passes_workers_to_the_local_cluster(monkeypatch, tmp_path):
    from optirotor import cli
    from optirotor.exploration import run

    asked = []
    monkeypatch.setattr(run, "run_dask", lambda job, points, todo, scheduler, workers, finished:
                        asked.append(workers))
    assert cli.main(["explore", str(DESIGN), "--samples", "2", "--scheduler", "local",
                     "--workers", "3", "--store", str(tmp_path / "c.sqlite"), "--quiet"]) == 0
    assert asked == [3]


def test_a_problem_changed_in_memory_is_not_resumed_from_its_store(tmp_path):
    # the same source file, another bearing stiffness: the store's rows are of another problem
    problem = optirotor.load_problem(DESIGN)
    optirotor.explore(problem, method="lhs", samples=2, store=tmp_path / "x.sqlite", workers=1)
    stiffer = dataclasses.replace(problem, bearings=(dataclasses.replace(
        problem.bearings[0], stiffness=((6.0e6, 0.0), (0.0, 6.0e6))), *problem.bearings[1:]))
    assert stiffer.source == problem.source
    with pytest.raises(optirotor.ProblemError, match=r"holds another exploration \(problem "
                       r"[0-9a-f]{16} there, [0-9a-f]{16} here\)") as info:
        optirotor.explore(stiffer, method="lhs", samples=2, store=tmp_path / "x.sqlite",
                          workers=1)
    assert info.value.file == str(tmp_path / "x.sqlite")


def test_a_changed_support_table_is_not_resumed_from_its_store(tmp_path):
    # S1 of jeffcott_design as the table K_D = k - m w^2 + i w c; one value of the CSV changes
    frequency_hz = np.arange(0.0, 100.5, 1.0)
    w = 2 * np.pi * frequency_hz
    table = tmp_path / "s1.csv"

    def write(stiffness):
        kd = stiffness - 8.0 * w**2 + 1j * w * 50.0
        table.write_text("frequency_hz,real,imag\n" + "".join(
            f"{float(f)!r},{float(k.real)!r},{float(k.imag)!r}\n"
            for f, k in zip(frequency_hz, kd, strict=True)))

    path = tmp_path / "tabulated.toml"
    path.write_text(DESIGN.read_text().replace(
        "mass = 8.0\nk = 8.0e5\nc = 50.0", 'dynamic_stiffness = { file = "s1.csv" }'))
    write(8.0e5)
    store = tmp_path / "t.sqlite"
    optirotor.explore(optirotor.load_problem(path), method="lhs", samples=1, store=store,
                      workers=1).close()
    resumed = optirotor.explore(optirotor.load_problem(path), method="lhs", samples=1,
                                store=store, workers=1)  # unchanged: resumes
    assert len(rows(resumed)) == 1
    write(8.1e5)
    with pytest.raises(optirotor.ProblemError, match="problem [0-9a-f]{16} there"):
        optirotor.explore(optirotor.load_problem(path), method="lhs", samples=1, store=store,
                          workers=1)


def test_the_key_is_the_same_in_another_process_and_directory(tmp_path):
    from optirotor.exploration.key import exploration_key

    problem = ROOT / "problems" / "aero_hp_rotor_design.toml"  # tables, realised supports
    here = exploration_key(optirotor.load_problem(problem), "sobol", 8, 1, 0.2)
    script = ("import json, optirotor; from optirotor.exploration.key import exploration_key; "
              "print(json.dumps(exploration_key(optirotor.load_problem("
              "'aero_hp_rotor_design.toml'), 'sobol', 8, 1, 0.2)))")
    # the other process imports the optirotor this one runs (not whatever copy is installed:
    # the key holds the realised supports' fitted floats, which another version's fit moves)
    package = str(Path(optirotor.__file__).resolve().parent.parent)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [package] + [p for p in [os.environ.get("PYTHONPATH")] if p])}
    there = subprocess.run([sys.executable, "-c", script], cwd=problem.parent, check=True,
                           capture_output=True, text=True, env=env).stdout
    assert json.loads(there) == here


def test_a_store_of_an_older_key_format_is_refused_naming_what_differs(tmp_path):
    store = tmp_path / "old.sqlite"
    with sqlite3.connect(store) as db:
        db.execute("CREATE TABLE exploration (key TEXT NOT NULL)")
        db.execute("INSERT INTO exploration VALUES (?)", (json.dumps(
            {"problem": "0123456789abcdef", "method": "lhs", "samples": 2, "seed": 1,
             "spread": 0.2}),))
    from optirotor.exploration.key import KEY_FORMAT

    with pytest.raises(optirotor.ProblemError, match=rf"format \(none\) there, {KEY_FORMAT} here; "
                       r"optirotor "
                       r"\(none\) there, .* here; problem .*another optirotor version"):
        optirotor.explore(optirotor.load_problem(DESIGN), method="lhs", samples=2, store=store,
                          workers=1)


def test_a_finished_store_starts_no_backend(tmp_path, monkeypatch):
    from optirotor.exploration import run

    problem = optirotor.load_problem(DESIGN)
    optirotor.explore(problem, method="lhs", samples=2, store=tmp_path / "f.sqlite", workers=1)

    def refuse(*args):
        raise AssertionError("a cluster was started with nothing to do")

    monkeypatch.setattr(run, "run_dask", refuse)
    again = optirotor.explore(problem, method="lhs", samples=2, store=tmp_path / "f.sqlite",
                              scheduler="local")
    assert len(rows(again)) == 2


def _raising_for(monkeypatch, target: str, bad: float) -> None:
    """The analysis raises RuntimeError (an exception no handler expects) for the design whose
    ``target`` is ``bad``, and runs as usual for every other."""
    from optirotor.methods import analysis
    from optirotor.optimize.design import get_value

    analyze = analysis.analyze

    def broken(problem, *args, **kwargs):
        if get_value(problem, target) == bad:
            raise RuntimeError("singular by a bug")
        return analyze(problem, *args, **kwargs)

    monkeypatch.setattr(analysis, "analyze", broken)


def test_an_unexpected_error_in_one_design_is_stored_as_its_failure(tmp_path, monkeypatch):
    problem = optirotor.load_problem(DESIGN)
    points = design_points(problem, "lhs", 5, seed=1)
    _raising_for(monkeypatch, "support.S1.mass", float(points[2, 0]))
    stored = rows(optirotor.explore(problem, method="lhs", samples=5, seed=1,
                                    store=tmp_path / "u.sqlite", workers=1))
    assert [r["id"] for r in stored] == list(range(5))
    assert stored[2]["status"] == "failed"
    assert stored[2]["reason"] == "unexpected RuntimeError: singular by a bug"
    assert all(r["status"] == "done" for r in stored if r["id"] != 2)


def test_a_chunk_with_an_unexpected_error_returns_every_point(monkeypatch):
    # what a pool worker and a Dask worker run: the chunk's other points are not lost
    from optirotor.exploration import run

    problem = optirotor.load_problem(DESIGN)
    targets = ["support.S1.mass"]
    chunk = [(4, [2.0]), (5, [3.0]), (6, [5.0])]
    _raising_for(monkeypatch, "support.S1.mass", 3.0)
    monkeypatch.setattr(run, "WORKER", {})
    run.init_worker(problem, targets, False)
    for records in (run.pool_task(chunk), run.dask_task((problem, targets, False), chunk)):
        assert [i for i, _ in records] == [4, 5, 6]
        assert [r["status"] for _, r in records] == ["done", "failed", "done"]
        assert records[1][1]["reason"] == "unexpected RuntimeError: singular by a bug"


def test_a_keyboard_interrupt_in_a_design_stops_the_run(tmp_path, monkeypatch):
    from optirotor.methods import analysis

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(analysis, "analyze", interrupted)
    with pytest.raises(KeyboardInterrupt):
        optirotor.explore(optirotor.load_problem(DESIGN), method="lhs", samples=2,
                          store=tmp_path / "k.sqlite", workers=1)


def _forked_pool(monkeypatch) -> None:
    """The pool's workers forked from this process, so that what a test patches here is
    patched in them too (the default start method is not "fork" everywhere)."""
    import functools
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from optirotor.exploration import run

    if "fork" not in multiprocessing.get_all_start_methods():
        pytest.skip("the test patches the pool's workers by forking them")
    monkeypatch.setattr(run, "ProcessPoolExecutor", functools.partial(
        ProcessPoolExecutor, mp_context=multiprocessing.get_context("fork")))


def test_a_design_that_kills_its_worker_is_stored_as_failed_and_the_run_goes_on(
        tmp_path, monkeypatch):
    # two designs whose analysis ends the worker process (as a segfault would): the pool
    # breaks, the chunks in flight are run again narrower; those two are stored as failed
    # with how the worker died, every other point once, as a serial run stores it
    from optirotor.exploration import run
    from optirotor.methods import analysis
    from optirotor.optimize.design import get_value

    problem = optirotor.load_problem(EXPLORE)
    serial = rows(optirotor.explore(problem, method="lhs", samples=12, seed=1,
                                    store=tmp_path / "s.sqlite", workers=1))
    deadly = {serial[2]["support.S1.mass"], serial[9]["support.S1.mass"]}
    analyze = analysis.analyze

    def crashing(problem, *args, **kwargs):
        if get_value(problem, "support.S1.mass") in deadly:
            os._exit(1)
        return analyze(problem, *args, **kwargs)

    _forked_pool(monkeypatch)
    monkeypatch.setattr(analysis, "analyze", crashing)
    monkeypatch.setattr(run, "TASKS_PER_WORKER", 1)  # chunks of 6 points, not of 1
    done = []
    pool = rows(optirotor.explore(problem, method="lhs", samples=12, seed=1,
                                  store=tmp_path / "p.sqlite", workers=2,
                                  progress=lambda count, total, rate: done.append(count)))
    assert done == list(range(1, 13))  # each point stored once
    reason = "worker process died (exit code 1) while analysing this design"
    for stored, alone in zip(pool, serial, strict=True):
        if stored["id"] in (2, 9):
            assert stored["status"] == "failed" and stored["reason"] == reason
            assert stored["support.S1.mass"] == alone["support.S1.mass"]
        else:  # analysed in a pool worker: see STORE_RTOL
            same_stores([stored], [alone])


def test_a_keyboard_interrupt_in_a_pool_worker_stops_the_run(tmp_path, monkeypatch):
    from optirotor.methods import analysis

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    _forked_pool(monkeypatch)
    monkeypatch.setattr(analysis, "analyze", interrupted)
    with pytest.raises(KeyboardInterrupt):
        optirotor.explore(optirotor.load_problem(DESIGN), method="lhs", samples=4,
                          store=tmp_path / "k.sqlite", workers=2)
    with sqlite3.connect(tmp_path / "k.sqlite") as db:
        assert db.execute("SELECT COUNT(*) FROM designs").fetchone()[0] == 0


# Multi-start from each sample (explore --optimize): each point starts a verified search.

def test_a_search_from_every_sample_reaches_the_optimum_of_optimize(tmp_path):
    # problems/jeffcott_design.toml has one local optimum (its header: the lightest support
    # mass that keeps the support critical 10 % below the band). Every start (0.44 to
    # 41 kg) must end verified on the design optirotor.optimize finds from the file's own
    # start. 1e-6 relative: the verified optimum sits on a margin tightened by the damped
    # shortfall plus TIGHTENING_SLACK (1e-6 of margin), reached from each start to Ipopt's
    # tol 1e-10, so starts differ by the tightening's last digits (measured 7e-8), far below
    # a different optimum (the infeasible other split ends at 0.5 kg).
    from optirotor.optimize.driver import optimize

    problem = optirotor.load_problem(DESIGN)
    best = optimize(problem)["best"]
    serial = rows(optirotor.explore(problem, method="lhs", samples=4, store=tmp_path / "s.sqlite",
                                    workers=1, optimize=True))
    assert len(serial) == 4 and len({r["support.S1.mass"] for r in serial}) == 4
    for r in serial:
        assert r["status"] == "done" and r["passed"] == 1, r
        assert r["ipopt_status"] == "Solve_Succeeded" and r["iterations"] > 0
        assert r["optimum.support.S1.mass"] == pytest.approx(best["values"][0], rel=1e-6)
        assert r["objective"] == pytest.approx(best["objective"], rel=1e-6)
        assert all(c["passed"] for c in json.loads(r["checks"]))
    pool = rows(optirotor.explore(problem, method="lhs", samples=4, store=tmp_path / "p.sqlite",
                                  workers=2, optimize=True))
    # the pool's searches ran in other processes (see STORE_RTOL): the same verified designs
    # to the 1e-6 above; Ipopt's iteration count is not compared, a last-digit difference
    # may take one more or one fewer iteration to reach tol 1e-10 (and is > 0 above)
    same_stores(pool, serial, skip=("iterations",))
    assert all(r["iterations"] > 0 for r in pool)


def test_searches_on_a_dask_local_cluster_give_the_same_store(tmp_path):
    pytest.importorskip("dask.distributed", reason="the dask extra is not installed "
                        "(pip install 'optirotor[dask]')")
    problem = optirotor.load_problem(DESIGN)
    serial = optirotor.explore(problem, method="sobol", samples=2, store=tmp_path / "s.sqlite",
                               workers=1, optimize=True)
    dask = optirotor.explore(problem, method="sobol", samples=2, store=tmp_path / "d.sqlite",
                             scheduler="local", optimize=True)
    # other processes: see STORE_RTOL and the pool's searches above (iterations not compared)
    same_stores(rows(dask), rows(serial), skip=("iterations",))
    assert all(r["passed"] == 1 for r in rows(dask))


def test_a_store_of_analyses_is_not_resumed_as_one_of_searches(tmp_path):
    problem = optirotor.load_problem(DESIGN)
    optirotor.explore(problem, method="lhs", samples=2, store=tmp_path / "x.sqlite", workers=1)
    with pytest.raises(optirotor.ProblemError, match=r"optimize \(none\) there, True here"):
        optirotor.explore(problem, method="lhs", samples=2, store=tmp_path / "x.sqlite",
                          workers=1, optimize=True)


def test_a_start_whose_search_fails_is_stored_as_failed(tmp_path, monkeypatch):
    from optirotor.optimize import driver

    original = driver.search

    def failing(statement, start, *args, **kwargs):
        if start[0] < 0.5:  # the lower half of the (scaled) mass range
            raise ArithmeticError("no convergence by a bug")
        return original(statement, start, *args, **kwargs)

    monkeypatch.setattr(driver, "search", failing)
    stored = rows(optirotor.explore(optirotor.load_problem(DESIGN), method="lhs", samples=4,
                                    store=tmp_path / "f.sqlite", workers=1, optimize=True))
    failed = [r for r in stored if r["status"] == "failed"]
    assert 0 < len(failed) < 4
    for r in failed:
        assert r["reason"] == "ArithmeticError: no convergence by a bug"
        assert r["optimum.support.S1.mass"] is None and r["objective"] is None
    assert all(r["passed"] == 1 for r in stored if r["status"] == "done")


def test_the_cli_lists_the_distinct_optima_of_a_store_of_searches(tmp_path, capsys):
    from optirotor import cli

    store = tmp_path / "o.sqlite"
    assert cli.main(["explore", str(DESIGN), "--samples", "3", "--optimize", "--workers", "1",
                     "--store", str(store), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "3 starts (3 ended in a verified design, 0 did not, 0 could not be searched); " \
           "1 distinct local optima" in out
    stored = rows(optirotor.explore(optirotor.load_problem(DESIGN), method="lhs", samples=3,
                                    store=store, optimize=True))
    line = re.search(r"\s3\s+(\d)\s+(\S+)\n", out)
    assert line, out
    # the optimum's line shows the variables of the start it names (the lowest objective),
    # read back from this same store, not recomputed: the same float formatted the same way,
    # identical by construction (another start's optimum may differ in the 7th digit)
    mass = stored[int(line.group(1))]["optimum.support.S1.mass"]
    assert line.group(2) == f"{mass:.6g}", out


def test_the_nlp_is_transcribed_once_for_every_start(tmp_path, monkeypatch):
    # the CasADi functions of a problem are built once per process, not per start
    from optirotor.exploration import run
    from optirotor.optimize import statement

    made = []
    original = statement.transcribe

    def counted(problem, *args, **kwargs):
        made.append(problem)
        return original(problem, *args, **kwargs)

    monkeypatch.setattr(statement, "transcribe", counted)
    monkeypatch.setattr(run, "THREAD_STATEMENT", threading.local())
    problem = optirotor.load_problem(DESIGN)
    stored = rows(optirotor.explore(problem, method="lhs", samples=3, workers=1,
                                    store=tmp_path / "t.sqlite", optimize=True))
    assert len(stored) == 3 and made == [problem]


def test_a_start_is_planned_on_undamped_criticals_whatever_ran_before(monkeypatch):
    # a search that switched to damped criticals leaves its statement on them; the next
    # start in that worker must still get its splits from the undamped ones, as
    # optirotor.optimize plans them, or the store would depend on which start ran before
    # (3 of 64 two-disk starts changed their splits that way)
    from optirotor.exploration import run
    from optirotor.optimize import splits

    problem = optirotor.load_problem(DESIGN)
    monkeypatch.setattr(run, "THREAD_STATEMENT", threading.local())
    fresh = run.optimum(problem, ["support.S1.mass"], [5.0])
    seen = []
    original = splits.split_candidates

    def spied(statement, z):
        seen.append((statement.damped, dict(statement.cache)))
        return original(statement, z)

    monkeypatch.setattr(splits, "split_candidates", spied)
    statement = run.thread_statement(problem)
    statement.damped, statement.cache = True, {"left": "over"}  # as a damped search leaves it
    again = run.optimum(problem, ["support.S1.mass"], [5.0])
    # exact: one process, the same statement's functions on the same start; optimum and
    # search reset every piece of state a search keeps (damped, cache, warm_start), so the
    # two records are identical by construction; state left over would change the splits
    assert seen == [(False, {})] and again == fresh


def test_each_start_is_counted_for_one_optimum_only(capsys):
    # same_optimum is not transitive (objectives 1.0, 1.0009, 1.0018 within 1e-3 of their
    # neighbours only): the middle start matches both optima but counts for the first
    from optirotor import cli

    rows = [{"id": i, "status": "done", "passed": 1, "objective": 1.0,
             "optimum.support.S1.mass": value} for i, value in enumerate((1.0, 1.0009, 1.0018))]
    cli.print_optima(rows, ["support.S1.mass"], 0, 3, "s.sqlite")
    out = capsys.readouterr().out
    assert "2 distinct local optima" in out
    counts = [int(line.split()[1]) for line in out.splitlines()[2:]]
    assert counts == [2, 1] and sum(counts) == len(rows)


def test_a_local_cluster_serves_no_pages():
    # Dask's scheduler and workers always listen for HTTP; the cluster a run starts binds
    # them to a random loopback port (not the dashboard's 8787) and serves nothing there
    import urllib.error
    import urllib.request

    dask = pytest.importorskip("dask", reason="the dask extra is not installed")
    from dask.distributed import Client

    from optirotor.exploration.run import QUIET, local_cluster

    with dask.config.set(QUIET), local_cluster(1) as cluster, Client(cluster) as client:
        info = client.scheduler_info()
        ports = [info["services"]["dashboard"]] + \
            [w["services"]["dashboard"] for w in info["workers"].values()]
        addresses = [cluster.scheduler_address] + list(info["workers"])
        codes = []
        for port in ports:
            for page in ("/", "/info/main/workers.html", "/health", "/metrics"):
                try:
                    urllib.request.urlopen(f"http://127.0.0.1:{port}{page}", timeout=5)
                    codes.append(200)
                except urllib.error.HTTPError as error:
                    codes.append(error.code)
    assert 8787 not in ports and all(a.startswith("tcp://127.0.0.1:") for a in addresses)
    assert codes == [404] * 4 * len(ports)


def test_a_field_left_at_its_default_does_not_change_the_key():
    # a problem that does not use a feature added later (a new field with its default)
    # keeps its store's key: the same Problem type with one more defaulted field, holding
    # this problem's values, has the same digest; setting the new field changes it
    import dataclasses

    from optirotor.exploration.key import problem_digest
    from optirotor.spec.problem import Problem

    problem = optirotor.load_problem(DESIGN)
    fields = [(f.name, f.type, f) for f in dataclasses.fields(Problem)]
    later = dataclasses.make_dataclass("Problem", fields + [("added", int, 0)], frozen=True)
    values = {f.name: getattr(problem, f.name) for f in dataclasses.fields(Problem)}
    assert problem_digest(later(**values)) == problem_digest(problem)
    assert problem_digest(later(**values, added=1)) != problem_digest(problem)
