"""OR-Tools vehicle routing as a peer heuristic (guided local search).

Nodes: tasks ``0..n-1``, one start node per rover, one shared end node.
Every vehicle starts at its rover's node and ends at the shared end node,
whose incoming arcs cost 0, so routes are open paths.  The arc cost into a
task is the vehicle's travel time plus the task's duration, as an integer
number of milliseconds (``_SCALE`` = 1000 per second; the plan's cost is
recomputed from the Problem in floating point afterwards).  The costs go in
as transit *matrices* (``RegisterTransitMatrix``), evaluated inside the
solver, not as Python callbacks; rovers of the same speed share one matrix.
Capability is a vehicle restriction per task (the task's vehicle variable).
Min-max adds a dimension of the same cost with a global span cost, so the
longest route dominates the objective.

Search: the first solution strategy is ``AUTOMATIC`` (OR-Tools chooses from
the model: path-cheapest-arc here, path-most-constrained-arc when some task
has one allowed rover), then guided local search, which the OR-Tools routing
guide calls generally the most efficient metaheuristic for vehicle routing.
The time limit covers everything: building the matrices and the model is
timed and only the rest of the budget goes to the search.

A problem with windows, shifts, end points or capacities (:func:`_timed_model`)
gets one end node per rover at its end point (for an open end, a node every
task reaches in zero time), a *time dimension* and, with capacities, a
*capacity dimension*.  Its transit matrix is OR-Tools' convention, the
service time at the tail plus the travel time, ``dur_i + t(i, j)`` (the same
total as the arc costs into tasks, so it also serves as the cost), in
milliseconds rounded up; the cumul of a task is its start of service, with
slack for waiting; windows are ``CumulVar(task).SetRange(open, close)``
(opening rounded up, closing down), the shift is the start node's cumul
fixed at the shift start and the end node's at most the shift end; demands
(thousandths, rounded up) go in as a unary transit *vector*
(``RegisterUnaryTransitVector``) against each vehicle's capacity (rounded
down) with ``AddDimensionWithVehicleCapacity``.  So a plan OR-Tools accepts
is feasible in the real numbers (checked by :mod:`marsmarket.timing`).
``makespan`` puts a global span cost of 100 on the time dimension beside
the arc costs, ``weighted`` a span cost of 1 beside ``alpha`` times them.
"""

from __future__ import annotations

import time

import numpy as np
from ortools.constraint_solver import pywrapcp, routing_enums_pb2

from marsmarket.errors import InfeasibleError
from marsmarket.feasible import routes_feasible
from marsmarket.plan import Plan
from marsmarket.problem import Problem
from marsmarket.solvers._common import routes_value, solver_logs
from marsmarket.solvers._formulation import resolve_objective
from marsmarket.solvers.results import SolveResult

__all__ = ["solve_routing"]

_SCALE = 1000.0  # integer cost units per second (milliseconds)
_MIN_SEARCH = 0.01  # seconds the search always gets, even when building used the budget up
_DEMAND_SCALE = 1000.0  # integer load units per unit of demand


def _up(x: np.ndarray) -> np.ndarray:
    """Seconds to integer milliseconds, rounded up (float noise below 1e-6 ms rounded off first)."""
    return np.ceil(np.round(np.asarray(x, dtype=float) * _SCALE, 6)).astype(np.int64)


def _down(x: float) -> int:
    """Seconds to integer milliseconds, rounded down."""
    return int(np.floor(np.round(x * _SCALE, 6)))


def _cost_matrix(problem: Problem, speed: float) -> np.ndarray:
    """Integer arc costs (ms) for rovers of ``speed``: rows = from node, columns = to node."""
    n, m = problem.n_tasks, problem.n_rovers
    c = np.zeros((n + m + 1, n + m + 1), dtype=np.int64)
    c[:n, :n] = np.rint(_SCALE * (problem.dist / speed + problem.durations[None, :]))
    c[n : n + m, :n] = np.rint(_SCALE * (problem.start_dist / speed + problem.durations[None, :]))
    return c  # columns n.. (starts, the end) stay 0: arcs into the end are free


