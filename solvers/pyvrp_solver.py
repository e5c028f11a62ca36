"""PyVRP (0.14) as a peer heuristic: free route ends through a shared end depot.

One start depot per rover and one shared end depot; one vehicle type per
rover (its own start depot, the shared end); edges into the end depot cost
0, so a route is an open path.  An edge into a task costs the travel time
plus the task's duration in integer milliseconds (``_SCALE`` = 1000 per
second; the plan's cost is recomputed from the Problem afterwards).  When
rovers differ in speed or instruments each vehicle type gets its own routing
profile, with prohibitive costs into tasks the rover cannot do.

The instance goes to PyVRP as ``ProblemData`` built from numpy matrices (not
edge by edge through ``Model``), and the time limit covers everything:
building the data is timed and only the rest of the budget goes to the
search.  PyVRP is optional: it is imported only when this function runs.

A problem with windows, shifts, end points or capacities uses PyVRP's own
modelling of them (:func:`_timed_data`): one start and one end depot per
rover (the end depot at its end point; for an open end a depot reached from
every task at zero distance and duration, PyVRP's free return arc), client
time windows and service durations, vehicle shifts (``tw_early``,
``tw_late``) and capacities (``delivery``); the distance is the travel time
alone (durations are the same in every plan).  Times are in integer
milliseconds and rounded the safe way: travel and service times and window
openings up, window closings, shift ends and capacities down (demands up,
in thousandths), so a plan PyVRP calls feasible is feasible in the real
numbers; its cost is recomputed from the Problem.  Interchangeable rovers
(one depot, as in Solomon's instances) are one vehicle type of ``m``
vehicles with one start and one end depot, PyVRP's own fleet model.
PyVRP minimises min-sum only.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from marsmarket.errors import InfeasibleError
from marsmarket.feasible import routes_feasible
from marsmarket.plan import Plan
from marsmarket.problem import Problem
from marsmarket.solvers._arcs import needs_per_rover
from marsmarket.solvers._common import routes_value
from marsmarket.solvers._formulation import resolve_objective
from marsmarket.solvers._timed import interchangeable
from marsmarket.solvers.results import SolveResult

__all__ = ["pyvrp_available", "solve_pyvrp"]

_SCALE = 1000.0  # integer cost units per second (milliseconds)
_MIN_SEARCH = 0.01  # seconds the search always gets, even when building used the budget up
_DEMAND_SCALE = 1000.0  # integer load units per unit of demand
_NO_LIMIT = np.iinfo(np.int64).max  # PyVRP's "unconstrained" time window end


def pyvrp_available() -> bool:
    """Whether the optional ``pyvrp`` package can be imported."""
    try:
        import pyvrp  # noqa: F401
    except ImportError:
        return False
    return True


def _matrices(problem: Problem, hetero: bool) -> list[np.ndarray]:
    """Integer cost matrices, one per routing profile, over locations [starts, end, tasks]."""
    n, m = problem.n_tasks, problem.n_rovers
    longest = float(problem.dist.max(initial=0.0)) + float(problem.start_dist.max())
    big = max(1, int(_SCALE * longest / float(problem.speeds.min()))) * (n + 1) * 10
    out = []
    for q in range(m if hetero else 1):
        v = float(problem.speeds[q])
        c = np.full((n + m + 1, n + m + 1), big, dtype=np.int64)
        tasks = slice(m + 1, None)
        c[tasks, tasks] = np.rint(_SCALE * (problem.dist / v + problem.durations[None, :]))
        starts = [q] if hetero else list(range(m))
        c[starts, tasks] = np.rint(_SCALE * (problem.start_dist[starts] / v + problem.durations[None, :]))
        c[:m, m] = 0  # an unused rover goes straight to the end
        c[tasks, m] = 0  # a route ends at its last task
        if hetero:
            c[:, m + 1 + np.flatnonzero(~problem.capable[q])] = big
        np.fill_diagonal(c, 0)
        out.append(c)
    return out


def solve_pyvrp(
    problem: Problem, time_limit: float | None = 5.0, seed: int = 0, iterations: int | None = None
) -> SolveResult:
    """Best min-sum plan PyVRP's hybrid genetic search finds within ``time_limit`` (building included).

    Parameters
    ----------
    problem
        The problem.
    time_limit
        Wall seconds for everything; the search gets what building left,
        at least 10 ms.  ``None``: no time limit (then ``iterations`` is needed).
    seed
        PyVRP seed.
    iterations
        Also stop after this many iterations; without a time limit the
        result is the same for the same seed.

    Returns
    -------
    SolveResult
        The plan, its recomputed min-sum cost, runtime, ``method="pyvrp"``.

    Raises
    ------
    ImportError
        When PyVRP is not installed.

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r1", 0, 0), Rover("r2", 10, 0)), (Task("a", 1, 0), Task("b", 9, 0)))
    >>> solve_pyvrp(p, time_limit=0.1).objective  # doctest: +SKIP
    2.0
    """
    import pyvrp
    from pyvrp.stop import MaxIterations, MaxRuntime, MultipleCriteria, StoppingCriterion

    if time_limit is None and iterations is None:
        raise ValueError("solve_pyvrp: a time limit or an iteration count is needed")
    problem, goal, timed = resolve_objective(problem, None)
    if goal != "minsum":
        raise ValueError(f"objective: pyvrp supports only 'minsum', the problem's is {goal!r}")
    if problem.unassignable:
        raise InfeasibleError(f"no rover can do tasks {', '.join(problem.unassignable)}")
    t0 = time.perf_counter()
    n, m = problem.n_tasks, problem.n_rovers
    if n == 0:
        routes: list[list[int]] = [[] for _ in range(m)]
        return SolveResult.heuristic(Plan.from_indices(problem, routes), 0.0, time.perf_counter() - t0, "pyvrp")
    hetero = needs_per_rover(problem)
    twins = timed and interchangeable(problem)
    if twins:  # PyVRP's own fleet: one vehicle type of m vehicles, one start and one end depot
        one = _timed_data(dataclasses.replace(problem, rovers=problem.rovers[:1]), False)
        data = one.replace(vehicle_types=[one.vehicle_type(0).replace(num_available=m, name="rovers")])
    else:
        data = _timed_data(problem, hetero) if timed else _open_data(problem, hetero)
    stops: list[StoppingCriterion] = []
    if time_limit is not None:
        stops.append(MaxRuntime(max(_MIN_SEARCH, time_limit - (time.perf_counter() - t0))))
    if iterations is not None:
        stops.append(MaxIterations(int(iterations)))
    stop = stops[0] if len(stops) == 1 else MultipleCriteria(stops)
    res = pyvrp.solve(data, stop=stop, seed=int(seed), display=False, collect_stats=False)
    if not res.best.is_feasible():
        raise RuntimeError("PyVRP found no plan meeting every window, shift and capacity")
    routes = [[] for _ in range(m)]
    for i, found in enumerate(res.best.routes()):
        routes[i if twins else found.vehicle_type()] = [int(a.idx) for a in found if a.is_client()]
    for k, seq in enumerate(routes):
        if not all(problem.capable[k, t] for t in seq):
            raise RuntimeError("PyVRP returned a route with a task its rover cannot do")
    if timed and not routes_feasible(problem, routes):  # pragma: no cover - the rounding is on the safe side
        raise RuntimeError("PyVRP's plan breaks a window, shift or capacity in the real numbers")
    plan = Plan.from_indices(problem, routes)
    return SolveResult.heuristic(plan, routes_value(problem, routes, "minsum"), time.perf_counter() - t0, "pyvrp")


def _open_data(problem: Problem, hetero: bool) -> Any:
    """Today's instance: starts, one shared end depot with free arcs into it, tasks."""
    import pyvrp

    n, m = problem.n_tasks, problem.n_rovers
    # locations: rover starts 0..m-1, the shared end m, tasks m+1..m+n
    locations = [pyvrp.Location(r.x, r.y) for r in problem.rovers]
    locations.append(pyvrp.Location(0.0, 0.0))
    locations += [pyvrp.Location(t.x, t.y) for t in problem.tasks]
    depots = [pyvrp.Depot(k, name=problem.rovers[k].id) for k in range(m)] + [pyvrp.Depot(m, name="end")]
    clients = [pyvrp.Client(m + 1 + t, name=problem.tasks[t].id) for t in range(n)]
    vehicles = [
        pyvrp.VehicleType(1, start_depot=k, end_depot=m, profile=k if hetero else 0, name=problem.rovers[k].id)
        for k in range(m)
    ]
    costs = _matrices(problem, hetero)
    durations = [np.zeros_like(c) for c in costs]  # only distance is priced
    return pyvrp.ProblemData(locations, clients, depots, vehicles, costs, durations)  # type: ignore[arg-type]


