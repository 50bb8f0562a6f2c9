"""Multi-start Ipopt searches, each design verified by the analysis' checks.

The NLP sees undamped forward criticals (smooth, exact derivatives); the verification is
:func:`optirotor.analyze` of the design with ``scope="checks"``: the result's damped
criticals on the analysis grid, every declared check, bit for bit as the full analysis has
them (without its maps and Campbell diagram); the reported design gets one full analysis.
Damping moves a critical by O(zeta^2), so a design that sits on a margin in the NLP can miss
it by a hair in the verification: then that row's margin is tightened by the shortfall and
the search resumed from the design. An ``"api684"`` band starts from the rule's largest
margins and takes the required ones from the verified design's amplification factors in the
next round (at most :data:`TIGHTENING_ROUNDS` more rounds). Every row aims at its margin plus
the statement's reserve, and a design is verified only when each separation check passes by
that reserve too. A design on realised supports is then verified on the measured tables
themselves, and the search corrected by them where they disagree
(:mod:`optirotor.optimize.measured`): that verdict is the design's. A design that fails
verification is never reported as feasible.
"""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np

from optirotor.methods.analysis import analyze
from optirotor.methods.checks import FLOORS
from optirotor.methods.memory import check_memory
from optirotor.optimize.budget import Budget, NothingFinished, check_limits, spent
from optirotor.optimize.design import get_value, with_values
from optirotor.optimize.ipopt import solve
from optirotor.optimize.measured import verified_on_tables, within_reserve
from optirotor.optimize.solution import Solution
from optirotor.optimize.splits import initial_margins, split, split_candidates
from optirotor.optimize.statement import Statement, start_point, transcribe
from optirotor.spec.errors import NumericalError
from optirotor.spec.problem import Problem
from optirotor.spec.supports import on_tables
from optirotor.workers import die_with_parent, stop_pool

TIGHTENING_ROUNDS = 5
TIGHTENING_SLACK = 1e-6
"""Added to each shortfall when a margin is tightened."""
ROW_MATCH = 0.05
"""A damped critical within this fraction of an NLP critical is taken to be the same one."""
SWITCH_AFTER = 2
"""Unverified rounds on undamped criticals after which the NLP switches to the damped ones
(tightening chases a damping shift that moves with the design, e.g. a damper variable)."""
TIGHTENING_LIMIT = 0.01
"""Largest shortfall (a margin fraction) that tightening may absorb."""


def _verify(statement: Statement, solution: Solution) -> tuple[Problem, object, bool]:
    """The design, its checks-only analysis, and whether it vouches for it: every check
    passed and as many (damped) criticals in the range as the NLP's undamped model has
    (a critical the analysis could not classify must not pass unnoticed)."""
    z = solution.x[:len(statement.targets)]
    design = with_values(statement.problem, statement.targets, statement.values(z))
    result = analyze(design, scope="checks")
    lo, hi = statement.problem.analysis.speed_range_hz
    speeds, _ = statement.criticals(z)
    counted = int(np.sum((speeds >= lo) & (speeds <= hi)))
    return design, result, bool(result.passed) and counted == len(result.critical_speeds_hz) \
        and not within_reserve(result, statement.reserve)


def _row_checks(statement: Statement, z: np.ndarray, splits: list[int], result
                ) -> list[tuple[dict | None, dict | None]]:
    """For each band, the analysis' separation checks of the criticals its two constraint
    rows act on (the damped critical nearest the NLP's W_n and W_(n+1)), or None."""
    speeds, _ = statement.criticals(z)
    criticals = np.array(result.critical_speeds_hz)
    rows = []
    for (name, *_), n in zip(statement.bands, splits, strict=True):
        checks = {}
        for c in result.checks:
            if c["kind"] == "separation_margin" and c["name"].startswith(f"{name}: "):
                checks.setdefault(c["critical_hz"], c)
        pair = []
        for k in (n - 1, n):
            if not 0 <= k < len(speeds) or not len(criticals):
                pair.append(None)
                continue
            nearest = float(criticals[np.argmin(np.abs(criticals - speeds[k]))])
            if abs(nearest - speeds[k]) > ROW_MATCH * speeds[k]:  # not in the analysis
                pair.append(None)
                continue
            key = min(checks, key=lambda s: abs(s - nearest), default=None)
            pair.append(checks.get(key))
        rows.append(tuple(pair))
    return rows


