"""The optimisation result: DIR/optimization.json and DIR/optimized.toml."""

from __future__ import annotations

import os
import re
from pathlib import Path

from optirotor.results.files import json_text, write_text_atomic

SCHEMA = "optirotor.optimization/1"


def _checks(result) -> list[dict]:
    """Every field of each check (its id, and under api684 the AF and why)."""
    return [dict(c) for c in result.checks]


def to_dict(out: dict) -> dict:
    """Plain JSON data of :func:`optirotor.optimize.driver.optimize`'s answer."""
    statement, best = out["statement"], out["best"]
    variables = [{"target": t, "lower": s.lower, "upper": s.upper, "scaling":
                  "log" if s.log else "linear", "before": b, "after": a}
                 for t, s, b, a in zip(statement.targets, statement.scalings,
                                       out["before_values"], best["values"], strict=True)]
    runs = [{**{k: r[k] for k in ("start", "splits", "ipopt_status", "iterations", "hessian",
                                  "objective", "values", "nlp_feasible", "verified",
                                  "margins")},
             "verified_realised": r["verification"]["realised"]["with_reserve"],
             "rounds_on_tables": max(len(r["mapping"]) - 1, 0)}
            for r in out["runs"]]
    refused = {"design_refused": out["design_refused"]} if out.get("design_refused") else {}
    if out.get("stopped"):
        refused["stopped"] = {"reason": out["stopped"], "searches": len(out["runs"]),
                              "planned": out["planned"]}
    on_tables = best["verification"]["on_tables"]
    return {
        "schema": SCHEMA, "name": statement.problem.name,
        "status": "feasible" if out["feasible"] else "infeasible", **refused,
        "reserve": statement.reserve,
        "verification": best["verification"],
        **({"checks_after_data": _checks(best["data_result"]),
            "checks_after_realised": _checks(best["realised_result"]),
            "mapping": [dict(m) for m in best["mapping"]],
            "realisation_fit": realisation_fit(statement.problem)} if on_tables else {}),
        "objective": {"name": statement.objective, "after": best["objective"]},
        "ipopt_status": best["ipopt_status"], "iterations": best["iterations"],
        "hessian": best["hessian"],
        "model_evaluations": statement.evaluations,
        "analyses_on_tables": sum(len(r["mapping"]) for r in out["runs"]),
        "variables": variables,
        "checks_before": _checks(out["before"]), "checks_after": _checks(best["result"]),
        "critical_speeds_before_hz": out["before"].critical_speeds_hz,
        "critical_speeds_after_hz": best["result"].critical_speeds_hz,
        "violated_after": [c["name"] for c in best["result"].checks if not c["passed"]],
        "nlp_constraints_after": best["constraints"],
        "nlp_constraints_note": "g <= 0: per band W_n/min - 1 + margin_below + 1e-8 and "
                                "1 + margin_above - W_(n+1)/max + 1e-8 (undamped criticals, "
                                "or damped after a switch; W_n/min stands for the smooth "
                                "maximum ln(sum_k exp(rho W_k/min)) / rho over W_1..W_n and "
                                "W_(n+1)/max for the smooth minimum over W_(n+1)..., rho 300: "
                                "the critical itself unless others lie within ~10 % of it; "
                                "+ t, the margin, for max_margin; a "
                                "critical the damped search lost: top/min - 1 + margin_below; "
                                "a vanished W_(n+1) row: -1), then per force limit force/cap "
                                "- 1 + 1e-7 per speed (and force/cap - s per speed for "
                                "min_peak_force), then min_log_dec + 1e-7 - log dec per mode "
                                "in range",
        "nlp_margins_after": best["margins"],
        "starts": runs,
        "local_optima": [{"objective": r["objective"], "values": r["values"]}
                         for r in out["local_optima"]],
        "history": [{k: h[k] for k in ("iteration", "objective", "violation")}
                    for h in best["history"]],
    }


def realisation_fit(problem) -> dict:
    """Per realised support and direction: the fit's modes and its K_D misfit against the
    table, over the whole table (the realisation's report) and over the analysis speed
    range (relative, |K_D,fit - K_D| / |K_D| line by line: max and rms)."""
    from optirotor.supports.realisation import dynamic_stiffness_error

    fits = {}
    for s in problem.supports:
        if s.tables is None or s.structure is None:
            continue
        fits[s.name] = {"modes": s.realisation["modes"]}
        for axis, structure, table in zip("xy", s.structure, s.tables, strict=True):
            report = s.realisation[axis]
            error = dynamic_stiffness_error(structure, table, problem.analysis.speed_range_hz)
            fits[s.name][axis] = {
                "natural_hz": report["natural_hz"],
                "residual_mode_hz": report["residual_mode_hz"],
                "kd_relative_error_max": report["kd_relative_error_max"],
                "kd_relative_error_rms": report["kd_relative_error_rms"],
                "kd_relative_error_max_in_range": error.max,
                "kd_relative_error_rms_in_range": error.rms,
                "speed_range_hz": list(problem.analysis.speed_range_hz)}
    return fits


