"""conegrasp — force-closure analysis of grasps under friction and contact-position uncertainty.

Implements Zheng & Qian, "Coping with the Grasping Uncertainties in
Force-closure Analysis": Problem 1 (Algorithm 1, :func:`solve_problem1`),
Problem 2 (Algorithm 2, :func:`solve_problem2`) and Problem 3 (Algorithm 3,
:func:`solve_problem3`) for FPC, PCwF, SFCl and SFCe contacts with exact cones,
with a certified fixed-contact oracle (:class:`Oracle`, SOCP via Clarabel)
whose evidence re-checks in plain numpy.

The names below are loaded on first use (PEP 562), so that ``import conegrasp``
and the command line pay only for what they use: the solvers (Clarabel, SciPy)
load with :func:`solve_problem1` or :class:`Oracle`, trimesh only with a mesh.
"""

from __future__ import annotations

import importlib

# batch() must win over the submodule attribute that importing conegrasp.batch sets
from .batch import batch, read_results  # noqa: E402  (numpy and errors only at load)

__version__ = "0.1.0"

#: public name → submodule that defines it
_EXPORTS = {
    "Contact": "cones.models", "ContactType": "cones.models",
    "ConegraspError": "errors", "InputError": "errors", "RegionError": "errors",
    "SolverError": "errors",
    "example": "data.examples", "wedge_problem": "data.examples",
    "Grasp": "grasp",
    "load_spec": "io", "load_spec_text": "io",
    "Oracle": "oracle", "OracleResult": "oracle", "check_fixed": "oracle",
    "SearchOptions": "options", "Tolerances": "numerics",
    "UncertainGrasp": "uncertain",
    "Problem1Result": "problem1", "solve_problem1": "problem1",
    "CurveResult": "problem2", "Problem2Result": "problem2", "critical_kappa": "problem2",
    "solve_problem2": "problem2", "solve_problem3": "problem2", "certify_result": "problem2",
    "certify_regions": "proof", "prove_radius": "proof", "RegionProof": "proof",
    "RadiusProof": "proof",
}

__all__ = ["Contact", "ContactType", "Grasp", "UncertainGrasp", "Oracle", "OracleResult",
           "check_fixed", "solve_problem1", "solve_problem2", "solve_problem3", "critical_kappa",
           "Problem1Result", "Problem2Result", "CurveResult", "load_spec", "load_spec_text",
           "example", "wedge_problem", "ConegraspError", "InputError", "RegionError",
           "SolverError", "batch", "read_results", "SearchOptions", "Tolerances",
           "certify_regions", "prove_radius", "certify_result", "RegionProof", "RadiusProof"]


def __getattr__(name: str):
    mod = _EXPORTS.get(name)
    if mod is None:
        raise AttributeError(f"module 'conegrasp' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{mod}", __name__), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
