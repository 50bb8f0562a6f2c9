"""Design-space exploration figures, from the rows of an exploration store (optirotor
explore).

Rows are the dicts of Store.rows() / exploration_rows(): id, one column per design target,
status, reason, passed, min_margin, peak_force_n, critical_speeds_hz and checks (JSON text).
The problem (optirotor.load_problem) gives the targets, their bounds and the operating bands.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from optirotor.plotting.common import plain_text, shade_bands, single_panel
from optirotor.spec.targets import UNITS

if TYPE_CHECKING:  # pragma: no cover
    from pathlib import Path

    from matplotlib.figure import Figure

    from optirotor.spec.problem import Problem

EXPLORATION_MARKERS = {"pass": ("o", "tab:green", True, "passes every check"),
                       "fail": ("x", "tab:red", True, "fails a check"),
                       "failed": ("s", "k", False, "could not be analysed")}
"""Marker, colour, filled or not, and legend text of a design point by its outcome."""


def exploration_rows(path: str | Path) -> list[dict]:
    """Every design point of an exploration store (SQLite file), by id, as Store.rows() gives.

    Raises ProblemError when the file does not exist or holds no ``designs`` table."""
    import sqlite3
    from contextlib import closing
    from pathlib import Path

    from optirotor.spec.errors import ProblemError

    if not Path(path).is_file():
        raise ProblemError("no exploration store there; make it with `optirotor explore "
                           "PROBLEM.toml --store FILE.sqlite`", str(path))
    with closing(sqlite3.connect(path)) as db:
        try:
            cursor = db.execute("SELECT * FROM designs ORDER BY id")
        except sqlite3.OperationalError:
            raise ProblemError("not an exploration store: it has no table 'designs'",
                               str(path)) from None
        except sqlite3.DatabaseError:
            raise ProblemError("not an exploration store (not an SQLite database, or a "
                               "damaged one)", str(path)) from None
        names = [c[0] for c in cursor.description]
        return [dict(zip(names, row, strict=True)) for row in cursor]


def searched_designs(rows: list[dict]) -> list[dict]:
    """The rows of a store of searches (``optirotor explore --optimize``) as design points:
    each target column holds the design its search ended in (``optimum.TARGET``; the start
    moves to ``start.TARGET``), so that every figure here draws the searches' designs,
    ``passed`` meaning verified. A start that could not be searched has no design: it stays
    where it started, with its status and reason (drawn as could not be analysed).

    Examples
    --------
    >>> searched_designs([{"id": 0, "support.S1.mass": 5.0, "status": "done", "passed": 1,
    ...                    "optimum.support.S1.mass": 13.9, "objective": 1.74}])
    [{'id': 0, 'support.S1.mass': 13.9, 'status': 'done', 'passed': 1, 'objective': 1.74, \
'start.support.S1.mass': 5.0}]
    """
    out = []
    for row in rows:
        starts = [name[len("optimum."):] for name in row if name.startswith("optimum.")]
        if not starts:
            raise ValueError(f"row {row.get('id')} is not from a store of searches (no "
                             "optimum.TARGET columns): draw it as it is")
        design = {name: value for name, value in row.items() if not name.startswith("optimum.")}
        for target in starts:
            searched = row[f"optimum.{target}"]
            design[target] = row[target] if searched is None else searched
            design[f"start.{target}"] = row[target]
        out.append(design)
    return out


def _outcome(row: dict) -> str:
    """pass | fail | failed (could not be analysed)."""
    if row["status"] != "done":
        return "failed"
    return "pass" if row["passed"] else "fail"


def _variable(problem: Problem, target: str) -> tuple:
    """The [[optimize.variable]] of ``target`` and whether it is drawn on a log axis (as the
    samples are scaled: log for positive stiffness-like bounds)."""
    from optirotor.optimize.design import Scaling

    for v in problem.optimize.variables:
        if v.target == target:
            return v, Scaling.of(v).log
    valid = ", ".join(v.target for v in problem.optimize.variables)
    raise ValueError(f"{target!r} is not a design variable of {problem.name}; valid: {valid}")


VARIABLE_UNITS = {**UNITS, "position": "m"}
"""SI unit of a design target by its last part (disk targets are positions; a scale, a
plain factor, has none: "-")."""


def _variable_label(target: str) -> str:
    quantity = "position" if target.startswith("disk.") else target.rsplit(".", 1)[-1]
    return f"{target} ({VARIABLE_UNITS.get(quantity, '-')})"


def _tick_text(value: float, _position=None) -> str:
    """A plain tick label: 0.5, 20, 2e5."""
    if value == 0 or 1e-3 <= abs(value) < 1e4:
        return f"{value:g}"
    mantissa, exponent = f"{value:.0e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def _plain_log_ticks(axis) -> None:
    """Log-axis ticks at 1, 2 and 5 x 10^n with plain labels, minor ticks unlabelled (the
    default labels of an axis spanning one or two decades run into each other)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(_tick_text))
    axis.set_minor_formatter(NullFormatter())