def _next_margins(statement: Statement, z: np.ndarray, splits: list[int], result,
                  margins: list[tuple[float, float]], extra: list[list[float]],
                  tighten: bool = True) -> tuple[list[tuple[float, float]], bool]:
    """Margins for the next round, and whether a further round is worth it.

    api684 bands take the required margins of their two criticals from the analysis (AF by
    half power); a row whose critical misses its required margin by at most
    :data:`TIGHTENING_LIMIT` (what damping does to an undamped design) is tightened by the
    miss (only when the NLP met its margins to within the slack: ``tighten``). A larger
    miss is left alone: the analysis sees something the NLP model does not. A check misses
    when it falls short of its required margin plus the reserve.
    """
    reserve = statement.reserve
    new, again = [], False
    for b, ((*_, margin), checks) in enumerate(zip(statement.bands,
                                                   _row_checks(statement, z, splits, result),
                                                   strict=True)):
        pair = []
        for r, check in enumerate(checks):
            base = margins[b][r] - extra[b][r]
            if check is not None and margin == "api684":
                base = check["required"] + reserve
            short = check["required"] + reserve - check["value"] \
                if check is not None and not check.get("critically_damped") else 0.0
            if tighten and 0 < short <= TIGHTENING_LIMIT:
                extra[b][r] += short + TIGHTENING_SLACK
            value = base + extra[b][r]
            again |= abs(value - margins[b][r]) > 1e-9
            pair.append(value)
        new.append(tuple(pair))
    return new, again


def _misses_beyond_tightening(statement: Statement, result) -> bool:
    """True when a separation check misses its margin (plus the reserve) by more than
    tightening absorbs."""
    names = tuple(f"{name}: " for name, *_ in statement.bands)
    return any(c["kind"] == "separation_margin" and not c.get("critically_damped")
               and c["required"] + statement.reserve - c["value"] > TIGHTENING_LIMIT
               and c["name"].startswith(names) for c in result.checks)


def search(statement: Statement, start: np.ndarray, report: Callable | None = None,
           splits: list[int] | None = None) -> dict:
    """One verified search from ``start`` (z) with the band ``splits`` (default: where the
    start's criticals sit): solve, verify, update the margins (api684, tightening), until
    verified or nothing changes (at most TIGHTENING_ROUNDS + 1 solves); on realised
    supports then verified on the tables, and corrected by them
    (:func:`~optirotor.optimize.measured.verified_on_tables`). ``verified``: the verdict on
    the tables (the model's own where no support is realised), with the reserve."""
    statement.reset()
    try:
        return verified_on_tables(statement, _search(statement, start, report, splits), report)
    finally:
        statement.warm_start_from(None)  # a later solve (another search) starts cold


