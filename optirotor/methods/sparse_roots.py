"""The lowest roots of a synchronous pencil (K - mu B) x = 0 on sparse matrices, with a count
that proves none was missed.

For K Hermitian positive definite and B Hermitian (indefinite: a thin disk's m - g), write
S = K^-1/2 B K^-1/2, Hermitian with real eigenvalues nu_i. The pencil's roots are
mu_i = 1/nu_i (nu_i = 0: an infinite root, a dof without mass), all real, and

    K - c B = K^1/2 (I - c S) K^1/2,

a congruence, so by Sylvester's law of inertia K - c B has as many negative eigenvalues as
I - c S, whose eigenvalues are 1 - c nu_i. For c > 0, 1 - c nu_i < 0 exactly when
nu_i > 1/c, that is when 0 < mu_i < c. So the number of roots in (0, c), multiplicities
included, is the number of negative eigenvalues of K - c B, and that is the number of
negative entries of D in any factorisation K - c B = L D L^H with L unit lower triangular
(a congruence again). The roots themselves come from Lanczos (ARPACK) on B x = nu K x in
the K inner product: the largest nu are the smallest positive mu, well separated at the
top of the spectrum, so few iterations find them. This is shift-invert about mu = 0 in the
one form whose inner product is definite: ARPACK's shift-invert of K x = mu B x needs B
definite, and its buckling mode (K's inner product) maps every root to 1 at a shift of 0.
A found set that disagrees with the count is solved again with a larger request, then left
to the dense route.

The factorisation is sparse LU without row pivoting in a symmetric ordering (SuperLU with
a diagonal pivot threshold of 0): when its row and column permutations agree,
P A P^T = L U with U = D L^H, and diag(U) is D. It is refused (None: the dense route
answers) when SuperLU pivoted off the diagonal, a pivot vanished, or the factors grew beyond
:data:`GROWTH_LIMIT`, where rounding could flip a pivot's sign.
A massless dof needs no condensation: its zero row and column of B add an infinite root,
counted by neither side, and the finite roots are those of the condensed pencil.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

CUT_MARGIN = 1e-6
"""The count is taken at c = (1 + this) times the cut-off, so that a root within rounding of
the cut-off (both solvers agree to ~1e-8 relative or better) is inside the counted interval
and found, and the reported roots are filtered at the cut-off itself afterwards. A root
within rounding of c lies above the cut-off; should the count and the Lanczos root fall on
different sides of c, they disagree and the dense route answers."""
GROWTH_LIMIT = 1e8
"""Largest max|L| max|U| / max|A| of a factorisation A = L U allowed. LU without pivoting is
exact for a nearby A + E with |E| <= n eps |L| |U| (to first order), so below this growth
the worst case is n eps 1e8 of A's largest entry; the measured growth on the bundled and
the 50- and 400-element Jeffcott rotors, with cuts next to and between their roots, is
below 1e6. A pivot whose sign rounding flipped would also have to be matched by a root the
Lanczos solve missed for the count to be accepted (the two are independent computations)."""
EXTRA_PAIRS = 4
"""Eigenpairs requested beyond the roots wanted: Lanczos converges the top of the wanted
set faster with a few more vectors, and a root the count reveals late is often among
them."""


def hermitian(A: np.ndarray) -> bool:
    """True when ``A`` equals its conjugate transpose exactly (the assembly builds both
    triangles from the same numbers)."""
    return bool(np.array_equal(A, A.conj().T))


def negative_pivots(A: scipy.sparse.csc_matrix) -> tuple[int, object] | None:
    """(number of negative eigenvalues of Hermitian ``A``, its factorisation), from
    A = P^T L D L^H P; None when the factorisation is not usable (see the module)."""
    try:
        lu = scipy.sparse.linalg.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                      options={"SymmetricMode": True})
    except RuntimeError:  # an exactly singular pivot
        return None
    if not np.array_equal(lu.perm_r, lu.perm_c):
        return None
    pivots = lu.U.diagonal()
    growth = abs(lu.L).max() * abs(lu.U).max()
    if not (np.all(np.isfinite(pivots)) and np.all(pivots != 0.0)
            and growth <= GROWTH_LIMIT * abs(A).max()):
        return None
    return int(np.count_nonzero(pivots.real < 0.0)), lu


def roots_below(K: scipy.sparse.csc_matrix, B: scipy.sparse.csc_matrix, cut: float) -> int | None:
    """How many roots of (K - mu B) x = 0 lie in (0, ``cut``): the negative eigenvalues of
    K - cut B (Sylvester, see the module); None when its factorisation is not usable."""
    counted = negative_pivots((K - cut * B).tocsc())
    return None if counted is None else counted[0]


def lanczos_roots(K: scipy.sparse.csc_matrix, B: scipy.sparse.csc_matrix, stiffness_lu,
                  pairs: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``pairs`` largest nu of B x = nu K x (K positive definite, factorised as
    ``stiffness_lu``) as the positive roots mu = 1/nu, ascending, with their vectors."""
    operator = scipy.sparse.linalg.LinearOperator(K.shape, matvec=stiffness_lu.solve,
                                                  dtype=K.dtype)
    rng = np.random.default_rng(0)  # a fixed start: the same roots on every run
    start = rng.standard_normal(K.shape[0]).astype(K.dtype)
    nu, vectors = scipy.sparse.linalg.eigsh(B, k=pairs, M=K, Minv=operator, which="LA",
                                            v0=start)
    positive = nu > 0.0
    mu, vectors = 1.0 / nu[positive], vectors[:, positive]
    order = np.argsort(mu)
    return mu[order], vectors[:, order]


