"""The design problem as an NLP for Ipopt (through CasADi), with exact first derivatives.

Variables: z in [0, 1] per design variable (:class:`~optirotor.optimize.design.Scaling`),
plus the margin t for ``max_margin``. Constraints, for every operating band with lower
edge a and upper edge b, on the ascending undamped forward criticals W_k:

    W_n / a - 1 + m_below <= 0      (the n-th critical stays below the band)
    1 + m_above - W_(n+1) / b <= 0  (the next one stays above it)

W_n / a being the smooth maximum of W_1..W_n / a and W_(n+1) / b the smooth minimum of
W_(n+1).. / b (CLUSTER_RHO: the critical itself unless others lie within ~10 % of it);
m = the band's margin (fixed), or t plus an extra (``max_margin``); with ``"api684"`` the
driver sets m_below / m_above from the amplification factors of the verified design.

n (how many criticals lie below the band) is fixed per search: constraints on sorted
criticals with a fixed split cannot let two "modes" merge while one sits in the band
(DESIGN.md pitfall 1 came from eigenpairs as free NLP variables); a different split is a
different local optimum, reached from another start. The critical speeds and their
derivatives come from one dense eigen-solve per evaluation
(:func:`~optirotor.optimize.sensitivity.forward_criticals`), wrapped as a CasADi Callback
with its exact Jacobian. Ipopt gets the exact Hessian of the Lagrangian where the design
is isotropic and affine in its variables, the rows are band rows on the undamped criticals
only and the objective is a built-in one other than min_peak_force
(:meth:`Statement.exact_hessian`, second derivatives from the same eigen-solve:
:func:`~optirotor.optimize.sensitivity.critical_hessians`), a limited-memory one elsewhere.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi
import numpy as np

from optirotor.optimize.design import AffineModel, Scaling, affine_model, get_value
from optirotor.optimize.sensitivity import (
    critical_hessians,
    damped_forward_criticals,
    forward_modes,
    plane_derivatives,
)
from optirotor.spec.errors import NumericalError, ProblemError
from optirotor.spec.problem import Problem

MARGIN_BACKOFF = 1e-8
"""The NLP keeps each separation margin this much (a fraction) above its requirement: the
analysis' critical of an undamped design differs from the NLP's pencil root by ~5e-10
relative (measured on jeffcott_design undamped), so a design on the margin would miss it
by that and cost a tightening round (see FORCE_BACKOFF)."""
LOG_DEC_BACKOFF = 1e-7
"""The NLP keeps each log decrement this much above the floor (see FORCE_BACKOFF)."""
FORCE_BACKOFF = 1e-7
"""The NLP keeps each force this fraction under its cap, so a design on the cap passes the
analysis' check (peak <= cap) despite Ipopt's 1e-10 constraint tolerance."""
CLUSTER_RHO = 300.0
"""Sharpness of the smooth maximum (Kreisselmeier-Steinhauser) that holds a band's n-th
critical: the row of the n-th critical below a band is

    KS(s) = max s + ln(sum_k exp(rho (s_k - max s))) / rho,   s_k = W_k / edge,

