"""Write design values back into the text of a TOML problem file.

:func:`with_values` edits only the lines that hold the design-variable targets (target names
``support.NAME.k|mass|c``, ``bearing.NAME.k|c|kxx|kyy|cxx|cyy|k_scale|c_scale``,
``disk.NAME.position``; :mod:`optirotor.spec.targets`); comments, order, spacing and every
other table stay as written, and ``[optimize]`` is kept so the file can be optimised again.
A scale is written as the coefficients it gives: each of the bearing's ``k``, ``kxx``,
``kxy``, ``kyx``, ``kyy`` lines (``c...`` for ``c_scale``) multiplied by it. A small
scanner finds the ``[[support]]``, ``[[bearing]]`` and ``[[rotor.disk]]`` tables in either
form TOML allows (a ``[[...]]`` header per table, or an inline array ``support = [{ name =
"S1", ... }, ...]``, also as ``disk = [...]`` under ``[rotor]`` or ``rotor.disk = [...]``);
``tomllib`` checks the result reads back as intended.
"""

from __future__ import annotations

import copy
import math
import re
import tomllib
from dataclasses import dataclass

from optirotor.spec.targets import DIRECT, QUANTITIES, SCALES

ARRAYS = {"support": ("support",), "bearing": ("bearing",), "disk": ("rotor", "disk")}
"""The array of tables each target kind lives in."""
ABSENT_MEANS_ZERO = ("mass", "c")
"""Keys the loader defaults to 0 when absent; written as a new line when set."""
COMMENT = "# optimised by optirotor: {target} {old!r} -> {new!r}"


@dataclass(frozen=True)
class _Statement:
    """A header or a key/value pair, physical lines ``first`` to ``last`` (inclusive)."""

    first: int
    last: int
    key: tuple[str, ...] | None
    """Dotted key of a pair, or the table name of a header (None when not understood)."""
    header: str = ""
    """"[" or "[[" for a table header, "" for a key/value pair."""


@dataclass(frozen=True)
class _Edit:
    """One key a target sets: its value before and after."""

    key: str
    old: float
    new: float
    label: str
    """What the note names (the target, and for a scale the factor and the key)."""
    rename: str | None = None
    """The key whose line this one takes over (``k`` when ``kxx`` is set on a bearing
    written with an isotropic ``k``), or None."""
    companion: tuple[str, float] | None = None
    """The other direct term, written with it when ``key`` is new or renamed."""


