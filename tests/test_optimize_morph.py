"""Disk positions as design variables (optimize/morph.py): morphed mesh, exact derivatives.

Tiers: exact agreement with the assembler where the morphed and the mesher's meshes are the
same; convergence to a fine assembled mesh; derivatives against central differences; the
closed-form first critical of a massless-shaft Jeffcott rotor with an off-centre disk;
refusals of bounds that would change the topology.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg
from builders import STEEL, bearing, rotor_problem, segment
from conftest import ROOT

import optirotor
from optirotor.methods.unbalance import unbalance_forces
from optirotor.optimize.morph import morphed_model, moved
from optirotor.optimize.sensitivity import forward_criticals
from optirotor.spec.errors import ProblemError

JEFFCOTT = ROOT / "problems" / "jeffcott.toml"
TWO_DISK = ROOT / "problems" / "two_disk_rotor.toml"
TWO_DISK_TARGETS = ["support.S1.k", "disk.disk1.position", "bearing.B1.k",
                    "disk.disk2.position"]
TWO_DISK_BOUNDS = {"disk.disk1.position": (0.1, 0.45), "disk.disk2.position": (0.55, 0.9)}


def three_segments():
    """Middle segment (0.3-0.8 m, thicker) of one element holding two moving disks: the
    mesher's nodes there are the segment ends and the disks, which is also what the uniform
    spreading gives, at any disk positions. A fixed disk, an unbalance given by position and a
    support with mass sit outside it."""
    disks = [{"name": "left", "position": 0.2, "mass": 5.0, "Id": 0.01, "Ip": 0.02},
             {"name": "d1", "position": 0.45, "mass": 20.0, "Id": 0.1, "Ip": 0.2},
             {"name": "d2", "position": 0.65, "mass": 15.0, "Id": 0.08, "Ip": 0.15}]
    return rotor_problem([segment(0.3, 0.04, 3), segment(0.5, 0.06, 1), segment(0.2, 0.04, 2)],
                         disks=disks, bearings=[bearing("A", 0.1, 1e8, 100.0),
                                                bearing("B", 1.0, 5e7, 200.0, "S")],
                         supports=[{"name": "S", "mass": 12.0, "k": 4e7, "c": 300.0}],
                         unbalances=[{"disk": "d2", "magnitude": 1e-4},
                                     {"position": 0.9, "magnitude": 2e-4}])


THREE_TARGETS = ["disk.d1.position", "support.S.k", "disk.d2.position"]
THREE_BOUNDS = {"disk.d1.position": (0.35, 0.55), "disk.d2.position": (0.58, 0.75)}


def assert_same(actual, expected, rtol=1e-12):
    """Each matrix to ``rtol`` of its largest entry. The default is for two assemblies of
    the same mesh (the morph's and the mesher's): the node positions agree to ~1e-16 m, and
    element matrices go as up to L^-3 (3 dL / L ~ 1e-14 on the 0.05-0.1 m elements), plus a
    few eps of the sums taken in another order: ~1e-14 of the largest entry; 1e-12 leaves
    100x. A wrong element length or a disk on the wrong node is percent-level."""
    for a, e in zip(actual, expected, strict=True):
        np.testing.assert_allclose(a, e, rtol=0, atol=rtol * max(np.max(np.abs(e)), 1e-300))


def matrices(model):
    return model.M, model.K, model.C, model.G


@pytest.mark.parametrize("values", [[0.45, 4e7, 0.65], [0.36, 1e6, 0.74], [0.52, 9e7, 0.6]])
def test_matrices_equal_the_assembler_where_the_meshes_coincide(values):
    problem = three_segments()
    model = morphed_model(problem, THREE_TARGETS, THREE_BOUNDS)
    assembled = optirotor.assemble(moved(problem, THREE_TARGETS, np.array(values)))
    assert len(assembled.mesh.nodes_z) == model.base.dofs.n_nodes == 9
    # positions <= 1 m from a few rounded operations either way (half an ulp of 1 m,
    # 1.1e-16, each): 1e-15; a misplaced node is off by millimetres
    np.testing.assert_allclose(model.rotor_model(np.array(values)).mesh.nodes_z,
                               assembled.mesh.nodes_z, rtol=0, atol=1e-15)
    # the same sums in another order: equal to rounding (assert_same)
    assert_same(model.matrices(np.array(values)), matrices(assembled))


@pytest.mark.parametrize("path, targets, bounds", [
    (JEFFCOTT, ["disk.disk.position"], {"disk.disk.position": (0.2, 0.8)}),
    (TWO_DISK, TWO_DISK_TARGETS, TWO_DISK_BOUNDS)])
def test_matrices_at_the_starting_values_equal_the_assembled_problem(path, targets, bounds):
    # the mesher's uniform nodes are already uniform between the anchors (disks on nodes)
    problem = optirotor.load_problem(path)
    model = morphed_model(problem, targets, bounds)
    start = np.array([optirotor.optimize.design.get_value(problem, t) for t in targets])
    assert_same(model.matrices(start), matrices(optirotor.assemble(problem)))


def natural_hz(M, K, count=8):
    return np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)[:count]) / (2 * math.pi)


def with_elements(problem, elements):
    return dataclasses.replace(problem, shaft=(dataclasses.replace(problem.shaft[0],
                                                                   elements=elements),))


def test_moved_disk_frequencies_converge_to_a_fine_assembled_mesh():
    # jeffcott.toml (10 elements, disk at 0.5) with the disk morphed to 0.3: 5 elements of
    # 0.06 m and 5 of 0.14 m, against the mesher's 400 uniform elements with the disk at 0.3
    problem = optirotor.load_problem(JEFFCOTT)
    target, bounds = ["disk.disk.position"], {"disk.disk.position": (0.2, 0.8)}
    fine = optirotor.assemble(with_elements(moved(problem, target, np.array([0.3])), 400))
    reference = natural_hz(fine.M, fine.K)[::2]  # one of each (x, y) pair
    errors = []
    for elements in (10, 20, 40):
        model = morphed_model(with_elements(problem, elements), target, bounds)
        errors.append(natural_hz(*model.matrices(np.array([0.3]))[:2])[::2] / reference - 1)
    # measured with 10 elements: 1.1e-6, 1.1e-4, 3.9e-4, 4.5e-3 (the mesher's own 10-element
    # mesh with the disk at 0.3: 6.2e-7, 6.5e-5, 2.4e-4, 2.7e-3), from above (consistent mass)
    assert np.all(errors[0] > 0) and np.all(errors[0] < [3e-6, 3e-4, 1e-3, 1e-2])
    # halving the elements divides the error by ~6.5 here (h^4 at first; the interdependent
    # Timoshenko element tends to h^2 as Phi = 12 EI / (kappa G A L^2) grows on short elements)
    assert np.all(errors[0][1:] / errors[1][1:] > 4.5)
    assert np.all(np.abs(errors[2]) < errors[1])


def central_differences(function, values, j, step):
    up, down = values.copy(), values.copy()
    up[j] += step
    down[j] -= step
    return [(a - b) / (2 * step) for a, b in zip(function(up), function(down), strict=True)]


@pytest.mark.parametrize("values", [[5e7, 0.33, 1e7, 0.64], [2e7, 0.12, 3e6, 0.88]])
def test_matrix_derivatives_match_central_differences(values):
    model = morphed_model(optirotor.load_problem(TWO_DISK), TWO_DISK_TARGETS, TWO_DISK_BOUNDS)
    values = np.array(values)
    exact = model.derivatives(values)
    for j, target in enumerate(TWO_DISK_TARGETS):
        disk = target.startswith("disk.")
        step = 1e-6 if disk else 1e-3 * values[j]
        for name, derivative, difference in zip("MKCG", exact,
                                                central_differences(model.matrices, values, j,
                                                                    step), strict=True):
            scale = max(np.max(np.abs(derivative[j])), np.max(np.abs(difference)))
            assert (scale > 0) == (name in ("MKG" if disk else "K")), (target, name)
            # element matrices are rational in L: truncation (h / L)^2 ~ 1e-9, rounding
            # eps |K| / h ~ 1e-10 of the derivative's largest entry (measured <= 1.4e-9)
            np.testing.assert_allclose(derivative[j], difference, rtol=0,
                                       atol=1e-7 * max(scale, 1e-300), err_msg=f"{target} {name}")


def test_forward_critical_derivatives_match_central_differences():
    model = morphed_model(optirotor.load_problem(TWO_DISK), TWO_DISK_TARGETS, TWO_DISK_BOUNDS)
    values = np.array([5e7, 0.33, 1e7, 0.64])
    speeds, exact = forward_criticals(model, values)
    for j in (1, 3):  # the disk positions
        central = central_differences(lambda v: [forward_criticals(model, v)[0]], values, j,
                                      1e-5)[0]
        # h = 1e-5 m: truncation h^2 W''' / 6 (measured 4e-5 relative at 1e-4, 100 x less
        # at 1e-5), rounding of the eigen-solve ~1e-13 W / h: measured <= 4.5e-7 relative
        np.testing.assert_allclose(exact[:6, j], central[:6], rtol=3e-6)
    assert np.all(np.abs(exact[:4, [1, 3]]) > 10.0)  # Hz per m: the positions matter


E, G = 2.11e11, 8.12e10


def jeffcott_light(k_bearing):
    """A 10 kg point disk (Id = Ip = 0) on a 1 m Euler-Bernoulli shaft of 30 mm diameter and
    density 1e-6 kg/m^3 (7e-10 kg of shaft: the Jeffcott idealisation to ~1e-10)."""
    light = {"steel": STEEL, "light": {"E": E, "rho": 1e-6, "G": G}}
    return rotor_problem([segment(1.0, 0.03, 8, "light")],
                         disks=[{"name": "disk", "position": 0.5, "mass": 10.0, "Id": 0.0,
                                 "Ip": 0.0}],
                         bearings=[bearing("A", 0.0, k_bearing), bearing("B", 1.0, k_bearing)],
                         unbalances=[{"disk": "disk", "magnitude": 1e-4}], materials=light,
                         element="euler_bernoulli")


def off_centre_jeffcott_hz(a, k_bearing, length=1.0, mass=10.0, diameter=0.03):
    """First critical and d/da of a point mass at a on a massless simply supported span:
    shaft flexibility a^2 (L-a)^2 / (3 E I L) in series with the bearings' rigid-body part
    ((L-a)^2 + a^2) / (L^2 k_b) (the reactions (L-a)/L and a/L of a unit load); k_b -> oo
    gives the rigid-bearing k = 3 E I L / (a^2 (L-a)^2)."""
    EI, b = E * math.pi * diameter**4 / 64, length - a
    flexibility = a**2 * b**2 / (3 * EI * length) + (a**2 + b**2) / (length**2 * k_bearing)
    dflexibility = (2 * a * b**2 - 2 * a**2 * b) / (3 * EI * length) \
        + (2 * a - 2 * b) / (length**2 * k_bearing)
    speed = math.sqrt(1 / (flexibility * mass)) / (2 * math.pi)
    return speed, -speed * dflexibility / (2 * flexibility)


@pytest.mark.parametrize("a", [0.2, 0.3, 0.62, 0.8])
def test_off_centre_jeffcott_first_critical_is_the_closed_form(a):
    # Hermite cubics are exact for a beam loaded at its nodes only (EI w'''' = 0 between
    # loads: the deflection is cubic there), so the stiffness condensed to the disk's node is
    # the exact inverse flexibility at every element length; the disk stays on its node while
    # the mesh morphs. Left: the closed form's own idealisation, the shaft's 7e-11 of the
    # disk's mass (it shifts W and dW/da by that order), and the eigen-solve's rounding,
    # eps times the stiffness spread (bearings 1e10 N/m against k_eff ~1e6 N/m): ~2e-12
    # on W, and on dW/da (first order in the mode's error, which the element derivatives'
    # 1 / L weighting enlarges ~10-100x) ~1e-10 (measured 3e-11 on W, 1.2e-10 on dW/da):
    # 1e-9 and 1e-8, 10-100x; a wrong morph or condensation moves W by percent.
    k_bearing = 1e10
    model = morphed_model(jeffcott_light(k_bearing), ["disk.disk.position"],
                          {"disk.disk.position": (0.15, 0.85)})
    speeds, derivative = forward_criticals(model, np.array([a]))
    exact, exact_derivative = off_centre_jeffcott_hz(a, k_bearing)
    assert speeds[0] == pytest.approx(exact, rel=1e-9)
    assert derivative[0, 0] == pytest.approx(exact_derivative, rel=1e-8)
    # on rigid bearings: 3 E I L / (a^2 (L-a)^2); these bearings lower it by 2e-5 to 3.4e-5
    rigid = math.sqrt(3 * E * math.pi * 0.03**4 / 64 / (a**2 * (1 - a)**2) / 10) / (2 * math.pi)
    assert speeds[0] == pytest.approx(rigid, rel=4e-5)


def test_rotor_model_moves_the_disk_its_unbalance_and_keeps_the_rest():
    problem = three_segments()
    model = morphed_model(problem, THREE_TARGETS, THREE_BOUNDS)
    values = np.array([0.4, 3e7, 0.7])
    rotor = model.rotor_model(values)
    assert rotor.dofs == model.base.dofs
    assert [d.position for d in rotor.problem.disks] == [0.2, 0.4, 0.7]
    assert [u.position for u in rotor.problem.unbalances] == [0.7, 0.9]  # by name / position
    assert rotor.problem.support("S").stiffness == (3e7, 3e7)
    node = rotor.mesh.node_at(0.7)
    loaded = np.flatnonzero(unbalance_forces(rotor, np.array([1.0]))[0])
    assert set(loaded) == set(rotor.dofs.translation(node)) | set(
        rotor.dofs.translation(rotor.mesh.node_at(0.9)))
    assert rotor.journal("A") == rotor.dofs.translation(1)  # the node at 0.1 m stays node 1
    # rotor_model takes its matrices from model.matrices(values) itself: the same function
    # on the same values, identical by construction
    assert_same(matrices(rotor), model.matrices(values), rtol=0.0)
    # two distinct cross-sections: two element functions, built once
    assert len(model.shaft) == 2


def test_bounds_are_read_from_the_optimize_table(tmp_path):
    text = TWO_DISK.read_text() + '\n[optimize]\nobjective = "max_margin"\n' \
        '[[optimize.variable]]\ntarget = "support.S1.k"\nlower = 1.0e6\nupper = 1.0e8\n' \
        '[[optimize.variable]]\ntarget = "disk.disk2.position"\nlower = 0.5\nupper = 0.9995\n'
    path = tmp_path / "p.toml"
    path.write_text(text)
    problem = optirotor.load_problem(path)
    message = (r"disk\.disk2\.position: bounds \[0\.5, 0\.9995\] m \(starting value 0\.7 m\) "
               r"would let disk disk2 come within 0\.001 m of the right shaft end and bearing B2 "
               r"at 1 m; .* upper bound <= 0\.999 m")
    with pytest.raises(ProblemError, match=message) as error:
        morphed_model(problem, ["support.S1.k", "disk.disk2.position"])
    assert (error.value.file, error.value.table, error.value.field) == (
        str(path), "optimize.variable[2]", "upper")
    path.write_text(text.replace("upper = 0.9995", "upper = 0.9"))
    model = morphed_model(optirotor.load_problem(path), ["support.S1.k", "disk.disk2.position"])
    assert model.base.problem.disks[1].position == 0.7


@pytest.mark.parametrize("problem, bounds, message", [
    (three_segments, {"disk.d1.position": (0.25, 0.5), "disk.d2.position": (0.58, 0.75)},
     r"disk d1 come within 0\.001 m of the joint of rotor\.shaft\[1\] and \[2\] \(a disk stays "
     r"in its segment\) at 0\.3 m; .* lower bound >= 0\.301 m"),
    (three_segments, {"disk.d1.position": (0.35, 0.6), "disk.d2.position": (0.58, 0.75)},
     r"disk d1 come within 0\.001 m of disk d2 \(whose bounds reach 0\.58 m\); .* upper bound "
     r"<= 0\.579 m"),
    (lambda: optirotor.load_problem(TWO_DISK), {"disk.disk1.position": (0.1, 0.75)},
     r"disk disk1 come within 0\.001 m of disk disk2 at 0\.7 m"),
    (lambda: dataclasses.replace(optirotor.load_problem(JEFFCOTT), unbalances=(
        optirotor.spec.problem.Unbalance(0.6, 1e-4, 0.0),)), {"disk.disk.position": (0.3, 0.7)},
     r"disk disk come within 0\.001 m of unbalance\[1\] \(given by position\) at 0\.6 m")])
def test_bounds_that_change_the_topology_are_refused(problem, bounds, message):
    with pytest.raises(ProblemError, match=message):
        morphed_model(problem(), list(bounds), bounds)


def test_missing_bounds_unknown_disks_and_folded_meshes_are_refused():
    problem = optirotor.load_problem(JEFFCOTT)
    with pytest.raises(ProblemError, match=r"disk\.disk\.position needs bounds: declare it as "
                       r"an \[\[optimize\.variable\]\]"):
        morphed_model(problem, ["disk.disk.position"])
    with pytest.raises(ProblemError, match=r"disk\.rotor\.position is not a disk position; "
                       "disks: disk"):
        morphed_model(problem, ["disk.rotor.position"], {"disk.rotor.position": (0.1, 0.9)})
    model = morphed_model(problem, ["disk.disk.position"], {"disk.disk.position": (0.2, 0.8)})
    with pytest.raises(ProblemError, match=r"folds the morphed mesh"):
        model.matrices(np.array([1.2]))
