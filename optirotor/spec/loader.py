"""Load a TOML problem file into a validated :class:`~optirotor.spec.problem.Problem`.

Every refusal is a :class:`ProblemError` naming the file, the table (``rotor.disk[2]`` is
the second ``[[rotor.disk]]``, counting from 1) and the field, and saying what is valid.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from optirotor.spec.bearings import (
    check_seal_nodes,
    check_speed_tables,
    read_bearing,
    read_seal,
)
from optirotor.spec.errors import ProblemError
from optirotor.spec.fields import TableReader, shaft_position
from optirotor.spec.problem import (
    Analysis,
    DesignVariable,
    ForceLimit,
    OperatingBand,
    Optimize,
    Problem,
    Unbalance,
)
from optirotor.spec.review import REVIEW_TABLES, with_review_tables
from optirotor.spec.rotor import read_disk, read_materials, read_shaft
from optirotor.spec.supports import check_table_ranges, read_support
from optirotor.spec.targets import QUANTITIES, check_bearing_targets, check_variable_bounds

ELEMENTS = ("timoshenko", "euler_bernoulli")
MAX_SWEEP_POINTS = 10**6
"""Speeds of the unbalance sweep, at most (each is a solve of the whole model)."""
MAX_SPEED_HZ = 1e5
"""Top of the speed range, at most (6e6 rpm)."""
OBJECTIVES = ("min_support_mass", "max_margin", "min_peak_force")
TOP_LEVEL = {"name", "materials", "rotor", "bearing", "seal", "support", "unbalance", "analysis",
             "operating_band", "force_limit", "optimize", "stability", *REVIEW_TABLES}


def load_problem(path: str | Path, *, allow_outside_tables: bool = False) -> Problem:
    """Read and validate a problem file.

    Parameters
    ----------
    path : str or Path
        TOML problem file (the fields of docs/problem-file.md).
    allow_outside_tables : bool
        Read support tables wherever their paths point. By default a table must lie in the
        problem file's folder (or below it) or in the working directory (or below it): a
        problem file from someone else cannot make the tool read other files.

    Returns
    -------
    Problem

    Raises
    ------
    ProblemError
        Naming file, table and field of the first thing that is wrong.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ProblemError(f"cannot read the problem file ({exc.strerror})", str(path)) from None
    except UnicodeDecodeError as exc:
        raise ProblemError(f"is not UTF-8 text (byte {exc.start}); TOML files are UTF-8",
                           str(path)) from None
    text = text.removeprefix("\ufeff")  # a byte-order mark some editors write
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ProblemError(f"is not valid TOML: {exc}", str(path)) from None
    except RecursionError:
        raise ProblemError("is nested too deeply (arrays or tables inside one another "
                           "hundreds of times); no problem file needs that", str(path)) from None
    return problem_from_dict(data, str(path), source=path,
                             allow_outside_tables=allow_outside_tables)


def problem_from_dict(data: dict, file: str = "<problem>", source: Path | None = None, *,
                      allow_outside_tables: bool = False) -> Problem:
    """Validate an already parsed problem (as ``tomllib`` returns it); table paths as in
    :func:`load_problem`."""
    top = TableReader(data, "top level", file, TOP_LEVEL)
    name = top.string("name")
    materials = read_materials(top, file)
    rotor = TableReader(top.raw("rotor"), "rotor", file, {"element", "shaft", "disk"}) \
        if top.has("rotor") else None
    if rotor is None:
        raise top.error("rotor", "is required: a [rotor] table with [[rotor.shaft]] segments")
    element = rotor.string("element", "timoshenko", ELEMENTS)
    shaft = read_shaft(rotor, materials, file)
    length = sum(s.length for s in shaft)
    disks = tuple(read_disk(d, i, materials, length, file)
                  for i, d in enumerate(rotor.sub_tables("disk"), 1))
    rotor.finish()
    supports = tuple(read_support(s, i, file, allow_outside_tables)
                     for i, s in enumerate(top.sub_tables("support"), 1))
    bearings = tuple(read_bearing(b, i, length, file, allow_outside_tables)
                     for i, b in enumerate(top.sub_tables("bearing"), 1))
    seals = tuple(read_seal(b, i, length, file, allow_outside_tables)
                  for i, b in enumerate(top.sub_tables("seal"), 1))
    _check_names(disks, bearings, supports, file, seals)
    check_rotor_is_supported(bearings, file)
    unbalances = tuple(_unbalance(u, i, disks, length, file)
                       for i, u in enumerate(top.sub_tables("unbalance"), 1))
    if not top.has("analysis"):
        raise top.error("analysis", "is required: an [analysis] table with speed_range_hz")
    analysis = _analysis(top.raw("analysis"), file)
    check_table_ranges(supports, analysis, file)
    check_speed_tables([(f"{kind}[{i}]", kind, item) for kind, items in
                        (("bearing", bearings), ("seal", seals))
                        for i, item in enumerate(items, 1)], analysis, file,
                       any(k in top.raw("analysis") for k in ("campbell_speeds_hz",
                                                              "campbell_speeds_rpm")))
    bands = tuple(_band(b, i, file) for i, b in enumerate(top.sub_tables("operating_band"), 1))
    for index, band in enumerate(bands, 1):
        _check_band_in_range(band, index, analysis, file)
    if analysis.mcs_hz is not None and bands and analysis.mcs_hz < max(b.min_hz for b in bands):
        raise ProblemError(f"maximum continuous speed {analysis.mcs_hz:g} Hz is below the "
                           "bottom of the highest operating band; MCS is the top of the "
                           "operating speeds", file, "analysis",
                           "mcs_rpm" if analysis.speed_unit == "rpm" else "mcs_hz")
    limits = tuple(_force_limit(f, i, bearings + seals, file, bool(bands))
                   for i, f in enumerate(top.sub_tables("force_limit"), 1))
    optimize = _optimize(top.raw("optimize"), disks, bearings, supports, length, file) \
        if top.has("optimize") else None
    min_log_dec = _stability(top.raw("stability"), file) if top.has("stability") else None
    problem = Problem(name=name, element=element, shaft=shaft, disks=disks, bearings=bearings,
                      supports=supports, unbalances=unbalances, analysis=analysis,
                      operating_bands=bands, force_limits=limits, optimize=optimize,
                      min_log_dec=min_log_dec, seals=seals,
                      materials=tuple(materials.values()), source=source)
    check_seal_nodes(problem, file)
    problem = with_review_tables(problem, top, file)  # probes and Level I: on mesh nodes
    top.finish()
    return problem


