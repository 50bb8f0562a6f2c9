"""How the cost of an analysis grows with the model and the sweep, in one run.

    python benchmarks/bench_scaling.py [--elements 10 25 50 100 200] [--points 500 5000]
    python benchmarks/bench_scaling.py --sweep [--elements 50 100 200 400] [--points 500 5000]
    python benchmarks/bench_scaling.py --elements --roots 50 100 200 400

The bundled Jeffcott rotor (problems/jeffcott.toml) with its shaft cut into N elements
(lateral dofs 4 (N + 1)) and its speed grid of P points: the wall time of the full
``analyze`` and of the checks-only analysis (what ``check`` and the optimiser's
verification run), one BLAS thread, best of ``--repeats``. Prints the table and the
exponent of a power law fitted through the largest sizes (time ~ dofs^a, ~ points^b), so
a user can predict a run; the committed output is results/benchmark_scaling.txt. The
machine is shared: read the exponents and ratios, not the seconds.

With ``--sweep``, the unbalance sweep alone on the dense and the banded route
(:mod:`optirotor.methods.banded`) at each size and the smallest point count, their ratio,
and the banded sweep's exponent in the point count at each size, which must stay linear
(the script fails when it passes 1.2).

``--roots`` adds the undamped synchronous roots at those sizes: the critical speed map
against bearing stiffness (51 values) and ``undamped_critical_speeds`` up to the speed
range's top, each on the dense QZ route and on the sparse route with its count
(optirotor/methods/sparse_roots.py), and their ratio.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import time
import tomllib
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import optirotor  # noqa: E402
from optirotor.methods import critical  # noqa: E402
from optirotor.methods.analysis import MAP_STIFFNESS_N_PER_M  # noqa: E402
from optirotor.methods.csmap import critical_speed_map  # noqa: E402
from optirotor.spec.loader import problem_from_dict  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
BASE = ROOT / "problems" / "jeffcott.toml"


def problem(elements: int, points: int):
    """The Jeffcott rotor with ``elements`` shaft elements and ``points`` sweep speeds."""
    data = tomllib.loads(BASE.read_text())
    data["rotor"]["shaft"][0]["elements"] = elements
    lo, hi = data["analysis"]["speed_range_hz"]
    data["analysis"]["speed_step_hz"] = (hi - lo) / (points - 1)
    return problem_from_dict(data, str(BASE), source=BASE)


def best(function, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def exponent(x: list[float], y: list[float]) -> float:
    """Slope of log y against log x through the two largest sizes' neighbours (least
    squares over the last three points, or all when fewer)."""
    x, y = np.log(x[-3:]), np.log(y[-3:])
    return float(np.polyfit(x, y, 1)[0])


def sweep_benchmark(elements: list[int], points: list[int], repeats: int) -> None:
    """Dense against banded unbalance sweep (the model's own route: an isotropic rotor's
    complex coordinates), and the banded cost's growth with the speed points."""
    from optirotor.methods.unbalance import unbalance_sweep

    warm = optirotor.assemble(problem(10, 2))  # first calls load LAPACK's banded routines
    unbalance_sweep(warm, np.linspace(0.0, 100.0, 5), banded=True)
    print("| elements | lateral dofs | sweep points | dense s | banded s | banded / dense |")
    print("|---|---|---|---|---|---|")
    for count in elements:
        p = problem(count, points[0])
        model = optirotor.assemble(p)
        grid = np.linspace(*p.analysis.speed_range_hz, points[0])
        dense = best(lambda m=model, g=grid: unbalance_sweep(m, g, banded=False), repeats)
        banded = best(lambda m=model, g=grid: unbalance_sweep(m, g, banded=True), repeats)
        print(f"| {count} | {model.lateral_dof_count} | {points[0]} | {dense:.3g} | "
              f"{banded:.3g} | {banded / dense:.3f} |", flush=True)
    if len(points) < 2:
        return
    print()
    for count in elements:
        model = optirotor.assemble(problem(count, 2))
        times = [best(lambda m=model, n=n: unbalance_sweep(m, np.linspace(0.0, 100.0, n),
                                                           banded=True), repeats)
                 for n in points]
        growth = exponent(points, times)
        print(f"{count} elements: banded sweep ~ points^{growth:.2f}")
        assert growth < 1.2, f"the banded sweep grows as points^{growth:.2f}, not linearly"


