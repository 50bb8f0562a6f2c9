"""Bearing and seal (journal to support or ground), support (mass on spring/damper to
ground), and a bearing's or seal's coefficients against rotor speed (:class:`SpeedTable`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from optirotor.elements.backend import matrix


def link_element(coefficients: Any) -> Any:
    """4 x 4 matrix of a 2 x 2 link between journal (x, y) and support (x, y).

    Force on the journal -S (u_j - u_s), on the support +S (u_j - u_s), for S = K or C.

    Examples
    --------
    >>> link_element([[1.0, 2.0], [3.0, 4.0]])[0].tolist()
    [1.0, 2.0, -1.0, -2.0]
    """
    s = coefficients
    return matrix([[s[0][0], s[0][1], -s[0][0], -s[0][1]],
                   [s[1][0], s[1][1], -s[1][0], -s[1][1]],
                   [-s[0][0], -s[0][1], s[0][0], s[0][1]],
                   [-s[1][0], -s[1][1], s[1][0], s[1][1]]])


def ground_element(coefficients: Any) -> Any:
    """2 x 2 matrix of a link from (x, y) to ground."""
    s = coefficients
    return matrix([[s[0][0], s[0][1]], [s[1][0], s[1][1]]])


def support_mass(mass: Any) -> Any:
    """2 x 2 mass matrix of a support in (x, y)."""
    return matrix([[mass, 0.0], [0.0, mass]])


def diagonal(pair: Any) -> list[list[Any]]:
    """[[a, 0], [0, b]] from (a, b)."""
    return [[pair[0], 0.0], [0.0, pair[1]]]


COEFFICIENTS = ("kxx", "kxy", "kyx", "kyy", "cxx", "cxy", "cyx", "cyy", "mxx", "myy")
"""The coefficients of a bearing or seal, in the order of :class:`SpeedTable`'s columns."""
OUTSIDE_RULES = ("refuse", "hold", "linear")
"""What a speed table does outside its speeds: refuse (a ProblemError), hold the end
values, or extrapolate linearly with the interpolant's end slope."""
SPEED_SLACK = 1e-6
"""Relative slack at the ends of a speed table within which a speed counts as inside it
(the end value is used): root finders step a hair past the ends of the range they scan."""


def coefficient_matrices(values: Any) -> tuple[Any, Any, Any]:
    """(K, C, M), each [[xx, xy], [yx, yy]], from the ten :data:`COEFFICIENTS` (last axis of
    ``values``; leading axes kept: a stack over speeds).

    Examples
    --------
    >>> K, C, M = coefficient_matrices(np.arange(10.0))
    >>> K.tolist(), M.tolist()
    ([[0.0, 1.0], [2.0, 3.0]], [[8.0, 0.0], [0.0, 9.0]])
    """
    v = np.asarray(values, dtype=float)
    K = np.stack([v[..., 0:2], v[..., 2:4]], axis=-2)
    C = np.stack([v[..., 4:6], v[..., 6:8]], axis=-2)
    M = np.zeros(v.shape[:-1] + (2, 2))
    M[..., 0, 0], M[..., 1, 1] = v[..., 8], v[..., 9]
    return K, C, M


