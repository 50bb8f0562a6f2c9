"""Evaluate design points with a backend and store each as it finishes.

Backends: ``serial``; the local process pool (default; the problem goes to each worker once,
through the pool's initializer, and each task carries only an index and the values); Dask
distributed (``scheduler`` = "tcp://HOST:PORT", or "local" for a LocalCluster of ``workers``
processes started for the run; the problem is scattered to the workers once). Each point is
analysed and checked as `optirotor check` would; a point that cannot be analysed is stored
as failed with its reason.

What a worker runs (:func:`evaluate`) imports only the analysis: the sampling (scipy.stats)
is imported where the points are made, in the client. A LocalCluster starts its worker
processes from a forkserver that has imported the analysis and Dask once, so each worker
starts ready instead of importing them again (measured in benchmarks/bench_explore.py).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import nullcontext

import numpy as np

from optirotor.exploration.key import exploration_key
from optirotor.exploration.store import Store
from optirotor.spec.errors import OptirotorError
from optirotor.spec.problem import Problem

_WORKER: dict = {}


def evaluate(problem: Problem, targets: list[str], values) -> dict:
    """The analysis and checks of one design point, as a store record: the checks-only
    analysis `optirotor check` runs (criticals, sweep, forces, checks; no maps, no Campbell).

    A design that cannot be analysed is a failed record with its reason; so is any other
    exception (Exception, not KeyboardInterrupt or SystemExit), its reason starting
    "unexpected": one design's bug neither loses the other points of its chunk nor stops
    the run."""
    from optirotor.methods.analysis import analyze
    from optirotor.optimize.design import with_values

    try:
        result = analyze(with_values(problem, targets, np.asarray(values, dtype=float)),
                         scope="checks")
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


def _init_worker(problem: Problem, targets: list[str]) -> None:
    _WORKER.update(problem=problem, targets=targets)


def _task(chunk: list[tuple[int, list[float]]]) -> list[tuple[int, dict]]:
    return [(i, evaluate(_WORKER["problem"], _WORKER["targets"], values)) for i, values in chunk]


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
            progress: Callable | None = None) -> Store:
    """Evaluate every point not yet in ``store``; returns the store (open).

    ``workers``: local pool size, or the LocalCluster's with ``scheduler="local"`` (default
    all cores; 1 without a scheduler = serial, in this process); not used with a scheduler
    address. ``progress(done, total, rate)`` is called as points finish.
    The store is keyed on the in-memory problem (:mod:`optirotor.exploration.key`).
    """
    from optirotor.exploration.samples import design_points, variables

    targets, _ = variables(problem)
    points = design_points(problem, method, samples, seed, spread)
    db = Store(store, exploration_key(problem, method, samples, seed, spread), targets)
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

    workers = workers or os.cpu_count() or 1
    if not todo:  # resumed with every point stored: no backend to start
        return db
    if scheduler:
        _dask(problem, targets, points, todo, scheduler, workers, finished)
    elif workers <= 1:
        for i in todo:
            finished(i, evaluate(problem, targets, points[i]))
    else:
        _pool(problem, targets, points, todo, workers, finished)
    return db


def _pool(problem, targets, points, todo, workers: int, finished: Callable) -> None:
    """The local process pool: at most 2 x workers chunks in flight, stored as they finish."""
    with ProcessPoolExecutor(workers, initializer=_init_worker,
                             initargs=(problem, targets)) as pool:
        queue, running = _chunks(points, todo, workers), set()
        while queue or running:
            while queue and len(running) < 2 * workers:
                running.add(pool.submit(_task, queue.pop(0)))
            ready, running = wait(running, return_when=FIRST_COMPLETED)
            for future in ready:
                for record in future.result():
                    finished(*record)


WORKER_MODULES = ("optirotor.exploration.run", "optirotor.methods.analysis",
                  "optirotor.optimize.design", "distributed")
"""What a LocalCluster's forkserver imports once, for every worker it starts."""
FORKSERVER = {"distributed.worker.multiprocessing-method": "forkserver"}
"""Dask's setting for worker processes forked from a forkserver (a fresh single-threaded
process, safe to fork, unlike this one with Dask's event loop thread; it stays up, idle, until
this process ends, and serves later LocalClusters of this process)."""


def _dask(problem, targets, points, todo, scheduler: str, workers: int,
          finished: Callable) -> None:
    """Dask distributed: the problem scattered once, one task per chunk of points."""
    try:
        import dask
        from dask.distributed import Client, as_completed
    except ImportError:
        raise OptirotorError("--scheduler needs Dask: pip install 'optirotor[dask]'") from None
    local = scheduler == "local"
    with dask.config.set(_start_method() if local else {}), \
            local_cluster(workers) if local else nullcontext(scheduler) as cluster, \
            Client(cluster) as client:
        shared = client.scatter((problem, targets), broadcast=True)
        size = len(client.nthreads()) or workers  # a remote cluster's own worker count
        futures = [client.submit(_dask_task, shared, chunk, pure=False)
                   for chunk in _chunks(points, todo, size)]
        for future in as_completed(futures):
            for record in future.result():
                finished(*record)


def _start_method() -> dict:
    """:data:`FORKSERVER` where the platform has one and Dask's setting is its default
    ("spawn"); a start method the user configured otherwise is kept."""
    import multiprocessing

    import dask

    configured = dask.config.get("distributed.worker.multiprocessing-method")
    usable = "forkserver" in multiprocessing.get_all_start_methods()
    return FORKSERVER if configured == "spawn" and usable else {}


def local_cluster(workers: int):
    """A LocalCluster of ``workers`` single-threaded processes, no dashboard, its workers
    forked from a forkserver that imported :data:`WORKER_MODULES` when Dask's
    ``distributed.worker.multiprocessing-method`` is "forkserver" (:data:`FORKSERVER`; with
    Dask's default "spawn" each worker imports them itself)."""
    from dask.distributed import LocalCluster
    from distributed.utils import get_mp_context

    context = get_mp_context()  # Dask sets its own forkserver preload list on the first call
    if context.get_start_method() == "forkserver":
        context.set_forkserver_preload(list(WORKER_MODULES))  # no effect once it runs
    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                        dashboard_address=None)


def _dask_task(shared, chunk: list[tuple[int, list[float]]]) -> list[tuple[int, dict]]:
    problem, targets = shared
    return [(i, evaluate(problem, targets, values)) for i, values in chunk]
