"""Bearing reaction force amplitudes over a speed grid and their exact derivatives with
respect to the physical design values.

At spin W the unbalance response solves Z u = F, Z = K - W^2 M + i W (C + W G), exactly as
:func:`~optirotor.methods.unbalance.unbalance_sweep` (massless support dofs stay in: Z is
regular). The force in a bearing is f = (K_b + i W C_b) r, r = u_journal - u_support
(u_support = 0 for a bearing to ground), as in
:func:`~optirotor.methods.unbalance.bearing_forces`. Differentiating with respect to v:

    du = -Z^-1 (dZ u - dF),  dZ = dK - W^2 dM + i W (dC + W dG)
    df = (dK_b + i W dC_b) r + (K_b + i W C_b) dr

dF = 0: no design target changes an unbalance's magnitude, phase or dof (support k/mass/c
and bearing coefficients and scales do not touch it; a disk position on a morphed mesh,
:mod:`optirotor.optimize.morph`, moves the disk's node and its unbalance with it, keeping the
node index). The amplitude is the major semi-axis a = |f+| + |f-| of the force orbit,
f+- = (fx +- i fy) / 2 (:func:`~optirotor.methods.whirl.major_semi_axis`), so

    da = Re(conj(f+) df+) / |f+| + Re(conj(f-) df-) / |f-|.

One LU factorisation of Z per frequency serves u and all the variables' du: banded for a
model large enough (:mod:`optirotor.methods.banded`), dense for a small one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.sparse

from optirotor.methods.banded import banded_pencil
from optirotor.methods.isotropic import plane_block, plane_of
from optirotor.methods.unbalance import BATCH, dynamic_stiffness_matrices, unbalance_forces
from optirotor.optimize.design import bearing_derivatives, with_values
from optirotor.spec.errors import OptirotorError

TWO_PI = 2.0 * math.pi
CIRCULAR_TOLERANCE = 1e-9
"""A circular component below this fraction of the orbit's major semi-axis is zero to
rounding (a circular orbit): its term of da is taken as 0 (see :func:`amplitude_derivative`).
The solves leave |f-| / |f+| up to ~6e-12 on the isotropic two-disk rotor."""

class ForceSensitivityError(OptirotorError, NotImplementedError):
    """The design model changes a bearing's journal block in a way the bearing's own
    coefficients cannot be told apart from the rest of the model."""

@dataclass(frozen=True)
class BearingCoefficients:
    """One bearing's 2 x 2 stiffness and damping at the design values, and their
    derivatives with respect to each physical value."""
    journal: list[int]
    """(x, y) dofs of the journal."""
    support: list[int] | None
    """(x, y) dofs of the support at the bearing, None for a bearing to ground."""
    stiffness: np.ndarray
    """K_b, (2, 2)."""
    damping: np.ndarray
    """C_b, (2, 2)."""
    stiffness_derivative: np.ndarray
    """d K_b / d v, (variables, 2, 2)."""
    damping_derivative: np.ndarray
    """d C_b / d v, (variables, 2, 2)."""
    mass: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    """M_b, (2, 2) (no design target moves it)."""

    def at(self, omega: np.ndarray) -> BearingCoefficients:
        """The coefficients at each spin speed of ``omega`` (rad/s): themselves, for a
        bearing with constant coefficients (:class:`SpeedCoefficients` holds a table's)."""
        return self


@dataclass(frozen=True)
class SpeedCoefficients(BearingCoefficients):
    """A bearing given against rotor speed: its coefficients at the design values are those
    of its (scaled) table at each spin speed, and a scale's derivative is the table as
    written there (:meth:`at`); the fields hold the values at rest."""

    table: object = None
    """The bearing's scaled :class:`~optirotor.elements.bearing.SpeedTable`."""
    k_variable: int | None = None
    """The index of the bearing's ``k_scale`` target, or None."""
    c_variable: int | None = None

    def at(self, omega: np.ndarray) -> BearingCoefficients:
        """K_b, C_b, M_b (speeds, 2, 2) at each spin speed of ``omega`` (rad/s) and d / d v
        (speeds, variables, 2, 2)."""
        f = np.asarray(omega, dtype=float) / TWO_PI
        K, C, M = self.table.matrices(f)
        written = self.table.scaled(1.0, 1.0) if self.table.written is not None else self.table
        K_w, C_w, _ = written.matrices(f)
        count = self.stiffness_derivative.shape[0]
        dK = np.zeros((len(f), count, 2, 2))
        dC = np.zeros((len(f), count, 2, 2))
        if self.k_variable is not None:
            dK[:, self.k_variable] = K_w
        if self.c_variable is not None:
            dC[:, self.c_variable] = C_w
        return BearingCoefficients(self.journal, self.support, K, C, dK, dC, M)

def bearing_coefficients(model, values: np.ndarray, name: str,
                         targets: Sequence[str] | None = None) -> BearingCoefficients:
    """K_b, C_b of bearing ``name`` at the physical ``values`` and their derivatives.

    A bearing on a support is the only element coupling journal and support dofs (a support
    serves one bearing), so K_b = -K[journal, support] and dK_b = -dK[:, journal, support]
    exactly, whatever the design model. A bearing to ground shares its journal block with
    the shaft. With the design targets (``targets``, else ``model.targets`` if the model has
    them) its coefficients are those of the problem with the values set, with the exact
    derivatives of its targets (I for ``bearing.NAME.k`` / ``.c``, one entry for ``kxx``,
    the written matrix for ``k_scale``). Without them, K_b is the base
    model's value plus the change of the journal block, which holds when every variable that
    touches the block touches nothing else in K and C (true of support and bearing targets;
    refused otherwise, e.g. for disk positions on a morphed mesh).
    """
    rotor = model.base
    bearing = next(b for b in rotor.problem.bearings if b.name == name)
    journal = rotor.journal(name)
    targets = targets if targets is not None else getattr(model, "targets", None)
    if bearing.coefficients is not None:
        return _from_table(rotor, values, name, journal, list(targets or ()))
    _, K, C, _ = model.matrices(values)
    _, dK, dC, _ = model.derivatives(values)
    mass = np.asarray(bearing.mass, dtype=float)
    if bearing.support is not None:
        support = rotor.dofs.support(bearing.support)
        block = np.ix_(journal, support)
        return BearingCoefficients(journal, support, -K[block], -C[block],
                                   -dK[:, journal][:, :, support],
                                   -dC[:, journal][:, :, support], mass)
    if targets is not None:
        return _from_targets(rotor, values, name, journal, list(targets))
    _check_local(rotor, name, journal, dK, dC)
    block = np.ix_(journal, journal)
    return BearingCoefficients(
        journal, None, np.asarray(bearing.stiffness) + (K - rotor.K)[block],
        np.asarray(bearing.damping) + (C - rotor.C)[block],
        dK[:, journal][:, :, journal], dC[:, journal][:, :, journal], mass)


def _from_table(rotor, values: np.ndarray, name: str, journal: list[int],
                targets: list[str]) -> SpeedCoefficients:
    """A bearing given against rotor speed (to ground or on a support): its scaled table
    at the values; only its own scales move it."""
    problem = with_values(rotor.problem, targets, np.asarray(values, dtype=float))
    bearing = next(b for b in problem.bearings if b.name == name)
    support = None if bearing.support is None else rotor.dofs.support(bearing.support)
    index = {t: j for j, t in enumerate(targets)}
    zero = np.zeros((len(targets), 2, 2))
    return SpeedCoefficients(journal, support, np.asarray(bearing.stiffness),
                             np.asarray(bearing.damping), zero, zero,
                             np.asarray(bearing.mass), bearing.coefficients,
                             index.get(f"bearing.{name}.k_scale"),
                             index.get(f"bearing.{name}.c_scale"))


def _from_targets(rotor, values: np.ndarray, name: str, journal: list[int],
                  targets: list[str]) -> BearingCoefficients:
    """A grounded bearing's coefficients from the problem with the values set (every target
    set relative to the problem as written, so a problem that already holds the values
    gives the same), and their exact derivatives
    (:func:`~optirotor.optimize.design.bearing_derivatives`)."""
    problem = with_values(rotor.problem, targets, np.asarray(values, dtype=float))
    bearing = next(b for b in problem.bearings if b.name == name)
    dK, dC = bearing_derivatives(problem, name, targets)
    return BearingCoefficients(journal, None, np.asarray(bearing.stiffness),
                               np.asarray(bearing.damping), dK, dC,
                               np.asarray(bearing.mass, dtype=float))


def _check_local(rotor, name: str, journal: list[int], dK: np.ndarray,
                 dC: np.ndarray) -> None:
    """Refuse variables whose change of a grounded bearing's journal block cannot be
    attributed to that bearing alone."""
    inside = np.zeros(dK.shape[1:], dtype=bool)
    inside[np.ix_(journal, journal)] = True
    shared = [b.name for b in rotor.problem.bearings
              if b.name != name and b.support is None and rotor.journal(b.name) == journal]
    for j, (dk, dc) in enumerate(zip(dK, dC, strict=True)):
        touches = np.any(dk[inside] != 0.0) or np.any(dc[inside] != 0.0)
        if not touches:
            continue
        if np.any(dk[~inside] != 0.0) or np.any(dc[~inside] != 0.0) or shared:
            raise ForceSensitivityError(
                f"design variable {j} changes the journal block of bearing {name} (to ground)"
                " and " + ("another grounded bearing shares that node" if shared else
                           "other parts of K or C") + ": the bearing's own coefficients "
                "cannot be separated without the design targets (pass targets, or give the "
                "design model a `targets` attribute)")


def responses(model, values: np.ndarray, omega: np.ndarray, banded: bool | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
    """Unbalance response u (speeds, dofs) and du / dv (speeds, dofs, variables) at the
    physical ``values`` for every spin speed in ``omega`` (rad/s).

    When the rotor and every variable's matrix derivatives are isotropic (each variable
    sets x and y alike), the response and its derivatives whirl forward and are solved in
    complex coordinates (:func:`_plane_responses`), half the size. A model with bearings or
    seals given against speed takes each speed's coefficients, and its scales' derivatives
    there. ``banded`` True or False forces the banded or the dense solves (:func:`_solve`;
    tests compare them)."""
    rotor = model.rotor_model(values)
    dM, dK, dC, dG = model.derivatives(values)
    if getattr(model, "speed_dependent", False):  # each speed's scales' coefficients
        slopes = model.speed_slopes(omega / TWO_PI)
        return _solve(rotor, unbalance_forces(rotor, omega), omega, dM, dK, dC, dG, banded,
                      slopes)
    isotropic = isotropic_plane(rotor, dM, dK, dC, dG)
    if isotropic is not None:
        return _plane_responses(rotor, *isotropic, omega, banded)
    return _solve(rotor, unbalance_forces(rotor, omega), omega, dM, dK, dC, dG, banded)


def _solve(model, forces: np.ndarray, omega: np.ndarray, dM: np.ndarray, dK: np.ndarray,
           dC: np.ndarray, dG: np.ndarray, banded: bool | None = None,
           slopes: list | None = None) -> tuple[np.ndarray, np.ndarray]:
    """x (speeds, dofs) of Z(W) x = ``forces`` and dx / dv = -Z^-1 dZ/dv x (speeds, dofs,
    variables), Z = K - W^2 M + i W (C + W G) of ``model`` (with its tables), one LU per
    speed for both: banded where it pays (:func:`~optirotor.methods.banded.banded_pencil`;
    ``banded`` True or False forces a route), else dense. ``slopes``: what the scales of
    elements given against speed add to dK or dC at each speed
    (:meth:`~optirotor.optimize.design.AffineModel.speed_slopes` over ``omega``)."""
    n, nv = model.K.shape[0], len(dK)
    u = np.empty((len(omega), n), dtype=complex)
    du = np.empty((len(omega), n, nv), dtype=complex)

    def dZ_times(k: int, w: float, x: np.ndarray, *derivatives) -> np.ndarray:
        dZx = _dZ_times(w, x, *derivatives).reshape(nv, n)
        for variable, dofs, change, name in slopes or ():
            local = change[k] if name == "K" else 1j * w * change[k]
            dZx[variable, list(dofs)] += local @ x[list(dofs)]
        return dZx

    pencil = None if banded is False else banded_pencil(model, force=bool(banded))
    if pencil is not None:  # the derivatives as sparse as the matrices: O(n) per speed
        sparse = [scipy.sparse.csr_matrix(d.reshape(nv * n, n)) for d in (dM, dK, dC, dG)]
        for k, (w, lu) in enumerate(zip(omega, pencil.factors(omega), strict=True)):
            u[k] = lu.solve(forces[k])
            du[k] = -lu.solve(dZ_times(k, w, u[k], *sparse).T)
        return u, du
    buffer = np.empty((BATCH, n, n), dtype=complex)
    for start in range(0, len(omega), BATCH):
        chunk = omega[start:start + BATCH]
        Z = dynamic_stiffness_matrices(model, chunk, buffer[:len(chunk)])
        for k, (w, z) in enumerate(zip(chunk, Z, strict=True)):
            factors = scipy.linalg.lu_factor(z, check_finite=False)
            x = scipy.linalg.lu_solve(factors, forces[start + k], check_finite=False)
            u[start + k] = x
            du[start + k] = -scipy.linalg.lu_solve(
                factors, dZ_times(start + k, w, x, dM, dK, dC, dG).T, check_finite=False)
    return u, du


def _dZ_times(w: float, x: np.ndarray, dM: np.ndarray, dK: np.ndarray, dC: np.ndarray,
              dG: np.ndarray) -> np.ndarray:
    """dZ/dv x for every variable, (variables, dofs): (dK - W^2 dM + i W (dC + W dG)) x
    (or its rows stacked, variables x dofs, from sparse (variables x dofs, dofs) ones)."""
    return dK @ x - w**2 * (dM @ x) + 1j * w * (dC @ x + w * (dG @ x))


def isotropic_plane(rotor, dM: np.ndarray, dK: np.ndarray, dC: np.ndarray, dG: np.ndarray):
    """(the rotor's complex-coordinate model, (dk, dm - dg, dc) per variable on it), or
    None when the rotor or a variable's derivative is not isotropic. Public: it decides
    whether :func:`responses` takes the half-size route (tests force the other by it)."""
    plane = plane_of(rotor)
    if plane is None:
        return None
    x, y, sign = plane.x, plane.y, plane.sign
    dk, dm, dc = (plane_block(d, x, y, sign) for d in (dK, dM, dC))
    dg = plane_block(dG, x, y, sign, gyroscopic=True)
    if dk is None or dm is None or dc is None or dg is None:
        return None
    return plane, [dk, dm - dg, dc]  # G = -i g, so i W (W G) = W^2 g


def _plane_responses(rotor, plane, derivatives: list[np.ndarray], omega: np.ndarray,
                     banded: bool | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`responses` in complex coordinates: (k - W^2 (m - g) + i W c + K_D) x = f with
    f the x components of the (forward) unbalance forces, dx/dv = -Z^-1 (dk - W^2 (dm -
    dg) + i W dc) x, both lifted to the real dofs (q_X = x, q_Y = -i x)."""
    dk, dmg, dc = derivatives
    x, dx = _solve(plane.synchronous(), unbalance_forces(rotor, omega)[:, plane.x], omega,
                   dmg, dk, dc, np.zeros_like(dk), banded)
    lift = plane.lift()
    return x @ lift.T, np.einsum("rp,spv->srv", lift, dx)


def amplitude_derivative(component: np.ndarray, derivative: np.ndarray,
                         scale: np.ndarray) -> np.ndarray:
    """d|c| = Re(conj(c) dc) / |c| for circular components c (speeds,) and dc (speeds,
    variables); 0 where |c| <= CIRCULAR_TOLERANCE * scale (the major semi-axis).

    |c| has a cone point at c = 0, where it has no derivative. An isotropic rotor on
    isotropic bearings and supports whirls on circles, so its backward component f- is 0
    (to rounding), and every isotropy-preserving change (all current targets set x and y
    alike) keeps it 0: df- = 0 analytically, and the term's limit along such changes is 0.
    Taking 0 there also stops rounding noise (0/0) from entering the gradient.
    """
    size = np.abs(component)
    small = size <= CIRCULAR_TOLERANCE * scale
    safe = np.where(small, 1.0, size)
    return np.where(small[:, None], 0.0,
                    (component.conj()[:, None] * derivative).real / safe[:, None])


def _bearing_amplitude(b: BearingCoefficients, omega: np.ndarray, u: np.ndarray,
                       du: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Major semi-axis of one bearing's force orbit and its derivative (speeds, variables):
    f = (K_b + i W C_b - W^2 M_b) r, as :func:`~optirotor.methods.unbalance.bearing_forces`."""
    relative, drelative = u[:, b.journal], du[:, b.journal]
    if b.support is not None:
        relative, drelative = relative - u[:, b.support], drelative - du[:, b.support]
    w = omega[:, None, None]
    b = b.at(omega)
    stack = np.ndim(b.stiffness) == 3  # per speed (a table), else constant
    K, C, M = (a if stack else a[None] for a in (b.stiffness, b.damping, b.mass))
    dK, dC = (a if stack else a[None] for a in (b.stiffness_derivative, b.damping_derivative))
    impedance = K + 1j * w * C - w ** 2 * M  # (speeds, 2, 2)
    dimpedance = dK + 1j * w[..., None] * dC  # (speeds, variables, 2, 2)
    force = np.einsum("fij,fj->fi", impedance, relative)
    dforce = (np.einsum("fij,fjv->fiv", impedance, drelative)
              + np.einsum("fvij,fj->fiv", dimpedance, relative))
    forward, backward = (force[:, 0] + 1j * force[:, 1]) / 2, (force[:, 0] - 1j * force[:, 1]) / 2
    dforward = (dforce[:, 0] + 1j * dforce[:, 1]) / 2
    dbackward = (dforce[:, 0] - 1j * dforce[:, 1]) / 2
    amplitude = np.abs(forward) + np.abs(backward)
    return amplitude, (amplitude_derivative(forward, dforward, amplitude)
                       + amplitude_derivative(backward, dbackward, amplitude))


def bearing_force_amplitudes(model, values: np.ndarray, frequencies_hz: np.ndarray,
                             bearings: Sequence[str], *, targets: Sequence[str] | None = None
                             ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Bearing force amplitudes at the physical design ``values`` and their exact
    derivatives.

    Parameters
    ----------
    model
        A design model (:class:`~optirotor.optimize.design.AffineModel` interface).
    values
        Physical values of the design variables, (variables,).
    frequencies_hz
        Spin speeds = excitation frequencies, Hz.
    bearings
        Names of the bearings to report.
    targets
        The design targets, if the model does not carry them (``model.targets``); needed
        only for a bearing to ground on a model whose variables also change the shaft, e.g.
        disk positions (see :func:`bearing_coefficients`).

    Returns
    -------
    dict
        Per bearing name, (amplitude_n (speeds,), d amplitude_n / d v (speeds, variables)):
        the major semi-axis of the force orbit, N, as the analysis gives it
        (:func:`~optirotor.methods.unbalance.unbalance_sweep` of the problem with the values
        set, :func:`~optirotor.methods.whirl.major_semi_axis`), to rounding.

    Examples
    --------
    >>> import optirotor
    >>> from optirotor.optimize.design import affine_model, get_value
    >>> p = optirotor.load_problem("problems/jeffcott_support_mass.toml")
    >>> targets = ["support.S1.k", "bearing.B1.c"]
    >>> model = affine_model(p, targets)
    >>> values = np.array([get_value(p, t) for t in targets])
    >>> forces = bearing_force_amplitudes(model, values, [10.0, 20.0], ["B1"])
    >>> amplitude_n, gradient = forces["B1"]
    >>> amplitude_n.shape, gradient.shape
    ((2,), (2, 2))
    """
    values = np.asarray(values, dtype=float)
    omega = TWO_PI * np.asarray(frequencies_hz, dtype=float)
    u, du = responses(model, values, omega)
    return {name: _bearing_amplitude(bearing_coefficients(model, values, name, targets),
                                     omega, u, du) for name in bearings}