def _variable_limits(problem: Problem, target: str, rows: list[dict] = ()
                     ) -> tuple[float, float]:
    """The variable's bounds, widened to any of the rows' values outside them (a Monte
    Carlo scatter may leave the bounds), padded by 3 % of the (log) span; on a log axis
    values <= 0 (a scatter around a file value of 0) cannot be drawn and are left out."""
    variable, log = _variable(problem, target)
    values = [float(r[target]) for r in rows if r.get(target) is not None]
    values = [v for v in values if math.isfinite(v) and (v > 0 or not log)]
    lo, hi = min([variable.lower, *values]), max([variable.upper, *values])
    if log:
        pad = (hi / lo) ** 0.03
        return lo / pad, hi * pad
    return lo - 0.03 * (hi - lo), hi + 0.03 * (hi - lo)


MIN_RELATIVE_SPAN = 0.02
"""A data-driven axis spans at least this fraction either side of its values' middle:
designs that agree to 1e-6 (searches ending on one optimum) are one point to read, not a
spread to zoom into (its tick labels would all read the same)."""


def _readable_span(ax, axis: str) -> None:
    """Widen a data-driven axis to :data:`MIN_RELATIVE_SPAN` around its data when the data
    span less (positive data; log axes keep their scale)."""
    low, high = getattr(ax, f"get_{axis}lim")()
    middle = math.sqrt(low * high) if low > 0 else 0.5 * (low + high)
    if middle > 0 and high - low < 2 * MIN_RELATIVE_SPAN * middle:
        getattr(ax, f"set_{axis}lim")(middle * (1 - MIN_RELATIVE_SPAN),
                                      middle * (1 + MIN_RELATIVE_SPAN))


def _variable_axis(ax, problem: Problem, target: str, axis: str = "x",
                   rows: list[dict] = ()) -> None:
    """Label, scale and limits (:func:`_variable_limits`) of one axis."""
    _, log = _variable(problem, target)
    limits = _variable_limits(problem, target, rows)
    getattr(ax, f"set_{axis}scale")("log" if log else "linear")
    if log:
        _plain_log_ticks(getattr(ax, f"{axis}axis"))
    getattr(ax, f"set_{axis}lim")(*limits)
    getattr(ax, f"set_{axis}label")(_variable_label(target))