def _timed_matrix(problem: Problem, speed: float) -> np.ndarray:
    """Transit (ms, up) for rovers of ``speed`` over [tasks, starts, ends]: service at the tail plus travel."""
    n, m = problem.n_tasks, problem.n_rovers
    c = np.zeros((n + 2 * m, n + 2 * m), dtype=np.int64)
    dur = problem.durations
    c[:n, :n] = _up(dur[:, None] + problem.dist / speed)
    np.fill_diagonal(c[:n, :n], 0)
    c[n : n + m, :n] = _up(problem.start_dist / speed)
    c[:n, n + m :] = _up(dur[:, None] + problem.end_dist.T / speed)
    return c  # start -> own end (an idle rover) stays 0


def _open_model(problem: Problem, objective: str) -> tuple[pywrapcp.RoutingIndexManager, pywrapcp.RoutingModel]:
    """Today's model: open paths into one shared end node, arc costs into tasks."""
    n, m = problem.n_tasks, problem.n_rovers
    end = n + m
    manager = pywrapcp.RoutingIndexManager(n + m + 1, m, [n + k for k in range(m)], [end] * m)
    routing = pywrapcp.RoutingModel(manager)
    # one transit matrix per distinct speed, evaluated by the solver itself
    by_speed: dict[float, int] = {}
    evaluators = []
    for k in range(m):
        v = float(problem.speeds[k])
        if v not in by_speed:
            by_speed[v] = routing.RegisterTransitMatrix(_cost_matrix(problem, v).tolist())
        evaluators.append(by_speed[v])
    if len(by_speed) == 1:
        routing.SetArcCostEvaluatorOfAllVehicles(evaluators[0])
    else:
        for k, ev in enumerate(evaluators):
            routing.SetArcCostEvaluatorOfVehicle(ev, k)
    _restrict_vehicles(problem, manager, routing)
    if objective == "minmax":
        longest = int(max(_cost_matrix(problem, v).max() for v in by_speed))
        routing.AddDimensionWithVehicleTransits(evaluators, 0, longest * max(1, n), True, "cost")
        routing.GetDimensionOrDie("cost").SetGlobalSpanCostCoefficient(100)
    return manager, routing


def _restrict_vehicles(problem: Problem, manager: pywrapcp.RoutingIndexManager, routing: pywrapcp.RoutingModel) -> None:
    """Capability: each task's vehicle variable takes only the rovers that can do it."""
    m = problem.n_rovers
    for t in range(problem.n_tasks):
        allowed = [k for k in range(m) if problem.capable[k, t]]
        if len(allowed) < m:
            # SetAllowedVehiclesForIndex's binding rejects Python lists in
            # OR-Tools 9.15 (absl::Span); restricting the vehicle variable is
            # the same restriction
            routing.VehicleVar(manager.NodeToIndex(t)).SetValues(allowed)