def _check_names(disks, bearings, supports, file: str, seals=()) -> None:
    seen: dict[str, str] = {}
    for kind, items in (("rotor.disk", disks), ("bearing", bearings), ("support", supports),
                        ("seal", seals)):
        for i, item in enumerate(items, 1):
            if item.name in seen:
                raise ProblemError(f"{item.name!r} is already used by {seen[item.name]}; "
                                   "disk, bearing and support names must be unique",
                                   file, f"{kind}[{i}]", "name")
            seen[item.name] = f"{kind}[{i}]"
    served: dict[str, str] = {}
    support_names = {s.name for s in supports}
    for i, bearing in enumerate(bearings, 1):
        if bearing.support is None:
            continue
        if bearing.support not in support_names:
            valid = ", ".join(sorted(support_names)) or "none declared"
            raise ProblemError(f"{bearing.support!r} is not a declared [[support]] "
                               f"(declared: {valid})", file, f"bearing[{i}]", "support")
        if bearing.support in served:
            raise ProblemError(f"support {bearing.support!r} already serves bearing "
                               f"{served[bearing.support]!r}; a support serves one bearing",
                               file, f"bearing[{i}]", "support")
        served[bearing.support] = bearing.name
    for i, support in enumerate(supports, 1):
        if support.name not in served:
            raise ProblemError(f"support {support.name!r} serves no bearing; name it in a "
                               "[[bearing]] with support = ...", file, f"support[{i}]", "name")
    for i, seal in enumerate(seals, 1):  # a seal's stator may sit on a bearing's support
        if seal.support is not None and seal.support not in support_names:
            valid = ", ".join(sorted(support_names)) or "none declared"
            raise ProblemError(f"{seal.support!r} is not a declared [[support]] "
                               f"(declared: {valid})", file, f"seal[{i}]", "support")


def check_rotor_is_supported(bearings, file: str) -> None:
    """Refuse a rotor that its bearings do not hold in both planes: without stiff bearings
    at two distinct positions it has a rigid-body mode at 0 Hz (translation or tilt), and
    its 'critical speeds' and margins are those of a free body. Public: a design point
    (bearing stiffness as a design variable) is checked by the same rule."""
    for axis, name in ((0, "kxx"), (1, "kyy")):
        held = {b.position for b in bearings if b.stiffness[axis][axis] > 0.0}
        if len(held) < 2:
            where = (f"at one position only ({next(iter(held)):g} m)" if held
                     else "at no position")
            raise ProblemError(f"the rotor is held by bearings with {name} > 0 {where}: it "
                               "is free to translate or tilt (a rigid-body mode at 0 Hz); "
                               "give bearings with stiffness at two or more positions",
                               file, f"bearing[{len(bearings)}]" if bearings else "bearing",
                               "position" if held else "k")