def with_values(text: str, values: dict[str, float], file: str = "") -> str:
    """The problem text with each design-variable target set to its new value.

    Parameters
    ----------
    text : str
        TOML problem file text.
    values : dict of str to float
        New value of each target, e.g. ``{"support.S1.k": 2.0e8}`` (SI). A support's or
        bearing's ``k`` (``c``) written as ``kxx``/``kyy`` (``cxx``/``cyy``) sets both direct
        terms, which must be equal; cross terms are left as they are. A ``mass`` or ``c``
        the table leaves out (0) is written as a new line after the table's ``name``. A
        bearing's ``kxx`` (``kyy``, ``cxx``, ``cyy``) on a table written with ``k`` turns
        that line into ``kxx`` and adds ``kyy`` with the old value. A ``k_scale``
        (``c_scale``) multiplies every stiffness (damping) key the table gives.
    file : str
        Name of the file, for messages.

    Returns
    -------
    str
        The text with the changed lines, each under a comment
        ``# optimised by optirotor: TARGET old -> new``; values as ``repr(float(value))``.

    Raises
    ------
    ValueError
        An unknown target, a name the file does not declare, a non-finite value, an
        anisotropic ``kxx != kyy``, or a table written so that its line cannot be edited
        (a value split over lines).

    Examples
    --------
    >>> text = '[[support]]\\nname = "S1"\\nk = 1.0e8   # pedestal\\n'
    >>> print(with_values(text, {"support.S1.k": 2.5e8, "support.S1.mass": 12.0}), end="")
    [[support]]
    name = "S1"
    # optimised by optirotor: support.S1.mass 0.0 -> 12.0
    mass = 12.0
    # optimised by optirotor: support.S1.k 100000000.0 -> 250000000.0
    k = 250000000.0   # pedestal
    """
    where = file or "<problem>"
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{where}: is not valid TOML: {exc}") from None
    lines = text.split("\n")
    statements = _statements(lines)
    expected = copy.deepcopy(data)
    above: dict[int, list[str]] = {}
    below: dict[int, list[str]] = {}
    for target, value in values.items():
        kind, name, quantity = _split(target, where)
        new = _finite(value, target, where)
        index, entry = _entry(data, kind, name, target, where)
        inline = _inline_array(statements, ARRAYS[kind])
        body = None if inline is not None else \
            _body(statements, ARRAYS[kind], index, len(_entries(data, kind)), target, where)
        for edit in _edits(entry, kind, quantity, new, target, where):
            if edit.old == edit.new:
                continue
            note = COMMENT.format(target=edit.label, old=_times(edit.old, 1.0), new=edit.new)
            if inline is not None:
                _set_inline(lines, above, inline, index, edit, note, target, where)
            elif edit.rename is not None:
                _rename(lines, above, below, body[edit.rename], edit, note, target, where)
            elif edit.key in body:
                _replace(lines, above, body[edit.key], edit.key, note, edit.new, target, where)
            else:
                _insert(lines, below, body.get("name"), edit, note, target, where)
            table = _entries(expected, kind)[index]
            table.pop(edit.rename, None)
            table.update([(edit.key, edit.new), *([edit.companion] if edit.companion else [])])
    result = "\n".join(_with_inserted(lines, above, below))
    if tomllib.loads(result) != expected:
        raise ValueError(f"{where}: the edited text does not read back as intended; write "
                         "the [[support]], [[bearing]] and [[rotor.disk]] tables one key per line")
    return result


def _split(target: str, where: str) -> tuple[str, str, str]:
    """(kind, name, quantity) of ``kind.NAME.quantity`` (a name may hold dots)."""
    kind, _, rest = target.partition(".")
    name, _, quantity = rest.rpartition(".")
    if kind not in QUANTITIES or not name or quantity not in QUANTITIES[kind]:
        valid = ", ".join(f"{k}.NAME.{q}" for k, qs in QUANTITIES.items() for q in qs)
        raise ValueError(f"{where}: target {target!r} is not a design variable; valid: {valid}")
    return kind, name, quantity


def _finite(value: float, target: str, where: str) -> float:
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"{where}: target {target!r}: value {number} is not finite")
    return number


def _entries(data: dict, kind: str) -> list:
    tables = data
    for part in ARRAYS[kind]:
        tables = tables.get(part, {}) if isinstance(tables, dict) else {}
    return tables if isinstance(tables, list) else []


def _entry(data: dict, kind: str, name: str, target: str, where: str) -> tuple[int, dict]:
    entries = _entries(data, kind)
    found = [i for i, entry in enumerate(entries) if entry.get("name") == name]
    if len(found) != 1:
        array = "[[" + ".".join(ARRAYS[kind]) + "]]"
        declared = ", ".join(repr(e.get("name")) for e in entries) or "none"
        how = "no" if not found else "more than one"
        raise ValueError(f"{where}: target {target!r}: {how} {array} named {name!r} "
                         f"(declared: {declared})")
    return found[0], entries[found[0]]