def _timed_model(problem: Problem, objective: str) -> tuple[pywrapcp.RoutingIndexManager, pywrapcp.RoutingModel]:
    """The constrained model: an end node per rover, a time dimension, a capacity dimension."""
    from marsmarket.solvers._timed import time_bounds

    n, m = problem.n_tasks, problem.n_rovers
    manager = pywrapcp.RoutingIndexManager(n + 2 * m, m, [n + k for k in range(m)], [n + m + k for k in range(m)])
    routing = pywrapcp.RoutingModel(manager)
    by_speed: dict[float, np.ndarray] = {}
    transit: dict[float, int] = {}
    for v in sorted({float(x) for x in problem.speeds}):
        by_speed[v] = _timed_matrix(problem, v)
        transit[v] = routing.RegisterTransitMatrix(by_speed[v].tolist())
    evaluators = [transit[float(v)] for v in problem.speeds]
    alpha = float(problem.alpha) if objective == "weighted" else 1.0
    if alpha == 1.0:
        costs = evaluators
    else:
        scaled = {
            v: routing.RegisterTransitMatrix(np.rint(alpha * c).astype(np.int64).tolist()) for v, c in by_speed.items()
        }
        costs = [scaled[float(v)] for v in problem.speeds]
    for k, ev in enumerate(costs):
        routing.SetArcCostEvaluatorOfVehicle(ev, k)
    _restrict_vehicles(problem, manager, routing)
    # time: cumul = start of service; slack = waiting; horizon past every window and shift end
    finite = [x for x in (*problem.windows[:, 1].tolist(), *problem.shifts[:, 1].tolist()) if np.isfinite(x)]
    horizon = time_bounds(problem).horizon + float(problem.end_dist.max(initial=0.0) / problem.speeds.min())
    cap = int(_up(np.array(max([horizon, *finite]))) + 1)
    routing.AddDimensionWithVehicleTransits(evaluators, cap, cap, False, "time")
    time_dim = routing.GetDimensionOrDie("time")
    opens, closes = _up(problem.windows[:, 0]), problem.windows[:, 1]
    for t in range(n):
        hi = _down(float(closes[t])) if np.isfinite(closes[t]) else cap
        time_dim.CumulVar(manager.NodeToIndex(t)).SetRange(int(min(opens[t], cap)), int(min(hi, cap)))
    shift0 = _up(problem.shifts[:, 0])
    for k in range(m):
        time_dim.CumulVar(routing.Start(k)).SetRange(int(shift0[k]), int(shift0[k]))
        if np.isfinite(problem.shifts[k, 1]):
            time_dim.CumulVar(routing.End(k)).SetMax(_down(float(problem.shifts[k, 1])))
    if objective != "minsum":
        time_dim.SetGlobalSpanCostCoefficient(100 if objective == "makespan" else 1)
    if np.isfinite(problem.capacities).any():
        demand = np.zeros(n + 2 * m, dtype=np.int64)
        demand[:n] = np.ceil(np.round(problem.demands * _DEMAND_SCALE, 6))
        spare = int(demand.sum()) + 1
        caps = [int(np.floor(np.round(c * _DEMAND_SCALE, 6))) if np.isfinite(c) else spare for c in problem.capacities]
        load = routing.RegisterUnaryTransitVector(demand.tolist())
        routing.AddDimensionWithVehicleCapacity(load, 0, caps, True, "load")
    return manager, routing


def solve_routing(
    problem: Problem, time_limit: float = 5.0, objective: str | None = None, seed: int = 0
) -> SolveResult:
    """Best plan OR-Tools routing finds within ``time_limit`` seconds (model building included).

    Parameters
    ----------
    problem
        The problem.
    time_limit
        Wall seconds for everything (matrices, model, search, extraction);
        the search gets what building left, at least 10 ms.
    objective
        ``"minsum"``, ``"minmax"`` (untimed), ``"makespan"`` or ``"weighted"``;
        ``None``: the problem's own.
    seed
        Unused by OR-Tools routing's search (it is deterministic for a given
        time budget up to timing); kept for a uniform signature.

    Returns
    -------
    SolveResult
        The plan, its cost recomputed from the Problem, runtime, ``method="routing"``.

    Raises
    ------
    RuntimeError
        When OR-Tools finds no plan within the time limit.

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r1", 0, 0), Rover("r2", 10, 0)), (Task("a", 1, 0), Task("b", 9, 0)))
    >>> solve_routing(p, time_limit=0.2).objective
    2.0
    """
    del seed
    problem, goal, timed = resolve_objective(problem, objective)
    if problem.unassignable:
        raise InfeasibleError(f"no rover can do tasks {', '.join(problem.unassignable)}")
    t0 = time.perf_counter()
    m = problem.n_rovers
    manager, routing = _timed_model(problem, goal) if timed else _open_model(problem, goal)
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.log_search = solver_logs()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.AUTOMATIC
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    remaining = max(_MIN_SEARCH, time_limit - (time.perf_counter() - t0))
    params.time_limit.FromMilliseconds(max(1, int(1000 * remaining)))
    sol = routing.SolveWithParameters(params)
    if sol is None:
        raise RuntimeError(f"OR-Tools routing found no solution within {time_limit:g} s")
    routes: list[list[int]] = []
    for k in range(m):
        route: list[int] = []
        idx = sol.Value(routing.NextVar(routing.Start(k)))
        while not routing.IsEnd(idx):
            route.append(manager.IndexToNode(idx))
            idx = sol.Value(routing.NextVar(idx))
        routes.append(route)
    if timed and not routes_feasible(problem, routes):  # pragma: no cover - the rounding is on the safe side
        raise RuntimeError("OR-Tools' plan breaks a window, shift or capacity in the real numbers")
    plan = Plan.from_indices(problem, routes)
    return SolveResult.heuristic(plan, routes_value(problem, routes, goal), time.perf_counter() - t0, "routing", goal)