def _up(x: np.ndarray | float) -> np.ndarray:
    """Seconds to milliseconds, rounded up (after rounding off float noise at 1e-6 ms)."""
    return np.ceil(np.round(np.asarray(x, dtype=float) * _SCALE, 6))


def _down(x: np.ndarray | float) -> np.ndarray:
    """Seconds to integer milliseconds, rounded down; infinite becomes PyVRP's "no limit"."""
    x = np.asarray(x, dtype=float)
    fin = np.isfinite(x)
    out = np.full(x.shape, _NO_LIMIT, dtype=np.int64)
    out[fin] = np.floor(np.round(x[fin] * _SCALE, 6)).astype(np.int64)
    return out


def _timed_data(problem: Problem, hetero: bool) -> Any:
    """The constrained instance: start and end depot per rover, windows, service times, shifts, capacities."""
    import pyvrp

    n, m = problem.n_tasks, problem.n_rovers
    # locations: rover starts 0..m-1, rover end points m..2m-1, tasks 2m..2m+n-1
    ends = [(r.x, r.y) if isinstance(r.end, str) else (float(r.end[0]), float(r.end[1])) for r in problem.rovers]
    locations = [pyvrp.Location(r.x, r.y) for r in problem.rovers]
    locations += [pyvrp.Location(x, y) for x, y in ends]
    locations += [pyvrp.Location(t.x, t.y) for t in problem.tasks]
    depots = [pyvrp.Depot(k, name=problem.rovers[k].id) for k in range(m)]
    depots += [pyvrp.Depot(m + k, name=f"{problem.rovers[k].id}-end") for k in range(m)]
    loads = bool(np.isfinite(problem.capacities).any())
    demand = np.ceil(np.round(problem.demands * _DEMAND_SCALE, 6)).astype(np.int64)
    spare = int(demand.sum()) + 1  # a capacity no route can exceed: for rovers without one
    caps = [
        int(np.floor(np.round(c * _DEMAND_SCALE, 6))) if np.isfinite(c) else spare for c in problem.capacities.tolist()
    ]
    service = _up(problem.durations).astype(np.int64)
    early = _up(problem.windows[:, 0]).astype(np.int64)
    late = _down(problem.windows[:, 1])
    clients = [
        pyvrp.Client(
            2 * m + t, delivery=[int(demand[t])] if loads else [], service_duration=int(service[t]),
            tw_early=int(early[t]), tw_late=int(late[t]), name=problem.tasks[t].id,
        )
        for t in range(n)
    ]  # fmt: skip
    s0 = _up(problem.shifts[:, 0]).astype(np.int64)
    s1 = _down(problem.shifts[:, 1])
    vehicles = [
        pyvrp.VehicleType(
            1, capacity=[caps[k]] if loads else [], start_depot=k, end_depot=m + k, tw_early=int(s0[k]),
            tw_late=int(s1[k]), profile=k if hetero else 0, name=problem.rovers[k].id,
        )
        for k in range(m)
    ]  # fmt: skip
    costs, durations = [], []
    longest = float(problem.dist.max(initial=0.0)) + float(problem.start_dist.max()) + float(problem.end_dist.max())
    big = max(1, int(_SCALE * longest / float(problem.speeds.min()))) * (n + 1) * 10
    tasks = slice(2 * m, None)
    for q in range(m if hetero else 1):
        v = float(problem.speeds[q])
        own = [q] if hetero else list(range(m))
        c = np.full((2 * m + n, 2 * m + n), big, dtype=np.int64)
        d = np.full_like(c, big)
        # distance is travel time only: the durations are the same in every plan (recomputed afterwards)
        c[tasks, tasks] = np.rint(_SCALE * problem.dist / v)
        d[tasks, tasks] = _up(problem.dist / v)
        c[own, tasks] = np.rint(_SCALE * problem.start_dist[own] / v)
        d[own, tasks] = _up(problem.start_dist[own] / v)
        ret = problem.end_dist[own].T / v  # (n, |own|): task -> rover k's end point
        c[tasks, [m + k for k in own]] = np.rint(_SCALE * ret)
        d[tasks, [m + k for k in own]] = _up(ret)
        c[own, [m + k for k in own]] = 0  # an idle rover ends where it is, at no cost
        d[own, [m + k for k in own]] = 0
        if hetero:
            c[:, 2 * m + np.flatnonzero(~problem.capable[q])] = big
        np.fill_diagonal(c, 0)
        np.fill_diagonal(d, 0)
        costs.append(c)
        durations.append(d)
    return pyvrp.ProblemData(locations, clients, depots, vehicles, costs, durations)  # type: ignore[arg-type]
