"""optirotor: rotor-bearing-support models, their analyses, and (later) their design.

Examples
--------
>>> import optirotor
>>> problem = optirotor.load_problem("problems/jeffcott.toml")
>>> result = optirotor.analyze(problem)
>>> result.dof
44
"""

import os
import sys

# optirotor's dense matrices are small (10^2-10^3 dofs): threaded BLAS gains nothing there,
# and with the other core busy a 2-thread OpenBLAS made one 172 x 172 eigen-solve 90x slower
# (0.97 s against 0.011 s, measured); parallel work belongs in process pools. Set
# OPENBLAS_NUM_THREADS yourself to override (optirotor then leaves the BLAS alone).
_LIMIT_LOADED_BLAS = False
if "OPENBLAS_NUM_THREADS" not in os.environ and "OMP_NUM_THREADS" not in os.environ:
    if "numpy" not in sys.modules:  # before the first numpy import: the variables suffice
        for _variable in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
            os.environ.setdefault(_variable, "1")
    else:  # numpy already loaded by the caller: limit every loaded BLAS at the end
        _LIMIT_LOADED_BLAS = True

from optirotor.methods.analysis import analyze  # noqa: E402
from optirotor.model.assembly import RotorModel, assemble  # noqa: E402
from optirotor.results.analysis import AnalysisResult  # noqa: E402
from optirotor.spec.errors import NumericalError, OptirotorError, ProblemError  # noqa: E402
from optirotor.spec.loader import load_problem  # noqa: E402
from optirotor.spec.problem import Problem  # noqa: E402

__all__ = ["AnalysisResult", "NumericalError", "OptirotorError", "Problem", "ProblemError",
           "RotorModel", "analyze", "assemble", "check", "explore", "load_problem", "optimize"]
__version__ = "0.1.0"

if _LIMIT_LOADED_BLAS:  # after the imports above loaded scipy's BLAS too
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")


def check(problem: Problem) -> list[dict]:
    """The margin checks of a problem, as `optirotor check` runs them (checks-only analysis:
    no maps, no Campbell diagram)."""
    return analyze(problem, scope="checks").checks


def explore(problem: Problem, **options):
    """As `optirotor explore` (see :func:`optirotor.exploration.run.explore`)."""
    from optirotor.exploration.run import explore as run

    return run(problem, **options)


from optirotor import optimize  # noqa: E402  (the package is callable: optirotor.optimize(problem))
