"""The undamped forward criticals: one solve (methods/critical.py synchronous_roots) behind
the analysis, the critical speed map's seeds and the optimiser's exact derivatives.

Physics: without gyroscopic coupling the x-z and y-z planes of a rotor on bearings with
kxx != kyy are two uncoupled rotors, so its undamped criticals are the union of those of
the isotropic rotor with k = kxx and of the one with k = kyy (each straight-line mode is
half forward, half backward and counts as forward: methods/whirl.py)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT

import optirotor
from optirotor.methods.critical import undamped_critical_speeds
from optirotor.optimize.sensitivity import forward_criticals
from optirotor.optimize.statement import start_point, transcribe

DESIGN = (ROOT / "problems" / "jeffcott_design.toml").read_text()
UNDAMPED = {"c = 100.0\n": "", "c = 50.0\n": ""}
B2 = '[[bearing]]\nname = "B2"\nposition = 1.0\nk = 5.0e6\n'


def design(tmp_path, b2: str, name: str):
    text = DESIGN
    for old, new in UNDAMPED.items():
        text = text.replace(old, new)
    assert B2 in text
    path = tmp_path / f"{name}.toml"
    path.write_text(text.replace(B2, b2))
    return transcribe(optirotor.load_problem(path))


TOP_HZ = 1000.0
"""The disk and support modes (below 40 Hz); the near-massless shaft's own modes lie above
5e5 Hz, where the planes' roots coincide to their rounding."""


def isotropic_criticals(tmp_path, k: float, values: np.ndarray) -> np.ndarray:
    statement = design(tmp_path, B2.replace("k = 5.0e6", f"k = {k!r}"), f"k{k:.0f}")
    return below(forward_criticals(statement.model, values)[0])


def below(speeds) -> np.ndarray:
    speeds = np.asarray(speeds)
    return speeds[speeds <= TOP_HZ]


@pytest.mark.parametrize("mass", [8.0, 20.0])
def test_anisotropic_criticals_are_the_two_planes_criticals(tmp_path, mass):
    # the union to 1e-9 relative: the same QZ solve on matrices that differ by rounding,
    # roots separated by > 1 % (condition ~1e2, eps ~1e-16), well inside 1e-9
    kxx, kyy = 5.0e6, 2.0e6
    statement = design(tmp_path, B2.replace("k = 5.0e6", f"kxx = {kxx!r}\nkyy = {kyy!r}"),
                       "aniso")
    values = np.array([mass])
    expected = np.sort(np.concatenate([isotropic_criticals(tmp_path, kxx, values),
                                       isotropic_criticals(tmp_path, kyy, values)]))
    speeds, slopes = forward_criticals(statement.model, values)
    speeds, slopes = speeds[:len(below(speeds))], slopes[:len(below(speeds))]
    assert len(speeds) == len(expected) == 4
    np.testing.assert_allclose(speeds, expected, rtol=1e-9)
    # the analysis' undamped criticals are the same solve on the assembled model
    analysis = undamped_critical_speeds(statement.model.rotor_model(values), TOP_HZ)
    np.testing.assert_allclose(analysis, expected, rtol=1e-9)
    # and each slope is its plane's: central differences of the roots (h = 1e-4 relative:
    # truncation ~h^2, rounding ~1e-12 / h, both below 1e-6)
    h = 1e-4 * mass
    fd = (forward_criticals(statement.model, values + h)[0][:4]
          - forward_criticals(statement.model, values - h)[0][:4]) / (2 * h)
    np.testing.assert_allclose(slopes[:, 0], fd, rtol=1e-6, atol=1e-9 * np.abs(fd).max())


def test_optimiser_and_analysis_undamped_criticals_are_one_solve(tmp_path):
    # an isotropic design: the optimiser's roots (complex coordinates, with vectors for the
    # derivatives) and the analysis' (the same pencil, eigenvalues alone) agree to the QZ
    # rounding of well-separated roots
    statement = design(tmp_path, B2, "iso")
    values = start_point(statement)
    speeds = below(forward_criticals(statement.model, values)[0])
    analysis = undamped_critical_speeds(statement.model.rotor_model(values), TOP_HZ)
    assert len(speeds) == 2
    np.testing.assert_allclose(speeds, analysis, rtol=1e-12)
