"""Figures of a design-space exploration, drawn from the store's rows (optirotor.plotting)."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT

import optirotor
from optirotor import plotting

pytestmark = pytest.mark.figures  # pages and figures: the native kernel only (.ci/run)

EXPLORE = ROOT / "problems" / "jeffcott_explore.toml"
MASS, STIFFNESS = "support.S1.mass", "support.S1.k"


def row(index: int, mass: float, force: float | None, passed: int | None,
        status: str = "done", margin: float | None = 0.2) -> dict:
    """A store row as Store.rows() gives it (critical speeds and checks as JSON text)."""
    checks = None if status != "done" else [
        {"name": "run: critical", "kind": "separation_margin", "passed": bool(passed),
         "value": margin, "required": 0.1}]
    return {"id": index, MASS: mass, STIFFNESS: 8.0e5, "status": status,
            "reason": None if status == "done" else "NumericalError: singular",
            "passed": passed, "min_margin": margin if status == "done" else None,
            "peak_force_n": force, "critical_speeds_hz": json.dumps(
                [27.0, 40.0] if status == "done" else None), "checks": json.dumps(checks)}


def test_pareto_front_is_exactly_the_non_dominated_passing_designs():
    problem = optirotor.load_problem(EXPLORE)
    rows = [row(0, 2.0, 300.0, 1),   # lightest: on the front
            row(1, 5.0, 100.0, 1),   # on the front
            row(2, 5.0, 120.0, 1),   # dominated by 1 (same mass, more force)
            row(3, 9.0, 50.0, 1),    # on the front
            row(4, 9.0, 50.0, 1),    # equal to 3: neither dominates the other
            row(5, 12.0, 60.0, 1),   # dominated by 3
            row(6, 1.0, 10.0, 0),    # would dominate every one, but fails a check
            row(7, 0.5, None, None, status="failed"),
            row(8, 20.0, 49.0, 1)]   # heaviest, least force: on the front
    assert plotting.pareto_designs(rows, problem) == [0, 1, 3, 4, 8]
    # the total support mass of a row is its own S1 mass (the problem's only support): a sum
    # of one float (0 + 2.0) is exact, identical by construction
    np.testing.assert_array_equal(plotting.total_support_mass_kg(rows[:2], problem), [2.0, 5.0])


def test_pareto_front_matches_a_pairwise_comparison():
    points = np.round(np.random.default_rng(4).random((200, 2)), 1)  # rounding makes ties
    dominated = [any(np.all(q <= p) and np.any(q < p) for q in points) for p in points]
    np.testing.assert_array_equal(plotting.pareto_front(points), ~np.array(dominated))


def test_violation_probability_is_the_fraction_of_analysed_points_failing():
    rows = [row(i, 10.0, 100.0, int(i % 4 != 0)) for i in range(40)]  # 10 of 40 fail
    rows += [row(40, 10.0, None, None, status="failed")]  # not analysed: not counted
    p, standard_error, n = plotting.violation_probability(rows)
    assert (p, n) == (10 / 40, 40)
    # p = 10/40 = 0.25 exactly; sqrt(p (1 - p) / n) is then the same correctly rounded IEEE
    # operations in the same order as here (no BLAS, no summation): identical by
    # construction. A wrong n or formula (n - 1, no sqrt) is off by percents.
    assert standard_error == np.sqrt(0.25 * 0.75 / 40)
    figure = plotting.margin_distribution_figure(rows, optirotor.load_problem(EXPLORE))
    assert "P(violation) = 0.250 ± 0.068" in figure.axes[0].texts[0].get_text()


@pytest.fixture(scope="module")
def tiny_store(tmp_path_factory) -> Path:
    """A store of three points analysed by `optirotor.explore` and a fourth, added through the
    store it returns, that could not be analysed."""
    path = tmp_path_factory.mktemp("explore") / "tiny.sqlite"
    problem = optirotor.load_problem(EXPLORE)
    store = optirotor.explore(problem, method="lhs", samples=3, seed=2, store=path, workers=1)
    store.add(3, [3.0, 3.0e6], {"status": "failed", "reason": "NumericalError: singular"})
    store.close()
    return path


def test_figures_build_from_a_tiny_store(tiny_store):
    problem = optirotor.load_problem(EXPLORE)
    rows = plotting.exploration_rows(tiny_store)
    assert [r["id"] for r in rows] == [0, 1, 2, 3] and rows[3]["status"] == "failed"
    figures = {"feasibility": plotting.feasibility_figure(rows, problem),
               "critical speeds": plotting.exploration_critical_speeds_figure(rows, problem),
               "scatter matrix": plotting.scatter_matrix_figure(rows, problem),
               "pareto": plotting.pareto_figure(rows, problem),
               "margins": plotting.margin_distribution_figure(rows, problem)}
    for figure in figures.values():
        figure.savefig(io.BytesIO(), format="png", dpi=40)
    feasibility = figures["feasibility"].axes[0]
    assert feasibility.get_xscale() == feasibility.get_yscale() == "log"  # stiffness-like
    assert any("could not be analysed (1)" in t.get_text()
               for t in feasibility.get_legend().get_texts())
    assert len(figures["critical speeds"].axes) == 2  # a panel per design variable
    assert len(figures["scatter matrix"].axes) == 9 + 1  # 3 x 3 and the colour bar


def test_a_missing_store_and_a_one_variable_map_are_refused(tmp_path):
    with pytest.raises(optirotor.ProblemError, match="no exploration store there"):
        plotting.exploration_rows(tmp_path / "missing.sqlite")
    one = optirotor.load_problem(ROOT / "problems" / "jeffcott_design.toml")
    with pytest.raises(ValueError, match="needs two different design variables"):
        plotting.feasibility_figure([], one)


def test_every_point_lies_inside_the_variable_axes_even_outside_the_bounds():
    # jeffcott_explore's S1 mass is bounded 2-40 kg; a Monte Carlo scatter (+-20 % around a
    # design near a bound) can leave the bounds, and such a point must not fall off the
    # feasibility map or the scatter matrix (they used to span the bounds only)
    problem = optirotor.load_problem(EXPLORE)
    rows = [row(0, 1.7, 120.0, 1), row(1, 10.0, 80.0, 0), row(2, 46.0, 60.0, 1)]
    figure = plotting.feasibility_figure(rows, problem)
    low, high = figure.axes[0].get_xlim()
    assert low < 1.7 and high > 46.0
    assert low > 1.7 / 1.2 and high < 46.0 * 1.2  # still padded only a little
    matrix = plotting.scatter_matrix_figure(rows, problem)
    for ax in matrix.axes[0:9:3]:  # the first column of the 3 x 3 matrix (x = the mass)
        low, high = ax.get_xlim()
        assert low < 1.7 and high > 46.0


def test_a_store_of_searches_is_drawn_at_the_designs_the_searches_ended_in():
    rows = [{"id": 0, MASS: 30.0, STIFFNESS: 1.0e6, "status": "done", "passed": 1,
             f"optimum.{MASS}": 2.0, f"optimum.{STIFFNESS}": 3.0e5, "objective": 0.12},
            {"id": 1, MASS: 5.0, STIFFNESS: 2.0e6, "status": "failed", "passed": None,
             f"optimum.{MASS}": None, f"optimum.{STIFFNESS}": None, "objective": None}]
    designs = plotting.searched_designs(rows)
    assert (designs[0][MASS], designs[0][STIFFNESS]) == (2.0, 3.0e5)
    assert (designs[0][f"start.{MASS}"], designs[0][f"start.{STIFFNESS}"]) == (30.0, 1.0e6)
    assert (designs[1][MASS], designs[1]["status"]) == (5.0, "failed")  # where it started
    with pytest.raises(ValueError, match="row 0 is not from a store of searches"):
        plotting.searched_designs([{"id": 0, MASS: 2.0, "status": "done"}])


def test_a_value_that_a_log_axis_cannot_show_does_not_break_the_figures():
    # a Monte Carlo scatter around a file value of 0 (or with a spread above 1) gives rows
    # at <= 0 on a log-scaled variable (S1's stiffness here): the figures are still drawn,
    # the axis spanning the bounds and the values it can show
    problem = optirotor.load_problem(EXPLORE)
    rows = [row(0, 5.0, 120.0, 1), row(1, 10.0, 80.0, 0)]
    rows[0][STIFFNESS] = 0.0  # and rows[1] at 8e5 N/m, inside the bounds
    for draw in (plotting.feasibility_figure, plotting.scatter_matrix_figure):
        figure = draw(rows, problem)
        low, high = figure.axes[0 if draw is plotting.feasibility_figure else 3].get_ylim()
        assert 0 < low < 2.0e5 and high > 4.0e6  # S1.k's bounds 2e5-4e6, log axis kept


def test_the_cli_draws_the_figures_that_apply_and_says_which_it_left_out(tmp_path, capsys):
    from optirotor import cli

    assert cli.main(["explore", str(EXPLORE), "--method", "montecarlo", "--samples", "6",
                     "--workers", "1", "--store", str(tmp_path / "m.sqlite"),
                     "--figures", str(tmp_path / "mc"), "--quiet"]) == 0
    kinds = ("feasibility", "critical_speeds", "scatter_matrix", "pareto", "montecarlo_margins")
    drawn = sorted(p.name for p in (tmp_path / "mc").iterdir())
    assert drawn == sorted(f"jeffcott_explore_{k}.png" for k in kinds)
    assert all((tmp_path / "mc" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for name in drawn)
    design = ROOT / "problems" / "jeffcott_design.toml"  # one variable: no feasibility map
    capsys.readouterr()
    assert cli.main(["explore", str(design), "--samples", "2", "--optimize", "--workers", "1",
                     "--store", str(tmp_path / "o.sqlite"), "--figures", str(tmp_path / "o"),
                     "--quiet"]) == 0
    assert "feasibility not drawn: a feasibility map needs two design variables" in \
        capsys.readouterr().out
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == sorted(
        f"jeffcott_design_{k}.png" for k in ("critical_speeds", "scatter_matrix", "pareto"))


def test_no_figure_is_drawn_from_a_store_without_one_analysed_design():
    problem = optirotor.load_problem(EXPLORE)
    figures, skipped = plotting.exploration_figures(
        [row(0, 5.0, None, None, status="failed")], problem, "lhs")
    assert figures == {} and skipped == {kind: "no design could be analysed" for kind in
                                         ("feasibility", "critical_speeds", "scatter_matrix",
                                          "pareto")}


def test_a_figure_that_cannot_be_drawn_is_named_and_the_others_still_are():
    # designs with no critical speed in the range (or a problem without bands) have no
    # separation margin: no scatter matrix, but the other figures and the reason
    problem = optirotor.load_problem(EXPLORE)
    rows = [row(0, 5.0, 120.0, 1, margin=None), row(1, 10.0, 80.0, 1, margin=None)]
    figures, skipped = plotting.exploration_figures(rows, problem, "montecarlo")
    assert sorted(figures) == ["critical_speeds", "feasibility", "montecarlo_margins",
                               "pareto"]
    assert skipped == {"scatter_matrix": "a scatter matrix needs analysed designs; none of "
                                         "the 2 rows is one"}
