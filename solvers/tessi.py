"""TeSSI and TeSSIduo: sequential single-item auctions for tasks with time windows (Nunes and Gini 2015).

Each rover keeps its schedule as a simple temporal network (STN): a start
and a finish time point per task, the origin at time 0, the task's window
on its start, its duration between start and finish, the travel time
between one task's finish and the next one's start, its shift start
before the first leg and its shift end after the last task (and the leg to
its end point when it returns).  Every round each rover tries each open
task at every position of its schedule, keeps the insertions whose STN is
consistent (and whose load fits its capacity), and bids the best one:

* **TeSSI**: the increase of the rover's makespan, the earliest time its
  schedule can end (finish of the last task, or arrival at its end point);
* **TeSSIduo**: the increase of the rover's ``weighted`` objective,
  makespan + ``alpha`` * minsum (:data:`marsmarket.constraints.OBJECTIVES`),
  the paper's dual rule ``a * makespan + (1 - a) * distance`` with
  ``a = 1 / (1 + alpha)`` (the problem's ``alpha``, default 1: the paper's
  ``a = 0.5``) and distance counted as the minsum cost (travel time plus
  the task's duration, the same for every position and rover of one task).

TeSSI bids the *increase*, as the market's bids are changes of the rover's
cost; the public implementations read (``anenriquez/mrta``'s bidding rules)
bid the rover's makespan after the insertion, the same position choice but
another ranking across rovers and tasks: that rule is SSI's under
``makespan`` (``solve(problem, "ssi", "makespan")``, ``ssi-makespan`` in
``benchmarks/bench_vrptw.py``).

The lowest bid wins (ties: lowest task index, then lowest rover index), the
winner inserts the task where it bid, and the auction goes on until every
task is allocated or no rover can fit any open task; those stay
unallocated and are reported with the reason
(:func:`marsmarket.solvers._auction.unallocated_reasons`).

**The STN without Floyd-Warshall.**  A schedule's STN is a chain: every
constraint between time points is a lower bound (a task starts at least a
leg after the previous one finishes; waiting is allowed), every upper bound
is on one time point against the origin (a window's close, the shift end).
The earliest-start schedule (:func:`marsmarket.timing.route_schedule`,
forward) is then the least solution of the lower bounds, i.e. the minimal
network's lower bounds, and the network is consistent exactly when that
schedule meets every upper bound; the minimal network's upper bounds are
the latest starts, computed backwards.  Full path consistency
(Floyd-Warshall, as the paper runs it, O(n^3) per insertion) gives the
same answer; :func:`marsmarket.feasible.feasible_insertions` gets
it in O(1) per position from those two passes, and the makespan is the
earliest schedule's end time.  ``tests/solvers/test_tessi.py`` checks the
two against an explicit STN solved by networkx's Floyd-Warshall.

References
----------
.. [1] E. Nunes and M. Gini, "Multi-Robot Auctions for Allocation of Tasks with Temporal Constraints", in
       *Proceedings of the 29th AAAI Conference on Artificial Intelligence*, pp. 2110-2116, 2015.
.. [2] R. Dechter, I. Meiri and J. Pearl, "Temporal constraint networks", *Artificial Intelligence*
       49(1-3):61-95, 1991.
"""

from __future__ import annotations

import time

import numpy as np

from marsmarket.feasible import feasible_insertions
from marsmarket.plan import Plan
from marsmarket.problem import Problem
from marsmarket.solvers._auction import sequential_auction, unallocated_reasons
from marsmarket.solvers._common import routes_value
from marsmarket.solvers._formulation import resolve_objective
from marsmarket.solvers.results import SolveResult
from marsmarket.timing import route_schedule, unreachable_tasks

__all__ = ["RULES", "solve_tessi", "tessi_bids", "tessi_routes"]

#: The bidding rules: the paper's two auctions.
RULES = ("tessi", "tessiduo")


