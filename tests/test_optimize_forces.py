"""Bearing force amplitudes for the optimiser (optimize/forces.py): the analysis' own
amplitudes, a closed form, and exact derivatives checked against central differences."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from builders import bearing, rotor_problem, segment
from conftest import ROOT

import optirotor
from optirotor.methods.unbalance import dynamic_stiffness_matrices, unbalance_sweep
from optirotor.methods.whirl import major_semi_axis
from optirotor.optimize.design import affine_model, get_value, with_values
from optirotor.optimize.forces import (
    ForceSensitivityError,
    bearing_coefficients,
    bearing_force_amplitudes,
)

TWO_DISK = ROOT / "problems" / "two_disk_rotor.toml"
JEFFCOTT_SUPPORT = ROOT / "problems" / "jeffcott_support_mass.toml"
SUPPORT_TARGETS = ["support.S1.k", "support.S1.mass", "support.S1.c"]
CASES = {  # problem, targets (grounded B1 and, on the two-disk rotor, supported B2), grid
    "two_disk": (TWO_DISK, SUPPORT_TARGETS + ["bearing.B1.k", "bearing.B1.c", "bearing.B2.c"],
                 np.arange(1.0, 501.0, 7.0)),
    "jeffcott_support": (JEFFCOTT_SUPPORT, SUPPORT_TARGETS + ["bearing.B1.k", "bearing.B1.c"],
                         np.arange(0.0, 150.0, 1.5)),
}
ANISOTROPIC_B2 = ('name = "B2"\nposition = 1.0\nk = 1.0e7\n',
                  'name = "B2"\nposition = 1.0\nkxx = 1.0e7\nkyy = 2.5e7\nkxy = 1.0e6\n')


def load(path: Path, tmp_path: Path, replace: tuple[str, str] | None = None):
    if replace is None:
        return optirotor.load_problem(path)
    text = path.read_text()
    assert replace[0] in text
    out = tmp_path / path.name
    out.write_text(text.replace(*replace))
    return optirotor.load_problem(out)


def design(problem, targets, scale=1.0):
    values = scale * np.array([get_value(problem, t) for t in targets])
    return affine_model(problem, targets), values


def analysis_amplitudes(problem, targets, values, grid):
    """The analysis' bearing force amplitudes of the problem with the values written in."""
    sweep = unbalance_sweep(optirotor.assemble(with_values(problem, targets, values)), grid)
    return {name: major_semi_axis(f[:, 0], f[:, 1]) for name, f in sweep.bearing_force.items()}


def assert_same_response(ours: dict, reference: dict, rotor, grid) -> None:
    """Two routes to one unbalance response (the design model's matrices and one LU per
    speed, against the assembler's and the analysis' batched solves, or its half-size
    complex-coordinate solve): the matrices agree to a few eps entrywise and either solve
    is backward stable, so the displacements agree to ~eps cond(Z(W)) of their norm at
    each speed, and the bearing forces to that of the largest one; 100x for the
    dimension's growth factor. A wrong or missing term (a journal block, the gyroscopic
    sign) is percent-level or more."""
    Z = dynamic_stiffness_matrices(rotor, 2 * math.pi * np.asarray(grid, dtype=float))
    condition = np.linalg.cond(Z)
    largest = np.max([reference[name] for name in reference], axis=0)
    bound = 100 * np.finfo(float).eps * condition * largest
    for name in reference:
        error = np.abs(ours[name] - reference[name])
        assert np.all(error <= bound), (name, np.max(error / bound))


@pytest.mark.parametrize("scale", [1.0, 1.7])
@pytest.mark.parametrize("case", CASES)
def test_amplitudes_are_the_analysis_amplitudes(case, scale):
    path, targets, grid = CASES[case]
    problem = optirotor.load_problem(path)
    model, values = design(problem, targets, scale)
    names = [b.name for b in problem.bearings]
    ours = bearing_force_amplitudes(model, values, grid, names)
    reference = analysis_amplitudes(problem, targets, values, grid)
    # rounding only: see assert_same_response (cond(Z) here up to 1.3e7)
    assert_same_response({name: ours[name][0] for name in names}, reference,
                         optirotor.assemble(with_values(problem, targets, values)), grid)
    for name in names:
        assert ours[name][1].shape == (len(grid), len(targets))
    assert reference["B1"].max() > 10.0  # the grids cross the criticals (hundreds of N)


def central_differences(model, values, grid, names, j, relative_step=1e-6):
    """d amplitude / d v_j of every bearing by central differences."""
    h = relative_step * values[j]
    up, down = values.copy(), values.copy()
    up[j] += h
    down[j] -= h
    above = bearing_force_amplitudes(model, up, grid, names)
    below = bearing_force_amplitudes(model, down, grid, names)
    return {name: (above[name][0] - below[name][0]) / (2 * h) for name in names}


