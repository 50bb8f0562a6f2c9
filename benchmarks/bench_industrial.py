"""The industrial rotor's analysis, stage by stage, in one run.

    python benchmarks/bench_industrial.py

problems/compressor_tilting_pad.toml (216 lateral dofs, anisotropic tilting-pad bearings
and seals given against speed, so every speed is a model of its own): the wall time of
each stage of the full ``analyze`` (from its progress callback), of the checks-only
analysis (what ``check`` and the optimiser's verification run), and of the critical-speed
search by its fast route (secants from the seeds at rest, verified by counts) against the
count-verified scan, with the criticals both give; the cost of one dense eigen-solve of
the state matrix (with and without vectors) for scale; and an optimisation of its bearings'
stiffness and damping scales, with what one evaluation of the criticals costs continued
from a nearby point against searched afresh. One BLAS thread; the committed
output is results/benchmark_industrial.txt. The machine is shared: read the ratios.
"""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402

import optirotor  # noqa: E402
from optirotor.methods.critical import critical_speeds, scan_critical_speeds  # noqa: E402
from optirotor.methods.forward import ForwardModes  # noqa: E402
from optirotor.methods.statespace import StateSpace  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PROBLEM = ROOT / "problems" / "compressor_tilting_pad.toml"


def timed(function):
    start = time.perf_counter()
    value = function()
    return value, time.perf_counter() - start


def stages(problem) -> tuple[list[tuple[str, float]], float]:
    """(stage, seconds) of the full analysis in order, and its total."""
    marks = []
    _, total = timed(lambda: optirotor.analyze(
        problem, progress=lambda stage: marks.append((stage, time.perf_counter()))))
    end = marks[0][1] + total if marks else 0.0
    ends = [t for _, t in marks[1:]] + [end]
    return [(name, stop - start) for (name, start), stop in zip(marks, ends, strict=True)], total


def solves(function) -> tuple[object, float, int]:
    """``function()``'s value, wall time and how many models at a speed it solved (each an
    eigen-solve of the state matrix: ForwardModes builds one per speed it is asked at)."""
    count = [0]
    built = ForwardModes._state

    def counted(self, speed_hz):
        count[0] += 1
        return built(self, speed_hz)

    ForwardModes._state = counted
    try:
        value, seconds = timed(function)
    finally:
        ForwardModes._state = built
    return value, seconds, count[0]


def main() -> None:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip() or "unknown"
    problem = optirotor.load_problem(PROBLEM)
    model = optirotor.assemble(problem)
    settings = problem.analysis
    lateral = model.dofs.size
    print("# bench_industrial (`python benchmarks/bench_industrial.py`)")
    print(f"optirotor {optirotor.__version__} at {commit}, {time.strftime('%Y-%m-%d')}, "
          f"{os.cpu_count()} cores, one BLAS thread, one run of each")
    print(f"problem: {PROBLEM.relative_to(ROOT)}, {lateral} dofs, "
          f"{len(problem.bearings)} bearings and {len(problem.seals)} seals given against "
          f"speed, {len(settings.campbell_speeds_hz)} Campbell speeds")
    state = StateSpace(model.at_frequency(100.0))
    S = state.S0 + 2 * np.pi * 100.0 * state.S1
    _, eig_s = timed(lambda: scipy.linalg.eig(S, check_finite=False))
    _, eigvals_s = timed(lambda: scipy.linalg.eigvals(S, check_finite=False))
    print(f"one dense eigen-solve of the {S.shape[0]}-state matrix: {eig_s:.3f} s with "
          f"vectors, {eigvals_s:.3f} s eigenvalues alone")
    print()
    rows, total = stages(problem)
    print("| stage of the full analyze | s | share |")
    print("|---|---|---|")
    for name, seconds in rows:
        print(f"| {name} | {seconds:.2f} | {100 * seconds / total:.0f} % |")
    print(f"| whole analyze | {total:.2f} | 100 % |")
    _, checks = timed(lambda: optirotor.analyze(problem, scope="checks"))
    print(f"\nchecks-only analysis: {checks:.2f} s ({total / checks:.1f}x less than the full)")
    args = (model, settings.speed_range_hz, settings.speed_step_hz)
    (fast, _), fast_s, fast_n = solves(lambda: critical_speeds(*args))
    (scanned, _), scan_s, scan_n = solves(lambda: scan_critical_speeds(*args))
    a = np.array([c.speed_hz for c in fast])
    b = np.array([c.speed_hz for c in scanned])
    same = len(a) == len(b) and bool(np.allclose(a, b, rtol=1e-8))
    print(f"critical speeds: fast route {fast_s:.2f} s ({fast_n} models at a speed solved), "
          f"count-verified scan {scan_s:.2f} s ({scan_n}): "
          f"{scan_s / fast_s:.1f}x; criticals {np.round(a, 4).tolist()} Hz, the scan's "
          f"{'the same' if same else np.round(b, 4).tolist()}"
          + (f" (largest relative difference {np.max(np.abs(a / b - 1)):.1e})" if same else ""))

    optimisation(problem)


DESIGN = """
[optimize]
objective = "min_peak_force"
""" + "".join(f"""
[[optimize.variable]]
target = "bearing.{name}.{quantity}"
lower = 0.5
upper = 2.0
""" for name in ("B1", "B2") for quantity in ("k_scale", "c_scale"))
"""The compressor's two tilting-pad bearings' stiffness and damping scales, each in
[0.5, 2]: the lowest peak bearing force with its API 684 margins and log-decrement floor."""


def optimisation(problem) -> None:
    """The compressor's bearing scales optimised (one start), and what one evaluation of its
    criticals costs continued from a point 5 % away against searched afresh."""
    from optirotor.optimize.driver import optimize
    from optirotor.optimize.sensitivity import tracked_forward_criticals
    from optirotor.optimize.statement import start_point, transcribe
    from optirotor.spec.loader import load_problem

    path = PROBLEM.with_name(".bench_compressor_design.toml")
    path.write_text(PROBLEM.read_text() + DESIGN)
    try:
        design = load_problem(path)
        out, seconds = timed(lambda: optimize(design))
    finally:
        path.unlink()
    best = out["best"]
    peak, start = (max(c["value"] for c in result.checks if c["kind"] == "bearing_force")
                   for result in (best["result"], out["before"]))
    print(f"\noptimize, 4 bearing scales (min_peak_force, one start, with the full analyses "
          f"of the start and the design): {seconds:.1f} s, "
          f"{'verified' if out['feasible'] else 'NOT verified'}, {best['iterations']} Ipopt "
          f"iterations, {out['statement'].evaluations} evaluations of the criticals; scales "
          f"{np.round(best['values'], 3).tolist()}, peak bearing force {peak:.0f} N (start "
          f"{start:.0f} N)")
    statement = transcribe(design)
    values = statement.values(start_point(statement))
    args = (statement.model, values, statement.search_top_hz(),
            problem.analysis.speed_step_hz)
    (_, _, track), searched = timed(lambda: tracked_forward_criticals(*args))
    moved = (values * 1.05,) + args[2:]
    _, continued = timed(lambda: tracked_forward_criticals(statement.model, *moved, track))
    print(f"one evaluation of the criticals and their derivatives: searched {searched:.2f} s, "
          f"continued from a point 5 % away {continued:.3f} s: {searched / continued:.0f}x")


if __name__ == "__main__":
    main()
