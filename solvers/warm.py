"""The plan the exact solvers start from: the best peer heuristic that fits.

Branch-and-cut prunes with the best plan it knows, and the HiGHS back end
fixes arcs by reduced costs against it, so a plan close to the optimum is
worth a little time.  Small problems (under :data:`PYVRP_MIN_TASKS` tasks)
are proven fast from the sequential single-item auction's plan; larger
min-sum problems also run PyVRP (when installed) for a number of iterations
proportional to the size (25 per task, at most 10,000), deterministic for a given seed.  Without PyVRP,
and for min-max, a run with a time limit spends a tenth of it on OR-Tools
routing (time-based, so not bit-for-bit repeatable); without a limit the
auction's plan is used.

On the constrained model (windows, shifts, end points, capacities) the
auction checks feasibility (:func:`marsmarket.solvers.ssi.ssi_timed`); when a
task fits no route there is no start plan unless PyVRP (min-sum,
:data:`PYVRP_MIN_TIMED_TASKS` tasks and more) finds a feasible one.  Only plans :mod:`marsmarket.timing` finds
feasible are returned.
"""

from __future__ import annotations

import logging

from marsmarket.feasible import routes_feasible
from marsmarket.problem import Problem
from marsmarket.solvers._common import routes_value
from marsmarket.solvers._formulation import untimed
from marsmarket.solvers.pyvrp_solver import pyvrp_available, solve_pyvrp
from marsmarket.solvers.ssi import ssi_routes, ssi_timed

__all__ = ["PYVRP_MIN_TASKS", "PYVRP_MIN_TIMED_TASKS", "warm_start"]

log = logging.getLogger("marsmarket")

#: Below this many tasks the auction's plan is a good enough start.
PYVRP_MIN_TASKS = 100
#: On the constrained model the feasibility-checking auction is a poor start from far fewer
#: tasks (RC208's first 25 customers: 433.4 against 269.1), so PyVRP runs from this many.
PYVRP_MIN_TIMED_TASKS = 20
_ITERATIONS_PER_TASK = 25
_MAX_ITERATIONS = 10_000
_SHARE = 0.1  # of a time limit, at most, for the heuristic


def warm_start(problem: Problem, objective: str, time_limit: float | None, seed: int) -> list[list[int]] | None:
    """Per-rover index routes of the best heuristic plan for the exact search to start from.

    ``objective`` is a resolved one (:func:`~marsmarket.solvers._formulation.resolve_objective`);
    ``None`` when no feasible plan was found (the constrained model only).

    Examples
    --------
    >>> from marsmarket.scenarios import mars
    >>> sorted(t for r in warm_start(mars(0, rocks=6, rovers=2), "minsum", None, 0) for t in r)
    [0, 1, 2, 3, 4, 5]
    """
    if objective in ("makespan", "weighted") or not untimed(problem):
        return _timed_start(problem, objective, seed)
    best = ssi_routes(problem, objective)
    if problem.n_tasks < PYVRP_MIN_TASKS:
        return best
    budget = None if time_limit is None else _SHARE * time_limit
    found = None
    if objective == "minsum" and pyvrp_available():
        iterations = min(_MAX_ITERATIONS, _ITERATIONS_PER_TASK * problem.n_tasks)
        found = solve_pyvrp(problem, time_limit=budget, seed=seed, iterations=iterations).plan
    elif budget is not None:
        from marsmarket.solvers.routing import solve_routing

        found = solve_routing(problem, time_limit=budget, objective=objective).plan
    other = None if found is None else found.to_indices(problem)
    if other is not None and routes_value(problem, other, objective) < routes_value(problem, best, objective):
        best = other
    log.info("warm start: %.6g", routes_value(problem, best, objective))
    return best


def _timed_start(problem: Problem, objective: str, seed: int) -> list[list[int]] | None:
    """The feasibility-checking auction's plan, or PyVRP's (min-sum, large problems) when better or the only one."""
    routes, left = ssi_timed(problem, objective)
    best = None if left else routes
    if objective == "minsum" and problem.n_tasks >= PYVRP_MIN_TIMED_TASKS and pyvrp_available():
        iterations = min(_MAX_ITERATIONS, _ITERATIONS_PER_TASK * problem.n_tasks)
        found = solve_pyvrp(problem, time_limit=None, seed=seed, iterations=iterations)
        other = None if found.plan is None or found.status != "feasible" else found.plan.to_indices(problem)
        if (
            other is not None
            and routes_feasible(problem, other)
            and (best is None or routes_value(problem, other, objective) < routes_value(problem, best, objective))
        ):
            best = other
    if best is not None:
        log.info("warm start: %.6g", routes_value(problem, best, objective))
    return best