def _edits(entry: dict, kind: str, quantity: str, new: float, target: str,
           where: str) -> list[_Edit]:
    """The keys the target sets to ``new`` (:class:`_Edit`), following the loader's
    spellings."""
    if kind == "bearing" and quantity in SCALES:
        symbol = SCALES[quantity]
        keys = [k for k in (symbol, *(symbol + s for s in ("xx", "xy", "yx", "yy")))
                if k in entry]
        return [_Edit(key, old, _times(old, new), f"{target} = {new!r}, {key}")
                for key, old in ((key, _number(entry, key, None, target, where, arrays=True))
                                 for key in keys)]
    if kind == "bearing" and quantity in DIRECT:
        symbol, axis = DIRECT[quantity]
        other = symbol + ("yy" if axis == 0 else "xx")
        if quantity in entry:
            return [_Edit(quantity, _number(entry, quantity, None, target, where), new,
                          target)]
        if symbol in entry:  # an isotropic k: kxx takes its line, kyy keeps its value
            old = _number(entry, symbol, None, target, where)
            return [_Edit(quantity, old, new, f"{target} ({symbol} split into {quantity} "
                          f"and {other})", symbol, (other, old))]
        return [_Edit(quantity, 0.0, new, target, None, (other, 0.0))]  # c left out: 0
    return [_Edit(key, old, new, target) for key, old in _keys(entry, kind, quantity, target,
                                                               where)]


def _number(entry: dict, key: str, default: float | None, target: str, where: str,
            arrays: bool = False) -> float | list[float]:
    """The number the table gives ``key`` (``default`` when absent; None: required); with
    ``arrays`` also an array of numbers (a coefficient against speed)."""
    old = entry.get(key, default)
    if arrays and isinstance(old, list) and old and all(_is_number(v) for v in old):
        return old
    if not _is_number(old):
        what = "is missing" if old is None else \
            f"is {old!r}, not a number" + (" or an array of numbers" if arrays else "")
        raise ValueError(f"{where}: target {target!r}: '{key}' {what}")
    return old


def _is_number(value) -> bool:
    return not isinstance(value, bool) and isinstance(value, int | float)


def _times(old: float | list[float], factor: float) -> float | list[float]:
    """``old`` (a number or an array of them, a coefficient against speed) times ``factor``."""
    return [float(v) * factor for v in old] if isinstance(old, list) else float(old) * factor


def _text(value: float | list[float]) -> str:
    """A value as written: ``repr(float)``, or an array of them on one line."""
    if isinstance(value, list):
        return "[" + ", ".join(repr(float(v)) for v in value) + "]"
    return repr(float(value))


def _keys(entry: dict, kind: str, quantity: str, target: str,
          where: str) -> list[tuple[str, float]]:
    """(key, old value) of every key the target sets, following the loader's spellings."""
    # a tabulated support's mass, k and c are an added modification, 0 when absent
    absent_zero = set(ABSENT_MEANS_ZERO) | ({"k"} if kind == "support" and
                                       "dynamic_stiffness" in entry else set())
    keys = [quantity]
    if quantity in ("k", "c") and quantity not in entry:
        xx, yy = quantity + "xx", quantity + "yy"
        if xx in entry or yy in entry:
            keys = [xx, yy]
            if xx not in entry or yy not in entry or entry[xx] != entry[yy]:
                raise ValueError(f"{where}: target {target!r}: the table gives {xx} = "
                                 f"{entry.get(xx)} and {yy} = {entry.get(yy)}; an anisotropic "
                                 "value has no single design value (make them equal or write "
                                 f"'{quantity}')")
    return [(key, _number(entry, key, 0.0 if key in absent_zero else None, target, where))
            for key in keys]


def _body(statements: list[_Statement], array: tuple[str, ...], index: int, count: int,
          target: str, where: str) -> dict[str, _Statement]:
    """The plain keys written directly under the ``index``-th ``[[array]]`` header."""
    headers = [i for i, s in enumerate(statements) if s.header == "[[" and s.key == array]
    if len(headers) != count:
        raise ValueError(f"{where}: target {target!r}: found {len(headers)} [[{'.'.join(array)}]] "
                         f"headers for {count} tables; write each as its own [[...]] table")
    body = {}
    for statement in statements[headers[index] + 1:]:
        if statement.header:
            break
        if statement.key is not None and len(statement.key) == 1:
            body[statement.key[0]] = statement
    return body