def roots_times(elements: int, repeats: int, dense: bool) -> tuple[float, float]:
    """(map s, undamped criticals s) of the ``elements``-element rotor on one route."""
    p = problem(elements, 500)
    model = optirotor.assemble(p)
    top_hz = p.analysis.speed_range_hz[1]
    default = critical.SPARSE_MIN_DOFS
    critical.SPARSE_MIN_DOFS = math.inf if dense else default
    try:
        return (best(lambda: critical_speed_map(p, MAP_STIFFNESS_N_PER_M, math.inf), repeats),
                best(lambda: critical.undamped_critical_speeds(model, top_hz), repeats))
    finally:
        critical.SPARSE_MIN_DOFS = default


def roots_table(sizes: list[int], repeats: int) -> None:
    """The dense and sparse routes of the undamped roots, side by side."""
    print("\n| elements | complex-coordinate dofs | map dense s | map sparse s | ratio "
          "| criticals dense s | criticals sparse s | ratio |")
    print("|---|---|---|---|---|---|---|---|")
    for elements in sizes:
        dense_map, dense_roots = roots_times(elements, repeats, dense=True)
        sparse_map, sparse_roots = roots_times(elements, repeats, dense=False)
        print(f"| {elements} | {2 * (elements + 1)} | {dense_map:.3g} | {sparse_map:.3g} | "
              f"{dense_map / sparse_map:.1f} | {dense_roots:.3g} | {sparse_roots:.3g} | "
              f"{dense_roots / sparse_roots:.1f} |", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, nargs="*", default=[10, 25, 50, 100, 200])
    parser.add_argument("--points", type=int, nargs="+", default=[500, 5000])
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--sweep", action="store_true",
                        help="time the unbalance sweep alone, dense against banded")
    parser.add_argument("--roots", type=int, nargs="*", default=[],
                        help="element counts for the dense/sparse undamped roots table")
    args = parser.parse_args()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True, cwd=ROOT).stdout.strip() or "unknown"
    roots = f" --roots {' '.join(map(str, args.roots))}" if args.roots else ""
    print(f"# bench_scaling (`python benchmarks/bench_scaling.py --elements "
          f"{' '.join(map(str, args.elements))} --points {' '.join(map(str, args.points))}"
          f"{' --sweep' if args.sweep else ''}{roots}`)")
    print(f"optirotor {optirotor.__version__} at {commit}, {time.strftime('%Y-%m-%d')}, "
          f"{os.cpu_count()} cores, one BLAS thread, best of {args.repeats}\n")
    if args.sweep:
        sweep_benchmark(args.elements, args.points, args.repeats)
        return
    if args.elements:
        analysis_table(args.elements, args.points, args.repeats)
    if args.roots:
        roots_table(args.roots, args.repeats)


def analysis_table(sizes: list[int], sweeps: list[int], repeats: int) -> None:
    """``analyze`` and the checks-only analysis at every size and sweep, with the fitted
    exponents."""
    print("| elements | lateral dofs | sweep points | analyze s | checks-only s |")
    print("|---|---|---|---|---|")
    rows = []
    for points in sweeps:
        for elements in sizes:
            p = problem(elements, points)
            dofs = optirotor.assemble(p).lateral_dof_count
            full = best(lambda p=p: optirotor.analyze(p), repeats)
            checks = best(lambda p=p: optirotor.analyze(p, scope="checks"), repeats)
            rows.append((elements, dofs, points, full, checks))
            print(f"| {elements} | {dofs} | {points} | {full:.3g} | {checks:.3g} |", flush=True)
    print()
    for points in sweeps:
        chosen = [r for r in rows if r[2] == points]
        dofs = [r[1] for r in chosen]
        print(f"{points} sweep points: analyze ~ dofs^{exponent(dofs, [r[3] for r in chosen]):.2f}"
              f", checks-only ~ dofs^{exponent(dofs, [r[4] for r in chosen]):.2f} "
              "(fit through the three largest models)")
    if len(sweeps) > 1:
        for elements in sizes:
            chosen = [r for r in rows if r[0] == elements]
            pts = [r[2] for r in chosen]
            print(f"{elements} elements: analyze ~ points^"
                  f"{exponent(pts, [r[3] for r in chosen]):.2f}")


if __name__ == "__main__":
    main()
