"""Figures from saved results (no recomputation). Imported lazily; every function returns a
matplotlib Figure and works on an AnalysisResult loaded from JSON."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from optirotor.results.analysis import AnalysisResult

WHIRL_STYLE = {"forward": ("tab:blue", "-"), "backward": ("tab:red", "--"),
               "mixed": ("tab:gray", ":")}


def _figure(size=(7.0, 4.5)):
    from matplotlib.figure import Figure

    figure = Figure(figsize=size, layout="constrained")
    return figure, figure.add_subplot()


def _two_panels(size=(7.0, 6.0)):
    """A figure with two panels sharing the x axis."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=size, layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True)
    return figure, top, bottom


def _finish_two_panels(figure, top, bottom, top_label: str, bottom_label: str, x_label: str,
                       title: str, legend_columns: int = 1):
    """Axis labels, title, grids and legends of a two-panel figure; returns the figure."""
    top.set_ylabel(top_label)
    bottom.set_ylabel(bottom_label)
    bottom.set_xlabel(x_label)
    top.set_title(title)
    for ax in (top, bottom):
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8 if legend_columns == 1 else 7, ncol=legend_columns)
    return figure


def campbell_figure(result: AnalysisResult, title: str | None = None) -> Figure:
    """Damped natural frequencies against speed by mode track, the 1X line, the critical
    speeds and the operating bands (if the result's checks name any)."""
    figure, ax = _figure()
    c = result.campbell
    speed_hz = np.array(c.speed_rpm) / 60.0
    tracks: dict[int, list[tuple[float, float, str]]] = {}
    for s, freqs, whirls, ids in zip(speed_hz, c.damped_hz, c.whirl, c.track, strict=True):
        for f, w, t in zip(freqs, whirls, ids, strict=True):
            tracks.setdefault(t, []).append((s, f, w))
    seen = set()
    for points in tracks.values():
        s, f, w = zip(*points, strict=True)
        whirl = max(set(w), key=w.count)
        color, style = WHIRL_STYLE[whirl]
        ax.plot(np.array(s) * 60, f, style, color=color, marker=".",
                label=whirl if whirl not in seen else None)
        seen.add(whirl)
    top = max(speed_hz.max(), max(result.critical_speeds_hz, default=0.0)) * 1.05
    ax.plot([0, top * 60], [0, top], "k-", lw=1, label="1X")
    for i, critical in enumerate(result.critical_speeds_hz):
        ax.plot(critical * 60, critical, "o", mfc="none", mec="k", ms=9,
                label="critical speed" if i == 0 else None)
        ax.annotate(f"{critical:.1f} Hz", (critical * 60, critical), textcoords="offset points",
                    xytext=(6, -12), fontsize=8)
    for band in result.extras.get("operating_bands", []):
        ax.axvspan(band["min_hz"] * 60, band["max_hz"] * 60, color="tab:orange", alpha=0.15,
                   label=f"band {band['name']}")
    ax.set_xlim(0, top * 60)
    ymax = max(max(row) for row in c.damped_hz if row)
    ax.set_ylim(0, min(ymax, 3 * top) * 1.05)
    ax.set_xlabel("rotor speed (rpm)")
    ax.set_ylabel("damped natural frequency (Hz)")
    ax.set_title(title or f"Campbell diagram: {result.name}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    return figure


def unbalance_figure(result: AnalysisResult) -> Figure:
    """Unbalance response (orbit major semi-axis) at disks and journals, log scale, with the
    bearing forces on a second panel."""
    figure, top, bottom = _two_panels()
    u, b = result.unbalance_response, result.bearing_forces
    for name, amplitude in u["amplitude_m"].items():
        top.semilogy(u["frequency_hz"], np.array(amplitude) * 1e6, label=name)
    for name, force in b["amplitude_n"].items():
        bottom.semilogy(b["frequency_hz"], force, label=name)
    for critical in result.critical_speeds_hz:
        for ax in (top, bottom):
            ax.axvline(critical, color="k", lw=0.6, ls=":")
    return _finish_two_panels(figure, top, bottom, "response, major semi-axis (µm)",
                              "bearing force amplitude (N)", "speed = excitation frequency (Hz)",
                              f"Unbalance response: {result.name}")


SUPPORT_CURVE_COLORS = ("tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan",
                        "tab:gray")
"""Colours of the supports' Re K_D(f) curves (the map's modes take the first four)."""


def critical_speed_map_figure(result: AnalysisResult, key: str = "critical_speed_map") -> Figure:
    """Undamped forward critical speeds against bearing (or, with
    ``key="support_critical_speed_map"``, support) stiffness, log-log, with the problem's
    actual stiffness marked.

    A support map of tabulated supports also draws each support's Re K_D(f) (x solid, y
    dashed when it differs) in the same axes: x = Re K_D(f), y = f. Where it meets a map
    curve, that K_D makes a critical (exactly only when every support has the same K_D);
    parts with Re K_D <= 0 cannot be drawn on the log axis and are omitted."""
    data = result.extras[key]
    curves = data.get("dynamic_stiffness_curves", {})
    figure, ax = _figure((7.5, 5.0)) if curves else _figure()
    k = np.array(data["stiffness_n_per_m"])
    rows = data["critical_speeds_hz"]
    for mode in range(max(len(r) for r in rows)):
        values = np.array([r[mode] if len(r) > mode else np.nan for r in rows])
        ax.loglog(k, values, "-", label=f"mode {mode + 1}")
    if curves:
        _dynamic_stiffness_curves(ax, curves, k)
    marks: dict[float, list[str]] = {}  # names sharing one stiffness share one label
    for name, (kxx, _kyy) in data["actual_stiffness_n_per_m"].items():
        marks.setdefault(kxx, []).append(f"{name} static" if name in curves else name)
    for kxx, names in marks.items():
        ax.axvline(kxx, color="k", ls="--", lw=0.8)
        ax.annotate(", ".join(names), (kxx, ax.get_ylim()[0]), rotation=90, fontsize=8,
                    xytext=(3, 5), textcoords="offset points")
    held = f"; supports held at {data['supports_at']}" if "supports_at" in data else ""
    ax.set_xlabel(f"{data['parameter']} stiffness, all {data['parameter']}s (N/m){held}",
                  fontsize=9 if held else None)
    ax.set_ylabel("undamped forward critical speed (Hz)")
    ax.set_title(f"Undamped critical speed map: {result.name}")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, title="Re K_D <= 0 omitted (log axis);\ncrossings exact only if all "
              "supports\nhave the same K_D" if curves else None, title_fontsize=7)
    return figure