def _inline_array(statements: list[_Statement], array: tuple[str, ...]) -> _Statement | None:
    """The key/value statement that writes ``array`` as an inline array of tables (``support
    = [...]`` at the top, ``disk = [...]`` under ``[rotor]``, ``rotor.disk = [...]``), or
    None when the tables have ``[[...]]`` headers (TOML allows one form per array)."""
    table: tuple[str, ...] | None = ()
    for statement in statements:
        if statement.header:
            table = statement.key if statement.header == "[" else None
        elif table is not None and statement.key is not None and \
                table + statement.key == array:
            return statement
    return None


def _set_inline(lines: list[str], above: dict[int, list[str]], statement: _Statement,
                index: int, edit: _Edit, note: str, target: str, where: str) -> None:
    """Set ``edit.key`` of the ``index``-th inline table of the array ``statement`` writes:
    the value replaced in place (a renamed pair rewritten with its companion after it), or
    ``, key = value`` added before the table's ``}``; the note goes above the statement."""
    chunk = "\n".join(lines[statement.first:statement.last + 1])
    tables = _inline_tables(chunk)
    if index >= len(tables):
        raise ValueError(f"{where}: target {target!r}: cannot find inline table {index + 1} "
                         f"of the array on line {statement.first + 1}")
    start, end = tables[index]
    pairs = _inline_pairs(chunk, start, end)
    companion = f", {edit.companion[0]} = {edit.companion[1]!r}" if edit.companion else ""
    if edit.rename is not None:
        key_first, _, last = pairs[edit.rename]
        chunk = chunk[:key_first] + f"{edit.key} = {edit.new!r}{companion}" + chunk[last:]
    elif edit.key in pairs:
        _, first, last = pairs[edit.key]
        chunk = chunk[:first] + _text(edit.new) + chunk[last:]
    else:
        last = len(chunk[:end - 1].rstrip())  # the last value's end; "}" at end - 1
        chunk = chunk[:last] + f", {edit.key} = {edit.new!r}{companion}" + chunk[last:]
    edited = chunk.split("\n")
    if len(edited) != statement.last - statement.first + 1:
        raise ValueError(f"{where}: target {target!r}: cannot edit the inline table on line "
                         f"{statement.first + 1}")
    lines[statement.first:statement.last + 1] = edited
    indent = re.match(r"\s*", lines[statement.first]).group(0)
    above.setdefault(statement.first, []).append(indent + note + _cr(lines[statement.first]))


def _inline_tables(chunk: str) -> list[tuple[int, int]]:
    """[start, end) of each ``{...}`` element of the array whose statement is ``chunk``."""
    tables, j, depth, start = [], chunk.index("=") + 1, 0, 0
    while j < len(chunk):
        char = chunk[j]
        if char in "\"'":
            quote = chunk[j:j + 3] if chunk.startswith(char * 3, j) else char
            end = _closing(chunk, j + len(quote), quote)
            j = len(chunk) if end < 0 else end
            continue
        if char == "#":
            newline = chunk.find("\n", j)
            j = len(chunk) if newline < 0 else newline
            continue
        if char in "[{":
            depth += 1
            if char == "{" and depth == 2:
                start = j
        elif char in "]}":
            depth -= 1
            if char == "}" and depth == 1:
                tables.append((start, j + 1))
        j += 1
    return tables


def _inline_pairs(chunk: str, start: int, end: int) -> dict[str, tuple[int, int, int]]:
    """(key start, first, last) of each plain key of the inline table ``chunk[start:end]``:
    [first, last) is its value, [key start, last) the whole pair."""
    pairs, j, depth, begin = {}, start + 1, 0, start + 1
    while j < end:
        char = chunk[j]
        if char in "\"'":
            quote = chunk[j:j + 3] if chunk.startswith(char * 3, j) else char
            closing = _closing(chunk, j + len(quote), quote)
            j = end if closing < 0 else closing
            continue
        if char in "[{":
            depth += 1
        elif char in "]}" and depth:
            depth -= 1
        elif (char == "," and not depth) or j == end - 1:
            part = chunk[begin:j]
            equals = _outside_quotes(part, "=")
            path = _key_path(part[:equals]) if equals < len(part) else None
            if path is not None and len(path) == 1:
                value = part[equals + 1:]
                first = begin + equals + 1 + (len(value) - len(value.lstrip()))
                key_first = begin + len(part) - len(part.lstrip())
                pairs[path[0]] = (key_first, first, begin + equals + 1 + len(value.rstrip()))
            begin = j + 1
        j += 1
    return pairs