def _unbalance(body, index: int, disks, length: float, file: str) -> Unbalance:
    reader = TableReader(body, f"unbalance[{index}]", file, {"disk", "position", "magnitude",
                                                            "phase_deg"})
    if reader.has("disk") == reader.has("position"):
        raise reader.error("disk", "give exactly one of 'disk' (a disk name) and 'position' (m)")
    disk_name = None
    if reader.has("disk"):
        disk_name = reader.string("disk")
        names = {d.name: d for d in disks}
        if disk_name not in names:
            raise reader.error("disk", f"{disk_name!r} is not a disk; disks: "
                                       f"{', '.join(sorted(names)) or 'none'}")
        position = names[disk_name].position
    else:
        position = shaft_position(reader, length)
    magnitude = reader.number("magnitude", minimum=0.0)
    phase = reader.number("phase_deg", 0.0)
    reader.finish()
    return Unbalance(position, magnitude, phase, disk_name)


def _analysis(body, file: str) -> Analysis:
    reader = TableReader(body, "analysis", file, {"modes"})
    key, value = reader.hz_or_rpm("speed_range")
    lo, hi = (reader.to_hz(key, v) for v in reader.numbers(key, 2))
    if lo < 0.0:
        raise reader.error(key, f"lower speed must be >= 0, got {lo:g}")
    if hi <= lo:
        raise reader.error(key, f"must be [low, high] with high > low, got {value}")
    if hi > MAX_SPEED_HZ:
        raise reader.error(key, f"top speed {hi:g} Hz is above {MAX_SPEED_HZ:g} Hz "
                                f"({MAX_SPEED_HZ * 60:g} rpm), beyond any rotor")
    step = reader.hz_or_rpm("speed_step", required=False)
    step_hz = (hi - lo) / 500.0 if step is None else reader.to_hz(step[0], reader.number(
        step[0], strictly_positive=True))
    if (hi - lo) / step_hz + 1 > MAX_SWEEP_POINTS:
        raise reader.error(step[0], f"gives {(hi - lo) / step_hz + 1:.3g} sweep points over "
                                    f"{lo:g}-{hi:g} Hz; at most {MAX_SWEEP_POINTS:g} are "
                                    "computed: take a larger step")
    campbell = reader.hz_or_rpm("campbell_speeds", required=False)
    if campbell is None:
        speeds = tuple(hi * i / 10.0 for i in range(11))
    else:
        speeds = tuple(reader.to_hz(campbell[0], v) for v in reader.numbers(campbell[0]))
        if not speeds or any(s < 0 for s in speeds) or list(speeds) != sorted(set(speeds)):
            raise reader.error(campbell[0], "must be a non-empty list of ascending, distinct "
                                            "speeds >= 0")
    modes = reader.integer("modes", 12)
    mcs = reader.hz_or_rpm("mcs", required=False)
    mcs_hz = None
    if mcs is not None:
        mcs_hz = reader.to_hz(mcs[0], reader.number(mcs[0], strictly_positive=True))
        if not lo <= mcs_hz <= hi:
            raise reader.error(mcs[0], f"maximum continuous speed {mcs_hz:g} Hz is outside the "
                                       f"speed range {lo:g}-{hi:g} Hz; stability is judged "
                                       "there, so the range must hold it")
    reader.finish()
    unit_key = mcs[0] if mcs is not None else key  # the speed the file states last
    return Analysis((lo, hi), step_hz, speeds, modes, mcs_hz,
                    "rpm" if unit_key.endswith("_rpm") else "hz")


def _band(body, index: int, file: str) -> OperatingBand:
    reader = TableReader(body, f"operating_band[{index}]", file, {"name", "margin",
                                                                 "min_hz", "max_hz",
                                                                 "min_rpm", "max_rpm"})
    name = reader.string("name", f"band{index}")
    edges, keys = [], []
    for stem in ("min", "max"):
        key, _ = reader.hz_or_rpm(stem)
        keys.append(key)
        edges.append(reader.to_hz(key, reader.number(key, minimum=0.0)))
    if edges[1] <= edges[0]:
        raise reader.error(keys[1], f"band top {edges[1]:g} Hz must be above its bottom "
                                    f"{edges[0]:g} Hz")
    margin_raw = reader.raw("margin", 0.0)
    if isinstance(margin_raw, str):
        margin = reader.string("margin", choices=("api684",))
    else:
        margin = reader.number("margin", 0.0, minimum=0.0, maximum=0.99)
    reader.finish()
    return OperatingBand(name, edges[0], edges[1], margin)


API684_WIDEST = (0.16, 0.26)
"""The largest separation margins API 684 can require below and above a band."""


