"""Banded solves of the dynamic stiffness Z(W) = K - W^2 M + i W (C + W G) over a speed grid.

A shaft element couples the dofs of two neighbouring nodes, so the finite-element matrices
are banded but for a few dofs numbered far away: the supports' own dofs (after the shaft's)
and the journal-support blocks of bearings and seals. A reverse Cuthill-McKee ordering of the
union sparsity pattern of M, K, C, G and every K_D term brings all of them into a band of
``lower`` sub- and ``upper`` super-diagonals, found once per sweep (the natural order when
its band is as narrow: a rotor without far supports, which the reordering can widen by
one). Each speed's Z is then
written straight into LAPACK's band storage (the same entries the dense route builds, in
the same floating-point operations) and factored by LU with partial pivoting (zgbtrf) in
O(n lower (lower + upper)) operations and O(n (2 lower + upper)) memory, against O(n^3) and
O(n^2) for the dense LU: a sweep costs linear time in the dofs and in the speed points.
Massless dofs (zero diagonal in M) need no special care: the pivoting is the dense route's
partial pivoting restricted to the band, and Z is regular.

The dense route (:func:`numpy.linalg.solve`) stays the reference and serves small models,
where a batched dense solve beats a Python loop of banded ones (:data:`MIN_DOFS`).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import scipy.sparse
from scipy.linalg.lapack import zgbtrf, zgbtrs
from scipy.sparse.csgraph import reverse_cuthill_mckee

TWO_PI = 2.0 * math.pi
MIN_DOFS = 50
"""Banded solves for models of at least this many dofs (an isotropic rotor's complex
coordinates: half its real dofs). Measured on the bundled Jeffcott rotor with its shaft cut
finer (500 speeds, one BLAS thread), banded time over dense: 1.28 at 34 complex dofs, 0.91
at 54, 0.16 at 102; on the real dofs 1.19 at 44, 0.54 at 68, 0.20 at 108. Below ~50 dofs
the banded loop's per-speed overhead (~0.1 ms of Python and LAPACK calls) costs more than
the batched dense solve it replaces."""
MAX_BAND_FRACTION = 0.25
"""Dense instead when the band (lower + upper + 1) is wider than this fraction of the dofs:
the banded LU's n b^2 flops then approach the dense n^3 / 3, which runs at a higher rate."""


@dataclass(frozen=True)
class BandedPencil:
    """M, K, C, G of a model in LAPACK band storage under a bandwidth-reducing ordering,
    with the model's K_D terms: each speed's dynamic stiffness in O(n band) operations."""

    order: np.ndarray
    """Dof at each position of the banded ordering (Z_banded = Z[order][:, order])."""
    lower: int
    """Sub-diagonals of the permuted Z."""
    upper: int
    """Super-diagonals of the permuted Z."""
    bands: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    """M, K, C, G, each (2 lower + upper + 1, n) in zgbtrf's storage: entry (i, j) of the
    permuted matrix at row lower + upper + i - j, column j; the top ``lower`` rows are
    left for the LU's fill."""
    kd: object
    """The model's :class:`~optirotor.model.kd.KDTerms`."""

    @property
    def size(self) -> int:
        """Dofs."""
        return len(self.order)

    def storage(self, rows, columns) -> tuple[np.ndarray, np.ndarray]:
        """(band row, column) in the band storage of the model's dof pairs (rows, columns)."""
        position = np.empty(self.size, dtype=int)
        position[self.order] = np.arange(self.size)
        i, j = position[np.asarray(rows)], position[np.asarray(columns)]
        return self.lower + self.upper + i - j, j

    def dynamic_stiffness(self, omega: np.ndarray, kd_values: np.ndarray | None = None
                          ) -> Iterator[np.ndarray]:
        """Z(W) in band storage for every W of ``omega`` (rad/s), one array per speed (a
        new one each, for zgbtrf to overwrite), with every K_D term: the K_D rows at
        omega / 2 pi (``kd_values``, speeds x terms, when already evaluated) and each
        coefficient block at its synchronous speed, as
        :meth:`~optirotor.model.kd.KDTerms.add_dynamic` adds them to the dense Z."""
        omega = np.asarray(omega, dtype=float)
        M, K, C, G = self.bands
        diagonal = rows = None
        if self.kd.rows:
            kd_values = (self.kd.values(omega / TWO_PI) if kd_values is None else kd_values)
            diagonal, rows = self.storage(self.kd.rows, self.kd.rows)
        blocks = []
        for block in self.kd.blocks:
            dofs = np.asarray(block.dofs)
            where = self.storage(np.repeat(dofs, len(dofs)), np.tile(dofs, len(dofs)))
            blocks.append((where, block.dynamic_change(omega).reshape(len(omega), -1)))
        for k, w in enumerate(omega):
            Z = np.empty(K.shape, dtype=complex)
            np.multiply(-w ** 2, M, out=Z.real)
            Z.real += K
            np.multiply(w, C, out=Z.imag)
            Z.imag += w ** 2 * G
            if diagonal is not None:
                for j in range(len(rows)):  # terms may share a row: add one at a time
                    Z[diagonal[j], rows[j]] += kd_values[k, j]
            for where, change in blocks:
                Z[where] += change[k]
            yield Z

    def factors(self, omega: np.ndarray, kd_values: np.ndarray | None = None
                ) -> Iterator[BandedLU]:
        """The LU factorisation of Z(W) for every W of ``omega``, in turn."""
        for Z in self.dynamic_stiffness(omega, kd_values):
            yield BandedLU.of(Z, self)

    def solve(self, omega: np.ndarray, forces: np.ndarray,
              kd_values: np.ndarray | None = None) -> np.ndarray:
        """x (speeds, dofs) with Z(W) x = ``forces`` (speeds, dofs) at every W of ``omega``."""
        x = np.empty((len(omega), self.size), dtype=complex)
        for k, lu in enumerate(self.factors(omega, kd_values)):
            x[k] = lu.solve(forces[k])
        return x