def _search(statement: Statement, start: np.ndarray, report: Callable | None,
            splits: list[int] | None) -> dict:
    splits = split(statement, start) if splits is None else splits
    margins = initial_margins(statement)
    extra = [[0.0, 0.0] for _ in statement.bands]
    history: list[dict] = []
    iterations, x = 0, start
    kept = None  # the last verified round
    rounds = 0
    for _ in range(TIGHTENING_ROUNDS + 1):
        solution = solve(statement, x[:len(statement.targets)], splits, margins, report)
        history += solution.history
        iterations += solution.iterations
        design, result, verified = _verify(statement, solution)
        violation = float(np.max(solution.constraints, initial=-1.0))
        nlp_feasible = violation <= 1e-8
        if verified:
            kept = (solution, design, result, nlp_feasible, margins)
        if spent(statement):  # a limit or Ctrl-C: this solve's design is the search's last
            break
        # api684 margins follow the verified design's AF (a design with a lower AF may
        # need less margin, so a verified design can still improve); tightening absorbs
        # damping's hair-breadth misses. It needs the NLP to have met its margins, to less
        # than the slack it adds: the damped NLP's rows carry ~1e-8 of eigenvalue noise
        # (state-space roots; measured on jeffcott_design with a damper variable), so its
        # solves can end Solved_To_Acceptable_Level a few 1e-8 outside
        margins, again = _next_margins(statement, solution.x[:len(statement.targets)], splits,
                                       result, margins, extra,
                                       tighten=violation <= TIGHTENING_SLACK and not verified)
        rounds += 1
        if not verified and nlp_feasible and not statement.damped and \
                (_misses_beyond_tightening(statement, result) or rounds >= SWITCH_AFTER):
            statement.switch_to_damped()  # exact from here on
            again = True
            extra = [[0.0, 0.0] for _ in statement.bands]
            margins = initial_margins(statement)
        if not again:
            break
        # the re-solve starts from this one's point and multipliers (when it has the same
        # rows: not after the switch to the damped criticals; and only from a solve that
        # succeeded)
        x = solution.x
        statement.warm_start_from(solution if solution.status == "Solve_Succeeded" else None)
    if kept is not None:
        solution, design, result, nlp_feasible, margins = kept
    verified = kept is not None
    values = statement.values(solution.x[:len(statement.targets)])
    return {"start": statement.values(start).tolist(), "splits": splits,
            "ipopt_status": solution.status, "iterations": iterations,
            "hessian": solution.hessian,
            "objective": solution.objective, "values": values.tolist(),
            "nlp_feasible": nlp_feasible, "verified": verified,
            "margins": [list(m) for m in margins],
            "constraints": solution.constraints.tolist(), "damped_criticals": statement.damped,
            "design": design, "result": result,
            "history": history, "solution": solution}


