"""Evaluate design points with a backend and store each as it finishes.

Backends: ``serial``; the local process pool (default; the problem goes to each worker once,
through the pool's initializer, and each task carries only an index and the values); Dask
distributed (``scheduler`` = "tcp://HOST:PORT", or "local" for a LocalCluster of ``workers``
processes started for the run, its forkserver booted while the points are drawn, its
monitoring for a dashboard it does not have turned down: :data:`QUIET`; the problem is
scattered to the workers once). Each point is
analysed and checked as `optirotor check` would; a point that cannot be analysed is stored
as failed with its reason (with the local pool, so is a point whose analysis kills its worker
process).

What a worker runs (:func:`evaluate`) imports only the analysis: the sampling (scipy.stats)
is imported where the points are made, in the client. A LocalCluster starts its worker
processes from a forkserver that has imported the analysis and Dask once, so each worker
starts ready instead of importing them again (measured in benchmarks/bench_explore.py).
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import nullcontext

import numpy as np

from optirotor.exploration.key import exploration_key
from optirotor.exploration.store import Store
from optirotor.optimize.budget import check_limits
from optirotor.spec.errors import OptirotorError
from optirotor.spec.problem import Problem
from optirotor.workers import die_with_parent, stop_pool


class TimeLimitReached(Exception):
    """An exploration's time limit passed: the points finished are stored, the others not."""


WORKER: dict = {}
"""A pool worker process's problem, targets and mode (:func:`init_worker`), what
:func:`pool_task` evaluates each chunk with."""


def evaluate(problem: Problem, targets: list[str], values, optimize: bool = False,
             max_iterations: int | None = None) -> dict:
    """The analysis and checks of one design point, as a store record: the checks-only
    analysis `optirotor check` runs (criticals, sweep, forces, checks; no maps, no Campbell).
    With ``optimize``, the point is a start instead: the record is its verified search's
    (:func:`optimum`), stopped after ``max_iterations`` Ipopt iterations when given.

    A design that cannot be analysed is a failed record with its reason; so is any other
    exception (Exception, not KeyboardInterrupt or SystemExit), its reason starting
    "unexpected": one design's bug neither loses the other points of its chunk nor stops
    the run."""
    from optirotor.methods.analysis import analyze
    from optirotor.optimize.design import with_values
    from optirotor.spec.loader import check_rotor_is_supported

    try:
        if optimize:
            return optimum(problem, targets, values, max_iterations)
        design = with_values(problem, targets, np.asarray(values, dtype=float))
        check_rotor_is_supported(design.bearings, str(problem.source or "<problem>"))
        result = analyze(design, scope="checks")
        return _record(result)
    except (OptirotorError, np.linalg.LinAlgError, ValueError, ArithmeticError) as exc:
        return {"status": "failed", "reason": f"{type(exc).__name__}: {exc}"}
    except Exception as exc:  # a bug met in one design: recorded, the run goes on
        return {"status": "failed", "reason": f"unexpected {type(exc).__name__}: {exc}"}


def _record(result) -> dict:
    """The store record of a design's checks-only analysis."""
    margins = [c["value"] for c in result.checks if c["kind"] == "separation_margin"]
    peaks = list(result.bearing_forces["peak_n"].values())
    return {"status": "done", "passed": int(result.passed),
            "min_margin": min(margins) if margins else None,
            "peak_force_n": max(peaks) if peaks else None,
            "critical_speeds_hz": result.critical_speeds_hz, "checks": result.checks}


THREAD_STATEMENT = threading.local()
"""This thread's NLP of the problem it optimises from (:func:`thread_statement`): a
statement holds a search's state (damped or undamped criticals, its one-point cache, the warm
start), so the threads of a multi-threaded Dask worker must not share one."""