def _check_band_in_range(band: OperatingBand, index: int, analysis: Analysis,
                         file: str) -> None:
    """Refuse a band whose keep-out zone (band +- its margin) leaves the analysed speeds.

    A critical speed outside the speed range is never computed, so a band, or the part of
    its margin zone, outside it would pass its check with nothing checked.
    """
    below, above = API684_WIDEST if band.margin == "api684" else (band.margin, band.margin)
    low, high = band.min_hz * (1.0 - below), band.max_hz * (1.0 + above)
    lo, hi = analysis.speed_range_hz
    rule = "api684's widest margins, 16 % below and 26 % above" \
        if band.margin == "api684" else f"margin {band.margin:g}"
    table = f"operating_band[{index}]"
    if high > hi * (1.0 + 1e-12):
        raise ProblemError(f"band {band.name!r} {band.min_hz:g}-{band.max_hz:g} Hz with its "
                           f"{rule} reaches {high:g} Hz, above the top of [analysis] "
                           f"speed_range ({hi:g} Hz): criticals there would not be computed; "
                           f"extend the speed range to at least {high:g} Hz",
                           file, table, "max_hz")
    if low < lo * (1.0 - 1e-12):
        raise ProblemError(f"band {band.name!r} {band.min_hz:g}-{band.max_hz:g} Hz with its "
                           f"{rule} reaches down to {low:g} Hz, below the bottom of "
                           f"[analysis] speed_range ({lo:g} Hz): criticals there would not "
                           f"be computed; start the speed range at or below {low:g} Hz",
                           file, table, "min_hz")


def _force_limit(body, index: int, bearings, file: str, bands: bool) -> ForceLimit:
    """A force cap; over the operating bands (the default) it needs a band, else it would
    judge no speed and pass at 0 N."""
    reader = TableReader(body, f"force_limit[{index}]", file, {"bearing", "max_n", "over"})
    bearing = reader.string("bearing")
    names = [b.name for b in bearings]
    if bearing not in names:
        raise reader.error("bearing", f"{bearing!r} is not a bearing; bearings: "
                                       f"{', '.join(names) or 'none declared'}")
    limit = ForceLimit(bearing, reader.number("max_n", strictly_positive=True),
                       reader.string("over", "operating", ("operating", "range")))
    if limit.over == "operating" and not bands:
        raise reader.error("over", "is \"operating\" (the default) but the file has no "
                           "[[operating_band]]: the cap would judge no speed; declare a band "
                           "or give over = \"range\"")
    reader.finish()
    return limit


RESERVE_LIMIT = 0.1
"""``[optimize] reserve`` must stay below this: a reserve is a hair against verdict flips
(0.001 = 0.1 percentage point), not a second margin (10 points is two 5 % margins)."""
BOUND_DECADES = 12
"""A log-scaled design variable may span at most this many decades (upper / lower)."""


def _optimize(body, disks, bearings, supports, length: float, file: str) -> Optimize:
    reader = TableReader(body, "optimize", file, {"objective", "variable", "reserve"})
    objective = reader.string("objective", choices=OBJECTIVES)
    reserve = reader.number("reserve", Optimize.reserve, minimum=0.0)
    if reserve >= RESERVE_LIMIT:
        raise reader.error("reserve", f"must be < {RESERVE_LIMIT:g} (a fraction of speed added "
                                      f"to every required separation margin), got {reserve:g}")
    valid = {f"{kind}.{entry.name}.{q}" for kind, entries in (("support", supports),
             ("bearing", bearings), ("disk", disks)) for entry in entries
             for q in QUANTITIES[kind]}
    tabulated = {s.name for s in supports if s.tabulated}
    variables: list[DesignVariable] = []
    for i, var in enumerate(reader.sub_tables("variable"), 1):
        item = TableReader(var, f"optimize.variable[{i}]", file, {"target", "lower", "upper"})
        target = item.string("target")
        if target not in valid:
            raise item.error("target", f"{target!r} is not a design variable of this problem; "
                                       f"valid: {', '.join(sorted(valid))}")
        if any(v.target == target for v in variables):
            raise item.error("target", f"{target!r} is already a design variable; give each "
                                       "target once")
        lower, upper = item.number("lower"), item.number("upper")
        if upper <= lower:
            raise item.error("upper", f"{upper:g} must be above lower {lower:g}")
        check_variable_bounds(item, target, lower, upper, length, tabulated, BOUND_DECADES)
        if target.startswith("bearing."):
            check_bearing_targets(item, target, [v.target for v in variables], bearings)
        item.finish()
        variables.append(DesignVariable(target, lower, upper))
    if not variables:
        raise reader.error("variable", "is required: at least one [[optimize.variable]] "
                                       "(target, lower, upper) for the search to move")
    reader.finish()
    return Optimize(objective, tuple(variables), reserve)


def _stability(body, file: str) -> float:
    """``[stability] min_log_dec``: the log-decrement floor of the modes in the range."""
    reader = TableReader(body, "stability", file, {"min_log_dec"})
    floor = reader.number("min_log_dec", minimum=0.0)
    reader.finish()
    return floor
