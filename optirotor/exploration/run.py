"""Evaluate design points with a backend and store each as it finishes.

Backends: ``serial``; the local process pool (default; the problem goes to each worker once,
through the pool's initializer, and each task carries only an index and the values); Dask
distributed (``scheduler`` = "tcp://HOST:PORT", or "local" for a LocalCluster; the problem is
scattered to the workers once). Each point is analysed and checked as `optirotor check`
would; a point that cannot be analysed is stored as failed with its reason.
"""

from __future__ import annotations

import hashlib
import os
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

import numpy as np

from optirotor.exploration.samples import design_points, variables
from optirotor.exploration.store import Store
from optirotor.spec.errors import OptirotorError
from optirotor.spec.problem import Problem

_WORKER: dict = {}


def evaluate(problem: Problem, targets: list[str], values) -> dict:
    """The analysis and checks of one design point, as a store record."""
    from optirotor.methods.analysis import analyze
    from optirotor.optimize.design import with_values

    try:
        result = analyze(with_values(problem, targets, np.asarray(values, dtype=float)))
    except (OptirotorError, np.linalg.LinAlgError, ValueError, ArithmeticError) as exc:
        return {"status": "failed", "reason": f"{type(exc).__name__}: {exc}"}
    margins = [c["value"] for c in result.checks if c["kind"] == "separation_margin"]
    peaks = list(result.bearing_forces["peak_n"].values())
    return {"status": "done", "passed": int(result.passed),
            "min_margin": min(margins) if margins else None,
            "peak_force_n": max(peaks) if peaks else None,
            "critical_speeds_hz": result.critical_speeds_hz, "checks": result.checks}


def _init_worker(problem: Problem, targets: list[str]) -> None:
    _WORKER.update(problem=problem, targets=targets)


def _task(index: int, values) -> tuple[int, dict]:
    return index, evaluate(_WORKER["problem"], _WORKER["targets"], values)


def _key(problem: Problem, method: str, samples: int, seed: int, spread: float) -> dict:
    source = problem.source.read_bytes() if problem.source else repr(problem).encode()
    return {"problem": hashlib.sha256(source).hexdigest()[:16], "method": method,
            "samples": samples, "seed": seed, "spread": spread}


def explore(problem: Problem, method: str = "lhs", samples: int = 16, seed: int = 1,
            store: str = "exploration.sqlite", workers: int | None = None,
            scheduler: str | None = None, spread: float = 0.2,
            progress: Callable | None = None) -> Store:
    """Evaluate every point not yet in ``store``; returns the store (open).

    ``workers``: local pool size (default all cores; 1 = serial, in this process).
    ``progress(done, total, rate)`` is called as points finish.
    """
    targets, _ = variables(problem)
    points = design_points(problem, method, samples, seed, spread)
    db = Store(store, _key(problem, method, samples, seed, spread), targets)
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

    if scheduler:
        _dask(problem, targets, points, todo, scheduler, finished)
    elif (workers or os.cpu_count() or 1) <= 1:
        for i in todo:
            finished(i, evaluate(problem, targets, points[i]))
    else:
        _pool(problem, targets, points, todo, workers or os.cpu_count(), finished)
    return db


def _pool(problem, targets, points, todo, workers: int, finished: Callable) -> None:
    """The local process pool: at most 2 x workers tasks in flight, stored as they finish."""
    with ProcessPoolExecutor(workers, initializer=_init_worker,
                             initargs=(problem, targets)) as pool:
        queue, running = list(todo), set()
        while queue or running:
            while queue and len(running) < 2 * workers:
                i = queue.pop(0)
                running.add(pool.submit(_task, i, points[i].tolist()))
            ready, running = wait(running, return_when=FIRST_COMPLETED)
            for future in ready:
                finished(*future.result())


def _dask(problem, targets, points, todo, scheduler: str, finished: Callable) -> None:
    """Dask distributed: the problem scattered once, one task per point."""
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise OptirotorError("--scheduler needs Dask: pip install 'optirotor[dask]'") from None
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True) \
        if scheduler == "local" else None
    with Client(cluster if cluster is not None else scheduler) as client:
        shared = client.scatter((problem, targets), broadcast=True)
        futures = [client.submit(_dask_task, shared, i, points[i].tolist(), pure=False)
                   for i in todo]
        for future in as_completed(futures):
            finished(*future.result())
    if cluster is not None:
        cluster.close()


def _dask_task(shared, index: int, values) -> tuple[int, dict]:
    problem, targets = shared
    return index, evaluate(problem, targets, values)