@pytest.mark.parametrize("case, anisotropic", [("two_disk", False), ("two_disk", True),
                                               ("jeffcott_support", False)])
def test_derivatives_match_central_differences(case, anisotropic, tmp_path):
    path, targets, grid = CASES[case]
    problem = load(path, tmp_path, ANISOTROPIC_B2 if anisotropic else None)
    model, values = design(problem, targets)
    names = [b.name for b in problem.bearings]
    exact = bearing_force_amplitudes(model, values, grid, names)
    for j in range(len(targets)):
        central = central_differences(model, values, grid, names, j)
        for name in names:
            amplitude, gradient = exact[name]
            # compared as v da/dv (N per unit relative change). Step h = 1e-6 v: truncation
            # h^2 a'''/6 ~ (1e-6 Q)^2 ~ 1e-8 relative; rounding: the solves leave ~5e-12
            # relative noise in a at the peaks (the difference grows as 1/h below h = 1e-5 v),
            # which v / h turns into ~5e-6 max(a). Measured worst: 4.7e-6 max(a) (two-disk,
            # anisotropic B2); at h = 1e-5 v it is 2e-7 max(a), at 1e-7 v 3e-5 max(a).
            np.testing.assert_allclose(values[j] * gradient[:, j], values[j] * central[name],
                                       rtol=1e-6, atol=2e-5 * amplitude.max(),
                                       err_msg=f"{name}, {targets[j]}")


def test_anisotropic_orbit_is_elliptic(tmp_path):
    """The anisotropic variant really exercises the backward-component term."""
    path, targets, grid = CASES["two_disk"]
    problem = load(path, tmp_path, ANISOTROPIC_B2)
    sweep = unbalance_sweep(optirotor.assemble(problem), grid)
    f = sweep.bearing_force["B2"]
    backward = np.abs(f[:, 0] - 1j * f[:, 1]) / 2
    assert backward.max() > 0.05 * major_semi_axis(f[:, 0], f[:, 1]).max()


def test_no_force_and_no_derivative_at_standstill():
    path, targets, _ = CASES["jeffcott_support"]
    problem = optirotor.load_problem(path)
    model, values = design(problem, targets)
    amplitude, gradient = bearing_force_amplitudes(model, values, [0.0], ["B1"])["B1"]
    assert amplitude[0] == 0.0 and np.all(gradient == 0.0)  # F = m e W^2 = 0


# Jeffcott rotor: massless shaft (k_s = 48 EI / L^3 at mid-span), disk m, two identical
# grounded bearings z = k_b + i W c_b. Per direction the journals move y = k_s x / (k_s + 2 z),
# so k_eff = 2 k_s z / (k_s + 2 z), x = U W^2 / (k_eff - m W^2) and each bearing carries
# f = z y = k_eff x / 2 on a circular orbit (amplitude |f|).
E, DIAMETER, LENGTH, MASS, UNBALANCE, K_B, C_B = 2.11e11, 0.03, 1.0, 10.0, 1.0e-4, 1.0e6, 200.0
K_S = 48 * E * math.pi * DIAMETER**4 / 64 / LENGTH**3


def jeffcott_force(omega, k_b=K_B, c_b=C_B):
    """Complex force in each bearing and its derivatives d/dk_b, d/dc_b (both bearings)."""
    z = k_b + 1j * omega * c_b
    k_eff = 2 * K_S * z / (K_S + 2 * z)
    force = UNBALANCE * omega**2 / 2 * k_eff / (k_eff - MASS * omega**2)
    dforce_dz = (UNBALANCE * omega**2 / 2 * -MASS * omega**2 / (k_eff - MASS * omega**2)**2
                 * 2 * K_S**2 / (K_S + 2 * z)**2)
    return force, dforce_dz, dforce_dz * 1j * omega


def jeffcott_problem():
    light = {"E": E, "rho": 1e-6, "G": 8.12e10}  # shaft mass 7e-10 kg: the Jeffcott ideal
    return rotor_problem([segment(LENGTH, DIAMETER, 8, material="light")],
                         disks=[{"name": "disk", "position": 0.5, "mass": MASS, "Id": 0.0,
                                 "Ip": 0.0}],
                         bearings=[bearing("B1", 0.0, K_B, C_B), bearing("B2", LENGTH, K_B, C_B)],
                         unbalances=[{"disk": "disk", "magnitude": UNBALANCE}],
                         element="euler_bernoulli", materials={"light": light})


