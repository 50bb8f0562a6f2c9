"""`optirotor report`: one self-contained HTML file from saved results (no recomputation).

The source is an analysis result file (``optirotor analyze --json``), a directory written
by ``optirotor optimize --out`` (optimization.json, analysis_before.json,
analysis_after.json), or a problem file (analysed once, then reported from that result).
Figures are PNGs embedded as data URIs, so the file opens without a network; with
``figures=FORMAT`` each is also written beside the report (png, svg or pdf).
"""

from __future__ import annotations

import base64
import html
import io
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from optirotor.reporting.checks import _cells
from optirotor.results.analysis import AnalysisResult
from optirotor.results.naming import file_stem
from optirotor.spec.errors import ProblemError

FIGURE_FORMATS = ("png", "svg", "pdf")
STYLE = """body{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}
h1{border-bottom:2px solid #888}h2{margin-top:1.6em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #bbb;padding:3px 8px;
text-align:right}td:first-child,th:first-child{text-align:left}.FAIL{color:#b00;
font-weight:bold}.PASS{color:#070}img{max-width:100%;display:block;margin:0.5em 0}
.note{color:#555;font-size:90%}"""


@dataclass
class Source:
    """What a report is made from."""

    result: AnalysisResult
    """The analysis reported (the optimised design's, for an optimisation)."""
    before: AnalysisResult | None = None
    optimization: dict | None = None
    origin: str = ""
    figures: list[tuple[str, str, object]] = field(default_factory=list)


def load_source(path: str | Path) -> Source:
    """A result file, an optimisation directory or a problem file, as a report source."""
    path = Path(path)
    if path.is_dir():
        needed = [path / n for n in ("optimization.json", "analysis_before.json",
                                     "analysis_after.json")]
        missing = [p.name for p in needed if not p.exists()]
        if missing:
            raise ProblemError(f"not an optimisation directory: {', '.join(missing)} missing "
                               "(written by optirotor optimize --out DIR)", str(path))
        optimisation, before, after = needed
        rerun = ("the directory's analyses must be full ones: write it again with optirotor "
                 "optimize --out DIR (it runs the full analysis of both designs)")
        again = "write the directory again with optirotor optimize --out DIR"
        return Source(_full(_read(after, AnalysisResult.load, again), after, rerun),
                      _full(_read(before, AnalysisResult.load, again), before, rerun),
                      _read(optimisation, _json, again), str(path))
    if path.suffix == ".toml":
        import optirotor

        return Source(optirotor.analyze(optirotor.load_problem(path)), origin=str(path))
    result = _read(path, AnalysisResult.load,
                   "give a result JSON, an optimisation directory or a problem TOML")
    return Source(_full(result, path, "report from a full result (optirotor analyze --json)"),
                  origin=str(path))


def _json(path: Path) -> dict:
    value = json.loads(path.read_text(encoding="utf-8"))
    if not isinstance(value, dict):
        raise ValueError(f"a JSON {type(value).__name__}, not an object")
    return value


def _read(path: Path, load: Callable[[Path], object], remedy: str):
    """``load(path)``; a file that cannot be read or parsed is refused with a ProblemError
    naming it, ``remedy`` said."""
    try:
        return load(path)
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        # TypeError/AttributeError: valid JSON of the wrong shape (e.g. a list)
        raise ProblemError(f"not an optirotor result file ({exc}); {remedy}",
                           str(path)) from None


def _full(result: AnalysisResult, path: Path, remedy: str) -> AnalysisResult:
    """``result``, refused when it is not a full analysis (no Campbell diagram, no maps:
    nothing to draw them from) with ``remedy`` said."""
    if result.scope != "full":
        raise ProblemError(f"a {result.scope!r}-only analysis (it lacks "
                           f"{', '.join(result.extras.get('skipped', []))}); {remedy}",
                           str(path))
    return result


def _figures(source: Source) -> list[tuple[str, str, object]]:
    """(section, caption, Figure) in report order, drawn from the saved results."""
    from optirotor import plotting

    r = source.result
    out = [("Model", "Shaft segments, disks, bearings and supports", plotting.geometry_figure(r))
           ] if "segments" in r.extras.get("model", {}) else []  # older results lack it
    if "support_tables" in r.extras:
        out.append(("Supports", "Dynamic stiffness of each tabulated support (magnitude and "
                    "phase) with its static value", plotting.dynamic_stiffness_figure(r)))
    out.append(("Campbell diagram", "Damped natural frequencies, 1X, critical speeds and "
                "operating bands", plotting.campbell_figure(r)))
    for key, what in (("critical_speed_map", "bearing"), ("support_critical_speed_map",
                                                            "support")):
        if key in r.extras:
            out.append(("Critical speed maps", f"Undamped critical speed map over {what} "
                        "stiffness, the actual stiffness marked",
                        plotting.critical_speed_map_figure(r, key)))
    top = r.unbalance_response["frequency_hz"][-1]
    out.append(("Mode shapes", f"Mode shapes at rest of the modes up to {top:g} Hz (the "
                "speed range)", plotting.mode_shapes_figure(r, max_hz=top)))
    out.append(("Unbalance response", "Amplitude and phase at disks and journals",
                plotting.response_phase_figure(r)))
    out.append(("Bearing forces", "Bearing force amplitudes against their caps",
                plotting.bearing_forces_figure(r)))
    if source.before is not None:
        out += [("Before and after", "Campbell diagram before and after",
                 plotting.design_campbell_figure(source.before, r)),
                ("Before and after", "Unbalance response and bearing forces before (dotted) "
                 "and after (solid)", plotting.design_response_figure(source.before, r)),
                ("Optimisation history", "Objective and constraint violation per Ipopt "
                 "iteration", plotting.history_figure(source.optimization))]
    return out