@plain_text
def feasibility_figure(rows: list[dict], problem: Problem, x: str | None = None,
                       y: str | None = None) -> Figure:
    """Design points over a pair of design variables (by default the first two), marked as
    passing every check, failing one, or not analysable; log axes for stiffness-like ones."""
    targets = [v.target for v in problem.optimize.variables]
    x, y = x or targets[0], y or (targets[1] if len(targets) > 1 else None)
    if y is None or x == y:
        raise ValueError(f"a feasibility map needs two different design variables; "
                         f"{problem.name} has {', '.join(targets)}")
    figure, ax = single_panel((6.5, 5.0))
    for outcome, (marker, color, filled, label) in EXPLORATION_MARKERS.items():
        chosen = [r for r in rows if _outcome(r) == outcome]
        if chosen:
            ax.scatter([r[x] for r in chosen], [r[y] for r in chosen], marker=marker, s=36,
                       c=color if filled else "none",
                       edgecolors=None if marker == "x" else color,  # x: no edge
                       label=f"{label} ({len(chosen)})")
    _variable_axis(ax, problem, x, "x", rows)
    _variable_axis(ax, problem, y, "y", rows)
    ax.set_title(f"Feasibility map: {problem.name} ({len(rows)} designs)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3)
    return figure


@plain_text
def exploration_critical_speeds_figure(rows: list[dict], problem: Problem) -> Figure:
    """Critical speeds of every analysed design against each design variable (one panel per
    variable; colour: first, second, ... critical; filled: the design passes every check,
    hollow: it fails one), with the operating bands and their margins shaded."""
    import json

    from matplotlib.figure import Figure as MplFigure

    targets = [v.target for v in problem.optimize.variables]
    figure = MplFigure(figsize=(max(4.2 * len(targets) + 1.0, 7.0), 4.5), layout="constrained")
    axes = np.atleast_1d(figure.subplots(1, len(targets), sharey=True))
    done = [r for r in rows if r["status"] == "done"]
    speeds = [json.loads(r["critical_speeds_hz"]) or [] for r in done]
    colors = [f"C{i}" for i in range(10)]
    for ax, target in zip(axes, targets, strict=True):
        shade_bands(ax, [(b.name, b.min_hz, b.max_hz, b.margin) for b in problem.operating_bands])
        for order in range(max((len(s) for s in speeds), default=0)):
            for passed in (True, False):
                points = [(r[target], s[order]) for r, s in zip(done, speeds, strict=True)
                          if len(s) > order and bool(r["passed"]) == passed]
                if points:
                    color = colors[order % len(colors)]
                    ax.scatter(*zip(*points, strict=True), s=22, edgecolors=color,
                               c=color if passed else "none",
                               label=f"critical {order + 1}, "
                                     f"{'passes' if passed else 'fails'}")
        _variable_axis(ax, problem, target, "x", rows)
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("critical speed (Hz)")
    axes[0].set_ylim(*problem.analysis.speed_range_hz)
    axes[-1].legend(fontsize=7, loc="upper right")
    figure.suptitle(f"Critical speeds over the design variables: {problem.name} "
                    f"({len(done)} analysed designs)")
    return figure


def _required_margins(rows: list[dict]) -> list[float]:
    """The distinct required separation margins of the analysed rows' checks."""
    import json

    required = {c["required"] for r in rows if r["status"] == "done"
                for c in json.loads(r["checks"]) or [] if c["kind"] == "separation_margin"}
    return sorted(required)


def _margin_norm(rows: list[dict], margins: np.ndarray):
    """Colour scale of the smallest margin: diverging at the required margin when all checks
    require the same one (red: short of it, green: clear of it)."""
    from matplotlib.colors import Normalize, TwoSlopeNorm

    required = _required_margins(rows)
    lo, hi = float(np.nanmin(margins)), float(np.nanmax(margins))
    if len(required) == 1 and lo < required[0] < hi:
        return TwoSlopeNorm(vcenter=required[0], vmin=lo, vmax=hi)
    return Normalize(lo, hi)


@plain_text
def scatter_matrix_figure(rows: list[dict], problem: Problem) -> Figure:
    """Scatter matrix of the design variables and the peak bearing force, coloured by the
    smallest separation margin (diverging at the required margin); histograms on the
    diagonal; designs that could not be analysed as grey crosses. The variables' axes span
    their bounds widened to any value outside them (as the feasibility map's), the force's
    the forces found."""
    from matplotlib.figure import Figure as MplFigure

    columns = [v.target for v in problem.optimize.variables] + ["peak_force_n"]
    logs = [_variable(problem, c)[1] for c in columns[:-1]] + [True]
    labels = [_variable_label(c) for c in columns[:-1]] + ["peak bearing force (N)"]
    done = [r for r in rows if r["status"] == "done" and r["min_margin"] is not None]
    failed = [r for r in rows if r["status"] != "done"]
    if not done:
        raise ValueError(f"a scatter matrix needs analysed designs; none of the {len(rows)} "
                         "rows is one")
    n = len(columns)
    spans = [_variable_limits(problem, c, rows) for c in columns[:-1]]
    figure = MplFigure(figsize=(2.6 * n + 1.2, 2.6 * n), layout="constrained")
    axes = np.array(figure.subplots(n, n, squeeze=False))
    margins = np.array([r["min_margin"] for r in done])
    norm, points = _margin_norm(rows, margins), None
    for i, j in np.ndindex(n, n):
        ax, xs = axes[i, j], np.array([r[columns[j]] for r in done], dtype=float)
        if i == j:
            span = spans[j] if j < n - 1 else (xs.min(), xs.max())
            bins = np.geomspace(*span, 13) if logs[j] and span[0] > 0 else np.linspace(*span, 13)
            ax.hist(xs, bins=bins, color="tab:gray", alpha=0.7)
        else:
            ys = np.array([r[columns[i]] for r in done], dtype=float)
            points = ax.scatter(xs, ys, c=margins, cmap="RdYlGn", norm=norm, s=14)
            if failed and j < n - 1 and i < n - 1:
                ax.scatter([r[columns[j]] for r in failed], [r[columns[i]] for r in failed],
                           marker="x", c="tab:gray", s=14)
            ax.set_yscale("log" if logs[i] else "linear")
            if logs[i]:
                _plain_log_ticks(ax.yaxis)
            if i < n - 1:
                ax.set_ylim(*spans[i])
        ax.set_xscale("log" if logs[j] else "linear")
        if logs[j]:
            _plain_log_ticks(ax.xaxis)
        if j < n - 1:
            ax.set_xlim(*spans[j])
        else:
            _readable_span(ax, "x")
        if i == n - 1 and i != j:
            _readable_span(ax, "y")
        ax.tick_params(labelsize=7)
        ax.set_xlabel(labels[j] if i == n - 1 else "", fontsize=8)
        ax.set_ylabel((labels[i] if i != j else "count") if j == 0 else "", fontsize=8)
    if points is not None:
        required = _required_margins(rows)
        figure.colorbar(points, ax=axes, shrink=0.6, label="smallest separation margin" + (
            f" (yellow: the required {required[0]:g})" if len(required) == 1 else ""))
    figure.suptitle(f"Scatter matrix: {problem.name} ({len(done)} analysed designs"
                    + (f", {len(failed)} not analysable" if failed else "") + ")")
    return figure


def pareto_front(objectives: np.ndarray | list) -> np.ndarray:
    """Mask of the non-dominated rows of ``objectives`` (points, objectives), all minimised:
    a point is dominated when another is no worse in every objective and better in one.

    Examples
    --------
    >>> pareto_front([[1.0, 5.0], [2.0, 2.0], [3.0, 3.0], [4.0, 1.0], [2.0, 2.0]]).tolist()
    [True, True, False, True, True]
    """
    points = np.asarray(objectives, dtype=float)
    no_worse = np.all(points[:, None, :] <= points[None, :, :], axis=2)  # [j, i]: j <= i
    better = np.any(points[:, None, :] < points[None, :, :], axis=2)
    return ~np.any(no_worse & better, axis=0)


def total_support_mass_kg(rows: list[dict], problem: Problem) -> np.ndarray:
    """Sum of every support's mass per row: the row's value where a support mass is a
    design variable, the problem's otherwise."""
    masses = {s.name: s.mass for s in problem.supports}
    return np.array([sum(r.get(f"support.{name}.mass", mass) for name, mass in masses.items())
                     for r in rows], dtype=float)


def pareto_designs(rows: list[dict], problem: Problem) -> list[int]:
    """Ids of the passing designs that no other passing design beats in both total support
    mass and peak bearing force (the Pareto front, both minimised)."""
    passing = [r for r in rows if _outcome(r) == "pass"]
    if not passing:
        return []
    objectives = np.column_stack([total_support_mass_kg(passing, problem),
                                  [r["peak_force_n"] for r in passing]])
    return [r["id"] for r, front in zip(passing, pareto_front(objectives), strict=True) if front]


@plain_text
def pareto_figure(rows: list[dict], problem: Problem) -> Figure:
    """Peak bearing force against total support mass of every analysed design, passing
    designs filled, the non-dominated passing designs marked and joined."""
    figure, ax = single_panel((6.5, 5.0))
    done = [r for r in rows if r["status"] == "done"]
    mass = dict(zip((r["id"] for r in done), total_support_mass_kg(done, problem), strict=True))
    force = {r["id"]: r["peak_force_n"] for r in done}
    for outcome, style in (("fail", dict(marker="x", c="tab:gray", alpha=0.6)),
                           ("pass", dict(marker="o", c="tab:blue"))):
        chosen = [r for r in done if _outcome(r) == outcome]
        if chosen:
            ax.scatter([mass[r["id"]] for r in chosen], [r["peak_force_n"] for r in chosen],
                       s=28, label=f"{EXPLORATION_MARKERS[outcome][3]} ({len(chosen)})",
                       **style)
    front = sorted((mass[i], force[i], i) for i in pareto_designs(rows, problem))
    if front:
        m, f, _ = zip(*front, strict=True)
        ax.step(m, f, where="post", color="tab:red", lw=1.2)
        ax.scatter(m, f, s=110, facecolors="none", edgecolors="tab:red", linewidths=1.5,
                   label=f"Pareto front of the passing designs ({len(front)})")
        for k, (mi, fi, i) in enumerate(front):  # alternate up and down: neighbours crowd
            ax.annotate(f"#{i}", (mi, fi), textcoords="offset points",
                        xytext=(6, 5 if k % 2 == 0 else -11), fontsize=7, color="tab:red")
    ax.set_yscale("log")
    _plain_log_ticks(ax.yaxis)
    _readable_span(ax, "x")
    _readable_span(ax, "y")
    ax.set_xlabel("total support mass (kg)")
    ax.set_ylabel("peak bearing force over the speed range (N)")
    ax.set_title(f"Support mass vs peak bearing force: {problem.name}")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return figure


def violation_probability(rows: list[dict]) -> tuple[float, float, int]:
    """Probability that a design violates a check, estimated as the fraction of analysed
    points that fail one, its binomial standard error sqrt(p (1 - p) / n), and n (points
    that could not be analysed are not counted).

    Examples
    --------
    >>> rows = [{"status": "done", "passed": p} for p in (1, 1, 0, 1)]
    >>> violation_probability(rows + [{"status": "failed", "passed": None}])
    (0.25, 0.21650635094610965, 4)
    """
    done = [r for r in rows if r["status"] == "done"]
    if not done:
        return float("nan"), float("nan"), 0
    p = sum(not r["passed"] for r in done) / len(done)
    return p, float(np.sqrt(p * (1.0 - p) / len(done))), len(done)


@plain_text
def margin_distribution_figure(rows: list[dict], problem: Problem,
                               scatter: str | None = None) -> Figure:
    """Monte Carlo: histogram of the smallest separation margin (stacked: designs that pass
    every check, designs that violate one), the required margin, and the probability of a
    violation with its binomial standard error. ``scatter`` (e.g. "±20 % around the file's
    design") goes into the title."""
    figure, ax = single_panel((6.5, 4.5))
    done = [r for r in rows if r["status"] == "done" and r["min_margin"] is not None]
    groups = [[r["min_margin"] for r in done if r["passed"]],
              [r["min_margin"] for r in done if not r["passed"]]]
    margins = np.array(groups[0] + groups[1])
    if len(margins):
        bins = np.linspace(margins.min(), margins.max(), 16) if np.ptp(margins) > 0 else 8
        ax.hist(groups, bins=bins, stacked=True, color=["tab:green", "tab:red"],
                label=[f"passes every check ({len(groups[0])})",
                       f"violates a check ({len(groups[1])})"])
    for i, required in enumerate(_required_margins(rows)):
        ax.axvline(required, color="k", ls="--", lw=1,
                   label="required separation margin" if i == 0 else None)
    p, se, n = violation_probability(rows)
    unanalysed = sum(r["status"] != "done" for r in rows)
    text = f"P(violation) = {p:.3f} ± {se:.3f}\n(binomial standard error, n = {n})"
    if n and p == 0.0:
        text += f"\nnone seen: p < {3.0 / n:.3f} at 95 %"
    if unanalysed:
        text += f"\n{unanalysed} points could not be analysed"
    ax.text(0.02, 0.97, text, transform=ax.transAxes, va="top", fontsize=8,
            bbox=dict(boxstyle="round", fc="white", alpha=0.9))
    ax.set_xlabel("smallest separation margin of a design (fraction)")
    ax.set_ylabel("designs")
    ax.set_title(f"Monte Carlo scatter{', ' + scatter if scatter else ''}: {problem.name} "
                 f"({len(rows)} points)", fontsize=10 if scatter else None)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    return figure


def exploration_figures(rows: list[dict], problem: Problem, method: str, spread: float = 0.2,
                        optimize: bool = False) -> tuple[dict[str, Figure], dict[str, str]]:
    """Every figure that applies to an exploration store's rows (``optirotor explore
    --figures``), by kind, and why each other one was not drawn.

    The feasibility map (two or more variables: the first two), critical speeds against each
    variable, the scatter matrix, the Pareto front, and for a Monte Carlo scatter
    (``method`` "montecarlo") the distribution of the smallest margin. A store of searches
    (``optimize``) is drawn at the designs its searches ended in (:func:`searched_designs`);
    its Monte Carlo figure would describe optima, not the scatter, and is not drawn.
    """
    if optimize:
        rows = searched_designs(rows)
    draw = {"feasibility": lambda: feasibility_figure(rows, problem),
            "critical_speeds": lambda: exploration_critical_speeds_figure(rows, problem),
            "scatter_matrix": lambda: scatter_matrix_figure(rows, problem),
            "pareto": lambda: pareto_figure(rows, problem)}
    skipped = {}
    if method == "montecarlo" and not optimize:
        draw["montecarlo_margins"] = lambda: margin_distribution_figure(
            rows, problem, f"±{100 * spread:g} % around the file's design")
    elif method == "montecarlo":
        skipped["montecarlo_margins"] = ("a store of searches holds optima, not the "
                                         "scatter's designs")
    if len(problem.optimize.variables) < 2:
        skipped["feasibility"] = "a feasibility map needs two design variables"
        del draw["feasibility"]
    if not any(r["status"] == "done" for r in rows):
        return {}, {**skipped, **{kind: "no design could be analysed" for kind in draw}}
    figures = {}
    for kind, make in draw.items():
        try:
            figures[kind] = make()
        except ValueError as exc:  # e.g. no design with a separation margin: no matrix
            skipped[kind] = str(exc)
    return figures, skipped
