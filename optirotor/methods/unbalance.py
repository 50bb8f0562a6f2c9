"""Unbalance response and bearing reaction forces: one exact complex solve per speed.

(K - W^2 M + i W (C + W G)) Q = F, F from every unbalance m e W^2 e^{i phase} on x and
-i m e W^2 e^{i phase} on y (force m e W^2 (cos(W t + phase), sin(W t + phase))).
Massless support dofs stay in the system (the dynamic stiffness matrix is regular). A model
of :data:`~optirotor.methods.banded.MIN_DOFS` dofs or more is solved as banded systems
(:mod:`optirotor.methods.banded`), a smaller one by batched dense solves, the reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from optirotor.methods.banded import banded_pencil
from optirotor.methods.isotropic import plane_of
from optirotor.model.assembly import RotorModel
from optirotor.model.kd import Matrices

TWO_PI = 2.0 * math.pi
BATCH = 8
"""Dynamic stiffness matrices built and solved per batch: small enough to stay in cache
(measured on the 86-dof benchmark rotor: batches of 8 cost 1.14-1.19x the bare solves,
all 500 at once 1.84x)."""


@dataclass(frozen=True)
class Sweep:
    """Complex steady-state response over a speed grid (rows: speeds)."""

    frequency_hz: np.ndarray
    """Spin speed = excitation frequency, Hz."""
    displacement: np.ndarray
    """Complex amplitude of every dof, shape (speeds, dofs)."""
    bearing_force: dict[str, np.ndarray]
    """Complex (Fx, Fy) transmitted through each bearing, shape (speeds, 2)."""


def unbalance_forces(model: RotorModel, omega: np.ndarray) -> np.ndarray:
    """Complex force vectors, shape (speeds, dofs), of the problem's unbalances."""
    unit = np.zeros(model.dofs.size, dtype=complex)
    for u in model.problem.unbalances:
        x, y = model.dofs.translation(model.mesh.node_at(u.position))
        rotation = u.magnitude * np.exp(1j * math.radians(u.phase_deg))
        unit[x] += rotation
        unit[y] += -1j * rotation
    return (omega ** 2)[:, None] * unit[None, :]


def dynamic_stiffness_matrices(model: RotorModel | Matrices, omega: np.ndarray,
                               out: np.ndarray | None = None,
                               kd_values: np.ndarray | None = None) -> np.ndarray:
    """K - W^2 M + i W (C + W G) for every W in ``omega``, shape (speeds, dofs, dofs), with
    every tabulated support's K_D at each speed added (``kd_values``: the model's
    :meth:`~optirotor.model.kd.KDTerms.values` at omega / 2 pi, when already evaluated) and
    every bearing and seal given against speed at that speed
    (:meth:`~optirotor.model.kd.KDTerms.add_dynamic`)."""
    if out is None:
        out = np.empty((len(omega),) + model.K.shape, dtype=complex)
    w = omega[:, None, None]
    np.multiply(-w ** 2, model.M, out=out.real)
    out.real += model.K
    np.multiply(w, model.C, out=out.imag)
    out.imag += w ** 2 * model.G
    if model.kd:  # exact K_D(f) at every speed
        model.kd.add_dynamic(out, model.kd.values(omega / TWO_PI) if kd_values is None
                             else kd_values, omega)
    return out


