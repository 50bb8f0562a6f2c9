"""Ipopt runs of the design NLP: its options, the solvers built once per constraint
structure and kept on the statement, and one solve (warm-started where it can be)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import casadi
import numpy as np

from optirotor.optimize.callbacks import (
    Progress,
    VectorCallback,
    constraint_callback,
    lagrangian_hessian,
)
from optirotor.optimize.guard import raise_callback_errors
from optirotor.optimize.objective import objective
from optirotor.optimize.rows import constraint_rows, row_count
from optirotor.optimize.solution import Solution
from optirotor.optimize.statement import Statement

IPOPT_OPTIONS = {
    # mu_strategy "adaptive" (Ipopt's default with a limited-memory Hessian; set for the
    # exact one too): "monotone" took 16-50 iterations, more on jeffcott and multi_support
    # (measured with the limited-memory Hessian).
    "ipopt.mu_strategy": "adaptive",
    "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
    # a callback's error is raised by the solve itself (guard.guarded), not printed by CasADi
    "show_eval_warnings": False,
    # the verification needs the constraints to 1e-10 (FORCE_BACKOFF, LOG_DEC_BACKOFF,
    # the driver's 1e-8 feasibility test) and the optimum to 1e-6 (benchmark, tests)
    "ipopt.tol": 1e-10, "ipopt.constr_viol_tol": 1e-10,
}
"""Ipopt's options for every design solve (the Hessian's, max_iter and the callback are
added per solve)."""
LIMITED_MEMORY_OPTIONS = {
    "ipopt.hessian_approximation": "limited-memory",
    # B0 = 0.01 I for the L-BFGS start and after every reset. Along the flat valley of the
    # two-disk bearing stiffnesses s'y < 0 (the Lagrangian is concave there), BFGS skips its
    # updates and resets to B0 every 2 skips: with the default B0 = I the iterates crept in
    # steps of ~0.01 in z. Measured (benchmarks/bench_optimize.py cases, evaluations of the
    # NLP alone, default -> 0.01): jeffcott 25 -> 25, two_disk 33 -> 17, two_disk_valley
    # 59 -> 19, multi_support 29 -> 27; 1e-3 measured the same within 1-4, 0.03-0.3 gave
    # multi_support 36-41. z in [0, 1] bounds the long first step.
    "ipopt.limited_memory_init_val": 0.01,
    # 20 pairs instead of 6: multi_support (25 variables) 30 -> 27 evaluations at B0 =
    # 0.01 I; the 1-4 variable cases unchanged.
    "ipopt.limited_memory_max_history": 20,
    # the L-BFGS pairs as extra rows of one factorised system instead of Sherman-Morrison
    # corrections (2 x 20 extra solves per iteration): the same iterates and evaluations on
    # every benchmark case, multi_support's NLP 0.23 -> 0.20 s (Ipopt's own time ~60 -> ~30 ms)
    "ipopt.limited_memory_aug_solver": "extended",
}
"""Ipopt's Hessian where the exact one is not implemented
(:meth:`~optirotor.optimize.statement.Statement.exact_hessian`): limited-memory BFGS."""
WARM_START_OPTIONS = {
    "ipopt.warm_start_init_point": "yes",
    # the previous optimum sits on its active bounds and rows: pushing it (and the
    # multipliers) 1e-3 into the interior, Ipopt's default, undoes most of the warm start
    "ipopt.warm_start_bound_push": 1e-9, "ipopt.warm_start_bound_frac": 1e-9,
    "ipopt.warm_start_slack_bound_push": 1e-9, "ipopt.warm_start_slack_bound_frac": 1e-9,
    # the multipliers 1e-6 off zero: at 1e-9 a re-solve whose margin moved by 1e-10 (an
    # api684 round near its fixed point) ended in Infeasible_Problem_Detected
    "ipopt.warm_start_mult_bound_push": 1e-6,
    # no mu_init: Ipopt reads it only with mu_strategy "monotone" (here "adaptive": mu_init
    # 1e-4, 1e-5, 1e-6, 1e-8 gave the same iterates, bit for bit)
}
"""Added to IPOPT_OPTIONS when a solve starts from the previous one's point and
multipliers (:attr:`~optirotor.optimize.statement.Statement.warm_start`)."""


def _extra_start(statement: Statement, start: np.ndarray) -> float:
    """Start of the extra variable: margin 0, or the largest force / cap at the start."""
    if statement.objective != "min_peak_force":
        return 0.0
    return max(float(np.max(a, initial=0.0)) / cap for (_, _, cap), (a, _) in
               zip(statement.forces, statement.force_amplitudes(start), strict=True))


def solve(statement: Statement, start: np.ndarray, splits: list[int],
          margins: list[tuple[float, float]], report: Callable | None = None,
          max_iterations: int = 200) -> Solution:
    """One Ipopt run from ``start`` (z) with the band splits and margins fixed; warm-started
    from :attr:`~optirotor.optimize.statement.Statement.warm_start` when its rows are these,
    and run again cold when that does not end in Solve_Succeeded (the iterations and history
    of both are kept)."""
    statement.recount_criticals()  # its first evaluation proves its criticals complete
    if statement.min_log_dec is not None:  # the modes in range at the start: fixed rows
        statement.fix_stability_rows(start)
    rows = constraint_rows(statement, splits, row_count(statement, splits))
    warm = statement.warm_start
    run = (statement, start, splits, margins, rows)
    if warm is None or warm.multipliers is None or warm.rows != rows:
        return _ipopt(*run, None, report, max_iterations)
    first = _ipopt(*run, warm, report, max_iterations)
    if first.status == "Solve_Succeeded":
        return first
    cold = _ipopt(*run, None, report, max_iterations)
    return dataclasses.replace(cold, iterations=first.iterations + cold.iterations,
                               history=first.history + cold.history)


@dataclass
class _Solver:
    """An Ipopt solver built for one constraint structure, with the callbacks it calls."""

    function: casadi.Function
    g: VectorCallback
    progress: Progress
    exact: bool
    """Whether it has the exact Hessian of the Lagrangian (else a limited-memory one)."""
    keep: list
    """Callbacks CasADi needs alive as long as the solver (row Hessian, user objective)."""


def _solver(statement: Statement, splits: list[int], margins: list[tuple[float, float]],
            rows: tuple, warm: bool, max_iterations: int) -> _Solver:
    """The Ipopt solver of these rows (:func:`constraint_rows`), cold or warm-started, built
    once per statement and kept (:attr:`~optirotor.optimize.statement.Statement.solvers`:
    the searches of a multi-start, a search's rounds and ``explore --optimize`` reuse it;
    building one costs ~3-7 ms of CasADi and Ipopt set-up on the 25-variable benchmark). Its
    rows get ``margins``. A copy of a statement (dataclasses.replace) builds its own: the
    solver's callbacks are bound to the statement that built it."""
    exact = statement.exact_hessian()
    key = (rows, warm, max_iterations, exact, statement.objective, id(statement.custom))
    built = statement.solvers.get(key)
    if built is None or built.g.owner is not statement:
        size = len(statement.targets) + statement.margin_variable
        g = constraint_callback(statement, splits, margins, size)
        kept = len(statement.callbacks)
        x = casadi.MX.sym("x", size)
        progress = Progress(size, g.count, statement)
        try:
            f = objective(statement)(x)
        finally:  # a user objective's callbacks live with the solver (or go with its error)
            keep = statement.callbacks[kept:]
            del statement.callbacks[kept:]
        hessian = LIMITED_MEMORY_OPTIONS
        if exact:
            function, row_hessians = lagrangian_hessian(statement, splits, x, f, g.count)
            hessian = {"hess_lag": function}
            keep.append(row_hessians)
        solver = casadi.nlpsol("design", "ipopt", {"x": x, "f": f, "g": g(x)},
                               {**IPOPT_OPTIONS, **hessian,
                                **(WARM_START_OPTIONS if warm else {}),
                                "ipopt.max_iter": max_iterations,
                                "iteration_callback": progress})
        built = statement.solvers[key] = _Solver(solver, g, progress, exact, keep)
    built.g.margins, built.g._last = margins, None  # its last point had other margins
    return built