@dataclass(frozen=True)
class BandedLU:
    """zgbtrf's LU factors of one Z, solving in the model's own dof order."""

    lu: np.ndarray
    pivots: np.ndarray
    pencil: BandedPencil

    @classmethod
    def of(cls, Z: np.ndarray, pencil: BandedPencil) -> BandedLU:
        """Factor ``Z`` (band storage, overwritten).

        Raises
        ------
        numpy.linalg.LinAlgError
            When Z is singular, as the dense route's solve does."""
        lu, pivots, info = zgbtrf(Z, pencil.lower, pencil.upper, overwrite_ab=1)
        if info > 0:
            raise np.linalg.LinAlgError("Singular matrix")
        return cls(lu, pivots, pencil)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """Z^-1 ``rhs``: (dofs,) or (dofs, columns), in and out in the model's dof order."""
        order = self.pencil.order
        b = np.asarray(rhs, dtype=complex)[order]
        x, _ = zgbtrs(self.lu, self.pencil.lower, self.pencil.upper,
                      b if b.ndim == 2 else b[:, None], self.pivots, overwrite_b=1)
        out = np.empty_like(x)
        out[order] = x
        return out if b.ndim == 2 else out[:, 0]


def sparsity(model) -> scipy.sparse.csr_matrix:
    """The union pattern of M, K, C, G of ``model`` (a
    :class:`~optirotor.model.kd.Matrices` or a rotor model) and of its K_D terms: the
    diagonal entries of the K_D rows and the full d x d block of each coefficient block."""
    pattern = ((model.M != 0) | (model.K != 0) | (model.C != 0) | (model.G != 0))
    rows = np.asarray(model.kd.rows, dtype=int)
    pattern[rows, rows] = True
    for block in model.kd.blocks:
        pattern[np.ix_(block.dofs, block.dofs)] = True
    np.fill_diagonal(pattern, True)
    return scipy.sparse.csr_matrix(pattern | pattern.T)


def banded_pencil(model, force: bool = False) -> BandedPencil | None:
    """The banded form of ``model``'s dynamic stiffness, or None when the dense route is
    the faster (fewer than :data:`MIN_DOFS` dofs, or a band wider than
    :data:`MAX_BAND_FRACTION` of them) unless ``force`` (tests compare both routes).

    Examples
    --------
    >>> import optirotor
    >>> model = optirotor.assemble(optirotor.load_problem("problems/jeffcott.toml"))
    >>> pencil = banded_pencil(model, force=True)
    >>> pencil.size, pencil.lower, pencil.upper
    (44, 7, 7)
    """
    n = model.K.shape[0]
    if n < MIN_DOFS and not force:
        return None
    pattern = sparsity(model)
    reordered = np.asarray(reverse_cuthill_mckee(pattern, symmetric_mode=True), dtype=int)
    order, permuted, lower, upper = min((_band(pattern, o) for o in (np.arange(n), reordered)),
                                        key=lambda band: band[2] + band[3])
    if lower + upper + 1 > MAX_BAND_FRACTION * n and not force:
        return None
    rows, columns = order[permuted.row], order[permuted.col]
    where = (lower + upper + permuted.row - permuted.col, permuted.col)
    bands = []
    for matrix in (model.M, model.K, model.C, model.G):
        band = np.zeros((2 * lower + upper + 1, n))
        band[where] = matrix[rows, columns]
        bands.append(band)
    return BandedPencil(order, lower, upper, tuple(bands), model.kd)


def _band(pattern: scipy.sparse.csr_matrix, order: np.ndarray):
    """(order, the pattern reordered (COO), its sub- and super-diagonals)."""
    permuted = pattern[order][:, order].tocoo()
    offset = permuted.row - permuted.col
    return order, permuted, int(max(offset.max(), 0)), int(max(-offset.min(), 0))