def _dynamic_stiffness_curves(ax, curves: dict, map_stiffness: np.ndarray) -> None:
    """Draw Re K_D(f) of every support (positive parts) as x = stiffness, y = frequency, one
    colour per support (supports with identical curves share one), keeping the axes to the
    map's stiffness range and its frequencies."""
    ylim = ax.get_ylim()
    groups: dict[tuple, list[str]] = {}
    for name, curve in curves.items():
        key = tuple(tuple(curve[k]) for k in ("frequency_hz", "real_n_per_m_x",
                                              "real_n_per_m_y"))
        groups.setdefault(key, []).append(name)
    for i, ((f, x, y), names) in enumerate(groups.items()):
        color = SUPPORT_CURVE_COLORS[i % len(SUPPORT_CURVE_COLORS)]
        f, same = np.array(f), x == y
        for values, style, axis in ((x, "-", "x"), (y, "--", "y")):
            if axis == "y" and same:
                continue
            values = np.array(values)
            positive = np.where((values > 0) & (f > 0), values, np.nan)
            ax.loglog(positive, f, style, color=color, lw=2.0, alpha=0.8,
                      label=f"{', '.join(names)} Re K_D(f)" + ("" if same else f", {axis}"))
    ax.set_xlim(map_stiffness.min(), map_stiffness.max())
    ax.set_ylim(ylim)