def thread_statement(problem: Problem):
    """The problem's NLP, transcribed (its CasADi functions built) once per worker thread,
    not per start (:data:`THREAD_STATEMENT`); a new problem object replaces it. Every start
    of a run (:func:`optimum`) searches from it."""
    if getattr(THREAD_STATEMENT, "problem", None) is not problem:
        from optirotor.optimize.statement import transcribe

        _forget_statement()  # first, so that a failed transcription leaves no stale entry
        THREAD_STATEMENT.statement = transcribe(problem)
        THREAD_STATEMENT.problem = problem
    return THREAD_STATEMENT.statement


def _forget_statement() -> None:
    THREAD_STATEMENT.__dict__.clear()


def optimum(problem: Problem, targets: list[str], values,
            max_iterations: int | None = None) -> dict:
    """The store record of a verified search from the point ``values`` (clipped to the
    bounds), as one start of `optirotor optimize` (:func:`optirotor.optimize.driver.optimize`):
    every split of the start's criticals in a band's margin zone searched, the best verified
    design kept (else the one that falls shortest of its checks). The record is that design's
    checks-only analysis (its verification: on realised supports, on their tables), ``passed``
    being whether the search verified it there with the reserve, with the NLP ``objective``,
    ``optimum`` (the design's variables), Ipopt's status and the iterations of all its
    searches. ``max_iterations`` bounds the Ipopt iterations of the point's searches (the
    first always starts: :mod:`optirotor.optimize.budget`); ``stopped`` then says so."""
    from optirotor.optimize.budget import Budget, spent
    from optirotor.optimize.driver import best_run, search
    from optirotor.optimize.splits import split_candidates

    statement = thread_statement(problem)
    # the start's splits from the undamped criticals, as optimize plans them: the previous
    # start's search may have left the statement on damped ones (search resets it itself)
    statement.reset()
    start = np.clip([s.z(float(v)) for s, v in zip(statement.scalings, values, strict=True)],
                    0.0, 1.0)
    statement.limit(None if max_iterations is None else Budget(max_iterations))
    runs = []
    for splits in split_candidates(statement, start):
        if runs and spent(statement):
            break
        runs.append(search(statement, start, splits=splits))
    best = best_run(runs)
    record = _record(best["data_result"])
    record.update(passed=int(best["verified"]), objective=float(best["objective"]),
                  optimum=[float(v) for v in best["values"]],
                  ipopt_status=best["ipopt_status"],
                  iterations=sum(r["iterations"] for r in runs))
    if spent(statement):
        record["reason"] = f"stopped: {statement.budget.reason}"
    return record


def init_worker(problem: Problem, targets: list[str], optimize: bool,
                max_iterations: int | None = None, parent_pid: int | None = None) -> None:
    """The local pool's initializer: each worker process receives the problem once
    (:data:`WORKER`), not with every chunk, and dies with the exploring process."""
    if parent_pid is not None:
        die_with_parent(parent_pid)
    WORKER.update(problem=problem, targets=targets, optimize=optimize,
                  max_iterations=max_iterations)


def pool_task(chunk: list[tuple[int, list[float]]]) -> list[tuple[int, dict]]:
    """What a local pool worker runs: every point of ``chunk`` evaluated (:func:`evaluate`)
    on the problem :func:`init_worker` gave it, as (index, record) pairs."""
    return [(i, evaluate(WORKER["problem"], WORKER["targets"], values, WORKER["optimize"],
                         WORKER["max_iterations"]))
            for i, values in chunk]


TASKS_PER_WORKER = 8
"""Points are sent in chunks, about this many per worker over the run (at most
:data:`CHUNK_LIMIT` points each): a task's fixed cost (pickling, scheduling, the round
trip) is paid per chunk, and the last chunks still balance the workers' loads."""
CHUNK_LIMIT = 16


