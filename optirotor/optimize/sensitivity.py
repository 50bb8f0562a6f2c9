"""Undamped forward synchronous critical speeds and their exact derivatives.

Forward synchronous whirl of the undamped model needs (K - mu (M - i G)) x = 0, mu = W^2
(see :mod:`optirotor.methods.csmap`). For a simple root with left vector y
(y^H (K - mu (M - i G)) = 0)

    d mu / d v = y^H (dK - mu (dM - i dG)) x / y^H (M - i G) x;

with symmetric K the pencil is Hermitian and y = x; cross-coupled stiffness (kxy != kyx)
makes it not, and y comes from the root's bordered matrix
(:func:`~optirotor.optimize.stability.left_vector`),

with x on every dof (a massless dof's part recovered from the static condensation; its
mass row is zero, so the formula holds on the full dofs). W_hz = sqrt(mu) / 2 pi.

Second derivatives (the exact Hessian Ipopt gets when the design is isotropic and affine in
its variables, :func:`critical_hessians`) come from the complex-coordinate pencil (k - mu b),
b = m - g, real and symmetric: with x^T b x = 1, A = k - mu b, dk_i, db_i the (constant)
derivatives and R_i = (dk_i - mu db_i - mu_i b) x,

    mu_i  = x^T (dk_i - mu db_i) x,
    mu_ij = R_i^T x_j + R_j^T x_i - mu_i x^T db_j x - mu_j x^T db_i x,

where the mode derivative x_i solves A x_i = -R_i with x^T b x_i = -x^T db_i x / 2 (Nelson's
bordered system, on every plane dof: a massless dof has a zero row of b and a regular row of
A). The second derivatives of k and b vanish because the model is affine in the values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from optirotor.methods.critical import (
    critical_speeds,
    forward_synchronous_roots,
    synchronous_roots,
    unverified_intervals,
)
from optirotor.methods.isotropic import lift_matrix, plane_block, plane_dofs
from optirotor.methods.statespace import StateSpace
from optirotor.methods.tabulated_critical import eigenpair, refine
from optirotor.methods.whirl import forward_dominant, whirl_fractions
from optirotor.optimize.design import AffineModel
from optirotor.optimize.stability import left_vector

TWO_PI = 2.0 * math.pi

def quadratic_forms(vectors: np.ndarray, derivatives: np.ndarray,
                    entries: tuple[np.ndarray, np.ndarray] | None = None,
                    left: np.ndarray | None = None) -> np.ndarray:
    """x_k^H D_v x_k (rows: the columns x_k of ``vectors``, columns: the variables) of
    (variables, n, n) ``derivatives``, summed over the entries some D_v touches (a support
    or bearing variable touches a few; ``entries``: those (rows, columns), when known);
    y_k^H D_v x_k with the columns y_k of ``left`` when given."""
    rows, cols = _touched(derivatives) if entries is None else entries
    left = vectors if left is None else left
    return (left[rows].conj() * vectors[cols]).T @ derivatives[:, rows, cols].T


def _touched(derivatives: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows, columns) of the entries some D_v of (variables, n, n) ``derivatives`` touches."""
    return np.nonzero(np.any(derivatives != 0.0, axis=0))


def _touched_entries(model, derivatives: tuple[np.ndarray, ...]) -> list[tuple]:
    """:func:`_touched` of each array, cached on the model while its derivatives are the same
    arrays (an affine model's are constant: found once, not per evaluation)."""
    cached = model.__dict__.get("_touched_entries")
    if cached is None or len(cached[0]) != len(derivatives) or \
            any(a is not b for a, b in zip(cached[0], derivatives, strict=True)):
        cached = (derivatives, [_touched(d) for d in derivatives])
        object.__setattr__(model, "_touched_entries", cached)  # frozen dataclasses too
    return cached[1]


@dataclass(frozen=True)
class PlaneModes:
    """The forward roots of an isotropic design's complex-coordinate pencil (k - mu b) at
    one point, kept for :func:`critical_hessians`."""
    mu: np.ndarray
    """Ascending forward roots mu = W^2 (rad^2/s^2)."""
    vectors: np.ndarray
    """Their modes on every plane dof (columns)."""
    k: np.ndarray
    b: np.ndarray
    """m - g."""