over the criticals 0..n-1 (the largest of them is the n-th), and the row of the first one
above is the smooth minimum over it and the criticals above. The sorted n-th critical has a
kink where two criticals cross; a cluster of criticals pressed against one margin edge
(identical pedestals of a line shaft) sits on such kinks, where Ipopt took 200 iterations
and failed on 35- and 45-variable line shafts. The smooth maximum is smooth there (a sum
over the criticals on one side of a band, apart from those on the other), and conservative
by at most ln(N) / rho of the edge frequency for N coincident criticals (0.23 % for two);
1 % apart they add 0.016 %, 3 % apart nothing to speak of, 12 % apart nothing at all.
rho = 300 against 1000 and 3000, 7 line-shaft searches (benchmarks/line_shaft_design.toml
and six variants of it, 35 and 45 variables, generated for the measurement and not kept):
15-119 iterations, all verified, against 67-201 and 57-200 (five failed at 200). The price
of the conservatism there: the line shaft's design is 0.2 % heavier than with rho = 3000.
With max_margin the margin variable is the smooth one: up to ln(N) / rho under the verified
design's own."""
OBJECTIVES = ("min_support_mass", "max_margin", "min_peak_force")
"""Objectives the NLP transcribes."""
IPOPT_OPTIONS = {
    # mu_strategy "adaptive" (Ipopt's default with a limited-memory Hessian; set for the
    # exact one too): "monotone" took 16-50 iterations, more on jeffcott and multi_support
    # (measured with the limited-memory Hessian).
    "ipopt.mu_strategy": "adaptive",
    "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
    # a callback's error is raised by the solve itself (nlp._guarded), not printed by CasADi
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
"""Ipopt's Hessian where the exact one is not implemented (:meth:`Statement.exact_hessian`):
limited-memory BFGS."""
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
multipliers (:attr:`Statement.warm_start`)."""


@dataclass
class Statement:
    """A problem's ``[optimize]`` table, transcribed."""

    problem: Problem
    targets: list[str]
    scalings: list[Scaling]
    model: AffineModel
    """The design model (AffineModel, or MorphedModel when disks move)."""
    bands: list[tuple[str, float, float, float | str]]
    """(name, min_hz, max_hz, margin) of every operating band (margin a fraction or
    "api684")."""
    objective: str
    forces: list[tuple[str, np.ndarray, float]] = field(default_factory=list)
    """(bearing, grid speeds Hz, max_n) of every force limit: one constraint per speed."""
    evaluations: int = 0
    """Model evaluations (dense eigen-solves) so far."""
    custom: Callable | None = None
    """A user-written objective (:mod:`optirotor.optimize.custom`), or None."""
    min_log_dec: float | None = None
    """Floor on the log decrement of every mode in the speed range at its top speed."""
    stability_rows: int = 0
    """How many modes the log-decrement rows cover (fixed at the start of a search)."""
    damped: bool = False
    """False: undamped synchronous criticals (one pencil solve per evaluation); True: the
    CONTRACT's damped crossings (a critical-speed search per evaluation, derivatives by the
    implicit-function theorem), which the driver switches to when damping moves a critical
    further than tightening may absorb."""
    warm_start: Solution | None = None
    """A previous solve the next one starts from (its point's extra variable and its
    multipliers, Ipopt warm-started) when that one has the same constraint rows (splits,
    count, model: :attr:`Solution.rows`); else, or None, a cold start. Set by the driver
    for the re-solves of a search."""
    callbacks: list = field(default_factory=list)
    """CasADi callbacks a user objective's expression uses (while it is built: a solver
    then keeps its own, :func:`_solver`)."""
    solvers: dict = field(default_factory=dict, repr=False)
    """Ipopt solvers built for this statement, per constraint structure (:func:`_solver`)."""
    callback_errors: list | None = None
    """While a solve runs: what its callbacks raised, (error, whether it ends the solve)
    (:func:`_guarded`); None outside a solve."""
    cache: dict = field(default_factory=dict)

    @property
    def margin_variable(self) -> bool:
        """The NLP has one extra variable: the margin t (max_margin) or the force bound s
        (min_peak_force, the epigraph of the largest force over the limits)."""
        return self.objective in ("max_margin", "min_peak_force")

    def search_top_hz(self) -> float:
        """Top of the damped critical-speed search: the speed range, or past every band's
        margin zone (a critical above the range but inside a zone must be seen)."""
        edges = [hi * (1 + (0.26 if m == "api684" else m)) for _, _, hi, m in self.bands]
        return max([self.problem.analysis.speed_range_hz[1]] + [1.25 * e for e in edges])

    def log_decrements(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Log decrements (ascending by frequency) of the modes in the speed range at the
        maximum continuous speed (where the stability check judges them), and d log dec /
        d z."""
        from optirotor.optimize.stability import log_decrements

        key = ("stability",) + _point(z)
        if key not in self.cache:
            top = self.problem.analysis.speed_range_hz[1]
            _, delta, dv = log_decrements(self.model, self.values(z), self.problem.mcs_hz, top)
            scale = self.dvalues_dz(z)
            self.cache[key] = (delta, dv * scale[None, :])
        return self.cache[key]

    def force_amplitudes(self, z: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per force limit, the amplitudes on its speeds (N) and d amplitude / d z."""
        from optirotor.optimize.forces import bearing_force_amplitudes

        key = ("forces",) + _point(z)
        if key not in self.cache:
            values = self.values(z)
            scale = self.dvalues_dz(z)
            out = []
            for bearing, speeds, _ in self.forces:
                a, da = bearing_force_amplitudes(self.model, values, speeds, [bearing])[bearing]
                out.append((a, da * scale[None, :]))
            self.cache[key] = out
        return self.cache[key]

    def values(self, z: np.ndarray) -> np.ndarray:
        """Physical values of the design variables at z."""
        return np.array([s.value(float(zi)) for s, zi in zip(self.scalings, z, strict=True)])

    def dvalues_dz(self, z: np.ndarray) -> np.ndarray:
        """d value / d z of every design variable at z (the chain rule's scale)."""
        return np.array([s.dvalue_dz(float(zi)) for s, zi in zip(self.scalings, z,
                                                                   strict=True)])

    def criticals(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forward criticals (Hz) and d W / d z at z (cached per z and model: undamped or
        damped)."""
        point = _point(z)
        key = ("damped" if self.damped else "undamped",) + point
        if key not in self.cache:
            self.evaluations += 1
            if self.damped:
                speeds, dv = damped_forward_criticals(self.model, self.values(z),
                                                      self.search_top_hz(),
                                                      self.problem.analysis.speed_step_hz)
            else:
                # the modes for the exact Hessian even when no variable moves the pencil
                speeds, dv, modes = forward_modes(self.model, self.values(z),
                                                  modes=self.exact_hessian())
            scale = self.dvalues_dz(z)
            self.cache = {k: v for k, v in self.cache.items()  # keep this point's others
                          if k[0] in ("forces", "stability", "modes") and k[1:] == point}
            self.cache[key] = (speeds, dv * scale[None, :])
            if not self.damped:
                self.cache[("modes",) + point] = modes
        return self.cache[key]

    def exact_hessian(self) -> bool:
        """Whether Ipopt gets the exact Hessian of the Lagrangian (else a limited-memory
        one): the undamped criticals of an isotropic design affine in its variables
        (:func:`~optirotor.optimize.sensitivity.plane_derivatives`), the band rows only (no
        force or log-decrement rows, whose second derivatives are not implemented), a
        built-in objective other than min_peak_force (whose rows are forces)."""
        return (self.custom is None and not self.damped and not self.forces
                and self.min_log_dec is None
                and self.objective in ("min_support_mass", "max_margin")
                and plane_derivatives(self.model) is not None)

    def critical_hessians(self, z: np.ndarray, indices: list[int]) -> np.ndarray:
        """d^2 W / d z^2 (len(indices), variables, variables) of the undamped forward
        criticals ``indices`` at z, from the point's eigen-solve (no evaluation of its own
        when the point is cached); needs :meth:`exact_hessian`."""
        self.criticals(z)
        modes = self.cache.get(("modes",) + _point(z))
        if modes is None:  # the cache held this point's damped criticals, or no plane model
            self.evaluations += 1
            _, _, modes = forward_modes(self.model, self.values(z), modes=True)
        if modes is None:
            raise NumericalError("the exact Hessian needs the complex-coordinate model of an "
                                 "isotropic design, and this design is not isotropic here")
        slopes, hessians = critical_hessians(self.model, modes, indices)
        first = self.dvalues_dz(z)
        second = np.array([s.d2value_dz2(float(zi)) for s, zi in zip(self.scalings, z,
                                                                       strict=True)])
        # v_i = s_i(z_i): d2W/dz_i dz_j = d2W/dv_i dv_j s_i' s_j' + delta_ij dW/dv_i s_i''
        return hessians * np.outer(first, first)[None] + \
            np.einsum("rv,vw->rvw", slopes * second[None, :], np.eye(len(z)))


def _point(z: np.ndarray) -> tuple:
    """The Statement cache's key of a point (z to 15 decimals)."""
    return tuple(np.round(z, 15))


def transcribe(problem: Problem, objective: Callable | None = None) -> Statement:
    """The NLP statement of a problem with an ``[optimize]`` table; ``objective`` (a
    function of :class:`~optirotor.optimize.custom.Quantities`) replaces the file's."""
    file = str(problem.source) if problem.source else "<problem>"
    if problem.optimize is None:
        raise ProblemError("the problem has no [optimize] table", file, "optimize")
    if objective is None and problem.optimize.objective not in OBJECTIVES:
        raise ProblemError(f"objective {problem.optimize.objective!r} is not implemented in the "
                           f"optimiser yet; implemented: {', '.join(OBJECTIVES)}", file,
                           "optimize", "objective")
    if not problem.operating_bands:
        raise ProblemError("an optimisation needs at least one [[operating_band]]", file)
    for band in problem.operating_bands:
        if band.margin == "api684" and objective is None and \
                problem.optimize.objective == "max_margin":
            raise ProblemError(f"operating band {band.name}: objective max_margin maximises a "
                               "margin fraction; it cannot be combined with margin "
                               "\"api684\"", file, "operating_band", "margin")
    targets = [v.target for v in problem.optimize.variables]
    scalings = [Scaling.of(v) for v in problem.optimize.variables]
    bands = [(b.name, b.min_hz, b.max_hz, b.margin if b.margin == "api684" else float(b.margin))
             for b in problem.operating_bands]
    name = "custom" if objective is not None else problem.optimize.objective
    if name == "min_peak_force" and not problem.force_limits:
        raise ProblemError("objective min_peak_force needs a [[force_limit]] (which bearing, "
                           "over which speeds)", file, "optimize", "objective")
    if any(t.startswith("disk.") for t in targets):  # disk placement: a morphed mesh
        from optirotor.optimize.morph import morphed_model

        model = morphed_model(problem, targets)
    else:
        model = affine_model(problem, targets)
    return Statement(problem, targets, scalings, model, bands, name, _force_rows(problem),
                     custom=objective, min_log_dec=problem.min_log_dec)


def _force_rows(problem: Problem) -> list[tuple[str, np.ndarray, float]]:
    """(bearing, speeds, cap) per force limit, on the analysis grid (where the analysis
    checks it: the operating bands, or the whole range)."""
    from optirotor.methods.critical import speed_grid

    grid = speed_grid(problem.analysis.speed_range_hz, problem.analysis.speed_step_hz)
    grid = grid[grid > 0.0]  # no unbalance force at rest
    inside = np.zeros(len(grid), dtype=bool)
    for band in problem.operating_bands:
        inside |= (grid >= band.min_hz) & (grid <= band.max_hz)
    return [(limit.bearing, grid[inside] if limit.over == "operating" else grid, limit.max_n)
            for limit in problem.force_limits]


def start_point(statement: Statement) -> np.ndarray:
    """z of the values the problem file gives (clipped into the bounds)."""
    return np.array([s.z(get_value(statement.problem, t))
                     for s, t in zip(statement.scalings, statement.targets, strict=True)])


def split(statement: Statement, z: np.ndarray) -> list[int]:
    """For each band, how many forward criticals lie below its middle at z."""
    speeds, _ = statement.criticals(z)
    return [int(np.sum(speeds < 0.5 * (lo + hi))) for _, lo, hi, _ in statement.bands]


MAX_SPLITS = 8
"""At most this many split combinations are searched from one start."""


def split_candidates(statement: Statement, z: np.ndarray) -> list[list[int]]:
    """Every way the criticals inside a band's margin zone at z can leave it: each may end
    below or above, so n ranges over [below the zone, below + inside]; combinations over the
    bands, nearest to :func:`split` first, at most :data:`MAX_SPLITS`.

    A critical at the band's middle can be pushed either way; which one gives the better
    design is the optimiser's answer, not a guess made before the search.
    """
    import itertools

    speeds, _ = statement.criticals(z)
    ranges = []
    for _, lo, hi, margin in statement.bands:
        m = 0.26 if margin == "api684" else (margin if isinstance(margin, float) else 0.0)
        below = int(np.sum(speeds < lo * (1 - m)))
        inside = int(np.sum((speeds >= lo * (1 - m)) & (speeds <= hi * (1 + m))))
        ranges.append(range(below, below + inside + 1))
    middle = split(statement, z)
    combos = sorted(itertools.product(*ranges),
                    key=lambda c: sum(abs(a - b) for a, b in zip(c, middle, strict=True)))
    return [list(c) for c in combos[:MAX_SPLITS]]


def initial_margins(statement: Statement) -> list[tuple[float, float]]:
    """(below, above) margins of every band to start from: the fraction; for "api684" the
    rule's largest (16 %, 26 %: the AF is not known before the response is); 0 for
    max_margin (t is the margin)."""
    if statement.margin_variable:
        return [(0.0, 0.0) for _ in statement.bands]
    return [(0.16, 0.26) if m == "api684" else (m, m) for *_, m in statement.bands]


def band_rows(statement: Statement, splits: list[int], count: int
              ) -> list[tuple[int, int | None, str]]:
    """The band rows of :func:`constraints`, in its order, with ``count`` criticals:
    (band, critical, "below" or "above") per row; the critical is None for a "below" row
    whose critical the damped search lost, and a band has no "above" row when no critical
    lies above it."""
    rows = []
    for b, (_, n) in enumerate(zip(statement.bands, splits, strict=True)):
        if n >= 1:
            rows.append((b, n - 1 if n - 1 < count else None, "below"))
        if n < count:
            rows.append((b, n, "above"))
    return rows


def constraints(statement: Statement, x: np.ndarray, splits: list[int],
                margins: list[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """g(x) <= 0 and its Jacobian; x = [z, t] (t only for max_margin, where ``margins``
    are extras on top of t)."""
    nz = len(statement.targets)
    z = x[:nz]
    speeds, dz = statement.criticals(z)
    rows, jac = [], []
    t = x[nz] if statement.margin_variable else 0.0
    dt = [1.0] if statement.margin_variable else []
    if statement.objective == "min_peak_force":
        t, dt = 0.0, [0.0]  # the extra variable is the force bound, not a margin
    for (b, k, side), cluster in zip(band_rows(statement, splits, len(speeds)),
                                     edge_clusters(statement, splits, speeds, dz), strict=True):
        (_, lo, _, _), (below, above) = statement.bands[b], margins[b]
        if side == "above":  # the next critical above the band (a smooth minimum)
            rows.append(1.0 + t + above + cluster.value + MARGIN_BACKOFF)
            jac.append(np.r_[cluster.gradient, dt])
        elif k is not None:  # the n-th critical below it (a smooth maximum)
            rows.append(cluster.value - 1.0 + t + below + MARGIN_BACKOFF)
            jac.append(np.r_[cluster.gradient, dt])
        else:  # the damped search (finite range) lost it: it left above the range,
            # past the band, so the row is violated (taken at the top of the search)
            rows.append(statement.search_top_hz() / lo - 1.0 + t + below)
            jac.append(np.zeros(len(x)))
    for (_, _, cap), (a, da) in zip(statement.forces, statement.force_amplitudes(z),
                                    strict=True):  # a / cap - 1 <= 0 at every speed
        rows += list(a / cap - 1.0 + FORCE_BACKOFF)
        jac += [np.r_[row / cap, dt and [0.0]] for row in da]
        if statement.objective == "min_peak_force":  # a / cap <= s
            rows += list(a / cap - x[nz])
            jac += [np.r_[row / cap, [-1.0]] for row in da]
    if statement.min_log_dec is not None:  # floor - delta_k <= 0 for the modes in range
        delta, ddelta = statement.log_decrements(z)
        for k in range(statement.stability_rows):
            if k < len(delta):
                rows.append(statement.min_log_dec + LOG_DEC_BACKOFF - delta[k])
                jac.append(np.r_[-ddelta[k], dt and [0.0]])
            else:  # fewer modes in range than at the start: nothing to hold
                rows.append(-1.0)
                jac.append(np.zeros(len(x)))
    return np.array(rows), np.array(jac).reshape(len(rows), len(x))


def constraint_hessian(statement: Statement, x: np.ndarray, splits: list[int],
                       multipliers: np.ndarray) -> np.ndarray:
    """sum_r multipliers_r d^2 g_r / d x^2 of the band rows of :func:`constraints` (in its
    row order; ``multipliers`` may be padded): each row is a smooth maximum of criticals
    over a band edge (:class:`EdgeCluster`) plus terms linear in x, so its Hessian is the
    smooth maximum's, from the criticals' Hessians. Where two criticals of one row nearly
    coincide (COINCIDENT_GAP) those are exact but huge, ~1 / the gap, and their sum loses
    every digit; the rows' Hessian is then taken by differences of their exact Jacobian
    instead (:func:`_differenced_hessian`)."""
    nz = len(statement.targets)
    terms = _weighted_clusters(statement, splits, multipliers, x[:nz])
    if any(cluster.coincident() for _, cluster in terms):
        return _differenced_hessian(statement, x, splits, multipliers)
    H = np.zeros((len(x), len(x)))
    indices = sorted({int(k) for _, cluster in terms for k in cluster.hessian_criticals})
    if indices:
        hessians = dict(zip(indices, statement.critical_hessians(x[:nz], indices),
                            strict=True))
        for multiplier, cluster in terms:
            H[:nz, :nz] += multiplier * cluster.hessian(hessians)
    return H


def _weighted_clusters(statement: Statement, splits: list[int], multipliers: np.ndarray,
                       z: np.ndarray) -> list[tuple[float, EdgeCluster]]:
    """(multiplier, :class:`EdgeCluster`) of the band rows at z with a nonzero multiplier."""
    speeds, dz = statement.criticals(z)
    return [(multipliers[row], cluster) for row, cluster in
            enumerate(edge_clusters(statement, splits, speeds, dz))
            if cluster is not None and multipliers[row] != 0.0]


COINCIDENT_GAP = 1e-5
"""Two criticals of one band row closer than this (relative) make the rows' Hessian by
differences: the criticals' own Hessians grow as 1 / the gap and the smooth maximum's sum of
them cancels to a finite value, computed with an error growing as ~1 / gap^2 (against
differences on the 45-variable line shaft, whose mirror-symmetric designs have symmetric and
antisymmetric criticals crossing, reached by a Newton walk: 4e-5, the differences' own
floor, at gaps of 1e-5 to 8e-7, 7e-5 at 2e-7, 3 % at 2e-8, 100x at 2e-10). Its searches
came no closer than 4.6e-4, so this is a guard, not a path they take."""
DIFFERENCE_STEP = 3e-5
"""Step in z of :func:`_differenced_hessian`. At a crossing the exact Jacobian carries ~1e-8
of rounding (the two criticals' vectors are any mix of the pair's), so the differences'
error is ~1e-8 / h + h^2 J^(3) / 6: on the line shaft's crossing, against steps from 1e-7 to
1e-4, 1e-6 gave 6e-4 of the largest entry, 2e-5 to 3e-5 agreed to 3e-6, 1e-4 to 4e-5."""


def _differenced_hessian(statement: Statement, x: np.ndarray, splits: list[int],
                         multipliers: np.ndarray) -> np.ndarray:
    """:func:`constraint_hessian` by differences of the band rows' exact Jacobian (the rows
    are smooth where criticals cross, so the differences are as accurate there as
    elsewhere): central ones, one-sided (second order, 3 points away from z) within a step
    of a bound of z, so no physical value leaves its range by more than rounding; 2 or 3
    model evaluations per variable that moves the criticals (a damping coefficient does
    not: its column is 0). The point's cache is kept."""
    nz = len(statement.targets)
    kept = statement.cache
    z = x[:nz]

    def gradient(point: np.ndarray) -> np.ndarray:
        return sum((multiplier * cluster.gradient for multiplier, cluster in
                    _weighted_clusters(statement, splits, multipliers, point)), np.zeros(nz))

    h = DIFFERENCE_STEP
    H = np.zeros((len(x), len(x)))
    try:
        moving = np.any(statement.criticals(z)[1] != 0.0, axis=0)
        for j in np.flatnonzero(moving):
            step = np.zeros(nz)
            step[j] = h if z[j] - h < 0.0 else -h if z[j] + h > 1.0 else 0.0
            if step[j]:  # one-sided, not at z (where the criticals coincide):
                # (-5 g(z + h) + 8 g(z + 2h) - 3 g(z + 3h)) / 2h, h of either sign
                H[:nz, j] = (-5.0 * gradient(z + step) + 8.0 * gradient(z + 2.0 * step)
                             - 3.0 * gradient(z + 3.0 * step)) / (2.0 * step[j])
            else:
                step[j] = h
                H[:nz, j] = (gradient(z + step) - gradient(z - step)) / (2.0 * h)
    finally:
        statement.cache = kept
    return 0.5 * (H + H.T)


@dataclass
class EdgeCluster:
    """The smooth maximum (CLUSTER_RHO) of s_k = sign W_k / edge over the criticals on one
    side of a band, at one point: a band row's critical term (sign -1 for an "above" row:
    minus the smooth minimum of W / edge)."""

    value: float
    gradient: np.ndarray
    """d value / d z."""
    criticals: np.ndarray
    weights: np.ndarray
    """The criticals' weights in the gradient (softmax, summing to 1)."""
    slopes: np.ndarray
    """d s_k / d z of the criticals (rows)."""
    sign: float
    edge: float
    """s_k = sign W_k / edge."""
    values: np.ndarray
    """s_k of the criticals."""

    @property
    def kept(self) -> np.ndarray:
        """Which criticals the row's Hessian takes (a weight below 1e-16 adds nothing to it
        at double precision)."""
        return self.weights > 1e-16

    def coincident(self) -> bool:
        """Whether two of the criticals the Hessian takes are within COINCIDENT_GAP."""
        s = np.sort(self.values[self.kept])
        return bool(np.any(np.diff(s) <= COINCIDENT_GAP * np.abs(s[1:])))

    @property
    def hessian_criticals(self) -> np.ndarray:
        """The criticals whose Hessians the row's needs."""
        return self.criticals[self.kept]

    def hessian(self, hessians: dict[int, np.ndarray]) -> np.ndarray:
        """d^2 value / d z^2 from the criticals' d^2 W / d z^2 (``hessians``):
        sum_k p_k s_k'' + rho (sum_k p_k s_k' s_k'^T - value' value'^T)."""
        kept = self.kept
        p, slopes = self.weights[kept], self.slopes[kept]
        H = sum(self.sign * pk * hessians[int(k)] / self.edge
                for k, pk in zip(self.criticals[kept], p, strict=True))
        spread = (slopes * p[:, None]).T @ slopes
        spread = 0.5 * (spread + spread.T)  # symmetric to the bit, as Ipopt's triangle
        return H + CLUSTER_RHO * (spread - np.outer(self.gradient, self.gradient))


def edge_clusters(statement: Statement, splits: list[int], speeds: np.ndarray,
                  dz: np.ndarray) -> list[EdgeCluster | None]:
    """Per row of :func:`band_rows` (None for a lost critical's row): the smooth maximum of
    W / lower edge over the criticals 0..n-1 ("below"), or the smooth maximum of
    -W / upper edge over the criticals n.. ("above": minus the smooth minimum of W / edge;
    the row adds it as it adds -W_n / edge)."""
    clusters = []
    for b, k, side in band_rows(statement, splits, len(speeds)):
        _, lo, hi, _ = statement.bands[b]
        if k is None:
            clusters.append(None)
            continue
        criticals = np.arange(k, len(speeds)) if side == "above" else np.arange(k + 1)
        sign, edge = (-1.0, hi) if side == "above" else (1.0, lo)
        s, slopes = sign * speeds[criticals] / edge, sign * dz[criticals] / edge
        top = int(np.argmax(s))
        w = np.exp(CLUSTER_RHO * (s - s[top]))
        w[top] = 1.0
        total = float(np.sum(w))
        weights = w / total
        value = s[top] + math.log(total) / CLUSTER_RHO
        counted = weights > 0.0  # a critical with no weight adds nothing, even a non-finite slope
        clusters.append(EdgeCluster(value, weights[counted] @ slopes[counted], criticals,
                                    weights, slopes, sign, edge, s))
    return clusters


def objective(statement: Statement) -> Callable:
    """The objective as a CasADi expression builder f(x)."""
    nz = len(statement.targets)
    masses = {t.split(".")[1]: j for j, t in enumerate(statement.targets)
              if t.startswith("support.") and t.endswith(".mass")}
    fixed = sum(s.mass for s in statement.problem.supports if s.name not in masses)
    reference = max(fixed + sum(get_value(statement.problem, f"support.{n}.mass")
                                for n in masses), 1.0)

    def f(x):
        if statement.custom is not None:
            from optirotor.optimize.custom import Quantities

            return statement.custom(Quantities(statement, x))
        if statement.objective == "max_margin":
            return -x[nz]
        if statement.objective == "min_peak_force":
            return x[nz]  # the largest force over the limits, in units of each cap
        total = fixed + sum(statement.scalings[j].value(x[j]) for j in masses.values())
        return total / reference  # O(1) for Ipopt

    return f


FAILED_EVALUATION_STATUSES = ("Invalid_Number_Detected", "Restoration_Failed",
                              "Error_In_Step_Computation")
"""Ipopt's ends that a failed evaluation causes: with a callback's error recorded, the solve
raises that error instead (:func:`_guarded`)."""
FAILURES_IN_A_ROW = 20
"""This many failed evaluations without a successful one between end the solve: the model
fails everywhere Ipopt looks (left alone, Ipopt cut back its steps for 200 iterations, 10^4
evaluations, on multi_support with an error injected in every evaluation)."""


def _guarded(owner, evaluate: Callable, fatal: bool = False) -> bool:
    """Run ``evaluate()`` (it writes CasADi's output) and say whether it succeeded.

    Inside a solve (``owner.callback_errors`` a list) an error is kept there instead of
    raised: raised inside a callback, CasADi would print it and Ipopt treat the evaluation
    as failed, the error lost. Ipopt cuts back a trial step whose evaluation failed and goes
    on; the solve raises the last error only when its run ends on a failed evaluation
    (FAILED_EVALUATION_STATUSES). KeyboardInterrupt (Ctrl-C), or any error when ``fatal``
    (the progress report), ends the solve: the solve raises it, and nothing more is
    evaluated; so do FAILURES_IN_A_ROW failed evaluations. The list keeps the failures
    since the last successful evaluation (Ipopt got past those before). Outside a solve
    (``owner`` None, or its list None) errors are raised."""
    errors = getattr(owner, "callback_errors", None)
    if errors is None:
        evaluate()
        return True
    if any(stop for _, stop in errors):
        return False
    try:
        evaluate()
        errors.clear()
        return True
    except Exception as error:  # noqa: BLE001 - raised by the solve (above)
        errors.append((error, fatal or len(errors) + 1 >= FAILURES_IN_A_ROW))
    except BaseException as error:  # KeyboardInterrupt, SystemExit
        errors.append((error, True))
    return False


def _raise_callback_errors(statement, status: str) -> None:
    """Raise what the solve's callbacks raised (:func:`_guarded`), when it ended the run."""
    errors = statement.callback_errors or []
    stops = [error for error, stop in errors if stop]
    if stops:
        raise stops[-1]
    if errors and status in FAILED_EVALUATION_STATUSES:
        raise errors[-1][0]


def _read(buffer) -> np.ndarray:
    """A dense CasADi input buffer as a float vector (a copy: CasADi reuses its memory)."""
    return np.frombuffer(buffer, dtype=float).copy()


def _write(buffer, value: np.ndarray) -> None:
    """A dense value into a CasADi output buffer (column-major, as CasADi stores it)."""
    np.frombuffer(buffer, dtype=float)[:] = np.asarray(value, dtype=float).ravel(order="F")


class VectorCallback(casadi.Callback):
    """x (size) -> a vector (count) as a CasADi function whose Jacobian is exact:
    ``evaluate(x)`` returns (value, Jacobian) from one model evaluation (the Statement's
    cache makes the second call for the same x free)."""

    def __init__(self, name: str, evaluate: Callable, size: int, count: int,
                 owner=None) -> None:
        casadi.Callback.__init__(self)
        self._evaluate, self.size, self.count = evaluate, size, count
        self.owner = owner
        """Whose solve records an evaluation's error (:func:`_guarded`): a Statement, or
        None (errors raised)."""
        self._last: tuple[bytes, tuple] | None = None
        self.construct(name, {})

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(value, Jacobian) at x; Ipopt asks for both at each point, the second is the
        first's (bit-equal x)."""
        key = np.asarray(x, dtype=float).tobytes()
        if self._last is None or self._last[0] != key:
            self._last = (key, self._evaluate(x))
        return self._last[1]

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return casadi.Sparsity.dense(self.size, 1)

    def get_sparsity_out(self, i):
        return casadi.Sparsity.dense(self.count, 1)

    def eval(self, arg):
        return [self.evaluate(np.array(arg[0]).ravel())[0]]

    def has_eval_buffer(self):
        return True

    def eval_buffer(self, arg, res):
        return 0 if _guarded(self.owner, lambda: _write(res[0], self.evaluate(
            _read(arg[0]))[0])) else 1

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self._jacobian = _Jacobian(name, self, opts)
        return self._jacobian


class _Jacobian(casadi.Callback):
    def __init__(self, name: str, outer: VectorCallback, opts: dict) -> None:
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
        return [self.outer.evaluate(np.array(arg[0]).ravel())[1]]

    def has_eval_buffer(self):
        return True

    def eval_buffer(self, arg, res):
        return 0 if _guarded(self.outer.owner, lambda: _write(res[0], self.outer.evaluate(
            _read(arg[0]))[1])) else 1


def constraint_callback(statement: Statement, splits: list[int],
                        margins: list[tuple[float, float]], size: int) -> VectorCallback:
    """g(x) with its exact Jacobian, padded to a fixed row count (the "above" row of a band
    vanishes when no critical lies above it: a satisfied -1 row takes its place)."""
    count = row_count(statement, splits)

    def evaluate(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g, J = constraints(statement, x, splits, callback.margins)
        pad = count - len(g)
        return np.r_[g, -np.ones(pad)], np.vstack([J, np.zeros((pad, size))])

    callback = VectorCallback("constraints", evaluate, size, count, statement)
    callback.margins = margins  # a kept solver's next solve sets its own (_solver)
    return callback


def row_count(statement: Statement, splits: list[int]) -> int:
    """How many rows g has with these splits (a vanished "above" row padded)."""
    forces = sum(len(speeds) for _, speeds, _ in statement.forces)
    forces *= 2 if statement.objective == "min_peak_force" else 1
    return sum((n >= 1) + 1 for n in splits) + forces + statement.stability_rows


class ConstraintHessian(casadi.Callback):
    """(x, lam_g) -> sum_r lam_g,r d^2 g_r / d x^2 (:func:`constraint_hessian`), dense: the
    CasADi callback through which Ipopt's exact Hessian of the Lagrangian gets the rows'
    part (:func:`_lagrangian_hessian`), its numbers handed over through raw buffers as
    :class:`VectorCallback`'s are; public so that what CasADi reads back can be checked."""

    def __init__(self, statement: Statement, splits: list[int], size: int, count: int
                 ) -> None:
        casadi.Callback.__init__(self)
        self.statement, self.splits, self.size, self.count = statement, splits, size, count
        self.construct("constraint_hessian", {})

    def get_n_in(self):
        return 2

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return casadi.Sparsity.dense(self.size if i == 0 else self.count, 1)

    def get_sparsity_out(self, i):
        return casadi.Sparsity.dense(self.size, self.size)

    def eval(self, arg):
        return [constraint_hessian(self.statement, np.array(arg[0]).ravel(), self.splits,
                                   np.array(arg[1]).ravel())]

    def has_eval_buffer(self):
        return True

    def eval_buffer(self, arg, res):
        return 0 if _guarded(self.statement, lambda: _write(res[0], constraint_hessian(
            self.statement, _read(arg[0]), self.splits, _read(arg[1])))) else 1


def _lagrangian_hessian(statement: Statement, splits: list[int], x, f, count: int
                        ) -> tuple[casadi.Function, ConstraintHessian]:
    """Ipopt's Hessian of the Lagrangian lam_f f + lam_g^T g (upper triangle): the
    objective's from CasADi, the constraints' from :class:`ConstraintHessian` (returned
    too: the caller keeps it alive while the solver runs)."""
    size = x.shape[0]
    lam_f, lam_g, p = casadi.MX.sym("lam_f"), casadi.MX.sym("lam_g", count), \
        casadi.MX.sym("p", 0)
    rows = ConstraintHessian(statement, splits, size, count)
    H = lam_f * casadi.hessian(f, x)[0] + rows(x, lam_g)
    return casadi.Function("lagrangian_hessian", [x, p, lam_f, lam_g], [casadi.triu(H)],
                           ["x", "p", "lam_f", "lam_g"], ["hess"]), rows


class _Progress(casadi.Callback):
    """Ipopt's iteration callback: records (objective, constraint violation) per iteration
    and hands them to ``report``."""

    def __init__(self, size: int, count: int, owner) -> None:
        casadi.Callback.__init__(self)
        self.size, self.count, self.history = size, count, []
        self.report: Callable | None = None
        """Set per solve (:func:`_ipopt`)."""
        self.owner = owner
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
        # 1 stops Ipopt: after Ctrl-C in a callback, or an error of ``report``
        return [0 if _guarded(self.owner, lambda: self._record(arg), fatal=True) else 1]

    def _record(self, arg) -> None:
        names = [casadi.nlpsol_out(i) for i in range(casadi.nlpsol_n_out())]
        values = dict(zip(names, arg, strict=True))
        g = np.array(values["g"]).ravel()
        entry = {"iteration": len(self.history), "objective": float(values["f"]),
                 "violation": float(max(np.max(g, initial=0.0), 0.0)),
                 "x": np.array(values["x"]).ravel().tolist()}
        self.history.append(entry)
        if self.report:
            self.report(entry)


def _extra_start(statement: Statement, start: np.ndarray) -> float:
    """Start of the extra variable: margin 0, or the largest force / cap at the start."""
    if statement.objective != "min_peak_force":
        return 0.0
    return max(float(np.max(a, initial=0.0)) / cap for (_, _, cap), (a, _) in
               zip(statement.forces, statement.force_amplitudes(start), strict=True))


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
    multipliers: tuple[np.ndarray, np.ndarray] | None = None
    """Ipopt's (lam_x, lam_g) at x, CasADi's signs."""
    rows: tuple = ()
    """What the constraint rows were (:func:`constraint_rows`): a warm start needs the
    same."""
    hessian: str = "limited-memory"
    """Which Hessian Ipopt had: "exact" or "limited-memory"."""


def constraint_rows(statement: Statement, splits: list[int], count: int) -> tuple:
    """What identifies a solve's constraint rows apart from their margins: the splits, the
    row count, the model (undamped or damped criticals), the log-decrement rows."""
    return (tuple(splits), count, statement.damped, statement.stability_rows,
            len(statement.targets) + statement.margin_variable)


def solve(statement: Statement, start: np.ndarray, splits: list[int],
          margins: list[tuple[float, float]], report: Callable | None = None,
          max_iterations: int = 200) -> Solution:
    """One Ipopt run from ``start`` (z) with the band splits and margins fixed; warm-started
    from :attr:`Statement.warm_start` when its rows are these, and run again cold when that
    does not end in Solve_Succeeded (the iterations and history of both are kept)."""
    if statement.min_log_dec is not None:  # the modes in range at the start: fixed rows
        statement.stability_rows = len(statement.log_decrements(start)[0])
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
    progress: _Progress
    exact: bool
    """Whether it has the exact Hessian of the Lagrangian (else a limited-memory one)."""
    keep: list
    """Callbacks CasADi needs alive as long as the solver (row Hessian, user objective)."""


def _solver(statement: Statement, splits: list[int], margins: list[tuple[float, float]],
            rows: tuple, warm: bool, max_iterations: int) -> _Solver:
    """The Ipopt solver of these rows (:func:`constraint_rows`), cold or warm-started, built
    once per statement and kept (:attr:`Statement.solvers`: the searches of a multi-start,
    a search's rounds and ``explore --optimize`` reuse it; building one costs ~3-7 ms of
    CasADi and Ipopt set-up on the 25-variable benchmark). Its rows get ``margins``. A copy
    of a statement (dataclasses.replace) builds its own: the solver's callbacks are bound to
    the statement that built it."""
    exact = statement.exact_hessian()
    key = (rows, warm, max_iterations, exact, statement.objective, id(statement.custom))
    built = statement.solvers.get(key)
    if built is None or built.g.owner is not statement:
        size = len(statement.targets) + statement.margin_variable
        g = constraint_callback(statement, splits, margins, size)
        kept = len(statement.callbacks)
        x = casadi.MX.sym("x", size)
        progress = _Progress(size, g.count, statement)
        try:
            f = objective(statement)(x)
        finally:  # a user objective's callbacks live with the solver (or go with its error)
            keep = statement.callbacks[kept:]
            del statement.callbacks[kept:]
        hessian = LIMITED_MEMORY_OPTIONS
        if exact:
            function, row_hessians = _lagrangian_hessian(statement, splits, x, f, g.count)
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
    extra variable and multipliers. An error raised by the model (or by ``report``) inside
    a callback that ends the run is raised here, as itself (:func:`_guarded`)."""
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
    statement.callback_errors = []
    try:
        out = built.function(x0=x0, lbx=lbx, ubx=ubx, ubg=0.0, **multipliers)
        stats = built.function.stats()
        _raise_callback_errors(statement, stats["return_status"])
    finally:
        statement.callback_errors = None
        built.progress.report = None
    return Solution(np.array(out["x"]).ravel(), stats["return_status"], stats["iter_count"],
                    float(out["f"]), np.array(out["g"]).ravel(), built.progress.history, splits,
                    (np.array(out["lam_x"]).ravel(), np.array(out["lam_g"]).ravel()), rows,
                    "exact" if built.exact else "limited-memory")