def _chunks(points: np.ndarray, todo: list[int], workers: int) -> list[list[tuple[int, list]]]:
    """``todo`` in order, cut into chunks of (index, values) (see :data:`TASKS_PER_WORKER`).

    Examples
    --------
    >>> [[i for i, _ in c] for c in _chunks(np.zeros((40, 1)), list(range(5, 40)), 2)]
    [[5, 6, 7], [8, 9, 10], [11, 12, 13], [14, 15, 16], [17, 18, 19], [20, 21, 22], \
[23, 24, 25], [26, 27, 28], [29, 30, 31], [32, 33, 34], [35, 36, 37], [38, 39]]
    """
    size = max(1, min(CHUNK_LIMIT, -(-len(todo) // (TASKS_PER_WORKER * workers))))
    return [[(i, points[i].tolist()) for i in todo[start:start + size]]
            for start in range(0, len(todo), size)]


def explore(problem: Problem, method: str = "lhs", samples: int = 16, seed: int = 1,
            store: str = "exploration.sqlite", workers: int | None = None,
            scheduler: str | None = None, spread: float = 0.2,
            progress: Callable | None = None, optimize: bool = False,
            max_iterations: int | None = None, time_limit_s: float | None = None) -> Store:
    """Evaluate every point not yet in ``store``; returns the store (open).

    ``optimize``: each point is the start of a verified Ipopt search (:func:`optimum`), and
    its row holds the search's design (the ``optimum.*`` columns, ``objective``,
    ``ipopt_status``, ``iterations``) instead of the point's analysis.

    ``workers``: local pool size, or the LocalCluster's with ``scheduler="local"`` (default
    all cores; 1 without a scheduler = serial, in this process); not used with a scheduler
    address. ``progress(done, total, rate)`` is called as points finish.
    ``max_iterations`` (with ``optimize``): Ipopt iterations each point's search may take
    (a point stopped by it says so in its ``reason``; the limit is in the store's key).
    ``time_limit_s``: wall time for the whole run; once passed, the points in flight are
    dropped and :class:`TimeLimitReached` raised, the store holding every point finished
    before (a run with the same settings resumes from them).
    The store is keyed on the in-memory problem (:mod:`optirotor.exploration.key`).
    """
    if scheduler == "local":  # the workers' forkserver imports while the points are drawn
        start_forkserver()
    from optirotor.exploration.samples import design_points, variables

    targets, _ = variables(problem)
    points = design_points(problem, method, samples, seed, spread)
    if max_iterations is not None and not optimize:
        raise ValueError("max_iterations bounds a search: it needs optimize")
    check_limits(max_iterations, time_limit_s)
    db = Store(store, exploration_key(problem, method, samples, seed, spread, optimize,
                                      max_iterations), targets, optimize)
    todo = [i for i in range(len(points)) if i not in db.finished()]
    total, start = len(points), time.perf_counter()
    done = total - len(todo)

    def finished(index: int, record: dict) -> None:
        nonlocal done
        db.add(index, points[index], record)
        done += 1
        if progress:
            progress(done, total, (done - (total - len(todo))) /
                     max(time.perf_counter() - start, 1e-9))
        if time_limit_s is not None and done < total and \
                time.perf_counter() - start >= time_limit_s:
            raise TimeLimitReached(f"time limit reached ({time_limit_s:g} s): {done} of "
                                   f"{total} points stored in {store}; the same command "
                                   "goes on from them")

    workers = workers or os.cpu_count() or 1
    if not todo:  # resumed with every point stored: no backend to start
        db.release()
        return db
    job = (problem, targets, optimize, max_iterations)  # what every worker receives once
    try:
        if optimize:  # a problem that has no NLP fails here, before any backend starts
            thread_statement(problem)
        if scheduler:
            run_dask(job, points, todo, scheduler, workers, finished)
        elif workers <= 1:
            for i in todo:
                finished(i, evaluate(problem, targets, points[i], optimize, max_iterations))
        else:
            _pool(job, points, todo, workers, finished)
    finally:
        _forget_statement()  # the workers have their own; this one is not kept alive
        db.release()  # the rows are written: another run may open the store now
    return db


def _pool(job: tuple, points, todo, workers: int, finished: Callable) -> None:
    """The local process pool: at most 2 x workers chunks in flight, stored as they finish.

    A worker process that dies (a crash inside a design's analysis, os._exit, a kill) breaks
    the pool and loses the chunks it had in flight; they are run again in a fresh pool, point
    by point, then one point at a time, which finds each point that kills a worker: it is
    stored as failed, and the run goes on with a fresh pool."""
    _survive(job, _chunks(points, todo, workers), workers, 2 * workers, finished)


def _survive(job: tuple, tasks: list, workers: int, limit: int, finished: Callable) -> None:
    """Run ``tasks`` (chunks of (index, values)) in fresh pools, at most ``limit`` in flight,
    until each of their points is stored; the chunks lost with a pool are run again narrower:
    single points ``workers`` at a time, then a point alone, whose loss names it."""
    while tasks:
        lost, ended = _until_broken(job, tasks, min(workers, limit), limit, finished)
        if limit == 1 and len(lost) == 1 and len(lost[0]) == 1:
            finished(lost[0][0][0], {"status": "failed", "reason": f"worker process died "
                                     f"({ended}) while analysing this design"})
        elif lost:
            singles = [[point] for chunk in lost for point in chunk]
            alone = len(singles) == len(lost)  # the chunks lost were single points already
            _survive(job, singles, workers, 1 if alone else workers, finished)


def _until_broken(job: tuple, tasks: list, processes: int, limit: int,
                  finished: Callable) -> tuple[list, str]:
    """Run ``tasks`` in one pool of ``processes`` workers, taking each from the list as it is
    submitted, and store each point as its chunk finishes, until the list is done or a worker
    dies. Returns the chunks lost with the pool (none when it did not break) and how its
    worker processes ended ("exit code 1", "signal 11: Segmentation fault")."""
    running: dict = {}
    with ProcessPoolExecutor(processes, initializer=init_worker,
                             initargs=(*job, os.getpid())) as pool:
        started = getattr(pool, "_processes", {})  # filled as they start; no public API
        try:
            while tasks or running:
                while tasks and len(running) < limit:
                    future = pool.submit(pool_task, tasks[0])  # a broken pool raises here
                    running[future] = tasks.pop(0)
                for future in wait(running, return_when=FIRST_COMPLETED).done:
                    records = future.result()
                    del running[future]
                    for record in records:
                        finished(*record)
        except BrokenProcessPool:
            wait(running)  # a broken pool fails every pending future at once
        except BaseException:  # the time limit, Ctrl-C: the chunks in flight are dropped
            stop_pool(pool)
            raise
    lost = []
    for future, chunk in running.items():  # left only by a break
        if isinstance(future.exception(), BrokenProcessPool):
            lost.append(chunk)
        else:  # finished before the worker died
            for record in future.result():
                finished(*record)
    ended = [_exit_status(p.exitcode) for p in started.values() if p.exitcode is not None]
    return lost, ", ".join(ended) or "exit status unknown"


def _exit_status(code: int) -> str:
    """A worker process's exit code, said.

    Examples
    --------
    >>> _exit_status(1), _exit_status(-11).split(":")[0]  # then the C library's name of it
    ('exit code 1', 'signal 11')
    """
    return f"signal {-code}: {signal.strsignal(-code)}" if code < 0 else f"exit code {code}"


WORKER_MODULES = ("optirotor.exploration.run", "optirotor.methods.analysis",
                  "optirotor.optimize.design", "distributed")
"""What a LocalCluster's forkserver imports once, for every worker it starts."""
FORKSERVER = {"distributed.worker.multiprocessing-method": "forkserver"}
"""Dask's setting for worker processes forked from a forkserver (a fresh single-threaded
process, safe to fork, unlike this one with Dask's event loop thread; it stays up, idle, until
this process ends, and serves later LocalClusters of this process)."""


QUIET = {"distributed.worker.profile.enabled": False,
         "distributed.admin.tick.interval": "1s",
         "distributed.admin.system-monitor.interval": "5s",
         "distributed.scheduler.http.routes": [],
         "distributed.worker.http.routes": []}
"""Dask settings of the LocalCluster a run starts (a user's own cluster keeps its own): no
statistical profiler sampling each worker's stack every 10 ms, the event-loop health check
every second instead of every 20 ms, the system monitor every 5 s instead of 0.5 s (they
serve a dashboard, which this cluster does not have; on 2 cores shared by 2 workers and the
client they cost the client ~0.55 s of CPU over 1024 designs), and no HTTP pages: Dask's
scheduler and workers always open an HTTP server, which then answers every request with
404 (no /info, /health or /metrics pages; the scheduler's on a random loopback port, not
8787: :func:`local_cluster`)."""


def run_dask(job: tuple, points, todo, scheduler: str, workers: int,
             finished: Callable) -> None:
    """Dask distributed: the problem scattered once, one task per chunk of points."""
    try:
        import dask
        from dask.distributed import Client, as_completed
    except ImportError:
        raise OptirotorError("--scheduler needs Dask: pip install 'optirotor[dask]'") from None
    local = scheduler == "local"
    with dask.config.set({**_start_method(), **QUIET} if local else {}), \
            local_cluster(workers) if local else nullcontext(scheduler) as cluster, \
            Client(cluster) as client:
        shared = client.scatter(job, broadcast=True)
        size = len(client.nthreads()) or workers  # a remote cluster's own worker count
        futures = [client.submit(dask_task, shared, chunk, pure=False)
                   for chunk in _chunks(points, todo, size)]
        for future in as_completed(futures):
            for record in future.result():
                finished(*record)


def _start_method() -> dict:
    """:data:`FORKSERVER` where the platform has one and Dask's setting is its default
    ("spawn"); a start method the user configured otherwise is kept."""
    import multiprocessing

    import dask

    # Dask's default is "spawn"; before distributed is imported only a user's own setting
    # (its YAML files or environment, read by `import dask`) is in the config
    configured = dask.config.get("distributed.worker.multiprocessing-method", "spawn")
    usable = "forkserver" in multiprocessing.get_all_start_methods()
    return FORKSERVER if configured == "spawn" and usable else {}


def start_forkserver() -> None:
    """Start the forkserver a LocalCluster's workers will come from (:data:`FORKSERVER`),
    importing :data:`WORKER_MODULES`, without waiting for it: it boots in its own process
    while this one samples the points and imports Dask's distributed part (~1.2 s of the
    run's start-up, measured in benchmarks/bench_explore.py). Nothing happens when the
    start method will not be the forkserver, or when one is running already."""
    import multiprocessing
    from multiprocessing import forkserver

    try:
        import dask
    except ImportError:
        return  # run_dask says what to install
    configured = dask.config.get("distributed.worker.multiprocessing-method", "spawn")
    if configured != "forkserver" and not _start_method():
        return
    multiprocessing.get_context("forkserver").set_forkserver_preload(list(WORKER_MODULES))
    forkserver.ensure_running()


def local_cluster(workers: int):
    """A LocalCluster of ``workers`` single-threaded processes on the loopback interface, no
    dashboard (its HTTP servers serve no pages under :data:`QUIET`), its workers
    forked from a forkserver that imported :data:`WORKER_MODULES` when Dask's
    ``distributed.worker.multiprocessing-method`` is "forkserver" (:data:`FORKSERVER`; with
    Dask's default "spawn" each worker imports them itself)."""
    from dask.distributed import LocalCluster
    from distributed.utils import get_mp_context

    context = get_mp_context()  # Dask sets its own forkserver preload list on the first call
    if context.get_start_method() == "forkserver":
        context.set_forkserver_preload(list(WORKER_MODULES))  # no effect once it runs
    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                        host="127.0.0.1", dashboard_address="127.0.0.1:0",
                        scheduler_kwargs={"dashboard": False})


def dask_task(shared: tuple, chunk: list[tuple[int, list[float]]]) -> list[tuple[int, dict]]:
    """What a Dask worker runs: every point of ``chunk`` evaluated (:func:`evaluate`) on the
    scattered (problem, targets, optimize, max_iterations), as (index, record) pairs."""
    problem, targets, optimize, *limit = shared
    return [(i, evaluate(problem, targets, values, optimize, *limit)) for i, values in chunk]
