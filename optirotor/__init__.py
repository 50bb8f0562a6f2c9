"""optirotor: rotor-bearing-support models, their analyses, and (later) their design.

Examples
--------
>>> import optirotor
>>> problem = optirotor.load_problem("problems/jeffcott.toml")
>>> result = optirotor.analyze(problem)
>>> result.dof
44
"""

from optirotor.methods.analysis import analyze
from optirotor.model.assembly import RotorModel, assemble
from optirotor.results.analysis import AnalysisResult
from optirotor.spec.errors import NumericalError, OptirotorError, ProblemError
from optirotor.spec.loader import load_problem
from optirotor.spec.problem import Problem

__all__ = ["AnalysisResult", "NumericalError", "OptirotorError", "Problem", "ProblemError",
           "RotorModel", "analyze", "assemble", "check", "load_problem"]
__version__ = "0.1.0"


def check(problem: Problem) -> list[dict]:
    """The margin checks of a problem, as `optirotor check` runs them."""
    return analyze(problem).checks