def test_jeffcott_bearing_force_and_its_derivatives_are_the_closed_form():
    targets = ["bearing.B1.k", "bearing.B2.k", "bearing.B1.c", "bearing.B2.c"]
    model, values = design(jeffcott_problem(), targets)
    critical_hz = math.sqrt(2 * K_S * K_B / (K_S + 2 * K_B) / MASS) / (2 * math.pi)
    grid = critical_hz * np.array([0.3, 0.9, 0.99, 1.0, 1.01, 1.2, 3.0])
    amplitude, gradient = bearing_force_amplitudes(model, values, grid, ["B1"])["B1"]
    force, dk, dc = jeffcott_force(2 * math.pi * grid)
    # at the critical the force is amplified ~ Q = 1 / (2 zeta) times U W^2 / 2
    assert abs(force[3]) > 20 * UNBALANCE * (2 * math.pi * critical_hz)**2 / 2
    # Hermite beam elements are exact for the static shaft; the shaft's 7e-10 kg and
    # rotary inertia shift the result by ~1e-10 relative times the amplification
    np.testing.assert_allclose(amplitude, np.abs(force), rtol=1e-8)
    # changing both bearings' k (c) together is the closed form's d/dk_b (d/dc_b);
    # d|f| = Re(conj f df) / |f| on the circular orbit. d|f|/dk_b changes sign at the
    # critical, where the residual shaft inertia's shift of the peak weighs most: measured
    # 7e-8 of the largest derivative there, 1e-9 relative elsewhere
    for columns, derivative in (([0, 1], dk), ([2, 3], dc)):
        closed = (force.conj() * derivative).real / np.abs(force)
        np.testing.assert_allclose(gradient[:, columns].sum(axis=1), closed, rtol=1e-7,
                                   atol=1e-6 * np.abs(closed).max())


def test_variable_that_is_not_the_bearing_alone_is_refused():
    problem = optirotor.load_problem(TWO_DISK)
    model, values = design(problem, ["bearing.B1.k"])  # B1 of the two-disk rotor: to ground
    dK = model.dK.copy()
    dK[0, 8, 8] = 1.0  # as mesh morphing would: the journal block and a shaft node change
    morphing = dataclasses.replace(model, dK=dK, targets=None)  # a model without targets
    with pytest.raises(ForceSensitivityError, match="journal block of bearing B1"):
        bearing_force_amplitudes(morphing, values, [50.0], ["B1"])


def test_grounded_bearing_from_targets_is_the_journal_block_change():
    """Both ways to a grounded bearing's K_b, C_b (design targets / journal block) agree."""
    path, targets, _ = CASES["two_disk"]
    model, values = design(optirotor.load_problem(path), targets, 1.3)
    a = bearing_coefficients(dataclasses.replace(model, targets=None), values, "B1")
    b = bearing_coefficients(model, values, "B1", targets)
    # the journal-block route adds and subtracts the shaft's entries of that block (the
    # base model, the affine sum over the variables, two assemblies per derivative): a few
    # roundings of the block's largest entries, 16 eps of them; the targets route is the
    # file's k, c and an exact indicator. A variable attributed to the wrong bearing, or a
    # shaft entry left in, is off by its whole size (>= 1e6 N/m here)
    rotor = model.base
    for field, matrix in (("stiffness", rotor.K), ("damping", rotor.C),
                          ("stiffness_derivative", rotor.K), ("damping_derivative", rotor.C)):
        size = np.abs(matrix[np.ix_(a.journal, a.journal)]).max() + np.abs(
            getattr(b, field)).max()
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=0,
                                   atol=16 * np.finfo(float).eps * size, err_msg=field)
    assert b.stiffness[0, 0] == 1.3e7 and b.stiffness_derivative[3, 1, 1] == 1.0  # literal


def test_morphed_mesh_model_amplitudes_and_derivatives():
    """Disk positions as variables (optimize/morph.py): the shaft changes the grounded B1's
    journal block too, so its coefficients come from the model's targets."""
    morph = pytest.importorskip("optirotor.optimize.morph")
    problem = optirotor.load_problem(TWO_DISK)
    targets = ["support.S1.k", "disk.disk1.position", "bearing.B1.k", "bearing.B2.c"]
    model = morph.morphed_model(problem, targets, {"disk.disk1.position": (0.1, 0.45)})
    values = np.array([get_value(problem, t) for t in targets]) * [1.0, 1.2, 1.0, 1.0]
    grid = np.arange(5.0, 301.0, 9.0)
    exact = bearing_force_amplitudes(model, values, grid, ["B1", "B2"])
    sweep = unbalance_sweep(model.rotor_model(values), grid)  # its problem is at the values
    reference = {name: major_semi_axis(f[:, 0], f[:, 1]) for name, f in
                 sweep.bearing_force.items()}
    # rounding, as above (assert_same_response)
    assert_same_response({name: exact[name][0] for name in ("B1", "B2")}, reference,
                         model.rotor_model(values), grid)
    for j in range(len(targets)):
        central = central_differences(model, values, grid, ["B1", "B2"], j)
        for name in ("B1", "B2"):
            amplitude, gradient = exact[name]  # tolerance as in the affine case above
            np.testing.assert_allclose(values[j] * gradient[:, j], values[j] * central[name],
                                       rtol=1e-6, atol=2e-5 * amplitude.max(),
                                       err_msg=f"{name}, {targets[j]}")
