"""Design points over the [optimize] variables: grid, Latin hypercube, Sobol, Monte Carlo.

Points are made in the scaled variables z in [0, 1] (log for stiffness-like bounds, as the
optimiser scales them) and mapped to physical values. Monte Carlo scatters each variable
uniformly by +-``spread`` (relative) around the problem file's value. The same method, count
and seed give the same points, to the bit.
"""

from __future__ import annotations

import itertools
import warnings

import numpy as np
from scipy.stats import qmc

from optirotor.optimize.design import Scaling, get_value
from optirotor.spec.errors import ProblemError
from optirotor.spec.problem import Problem

METHODS = ("grid", "lhs", "sobol", "montecarlo")


def variables(problem: Problem) -> tuple[list[str], list[Scaling]]:
    """Targets and scalings of the problem's design variables."""
    if problem.optimize is None or not problem.optimize.variables:
        raise ProblemError("an exploration needs design variables: an [optimize] table with "
                           "[[optimize.variable]] entries", str(problem.source), "optimize")
    return ([v.target for v in problem.optimize.variables],
            [Scaling.of(v) for v in problem.optimize.variables])


def design_points(problem: Problem, method: str, samples: int, seed: int = 1,
                  spread: float = 0.2) -> np.ndarray:
    """(points, variables) physical values.

    Examples
    --------
    >>> import optirotor
    >>> p = optirotor.load_problem("problems/jeffcott_design.toml")
    >>> design_points(p, "grid", 3).ravel().round(3).tolist()
    [0.1, 3.162, 100.0]
    """
    targets, scalings = variables(problem)
    if method not in METHODS:
        raise ProblemError(f"method {method!r}: valid are {', '.join(METHODS)}",
                           str(problem.source))
    if samples < 1:
        raise ProblemError(f"samples must be >= 1, got {samples}", str(problem.source))
    d = len(targets)
    if method == "grid":
        per_axis = max(2, round(samples ** (1.0 / d))) if samples > 1 else 1
        axis = np.linspace(0.0, 1.0, per_axis) if per_axis > 1 else np.array([0.5])
        z = np.array(list(itertools.product(axis, repeat=d)))
    elif method == "lhs":
        z = qmc.LatinHypercube(d=d, seed=seed).random(samples)
    elif method == "sobol":  # balanced for powers of 2; any count is accepted
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            z = qmc.Sobol(d=d, scramble=True, seed=seed).random(samples)
    else:
        start = np.array([get_value(problem, t) for t in targets])
        factors = 1.0 + spread * (2.0 * np.random.default_rng(seed).random((samples, d)) - 1.0)
        return start[None, :] * factors
    return np.array([[s.value(float(v)) for s, v in zip(scalings, row, strict=True)]
                     for row in z])


def grid_size(samples: int, variables_count: int) -> int:
    """How many points ``grid`` makes for ``samples`` (the nearest full grid)."""
    return max(2, round(samples ** (1.0 / variables_count))) ** variables_count \
        if samples > 1 else 1


__all__ = ["METHODS", "design_points", "grid_size", "variables"]
