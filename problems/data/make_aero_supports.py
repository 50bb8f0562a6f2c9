"""Generate the synthetic support tables of problems/aero_hp_rotor.toml.

    python problems/data/make_aero_supports.py

The measured curves of the literature case are not available, so each support is built as a
small physical structure and its driving-point dynamic stiffness K_D = 1/receptance at the
bearing is tabulated. Each support is a 2-dof lumped model: a light bearing housing (2 kg) on
a stiff direct path to ground, and a casing mass tied to the housing and to ground by springs
of `coupling` x the static stiffness (weak participation: K_D stays near static until close
to the casing resonance). Damping is modal, ratio 0.01 in both modes. The static stiffness
K_D(0) is exactly 1.04e8 N/m (S1) and 6.2e7 N/m (S2); the casing resonances sit at 335 Hz and
395 Hz. S1 is written as dynamic stiffness; S2 as accelerance A/F from 5 Hz, as a hammer test
would give it (the problem joins it to the static stiffness below 20 Hz).

The two modes of each structure, as seen at the bearing (modal mass 1/phi_0^2, share of the
static flexibility): a casing mode inside the 0-600 Hz table, 326.2 Hz (443 kg, 6 %) for S1
and 389.0 Hz (281 kg, 4 %) for S2, where K_D dips (335 and 395 Hz are the casing's
frequencies with the housing held, where K_D peaks); and the housing mode above the table,
1178.5 Hz (2.01 kg, 94 %) and 899.8 Hz (2.01 kg, 96 %). A modal fit therefore needs one mode
in the table plus a residual mode above it (optirotor.supports.realisation).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from optirotor.supports.measurement import from_structure, modal_damping_matrix

HERE = Path(__file__).resolve().parent
FREQUENCY_HZ = np.arange(0.0, 601.0, 1.0)
SUPPORTS = {  # name: (static stiffness N/m, casing resonance Hz, coupling, quantity, first Hz)
    "S1": (1.04e8, 335.0, 0.10, "dynamic_stiffness", 0.0),
    "S2": (6.2e7, 395.0, 0.05, "accelerance", 5.0),
}
HOUSING_MASS = 2.0
DAMPING_RATIO = 0.01


def support_matrices(static: float, resonance_hz: float, coupling: float):
    """M, K, C of housing (dof 0) and casing (dof 1) with K_D(0) = static exactly."""
    k_link = coupling * static  # housing-casing and casing-ground springs
    k_direct = static - k_link / 2.0  # the two link springs in series add k_link / 2
    casing = 2.0 * k_link / (2.0 * math.pi * resonance_hz) ** 2
    M = np.diag([HOUSING_MASS, casing])
    K = np.array([[k_direct + k_link, -k_link], [-k_link, 2.0 * k_link]])
    return M, K, modal_damping_matrix(M, K, DAMPING_RATIO)


def dynamic_stiffness(M, K, C, frequency_hz: np.ndarray) -> np.ndarray:
    """1 / receptance at the housing (dof 0)."""
    return from_structure(M, K, C, 0, frequency_hz)


def main() -> None:
    for name, (static, resonance, coupling, quantity, first) in SUPPORTS.items():
        f = FREQUENCY_HZ[FREQUENCY_HZ >= first]
        kd = dynamic_stiffness(*support_matrices(static, resonance, coupling), f)
        values = kd if quantity == "dynamic_stiffness" else -(2 * math.pi * f) ** 2 / kd
        path = HERE / f"aero_{name}_{quantity}.csv"
        rows = "\n".join(f"{a:.1f},{v.real:.10e},{v.imag:.10e}" for a, v in zip(f, values))
        path.write_text("frequency_hz,real,imag\n" + rows + "\n")
        print(f"{path.name}: {len(f)} rows, K_D(0) = {abs(dynamic_stiffness(*support_matrices(static, resonance, coupling), np.array([0.0]))[0]):.4g} N/m")


if __name__ == "__main__":
    main()
