"""Exact optima, lower bounds and peer baselines of the multi-robot open-path TSP.

Public API: :func:`solve_exact`, :func:`lower_bound`, :func:`solve_routing`,
:func:`solve_ssi`, :func:`solve_pyvrp`, :func:`solve` and the TSPLIB pair
:func:`load_tsplib` / :func:`solve_tsplib`.  Depends on
``marsmarket.problem``, ``marsmarket.plan`` and ``marsmarket.errors`` only.
"""

from solvers.api import METHODS, solve
from solvers.bounds import forest_bound, lower_bound, lp_bound
from solvers.exact import AUTO_BACKEND, BACKENDS, auto_backend, solve_exact
from solvers.pyvrp_solver import pyvrp_available, solve_pyvrp
from solvers.results import BoundResult, ExactResult, HeuristicResult, SolveResult
from solvers.routing import solve_routing
from solvers.ssi import solve_ssi
from solvers.tsplib import TourResult, TsplibInstance, load_tsplib, solve_tsplib

__all__ = [
    "AUTO_BACKEND",
    "BACKENDS",
    "METHODS",
    "BoundResult",
    "ExactResult",
    "HeuristicResult",
    "SolveResult",
    "TourResult",
    "TsplibInstance",
    "auto_backend",
    "forest_bound",
    "load_tsplib",
    "lower_bound",
    "lp_bound",
    "pyvrp_available",
    "solve",
    "solve_exact",
    "solve_pyvrp",
    "solve_routing",
    "solve_ssi",
    "solve_tsplib",
]
