"""Sequential single-item (SSI) auction, after Lagoudakis et al. (RSS 2005).

Every round each rover bids on every unallocated task it can do; its bid is
the cheapest-insertion marginal cost of adding the task to its path
(MiniSum rule) or, for min-max, the cost of its path after the insertion
(MiniMax rule).  The single lowest bid wins; the winner inserts the task
where it bid.  Ties are broken by task index, then rover index, so the
auction is deterministic.

On a problem with windows, shifts, end points or capacities
(:func:`marsmarket.solvers._formulation.resolve_objective`) a rover bids only
where the task fits (:func:`marsmarket.feasible.feasible_insertions`:
the increase of its min-sum cost, its route's end time after the insertion
for ``makespan``, their weighted sum for ``weighted``); a task that fits no
route when no bid is left stays unallocated and is reported.
"""

from __future__ import annotations

import time

import numpy as np

from marsmarket.errors import InfeasibleError
from marsmarket.feasible import feasible_insertions
from marsmarket.insertion import insertion_costs
from marsmarket.plan import Plan
from marsmarket.problem import Problem
from marsmarket.solvers._auction import sequential_auction, unallocated_reasons
from marsmarket.solvers._common import routes_value
from marsmarket.solvers._formulation import resolve_objective
from marsmarket.solvers.results import SolveResult

__all__ = ["solve_ssi", "ssi_routes", "ssi_timed"]


def ssi_routes(problem: Problem, objective: str = "minsum") -> list[list[int]]:
    """Per-rover task index routes allocated by the SSI auction.

    Raises
    ------
    InfeasibleError
        When some task no rover can do.

    References
    ----------
    .. [1] M. G. Lagoudakis, E. Markakis, D. Kempe, P. Keskinocak, A. Kleywegt, S. Koenig, C. Tovey, A. Meyerson and
           S. Jain, "Auction-Based Multi-Robot Routing", in *Robotics: Science and Systems I*, 2005.
           doi:10.15607/RSS.2005.I.045
    """
    if problem.unassignable:
        raise InfeasibleError(f"no rover can do tasks {', '.join(problem.unassignable)}")
    n, m = problem.n_tasks, problem.n_rovers
    routes: list[list[int]] = [[] for _ in range(m)]
    costs = np.zeros(m)
    bids = np.full((m, n), np.inf)
    where = np.zeros((m, n), dtype=np.intp)

    def rebid(k: int, open_tasks: np.ndarray) -> None:
        ts = open_tasks[problem.capable[k, open_tasks]]
        d, pos = insertion_costs(problem, k, routes[k], ts)
        bids[k, ts] = costs[k] + d if objective == "minmax" else d
        where[k, ts] = pos

    open_mask = np.ones(n, dtype=bool)
    for k in range(m):
        rebid(k, np.arange(n))
    for _ in range(n):
        # lowest bid wins; ties: lowest task index, then lowest rover index
        masked = np.where(open_mask[None, :], bids, np.inf)
        best = masked.min()
        ks, ts = np.nonzero(masked <= best + 1e-12 * max(1.0, abs(best)))
        order = np.lexsort((ks, ts))
        k, t = int(ks[order[0]]), int(ts[order[0]])
        routes[k].insert(int(where[k, t]), t)
        costs[k] = problem.route_cost(k, routes[k])
        open_mask[t] = False
        rebid(k, np.flatnonzero(open_mask))
    return routes


def ssi_timed(problem: Problem, objective: str) -> tuple[list[list[int]], list[int]]:
    """Routes of the auction with feasibility checks, and the task indices that fit no route.

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r", 0, 0, capacity=1.0),), (Task("a", 1, 0, demand=1.0), Task("b", 2, 0, demand=1.0)))
    >>> ssi_timed(p, "minsum")
    ([[0]], [1])
    """

    def bids(k: int, route: list[int], ts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        bid, pos, _ = feasible_insertions(problem, k, route, ts, objective)
        return bid, pos

    return sequential_auction(problem, bids)


def solve_ssi(problem: Problem, objective: str | None = None) -> SolveResult:
    """Allocate every task by a sequential single-item auction.

    Parameters
    ----------
    problem
        The problem.
    objective
        ``"minsum"`` (bid = marginal cost) or ``"minmax"`` (bid = path cost after insertion);
        on a timed problem ``"minsum"``, ``"makespan"`` or ``"weighted"``; ``None``: the problem's own.

    Returns
    -------
    SolveResult
        The plan, its recomputed cost, runtime and ``method="ssi"``; on a timed problem
        where some task fits no route, status ``"unknown"``, the partial plan, no
        objective, and the unallocated tasks named in ``message`` and listed with
        their reasons in ``unallocated``.

    References
    ----------
    .. [1] M. G. Lagoudakis, E. Markakis, D. Kempe, P. Keskinocak, A. Kleywegt, S. Koenig, C. Tovey, A. Meyerson and
           S. Jain, "Auction-Based Multi-Robot Routing", in *Robotics: Science and Systems I*, 2005.
           doi:10.15607/RSS.2005.I.045

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r1", 0, 0), Rover("r2", 10, 0)), (Task("a", 1, 0), Task("b", 9, 0)))
    >>> solve_ssi(p).plan.routes["r2"]
    ('b',)
    """
    t0 = time.perf_counter()
    problem, goal, timed = resolve_objective(problem, objective)
    if timed:
        routes, left = ssi_timed(problem, goal)
        plan = Plan.from_indices(problem, routes)
        if left:
            names = ", ".join(repr(problem.tasks[t].id) for t in left)
            return SolveResult(
                "unknown", plan, None, None, None, time.perf_counter() - t0, "ssi", "ssi", goal,
                f"tasks fit no route: {names}", unallocated=tuple(unallocated_reasons(problem, left).items()),
            )  # fmt: skip
        return SolveResult.heuristic(plan, routes_value(problem, routes, goal), time.perf_counter() - t0, "ssi", goal)
    routes = ssi_routes(problem, goal)
    plan = Plan.from_indices(problem, routes)
    return SolveResult.heuristic(plan, routes_value(problem, routes, goal), time.perf_counter() - t0, "ssi", goal)
