"""Exception types that name what was wrong and where."""

from __future__ import annotations


class OptirotorError(Exception):
    """Base class of every error optirotor raises on purpose."""


class ProblemError(OptirotorError):
    """An invalid problem file or data file.

    Attributes ``file``, ``table`` and ``field`` say where; ``reason`` says what is wrong
    and what would be valid.

    Examples
    --------
    >>> str(ProblemError("must be > 0, got -1.0", file="p.toml", table="rotor.shaft[1]",
    ...                  field="length"))
    "p.toml: [rotor.shaft[1]] field 'length': must be > 0, got -1.0"
    """

    def __init__(self, reason: str, file: str | None = None, table: str | None = None,
                 field: str | None = None) -> None:
        self.reason = reason
        self.file = file
        self.table = table
        self.field = field
        super().__init__(self._compose())

    def __reduce__(self):
        """Pickled as its parts (it crosses process pools), not as its composed message:
        rebuilt from the message it would say "<problem>: " twice."""
        return type(self), (self.reason, self.file, self.table, self.field)

    def _compose(self) -> str:
        where = [str(self.file) if self.file else "<problem>"]
        if self.table:
            where.append(f"[{self.table}]")
        if self.field:
            where.append(f"field '{self.field}'")
        return f"{where[0]}: {' '.join(where[1:])}{': ' if len(where) > 1 else ''}{self.reason}"


class NumericalError(OptirotorError):
    """A computation that could not be carried out (singular system, failed root search)."""