def _png(figure) -> str:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=100)
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def _text(value) -> str:
    """Any value from a problem or result file as HTML text: escaped, whatever its type
    (a crafted result file can put markup in any field)."""
    return html.escape(str(value), quote=True)


def _check_rows(checks: list[dict]) -> str:
    rows = ["<tr><th>check</th><th>value</th><th>required</th><th>margin left</th>"
            "<th>result</th></tr>"]
    for c in checks:
        value, required, left = (_text(cell) for cell in _cells(c))
        verdict = "PASS" if c["passed"] else "FAIL"
        note = f"<br><span class='note'>{_text(c['note'])}</span>" if c.get("note") else ""
        rows.append(f"<tr><td>{_text(c['name'])}{note}</td><td>{value}</td><td>{required}"
                    f"</td><td>{left}</td><td class='{verdict}'>{verdict}</td></tr>")
    return "<table>" + "".join(rows) + "</table>"


def _summary(source: Source) -> str:
    r = source.result
    model = r.extras.get("model", {})
    crit = ", ".join(f"{c:.2f} Hz" for c in r.critical_speeds_hz) or "none"
    supports = ", ".join(f"{_text(s['name'])} ({_text(s['kind'])})"
                         for s in model.get("supports", []))
    parts = [f"<table><tr><td>lateral dofs</td><td>{_text(r.dof)}</td></tr>"
             f"<tr><td>element</td><td>{_text(model.get('element', '?'))}</td></tr>"
             f"<tr><td>shaft elements / nodes</td><td>{_text(model.get('elements', '?'))} / "
             f"{len(model.get('nodes_z_m', []))}</td></tr>"
             f"<tr><td>supports</td><td>{supports}</td></tr>"
             f"<tr><td>forward critical speeds</td><td>{_text(crit)}</td></tr>"
             f"<tr><td>all checks</td><td class='{'PASS' if r.passed else 'FAIL'}'>"
             f"{'PASS' if r.passed else 'FAIL'}</td></tr></table>"]
    for warning in r.extras.get("warnings", []):
        parts.append(f"<p class='note'>warning: {_text(warning)}</p>")
    return "".join(parts)


def _optimisation(source: Source) -> str:
    o = source.optimization
    rows = ["<tr><th>variable</th><th>lower</th><th>upper</th><th>before</th><th>after</th>"
            "</tr>"] + [f"<tr><td>{_text(v['target'])}</td><td>{v['lower']:.4g}</td>"
                        f"<td>{v['upper']:.4g}</td><td>{v['before']:.6g}</td>"
                        f"<td>{v['after']:.6g}</td></tr>" for v in o["variables"]]
    return (f"<p>Status <b class='{'PASS' if o['status'] == 'feasible' else 'FAIL'}'>"
            f"{_text(o['status'])}</b>; Ipopt: {_text(o['ipopt_status'])}, "
            f"{_text(o['iterations'])} iterations, {_text(o['model_evaluations'])} model "
            f"evaluations; objective {_text(o['objective']['name'])} = "
            f"{o['objective']['after']:.6g}.</p>"
            "<table>" + "".join(rows) + "</table><h3>Checks before</h3>"
            + _check_rows(o["checks_before"]))


def build_report(source: Source) -> str:
    """The HTML text of a report."""
    r = source.result
    title = f"optirotor report: {r.name}"
    body = [f"<h1>{html.escape(title)}</h1>",
            f"<p class='note'>from {html.escape(source.origin)}; figures drawn from the saved "
            "results</p>", "<h2>Summary</h2>", _summary(source), "<h2>Margins</h2>",
            _check_rows(r.checks)]
    if source.optimization is not None:
        body += ["<h2>Optimisation</h2>", _optimisation(source)]
    section = None
    source.figures = _figures(source)
    for name, caption, figure in source.figures:
        if name != section:
            body.append(f"<h2>{html.escape(name)}</h2>")
            section = name
        body.append(f"<figure><img alt='{html.escape(caption)}' src='data:image/png;base64,"
                    f"{_png(figure)}'><figcaption>{html.escape(caption)}</figcaption></figure>")
    return (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>"
            f"{html.escape(title)}</title><style>{STYLE}</style></head><body>"
            + "\n".join(body) + "</body></html>\n")


def write_report(path_in: str | Path, out: str | Path, figures: str | None = None) -> Path:
    """Build the report of ``path_in`` and write it to ``out`` (atomically); with
    ``figures`` (png, svg or pdf) also write each figure beside it."""
    from optirotor.results.files import write_text_atomic

    if figures is not None and figures not in FIGURE_FORMATS:
        raise ProblemError(f"figure format {figures!r}: valid are {', '.join(FIGURE_FORMATS)}",
                           str(out))
    source = load_source(path_in)
    text = build_report(source)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out, text)
    if figures:
        for i, (_, caption, figure) in enumerate(source.figures, 1):
            stem = file_stem(caption.lower(), 40)
            figure.savefig(out.with_name(f"{out.stem}_{i:02d}_{stem}.{figures}"), dpi=110)
    return out