def mode_shapes_figure(result: AnalysisResult, count: int = 6,
                       max_hz: float | None = None) -> Figure:
    """Zero-speed undamped mode shapes (x and y displacement, real parts) along the shaft:
    the lowest ``count``, or with ``max_hz`` those up to that frequency (the modes in the
    speed range)."""
    from optirotor.results.modal import ModalResult

    modes = ModalResult.from_dict(result.extras["zero_speed_modes"])
    figure, ax = _figure()
    z = np.array(modes.nodes_z)
    last = min(count * 2, len(modes.natural_hz)) if max_hz is None else \
        max(2, sum(f <= max_hz for f in modes.natural_hz))
    for k in range(0, last, 2):  # one of each whirl pair
        shape = (modes.shape_x[k]
                 if np.abs(modes.shape_x[k]).max() >= np.abs(modes.shape_y[k]).max()
                 else modes.shape_y[k])
        real = np.real(shape * np.exp(-1j * np.angle(shape[np.argmax(np.abs(shape))])))
        ax.plot(z, real / np.abs(real).max(), marker=".", label=f"{modes.natural_hz[k]:.1f} Hz")
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xlabel("axial position (m)")
    ax.set_ylabel("normalised lateral displacement")
    ax.set_title(f"Mode shapes at rest (undamped): {result.name}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return figure


def dynamic_stiffness_figure(result: AnalysisResult) -> Figure:
    """|K_D| (log) and phase of every tabulated support (x direction), with the static value."""
    figure, top, bottom = _two_panels()
    for name, axes in result.extras["support_tables"].items():
        table = axes["x"]
        f = np.array(table["frequency_hz"])
        kd = np.array(table["real"]) + 1j * np.array(table["imag"])
        line, = top.semilogy(f, np.abs(kd), label=f"{name} |K_D|")
        top.axhline(abs(kd[0]), color=line.get_color(), ls=":", lw=1,
                    label=f"{name} static {abs(kd[0]):.3g} N/m")
        bottom.plot(f, np.degrees(np.angle(kd)), color=line.get_color(), label=name)
    return _finish_two_panels(figure, top, bottom, "|K_D| (N/m)", "phase of K_D (deg)",
                              "frequency (Hz)", f"Support dynamic stiffness: {result.name}")


def campbell_comparison_figure(static: AnalysisResult, dynamic: AnalysisResult) -> Figure:
    """Forward damped frequencies with static support stiffness and with K_D at the running
    speed (the literature's figure), the 1X line and both sets of critical speeds."""
    from optirotor.results.modal import CampbellResult

    figure, ax = _figure((7.5, 5.0))
    running = CampbellResult.from_dict(dynamic.extras["campbell_running_speed_kd"])
    for diagram, color, label in ((static.campbell, "tab:gray", "static support stiffness"),
                                  (running, "tab:blue", "K_D at the running speed")):
        speed = np.array(diagram.speed_rpm)
        points: dict[int, list] = {}
        for s, freqs, whirls, ids in zip(speed, diagram.damped_hz, diagram.whirl, diagram.track,
                                         strict=True):
            for f, w, t in zip(freqs, whirls, ids, strict=True):
                if w == "forward":
                    points.setdefault(t, []).append((s, f))
        for i, pts in enumerate(points.values()):
            s, f = zip(*pts, strict=True)
            ax.plot(s, f, "-", marker=".", color=color, label=label if i == 0 else None)
    top = max(np.max(static.campbell.speed_rpm) / 60.0, 1.0)
    ax.plot([0, top * 60], [0, top], "k-", lw=1, label="1X")
    for result, marker, label in ((static, "s", "critical, static"),
                                  (dynamic, "o", "critical, K_D")):
        for i, c in enumerate(result.critical_speeds_hz):
            ax.plot(c * 60, c, marker, mfc="none", mec="k", ms=8, label=label if i == 0 else None)
    ax.set_xlim(0, top * 60)
    ax.set_ylim(0, top * 1.1)
    ax.set_xlabel("rotor speed (rpm)")
    ax.set_ylabel("forward damped natural frequency (Hz)")
    ax.set_title(f"Campbell diagram, static vs dynamic support stiffness: {dynamic.name}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    return figure


def response_comparison_figure(static: AnalysisResult, dynamic: AnalysisResult,
                               labels: tuple[str, str] = ("static", "K_D"),
                               title: str | None = None) -> Figure:
    """Unbalance response of every disk and bearing forces of two results (by default
    static vs dynamic supports), dotted and solid."""
    figure, top, bottom = _two_panels((7.5, 6.5))
    for result, style, tag in ((static, ":", labels[0]), (dynamic, "-", labels[1])):
        u, b = result.unbalance_response, result.bearing_forces
        disks = [n for n in u["amplitude_m"] if n not in b["amplitude_n"]]
        for name in disks:
            top.semilogy(u["frequency_hz"], np.array(u["amplitude_m"][name]) * 1e6, style,
                         label=f"{name}, {tag}")
        for name, force in b["amplitude_n"].items():
            bottom.semilogy(b["frequency_hz"], force, style, label=f"{name}, {tag}")
    for result, style in ((static, ":"), (dynamic, "-")):
        for critical in result.critical_speeds_hz:
            top.axvline(critical, color="k", lw=0.5, ls=style, alpha=0.5)
    return _finish_two_panels(
        figure, top, bottom, "disk response, major semi-axis (µm)", "bearing force amplitude (N)",
        "speed = excitation frequency (Hz)",
        title or f"Unbalance response, static vs dynamic supports: {dynamic.name}", 2)


def _shade(ax, bands: list[tuple[str, float, float, float | str]],
           vertical: bool = False) -> None:
    """Shade each (name, min_hz, max_hz, margin) band and, lighter, its margin ("api684":
    none drawn, the margin depends on the critical)."""
    span = ax.axvspan if vertical else ax.axhspan
    for i, (name, lo, hi, margin) in enumerate(bands):
        margin = margin if isinstance(margin, float) else 0.0
        span(lo * (1 - margin), hi * (1 + margin), color="tab:orange", alpha=0.12, lw=0,
             label="band with margin" if i == 0 else None)
        span(lo, hi, color="tab:orange", alpha=0.3, lw=0,
             label=f"operating band {name}" if i == 0 else None)


def _bands(ax, result: AnalysisResult, vertical: bool = False) -> None:
    """Shade each operating band (and its margin, lighter) of a result."""
    _shade(ax, [(b["name"], b["min_hz"], b["max_hz"], b["margin"])
                for b in result.extras.get("operating_bands", [])], vertical)


def _force_caps(ax, result: AnalysisResult) -> None:
    """Each bearing force cap of a result: over the operating bands, or the whole sweep."""
    bands = result.extras.get("operating_bands", [])
    for i, check in enumerate(c for c in result.checks if c["kind"] == "bearing_force"):
        label = f"cap: {check['name']}" if i < 4 else None
        if check["name"].endswith("over operating") and bands:  # the cap holds in the bands
            for j, band in enumerate(bands):
                ax.hlines(check["required"], band["min_hz"], band["max_hz"], color="tab:red",
                          lw=2, label=label if j == 0 else None)
        else:
            ax.axhline(check["required"], color="tab:red", ls="--", lw=1, label=label)


def design_campbell_figure(before: AnalysisResult, after: AnalysisResult) -> Figure:
    """Forward damped frequencies before and after an optimisation, with the 1X line, the
    operating bands (and margins) and both sets of critical speeds."""
    figure, ax = _figure((7.5, 5.0))
    for result, color, label in ((before, "tab:gray", "before"), (after, "tab:blue", "after")):
        diagram = result.campbell
        points: dict[int, list] = {}
        for s, freqs, whirls, ids in zip(diagram.speed_rpm, diagram.damped_hz, diagram.whirl,
                                         diagram.track, strict=True):
            for f, w, t in zip(freqs, whirls, ids, strict=True):
                if w == "forward":
                    points.setdefault(t, []).append((s / 60.0, f))
        for i, pts in enumerate(points.values()):
            s, f = zip(*pts, strict=True)
            ax.plot(s, f, "-", marker=".", color=color, label=f"forward modes, {label}"
                    if i == 0 else None)
        for i, c in enumerate(result.critical_speeds_hz):
            ax.plot(c, c, "o" if label == "after" else "s", mfc="none", mec=color, ms=8,
                    label=f"critical, {label}" if i == 0 else None)
    top = max(np.max(after.campbell.speed_rpm) / 60.0, 1.0)
    _bands(ax, after, vertical=True)
    ax.plot([0, top], [0, top], "k-", lw=1, label="1X")
    ax.set_xlim(0, top)
    ax.set_ylim(0, top * 1.1)
    ax.set_xlabel("rotor speed (Hz)")
    ax.set_ylabel("forward damped natural frequency (Hz)")
    ax.set_title(f"Campbell diagram before and after optimisation: {after.name}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    return figure


def design_response_figure(before: AnalysisResult, after: AnalysisResult) -> Figure:
    """Unbalance response of the disks and bearing forces before (dotted) and after (solid)
    an optimisation, with the operating bands and each bearing's force cap."""
    figure = response_comparison_figure(before, after, ("before", "after"),
                                        f"Unbalance response before and after optimisation: "
                                        f"{after.name}")
    top, bottom = figure.axes[:2]
    for ax in (top, bottom):
        _bands(ax, after, vertical=True)
    _force_caps(bottom, after)
    bottom.legend(fontsize=7, ncol=2)
    return figure


def geometry_figure(result: AnalysisResult) -> Figure:
    """The rotor as built: shaft segments (outer and bore), disks (equivalent diameter from
    Ip), bearings (triangles) and their supports (springs to ground), to scale in z."""
    from matplotlib.patches import Polygon, Rectangle

    model = result.extras["model"]
    figure, ax = _figure((8.0, 3.2))
    radius = max(s["outer_diameter_m"] for s in model["segments"]) / 2
    for s in model["segments"]:
        ro, ri = s["outer_diameter_m"] / 2, s["inner_diameter_m"] / 2
        ax.add_patch(Rectangle((s["start_m"], -ro), s["length_m"], 2 * ro, fc="lightsteelblue",
                               ec="k", lw=0.8))
        if ri > 0:
            ax.add_patch(Rectangle((s["start_m"], -ri), s["length_m"], 2 * ri, fc="white",
                                   ec="k", lw=0.4, ls=":"))
    top = radius
    for d in model["disks"]:
        r = (d["diameter_m"] or 4 * radius) / 2
        width = 0.02 * model["shaft_length_m"]
        ax.add_patch(Rectangle((d["position_m"] - width / 2, -r), width, 2 * r, fc="tab:blue",
                               ec="k", alpha=0.8))
        ax.annotate(f"{d['name']}\n{d['mass_kg']:.3g} kg", (d["position_m"], r),
                    ha="center", va="bottom", fontsize=7)
        top = max(top, r)
    for b in model["bearings"]:
        z, h = b["position_m"], 0.6 * radius + 0.05 * top
        ax.add_patch(Polygon([(z, -radius), (z - h / 2, -radius - h), (z + h / 2, -radius - h)],
                             fc="tab:red", ec="k"))
        label = b["name"] + (f"\non {b['support']}" if b["support"] else "")
        if b["support"]:
            ys = -radius - h - np.linspace(0, 1.2 * h, 9)
            xs = z + 0.15 * h * np.array([0, 1, -1, 1, -1, 1, -1, 1, 0])
            ax.plot(xs, ys, "k-", lw=0.8)
        ax.annotate(label, (z, -radius - 2.4 * h), ha="center", va="top", fontsize=7)
        top = max(top, radius + 3.5 * h)
    for z in model["nodes_z_m"]:
        ax.plot([z, z], [-radius * 0.3, radius * 0.3], color="k", lw=0.3)
    ax.set_xlim(-0.05 * model["shaft_length_m"], 1.05 * model["shaft_length_m"])
    ax.set_ylim(-1.3 * top, 1.3 * top)
    ax.set_xlabel("axial position (m)")
    ax.set_ylabel("radius (m), not to the z scale")
    ax.set_title(f"Model: {result.name} ({result.dof} lateral dofs, {model['elements']} "
                 f"{model['element']} elements)")
    return figure


def response_phase_figure(result: AnalysisResult) -> Figure:
    """Unbalance response amplitude (log) and phase (x direction) at every disk and
    journal, with the critical speeds and the operating bands."""
    figure, top, bottom = _two_panels()
    u = result.unbalance_response
    for name, amplitude in u["amplitude_m"].items():
        line, = top.semilogy(u["frequency_hz"], np.array(amplitude) * 1e6, label=name)
        bottom.plot(u["frequency_hz"], u["phase_deg"][name], color=line.get_color(),
                    label=name)
    for ax in (top, bottom):
        _bands(ax, result, vertical=True)
        for critical in result.critical_speeds_hz:
            ax.axvline(critical, color="k", lw=0.6, ls=":")
    return _finish_two_panels(figure, top, bottom, "response, major semi-axis (µm)",
                              "phase of x (deg)", "speed = excitation frequency (Hz)",
                              f"Unbalance response: {result.name}")


def bearing_forces_figure(result: AnalysisResult) -> Figure:
    """Bearing force amplitudes over the sweep against their caps (over the operating bands
    or the whole range), with the bands."""
    figure, ax = _figure()
    b = result.bearing_forces
    for name, force in b["amplitude_n"].items():
        ax.semilogy(b["frequency_hz"], force, label=name)
    _bands(ax, result, vertical=True)
    _force_caps(ax, result)
    ax.set_xlabel("speed = excitation frequency (Hz)")
    ax.set_ylabel("bearing force amplitude (N)")
    ax.set_title(f"Bearing forces: {result.name}")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return figure


def history_figure(optimization: dict) -> Figure:
    """Ipopt's iteration history of the best design: objective and constraint violation."""
    figure, top, bottom = _two_panels((7.0, 5.0))
    history = optimization["history"]
    it = np.arange(len(history))
    name = optimization["objective"]["name"]
    top.plot(it, [h["objective"] for h in history], ".-", label=name)
    bottom.semilogy(it, [max(h["violation"], 1e-16) for h in history], ".-", color="tab:red",
                    label="largest constraint violation")
    return _finish_two_panels(figure, top, bottom, "objective", "constraint violation",
                              "Ipopt iteration (all rounds of the best search)",
                              f"Optimisation history: {optimization['name']}")


# Design-space exploration: figures from the rows of an exploration store (optirotor explore).
# Rows are the dicts of Store.rows() / exploration_rows(): id, one column per design target,
# status, reason, passed, min_margin, peak_force_n, critical_speeds_hz and checks (JSON text).
# The problem (optirotor.load_problem) gives the targets, their bounds and the operating bands.

if TYPE_CHECKING:  # pragma: no cover
    from pathlib import Path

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
        names = [c[0] for c in cursor.description]
        return [dict(zip(names, row, strict=True)) for row in cursor]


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


VARIABLE_UNITS = {"mass": "kg", "k": "N/m", "c": "N s/m", "position": "m"}
"""SI unit of a design target by its last part (disk targets are positions)."""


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


def _variable_axis(ax, problem: Problem, target: str, axis: str = "x") -> None:
    """Label, scale and limits (the variable's bounds, padded) of one axis."""
    variable, log = _variable(problem, target)
    lo, hi = variable.lower, variable.upper
    if log:
        pad = (hi / lo) ** 0.03
        limits = (lo / pad, hi * pad)
    else:
        limits = (lo - 0.03 * (hi - lo), hi + 0.03 * (hi - lo))
    getattr(ax, f"set_{axis}scale")("log" if log else "linear")
    if log:
        _plain_log_ticks(getattr(ax, f"{axis}axis"))
    getattr(ax, f"set_{axis}lim")(*limits)
    getattr(ax, f"set_{axis}label")(_variable_label(target))


def feasibility_figure(rows: list[dict], problem: Problem, x: str | None = None,
                       y: str | None = None) -> Figure:
    """Design points over a pair of design variables (by default the first two), marked as
    passing every check, failing one, or not analysable; log axes for stiffness-like ones."""
    targets = [v.target for v in problem.optimize.variables]
    x, y = x or targets[0], y or (targets[1] if len(targets) > 1 else None)
    if y is None or x == y:
        raise ValueError(f"a feasibility map needs two different design variables; "
                         f"{problem.name} has {', '.join(targets)}")
    figure, ax = _figure((6.5, 5.0))
    for outcome, (marker, color, filled, label) in EXPLORATION_MARKERS.items():
        chosen = [r for r in rows if _outcome(r) == outcome]
        if chosen:
            ax.scatter([r[x] for r in chosen], [r[y] for r in chosen], marker=marker, s=36,
                       c=color if filled else "none",
                       edgecolors=None if marker == "x" else color,  # x: no edge
                       label=f"{label} ({len(chosen)})")
    _variable_axis(ax, problem, x, "x")
    _variable_axis(ax, problem, y, "y")
    ax.set_title(f"Feasibility map: {problem.name} ({len(rows)} designs)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3)
    return figure


def exploration_critical_speeds_figure(rows: list[dict], problem: Problem) -> Figure:
    """Critical speeds of every analysed design against each design variable (one panel per
    variable; colour: first, second, ... critical; filled: the design passes every check,
    hollow: it fails one), with the operating bands and their margins shaded."""
    import json

    from matplotlib.figure import Figure as MplFigure

    targets = [v.target for v in problem.optimize.variables]
    figure = MplFigure(figsize=(4.2 * len(targets) + 1.0, 4.5), layout="constrained")
    axes = np.atleast_1d(figure.subplots(1, len(targets), sharey=True))
    done = [r for r in rows if r["status"] == "done"]
    speeds = [json.loads(r["critical_speeds_hz"]) or [] for r in done]
    colors = [f"C{i}" for i in range(10)]
    for ax, target in zip(axes, targets, strict=True):
        _shade(ax, [(b.name, b.min_hz, b.max_hz, b.margin) for b in problem.operating_bands])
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
        _variable_axis(ax, problem, target, "x")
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


def scatter_matrix_figure(rows: list[dict], problem: Problem) -> Figure:
    """Scatter matrix of the design variables and the peak bearing force, coloured by the
    smallest separation margin (diverging at the required margin); histograms on the
    diagonal; designs that could not be analysed as grey crosses."""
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
    figure = MplFigure(figsize=(2.6 * n + 1.2, 2.6 * n), layout="constrained")
    axes = np.array(figure.subplots(n, n, squeeze=False))
    margins = np.array([r["min_margin"] for r in done])
    norm, points = _margin_norm(rows, margins), None
    for i, j in np.ndindex(n, n):
        ax, xs = axes[i, j], np.array([r[columns[j]] for r in done], dtype=float)
        if i == j:
            bins = np.geomspace(xs.min(), xs.max(), 12) if logs[j] and xs.min() > 0 else 12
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
        ax.set_xscale("log" if logs[j] else "linear")
        if logs[j]:
            _plain_log_ticks(ax.xaxis)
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


def pareto_figure(rows: list[dict], problem: Problem) -> Figure:
    """Peak bearing force against total support mass of every analysed design, passing
    designs filled, the non-dominated passing designs marked and joined."""
    figure, ax = _figure((6.5, 5.0))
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


def margin_distribution_figure(rows: list[dict], problem: Problem,
                               scatter: str | None = None) -> Figure:
    """Monte Carlo: histogram of the smallest separation margin (stacked: designs that pass
    every check, designs that violate one), the required margin, and the probability of a
    violation with its binomial standard error. ``scatter`` (e.g. "±20 % around the file's
    design") goes into the title."""
    figure, ax = _figure((6.5, 4.5))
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