@dataclass(frozen=True)
class SpeedTable:
    """A bearing's or seal's coefficients against rotor speed: each of the ten
    :data:`COEFFICIENTS` interpolated between the speeds by a shape-preserving piecewise
    cubic Hermite polynomial (PCHIP, :class:`scipy.interpolate.PchipInterpolator`, as ROSS
    interpolates its bearing tables), which passes through every value and does not
    overshoot them (a table of non-negative values stays non-negative).

    Outside its speeds the table follows ``outside``: "refuse" raises a ProblemError naming
    ``file``, ``table`` and ``key``, "hold" keeps the end values, "linear" continues with
    the interpolant's end slope (ROSS's extrapolation). At rest (W = 0) a table that does
    not reach 0 under "refuse" holds its lowest speed's values instead of refusing: the
    modes at rest are reported with them (the analysis warns, see
    :meth:`reaches_rest`).

    Examples
    --------
    >>> kxx = np.outer([1e7, 2e7, 2.5e7], np.eye(10)[0])  # kxx only, at 0, 50 and 100 Hz
    >>> table = SpeedTable(np.array([0.0, 50.0, 100.0]), kxx, outside="hold")
    >>> [round(float(table(f)[0])) for f in (25.0, 50.0, 200.0)]  # 200 Hz: held
    [15729167, 20000000, 25000000]
    """

    speed_hz: np.ndarray
    """Rotor speeds, Hz, strictly ascending (at least two)."""
    values: np.ndarray
    """(speeds, 10): the :data:`COEFFICIENTS` at each speed, SI."""
    outside: str = "refuse"
    """One of :data:`OUTSIDE_RULES`."""
    file: str = "<problem>"
    """The file the table came from (the problem file or a CSV file), for messages."""
    table: str | None = None
    """Where it was declared, e.g. "bearing[1]", for messages."""
    key: str = "speed_rpm"
    """The field that gave the speeds, for messages."""
    written: np.ndarray | None = field(default=None, compare=False, repr=False)
    """The values as the problem gives them, kept once a design scale has been set
    (:meth:`scaled`): every scale multiplies these. None: no scale set."""
    _pchip: Any = field(init=False, repr=False, compare=False)
    _slopes: tuple = field(init=False, repr=False, compare=False)
    _derivative: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        from scipy.interpolate import PchipInterpolator

        speed = np.asarray(self.speed_hz, dtype=float)
        values = np.asarray(self.values, dtype=float)
        object.__setattr__(self, "speed_hz", speed)
        object.__setattr__(self, "values", values)
        pchip = PchipInterpolator(speed, values, axis=0, extrapolate=False)
        slope = pchip.derivative()
        object.__setattr__(self, "_pchip", pchip)
        object.__setattr__(self, "_derivative", slope)
        object.__setattr__(self, "_slopes", (slope(speed[0]), slope(speed[-1])))

    @property
    def range_hz(self) -> tuple[float, float]:
        """Lowest and highest speed of the table, Hz."""
        return float(self.speed_hz[0]), float(self.speed_hz[-1])

    def covers(self, lo_hz: float, hi_hz: float) -> bool:
        """True when [lo_hz, hi_hz] lies inside the table's speeds (to :data:`SPEED_SLACK`)."""
        a, b = self.range_hz
        slack = SPEED_SLACK * max(b, 1e-300)
        return lo_hz >= a - slack and hi_hz <= b + slack

    def reaches_rest(self) -> bool:
        """True when the table answers at W = 0 on its own: it starts at 0, or ``outside``
        says what to do below its speeds. False: at rest it holds the lowest speed's values
        (the "refuse" rule's exception for the modes at rest)."""
        return self.outside != "refuse" or self.covers(0.0, 0.0)

    def __call__(self, speed_hz, checked: bool = True) -> np.ndarray:
        """The ten coefficients at ``speed_hz`` (a float: shape (10,); an array: (..., 10)).

        Raises
        ------
        ProblemError
            Under "refuse" (and ``checked``), a speed other than 0 outside the table.
        """
        w = np.asarray(speed_hz, dtype=float)
        a, b = self.range_hz
        if checked and self.outside == "refuse" and w.size:
            outside = (w != 0.0) & ~((w >= a - SPEED_SLACK * b) & (w <= b + SPEED_SLACK * b))
            if outside.any():
                self._refuse(float(w[outside].min()), float(w[outside].max()))
        inside = np.clip(w, a, b)
        value = self._pchip(inside)
        if self.outside == "linear":
            low, high = self._slopes
            value = value + np.where((w < a)[..., None], (w - a)[..., None] * low, 0.0) \
                + np.where((w > b)[..., None], (w - b)[..., None] * high, 0.0)
        return value

    def matrices(self, speed_hz, checked: bool = True) -> tuple[np.ndarray, np.ndarray,
                                                                   np.ndarray]:
        """(K, C, M) at ``speed_hz`` (:func:`coefficient_matrices` of :meth:`__call__`)."""
        return coefficient_matrices(self(speed_hz, checked))

    def slopes(self, speed_hz) -> np.ndarray:
        """d/dW of the ten coefficients (per Hz) at ``speed_hz``, as :meth:`__call__`
        evaluates them: the interpolant's derivative inside the speeds, outside 0 under
        "hold" and the end slope under "linear" (under "refuse" outside only at rest, where
        the lowest speed's values are held: 0). At a table speed the one-sided derivatives
        of PCHIP agree (it is C1)."""
        w = np.asarray(speed_hz, dtype=float)
        a, b = self.range_hz
        slack = SPEED_SLACK * b
        inside = (w >= a - slack) & (w <= b + slack)
        value = self._derivative(np.clip(w, a, b))
        if self.outside == "linear":
            low, high = self._slopes
            return np.where((w < a)[..., None], low, np.where((w > b)[..., None], high, value))
        return np.where(inside[..., None], value, 0.0)

    def slope_matrices(self, speed_hz) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(dK, dC, dM) / dW (per Hz) at ``speed_hz`` (:meth:`slopes` as matrices)."""
        return coefficient_matrices(self.slopes(speed_hz))

    def scaled(self, k_scale: float, c_scale: float) -> SpeedTable:
        """The table with its stiffness coefficients times ``k_scale`` and its damping ones
        times ``c_scale`` (mass coefficients as they are), relative to the values as written
        (:attr:`written`): scaling twice is scaling once. PCHIP is homogeneous in the data
        (each slope is a weighted harmonic mean of secants, and its shape tests compare
        signs), so for positive factors the scaled table's interpolant is exactly the factor
        times the written one between the speeds, and so are "hold" and "linear" outside."""
        written = self.values if self.written is None else self.written
        factors = np.array([k_scale] * 4 + [c_scale] * 4 + [1.0, 1.0])
        return dataclasses.replace(self, values=written * factors[None, :], written=written)

    def _refuse(self, lowest: float, highest: float) -> None:
        from optirotor.spec.errors import ProblemError

        a, b = self.range_hz
        asked = f"{60 * lowest:g}" if lowest == highest else f"{60 * lowest:g}-{60 * highest:g}"
        raise ProblemError(f"coefficients asked at {asked} rpm, outside the table's "
                           f"{60 * a:g}-{60 * b:g} rpm (outside = \"refuse\"; give outside = "
                           "\"hold\" or \"linear\" to go beyond it)", self.file, self.table,
                           self.key)
