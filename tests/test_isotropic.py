"""Complex coordinates of an isotropic rotor (methods/isotropic), used by the tabulated
critical-speed scan.

z = X + iY is exact for an isotropic rotor, so what must be shown is that it is the same
problem: the complex equation's roots are the real model's (forward ones with Im > 0,
backward ones with Im < 0, classified there by whirl fractions of eigenvectors), its modes
lift to the real model's eigenvectors, the critical speeds it finds are those of the
two-plane route and of the full scan, and anything anisotropic is refused.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import ROOT

import optirotor
from optirotor.methods import tabulated_critical
from optirotor.methods.critical import scan_critical_speeds
from optirotor.methods.forward import ABOVE_1X, ForwardModes
from optirotor.methods.isotropic import forward, plane_of, whirling
from optirotor.methods.reduction import PlaneReducedModel
from optirotor.methods.statespace import StateSpace
from optirotor.methods.tabulated_critical import NEWTON_TOLERANCE, tabulated_critical_speeds
from optirotor.methods.whirl import forward_fraction

TWO_PI = 2 * math.pi


@pytest.fixture(scope="module")
def literature():
    return optirotor.assemble(optirotor.load_problem(ROOT / "problems" / "aero_hp_rotor.toml"))


def _plane_roots(plane, speed):
    K, C = plane.kd.add(plane.K, plane.C, speed, checked=False)
    state = StateSpace.of_matrices(plane.M, K, C, plane.G)
    return np.linalg.eigvals(state.S0 + TWO_PI * speed * state.S1)


@pytest.mark.parametrize("speed", [0.0, 200.0, 330.0, 500.0])
def test_complex_coordinates_have_the_real_models_roots(literature, speed):
    # the whole model, nothing reduced: the real state space (160 states) against the
    # complex one (80). Both eigen-solvers round relative to the largest root of their
    # state matrix (~1e5 Hz with the stiff massless supports), ~1e-8 Hz absolute, so roots
    # below 2 kHz agree to ~1e-8 relative (the same bound as the reduction's test); 1e-7
    plane = plane_of(literature)
    lam = _plane_roots(plane, speed)
    model = literature.at_frequency(speed)
    real = StateSpace(model).eigenvalues(TWO_PI * speed).imag / TWO_PI
    ours = whirling(lam) / TWO_PI
    np.testing.assert_allclose(ours[ours < 2000.0], real[real < 2000.0], rtol=1e-7)
    # forward: the real model's roots whose eigenvectors whirl forward (fraction > 0.5),
    # here the roots with Im > 0, without any eigenvector
    expected = ForwardModes(literature)(speed)[0]
    found = forward(lam).imag / TWO_PI
    np.testing.assert_allclose(found[found < 2000.0], expected[expected < 2000.0], rtol=1e-7)


def test_a_lifted_mode_is_an_eigenvector_of_the_real_model(literature):
    # q_X = v, q_Y = -i v: the quadratic residual of the real model at that root is
    # rounding (relative to |Z| |q|), and every node orbits forward on a circle
    plane = plane_of(literature)
    reduced = PlaneReducedModel(literature, plane, (0.0, 500.0), math.inf)  # untruncated
    speed = 330.0
    values, vectors, fraction = reduced.roots(speed)
    model, w = literature.at_frequency(speed), TWO_PI * speed
    for k in range(4):
        lam, q = values[k], reduced.T @ vectors[:, k]
        Z = lam**2 * model.M + lam * (model.C + w * model.G) + model.K
        assert np.linalg.norm(Z @ q) <= 1e-10 * np.linalg.norm(Z) * np.linalg.norm(q)
        x, y = q[reduced.x_rows], q[reduced.y_rows]
        assert forward_fraction(x[:, None], y[:, None])[0] == pytest.approx(1.0, abs=1e-12)
    assert np.all(fraction == 1.0)


def test_the_batch_equals_one_state_space_per_speed(literature):
    # the batch's template adds K_D to the first-order form; StateSpace of the reduced
    # matrices from scratch at each speed (at rest: massless table dofs condensed): the
    # same forward roots up to the eigen-solver's rounding, which for a backward-stable
    # eig of an n x n state matrix S is ~ n eps ||S|| absolute (well-conditioned roots);
    # a wrong K_D row or a mis-classified root is off by Hz
    plane = plane_of(literature)
    reduced = PlaneReducedModel(literature, plane, (0.0, 500.0), 2000.0)
    speeds = [0.0, 1.0, 160.0, 327.5, 334.7, 500.0]
    reduced.evaluate(np.array(speeds))
    for speed in speeds:
        state = reduced.state(speed)
        S = state.S0 + TWO_PI * speed * state.S1
        expected = forward(np.linalg.eigvals(S))
        rounding = S.shape[0] * np.finfo(float).eps * np.linalg.norm(S, 2)
        np.testing.assert_allclose(reduced.values(speed), expected, rtol=0, atol=rounding)
        np.testing.assert_allclose(reduced.roots(speed)[0], expected, rtol=0, atol=rounding)
    assert reduced.evaluations == len(speeds)


def test_the_plane_route_finds_the_two_plane_routes_critical_speeds(literature, monkeypatch):
    # both refine on the full real model by the same Newton from estimates of two different
    # reductions of one problem; each stops at a step below NEWTON_TOLERANCE (1e-11)
    # relative, so each root is within about one such step: the two agree to
    # 2 x NEWTON_TOLERANCE, and rtol 10 x NEWTON_TOLERANCE allows the quadratic phase's
    # last step to be up to 5 times the final error (a lost or extra root changes the count)
    plane, _ = tabulated_critical_speeds(literature, (0.0, 500.0), 1.0)
    monkeypatch.setattr(tabulated_critical, "plane_of", lambda model: None)
    two, _ = tabulated_critical_speeds(literature, (0.0, 500.0), 1.0)
    assert len(plane) == len(two) == 8
    np.testing.assert_allclose([c.speed_hz for c in plane], [c.speed_hz for c in two],
                               rtol=10 * NEWTON_TOLERANCE)
    np.testing.assert_allclose([c.log_dec for c in plane], [c.log_dec for c in two],
                               rtol=1e-8)


@pytest.mark.parametrize("route", ["plane", "two planes"])
def test_both_routes_match_the_full_scan_on_the_two_mass_table(tmp_path, monkeypatch, route):
    from test_tabulated_supports import problem_pair

    _, tabulated = problem_pair(tmp_path)
    model = optirotor.assemble(tabulated)
    assert plane_of(model) is not None
    if route == "two planes":
        monkeypatch.setattr(tabulated_critical, "plane_of", lambda model: None)
    fast, _ = tabulated_critical_speeds(model, (1.0, 500.0), 1.0)
    scan, _ = scan_critical_speeds(model, (1.0, 500.0), 1.0)
    # independent routes to the same roots, each refined to 1e-10 of the range
    np.testing.assert_allclose([c.speed_hz for c in fast], [c.speed_hz for c in scan],
                               rtol=1e-8)


@pytest.mark.parametrize("change", [
    ('name = "B1"\nposition = 0.05\nk = 1.0e10', 'name = "B1"\nposition = 0.05\nkxx = 1.0e10\n'
                                                'kyy = 0.9e10'),
    ('name = "B1"\nposition = 0.05\nk = 1.0e10', 'name = "B1"\nposition = 0.05\nk = 1.0e10\n'
                                                'kxy = 1.0e6'),
    ('quantity = "dynamic_stiffness" }', 'quantity = "dynamic_stiffness" }\n'
     'dynamic_stiffness_y = { file = "data/aero_S1_dynamic_stiffness.csv", '
     'quantity = "dynamic_stiffness" }'),
])
def test_anything_anisotropic_is_not_given_complex_coordinates(tmp_path, change):
    # an anisotropic bearing, a cross-coupled one, separate x and y tables (even when they
    # hold the same data: only one table object is known to be the same in both planes)
    text = (ROOT / "problems" / "aero_hp_rotor.toml").read_text()
    assert change[0] in text
    path = ROOT / "problems" / f".isotropy_{tmp_path.name}.toml"
    path.write_text(text.replace(change[0], change[1]))
    try:
        model = optirotor.assemble(optirotor.load_problem(path))
    finally:
        path.unlink()
    assert plane_of(model) is None


STATIC_ROTORS = ["two_disk_rotor", "jeffcott", "jeffcott_support_mass", "aero_hp_rotor_static"]


def _two_plane(monkeypatch):
    """Every route as if no rotor were isotropic: plane_of answers None wherever it is used."""
    import sys

    from optirotor.methods import isotropic

    users = [m for name, m in sys.modules.items() if name.startswith("optirotor.")
             and getattr(m, "plane_of", None) is isotropic.plane_of]
    assert len(users) > 3  # isotropic itself, the forward modes, the sweep, the tables...
    for module in users:
        monkeypatch.setattr(module, "plane_of", lambda model: None)


@pytest.mark.parametrize("name", STATIC_ROTORS)
def test_forward_modes_in_complex_coordinates_are_the_two_plane_ones(name, monkeypatch):
    # eigenvalues only (sign of Im) against eigenvectors and whirl fractions of the real
    # state space, with the exact slope d f / d W from left and right vectors of each.
    # Both eigen-solvers round relative to the largest root of their state matrix (6.8e6
    # Hz for the damped massless supports of aero_hp_rotor_static), amplified by the
    # roots' condition: measured up to 1.4e-8 relative (a Newton on the quadratic problem
    # lands between the two), so 1e-7. At rest an isotropic rotor's x/y pairs are double
    # roots of the real problem, which an eigen-solver perturbs by ~sqrt(eps |S| / |lambda|)
    # (measured 4.2e-7 at 2.4 kHz); simple roots in complex coordinates: 1e-6 there. Log
    # decrements carry the absolute rounding of sigma: 1e-7 absolute, as for the tables.
    model = optirotor.assemble(optirotor.load_problem(ROOT / "problems" / f"{name}.toml"))
    hi = model.problem.analysis.speed_range_hz[1]
    speeds = [0.0, 0.37 * hi, hi]
    plane = ForwardModes(model)
    assert plane.plane is not None
    ours = [plane(s) for s in speeds]
    nearest = [plane.nearest_with_slope(s) for s in speeds[1:]]
    _two_plane(monkeypatch)
    real = ForwardModes(model)
    assert real.plane is None
    for speed, (f, log_dec, fraction) in zip(speeds, ours, strict=True):
        # the two-plane count from below stops at the ABOVE_1X-th forward mode above 1X
        # (the full list where a double root needs the full call, as at rest)
        expected = real(speed)
        n = len(expected[0])
        assert n == len(f) or np.sum(expected[0] > speed) == ABOVE_1X
        f, log_dec, fraction = f[:n], log_dec[:n], fraction[:n]
        np.testing.assert_allclose(f, expected[0], rtol=1e-6 if speed == 0.0 else 1e-7)
        np.testing.assert_allclose(fraction, expected[2], atol=1e-9)
        if speed > 0.0:
            np.testing.assert_allclose(log_dec, expected[1], rtol=1e-6, atol=1e-7)
    for speed, found in zip(speeds[1:], nearest, strict=True):
        expected = real.nearest_with_slope(speed)
        np.testing.assert_allclose(found[:2], expected[:2], rtol=1e-7)
        assert found[2] == pytest.approx(expected[2], rel=1e-6, abs=1e-7)


@pytest.mark.parametrize("name", STATIC_ROTORS)
def test_modal_analysis_in_complex_coordinates_is_the_two_plane_one(name, monkeypatch):
    # modes_at on the complex-coordinate state space (PlaneStateSpace) against the real
    # two-plane one, damped and undamped, at rest and spinning: the same roots to the
    # eigen-solvers' rounding (as above: 1e-7, at rest 1e-6 for the x/y double roots, log
    # decrements 1e-7 absolute; and absolute rounding eps |lambda_max|, ~4e-10 Hz with the
    # 1.7e6 Hz roots of jeffcott_support_mass, measured 5.8e-10 Hz on its 0.0054 Hz damped
    # root: 1e-8 Hz), the same whirl labels, and the same shapes up to their phase: on a
    # circular orbit |x| = |y| at the peak node, so which of the two the normalisation
    # makes real is a tie (x in complex coordinates, where the orbits are exactly circular;
    # whichever rounding favours in the two-plane route). So |x|, |y| are compared (to
    # 1e-6 of the largest orbit, which is 1; measured <= 1e-7), the x/y pairs at rest
    # included: the two-plane solver's pair is rotated into its backward and forward
    # circular modes (separate_degenerate). Modes of one whirl at one frequency (a cluster
    # within 1e-6: jeffcott_support_mass has two forward modes 1e-8 apart at 15.67 Hz,
    # spinning, damped) have no individual shapes, only a subspace, which is compared by
    # its principal angles (cosines above 1 - 1e-9)
    from optirotor.methods.modal import modal_analysis

    model = optirotor.assemble(optirotor.load_problem(ROOT / "problems" / f"{name}.toml"))
    hi = model.problem.analysis.speed_range_hz[1]
    cases = [(speed, damped) for speed in (0.0, 0.37 * hi) for damped in (False, True)]
    ours = [modal_analysis(model, speed, damped, modes=8) for speed, damped in cases]
    _two_plane(monkeypatch)
    for (speed, damped), mine in zip(cases, ours, strict=True):
        theirs = modal_analysis(model, speed, damped, modes=8)
        np.testing.assert_allclose(mine.damped_hz, theirs.damped_hz,
                                   rtol=1e-6 if speed == 0.0 else 1e-7, atol=1e-8)
        np.testing.assert_allclose(mine.log_dec, theirs.log_dec, rtol=1e-6, atol=1e-7)
        assert mine.whirl == theirs.whirl
        np.testing.assert_allclose(mine.forward_fraction, theirs.forward_fraction, atol=1e-9)
        a = np.hstack([mine.shape_x, mine.shape_y])
        b = np.hstack([theirs.shape_x, theirs.shape_y])
        f = np.array(theirs.damped_hz)
        groups, start = [], 0
        for k in range(1, len(f) + 1):
            if k == len(f) or abs(f[k] - f[start]) > 1e-6 * abs(f[start]) \
                    or theirs.whirl[k] != theirs.whirl[start]:
                groups.append((start, k))
                start = k
        for start, stop in groups:
            if stop - start == 1:
                np.testing.assert_allclose(np.abs(a[start]), np.abs(b[start]), atol=1e-6)
            qa, qb = np.linalg.qr(a[start:stop].T)[0], np.linalg.qr(b[start:stop].T)[0]
            assert np.linalg.svd(qa.conj().T @ qb, compute_uv=False).min() > 1.0 - 1e-9


@pytest.mark.parametrize("name", STATIC_ROTORS)
def test_static_critical_speeds_in_complex_coordinates_are_the_two_plane_ones(name,
                                                                              monkeypatch):
    # both routes are critical.critical_speeds' Newton from the same undamped seeds, each
    # stopping at the first step below NEWTON_ACCEPT x max(speed, top of range) without
    # another eigen-solve: the method guarantees each root to about one accepted step, so
    # the routes may differ by up to 2 NEWTON_ACCEPT x top (absolute; measured 2e-6 Hz at
    # 162 Hz for aero_hp_rotor_static, 1.3e-8 relative). A wrong route (another mode, a
    # mis-classified whirl) is off by Hz, and the count check would reject a lost root.
    from optirotor.methods.critical import NEWTON_ACCEPT, critical_speeds

    problem = optirotor.load_problem(ROOT / "problems" / f"{name}.toml")
    model, settings = optirotor.assemble(problem), problem.analysis
    ours, warnings = critical_speeds(model, settings.speed_range_hz, settings.speed_step_hz)
    _two_plane(monkeypatch)
    theirs, _ = critical_speeds(model, settings.speed_range_hz, settings.speed_step_hz)
    assert not warnings and len(ours) == len(theirs) > 0
    top = settings.speed_range_hz[1]
    np.testing.assert_allclose([c.speed_hz for c in ours], [c.speed_hz for c in theirs],
                               rtol=0, atol=2 * NEWTON_ACCEPT * top)
    # each log dec is taken at an iterate within one accepted step of the root; a log dec
    # changes by O(itself) across the range, so that moves it by ~NEWTON_ACCEPT relative
    # per route (2 NEWTON_ACCEPT between them), plus the eigen-solvers' absolute rounding of
    # sigma (see the forward-modes test): 1e-7 absolute
    np.testing.assert_allclose([c.log_dec for c in ours], [c.log_dec for c in theirs],
                               rtol=2 * NEWTON_ACCEPT, atol=1e-7)


@pytest.mark.parametrize("name", STATIC_ROTORS)
def test_undamped_critical_speeds_in_complex_coordinates_are_the_two_plane_ones(
        name, monkeypatch):
    # k - W^2 (m - g) in complex coordinates against the two-plane pencil K - mu (M - i G)
    # (condensed), mu = (2 pi f)^2, up to ten times the speed range. Each plane root must be
    # an eigenvalue of the two-plane pencil to a backward-stable solver's accuracy:
    # sigma_min(K - mu P) <= 64 n eps (|K| + |mu| |P|) (LAPACK's QZ backward error is a
    # small multiple of n eps), against ~1e-3 of the pencil's norm for a root that is not one
    # (a wrong mode, a backward whirl). The same count from both: none lost, none extra.
    import scipy.linalg

    from optirotor.methods.critical import undamped_critical_speeds
    from optirotor.methods.statespace import condense_static

    problem = optirotor.load_problem(ROOT / "problems" / f"{name}.toml")
    model = optirotor.assemble(problem)
    assert plane_of(model) is not None
    top = 10 * problem.analysis.speed_range_hz[1]
    ours = np.array(undamped_critical_speeds(model, top))
    _two_plane(monkeypatch)
    theirs = np.array(undamped_critical_speeds(model, top))
    assert len(ours) == len(theirs) > 0
    massless = model.massless.tolist()
    kept = [i for i in range(model.dofs.size) if i not in massless]
    K, _ = condense_static(model.K, massless, kept)
    P = model.M[np.ix_(kept, kept)] - 1j * model.G[np.ix_(kept, kept)]
    norms = np.linalg.norm(K, 2), np.linalg.norm(P, 2)
    for mu in (2 * math.pi * ours) ** 2:
        smallest = scipy.linalg.svdvals(K - mu * P)[-1]
        assert smallest <= 64 * len(kept) * np.finfo(float).eps * (norms[0] + mu * norms[1])


def test_rest_frequencies_of_the_end_check_are_the_state_spaces(literature):
    # at rest and undamped the end check solves K q = omega^2 M q (massless dofs
    # condensed, eigh) instead of the complex state space: the same roots, each once per
    # direction; the state space rounds relative to its largest root (as above): 1e-7
    from optirotor.methods.isotropic import rest_frequencies

    plane = plane_of(literature)
    K, C = plane.kd.add(plane.K, plane.C, 0.0, checked=False)
    assert not C.any()
    ours = rest_frequencies(plane.M, K)
    expected = whirling(_plane_roots(plane, 0.0)) / TWO_PI
    np.testing.assert_allclose(ours[ours < 2000.0], expected[expected < 2000.0], rtol=1e-7)


def test_own_kd_modes_in_complex_coordinates_are_the_two_plane_ones(literature, monkeypatch):
    # every own-K_D root is Brent's on h(f) = (a frequency of the model with K_D(f)) - f,
    # the two routes' h differing by the eigen-solvers' rounding (up to 1.4e-8 relative,
    # measured above); the roots differ by at most 7.2e-9 at the six Campbell speeds: the
    # 3e-8 (2 sqrt(eps)) that bounds these roots in test_tabulated_critical
    from optirotor.methods.tabulated import modes_own_kd

    ours, warnings = modes_own_kd(literature, 200.0, 10)
    _two_plane(monkeypatch)
    theirs, _ = modes_own_kd(literature, 200.0, 10)
    assert not warnings
    np.testing.assert_allclose(ours.damped_hz, theirs.damped_hz, rtol=3e-8)
    assert ours.whirl == theirs.whirl


def test_own_kd_roots_from_the_batched_template_equal_one_state_space_per_frequency(
        literature):
    # the own-K_D scans take K_D at the root's frequency f and the gyroscopic term at the
    # spin: the template's batch (K_D added to its table rows, B^-1 by blocks) against the
    # state space built per f (LU of B), full and reduced complex-coordinate models. The
    # same eigenproblems by two routes, so the same roots to eig's rounding, which is
    # relative to the largest root of each matrix (6.8e6 Hz here, see the stiff roots
    # above): 1e-7 relative bounds the frequencies from 1 Hz up, and Re lambda's rounding
    # (~1e-8 rad/s absolute) moves a log decrement -2 pi Re/omega by ~1e-8 at 1 Hz: 1e-6
    # relative or 1e-7 absolute
    from optirotor.methods.isotropic import plane_of
    from optirotor.methods.reduction import PlaneReducedModel, StateTemplate
    from optirotor.methods.statespace import StateSpace
    from optirotor.methods.tabulated import ModesWithOwnKD, templated_roots, whirling_roots

    plane = plane_of(literature)
    frequencies = np.array([1.0, 150.0, 327.0, 333.6, 391.0, 580.0])
    full = StateTemplate(plane.M, plane.K, plane.C, plane.G,
                          list(plane.kd.rows))
    reduced = PlaneReducedModel(literature, plane, (0.0, 600.0), 2400.0)
    for spin in (0.0, 200.0, 450.0):
        for template, tables, M, K0, C0, G in (
                (full, plane.kd, plane.M, plane.K, plane.C, plane.G),
                (reduced.template, reduced.kd, reduced.M, reduced.K, reduced.C,
                 reduced.G)):
            batch = templated_roots(template, tables, frequencies, spin)
            assert sorted(batch) == frequencies.tolist()
            for f in frequencies:
                K, C = tables.add(K0, C0, f, checked=False)
                damped, log_dec, _ = whirling_roots(StateSpace.of_matrices(M, K, C, G), spin)
                keep = damped >= 1.0
                assert len(batch[f][0]) == len(damped)
                np.testing.assert_allclose(batch[f][0][keep], damped[keep], rtol=1e-7)
                np.testing.assert_allclose(batch[f][1][keep], log_dec[keep], rtol=1e-6,
                                           atol=1e-7)
    # and the full scanner takes that route (damped): its roots at f are the batch's. The
    # scanner calls templated_roots on a StateTemplate built from the same plane matrices
    # and rows: same function, same inputs, same process: identical by construction
    scanner = ModesWithOwnKD(literature, 200.0, True)
    assert scanner.template is not None
    np.testing.assert_array_equal(scanner(333.6)[0], templated_roots(
        full, plane.kd, np.array([333.6]), 200.0)[333.6][0])


def test_an_x_y_pair_at_rest_lists_both_members(literature):
    # at rest an isotropic rotor's roots are x/y pairs, each found twice by the own-K_D
    # scan; the two listings are the pair's two members (one backward, one forward whirl
    # combination of the double root), not one member twice
    from optirotor.methods.tabulated import modes_own_kd

    rest, _ = modes_own_kd(literature, 0.0, 10, damped=False)
    assert len(rest.whirl) == 8
    for k in range(0, 8, 2):
        assert rest.natural_hz[k] == pytest.approx(rest.natural_hz[k + 1], rel=1e-8)
        assert sorted(rest.whirl[k:k + 2]) == ["backward", "forward"]


@pytest.mark.parametrize("name", ["aero_hp_rotor_design", "jeffcott_design"])
def test_the_nlp_criticals_in_complex_coordinates_are_the_two_plane_pencils(name,
                                                                            monkeypatch):
    # the optimiser's undamped forward criticals and d W / d v: the real pencil
    # (k - mu (m - g)) of half the size against the two-plane Hermitian pencil
    # (K - mu (M - iG)) with its forward filter, at the file's design and at two random
    # ones. The same roots to the eigen-solvers' rounding: a backward-stable solve gives
    # each mu = W^2 to ~n eps mu_max, so W to n eps (W_max / W)^2 / 2 relative (measured
    # 3e-11 below 10 kHz, far inside that bound; a wrong or lost root is off by percent);
    # the derivatives to 1e-9 of the largest (measured 3e-12)
    from optirotor.optimize import sensitivity
    from optirotor.optimize.statement import start_point, transcribe

    statement = transcribe(optirotor.load_problem(ROOT / "problems" / f"{name}.toml"))
    rng = np.random.default_rng(3)
    points = [start_point(statement)] + [rng.uniform(0.1, 0.9, len(statement.targets))
                                         for _ in range(2)]
    values = [statement.values(z) for z in points]
    M, K, _, G = statement.model.matrices(values[0])
    assert sensitivity.plane_roots(statement.model, M, K, G) is not None
    ours = [sensitivity.forward_criticals(statement.model, v) for v in values]
    monkeypatch.setattr(sensitivity, "plane_roots", lambda *args: None)
    for v, (speeds, slopes) in zip(values, ours, strict=True):
        expected, expected_slopes = sensitivity.forward_criticals(statement.model, v)
        low = expected < 1e4
        assert len(speeds) == len(expected) and low.sum() >= 2
        rounding = M.shape[0] * np.finfo(float).eps * (expected.max() / expected[low]) ** 2
        assert np.all(np.abs(speeds[low] - expected[low]) <= rounding * expected[low] / 2)
        np.testing.assert_allclose(slopes[low], expected_slopes[low], rtol=0,
                                   atol=1e-9 * np.abs(expected_slopes[low]).max())


def test_an_anisotropic_design_keeps_the_two_plane_pencil():
    # a design whose matrices differ between x and y (here one node 1 % stiffer in x) has
    # no complex coordinates: the two-plane pencil and its forward filter solve it
    from optirotor.optimize import sensitivity
    from optirotor.optimize.statement import start_point, transcribe

    statement = transcribe(optirotor.load_problem(ROOT / "problems" / "jeffcott_design.toml"))
    values = statement.values(start_point(statement))
    M, K, _, G = statement.model.matrices(values)
    K = K.copy()
    K[0, 0] *= 1.01
    assert sensitivity.plane_roots(statement.model, M, K, G) is None


@pytest.mark.parametrize("name", ["two_disk_rotor", "jeffcott_support_mass", "aero_hp_rotor"])
def test_the_unbalance_sweep_in_complex_coordinates_is_the_two_plane_one(name, monkeypatch):
    # every unbalance force whirls forward, so the response is v e^{iWt} in complex
    # coordinates: one solve of half the size per speed (with K_D per speed on the table
    # dofs of aero_hp_rotor) against the two-plane solve. The same linear systems, so the
    # same response to their conditioning: measured 1e-10 of the largest displacement at
    # each speed and 3e-9 of the largest bearing force (next to the literature rotor's
    # support resonances); 1e-8 and 1e-7
    from optirotor.methods.scan import speed_grid
    from optirotor.methods.unbalance import unbalance_sweep

    problem = optirotor.load_problem(ROOT / "problems" / f"{name}.toml")
    model = optirotor.assemble(problem)
    grid = speed_grid(problem.analysis.speed_range_hz, problem.analysis.speed_step_hz)[1:]
    ours = unbalance_sweep(model, grid)
    _two_plane(monkeypatch)
    theirs = unbalance_sweep(model, grid)
    scale = np.abs(theirs.displacement).max(axis=1, keepdims=True)
    assert np.all(np.abs(ours.displacement - theirs.displacement) <= 1e-8 * scale)
    for bearing, force in theirs.bearing_force.items():
        np.testing.assert_allclose(ours.bearing_force[bearing], force, rtol=0,
                                   atol=1e-7 * np.abs(force).max())


def test_the_nlp_force_responses_in_complex_coordinates_are_the_two_plane_ones(monkeypatch):
    # the force rows' unbalance response and its exact derivative in the design variables
    # (every variable of the literature design sets x and y alike): the half-size solve
    # against the two-plane one. The same linear systems: measured 9e-12 (response) and
    # 6e-11 (derivatives) of the largest; 1e-9
    from optirotor.optimize import forces
    from optirotor.optimize.statement import start_point, transcribe

    statement = transcribe(optirotor.load_problem(ROOT / "problems" /
                                                  "aero_hp_rotor_design.toml"))
    values = statement.values(start_point(statement))
    omega = 2 * np.pi * np.linspace(250.0, 350.0, 21)
    rotor = statement.model.rotor_model(values)
    assert forces.isotropic_plane(rotor, *statement.model.derivatives(values)) is not None
    u, du = forces.responses(statement.model, values, omega)
    monkeypatch.setattr(forces, "isotropic_plane", lambda *args: None)
    u_two, du_two = forces.responses(statement.model, values, omega)
    np.testing.assert_allclose(u, u_two, rtol=0, atol=1e-9 * np.abs(u_two).max())
    np.testing.assert_allclose(du, du_two, rtol=0, atol=1e-9 * np.abs(du_two).max())