def optimize(problem: Problem, starts: int = 1, seed: int = 1,
             report: Callable | None = None, objective: Callable | None = None,
             workers: int = 1, max_iterations: int | None = None,
             time_limit_s: float | None = None) -> dict:
    """Every start's verified search, the best verified design, the distinct local optima.

    The best design's ``result`` is its full analysis (the searches keep checks-only ones).

    The first start is the problem file's own design; the others are drawn uniformly in
    the scaled variables with ``numpy.random.default_rng(seed)`` (reproducible). From each
    start every split of the criticals in a band's margin zone is searched
    (:func:`~optirotor.optimize.splits.split_candidates`). ``objective``: a user-written
    objective (:mod:`optirotor.optimize.custom`) in place of the file's. ``workers`` > 1
    runs the searches in that many processes (each transcribes the problem once; the runs,
    their order and the evaluation count are those of the serial searches, since every
    search starts from a reset statement); ``report`` then gets one entry per finished
    search instead of Ipopt's iterations. A user-written objective must then be picklable
    where processes are not forked.

    ``max_iterations`` (Ipopt iterations over every search; with ``workers`` > 1, of each
    worker process) and ``time_limit_s`` (wall time from the start of the searches) bound
    the work (:mod:`optirotor.optimize.budget`): the solve running when one is reached
    stops, its design is verified, no other search starts (the first search, of each worker
    process, always does: at least one Ipopt iteration), and the result is the best of the
    searches so far with ``stopped`` saying why; Ctrl-C (KeyboardInterrupt) does the same, the
    interrupted search left out. Stopped before any search finished, it raises
    :class:`~optirotor.optimize.budget.NothingFinished` (Ctrl-C: KeyboardInterrupt).
    ``stopped`` is None when the work ran to its end. A problem whose dense routes would
    need more memory than the machine has is refused before the transcription
    (:func:`~optirotor.methods.memory.check_memory`, a ProblemError).
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    check_limits(max_iterations, time_limit_s)
    check_memory(problem)  # before the transcription builds anything
    statement = transcribe(problem, objective)
    rng = np.random.default_rng(seed)
    points = [start_point(statement)] + [rng.uniform(0.0, 1.0, len(statement.targets))
                                         for _ in range(starts - 1)]
    plan = [(point, splits) for point in points
            for splits in split_candidates(statement, point)]
    if max_iterations is not None or time_limit_s is not None:
        statement.limit(Budget(max_iterations, time_limit_s))
    if workers > 1 and len(plan) > 1:
        runs, stopped = _in_processes(problem, objective, plan, workers, report,
                                      statement.budget)
        statement.count_evaluations(sum(r["evaluations"] for r in runs))
    else:
        runs, stopped = _in_turn(statement, plan, report)
    if not runs:
        if stopped == INTERRUPTED:
            raise KeyboardInterrupt
        raise NothingFinished(f"{stopped} before any search finished: no design to report")
    best = best_run(runs)
    # the reported design: one full analysis, on the tables where supports are realised
    # (the verdict's model; the search's own checks-only analysis is kept beside it)
    best["realised_result"] = best["result"]
    best["result"] = analyze(on_tables(best["design"]))
    before = analyze(problem)
    return {"statement": statement, "runs": runs, "best": best, "stopped": stopped,
            "planned": len(plan), "feasible": any(r["verified"] for r in runs),
            "local_optima": distinct_optima(runs), "before": before,
            "before_values": [get_value(problem, t) for t in statement.targets]}


INTERRUPTED = "interrupted (Ctrl-C)"


def _in_turn(statement: Statement, plan: list, report: Callable | None
             ) -> tuple[list[dict], str | None]:
    """The plan's searches one after the other, until the budget is spent (the search that
    reached it kept; the first always starts, so that there is a design) or Ctrl-C (the
    interrupted one left out): the runs and why they stopped (None: the whole plan ran)."""
    runs: list[dict] = []
    for i, (point, splits) in enumerate(plan):
        if runs and spent(statement):
            return runs, statement.budget.reason
        if report:
            report({"start": i + 1, "of": len(plan), "splits": splits})
        try:
            runs.append(_counted_search(statement, point, report, splits))
        except KeyboardInterrupt:
            return runs, INTERRUPTED
    return runs, statement.budget.reason if spent(statement) else None


def _counted_search(statement: Statement, start: np.ndarray, report: Callable | None,
                    splits: list[int]) -> dict:
    """:func:`search`, with the model evaluations it made (``evaluations``)."""
    before = statement.evaluations
    run = search(statement, start, report, splits)
    run["evaluations"] = statement.evaluations - before
    return run


_WORKER: dict = {}
"""A search worker process's statement (:func:`_init_worker`)."""


def _init_worker(problem: Problem, objective: Callable | None, parent_pid: int,
                 budget: Budget | None) -> None:
    die_with_parent(parent_pid)  # a killed `optimize` leaves no search running
    _WORKER["statement"] = transcribe(problem, objective)
    _WORKER["statement"].limit(budget)  # the parent's deadline; its own iterations


def _search_task(start: np.ndarray, splits: list[int]) -> tuple[dict | None, str | None]:
    """A worker's search, or None when its budget is spent before it starts (each worker's
    first search always starts); and the budget's reason once spent."""
    statement = _WORKER["statement"]
    if _WORKER.get("searched") and spent(statement):
        return None, statement.budget.reason
    _WORKER["searched"] = True
    run = _counted_search(statement, start, None, splits)
    return run, statement.budget.reason if spent(statement) else None


