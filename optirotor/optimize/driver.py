"""Multi-start Ipopt searches, each design verified by the full analysis.

The NLP sees undamped forward criticals (smooth, exact derivatives); the verification is
:func:`optirotor.analyze` of the design: the CONTRACT's damped criticals on the analysis
grid, every declared check. Damping moves a critical by O(zeta^2), so a design that sits on
a margin in the NLP can miss it by a hair in the verification: then that band's margin is
tightened by the shortfall and the search resumed from the design (at most
:data:`TIGHTENING_ROUNDS` times). A design that fails verification is never reported as
feasible.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from optirotor.methods.analysis import analyze
from optirotor.optimize.design import get_value, with_values
from optirotor.optimize.nlp import Solution, Statement, solve, split, start_point, transcribe
from optirotor.spec.problem import Problem

TIGHTENING_ROUNDS = 3
TIGHTENING_SLACK = 1e-9
"""Added to each shortfall when a margin is tightened."""


def _verify(statement: Statement, solution: Solution) -> tuple[Problem, object, bool]:
    """The design, its analysis, and whether the analysis vouches for it: every check
    passed and as many (damped) criticals in the range as the NLP's undamped model has
    (a critical the analysis could not classify must not pass unnoticed)."""
    z = solution.x[:len(statement.targets)]
    design = with_values(statement.problem, statement.targets, statement.values(z))
    result = analyze(design)
    lo, hi = statement.problem.analysis.speed_range_hz
    speeds, _ = statement.criticals(z)
    counted = int(np.sum((speeds >= lo) & (speeds <= hi)))
    return design, result, bool(result.passed) and counted == len(result.critical_speeds_hz)


def _shortfalls(statement: Statement, result) -> list[float]:
    """Per band, the largest (required - value) of its failed separation checks."""
    out = []
    for name, *_ in statement.bands:
        worst = [c["required"] - c["value"] for c in result.checks
                 if c["kind"] == "separation_margin" and not c["passed"]
                 and c["name"].startswith(f"{name}: ")]
        out.append(max(worst, default=0.0))
    return out


def search(statement: Statement, start: np.ndarray, report: Callable | None = None) -> dict:
    """One verified search from ``start`` (z)."""
    splits = split(statement, start)
    extra = [0.0] * len(statement.bands)
    history: list[dict] = []
    iterations, x = 0, start
    for _ in range(TIGHTENING_ROUNDS + 1):
        solution = solve(statement, x[:len(statement.targets)], splits, extra, report)
        history += solution.history
        iterations += solution.iterations
        design, result, verified = _verify(statement, solution)
        short = _shortfalls(statement, result)
        nlp_feasible = float(np.max(solution.constraints, initial=-1.0)) <= 1e-8
        if verified or not nlp_feasible or not any(s > 0 for s in short):
            break
        extra = [e + s + TIGHTENING_SLACK if s > 0 else e for e, s in zip(extra, short,
                                                                          strict=True)]
        x = solution.x
    values = statement.values(solution.x[:len(statement.targets)])
    return {"start": statement.values(start).tolist(), "splits": splits,
            "ipopt_status": solution.status, "iterations": iterations,
            "objective": solution.objective, "values": values.tolist(),
            "nlp_feasible": nlp_feasible, "verified": verified,
            "tightening": extra, "design": design, "result": result, "history": history}


def optimize(problem: Problem, starts: int = 1, seed: int = 1,
             report: Callable | None = None) -> dict:
    """Every start's verified search, the best verified design, the distinct local optima.

    The first start is the problem file's own design; the others are drawn uniformly in
    the scaled variables with ``numpy.random.default_rng(seed)`` (reproducible).
    """
    statement = transcribe(problem)
    rng = np.random.default_rng(seed)
    points = [start_point(statement)] + [rng.uniform(0.0, 1.0, len(statement.targets))
                                         for _ in range(starts - 1)]
    runs = []
    for i, point in enumerate(points):
        if report:
            report({"start": i + 1, "of": len(points)})
        runs.append(search(statement, point, report))
    verified = [r for r in runs if r["verified"]]
    best = min(verified, key=lambda r: r["objective"]) if verified else \
        min(runs, key=lambda r: _violation(r["result"]))
    optima = []
    for r in sorted(verified, key=lambda r: r["objective"]):
        if not any(abs(r["objective"] - o["objective"]) <= 1e-6 * max(abs(o["objective"]), 1)
                   and np.allclose(r["values"], o["values"], rtol=1e-3) for o in optima):
            optima.append(r)
    before = analyze(problem)
    return {"statement": statement, "runs": runs, "best": best, "feasible": bool(verified),
            "local_optima": optima, "before": before,
            "before_values": [get_value(problem, t) for t in statement.targets]}


def _violation(result) -> float:
    """Total relative shortfall of the failed checks of an analysis result."""
    return sum(max(c["required"] - c["value"], 0.0) / max(abs(c["required"]), 1.0)
               if c["kind"] == "separation_margin" else
               max(c["value"] - c["required"], 0.0) / max(c["required"], 1.0)
               for c in result.checks if not c["passed"])