def unbalance_sweep(model: RotorModel, frequency_hz: np.ndarray, banded: bool | None = None
                    ) -> Sweep:
    """Response to the problem's unbalances at every speed of ``frequency_hz``.

    An isotropic rotor (:func:`~optirotor.methods.isotropic.plane_of`) is solved in complex
    coordinates: every unbalance force whirls forward (y = -i x), so the response does too,
    z = X + iY = v e^{iWt} with (k - W^2 (m - g) + i W c + K_D) v = f, f the x components
    of the forces: one solve of half the size per speed, lifted to q_X = v, q_Y = -i v.
    ``banded`` True or False forces the banded or the dense route (tests compare them);
    None takes the banded one where it pays (:func:`~optirotor.methods.banded.banded_pencil`).
    """
    frequency_hz = np.asarray(frequency_hz, dtype=float)
    omega = TWO_PI * frequency_hz
    forces = unbalance_forces(model, omega)
    plane = plane_of(model)
    if plane is not None:
        displacement = _plane_sweep(plane, omega, forces, banded)
        return Sweep(frequency_hz, displacement, bearing_forces(model, omega, displacement))
    displacement = solve_sweep(model, omega, forces, model.kd.values(omega / TWO_PI), banded)
    return Sweep(frequency_hz, displacement, bearing_forces(model, omega, displacement))


def solve_sweep(model: RotorModel | Matrices, omega: np.ndarray, forces: np.ndarray,
                kd_values: np.ndarray, banded: bool | None = None) -> np.ndarray:
    """x (speeds, dofs) with Z(W) x = ``forces`` at every W of ``omega``, Z of
    :func:`dynamic_stiffness_matrices` (``kd_values``: the K_D terms at omega / 2 pi):
    banded where it pays (or as ``banded`` forces), else dense in batches of :data:`BATCH`."""
    pencil = None if banded is False else banded_pencil(model, force=bool(banded))
    if pencil is not None:
        return pencil.solve(omega, forces, kd_values)
    n = model.K.shape[0]
    x = np.empty((len(omega), n), dtype=complex)
    buffer = np.empty((BATCH, n, n), dtype=complex)
    for start in range(0, len(omega), BATCH):
        chunk = omega[start:start + BATCH]
        Z = dynamic_stiffness_matrices(model, chunk, buffer[:len(chunk)],
                                       kd_values[start:start + BATCH])
        x[start:start + BATCH] = np.linalg.solve(Z, forces[start:start + BATCH, :, None])[:, :, 0]
    return x


def _plane_sweep(plane, omega: np.ndarray, forces: np.ndarray, banded: bool | None = None
                 ) -> np.ndarray:
    """Displacements (speeds, real dofs) of an isotropic rotor under the forward forces
    ``forces`` (speeds, real dofs), solved on its complex-coordinate model ``plane``."""
    synchronous = plane.synchronous()
    v = solve_sweep(synchronous, omega, forces[:, plane.x],
                    synchronous.kd.values(omega / TWO_PI), banded)
    displacement = np.empty((len(omega), plane.size), dtype=complex)  # v @ plane.lift().T,
    displacement[:, plane.x] = v  # entry by entry: q_X = v, q_Y = -i v (q_y = sign Y)
    displacement[:, plane.y] = v * (-1j * plane.sign)
    return displacement


def bearing_forces(model: RotorModel, omega: np.ndarray, displacement: np.ndarray
                   ) -> dict[str, np.ndarray]:
    """(K_b + i W C_b - W^2 M_b)(u_journal - u_support) of every bearing and seal, shape
    (speeds, 2); one given against speed with its coefficients at each speed W."""
    forces = {}
    tables = {block.name: block for block in model.kd.blocks} if model.speed_dependent else {}
    for b in model.problem.bearings + model.problem.seals:
        relative = displacement[:, model.journal(b.name)]
        if b.support is not None:
            relative = relative - displacement[:, model.dofs.support(b.support)]
        w = omega[:, None, None]
        if b.name in tables:
            K, C, M = tables[b.name].at(omega / TWO_PI)
            impedance = K + 1j * w * C - w ** 2 * M
        else:
            K, C = np.asarray(b.stiffness), np.asarray(b.damping)
            impedance = K[None] + 1j * w * C[None]
            if np.any(b.mass):
                impedance = impedance - w ** 2 * np.asarray(b.mass)[None]
        forces[b.name] = np.einsum("fij,fj->fi", impedance, relative)
    return forces
