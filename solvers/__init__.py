"""Exact optima, lower bounds and peer baselines of the multi-robot open-path TSP.

Public API: :func:`solve_exact`, :func:`lower_bound`, :func:`solve_routing`,
:func:`solve_ssi`, :func:`solve_tessi`, :func:`solve_pyvrp`, :func:`solve`, the TSPLIB pair
:func:`load_tsplib` / :func:`solve_tsplib`, and the result types
:class:`SolveResult` and :class:`BoundResult`.  Depends on
``marsmarket.problem``, ``marsmarket.plan`` and ``marsmarket.errors`` only.

Every name is imported on first use (PEP 562 module ``__getattr__``), and
each back end imports its solver library (highspy, OR-Tools, cvxpy, PyVRP)
only when it runs, so ``import solvers`` costs milliseconds.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from marsmarket._lazy import lazy_attributes

if TYPE_CHECKING:  # for type checkers and IDEs; at run time see __getattr__
    from marsmarket.solvers.api import METHODS, solve
    from marsmarket.solvers.bounds import forest_bound, lower_bound, lp_bound
    from marsmarket.solvers.exact import AUTO_BACKEND, BACKENDS, auto_backend, solve_exact
    from marsmarket.solvers.pyvrp_solver import pyvrp_available, solve_pyvrp
    from marsmarket.solvers.results import BoundResult, SolveResult
    from marsmarket.solvers.routing import solve_routing
    from marsmarket.solvers.ssi import solve_ssi
    from marsmarket.solvers.tessi import solve_tessi
    from marsmarket.solvers.tour import solve_tsplib
    from marsmarket.solvers.tsplib import TsplibInstance, load_tsplib  # re-exported from marsmarket.formats.tsplib

#: Public name -> the module that defines it.
_WHERE = {
    "METHODS": "marsmarket.solvers.api",
    "solve": "marsmarket.solvers.api",
    "forest_bound": "marsmarket.solvers.bounds",
    "lower_bound": "marsmarket.solvers.bounds",
    "lp_bound": "marsmarket.solvers.bounds",
    "AUTO_BACKEND": "marsmarket.solvers.exact",
    "BACKENDS": "marsmarket.solvers.exact",
    "auto_backend": "marsmarket.solvers.exact",
    "solve_exact": "marsmarket.solvers.exact",
    "pyvrp_available": "marsmarket.solvers.pyvrp_solver",
    "solve_pyvrp": "marsmarket.solvers.pyvrp_solver",
    "BoundResult": "marsmarket.solvers.results",
    "SolveResult": "marsmarket.solvers.results",
    "solve_routing": "marsmarket.solvers.routing",
    "solve_ssi": "marsmarket.solvers.ssi",
    "solve_tessi": "marsmarket.solvers.tessi",
    "solve_tsplib": "marsmarket.solvers.tour",
    "TsplibInstance": "marsmarket.solvers.tsplib",
    "load_tsplib": "marsmarket.solvers.tsplib",
}

__all__ = [
    "AUTO_BACKEND",
    "BACKENDS",
    "METHODS",
    "BoundResult",
    "SolveResult",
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
    "solve_tessi",
    "solve_tsplib",
]


__getattr__, __dir__ = lazy_attributes(__name__, globals(), _WHERE)