def _ipopt(statement: Statement, start: np.ndarray, splits: list[int],
           margins: list[tuple[float, float]], rows: tuple, warm: Solution | None,
           report: Callable | None, max_iterations: int) -> Solution:
    """One Ipopt run on the rows with these splits and margins: cold, or from ``warm``'s
    extra variable and multipliers. An error raised by the model (or by ``report``) inside a
    callback that ends the run is raised here, as itself
    (:func:`~optirotor.optimize.guard.guarded`)."""
    nz = len(statement.targets)
    extra = warm.x[nz:] if warm else [_extra_start(statement, start)]
    x0 = np.r_[start, extra if statement.margin_variable else []]
    low, high = (-1.0, 1.0) if statement.objective == "max_margin" else (0.0, 1e6)
    lbx = np.r_[np.zeros(nz), [low] if statement.margin_variable else []]
    ubx = np.r_[np.ones(nz), [high] if statement.margin_variable else []]
    multipliers = {"lam_x0": warm.multipliers[0], "lam_g0": warm.multipliers[1]} if warm \
        else {}
    built = _solver(statement, splits, margins, rows, warm is not None, max_iterations)
    built.progress.history, built.progress.report = [], report
    statement.collect_callback_errors()
    try:
        out = built.function(x0=x0, lbx=lbx, ubx=ubx, ubg=0.0, **multipliers)
        stats = built.function.stats()
        raise_callback_errors(statement, stats["return_status"])
    finally:
        statement.drop_callback_errors()
        built.progress.report = None
    return Solution(np.array(out["x"]).ravel(), stats["return_status"], stats["iter_count"],
                    float(out["f"]), np.array(out["g"]).ravel(), built.progress.history, splits,
                    (np.array(out["lam_x"]).ravel(), np.array(out["lam_g"]).ravel()), rows,
                    "exact" if built.exact else "limited-memory")