def relocated(text: str, source_dir: Path, directory: Path) -> str:
    """The problem text with every data-file path (``file = "..."`` of a support table,
    relative to the problem file) made relative to ``directory`` instead, so the written
    problem loads where it is written (:func:`save` writes optimized.toml through it; an
    absolute path is left as it is). Public: any writer of a problem file into another
    folder needs it, and it is checked on its own."""
    import re

    def move(match: re.Match) -> str:
        path = Path(match.group(2))
        if path.is_absolute():
            return match.group(0)
        moved = os.path.relpath((source_dir / path).resolve(), directory.resolve())
        return f'{match.group(1)}"{Path(moved).as_posix()}"'

    return re.sub(r'(\bfile\s*=\s*)"([^"]+)"', move, text)


REALISATION_LINE = re.compile(r"^(\s*)(realisation_modes\s*=\s*\d+)[ \t]*(#.*)?$", re.MULTILINE)
JUDGED_NOTE = ("# the design is judged on the tables (optirotor optimize verified it there); "
               "restore to search on the fit")


def judged_on_tables(toml: str) -> str:
    """The written design with each ``realisation_modes`` line commented out, so that
    `check`, `analyze` and `report` of it judge it on the measured tables, as the optimiser
    verified it (the realisation was only the search's means)."""
    return REALISATION_LINE.sub(lambda m: f"{m.group(1)}# {m.group(2)}  {JUDGED_NOTE}", toml)


def refusal(toml: str, directory: Path, values: dict[str, float],
            problem=None) -> str | None:
    """Why the loader refuses the written design ``toml`` as a problem file (loaded from a
    temporary file in ``directory``, where its table paths point from), or does not read back
    ``values``; None when it is a valid problem with exactly those values. A design is only
    reported feasible when it is a problem file the tool itself accepts.

    ``problem``: the problem the values were set on, needed when a target is a scale (a
    written file holds the scaled coefficients and its own scale is 1, so the coefficients
    are compared with those of ``problem`` at the values,
    :func:`~optirotor.optimize.design.target_reading`)."""
    import tempfile

    from optirotor.optimize.design import target_reading, with_values
    from optirotor.spec.targets import SCALES

    scaled = [t for t in values if t.rpartition(".")[2] in SCALES]
    if scaled and problem is None:
        raise TypeError(f"refusal: {', '.join(scaled)} need the problem the values were set on")
    expected = None if problem is None else with_values(problem, list(values),
                                                        list(values.values()))
    from optirotor.spec.errors import ProblemError
    from optirotor.spec.loader import load_problem

    handle, name = tempfile.mkstemp(suffix=".toml", prefix=".check-", dir=directory)
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as file:
            file.write(toml)
        # its tables were accepted when the problem was loaded; they have only moved relative
        design = load_problem(name, allow_outside_tables=True)
    except ProblemError as exc:
        return f"the loader refuses the design: {exc}".replace(name, "optimized.toml")
    finally:
        os.unlink(name)
    wrong = [t for t, v in values.items() if target_reading(design, t) !=
             (float(v) if expected is None else target_reading(expected, t))]
    return f"the written design does not read back {', '.join(wrong)}" if wrong else None


def check_can_save(problem, directory: str | Path) -> None:
    """Refuse, before a search, what would make :func:`save` fail after it: an output
    location that is a file, lies under a file or cannot be created or written, and a
    problem text the writer cannot write the design into (its start values are written as
    a trial). ProblemError naming the location or the problem file."""
    from optirotor.optimize.design import get_value
    from optirotor.spec.errors import ProblemError
    from optirotor.spec.writer import with_values

    directory = Path(directory)
    existing = directory
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent  # the folder is made by save(), not here
    if not existing.is_dir():
        what = "is a file" if existing == directory else f"lies under the file {existing}"
        raise ProblemError(f"cannot be the output folder: it {what}; give a folder",
                           str(directory))
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ProblemError(f"cannot be the output folder: {existing} is not writable",
                           str(directory))
    source = problem.source
    if source is None:
        return
    targets = [v.target for v in problem.optimize.variables]
    try:
        with_values(Path(source).read_text(encoding="utf-8"),
                    {t: get_value(problem, t) for t in targets}, str(source))
    except ValueError as exc:
        raise ProblemError(f"the optimised design could not be written into this file "
                           f"({exc})", str(source)) from None


def save(out: dict, directory: str | Path) -> tuple[Path, Path]:
    """DIR/optimized.toml (the problem with the best design written in),
    DIR/optimization.json, and the analyses DIR/analysis_before.json and
    DIR/analysis_after.json (docs/results.md)."""
    from optirotor.spec.writer import with_values

    statement = out["statement"]
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    source = statement.problem.source
    toml_path, json_path = directory / "optimized.toml", directory / "optimization.json"
    text = Path(source).read_text()
    values = dict(zip(statement.targets, out["best"]["values"], strict=True))
    toml = relocated(with_values(text, values, str(source)), Path(source).parent, directory)
    if out["best"]["verification"]["on_tables"]:
        toml = judged_on_tables(toml)
    refused = refusal(toml, directory, values, statement.problem)
    if refused:
        out["feasible"], out["design_refused"] = False, refused
    write_text_atomic(json_path, json_text(to_dict(out), "optimization.json"))  # first
    write_text_atomic(toml_path, toml)
    # the analyses before and after, so figures and reports need no recomputation
    for name, result in (("before", out["before"]), ("after", out["best"]["result"])):
        result.save(directory / f"analysis_{name}.json")
    return toml_path, json_path
