"""The memory an analysis will need, estimated from the problem before any work starts.

The dense routes dominate: every analysis solves the state-space eigenproblem of the whole
model (2n states, n lateral dofs, with eigenvectors, complex) and sweeps the unbalance
response over the speed grid (P points), keeping the complex response of every dof at every
speed. Their peak, in bytes, is

    224 n^2 + 64 P n

* 32 n^2: the assembled M, K, C, G (float64);
* 192 n^2: the state-space solve at one speed (B, A0, A1 and their LU-solved forms, the
  speed's 2n x 2n matrix, LAPACK's copy of it, its real and complex eigenvectors), measured
  with :mod:`tracemalloc` at 404 and 804 dofs (192.4 and 192.1 n^2); the dense sweep's
  batch of dynamic stiffness matrices with numpy's copy in its solve measures the same
  (192.0 n^2), and they are not held at once;
* 64 P n: the sweep's force, response and lifted response arrays (complex, 16 bytes an
  entry each, and one more for the complex coordinates of an isotropic rotor).

A problem whose estimate exceeds the memory the machine has left (``MemAvailable`` of
/proc/meminfo where present, else the physical memory) is refused with a ProblemError that
names the field making it large: the shaft's ``elements`` when the n^2 term dominates, the
``[analysis]`` speed step when the P n term does.
"""

from __future__ import annotations

import math
import os

from optirotor.methods.scan import speed_grid
from optirotor.model.assembly import DofMap
from optirotor.model.mesh import build_mesh
from optirotor.spec.errors import ProblemError
from optirotor.spec.problem import Problem

GIB = 2.0 ** 30
SQUARE_BYTES = 224.0
"""Bytes per n^2 (n lateral dofs) of the dense eigen-solve and the model (module docstring)."""
SWEEP_BYTES = 64.0
"""Bytes per speed point and dof of the unbalance sweep's arrays (module docstring)."""


def lateral_dofs(problem: Problem) -> int:
    """The model's dofs (shaft nodes, massless and realised supports), from its mesh and dof
    map alone: no matrix is built."""
    nodes = len(build_mesh(problem).nodes_z)
    return DofMap(nodes, tuple(s.name for s in problem.supports),
                  tuple(s.sizes for s in problem.supports)).size


def peak_memory_bytes(dofs: int, points: int) -> float:
    """224 n^2 + 64 P n: the dense routes' peak (module docstring).

    Examples
    --------
    >>> round(peak_memory_bytes(4004, 501) / 2**30, 3)  # 1000 elements, 500 steps
    3.464
    """
    return SQUARE_BYTES * dofs ** 2 + SWEEP_BYTES * points * dofs


def machine_memory_bytes() -> float:
    """The memory the machine has left: /proc/meminfo's MemAvailable where present, else
    the physical memory (page size times pages)."""
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))


def check_memory(problem: Problem) -> None:
    """Refuse ``problem`` when the dense routes' estimated peak exceeds the machine's
    memory: a ProblemError naming the file, the table and field that make it large and the
    estimate in GiB, and what would fit.

    Raises
    ------
    ProblemError
        When :func:`peak_memory_bytes` exceeds :func:`machine_memory_bytes`.
    """
    settings = problem.analysis
    points = len(speed_grid(settings.speed_range_hz, settings.speed_step_hz))
    dofs = lateral_dofs(problem)
    need, have = peak_memory_bytes(dofs, points), machine_memory_bytes()
    if need <= have:
        return
    file = str(problem.source) if problem.source is not None else None
    said = (f"{dofs} lateral dofs and {points} speed points need an estimated "
            f"{need / GIB:.3g} GiB (224 n^2 + 64 P n bytes), more than the "
            f"{have / GIB:.3g} GiB this machine has free")
    square = SQUARE_BYTES * dofs ** 2
    if square >= SWEEP_BYTES * points * dofs or square >= have:  # no grid would fit
        elements = sum(s.elements for s in problem.shaft)
        # the largest n that fits with the same grid, and the elements that give it
        fit = (-SWEEP_BYTES * points + math.sqrt((SWEEP_BYTES * points) ** 2
                                                 + 4 * SQUARE_BYTES * have)) / (2 * SQUARE_BYTES)
        most = max(1, int((fit - _dofs_besides_elements(problem, dofs)) / 4))
        segment = max(range(len(problem.shaft)), key=lambda i: problem.shaft[i].elements)
        raise ProblemError(f"{elements} elements in all: {said}; give at most ~{most} "
                           "elements in all", file, f"rotor.shaft[{segment + 1}]", "elements")
    lo, hi = settings.speed_range_hz
    fit = max(2.0, (have - square) / (SWEEP_BYTES * dofs))
    raise ProblemError(f"step {settings.speed_step_hz:g} Hz: {said}; take a step of at least "
                       f"{_rounded_up((hi - lo) / (fit - 1)):.3g} Hz", file, "analysis",
                       "speed_step_hz")


def _dofs_besides_elements(problem: Problem, dofs: int) -> int:
    """The dofs a mesh has besides 4 per element, at most: the supports', the last node's
    and a node at every disk, bearing and unbalance off the element ends (a mesh of
    another element count may put one there)."""
    extra = len(problem.disks) + len(problem.bearings) + len(problem.unbalances)
    supports = dofs - 4 * len(build_mesh(problem).nodes_z)
    return supports + 4 * (1 + extra)


def _rounded_up(value: float) -> float:
    """``value`` rounded up to three significant digits (a step that surely fits)."""
    unit = 10.0 ** (math.floor(math.log10(value)) - 2)
    return math.ceil(value / unit) * unit
