"""conegrasp — force-closure analysis of grasps under friction and contact-position uncertainty.

Implements Zheng & Qian, "Coping with the Grasping Uncertainties in
Force-closure Analysis": Problem 1 (Algorithm 1, :func:`solve_problem1`),
Problem 2 (Algorithm 2, :func:`solve_problem2`) and Problem 3 (Algorithm 3,
:func:`solve_problem3`) for FPC, PCwF, SFCl and SFCe contacts with exact cones,
with a certified fixed-contact oracle (:class:`Oracle`, SOCP via Clarabel)
whose evidence re-checks in plain numpy.
"""

from .batch import batch, read_results
from .contacts import Contact, ContactType
from .errors import ConegraspError, InputError, RegionError, SolverError
from .examples import example, wedge_problem
from .grasp import Grasp
from .io import load_spec
from .oracle import Oracle, OracleResult, check_fixed
from .problem import UncertainGrasp
from .search import Problem1Result, solve_problem1
from .tolerance import CurveResult, Problem2Result, critical_kappa, solve_problem2, solve_problem3

__version__ = "0.1.0"

__all__ = ["Contact", "ContactType", "Grasp", "UncertainGrasp", "Oracle", "OracleResult",
           "check_fixed", "solve_problem1", "solve_problem2", "solve_problem3", "critical_kappa",
           "Problem1Result", "Problem2Result", "CurveResult", "load_spec", "example",
           "wedge_problem", "batch", "read_results", "ConegraspError", "InputError", "RegionError", "SolverError"]
