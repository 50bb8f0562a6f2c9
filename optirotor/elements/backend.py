"""Build small matrices from scalar entries that may be floats or CasADi symbols.

Element functions write their physics with plain arithmetic on scalars; :func:`matrix`
turns the nested rows into a numpy array when every entry is a number, and into a CasADi
matrix of the entries' kind otherwise, so one function serves analysis and optimisation.
"""

from __future__ import annotations

from collections.abc import Sequence
from numbers import Real
from typing import Any

import numpy as np

_NUMBER_TYPES = frozenset({float, int, np.float64, np.int64})


def is_numeric(value: Any) -> bool:
    """True for plain numbers (Python or numpy), False for CasADi expressions.

    (numpy would silently turn a CasADi SX into a float array, so the test is explicit.)
    """
    return type(value) in _NUMBER_TYPES or isinstance(value, (Real, np.number))


def matrix(rows: Sequence[Sequence[Any]]) -> Any:
    """A matrix from its rows of scalar entries.

    Examples
    --------
    >>> matrix([[1.0, 2.0], [3.0, 4.0]]).shape
    (2, 2)
    >>> import casadi
    >>> x = casadi.SX.sym("x")
    >>> matrix([[x, 0.0], [0.0, 2 * x]]).shape
    (2, 2)
    """
    if all(is_numeric(entry) for row in rows for entry in row):
        return np.array(rows, dtype=float)
    import casadi

    return casadi.vertcat(*[casadi.horzcat(*row) for row in rows])
