"""File names made from names in problem files: a safe stem that stays in its folder."""

from __future__ import annotations

import re

UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+")


def file_stem(text: str, limit: int = 80) -> str:
    """``text`` as a file-name stem: letters, digits, '_', '.', '-' kept, every other run of
    characters (path separators, '..', NUL, spaces, markup) one '_', no leading dot, at most
    ``limit`` characters; "unnamed" if nothing is left. A problem name reaches written file
    names (exploration figures) and must never leave the output folder.

    Examples
    --------
    >>> file_stem("../../escaped/pwn"), file_stem("/etc/x"), file_stem("rotor A (v2)")
    ('escaped_pwn', 'etc_x', 'rotor_A_v2')
    >>> file_stem("..."), file_stem("a\\x00b")
    ('unnamed', 'a_b')
    """
    stem = UNSAFE.sub("_", text).strip("_")
    stem = re.sub(r"\.{2,}", "_", stem).lstrip("._")[:limit]
    return stem or "unnamed"
