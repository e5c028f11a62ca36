"""``solve``: one entry point over the exact solver and the peers, one result type."""

from __future__ import annotations

import time

from marsmarket.errors import InfeasibleError
from marsmarket.problem import Problem
from marsmarket.solvers._formulation import resolve_objective
from marsmarket.solvers.results import SolveResult

__all__ = ["METHODS", "solve"]

#: Methods :func:`solve` accepts.
METHODS = ("exact", "routing", "ssi", "tessi", "tessiduo", "pyvrp")


def solve(
    problem: Problem,
    method: str = "exact",
    objective: str | None = None,
    time_limit: float | None = None,
    backend: str = "auto",
    seed: int = 0,
) -> SolveResult:
    """Solve ``problem`` with ``method`` and answer in one uniform result.

    Each method's module (and its solver library) is imported only here,
    when it runs.

    Parameters
    ----------
    problem
        The problem.
    method
        ``"exact"`` (proven optimum, bound and gap), ``"routing"`` (OR-Tools),
        ``"ssi"`` (auction), ``"tessi"`` / ``"tessiduo"`` (the auctions of Nunes and
        Gini 2015, :mod:`~marsmarket.solvers.tessi`) or ``"pyvrp"`` (min-sum only,
        optional package).
    objective
        ``None`` (the problem's own), ``"minsum"``, ``"minmax"`` (untimed problems),
        ``"makespan"`` or ``"weighted"``
        (:func:`~marsmarket.solvers._formulation.resolve_objective`).
    time_limit
        Seconds; ``None`` means no limit for ``"exact"`` and 5 s for the
        local-search peers (the auctions, SSI and TeSSI, ignore it).
    backend
        Exact back end (``"auto"``, ``"highs"``, ``"cpsat"``, ``"cvxpy"``, ``"subsets"``).
    seed
        Seed.

    Returns
    -------
    SolveResult
        Heuristic peers have ``bound=None`` and ``gap=None``, status ``"feasible"``.
        A constrained problem with a task no rover can do alone
        (:func:`marsmarket.timing.unreachable_tasks`) is ``"infeasible"`` for every
        method, the tasks and reasons in ``message``; TeSSI still allocates what
        it can and lists what it left in ``unallocated`` (any task it cannot fit,
        reachable alone or not).

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r1", 0, 0), Rover("r2", 10, 0)), (Task("a", 1, 0), Task("b", 9, 0)))
    >>> solve(p, "ssi").objective, solve(p, "tessi").objective, solve(p).status
    (2.0, 2.0, 'optimal')
    """
    if method not in METHODS:
        raise ValueError(f"method: must be one of {METHODS}, got {method!r}")
    problem, goal, timed = resolve_objective(problem, objective)
    if method in ("tessi", "tessiduo"):
        from marsmarket.solvers.tessi import solve_tessi

        return solve_tessi(problem, goal, method)
    if method == "exact":
        from marsmarket.solvers.exact import solve_exact

        return solve_exact(problem, goal, time_limit, backend, seed)
    if method == "pyvrp" and goal != "minsum":
        raise ValueError("objective: pyvrp supports only 'minsum'")
    t0 = time.perf_counter()
    budget = 5.0 if time_limit is None else float(time_limit)
    if timed:
        from marsmarket.timing import unreachable_tasks

        why = unreachable_tasks(problem)
        if why:
            msg = "; ".join(f"task {tid!r}: {reason}" for tid, reason in why.items())
            runtime = time.perf_counter() - t0
            return SolveResult("infeasible", None, None, None, None, runtime, method, method, goal, msg)
    try:
        if method == "ssi":
            from marsmarket.solvers.ssi import solve_ssi

            return solve_ssi(problem, goal)
        if method == "routing":
            from marsmarket.solvers.routing import solve_routing

            return solve_routing(problem, budget, goal, seed)
        from marsmarket.solvers.pyvrp_solver import solve_pyvrp

        return solve_pyvrp(problem, budget, seed)
    except InfeasibleError as exc:
        return SolveResult(
            "infeasible", None, None, None, None, time.perf_counter() - t0, method, method, goal, str(exc)
        )
