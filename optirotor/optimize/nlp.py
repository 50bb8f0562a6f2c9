"""The design problem as an NLP for Ipopt (through CasADi), with exact first derivatives.

Variables: z in [0, 1] per design variable (:class:`~optirotor.optimize.design.Scaling`),
plus the margin t for ``max_margin``. Constraints, for every operating band with lower
edge a and upper edge b and margin t, on the ascending undamped forward criticals W_k:

    W_n / a - 1 + t <= 0      (the n-th critical stays below the band)
    1 + t - W_(n+1) / b <= 0  (the next one stays above it)

n (how many criticals lie below the band) is fixed per search: constraints on sorted
criticals with a fixed split cannot let two "modes" merge while one sits in the band
(DESIGN.md pitfall 1 came from eigenpairs as free NLP variables); a different split is a
different local optimum, reached from another start. The critical speeds and their
derivatives come from one dense eigen-solve per evaluation
(:func:`~optirotor.optimize.sensitivity.forward_criticals`), wrapped as a CasADi Callback
with its exact Jacobian; Ipopt uses a limited-memory Hessian.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import casadi
import numpy as np

from optirotor.optimize.design import AffineModel, Scaling, affine_model, get_value
from optirotor.optimize.sensitivity import forward_criticals
from optirotor.spec.errors import ProblemError
from optirotor.spec.problem import Problem

OBJECTIVES = ("min_support_mass", "max_margin")
"""Objectives the NLP transcribes (``min_peak_force`` needs the force constraints)."""


@dataclass
class Statement:
    """A problem's ``[optimize]`` table, transcribed."""

    problem: Problem
    targets: list[str]
    scalings: list[Scaling]
    model: AffineModel
    bands: list[tuple[str, float, float, float]]
    """(name, min_hz, max_hz, margin) of every operating band."""
    objective: str
    evaluations: int = 0
    """Model evaluations (dense eigen-solves) so far."""
    cache: dict = field(default_factory=dict)

    @property
    def margin_variable(self) -> bool:
        return self.objective == "max_margin"

    def values(self, z: np.ndarray) -> np.ndarray:
        """Physical values of the design variables at z."""
        return np.array([s.value(float(zi)) for s, zi in zip(self.scalings, z, strict=True)])

    def criticals(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forward criticals (Hz) and d W / d z at z (cached per z)."""
        key = tuple(np.round(z, 15))
        if key not in self.cache:
            self.evaluations += 1
            speeds, dv = forward_criticals(self.model, self.values(z))
            scale = np.array([s.dvalue_dz(float(zi)) for s, zi in zip(self.scalings, z,
                                                                        strict=True)])
            self.cache = {key: (speeds, dv * scale[None, :])}
        return self.cache[key]


def transcribe(problem: Problem) -> Statement:
    """The NLP statement of a problem with an ``[optimize]`` table."""
    file = str(problem.source) if problem.source else "<problem>"
    if problem.optimize is None:
        raise ProblemError("the problem has no [optimize] table", file, "optimize")
    if problem.optimize.objective not in OBJECTIVES:
        raise ProblemError(f"objective {problem.optimize.objective!r} is not implemented in the "
                           f"optimiser yet; implemented: {', '.join(OBJECTIVES)}", file,
                           "optimize", "objective")
    if not problem.operating_bands:
        raise ProblemError("an optimisation needs at least one [[operating_band]]", file)
    for band in problem.operating_bands:
        if band.margin == "api684":
            raise ProblemError(f"operating band {band.name}: margin \"api684\" is not "
                               "implemented in the optimiser yet (use a fraction)", file,
                               "operating_band", "margin")
    targets = [v.target for v in problem.optimize.variables]
    scalings = [Scaling.of(v) for v in problem.optimize.variables]
    bands = [(b.name, b.min_hz, b.max_hz, float(b.margin)) for b in problem.operating_bands]
    return Statement(problem, targets, scalings, affine_model(problem, targets), bands,
                     problem.optimize.objective)


def start_point(statement: Statement) -> np.ndarray:
    """z of the values the problem file gives (clipped into the bounds)."""
    return np.array([s.z(get_value(statement.problem, t))
                     for s, t in zip(statement.scalings, statement.targets, strict=True)])


def split(statement: Statement, z: np.ndarray) -> list[int]:
    """For each band, how many forward criticals lie below its middle at z."""
    speeds, _ = statement.criticals(z)
    return [int(np.sum(speeds < 0.5 * (lo + hi))) for _, lo, hi, _ in statement.bands]


def constraints(statement: Statement, x: np.ndarray, splits: list[int],
                extra_margin: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """g(x) <= 0 and its Jacobian; x = [z, t] (t only for max_margin)."""
    nz = len(statement.targets)
    z = x[:nz]
    speeds, dz = statement.criticals(z)
    rows, jac = [], []
    for (_, lo, hi, margin), n, extra in zip(statement.bands, splits, extra_margin,
                                             strict=True):
        t = x[nz] if statement.margin_variable else margin
        dt = [1.0] if statement.margin_variable else []
        if n >= 1:  # the n-th critical below the band
            rows.append(speeds[n - 1] / lo - 1.0 + t + extra)
            jac.append(np.r_[dz[n - 1] / lo, dt])
        if n < len(speeds):  # the next one above it
            rows.append(1.0 + t + extra - speeds[n] / hi)
            jac.append(np.r_[-dz[n] / hi, dt])
    return np.array(rows), np.array(jac).reshape(len(rows), len(x))


def objective(statement: Statement) -> Callable:
    """The objective as a CasADi expression builder f(x)."""
    nz = len(statement.targets)
    masses = {t.split(".")[1]: j for j, t in enumerate(statement.targets)
              if t.startswith("support.") and t.endswith(".mass")}
    fixed = sum(s.mass for s in statement.problem.supports if s.name not in masses)
    reference = max(fixed + sum(get_value(statement.problem, f"support.{n}.mass")
                                for n in masses), 1.0)

    def f(x):
        if statement.objective == "max_margin":
            return -x[nz]
        total = fixed + sum(statement.scalings[j].value(x[j]) for j in masses.values())
        return total / reference  # O(1) for Ipopt

    return f


class _Constraints(casadi.Callback):
    """g(x) as a CasADi function with its exact Jacobian (both from one eigen-solve)."""

    def __init__(self, statement: Statement, splits: list[int], extra: list[float],
                 size: int) -> None:
        casadi.Callback.__init__(self)
        self.statement, self.splits, self.extra, self.size = statement, splits, extra, size
        self.count = self._count()
        self.construct("constraints", {})

    def _count(self) -> int:
        return sum((n >= 1) + 1 for n in self.splits)  # the "above" row may vanish: padded

    def _evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g, J = constraints(self.statement, x, self.splits, self.extra)
        pad = self.count - len(g)
        return np.r_[g, -np.ones(pad)], np.vstack([J, np.zeros((pad, self.size))])

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return casadi.Sparsity.dense(self.size, 1)

    def get_sparsity_out(self, i):
        return casadi.Sparsity.dense(self.count, 1)

    def eval(self, arg):
        return [self._evaluate(np.array(arg[0]).ravel())[0]]

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self._jacobian = _Jacobian(name, self, opts)
        return self._jacobian


class _Jacobian(casadi.Callback):
    def __init__(self, name: str, outer: _Constraints, opts: dict) -> None:
        casadi.Callback.__init__(self)
        self.outer = outer
        self.construct(name, opts)

    def get_n_in(self):
        return 2

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return casadi.Sparsity.dense(self.outer.size, 1) if i == 0 else \
            casadi.Sparsity.dense(self.outer.count, 1)

    def get_sparsity_out(self, i):
        return casadi.Sparsity.dense(self.outer.count, self.outer.size)

    def eval(self, arg):
        return [self.outer._evaluate(np.array(arg[0]).ravel())[1]]


class _Progress(casadi.Callback):
    """Ipopt's iteration callback: records (objective, constraint violation) per iteration
    and hands them to ``report``."""

    def __init__(self, size: int, count: int, report: Callable | None) -> None:
        casadi.Callback.__init__(self)
        self.size, self.count, self.report, self.history = size, count, report, []
        self.construct("progress", {})

    def get_n_in(self):
        return casadi.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return casadi.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        name = casadi.nlpsol_out(i)
        sizes = {"f": (1, 1), "x": (self.size, 1), "lam_x": (self.size, 1),
                 "g": (self.count, 1), "lam_g": (self.count, 1), "p": (0, 1), "lam_p": (0, 1)}
        return casadi.Sparsity.dense(*sizes[name])

    def eval(self, arg):
        names = [casadi.nlpsol_out(i) for i in range(casadi.nlpsol_n_out())]
        values = dict(zip(names, arg, strict=True))
        g = np.array(values["g"]).ravel()
        entry = {"iteration": len(self.history), "objective": float(values["f"]),
                 "violation": float(max(np.max(g, initial=0.0), 0.0)),
                 "x": np.array(values["x"]).ravel().tolist()}
        self.history.append(entry)
        if self.report:
            self.report(entry)
        return [0]


@dataclass
class Solution:
    """One Ipopt run."""

    x: np.ndarray
    status: str
    iterations: int
    objective: float
    constraints: np.ndarray
    history: list[dict]
    splits: list[int]


def solve(statement: Statement, start: np.ndarray, splits: list[int], extra: list[float],
          report: Callable | None = None, max_iterations: int = 200) -> Solution:
    """One Ipopt run from ``start`` (z) with the band splits fixed."""
    nz = len(statement.targets)
    size = nz + statement.margin_variable
    g = _Constraints(statement, splits, extra, size)
    x = casadi.MX.sym("x", size)
    progress = _Progress(size, g.count, report)
    solver = casadi.nlpsol("design", "ipopt", {"x": x, "f": objective(statement)(x),
                                               "g": g(x)},
                           {"ipopt.hessian_approximation": "limited-memory",
                            "ipopt.print_level": 0, "print_time": False,
                            "ipopt.sb": "yes", "ipopt.tol": 1e-10,
                            "ipopt.constr_viol_tol": 1e-10,
                            "ipopt.max_iter": max_iterations,
                            "iteration_callback": progress})
    x0 = np.r_[start, [0.0] if statement.margin_variable else []]
    lbx = np.r_[np.zeros(nz), [-1.0] if statement.margin_variable else []]
    ubx = np.r_[np.ones(nz), [1.0] if statement.margin_variable else []]
    out = solver(x0=x0, lbx=lbx, ubx=ubx, ubg=0.0)
    stats = solver.stats()
    return Solution(np.array(out["x"]).ravel(), stats["return_status"], stats["iter_count"],
                    float(out["f"]), np.array(out["g"]).ravel(), progress.history, splits)