def sparse_synchronous_roots(K: np.ndarray, B: np.ndarray, max_mu: float = np.inf,
                             lowest: int | None = None, pairs: int | None = None
                             ) -> tuple[np.ndarray, np.ndarray] | None:
    """The positive roots mu (ascending) of (K - mu B) x = 0 in (0, c) and their vectors
    (unit 2-norm, complex, on every dof), proved complete by the count of
    :func:`roots_below` at c: c = (1 + :data:`CUT_MARGIN`) ``max_mu``, or with ``lowest``
    (1 + :data:`CUT_MARGIN`) times the ``lowest``-th root when that is lower. So every root
    up to ``max_mu``, or the ``lowest`` lowest ones, are among them (the caller filters).

    None when the sparse route cannot vouch for its answer: K or B not Hermitian, K not
    positive definite, a factorisation not usable, neither a cut-off nor ``lowest`` given,
    or the found roots short of the count after a larger request (then the dense solve
    answers). ``pairs`` fixes the first Lanczos request (default: the roots wanted plus
    :data:`EXTRA_PAIRS`), to test the count's check.
    """
    if not (hermitian(K) and hermitian(B)) or (lowest is None and not np.isfinite(max_mu)):
        return None
    dtype = np.result_type(K.dtype, B.dtype)
    K_sparse = scipy.sparse.csc_matrix(K, dtype=dtype)
    B_sparse = scipy.sparse.csc_matrix(B, dtype=dtype)
    factor = negative_pivots(K_sparse)
    if factor is None or factor[0] > 0:  # K not positive definite: the proof does not hold
        return None
    n = K.shape[0]
    cut = (1.0 + CUT_MARGIN) * max_mu
    total = None
    if np.isfinite(cut):
        total = roots_below(K_sparse, B_sparse, cut)
        if total is None:
            return None
    wanted = min(w for w in (total, lowest) if w is not None)
    if wanted == 0:
        return np.zeros(0), np.zeros((n, 0), dtype=complex)
    requests = [pairs or wanted + EXTRA_PAIRS, 2 * wanted + 2 * EXTRA_PAIRS]
    for request in requests:
        if request >= n - 1:  # ARPACK needs k < n - 1; the dense solve is as cheap
            return None
        mu, vectors = lanczos_roots(K_sparse, B_sparse, factor[1], request)
        top, count = cut, total
        if wanted != total:  # the lowest roots: counted just above the highest one wanted
            if len(mu) < wanted:
                continue
            top = min(cut, (1.0 + CUT_MARGIN) * mu[wanted - 1])
            count = roots_below(K_sparse, B_sparse, top)
            if count is None:
                return None
        inside = mu < top
        if np.count_nonzero(inside) == count:
            found = vectors[:, inside].astype(complex)
            return mu[inside], found / np.linalg.norm(found, axis=0)
    return None
