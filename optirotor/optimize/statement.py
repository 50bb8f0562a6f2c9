"""The design problem as an NLP for Ipopt (through CasADi), with exact first derivatives:
the statement (what is optimised, over which variables, under which rows) and its model
evaluations.

Variables: z in [0, 1] per design variable (:class:`~optirotor.optimize.design.Scaling`),
plus the margin t for ``max_margin``. Constraints, for every operating band with lower
edge a and upper edge b, on the ascending undamped forward criticals W_k
(:func:`~optirotor.optimize.rows.constraints`):

    W_n / a - 1 + m_below <= 0      (the n-th critical stays below the band)
    1 + m_above - W_(n+1) / b <= 0  (the next one stays above it)

W_n / a being the smooth maximum of W_1..W_n / a and W_(n+1) / b the smooth minimum of
W_(n+1).. / b (:data:`~optirotor.optimize.clusters.CLUSTER_RHO`: the critical itself unless
others lie within ~10 % of it); m = the band's margin (fixed), or t plus an extra
(``max_margin``); with ``"api684"`` the driver sets m_below / m_above from the amplification
factors of the verified design.

n (how many criticals lie below the band) is fixed per search
(:mod:`optirotor.optimize.splits`): constraints on sorted criticals with a fixed split cannot
let two "modes" merge while one sits in the band (eigenpairs as free NLP variables let two
of them converge to the same mode while a true one sat in the band: docs/theory.md); a
different split is a different local optimum, reached from another start. The critical
speeds and their derivatives come from one dense eigen-solve per evaluation
(:func:`~optirotor.optimize.sensitivity.forward_criticals`), wrapped as a CasADi Callback
with its exact Jacobian (:mod:`optirotor.optimize.callbacks`). Ipopt
(:mod:`optirotor.optimize.ipopt`) gets the exact Hessian of the Lagrangian where the design
is isotropic and affine in its variables, the rows are band rows on the undamped criticals
only and the objective is a built-in one other than min_peak_force
(:meth:`Statement.exact_hessian`, second derivatives from the same eigen-solve:
:func:`~optirotor.optimize.sensitivity.critical_hessians`,
:mod:`optirotor.optimize.hessian`), a limited-memory one elsewhere.
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from optirotor.optimize.budget import Budget
from optirotor.optimize.design import AffineModel, Scaling, affine_model, get_value
from optirotor.optimize.sensitivity import (
    Track,
    critical_hessians,
    damped_forward_criticals,
    forward_modes,
    plane_derivatives,
    tracked_forward_criticals,
)
from optirotor.optimize.solution import Solution
from optirotor.spec.errors import NumericalError, ProblemError
from optirotor.spec.problem import Problem

OBJECTIVES = ("min_support_mass", "max_margin", "min_peak_force")
"""Objectives the NLP transcribes."""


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
    """Model evaluations (dense eigen-solves) so far (:meth:`count_evaluations` adds those
    of other processes)."""
    custom: Callable | None = None
    """A user-written objective (:mod:`optirotor.optimize.custom`), or None."""
    min_log_dec: float | None = None
    """Floor on the log decrement of every mode in the speed range at its top speed."""
    stability_rows: int = 0
    """How many modes the log-decrement rows cover (fixed at the start of a solve:
    :meth:`fix_stability_rows`)."""
    damped: bool = False
    """False: undamped synchronous criticals (one pencil solve per evaluation); True: the
    result's damped crossings (a critical-speed search per evaluation, derivatives by the
    implicit-function theorem), which the driver switches to when damping moves a critical
    further than tightening may absorb (:meth:`switch_to_damped`), and which a model that
    depends on speed has from the start (:attr:`speed_dependent`)."""
    warm_start: Solution | None = None
    """A previous solve the next one starts from (its point's extra variable and its
    multipliers, Ipopt warm-started) when that one has the same constraint rows (splits,
    count, model: :attr:`~optirotor.optimize.solution.Solution.rows`); else, or None, a
    cold start. Set by the driver for the re-solves of a search (:meth:`warm_start_from`)."""
    callbacks: list = field(default_factory=list)
    """CasADi callbacks a user objective's expression uses (while it is built: a solver
    then keeps its own, :func:`~optirotor.optimize.ipopt._solver`)."""
    solvers: dict = field(default_factory=dict, repr=False)
    """Ipopt solvers built for this statement, per constraint structure
    (:func:`~optirotor.optimize.ipopt._solver`)."""
    callback_errors: list | None = None
    """While a solve runs: what its callbacks raised, (error, whether it ends the solve)
    (:func:`~optirotor.optimize.guard.guarded`); None outside a solve
    (:meth:`collect_callback_errors`, :meth:`drop_callback_errors`)."""
    cache: dict = field(default_factory=dict)
    budget: Budget | None = None
    """The optimisation's iteration and time limits (:mod:`optirotor.optimize.budget`),
    spent by Ipopt's iteration callback; None: no limit."""
    track: Track | None = None
    """The damped criticals of the last point evaluated, on a model that depends on speed:
    the next point's are continued from them
    (:func:`~optirotor.optimize.sensitivity.tracked_forward_criticals`); None until the
    first evaluation, which searches."""
    stability_track: list | None = None
    """The log-decrement roots of the last point evaluated, on a model that depends on
    speed: the next point's are continued from them
    (:func:`~optirotor.optimize.stability.continued_log_decrements`); None at the start of
    a solve (:meth:`fix_stability_rows`)."""
    recount: bool = False
    """Whether the next continued criticals are to be proved complete by the counts (the
    first evaluation of a solve: :meth:`recount_criticals`)."""
    reserve: float = 0.0
    """Separation margin kept beyond every required one (``[optimize] reserve``, a fraction
    of speed): the rows aim at margin + reserve, and a design is verified only when each of
    its separation checks passes by at least this much."""

    @property
    def on_tables(self) -> bool:
        """Whether some support is a realisation of measured tables: then every design is
        verified on the tables themselves too (:mod:`optirotor.optimize.measured`)."""
        return any(s.tables is not None for s in self.problem.supports)

    @property
    def speed_dependent(self) -> bool:
        """Whether a bearing or seal is given against rotor speed: the model has no single
        pencil whose undamped roots are the criticals, so the NLP takes the result's damped
        criticals from the start (:attr:`damped`)."""
        return bool(getattr(self.model, "speed_dependent", False))

    def reset(self) -> None:
        """Back to the state a search starts from: undamped criticals (the damped ones on a
        model that depends on speed), an empty cache, no warm start
        (:func:`~optirotor.optimize.driver.search`)."""
        self.damped, self.cache, self.warm_start = self.speed_dependent, {}, None
        self.recount = True  # a kept track is continued to the start and counted there

    def recount_criticals(self) -> None:
        """The next evaluation proves its continued criticals complete by the counts
        (:attr:`recount`): a solve starts, and a critical may have entered the range on the
        last one's path, which a continuation does not see."""
        self.recount = True

    def switch_to_damped(self) -> None:
        """The damped criticals from here on (:attr:`damped`), the cache of the undamped
        ones emptied: the driver's switch when damping moves a critical further than
        tightening may absorb."""
        self.damped, self.cache = True, {}

    def warm_start_from(self, solution: Solution | None) -> None:
        """The next solve starts from ``solution`` (:attr:`warm_start`); None: cold."""
        self.warm_start = solution

    def limit(self, budget: Budget | None) -> None:
        """Spend ``budget`` (:attr:`budget`) from now on; None: no limit."""
        self.budget = budget

    @contextmanager
    def cache_kept(self):
        """Evaluations inside the block (e.g. at the difference points of a Hessian) leave
        the cache as it was: the current point's entries stay, theirs are dropped."""
        kept = self.cache
        self.cache = dict(kept)
        try:
            yield
        finally:
            self.cache = kept

    def count_evaluations(self, count: int) -> None:
        """Add ``count`` model evaluations made elsewhere (a search in a worker process)
        to :attr:`evaluations`."""
        self.evaluations += count

    def fix_stability_rows(self, z: np.ndarray) -> None:
        """Fix how many log-decrement rows a solve has (:attr:`stability_rows`): the modes
        in the speed range at z, its start, by a dense solve (the roots a model that
        depends on speed continues from within the solve: :attr:`stability_track`)."""
        self.stability_track = None
        self.cache.pop(("stability",) + _point(z), None)
        self.stability_rows = len(self.log_decrements(z)[0])

    def collect_callback_errors(self) -> None:
        """A solve starts: what its callbacks raise is kept from now on
        (:attr:`callback_errors`, empty)."""
        self.callback_errors = []

    def drop_callback_errors(self) -> None:
        """A solve ended: its callbacks' errors are forgotten, and errors raised outside a
        solve reach their caller (:attr:`callback_errors` None)."""
        self.callback_errors = None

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
        from optirotor.optimize.stability import continued_log_decrements

        key = ("stability",) + _point(z)
        if key not in self.cache:
            top = self.problem.analysis.speed_range_hz[1]
            previous = self.stability_track if self.speed_dependent else None
            _, delta, dv, roots = continued_log_decrements(
                self.model, self.values(z), self.problem.mcs_hz, top, previous)
            if self.speed_dependent:
                self.stability_track = roots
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
            solved: dict[bytes, dict] = {}  # limits on the same speeds share one sweep
            for speeds in {s.tobytes(): s for _, s, _ in self.forces}.values():
                bearings = sorted({b for b, s, _ in self.forces if np.array_equal(s, speeds)})
                solved[speeds.tobytes()] = bearing_force_amplitudes(self.model, values,
                                                                    speeds, bearings)
            out = []
            for bearing, speeds, _ in self.forces:
                a, da = solved[speeds.tobytes()][bearing]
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
            if self.damped and self.speed_dependent:  # continued from the last point
                speeds, dv, self.track = tracked_forward_criticals(
                    self.model, self.values(z), self.search_top_hz(),
                    self.problem.analysis.speed_step_hz, self.track, self.recount)
                self.recount = False
            elif self.damped:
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
    statement = Statement(problem, targets, scalings, model, bands, name, _force_rows(problem),
                          custom=objective, min_log_dec=problem.min_log_dec,
                          reserve=problem.optimize.reserve)
    statement.reset()
    return statement


def _force_rows(problem: Problem) -> list[tuple[str, np.ndarray, float]]:
    """(bearing, speeds, cap) per force limit, on the analysis grid (where the analysis
    checks it: the operating bands, or the whole range)."""
    from optirotor.methods.scan import speed_grid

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
