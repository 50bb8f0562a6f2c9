"""Support dynamic stiffness from measurements and structures, and its modal realisation.

Every tolerance is stated next to its assertion with the reason for its size.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from optirotor.spec.errors import ProblemError
from optirotor.supports.measurement import (
    QUANTITIES,
    accelerance_to_dynamic_stiffness,
    dynamic_stiffness_from,
    dynamic_stiffness_to,
    from_hammer_test,
    from_structure,
    mobility_to_dynamic_stiffness,
    modal_damping_matrix,
    receptance_to_dynamic_stiffness,
)
from optirotor.supports.realisation import ModalFit, RelativeError, fit_modal, realise

TWO_PI = 2.0 * math.pi
ROUNDING = 1e-13  # a few complex multiplications and divisions: a few ulp, with margin


def chain_dynamic_stiffness(w, m1, k1, c1, m2, k2, c2, dof=0):
    """Closed form K_D of ground -(k1, c1)- m1 -(k2, c2)- m2 at m1 (dof 0) or m2 (dof 1)."""
    z1, z2 = k1 + 1j * w * c1, k2 + 1j * w * c2
    if dof == 0:
        return z1 - m1 * w**2 + z2 * (-m2 * w**2) / (z2 - m2 * w**2)
    return -m2 * w**2 + z2 * (z1 - m1 * w**2) / (z1 + z2 - m1 * w**2)


# ---------------------------------------------------------------- conversions

def test_every_quantity_round_trips_through_dynamic_stiffness():
    f = np.array([0.5, 10.0, 123.0, 4000.0])
    k = np.array([3e6 + 2e4j, -1e5 + 7e3j, 2e7 - 1e6j, -5e8 + 1e6j])
    for quantity in QUANTITIES:
        values = dynamic_stiffness_to(quantity, f, k)
        back = dynamic_stiffness_from(quantity, f, values)
        np.testing.assert_allclose(back, k, rtol=ROUNDING)  # two roundings per value


def test_conversions_give_the_elementary_impedances():
    f = np.array([2.0, 50.0])
    w = TWO_PI * f
    k, c, m = 4e6, 300.0, 12.0
    # a spring has receptance 1/k, a damper mobility 1/c, a free mass accelerance 1/m
    np.testing.assert_allclose(receptance_to_dynamic_stiffness(np.full(2, 1 / k)), k,
                               rtol=ROUNDING)
    np.testing.assert_allclose(mobility_to_dynamic_stiffness(f, np.full(2, 1 / c)),
                               1j * w * c, rtol=ROUNDING)
    np.testing.assert_allclose(accelerance_to_dynamic_stiffness(f, np.full(2, 1 / m)),
                               -m * w**2, rtol=ROUNDING)


def test_mobility_and_accelerance_say_nothing_at_zero_hz():
    for quantity in ("mobility", "accelerance"):
        k = dynamic_stiffness_from(quantity, [0.0, 1.0], [1e-3, 1e-3])
        assert np.isnan(k[0]) and np.isfinite(k[1])


def test_bad_conversion_inputs_are_refused_with_the_valid_choices():
    with pytest.raises(ProblemError, match="valid: dynamic_stiffness, receptance, "
                                           "accelerance, mobility"):
        dynamic_stiffness_from("inertance", [1.0], [1.0])
    with pytest.raises(ProblemError, match="shape"):
        dynamic_stiffness_from("receptance", [1.0, 2.0], [1.0])
    with pytest.raises(ProblemError, match=">= 0 Hz"):
        dynamic_stiffness_from("receptance", [-1.0], [1.0])
    with pytest.raises(ProblemError, match="finite"):
        dynamic_stiffness_from("accelerance", [1.0], [np.nan])
    with pytest.raises(ProblemError, match="non-zero"):
        dynamic_stiffness_from("receptance", [1.0], [0.0])


# ---------------------------------------------------------------- structures

def test_single_mass_spring_damper_is_k_minus_m_w2_plus_i_w_c():
    m, k, c = 3.0, 2e6, 150.0
    f = np.linspace(0.0, 500.0, 11)
    w = TWO_PI * f
    kd = from_structure([[m]], [[k]], [[c]], 0, f)
    # one dof: no condensation, the same three terms as the closed form, possibly summed in
    # another order: each rounding is an eps of a partial sum, so the two differ by a few
    # eps of |k| + m w^2 + w c (not of |K_D|, which cancels near the 130 Hz resonance);
    # 4 eps of it. A wrong term (w instead of w^2, c without w) is O(1) of it.
    eps = np.finfo(float).eps
    assert np.all(np.abs(kd - (k - m * w**2 + 1j * w * c)) <= 4 * eps * (k + m * w**2 + w * c))
    kd = from_structure([[m]], [[k]], None, 0, f, loss_factor=0.04)
    assert np.all(np.abs(kd - (k * (1 + 0.04j) - m * w**2)) <= 4 * eps * (1.04 * k + m * w**2))
    kd = from_structure([[m]], [[k]], None, 0, f, modal_damping=0.02)
    # modal damping of one mode is the viscous c = 2 zeta sqrt(k m)
    np.testing.assert_allclose(kd, k - m * w**2 + 2j * w * 0.02 * math.sqrt(k * m),
                               rtol=ROUNDING)


def test_two_dof_chain_matches_the_closed_form_at_both_dofs():
    m1, k1, c1, m2, k2, c2 = 10.0, 4e6, 300.0, 2.0, 1e6, 30.0
    M = np.diag([m1, m2])
    K = np.array([[k1 + k2, -k2], [-k2, k2]])
    C = np.array([[c1 + c2, -c2], [-c2, c2]])
    f = np.linspace(0.0, 400.0, 401)
    w = TWO_PI * f
    for dof in (0, 1):
        expected = chain_dynamic_stiffness(w, m1, k1, c1, m2, k2, c2, dof)
        # K_D passes through 0-ish near the resonances, so compare on the K_D scale k1
        np.testing.assert_allclose(from_structure(M, K, C, dof, f), expected,
                                   rtol=ROUNDING, atol=ROUNDING * k1)


def test_modal_damping_gives_every_mode_its_ratio():
    M = np.diag([10.0, 2.0])
    K = np.array([[5e6, -1e6], [-1e6, 1e6]])
    zeta = np.array([0.01, 0.05])
    f = np.linspace(1.0, 300.0, 300)
    w = TWO_PI * f
    values, phi = np.linalg.eigh(np.diag(M.diagonal() ** -0.5) @ K @ np.diag(M.diagonal() ** -0.5))
    phi0 = phi[0] / math.sqrt(M[0, 0])                      # mass-normalised, at dof 0
    wr = np.sqrt(values)
    receptance = np.sum(phi0**2 / (wr**2 - w[:, None] ** 2 + 2j * zeta * wr * w[:, None]), axis=1)
    kd = from_structure(M, K, None, 0, f, modal_damping=zeta)
    # the modal sum is the same receptance by another route: the 2 x 2 eigensolve gives each
    # w_r^2 to eps x lambda_max / lambda_min (~2.6), which the resonance amplifies by
    # 1 / (2 zeta) = 50 and the cancellation of the two modes near the antiresonance by at
    # most as much again: ~1e-12. 1e-10 is above that; a wrong zeta or mode scaling is
    # off by percents at the peaks
    np.testing.assert_allclose(kd, 1 / receptance, rtol=1e-10)


def test_bad_structures_are_refused():
    with pytest.raises(ProblemError, match="square"):
        from_structure(np.eye(2), np.ones((2, 3)), None, 0, [1.0])
    with pytest.raises(ProblemError, match="one shape"):
        from_structure(np.eye(2), np.eye(3), None, 0, [1.0])
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        from_structure(np.eye(2), np.eye(2), None, 2, [1.0])
    with pytest.raises(ProblemError, match="positive definite M"):
        from_structure(np.diag([1.0, 0.0]), np.eye(2), None, 0, [1.0], modal_damping=0.01)


# ---------------------------------------------------------------- hammer test

SUPPORT = dict(m1=10.0, k1=4e6, c1=300.0, m2=2.0, k2=1e6, c2=30.0)
"""Bearing mass m1 on k1 with an absorber m2 on k2: resonances 83.7 and 135.4 Hz, and a
driving-point antiresonance at sqrt(k2/m2)/2pi = 112.5 Hz."""
FS, SAMPLES, HITS = 4096.0, 8192, 10   # 2 s records: the slowest mode decays by e^-20
PULSE_S = 1e-3                         # half-sine hammer pulse: no force at 1.5/PULSE = 1500 Hz


def support_accelerance(f):
    w = TWO_PI * np.asarray(f)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(w == 0, 0.0, -w**2 / chain_dynamic_stiffness(w, **SUPPORT))


def hammer_records(noise_fraction=0.0, seed=0):
    """Ten hits of different strength and trigger delay; the acceleration is the exact
    linear convolution (frequency-domain filtering on a zero-padded 2n grid, which holds
    the whole decay) truncated to the record, plus white noise of noise_fraction x peak."""
    rng = np.random.default_rng(seed)
    t = np.arange(SAMPLES) / FS
    force = np.zeros((HITS, SAMPLES))
    for hit in range(HITS):
        start = (20 + rng.integers(0, 10)) / FS
        on = (t >= start) & (t <= start + PULSE_S)
        force[hit, on] = rng.uniform(500.0, 1000.0) * np.sin(math.pi * (t[on] - start) / PULSE_S)
    grid = np.fft.rfftfreq(2 * SAMPLES, 1 / FS)
    response = np.fft.irfft(support_accelerance(grid) * np.fft.rfft(force, 2 * SAMPLES),
                            2 * SAMPLES)[:, :SAMPLES]
    noise = noise_fraction * np.abs(response).max() * rng.standard_normal(response.shape)
    return force, response + noise


def near(frequency_hz, centre, half_width):
    return np.abs(frequency_hz - centre) <= half_width


def test_noise_free_hammer_test_recovers_the_accelerance():
    result = from_hammer_test(*hammer_records(), FS)
    truth = support_accelerance(result.frequency_hz)
    assert result.averages == HITS
    assert np.isnan(result.dynamic_stiffness[0])
    # in the hammer's band (below 1 kHz the half-sine force spectrum is within 10 dB of its
    # peak) only what the truncated record drops is missing: the tail after 2 s is 1.5e-8
    # of the peak response (e^-20 decay), error relative to the peak accelerance measured
    # 2e-7; towards the force zero at 1500 Hz and Nyquist that is divided by a vanishing
    # force spectrum, so those lines are left out
    band = result.frequency_hz < 1000.0
    error = np.abs(result.accelerance - truth)[band] / np.abs(truth).max()
    assert error.max() < 1e-6
    # one linear system, no noise: gamma^2 = 1 up to the same tail (measured 1 - 4e-8 from
    # 10 Hz; below, the accelerance ~ w^2 / k is so small that the tail matters)
    assert result.coherence[band & (result.frequency_hz > 10.0)].min() > 1 - 1e-6


def test_noisy_hammer_test_recovers_the_accelerance_where_coherent():
    result = from_hammer_test(*hammer_records(noise_fraction=2e-3), FS)
    f, coherence = result.frequency_hz, result.coherence
    truth = support_accelerance(f)
    with np.errstate(divide="ignore", invalid="ignore"):
        error = np.abs(result.accelerance - truth) / np.abs(truth)
        sigma = np.sqrt((1 - coherence) / (2 * HITS * coherence))
    coherent = (coherence > 0.95) & (f > 0)
    assert coherent.sum() > 1500                 # most of the 0-2 kHz band is usable
    # Bendat & Piersol: the H1 error has std sigma = sqrt((1 - g2) / (2 n g2)) per component,
    # 0.051 at g2 = 0.95 with n = 10; the rms of error/sigma is then sqrt(2) (Rayleigh),
    # measured 1.58-1.65 over five seeds (the coherence estimate from 10 averages is biased
    # high, so sigma is underestimated): 2.5 catches a biased estimator
    assert np.sqrt(np.mean((error[coherent] / sigma[coherent]) ** 2)) < 2.5
    # no coherent line may be off by more than 7 sigma at the threshold (7 x 0.051 = 0.36;
    # the worst of ~2000 lines was 0.17-0.25 over five seeds)
    assert error[coherent].max() < 0.36
    for resonance_hz in (83.67, 135.39):
        line = near(f, resonance_hz, 0.3)
        # at resonance the response towers over the noise: g2 > 0.999 and the error is a
        # few sigma = sqrt(1e-3 / 20) = 0.007 at most
        assert coherence[line].min() > 0.999
        assert error[line].max() < 0.02
    # the response vanishes into the noise at the antiresonance and where the hammer puts
    # no force (1500 Hz): the coherence says so
    assert coherence[near(f, 112.54, 1.0)].min() < 0.8
    assert coherence[near(f, 1500.0, 1.0)].min() < 0.5
    # and near 0 Hz, where an accelerometer sees nothing of the static deflection
    # (|A/F| ~ w^2 / k_static): below 5 Hz the test carries no information
    assert coherence[f < 5.0].max() < 0.6


def test_exponential_window_adds_its_decay_rate_to_every_pole():
    result = from_hammer_test(*hammer_records(), FS, window="force-exponential")
    sigma = result.added_decay_rate
    # a log and two divisions, possibly in another order or another libm's log: a few ulp;
    # rel 1e-12 is far above that and far below a window of another length (1 / 8191)
    assert sigma == pytest.approx(-math.log(0.01) / ((SAMPLES - 1) / FS), rel=1e-12)
    s = TWO_PI * 1j * result.frequency_hz + sigma
    # windowing both channels by exp(-sigma t) turns H(i w) into H(i w + sigma)
    m1, k1, c1, m2, k2, c2 = SUPPORT.values()
    z2 = k2 + s * c2
    shifted = s**2 / (k1 + s * c1 + m1 * s**2 + z2 * m2 * s**2 / (z2 + m2 * s**2))
    # the simulated discrete system matches the continuous one off the unit circle only up
    # to the aliasing of its non-band-limited accelerance: measured 3e-4 of the peak
    error = np.abs(result.accelerance - shifted) / np.abs(shifted).max()
    assert error[:-1].max() < 1e-3
    unwindowed = support_accelerance(result.frequency_hz)
    assert (np.abs(result.accelerance - unwindowed) / np.abs(unwindowed).max()).max() > 0.1


def test_segmented_records_average_more_spectra():
    force, acceleration = hammer_records()
    result = from_hammer_test(force, acceleration, FS, segment_length=1024, window="hann")
    assert result.averages == HITS * 15          # (8192 - 1024) / 512 + 1 segments per hit
    assert len(result.frequency_hz) == 513


def test_bad_hammer_data_is_refused():
    force = np.zeros((2, 16))
    force[:, 0] = 1.0
    with pytest.raises(ProblemError, match="differs from the force"):
        from_hammer_test(force, force[:, :8], 100.0)
    with pytest.raises(ProblemError, match="at least 2"):
        from_hammer_test(force[:, :1], force[:, :1], 100.0)
    with pytest.raises(ProblemError, match="> 0 Hz"):
        from_hammer_test(force, force, 0.0)
    bad = force.copy()
    bad[1, 3] = np.inf
    with pytest.raises(ProblemError, match="hit 1, sample 3"):
        from_hammer_test(force, bad, 100.0)
    with pytest.raises(ProblemError, match="all-zero force"):
        from_hammer_test(np.zeros((1, 16)), force[:1], 100.0)
    with pytest.raises(ValueError, match="valid: rectangular, hann, force-exponential"):
        from_hammer_test(force, force, 100.0, window="flattop")


# ---------------------------------------------------------------- modal fit, realisation

MODES_HZ = np.array([80.0, 210.0, 430.0])
MODAL_MASS = np.array([20.0, 35.0, 50.0])   # kg, a_r = 1 / m_r
RESIDUAL = 2e-8                             # m/N, ~10 % of the static flexibility
TABLE_HZ = np.linspace(20.0, 600.0, 1200)   # 0.48 Hz lines: 3-8 per half-power band


def three_mode_receptance(f, zeta=0.01):
    w, wr = TWO_PI * np.asarray(f)[:, None], TWO_PI * MODES_HZ
    return np.sum(1 / MODAL_MASS / (wr**2 - w**2 + 2j * zeta * wr * w), axis=1) + RESIDUAL


def test_fit_modal_reproduces_an_exact_three_mode_table():
    fit = fit_modal(TABLE_HZ, 1 / three_mode_receptance(TABLE_HZ), modes=3)
    # the model family contains the table: a zero-residual least-squares problem, on which
    # the Gauss-Newton steps converge quadratically, stopped by xtol = ftol = 1e-12 (the last
    # step below 1e-12 of the parameters): the parameters come back to ~1e-12 plus the
    # rounding floor eps x cond(J) (measured 2e-15 in all). 1e-9 for the misfit and the
    # natural frequencies leaves cond(J) up to ~1e6; damping and modal mass are read from a
    # peak's width and height, 1 / zeta = 100 times less well conditioned: 1e-7; the
    # residual, 10 % of the static flexibility beside three modes, ten times less: 1e-6.
    # A fit that missed a mode or a peak is off by percents.
    assert fit.relative_error.max < 1e-9
    np.testing.assert_allclose(fit.natural_hz, MODES_HZ, rtol=1e-9)
    np.testing.assert_allclose(fit.damping_ratio, 0.01, rtol=1e-7)
    np.testing.assert_allclose(fit.modal_mass, MODAL_MASS, rtol=1e-7)
    assert fit.residual_flexibility == pytest.approx(RESIDUAL, rel=1e-6)


# a bearing housing (dof 0, 2.5 kg) on its stiff direct path to ground, a casing and a frame
# behind it, modal damping, and a massless compliance in series (5 % of the static
# flexibility): two weakly participating modes inside a 20-600 Hz table (194.7, 344.0 Hz) and
# the housing mode above it (1351 Hz, 92 % of the static flexibility)
HOUSING_MASS = 2.5
HOUSED_M = np.diag([HOUSING_MASS, 40.0, 25.0])
HOUSED_K = np.array([[1.8e8, -2.0e7, 0.0], [-2.0e7, 6.5e7, -1.5e7], [0.0, -1.5e7, 1.15e8]])
HOUSED_ZETA = [0.01, 0.02, 0.015]
HOUSED_HZ = np.linspace(20.0, 600.0, 1161)


def housed_receptance(f):
    """Receptance of the housed support at its bearing: structure plus series compliance."""
    C = modal_damping_matrix(HOUSED_M, HOUSED_K, HOUSED_ZETA)
    structure = 1 / from_structure(HOUSED_M, HOUSED_K, C, 0, np.r_[0.0, f])
    return structure[1:] + 0.05 / 0.95 * structure[0].real


def test_fit_modal_recovers_the_mass_and_flexibility_above_the_table():
    from scipy.linalg import eigh

    eigenvalues, phi = eigh(HOUSED_K, HOUSED_M)
    natural_hz, residue = np.sqrt(eigenvalues) / TWO_PI, phi[0] ** 2
    compliance = 0.05 / 0.95 * np.sum(residue / eigenvalues)
    fit = fit_modal(HOUSED_HZ, 1 / housed_receptance(HOUSED_HZ), modes=2)
    # the table is in the model family (two modes in it, one above, R): the fit lands on it
    # to rounding, measured 1.5e-14; 1e-9 as for the three-mode table above
    assert fit.relative_error.max < 1e-9
    # every parameter comes back, the residual mode's too although the table sees it only
    # through its curvature ((600/1351)^2 = 20 % at the top): measured <= 1e-14 (R 4e-14);
    # 1e-7 (1e-6 for R, as for the three-mode table) leaves room for other BLAS/LAPACK
    # builds and optimiser paths, and is still 5 orders below the misfit of a wrong residual
    np.testing.assert_allclose(fit.natural_hz, natural_hz[:2], rtol=1e-7)
    np.testing.assert_allclose(fit.damping_ratio, HOUSED_ZETA[:2], rtol=1e-7)
    np.testing.assert_allclose(fit.residue, residue[:2], rtol=1e-7)
    above = fit.residual_mode
    assert above.natural_hz == pytest.approx(natural_hz[2], rel=1e-7)
    assert above.damping_ratio == pytest.approx(HOUSED_ZETA[2], rel=1e-7)
    assert above.residue == pytest.approx(residue[2], rel=1e-7)
    assert fit.residual_flexibility == pytest.approx(compliance, rel=1e-6)
    # realised: the compliance is the massless bearing dof, and the chain's first mass is
    # 1 / sum of all residues = the housing mass (M diagonal: sum phi_0r^2 = 1 / M_00)
    support = realise(fit)
    assert support.massless_dofs == (0,)
    assert support.mass[1, 1] == pytest.approx(HOUSING_MASS, rel=1e-7)
    # so the realisation is the support also outside the table, up through the housing mode
    # (rounding of two different routes, measured 2.5e-13)
    f = np.linspace(0.0, 2000.0, 2001)
    np.testing.assert_allclose(support.dynamic_stiffness(f), 1 / housed_receptance(f),
                               rtol=1e-9)
    # the classical residual (constant flexibility) cannot follow the housing mode: measured
    # 7 % misfit, and the 344 Hz mode is lost (residue 0)
    assert fit_modal(HOUSED_HZ, 1 / housed_receptance(HOUSED_HZ), modes=2,
                     residual_mode=False).relative_error.max > 0.05


def test_fit_modal_on_a_noisy_table_and_a_known_static_stiffness():
    rng = np.random.default_rng(0)
    noise = (rng.standard_normal(TABLE_HZ.size) + 1j * rng.standard_normal(TABLE_HZ.size))
    table = three_mode_receptance(TABLE_HZ) * (1 + 0.01 * noise / math.sqrt(2))  # 1 % noise
    static = 1 / three_mode_receptance([0.0])[0].real
    fit = fit_modal(TABLE_HZ, 1 / table, modes=3, static_stiffness=static)
    # the misfit is the noise: rms |noise| = 1 % of |H| <= 1 % of max|H|
    assert fit.relative_error.rms < 0.01
    # a peak is located to ~ noise x half-power bandwidth / sqrt(lines in it) ~ 1e-4 f_r
    # (measured <= 7e-5 over three seeds), damping to ~ noise / sqrt(lines) ~ 1 %
    np.testing.assert_allclose(fit.natural_hz, MODES_HZ, rtol=5e-4)
    np.testing.assert_allclose(fit.damping_ratio, 0.01, rtol=0.05)
    # the static equation weighs 1e4 tables: it is met to ~1e-4 x the table's misfit
    assert fit.static_stiffness == pytest.approx(static, rel=1e-5)


def test_fit_modal_refuses_what_it_cannot_fit():
    table = 1 / three_mode_receptance(TABLE_HZ)
    with pytest.raises(ProblemError, match="3 resonance peak"):
        fit_modal(TABLE_HZ, table, modes=4)
    with pytest.raises(ProblemError, match="finite and non-zero"):
        fit_modal(np.r_[0.0, TABLE_HZ], np.r_[np.nan, table], modes=3)
    with pytest.raises(ValueError, match="integer >= 1"):
        fit_modal(TABLE_HZ, table, modes=0)


def test_realise_reproduces_the_fit_with_a_physical_chain():
    fit = fit_modal(TABLE_HZ, 1 / three_mode_receptance(TABLE_HZ), modes=3)
    support = realise(fit)
    M, K, C = support.mass, support.stiffness, support.damping
    assert M.shape == (4, 4) and support.massless_dofs == (0,)
    # an ordinary structure: diagonal M >= 0, K a chain of positive springs (negative
    # neighbour couplings, positive springs to ground = row sums), C symmetric PSD;
    # tolerances are rounding relative to the largest entry; the zero pattern (diagonal M,
    # tridiagonal K, massless dof 0) is exact: realise writes only those entries
    assert np.all(M == np.diag(np.diag(M))) and np.all(np.diag(M)[1:] > 0) and M[0, 0] == 0
    np.testing.assert_array_equal(K, np.triu(np.tril(K, 1), -1))
    assert np.all(np.diag(K, 1) < 0) and np.all(K.sum(axis=1) > -1e-12 * np.abs(K).max())
    np.testing.assert_allclose(K, K.T, rtol=0, atol=1e-14 * np.abs(K).max())
    np.testing.assert_allclose(C, C.T, rtol=0, atol=1e-14 * np.abs(C).max())
    assert np.linalg.eigvalsh(K).min() > 0
    assert np.linalg.eigvalsh(C).min() > -1e-12 * np.abs(C).max()
    # the driving-point mass is 1 / sum a_r: the modes' combined high-frequency mass
    assert M[1, 1] == pytest.approx(1 / np.sum(1 / MODAL_MASS), rel=1e-7)
    f = np.linspace(0.0, 1000.0, 2001)
    # same receptance by another route (chain solve against modal sum): rounding of the
    # realisation and of the chain's solve, eps x the chain's spectral width
    # (w_max/w_min)^2 ~ 30, amplified at the resonances by 1 / (2 zeta) = 50 and at the
    # antiresonances by the modes' cancellation (as much again): ~1e-11 at worst (measured
    # 7e-14); 1e-10 is above that, a chain with a wrong mass or spring is off by percents
    np.testing.assert_allclose(support.dynamic_stiffness(f), fit.dynamic_stiffness(f),
                               rtol=1e-10)


def test_realise_without_residual_flexibility_has_no_massless_dof():
    fit = ModalFit(np.array([50.0, 120.0]), np.array([0.02, 0.01]), np.array([0.1, 0.05]), 0.0,
                   RelativeError(0.0, 0.0))
    support = realise(fit)
    assert support.mass.shape == (2, 2) and support.massless_dofs == ()
    f = np.linspace(0.0, 300.0, 301)
    np.testing.assert_allclose(support.dynamic_stiffness(f), fit.dynamic_stiffness(f),
                               rtol=1e-10)  # rounding of two routes, derived as above


def test_hammer_test_to_fit_to_structure():
    result = from_hammer_test(*hammer_records(noise_fraction=2e-3), FS)
    f = result.frequency_hz
    keep = (result.coherence > 0.95) & (f > 20.0) & (f < 400.0)
    fit = fit_modal(f[keep], result.dynamic_stiffness[keep], modes=2)
    # light, non-proportional dashpot damping moves the peaks by ~zeta^2: the undamped
    # natural frequencies 83.67 and 135.39 Hz come back within 0.1 % (measured 0.05 %)
    undamped = np.sqrt(np.linalg.eigvals(np.linalg.solve(
        np.diag([10.0, 2.0]), np.array([[5e6, -1e6], [-1e6, 1e6]])))) / TWO_PI
    np.testing.assert_allclose(fit.natural_hz, np.sort(undamped), rtol=1e-3)
    truth = 1 / chain_dynamic_stiffness(TWO_PI * f[keep], **SUPPORT)
    # receptance misfit against the true support, on the peak scale: noise of a few %
    # (sigma <= 0.05) where coherent, averaged down near the peaks; measured 1.1 %
    misfit = np.abs(1 / fit.dynamic_stiffness(f[keep]) - truth) / np.abs(truth).max()
    assert misfit.max() < 0.03
    realised = realise(fit).dynamic_stiffness(f[keep])
    np.testing.assert_allclose(realised, fit.dynamic_stiffness(f[keep]), rtol=1e-8)