def forward_criticals(model, values: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Ascending undamped forward critical speeds (Hz) at the physical ``values`` and their
    derivatives d W / d v (rows: criticals, columns: variables). ``model``: a design model
    (:class:`~optirotor.optimize.design.AffineModel` interface).

    An isotropic design (:func:`~optirotor.methods.isotropic.plane_of`) is solved in complex
    coordinates: forward synchronous whirl z = v e^{iWt} of m z'' - i Omega g z' + k z = 0
    needs (k - mu (m - g)) v = 0, a real pencil of half the size whose roots are the forward
    ones only; the mode is lifted to the real dofs (q_X = v, q_Y = -i v), where the
    derivative formula is applied as for the two-plane pencil (for any variable, isotropic
    or not: the lifted mode is the two-plane pencil's forward vector)."""
    speeds, slopes, _ = forward_modes(model, values)
    return speeds, slopes


def forward_modes(model, values: np.ndarray, modes: bool = False
                  ) -> tuple[np.ndarray, np.ndarray, PlaneModes | None]:
    """:func:`forward_criticals` and, for an isotropic design, its complex-coordinate modes
    (None otherwise). When no variable touches the pencil (every derivative zero: a
    values-only model for finite differences, or only damping variables) the slopes are
    zero and an isotropic design's roots come from the eigenvalues alone (the same roots,
    without the eigenvectors), with no modes unless ``modes``."""
    M, K, _, G = model.matrices(values)
    dM, dK, _, dG = model.derivatives(values)
    touched = _touched_entries(model, (dM, dK, dG))
    if not modes and not any(len(rows) for rows, _ in touched):
        roots = plane_roots(model, M, K, G, vectors=False)
        if roots is not None:
            mu = roots[0]
            return np.sqrt(mu) / TWO_PI, np.zeros((len(mu), dK.shape[0])), None
    B = M - 1j * G
    roots = plane_roots(model, M, K, G)
    if roots is not None:
        mu, full, modes = roots
    else:
        (mu, full), modes = forward_synchronous_roots(M, K, G,
                                                      *model.base.dofs.shaft_rows()), None
    left = _left_vectors(K, B, mu, full)
    norm = np.sum((full if left is None else left).conj() * (B @ full), axis=0)
    dB_forms = quadratic_forms(full, dM, touched[0], left) - \
        1j * quadratic_forms(full, dG, touched[2], left)
    forms = quadratic_forms(full, dK, touched[1], left) - mu[:, None] * dB_forms
    # Hermitian: real forms over a real norm; else the complex quotient's real part
    dmu = forms.real / norm.real[:, None] if left is None else (forms / norm[:, None]).real
    speeds = np.sqrt(mu) / TWO_PI
    return speeds, dmu / (2.0 * np.sqrt(mu)[:, None] * TWO_PI), modes


SYMMETRY_TOLERANCE = 1e-12
"""K is symmetric when |K - K^T| stays below this fraction of its largest entry; then the
pencil K - mu (M - i G) is Hermitian and a root's left vector is its right one."""


def _left_vectors(K: np.ndarray, B: np.ndarray, mu: np.ndarray, vectors: np.ndarray
                  ) -> np.ndarray | None:
    """The left vectors y_k (y^H (K - mu_k B) = 0, y^H B x_k = 1) of the roots when K is not
    symmetric (cross-coupled stiffness: the pencil is not Hermitian and the right vector
    alone gives d mu / d v wrong by the coupling), else None (the right vectors serve)."""
    if np.abs(K - K.T).max() <= SYMMETRY_TOLERANCE * np.abs(K).max():
        return None
    return np.column_stack([left_vector(K - value * B, B, x) for value, x
                            in zip(mu, vectors.T, strict=True)]) if len(mu) else vectors


def plane_derivatives(model) -> tuple[np.ndarray, np.ndarray] | None:
    """(dk, db) of the complex-coordinate pencil, each (variables, n, n), when the design
    model is affine in its values (constant derivatives) and isotropic at every value (its
    base matrices and every variable's derivative); else None. Cached on the model."""
    cached = model.__dict__.get("_plane_derivatives", False)
    if cached is not False:
        return cached

    derivatives = None
    structure = _plane_structure(model) if isinstance(model, AffineModel) else None
    if structure is not None:
        x, y, sign, _ = structure
        base = (plane_block(model.M0, x, y, sign), plane_block(model.K0, x, y, sign),
                plane_block(model.base.G, x, y, sign, gyroscopic=True))
        dk, dm = plane_block(model.dK, x, y, sign), plane_block(model.dM, x, y, sign)
        if all(part is not None for part in (*base, dk, dm)):
            derivatives = (dk, dm)  # G does not depend on the values: db = dm
    object.__setattr__(model, "_plane_derivatives", derivatives)
    return derivatives


def critical_hessians(model, modes: PlaneModes, indices: list[int]
                      ) -> tuple[np.ndarray, np.ndarray]:
    """d W / d v (len(indices), variables) and d^2 W / d v^2 (len(indices), variables,
    variables) of the forward criticals ``indices`` (of :func:`forward_modes`' ascending
    ones) at the point of ``modes``; ``model`` must have :func:`plane_derivatives`.

    A root of multiplicity > 1 has no second derivative (two eigenvalue branches cross
    there) and its bordered system is singular: the least-squares solution leaves out the
    coupling to its partner, a finite stand-in that lets the solve go on. Near a double
    root the Hessian is exact and large (~1 / the roots' gap)."""
    dk, db = plane_derivatives(model)
    n, r = modes.k.shape[0], len(indices)
    mu = modes.mu[indices]
    V = modes.vectors[:, indices]
    V = (V * np.exp(-1j * np.angle(V[np.argmax(np.abs(V), axis=0), np.arange(r)]))).real
    V = V / np.sqrt(np.sum(V * (modes.b @ V), axis=0))  # x^T b x > 0: a positive root, k > 0
    BV = (modes.b @ V).T  # (modes, n)
    KV, DV = (dk @ V).transpose(2, 0, 1), (db @ V).transpose(2, 0, 1)  # (modes, variables, n)
    beta = np.einsum("rvi,ri->rv", DV, V.T)
    dmu = np.einsum("rvi,ri->rv", KV, V.T) - mu[:, None] * beta
    R = KV - mu[:, None, None] * DV - dmu[:, :, None] * BV[:, None, :]  # (modes, variables, n)
    bordered = np.zeros((r, n + 1, n + 1))
    bordered[:, :n, :n] = modes.k[None] - mu[:, None, None] * modes.b[None]
    bordered[:, :n, n] = bordered[:, n, :n] = BV
    rhs = np.concatenate([-R.transpose(0, 2, 1), -0.5 * beta[:, None, :]], axis=1)
    try:  # all modes' bordered systems in one batched solve
        X = np.linalg.solve(bordered, rhs)[:, :n]
    except np.linalg.LinAlgError:  # a double root: see the docstring
        X = np.stack([np.linalg.lstsq(a, c, rcond=None)[0][:n]
                      for a, c in zip(bordered, rhs, strict=True)])
    RX = R @ X  # (modes, variables, variables)
    d2mu = RX + RX.transpose(0, 2, 1) - beta[:, :, None] * dmu[:, None, :] - \
        dmu[:, :, None] * beta[:, None, :]
    root = np.sqrt(mu)[:, None]
    slopes = dmu / (2.0 * root * TWO_PI)
    hessians = d2mu / (2.0 * root * TWO_PI)[:, :, None] - \
        dmu[:, :, None] * dmu[:, None, :] / (4.0 * mu[:, None] * root * TWO_PI)[:, :, None]
    return slopes, hessians


def plane_roots(model, M: np.ndarray, K: np.ndarray, G: np.ndarray, vectors: bool = True
                 ) -> tuple[np.ndarray, np.ndarray | None, PlaneModes | None] | None:
    """The forward roots of an isotropic design from its complex-coordinate pencil
    (k - mu (m - g)), the modes lifted to the real dofs, and the pencil's own modes (both
    None unless ``vectors``: the roots alone,
    :func:`~optirotor.methods.critical.synchronous_roots`); None when it is not
    isotropic.
    The plane dofs and the lift depend on the dof map only: found once per design model.
    Public: it decides whether :func:`forward_criticals` solves in complex coordinates
    (tests compare both routes by it)."""
    structure = _plane_structure(model)
    if structure is None:
        return None
    x, y, sign, lift = structure
    m, k = plane_block(M, x, y, sign), plane_block(K, x, y, sign)
    g = plane_block(G, x, y, sign, gyroscopic=True)
    if m is None or k is None or g is None:
        return None
    b = m - g
    mu, modes = synchronous_roots(m, k, b, vectors)
    if modes is None:
        return mu, None, None
    return mu, lift @ modes, PlaneModes(mu, modes, k, b)


def _plane_structure(model):
    """(x, y, sign, lift) of the design model's dof map (cached on the model), or None."""
    cached = model.__dict__.get("_plane_structure", False)
    if cached is not False:
        return cached

    dofs = plane_dofs(model.base)
    structure = None
    if dofs is not None:
        structure = (*dofs, lift_matrix(*dofs, model.base.dofs.size))
    object.__setattr__(model, "_plane_structure", structure)  # frozen dataclasses too
    return structure


def damped_forward_criticals(model, values: np.ndarray, top_hz: float, step_hz: float
                             ) -> tuple[np.ndarray, np.ndarray]:
    """The result's critical speeds (damped forward crossings, Hz) in [0, ``top_hz``] at
    the physical ``values`` and their derivatives d W / d v, by the implicit-function
    theorem on g(omega, v) = Im lambda(omega, v) - omega = 0:

        d omega / d v = -(d Im lambda / d v) / (d Im lambda / d omega - 1),

    with d lambda / d v = -y^H (lambda^2 dM + lambda (dC + omega dG) + dK) x / y^H Z' x and
    d lambda / d omega from the same left and right vectors (with K_D(W) the criticals are
    no eigenvalues of one pencil, so they are differentiated through the implicit-function
    theorem: docs/theory.md).

    With bearings or seals given against rotor speed the model at each critical is the
    model at that speed: d Im lambda / d omega holds the tables' slopes
    (:func:`~optirotor.methods.tabulated_critical.eigenpair`) and dZ / dv the scales'
    coefficients there (``model.derivatives(values, speed)``)."""
    speeds, slopes, _ = tracked_forward_criticals(model, values, top_hz, step_hz)
    return speeds, slopes


@dataclass(frozen=True)
class Track:
    """The damped criticals of one design point as roots (speed Hz, lambda, x on every
    dof): where :func:`tracked_forward_criticals` continues from at the next point."""

    roots: tuple[tuple[float, complex, np.ndarray], ...]
    values: np.ndarray | None = None
    """The physical design values they belong to."""


TRACK_STEP = 0.05
"""A continued critical that moves further than this fraction from the last point's is not
trusted (Newton may have changed modes): it is lost to that step."""


def tracked_forward_criticals(model, values: np.ndarray, top_hz: float, step_hz: float,
                              previous: Track | None = None, recount: bool = False
                              ) -> tuple[np.ndarray, np.ndarray, Track]:
    """:func:`damped_forward_criticals` and the :class:`Track` of its roots. From a
    ``previous`` point's track each critical is continued by Newton on (x, lambda, W)
    (:func:`~optirotor.methods.tabulated_critical.refine`: Z(lambda, W) x = 0 with
    Im lambda = W, exact at convergence), instead of a critical-speed search: the same
    roots where the continuation holds. A critical is lost to a step when its Newton fails,
    it moves by more than :data:`TRACK_STEP`, or it reaches another's root; the step is
    then taken in halves along the straight path between the points
    (:data:`CONTINUATION_DEPTH`). What is continued then is proved complete by the counts
    of forward modes below 1X (:func:`~optirotor.methods.critical.unverified_intervals`: a
    critical may have vanished, two merging into a heavily damped pair), and where they
    disagree the point is searched afresh
    (:func:`~optirotor.methods.critical.critical_speeds`, count-verified).
    A critical that enters the range between two points is not seen by a continuation
    that loses none: ``recount`` (the first evaluation of every solve, whose rows then
    hold the count fixed) has the counts prove the continued criticals complete anyway,
    and the verification of every design is the analysis. A critical continued above
    ``top_hz`` leaves the list, as the search would not report it."""
    values = np.asarray(values, dtype=float)
    rotor = model.rotor_model(values)
    roots, complete = None, False
    if previous is not None:
        roots, complete = _continued(model, previous, values, top_hz, CONTINUATION_DEPTH)
    slopes = None
    if roots is not None and (recount or not complete):
        slopes, rising = _slopes(model, values, rotor, roots)
        if unverified_intervals(rotor, [r[0] for r in roots], rising, (0.0, top_hz)):
            roots = None
    if roots is None:
        roots, slopes = _searched(model, rotor, top_hz, step_hz), None
    if slopes is None:
        slopes, _ = _slopes(model, values, rotor, roots)
    speeds = np.array([root[0] for root in roots])
    return speeds, np.array(slopes).reshape(len(roots), -1), Track(tuple(roots), values)


def _slopes(model, values: np.ndarray, rotor, roots: list) -> tuple[list, list[bool]]:
    """d W / d v of each critical (:func:`_critical_slope`) and whether the count of
    forward modes below 1X rises through it."""
    pairs = [_critical_slope(model, values, rotor, *root) for root in roots]
    return [slope for slope, _ in pairs], [rising for _, rising in pairs]


CONTINUATION_DEPTH = 3
"""A continuation refused over the whole step from the last point is tried in halves,
down to 2^-3 of it; what still fails there is left to the counts."""


def _continued(model, previous: Track, values: np.ndarray, top_hz: float, depth: int
               ) -> tuple[list, bool]:
    """The previous track's criticals at ``values`` by Newton (:func:`_step`), over the
    straight path from the track's values in halves where a whole step loses one (at most
    ``depth`` halvings), and whether every one was continued (else the criticals that were,
    for the counts to judge)."""
    roots, complete = _step(model.rotor_model(values), previous, top_hz)
    if complete or depth == 0 or previous.values is None:
        return roots, complete
    middle = 0.5 * (previous.values + values)
    half, _ = _continued(model, previous, middle, top_hz, depth - 1)
    return _continued(model, Track(tuple(half), middle), values, top_hz, depth - 1)


def _step(rotor, previous: Track, top_hz: float) -> tuple[list, bool]:
    """The previous track's criticals on ``rotor`` by Newton, and whether each one was
    continued: a critical whose Newton fails, that moves by more than :data:`TRACK_STEP`,
    or that reaches one already continued is left out (see
    :func:`tracked_forward_criticals`)."""
    roots, complete = [], True
    for speed_hz, value, x in previous.roots:
        try:
            root = refine(rotor, speed_hz, value, x)
        except (ArithmeticError, np.linalg.LinAlgError):
            complete = False
            continue
        if not np.isfinite(root[0]) or abs(root[0] - speed_hz) > TRACK_STEP * speed_hz or \
                any(abs(root[0] - r[0]) <= 1e-8 * top_hz for r in roots):
            complete = False
            continue
        if root[0] <= top_hz:
            roots.append(root)
    return sorted(roots, key=lambda r: r[0]), complete


def _searched(model, rotor, top_hz: float, step_hz: float) -> list:
    """Every critical in [0, ``top_hz``] by the count-verified search, with its root and
    vector (the forward root nearest 1X at the critical, refined by
    :func:`~optirotor.methods.tabulated_critical.eigenpair`)."""
    found, _ = critical_speeds(rotor, (0.0, top_hz), step_hz)
    speed_dependent = getattr(model, "speed_dependent", False)
    state = None if speed_dependent else StateSpace(rotor)
    x_rows, y_rows = rotor.dofs.shaft_rows()
    roots = []
    for critical in found:
        w = TWO_PI * critical.speed_hz
        if speed_dependent:  # the model at the critical, as the search solved it
            state = StateSpace(rotor.at_spin(critical.speed_hz))
        state_roots = state.roots(w)
        vectors, fraction = whirl_fractions(state_roots.eigenvalues, state_roots.vectors,
                                            x_rows, y_rows, state.pencil(w))
        candidates = np.flatnonzero(forward_dominant(fraction))
        k = candidates[np.argmin(np.abs(state_roots.eigenvalues[candidates].imag - w))]
        value, x, _ = eigenpair(rotor, critical.speed_hz, state_roots.eigenvalues[k],
                                vectors[:, k])
        roots.append((critical.speed_hz, value, x))
    return roots


def _critical_slope(model, values: np.ndarray, rotor, speed_hz: float, value: complex,
                    x: np.ndarray) -> tuple[np.ndarray, bool]:
    """d W / d v (Hz per unit of each value) of the critical at ``speed_hz`` with root
    ``value`` and vector ``x`` (:func:`damped_forward_criticals`), and whether the count
    of forward modes below 1X rises through it (d Im lambda / d omega < 1)."""
    w = TWO_PI * speed_hz
    value, x, dlam_dw = eigenpair(rotor, speed_hz, value, x)
    at = rotor.at_spin(speed_hz)  # itself when nothing depends on speed
    dM, dK, dC, dG = model.derivatives(values, speed_hz) \
        if getattr(model, "speed_dependent", False) else model.derivatives(values)
    D = at.C + w * at.G
    Z = value**2 * at.M + value * D + at.K
    y = left_vector(Z, 2 * value * at.M + D, x)
    dZ = value**2 * dM + value * (dC + w * dG) + dK
    dlam_dv = -np.einsum("i,vij,j->v", y.conj(), dZ, x)
    return -dlam_dv.imag / (dlam_dw.imag - 1.0) / TWO_PI, bool(dlam_dw.imag < 1.0)
