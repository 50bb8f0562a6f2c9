"""Result files on disk: written whole or not at all, finite numbers only, with the
permissions the user's umask gives any new file."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

from optirotor.spec.errors import NumericalError


def non_finite_field(data, where: str = "") -> str | None:
    """The path ("campbell.log_dec[3][0]") of the first NaN or infinite number in ``data``,
    or None: JSON has no such numbers, and a result that holds one is not a result.

    Examples
    --------
    >>> non_finite_field({"a": [1.0, {"b": float("nan")}]})
    'a[1].b'
    """
    if isinstance(data, float):
        return None if math.isfinite(data) else where
    if isinstance(data, dict):
        items = ((f"{where}.{key}" if where else str(key), value) for key, value in data.items())
    elif isinstance(data, list | tuple):
        items = ((f"{where}[{i}]", value) for i, value in enumerate(data))
    else:
        return None
    for inner, value in items:
        found = non_finite_field(value, inner)
        if found is not None:
            return found
    return None


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to a temporary file beside ``path``, then rename it over ``path``:
    a reader sees the old file or the whole new one, never half of one. The file gets the
    permissions the user's umask gives any new file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            stream.write(text)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def json_text(data: dict, name: str) -> str:
    """``data`` as the JSON text of a result file; NumericalError naming the field if it
    holds NaN or infinity (nothing is written then)."""
    bad = non_finite_field(data)
    if bad is not None:
        raise NumericalError(f"{name}: field {bad} is NaN or infinite; the result is not "
                             "written")
    return json.dumps(data, indent=1, allow_nan=False) + "\n"


def write_json_atomic(path: str | Path, data: dict) -> None:
    """Write ``data`` as JSON (finite numbers only) with :func:`write_text_atomic`."""
    write_text_atomic(path, json_text(data, Path(path).name))