def _in_processes(problem: Problem, objective: Callable | None, plan: list, workers: int,
                  report: Callable | None, budget: Budget | None
                  ) -> tuple[list[dict], str | None]:
    """The plan's searches in a pool of ``workers`` processes, in the plan's order, and why
    they stopped early (None: they did not). An error in a search stops the pool at once,
    its queued searches cancelled, instead of after the whole plan; a worker process that
    dies raises NumericalError. Ctrl-C stops it too, keeping the searches that finished;
    a spent budget (each worker's) skips the searches not started."""
    import multiprocessing
    import pickle
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    if objective is not None and multiprocessing.get_start_method() != "fork":
        try:
            pickle.dumps(objective)
        except (pickle.PicklingError, AttributeError, TypeError) as exc:
            raise TypeError(f"a user-written objective goes to the worker processes, which "
                            f"are not forked here, so it must be picklable (a module-level "
                            f"function): {exc}; or search with workers=1") from None
    pool = ProcessPoolExecutor(min(workers, len(plan)), initializer=_init_worker,
                               initargs=(problem, objective, os.getpid(), budget))
    runs: list = [None] * len(plan)
    stopped = None
    try:
        futures = {pool.submit(_search_task, point, splits): i
                   for i, (point, splits) in enumerate(plan)}
        for done, future in enumerate(as_completed(futures), 1):
            i = futures[future]
            runs[i], reason = future.result()
            stopped = stopped or reason
            if report and runs[i] is not None:
                report({"finished": i + 1, "done": done, "of": len(plan),
                        "splits": plan[i][1], "ipopt_status": runs[i]["ipopt_status"],
                        "objective": runs[i]["objective"], "verified": runs[i]["verified"]})
    except BrokenProcessPool:
        stop_pool(pool)
        raise NumericalError("a search's worker process died (a crash in a native library, "
                             "or killed): search with workers=1 to see which start") from None
    except KeyboardInterrupt:
        stop_pool(pool)
        return [r for r in runs if r is not None], INTERRUPTED
    except BaseException:
        stop_pool(pool)
        raise
    pool.shutdown()
    return [r for r in runs if r is not None], stopped


def best_run(runs: list[dict]) -> dict:
    """The verified search with the lowest objective; without one, the search whose design
    falls shortest of its checks on the tables (:func:`_violation`)."""
    verified = [r for r in runs if r["verified"]]
    return min(verified, key=lambda r: r["objective"]) if verified else \
        min(runs, key=lambda r: _violation(r["data_result"]))


OPTIMUM_OBJECTIVE_RTOL = 1e-6
OPTIMUM_VALUES_RTOL = 1e-3
"""Two verified designs are one local optimum when their objectives agree to
OPTIMUM_OBJECTIVE_RTOL (of the larger of |objective| and 1) and every variable to
OPTIMUM_VALUES_RTOL."""


def same_optimum(a: dict, b: dict) -> bool:
    """Whether two searches' designs (``objective``, ``values``) are one local optimum."""
    return bool(abs(a["objective"] - b["objective"])
                <= OPTIMUM_OBJECTIVE_RTOL * max(abs(b["objective"]), 1)
                and np.allclose(a["values"], b["values"], rtol=OPTIMUM_VALUES_RTOL))


def distinct_optima(runs: list[dict]) -> list[dict]:
    """The verified searches' distinct local optima, lowest objective first (each the
    lowest search that reached it)."""
    optima: list[dict] = []
    for r in sorted((r for r in runs if r["verified"]), key=lambda r: r["objective"]):
        if not any(same_optimum(r, o) for o in optima):
            optima.append(r)
    return optima


def _violation(result) -> float:
    """Total relative shortfall of the failed checks of an analysis result (a floor's
    value below its requirement, a cap's above it: :data:`~optirotor.methods.checks.
    FLOORS`; a failed Level I row whose ratio passes fails on its log dec: counted 0)."""
    return sum(max(c["required"] - c["value"], 0.0) / max(abs(c["required"]), 1.0)
               if c["kind"] in FLOORS else
               max(c["value"] - c["required"], 0.0) / max(c["required"], 1.0)
               for c in result.checks if not c["passed"] and c["value"] is not None)
