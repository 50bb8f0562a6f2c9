"""Frequency- and speed-dependent coefficients on a model's dofs: evaluated, added to M, K, C.

A support given by dynamic stiffness tables has no constant spring rate: at a frequency f
its K_D(f) = k + i w c enters the model as Re K_D in K and Im K_D / w in C (w = 2 pi f), or
whole into a dynamic stiffness K - w^2 M + i w C. A bearing or seal given by coefficient
tables against rotor speed has K(W), C(W), M(W) blocks that hold at the rotor speed W
whatever the frequency of the motion. Every analysis adds both, on the full model, on the
complex coordinates of an isotropic rotor and on a reduced model: this module is the one
place it is written. :class:`KDTerms` holds the terms in whatever coordinates the matrices
are: the diagonal rows with K_D tables, evaluated at the whirl frequency (every distinct
table once per frequency, range-checked, or unchecked in inner loops whose range was
checked once), and the :class:`CoefficientBlock` s of bearings and seals (2 x 2 to ground,
4 x 4 between a journal and a support), each evaluated at its own argument (the rotor
speed; the whirl frequency is provided for blocks that react to it). :class:`Matrices` is
a linear model M, K, C, G with its terms, the shape every frequency-domain and eigen-solver
reads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

TWO_PI = 2.0 * math.pi
SPEED, FREQUENCY = "speed", "frequency"
"""What a :class:`CoefficientBlock` is evaluated at: the rotor speed W (bearing and seal
tables against speed) or the frequency of the motion (as a support's K_D)."""


@dataclass(frozen=True)
class CoefficientBlock:
    """The stiffness, damping and mass coefficients of one bearing or seal as a block on the
    model's dofs: 2 x 2 on the journal (to ground) or 4 x 4 on the journal and its support
    (a link: -S (u_j - u_s) on the journal, +S (u_j - u_s) on the support).

    The assembled matrices hold the element's coefficients at rest (``rest``); a block adds
    what changes from there at its argument, so the model at rest needs no evaluation."""

    name: str
    """The bearing or seal (for the elements of a model frozen at a speed)."""
    dofs: tuple[int, ...]
    """(journal x, journal y), and (support x, support y) for a link."""
    table: Any
    """``table.matrices(x_hz, checked)`` -> (K, C, M), each 2 x 2 (or stacked over an array
    of x): a :class:`~optirotor.elements.bearing.SpeedTable`."""
    rest: tuple
    """(K, C, M) 2 x 2 at rest, as the assembled matrices hold them."""
    argument: str = SPEED
    """:data:`SPEED` (evaluated at the rotor speed) or :data:`FREQUENCY` (at the whirl
    frequency)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "dofs", tuple(int(d) for d in self.dofs))
        object.__setattr__(self, "rest", tuple(np.asarray(r, dtype=float) for r in self.rest))

    def at(self, x_hz, checked: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The element's (K, C, M), 2 x 2 (stacked over an array of ``x_hz``)."""
        return self.table.matrices(x_hz, checked)

    def changes(self, values: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(dK, dC, dM) on :attr:`dofs` of the element's ``values`` (:meth:`at`) against
        its values at rest: 2 x 2, or the 4 x 4 link pattern [[S, -S], [-S, S]]."""
        return tuple(self.pattern(value - rest)
                     for value, rest in zip(values, self.rest, strict=True))

    def dynamic_change(self, omega: np.ndarray) -> np.ndarray:
        """dK - W^2 dM + i W dC on :attr:`dofs` at the synchronous speeds ``omega`` (rad/s,
        the rotor speed and the frequency of the motion at once), shape (speeds, d, d): what
        the block adds to a dynamic stiffness matrix at each speed."""
        w = np.asarray(omega, dtype=float)
        dK, dC, dM = self.changes(self.at(w / TWO_PI))
        return dK - (w ** 2)[:, None, None] * dM + 1j * w[:, None, None] * dC

    def pattern(self, matrix: np.ndarray) -> np.ndarray:
        """A 2 x 2 (stacked) element matrix on :attr:`dofs`: itself to ground, the link
        pattern [[S, -S], [-S, S]] between a journal and its support."""
        if len(self.dofs) == 4:
            return np.concatenate([np.concatenate([matrix, -matrix], -1),
                                   np.concatenate([-matrix, matrix], -1)], -2)
        return matrix

    def slopes(self, x_hz) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """d/dx of (K, C, M) on :attr:`dofs` at ``x_hz``, per Hz (the table's
        :meth:`~optirotor.elements.bearing.SpeedTable.slope_matrices`): what the block adds
        to dZ/dW where W moves the argument."""
        return tuple(self.pattern(slope) for slope in self.table.slope_matrices(x_hz))


@dataclass(frozen=True)
class KDTerms:
    """K_D tables on the diagonal entries ``rows`` of a model's matrices, and the coefficient
    blocks of bearings and seals: :meth:`add` adds the K_D rows at one frequency,
    :meth:`add_blocks` the blocks' values (:meth:`block_values`), :meth:`evaluate` both,
    :meth:`add_dynamic` both to dynamic stiffness matrices over synchronous speeds."""

    rows: tuple[int, ...] = ()
    """Matrix row (= column) of each term."""
    tables: tuple = ()
    """The table of each term (one object may serve several rows: a support's x and y)."""
    blocks: tuple[CoefficientBlock, ...] = ()
    """Bearing and seal coefficient blocks (each at its own argument)."""
    _distinct: tuple = field(default=(), repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "rows", tuple(int(r) for r in self.rows))
        object.__setattr__(self, "tables", tuple(self.tables))
        object.__setattr__(self, "blocks", tuple(self.blocks))
        object.__setattr__(self, "_distinct", tuple({id(t): t for t in self.tables}.values()))

    @classmethod
    def of(cls, pairs, blocks=()) -> KDTerms:
        """Terms from (row, table) pairs, and coefficient blocks."""
        pairs = list(pairs)
        return cls(tuple(r for r, _ in pairs), tuple(t for _, t in pairs), tuple(blocks))

    def __bool__(self) -> bool:
        return bool(self.rows) or bool(self.blocks)

    @property
    def speed_dependent(self) -> bool:
        """True when a block is evaluated at the rotor speed: the model then has no single
        matrix pencil (no M, K, C that hold at every speed)."""
        return any(b.argument == SPEED for b in self.blocks)

    def __len__(self) -> int:
        return len(self.rows)

    def __iter__(self):
        """(row, table) pairs."""
        return iter(zip(self.rows, self.tables, strict=True))

    def on(self, rows) -> KDTerms:
        """The same tables on other rows (the coordinates of a reduced or plane model).

        Raises
        ------
        ValueError
            When blocks act: they hold on the model's own dofs, which a reduced or plane
            model does not keep; evaluate them first (the model at a speed,
            :meth:`~optirotor.model.assembly.RotorModel.at_spin`)."""
        if self.blocks:
            raise ValueError("coefficient blocks cannot move to other coordinates; "
                             "evaluate them at a speed first")
        return KDTerms(tuple(rows), self.tables)

    @property
    def distinct(self) -> tuple:
        """Every distinct table, in the order of first use."""
        return self._distinct

    @property
    def range_hz(self) -> tuple[float, float]:
        """The frequencies every table answers for."""
        ranges = [t.range_hz for t in self._distinct]
        return max(r[0] for r in ranges), min(r[1] for r in ranges)

    def values(self, frequency_hz, checked: bool = True) -> np.ndarray:
        """K_D of every term: at one frequency (a float) a vector (terms,), at an array of
        frequencies (speeds, terms); each distinct table evaluated once, range-checked (a
        ProblemError naming the table) unless ``checked`` is False. Unchecked, a
        one-element array takes the scalar route (a root finder's single step)."""
        if isinstance(frequency_hz, float | int) and not isinstance(frequency_hz, bool):
            f = float(frequency_hz)
            known = {id(t): complex(t(f) if checked else t.unchecked(f))
                     for t in self._distinct}
            return np.array([known[id(t)] for t in self.tables], dtype=complex)
        f = np.asarray(frequency_hz, dtype=float)
        if not checked and f.shape == (1,):
            return self.values(float(f[0]), checked=False)[None, :]
        known = {id(t): np.atleast_1d(t(f) if checked else t.unchecked(f))
                 for t in self._distinct}
        if not self.tables:
            return np.zeros((len(f), 0), dtype=complex)
        return np.column_stack([known[id(t)] for t in self.tables])

    def values_and_slopes(self, frequency_hz: float) -> tuple[np.ndarray, np.ndarray]:
        """K_D of every term at one frequency and d K_D / d w (per rad/s), range-checked."""
        known = {}
        for t in self._distinct:
            value, slope = t.at(frequency_hz)
            known[id(t)] = (value, slope / TWO_PI)
        return (np.array([known[id(t)][0] for t in self.tables], dtype=complex),
                np.array([known[id(t)][1] for t in self.tables], dtype=complex))

    def add(self, K: np.ndarray, C: np.ndarray, frequency_hz: float,
            values: np.ndarray | None = None, damped: bool = True,
            checked: bool = True, omega: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Copies of K and C with Re K_D added to K and Im K_D / w to C on the terms' rows
        (at f = 0 Im K_D / w is left out: a static load has no rate), K_D at
        ``frequency_hz`` unless ``values`` gives it, w = 2 pi f unless ``omega`` gives it
        (a Newton's own w, to the bit); without ``damped`` C is zero (the undamped model,
        K_D's real part only)."""
        K = K.copy()
        C = C.copy() if damped else np.zeros_like(C)
        if not self.rows:
            return K, C
        kd = self.values(float(frequency_hz), checked) if values is None else values
        rows = np.asarray(self.rows)
        K[rows, rows] += kd.real
        w = TWO_PI * float(frequency_hz) if omega is None else omega
        if damped and w > 0.0:
            C[rows, rows] += kd.imag / w
        return K, C

    def add_dynamic(self, Z: np.ndarray, values: np.ndarray,
                    omega: np.ndarray | None = None) -> np.ndarray:
        """``Z`` (speeds, n, n) with each speed's K_D (``values``: speeds x terms) added to
        the terms' diagonal entries, in place; with blocks, each block's
        dK - w^2 dM + i w dC at the synchronous speeds ``omega`` (rad/s, the rotor speed and
        the frequency of the motion at once) too."""
        for j, row in enumerate(self.rows):
            Z[:, row, row] += values[:, j]
        if self.blocks:
            w = np.asarray(omega, dtype=float)
            for block in self.blocks:
                index = np.ix_(np.arange(len(w)), block.dofs, block.dofs)
                Z[index] += block.dynamic_change(w)
        return Z

    def block_values(self, speed_hz: float, frequency_hz: float | None = None,
                     checked: bool = True, argument: str | None = None) -> list[tuple]:
        """(K, C, M) of every block (of the given ``argument`` only, when given), each at
        its own argument: ``speed_hz``, or ``frequency_hz`` (default ``speed_hz``: a
        synchronous evaluation). Range-checked unless ``checked`` is False."""
        frequency = speed_hz if frequency_hz is None else frequency_hz
        return [block.at(float(speed_hz if block.argument == SPEED else frequency), checked)
                for block in self.blocks if argument in (None, block.argument)]

    def add_blocks(self, M: np.ndarray, K: np.ndarray, C: np.ndarray, values: list[tuple],
                   damped: bool = True, argument: str | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Copies of M, K and C with each block's change from rest added (``values``: its
        :meth:`block_values` with the same ``argument``); without ``damped`` C is zero."""
        M, K = M.copy(), K.copy()
        C = C.copy() if damped else np.zeros_like(C)
        blocks = [b for b in self.blocks if argument in (None, b.argument)]
        for block, value in zip(blocks, values, strict=True):
            dK, dC, dM = block.changes(value)
            index = np.ix_(block.dofs, block.dofs)
            K[index] += dK
            M[index] += dM
            if damped:
                C[index] += dC
        return M, K, C

    def evaluate(self, M: np.ndarray, K: np.ndarray, C: np.ndarray, frequency_hz: float,
                 speed_hz: float | None = None, damped: bool = True, checked: bool = True
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M, K, C with every term: the K_D rows at ``frequency_hz`` (:meth:`add`) and each
        block at its argument (the rotor speed ``speed_hz``, default ``frequency_hz``: a
        synchronous evaluation)."""
        K, C = self.add(K, C, frequency_hz, damped=damped, checked=checked)
        if not self.blocks:
            return M, K, C
        values = self.block_values(frequency_hz if speed_hz is None else speed_hz,
                                   frequency_hz, checked)
        return self.add_blocks(M, K, C, values, damped)


@dataclass(frozen=True)
class Matrices:
    """A linear model M q'' + (C + W G) q' + K q = f with its K_D terms ``kd`` (Re in K,
    Im / w in C at the frequency of motion): what the solvers read, whether the full model,
    an isotropic rotor's complex coordinates or their synchronous form."""

    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    G: np.ndarray
    kd: KDTerms = KDTerms()

    @property
    def tabulated(self) -> bool:
        """True when K_D terms (tables against frequency) act on the model."""
        return bool(self.kd.rows)