def _replace(lines: list[str], above: dict[int, list[str]], statement: _Statement, key: str,
             note: str, new: float | list[float], target: str, where: str) -> None:
    """The value of the ``key`` line set to ``new``, the line's comment kept. An array
    (a coefficient against speed) may run over several lines: it is written on the first,
    the comment after its closing bracket kept, and its other lines left empty (so every
    other statement keeps its line)."""
    line = lines[statement.first]
    if isinstance(new, list):
        match = re.match(r"(\s*)([^=]*=\s*)\[", line)
        if match is None:
            raise ValueError(f"{where}: target {target!r}: cannot edit the '{key}' line "
                             f"{line!r}")
        tail = _after_array(lines, statement, match.end() - 1)
        lines[statement.first] = match.group(1) + match.group(2) + _text(new) + tail
        for i in range(statement.first + 1, statement.last + 1):
            lines[i] = _cr(lines[i])
    else:
        match = re.match(r"(\s*)([^=]*=\s*)([^\s#]+)", line)
        if statement.last != statement.first or match is None:
            raise ValueError(f"{where}: target {target!r}: cannot edit the '{key}' line "
                             f"{line!r}")
        lines[statement.first] = match.group(1) + match.group(2) + _text(new) + \
            line[match.end():]
    above.setdefault(statement.first, []).append(match.group(1) + note + _cr(line))


def _after_array(lines: list[str], statement: _Statement, start: int) -> str:
    """What follows the closing bracket of the array that opens at column ``start`` of the
    statement's first line (its comment, and the line's carriage return)."""
    text = "\n".join(lines[statement.first:statement.last + 1])
    depth, j = 0, start
    while j < len(text):
        char = text[j]
        if char == "#":  # a comment inside a multi-line array runs to its line's end
            newline = text.find("\n", j)
            j = len(text) if newline < 0 else newline
            continue
        depth += {"[": 1, "]": -1}.get(char, 0)
        if depth == 0:
            break
        j += 1
    return text[j + 1:].split("\n")[-1] if "\n" in text[j + 1:] else text[j + 1:]


def _rename(lines: list[str], above: dict[int, list[str]], below: dict[int, list[str]],
            statement: _Statement, edit: _Edit, note: str, target: str, where: str) -> None:
    """The line of ``edit.rename`` rewritten as ``edit.key = new`` (its comment kept), with
    the companion key on a new line under it."""
    line = lines[statement.first]
    match = re.match(r"(\s*)([^=]*=\s*)([^\s#]+)", line)
    if statement.last != statement.first or match is None:
        raise ValueError(f"{where}: target {target!r}: cannot edit the '{edit.rename}' line "
                         f"{line!r}")
    indent = match.group(1)
    lines[statement.first] = f"{indent}{edit.key} = {edit.new!r}{line[match.end():]}"
    above.setdefault(statement.first, []).append(indent + note + _cr(line))
    key, value = edit.companion
    below.setdefault(statement.first, []).append(f"{indent}{key} = {value!r}{_cr(line)}")


def _insert(lines: list[str], below: dict[int, list[str]], name: _Statement | None,
            edit: _Edit, note: str, target: str, where: str) -> None:
    if name is None:
        raise ValueError(f"{where}: target {target!r}: the table has no name = ... line to "
                         f"write '{edit.key}' after")
    line = lines[name.last]
    indent = re.match(r"\s*", lines[name.first]).group(0)
    added = [(edit.key, edit.new), *([edit.companion] if edit.companion else [])]
    below.setdefault(name.last, []).extend(
        [indent + note + _cr(line), *(f"{indent}{key} = {value!r}{_cr(line)}"
                                      for key, value in added)])


