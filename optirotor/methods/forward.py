"""Forward-dominant damped frequencies of a model as a function of spin speed.

What the critical-speed scans count (:mod:`optirotor.methods.scan`): the damped roots of
the state space at W whose shaft motion whirls forward or on a straight line (forward
fraction above 1/2, or within :data:`~optirotor.methods.whirl.PLANAR_TOLERANCE` of it,
computed to the planes' own accuracy: :func:`~optirotor.methods.whirl.whirl_fractions`);
an isotropic rotor's in its complex coordinates (half the size), where forward roots are
those with Im > 0 (:mod:`optirotor.methods.isotropic`).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from optirotor.methods.isotropic import forward, plane_of
from optirotor.methods.statespace import OVERDAMPED_TOLERANCE, StateSpace
from optirotor.methods.whirl import (
    clusters,
    forward_dominant,
    forward_fraction,
    inverse_iteration,
    whirl_fractions,
)
from optirotor.model.assembly import RotorModel

TWO_PI = 2.0 * math.pi
ABOVE_1X = 3
"""Forward modes above 1X a count from below returns (:meth:`ForwardModes._lowest`): the
scans read the ranks next to the count (the count's, one less, and, at a neighbouring
grid speed or a multiple root, up to two more)."""
NEAR_1X = 3.0
"""The modes a secant step follows or a seed's shape is taken from are those with a
frequency within this factor of 1X (:meth:`ForwardModes._near`): an iteration converges on
f(W) = W, and the seeds at rest lie within it of their criticals on bearings whose
stiffness changes less than ninefold over the range."""
LOWEST_STEPS = 3
"""Inverse-iteration steps per root from the generic start (each shrinks the other modes'
share by |error of the root| / their gap: after three, rounding)."""


def _underdamped(state: StateSpace, w: float) -> np.ndarray:
    """The underdamped roots of ``state`` at spin ``w``, eigenvalues alone, sorted by Im."""
    values = scipy.linalg.eigvals(state.S0 + w * state.S1, check_finite=False)
    values = values[values.imag > OVERDAMPED_TOLERANCE * np.abs(values)]
    return values[np.argsort(values.imag)]


class ForwardModes:
    """Forward-dominant damped frequencies of a model as a function of spin speed."""

    def __init__(self, model: RotorModel, damped: bool = True) -> None:
        self.model, self.damped = model, damped
        # an isotropic rotor: the complex-coordinate state space (half the size; forward
        # roots are those with Im > 0, see optirotor.methods.isotropic); with tabulated
        # supports or bearings and seals given against speed every speed needs its own
        # state space (K_D and the coefficients at that speed)
        self.varies = bool(model.tabulated) or model.speed_dependent
        # damped with K_D tables, count from the top (optirotor.methods.scan.crossing_count):
        # next to a support resonance slow roots leave far below 1X while others cross it
        self.COUNT_FROM_TOP = damped and bool(model.tabulated)
        plane = None if self.varies else plane_of(model)
        self.plane = None if plane is None else StateSpace.of_matrices(
            plane.M, plane.K, plane.C if damped else np.zeros_like(plane.C), plane.G)
        self.state = None if self.varies or plane is not None \
            else StateSpace(model, damped)
        self.x_rows, self.y_rows = model.dofs.shaft_rows()
        self.evaluations = 0
        self._start_vector = None

    def _state(self, speed_hz: float) -> StateSpace:
        """The state space at this speed (tabulated supports: K_D at the speed; bearings
        and seals given against speed: their coefficients at the speed)."""
        if not self.varies:
            return self.state
        return StateSpace(self.model.at_frequency(speed_hz), self.damped)

    def __call__(self, speed_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(damped frequencies Hz, log decrements, forward fractions) of forward modes,
        ascending: all of them in complex coordinates or counted from the top; counted
        from below, those up to the :data:`ABOVE_1X` th above 1X (:meth:`_lowest`)."""
        self.evaluations += 1
        if self.plane is not None:
            values = forward(scipy.linalg.eigvals(
                self.plane.S0 + TWO_PI * speed_hz * self.plane.S1, check_finite=False))
            return (values.imag / TWO_PI, -TWO_PI * values.real / values.imag,
                    np.ones(len(values)))
        state = self._state(speed_hz)
        if not self.COUNT_FROM_TOP:
            lowest = self._lowest(state, TWO_PI * speed_hz)
            if lowest is not None:
                return lowest
        values, _, fraction, is_forward = self._every(state, TWO_PI * speed_hz)
        values = values[is_forward]
        return values.imag / TWO_PI, -TWO_PI * values.real / values.imag, fraction[is_forward]

    def _lowest(self, state: StateSpace, w: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """:meth:`__call__` up to the :data:`ABOVE_1X` th forward mode above 1X: the
        eigenvalues alone (a third of the cost of the vectors), and the vector of each root
        from the lowest up, until that many forward ones lie above 1X, by inverse iteration
        on the quadratic pencil at the root (what :func:`whirl_fractions` refines with; a
        root's own vector to ~|error of the root| / gap). The counts below 1X and the ranks
        next to it, all the scans read of a model counted from below, are the full
        call's. None where two of those roots form a cluster (a double root needs its
        basis rotated: the full call)."""
        values = _underdamped(state, w)
        pencil = state.pencil(w)
        start = self._start()
        kept, fractions, above = [], [], 0
        for k, value in enumerate(values):
            if k + 1 < len(values) and clusters(values[k:k + 2])[0] == (0, 2):
                return None
            vector = inverse_iteration(pencil(value), start, LOWEST_STEPS)
            if vector is None:
                return None
            fraction = forward_fraction(vector[self.x_rows, None], vector[self.y_rows, None])[0]
            if forward_dominant(fraction):
                kept.append(value)
                fractions.append(fraction)
                above += value.imag > w
                if above == ABOVE_1X:
                    break
        kept = np.array(kept, dtype=complex)
        return kept.imag / TWO_PI, -TWO_PI * kept.real / kept.imag, np.array(fractions)

    def _near(self, state: StateSpace, w: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """:meth:`_classified` on the roots within a factor :data:`NEAR_1X` of 1X, from the
        eigenvalues alone and each root's vector by inverse iteration (as
        :meth:`_lowest`); None at rest, where a cluster lies in the window or where no
        root in it is forward."""
        if w <= 0.0:
            return None
        values = _underdamped(state, w)
        inside = np.flatnonzero((values.imag >= w / NEAR_1X) & (values.imag <= w * NEAR_1X))
        if not len(inside):
            return None
        window = values[max(inside[0] - 1, 0):inside[-1] + 2]  # with a neighbour each side
        if any(stop - start > 1 for start, stop in clusters(window)):
            return None
        values = values[inside]
        pencil, start = state.pencil(w), self._start()
        vectors = [inverse_iteration(pencil(value), start, LOWEST_STEPS) for value in values]
        if any(v is None for v in vectors):
            return None
        vectors = np.column_stack(vectors)
        fraction = forward_fraction(vectors[self.x_rows], vectors[self.y_rows])
        candidates = np.flatnonzero(forward_dominant(fraction))
        return None if not len(candidates) else (values, vectors, fraction, candidates)

    def _start(self) -> np.ndarray:
        """A fixed generic start vector for the inverse iterations of :meth:`_lowest` and
        :meth:`_near` (on every dof: the models at each speed share the dof map)."""
        if self._start_vector is None:
            rng = np.random.default_rng(0)
            n = self.model.dofs.size
            self._start_vector = rng.standard_normal(n) + 1j * rng.standard_normal(n)
        return self._start_vector

    def nearest_with_slope(self, speed_hz: float, shape: np.ndarray | None = None
                           ) -> tuple[float, float, float, float] | None:
        """The forward mode whose damped frequency is nearest 1X at ``speed_hz``:
        (frequency Hz, d frequency / d speed, log dec, forward fraction), or None. With
        ``shape`` (shaft rows of a mode, :meth:`nearest_shape`): the forward mode most like
        it instead (largest MAC), which keeps a Newton on its mode where an anisotropic
        rotor's x and y modes lie closer together than damping moves them (then the one
        nearest 1X can be the other's).

        The slope is exact: d lambda / d Omega = y^H S1 x / (y^H x) with left and right
        eigenvectors of the state matrix S0 + Omega S1.
        """
        self.evaluations += 1
        if self.plane is not None:
            return self._plane_nearest(speed_hz)
        values, left, right = self.state.roots_with_left(TWO_PI * speed_hz)
        order = np.argsort(values.imag)
        values, left, right = values[order], left[:, order], right[:, order]
        # a double root (isotropic rotor without gyroscopic coupling) comes in any basis:
        # classify its backward and forward combinations; within such a cluster S1 acts as
        # a multiple of the identity (else it would split the root), so any member's slope
        # is the cluster's
        vectors, fraction = whirl_fractions(values, self.state.displacements(right),
                                            self.x_rows, self.y_rows,
                                            self.state.pencil(TWO_PI * speed_hz))
        candidates = np.flatnonzero(forward_dominant(fraction))
        if not len(candidates):
            return None
        if shape is None:
            k = candidates[np.argmin(np.abs(values[candidates].imag / TWO_PI - speed_hz))]
        else:
            k = candidates[np.argmax(mac(shape, self._shaft(vectors[:, candidates])))]
        x, y = right[:, k], left[:, k]
        slope = (y.conj() @ self.state.S1 @ x) / (y.conj() @ x)
        value = values[k]
        return (value.imag / TWO_PI, float(slope.imag), -TWO_PI * value.real / value.imag,
                float(fraction[k]))

    def nearest_shape(self, speed_hz: float) -> np.ndarray | None:
        """Shaft rows (u_x of every node, then u_y) of the forward mode nearest 1X at
        ``speed_hz``, what :meth:`nearest_with_slope` matches a ``shape`` against; None in
        complex coordinates (one forward mode per x/y pair: nearest 1X is unambiguous)
        or when no mode is forward."""
        if self.plane is not None:
            return None
        values, vectors, _, candidates = self._classified(speed_hz)
        if not len(candidates):
            return None
        k = candidates[np.argmin(np.abs(values[candidates].imag / TWO_PI - speed_hz))]
        return self._shaft(vectors[:, k])

    def most_like(self, speed_hz: float, shape: np.ndarray
                  ) -> tuple[float, float, float, np.ndarray] | None:
        """The forward mode at ``speed_hz`` most like ``shape`` (shaft rows,
        :meth:`nearest_shape`; largest MAC): (frequency Hz, log dec, forward fraction, its
        shaft rows), or None when no mode is forward. One eigen-solve of the model at that
        speed, without slopes: what the secant iteration of a model whose bearings or seals
        depend on speed follows (:mod:`optirotor.methods.critical`)."""
        values, vectors, fraction, candidates = self._classified(speed_hz)
        if not len(candidates):
            return None
        k = candidates[np.argmax(mac(shape, self._shaft(vectors[:, candidates])))]
        value = values[k]
        return (value.imag / TWO_PI, -TWO_PI * value.real / value.imag, float(fraction[k]),
                self._shaft(vectors[:, k]))

    def _classified(self, speed_hz: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(roots, their vectors, forward fractions, indices of the forward ones) of the
        model at ``speed_hz`` whose frequencies lie within :data:`NEAR_1X` of 1X
        (:meth:`_near`), or, where none of those is forward or two form a cluster, of all
        its roots: one eigen-solve with vectors, whirl to the planes' accuracy."""
        self.evaluations += 1
        state = self._state(speed_hz)
        near = self._near(state, TWO_PI * speed_hz)
        return near if near is not None else self._every(state, TWO_PI * speed_hz)

    def _every(self, state: StateSpace, w: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`_classified` on every root: one eigen-solve with vectors, whirl to the
        planes' accuracy (:func:`~optirotor.methods.whirl.whirl_fractions`)."""
        roots = state.roots(w)
        vectors, fraction = whirl_fractions(roots.eigenvalues, roots.vectors, self.x_rows,
                                            self.y_rows, state.pencil(w))
        return roots.eigenvalues, vectors, fraction, np.flatnonzero(forward_dominant(fraction))

    def _shaft(self, vectors: np.ndarray) -> np.ndarray:
        return vectors[np.r_[self.x_rows, self.y_rows]]

    def _plane_nearest(self, speed_hz: float) -> tuple[float, float, float, float] | None:
        """:meth:`nearest_with_slope` on the complex-coordinate state space: the forward
        roots are those with Im > 0 (no eigenvector classification; an isotropic rotor's
        x/y pairs are not double roots there)."""
        state = self.plane
        values, left, right = scipy.linalg.eig(state.S0 + TWO_PI * speed_hz * state.S1,
                                               left=True, check_finite=False)
        candidates = np.flatnonzero(values.imag > OVERDAMPED_TOLERANCE * np.abs(values))
        if not len(candidates):
            return None
        k = candidates[np.argmin(np.abs(values[candidates].imag / TWO_PI - speed_hz))]
        x, y = right[:, k], left[:, k]
        slope = (y.conj() @ state.S1 @ x) / (y.conj() @ x)
        value = values[k]
        return value.imag / TWO_PI, float(slope.imag), -TWO_PI * value.real / value.imag, 1.0


def mac(shape: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Modal assurance criterion |a^H b|^2 / (|a|^2 |b|^2) of ``shape`` with each column of
    ``vectors`` (1 for the same mode shape, 0 for orthogonal ones: an x mode and a y mode).

    Examples
    --------
    >>> mac(np.array([1.0, 0.0]), np.array([[2.0, 0.0], [0.0, 1.0]])).tolist()
    [1.0, 0.0]
    """
    inner = np.abs(shape.conj() @ vectors) ** 2
    norms = np.vdot(shape, shape).real * np.sum(np.abs(vectors) ** 2, axis=0)
    return inner / np.where(norms > 0.0, norms, 1.0)