def tessi_bids(
    problem: Problem, rover: int, route: list[int], tasks: np.ndarray, rule: str = "tessi"
) -> tuple[np.ndarray, np.ndarray]:
    """The bid of rover index ``rover`` (schedule ``route``) on each of ``tasks``, and where it would insert it.

    The bid is the increase of the rover's makespan (``"tessi"``) or of its
    makespan + ``alpha`` * minsum (``"tessiduo"``) at the best position whose
    schedule is consistent; ``inf`` where the task fits nowhere.

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> tasks = (Task("a", 10, 0), Task("b", 4, 0, window=(30, 40)), Task("c", 99, 0, window=(0, 5)))
    >>> p = Problem((Rover("r", 0, 0),), tasks)
    >>> bid, pos = tessi_bids(p, 0, [0], np.array([1, 2]))
    >>> bid.tolist(), pos.tolist()  # b after a: arrive 16, wait until 30, end 30 instead of 10
    ([20.0, inf], [1, 0])
    >>> tessi_bids(p, 0, [0], np.array([1]), "tessiduo")[0].tolist()  # + alpha * (6 s more travel)
    [26.0]
    """
    if rule not in RULES:
        raise ValueError(f"rule: must be one of {RULES}, got {rule!r}")
    bid, pos, _ = feasible_insertions(problem, rover, route, tasks, "makespan" if rule == "tessi" else "weighted")
    return bid - route_schedule(problem, rover, route).end_time, pos


def tessi_routes(problem: Problem, rule: str = "tessi") -> tuple[list[list[int]], list[int]]:
    """Per-rover task index routes allocated by TeSSI (or TeSSIduo), and the task indices left unallocated.

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem(
    ...     (Rover("near", 0, 0), Rover("far", 100, 0)),
    ...     (Task("a", 5, 0), Task("b", 95, 0, window=(0, 10)), Task("c", 50, 0, window=(0, 10))),
    ... )
    >>> tessi_routes(p)  # c is 50 s from either rover and closes at 10 s
    ([[0], [1]], [2])
    """
    if rule not in RULES:
        raise ValueError(f"rule: must be one of {RULES}, got {rule!r}")
    return sequential_auction(problem, lambda k, route, ts: tessi_bids(problem, k, route, ts, rule))


def solve_tessi(problem: Problem, objective: str | None = None, rule: str = "tessi") -> SolveResult:
    """Allocate the tasks by TeSSI (``rule="tessi"``) or TeSSIduo (``"tessiduo"``).

    Parameters
    ----------
    problem
        The problem (windows, shifts, end points and capacities are honoured
        when it has them).
    objective
        What the plan is scored by (``None``: the problem's own; see
        :func:`~marsmarket.solvers._formulation.resolve_objective`).  The
        bids are the rule's whatever the objective.
    rule
        ``"tessi"`` (makespan bids) or ``"tessiduo"`` (makespan + ``alpha`` * minsum).

    Returns
    -------
    SolveResult
        ``method`` is the rule.  Every task allocated: status ``"feasible"``
        and the plan's objective.  Otherwise the partial plan, no objective,
        the tasks left in ``unallocated`` with their reasons, and status
        ``"infeasible"`` when one of them no rover can do even alone
        (:func:`marsmarket.timing.unreachable_tasks`: no plan can serve every
        task), else ``"unknown"``.

    References
    ----------
    .. [1] E. Nunes and M. Gini, "Multi-Robot Auctions for Allocation of Tasks with Temporal Constraints", in
           *Proceedings of the 29th AAAI Conference on Artificial Intelligence*, pp. 2110-2116, 2015.

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem(
    ...     (Rover("r1", 0, 0, end="return"), Rover("r2", 20, 0, end="return")),
    ...     (Task("a", 2, 0, window=(0, 5)), Task("b", 18, 0), Task("c", 30, 0, window=(0, 1))),
    ... )
    >>> res = solve_tessi(p, "makespan")
    >>> res.status, dict(res.plan.routes), res.to_json()["allocated"]
    ('infeasible', {'r1': ('a',), 'r2': ('b',)}, 2)
    >>> for tid, why in res.unallocated:
    ...     print(tid, "-", why)
    c - no rover can start it by its window's close (1 s) and finish within its shift
    """
    t0 = time.perf_counter()
    if rule not in RULES:
        raise ValueError(f"rule: must be one of {RULES}, got {rule!r}")
    problem, goal, _ = resolve_objective(problem, objective)
    routes, left = tessi_routes(problem, rule)
    plan = Plan.from_indices(problem, routes)
    if not left:
        return SolveResult.heuristic(plan, routes_value(problem, routes, goal), time.perf_counter() - t0, rule, goal)
    why = unallocated_reasons(problem, left)
    status = "infeasible" if set(why) & set(unreachable_tasks(problem)) else "unknown"
    message = f"{len(left)} of {problem.n_tasks} tasks unallocated: {', '.join(repr(t) for t in why)}"
    runtime = time.perf_counter() - t0
    return SolveResult(
        status, plan, None, None, None, runtime, rule, rule, goal, message, unallocated=tuple(why.items())
    )  # fmt: skip