def _cr(line: str) -> str:
    """The carriage return of a CRLF line (lines are split at LF)."""
    return "\r" if line.endswith("\r") else ""


def _with_inserted(lines: list[str], above: dict[int, list[str]],
                   below: dict[int, list[str]]) -> list[str]:
    result = []
    for i, line in enumerate(lines):
        result += above.get(i, []) + [line] + below.get(i, [])
    return result


def _statements(lines: list[str]) -> list[_Statement]:
    """Headers and key/value pairs in order; a pair may run over several lines (arrays,
    inline tables and multi-line strings are followed to their end)."""
    statements, i = [], 0
    while i < len(lines):
        stripped = lines[i].strip()
        if not stripped or stripped.startswith("#"):
            i += 1
            continue
        first, depth, quote = i, *_advance(lines[i], 0, "")
        while (depth > 0 or quote) and i + 1 < len(lines):
            i += 1
            depth, quote = _advance(lines[i], depth, quote)
        statements.append(_classify(lines[first], first, i))
        i += 1
    return statements


def _classify(line: str, first: int, last: int) -> _Statement:
    text = line[:_outside_quotes(line, "#")].strip()
    if text.startswith("["):
        header = "[[" if text.startswith("[[") else "["
        closing = "]" * len(header)
        name = text[len(header):-len(header)] if text.endswith(closing) else ""
        return _Statement(first, last, _key_path(name), header)
    return _Statement(first, last, _key_path(text[:_outside_quotes(text, "=")]))


_KEY_PART = re.compile(r'\s*("(?:[^"\\]|\\.)*"|\'[^\']*\'|[A-Za-z0-9_-]+)\s*')


def _key_path(text: str) -> tuple[str, ...] | None:
    """``a."b c".d`` -> ("a", "b c", "d"); None when ``text`` is not a TOML key."""
    parts, j = [], 0
    while True:
        match = _KEY_PART.match(text, j)
        if match is None:
            return None
        token = match.group(1)
        parts.append(tomllib.loads(f"x = {token}")["x"] if token[0] in "\"'" else token)
        j = match.end()
        if j == len(text):
            return tuple(parts)
        if text[j] != ".":
            return None
        j += 1


def _outside_quotes(line: str, char: str) -> int:
    """Index of the first ``char`` outside strings (len(line) if there is none)."""
    j = 0
    while j < len(line):
        if line[j] in "\"'":
            end = _closing(line, j + 1, line[j])
            j = len(line) if end < 0 else end
            continue
        if line[j] == char:
            return j
        j += 1
    return len(line)


def _advance(line: str, depth: int, quote: str) -> tuple[int, str]:
    """Bracket depth and open multi-line string quote after reading ``line``."""
    j = 0
    while j < len(line):
        if quote:
            end = _closing(line, j, quote)
            if end < 0:
                return depth, quote
            j, quote = end, ""
            continue
        char = line[j]
        if char == "#":
            break
        if line.startswith('"""', j) or line.startswith("'''", j):
            j, quote = j + 3, line[j:j + 3]
            continue
        if char in "\"'":
            end = _closing(line, j + 1, char)
            j = len(line) if end < 0 else end
            continue
        depth += (char in "[{") - (char in "]}")
        j += 1
    return depth, quote


def _closing(line: str, j: int, quote: str) -> int:
    """Index just past the ``quote`` that closes a string open at ``j``, or -1."""
    while j < len(line):
        if quote[0] == '"' and line[j] == "\\":
            j += 2
            continue
        if line.startswith(quote, j):
            end = j + len(quote)
            while len(quote) == 3 and end < len(line) and line[end] == quote[0] and end - j < 5:
                end += 1
            return end
        j += 1
    return -1
