"""The clock of a route: arrival, wait, start and finish of each task, and the checks of the constrained model.

Semantics (docs/architecture.md, the constrained model): a rover leaves its
start at its shift start (0 if it has none); it arrives at each task one leg
(distance / speed) after finishing the previous one; service starts at
``max(arrival, open)`` (an early rover waits) and must start by ``close``;
it finishes ``duration`` later.  A rover that returns drives on to its end
point after its last task; its route ends there.  The whole route (and the
return) must be done by the shift end, and the demands of its tasks must fit
its capacity.  An empty route costs 0 and ends at the shift start.

Comparisons against windows, shifts and capacities allow :data:`TIME_RTOL`
(relative) so that a schedule whose sums round a hair past a bound (Solomon's
integer windows with one-decimal legs) is not called late.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from marsmarket.problem import Problem

if TYPE_CHECKING:
    from marsmarket.plan import Plan

__all__ = [
    "TIME_RTOL",
    "RouteSchedule",
    "exceeds",
    "plan_objective",
    "route_schedule",
    "route_violations",
    "routes_objective",
    "unreachable_tasks",
]

#: Relative tolerance of every bound check (window close, shift end, capacity).
TIME_RTOL = 1e-9


def exceeds(value: float, bound: float) -> bool:
    """Whether ``value`` is past ``bound`` by more than :data:`TIME_RTOL` (relative, at least 1 absolute unit).

    Examples
    --------
    >>> exceeds(10.000000000001, 10.0), exceeds(10.1, 10.0), exceeds(5.0, float("inf"))
    (False, True, False)
    """
    return value > bound + TIME_RTOL * max(1.0, abs(bound))


@dataclass(frozen=True)
class RouteSchedule:
    """The timed route of one rover (arrays in route order).

    Attributes
    ----------
    arrival, wait, start, finish : ndarray, shape (len(route),)
        When the rover reaches each task, how long it waits for the window to
        open, when service starts and when it ends (mission seconds).
    end_time
        Arrival at the end point if the rover returns, else the last finish;
        the shift start for an empty route.
    load
        Sum of the route's demands.
    travel
        Travel time (s), the leg to the end point included when it returns
        (:meth:`~marsmarket.problem.Problem.route_travel`).
    duration
        Sum of the route's task durations (s).
    """

    arrival: np.ndarray
    wait: np.ndarray
    start: np.ndarray
    finish: np.ndarray
    end_time: float
    load: float
    travel: float
    duration: float

    @property
    def cost(self) -> float:
        """The route's minsum cost, travel + duration (waiting not counted): ``Problem.route_cost`` exactly."""
        return self.travel + self.duration


def route_schedule(problem: Problem, rover: int, route: Sequence[int]) -> RouteSchedule:
    """The schedule of rover index ``rover`` doing the task indices ``route`` in order.

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r", 0, 0, shift=(10, 100), end="return"),), (Task("a", 3, 4, 2.0, window=(20, 30)),))
    >>> s = route_schedule(p, 0, [0])
    >>> s.arrival.tolist(), s.wait.tolist(), s.start.tolist(), s.finish.tolist(), s.end_time
    ([15.0], [5.0], [20.0], [22.0], 27.0)
    >>> s.cost == p.route_cost(0, [0])
    True
    """
    idx = [int(j) for j in route]
    k = len(idx)
    arrival, wait, start, finish = (np.empty(k) for _ in range(4))
    speed = float(problem.speeds[rover])
    t = float(problem.shifts[rover, 0])
    prev = -1
    for i, j in enumerate(idx):
        leg = problem.start_dist[rover, j] if prev < 0 else problem.dist[prev, j]
        arrival[i] = t + float(leg) / speed
        start[i] = max(arrival[i], float(problem.windows[j, 0]))
        wait[i] = start[i] - arrival[i]
        finish[i] = start[i] + float(problem.durations[j])
        t, prev = float(finish[i]), j
    if k and problem.returns[rover]:
        t += float(problem.end_dist[rover, prev]) / speed
    for a in (arrival, wait, start, finish):
        a.setflags(write=False)
    return RouteSchedule(
        arrival=arrival,
        wait=wait,
        start=start,
        finish=finish,
        end_time=t,
        load=float(problem.demands[idx].sum()) if k else 0.0,
        travel=problem.route_travel(rover, idx),
        duration=float(problem.durations[idx].sum()) if k else 0.0,
    )


def route_violations(problem: Problem, rover: int, route: Sequence[int]) -> list[str]:
    """Every window missed, the shift overrun and the capacity exceeded by the route, one sentence each.

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r", 0, 0, shift=(0, 4.5), capacity=1),), (Task("a", 3, 4, window=(0, 4), demand=2),))
    >>> for v in route_violations(p, 0, [0]):
    ...     print(v)
    task 'a' starts at 5 s, after its window closes at 4 s
    rover 'r' is done at 5 s, after its shift ends at 4.5 s
    rover 'r' carries 2, more than its capacity 1
    """
    s = route_schedule(problem, rover, route)
    rid = problem.rovers[rover].id
    out: list[str] = []
    for i, j in enumerate(int(j) for j in route):
        close = float(problem.windows[j, 1])
        if exceeds(float(s.start[i]), close):
            out.append(
                f"task {problem.tasks[j].id!r} starts at {s.start[i]:.10g} s, after its window closes at {close:g} s"
            )
    shift_end = float(problem.shifts[rover, 1])
    if exceeds(s.end_time, shift_end):
        where = "back at its end point" if problem.returns[rover] else "done"
        out.append(f"rover {rid!r} is {where} at {s.end_time:.10g} s, after its shift ends at {shift_end:g} s")
    cap = float(problem.capacities[rover])
    if exceeds(s.load, cap):
        out.append(f"rover {rid!r} carries {s.load:g}, more than its capacity {cap:g}")
    return out


def routes_objective(problem: Problem, routes: Sequence[Sequence[int]]) -> float:
    """The objective of per-rover task-index routes (rover order) under ``problem.objective``.

    ``minsum`` is the sum of route costs (exactly :meth:`marsmarket.plan.Plan.cost`),
    ``makespan`` the latest :attr:`RouteSchedule.end_time` over rovers, and
    ``weighted`` makespan + ``alpha`` * minsum.

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r", 0, 0), Rover("s", 10, 0)), (Task("a", 3, 4), Task("b", 10, 1)), objective="weighted")
    >>> routes_objective(p, [[0], [1]])
    11.0
    """
    minsum = float(sum(problem.route_cost(k, list(seq)) for k, seq in enumerate(routes)))
    if problem.objective == "minsum":
        return minsum
    makespan = max(route_schedule(problem, k, seq).end_time for k, seq in enumerate(routes))
    if problem.objective == "makespan":
        return makespan
    return makespan + problem.alpha * minsum


def plan_objective(problem: Problem, plan: Plan) -> float:
    """The objective of ``plan`` under ``problem.objective`` (see :func:`routes_objective`).

    Raises :class:`~marsmarket.errors.PlanError` on ids the problem does not know.

    Examples
    --------
    >>> from marsmarket.plan import Plan
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r", 0, 0, end="return"),), (Task("a", 3, 4),), objective="makespan")
    >>> plan_objective(p, Plan({"r": ["a"]}))
    10.0
    """
    return routes_objective(problem, plan.to_indices(problem))


def unreachable_tasks(problem: Problem) -> dict[str, str]:
    """Tasks that no rover can do alone, with the reason: ``{task id: why}`` in task order.

    A task is unreachable when every rover either lacks its instrument, has a
    capacity below its demand, or cannot, leaving its start at its shift
    start and driving straight to it, start it by its window's close and be
    done (and back at its end point, if it returns) by its shift end.  A
    problem with such a task has no feasible plan.

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem(
    ...     (Rover("r", 0, 0, capacity=2),),
    ...     (Task("far", 100, 0, window=(0, 50)), Task("heavy", 1, 0, demand=3), Task("ok", 1, 1)),
    ... )
    >>> for tid, why in unreachable_tasks(p).items():
    ...     print(tid, "-", why)
    far - no rover can start it by its window's close (50 s) and finish within its shift
    heavy - its demand 3 exceeds every capable rover's capacity
    >>> unreachable_tasks(Problem((Rover("r", 0, 0, shift=(0, 10)),), (Task("t", 20, 0),)))
    {'t': 'no rover can reach it and finish within its shift'}
    """
    out: dict[str, str] = {}
    if problem.n_tasks == 0:
        return out
    speeds = problem.speeds[:, None]
    start = np.maximum(problem.shifts[:, :1] + problem.start_dist / speeds, problem.windows[None, :, 0])
    finish = start + problem.durations[None, :] + problem.end_dist / speeds
    close = problem.windows[None, :, 1]
    on_time = start <= close + TIME_RTOL * np.maximum(1.0, np.abs(close))
    shift_end = problem.shifts[:, 1:]
    in_shift = finish <= shift_end + TIME_RTOL * np.maximum(1.0, shift_end)
    caps = problem.capacities[:, None]
    fits = problem.demands[None, :] <= caps + TIME_RTOL * np.maximum(1.0, caps)
    capable = problem.capable
    for j, task in enumerate(problem.tasks):
        if not capable[:, j].any():
            out[task.id] = "no rover carries its instrument"
        elif not (capable[:, j] & fits[:, j]).any():
            out[task.id] = f"its demand {task.demand:g} exceeds every capable rover's capacity"
        elif not (capable[:, j] & fits[:, j] & on_time[:, j] & in_shift[:, j]).any():
            close_j = float(problem.windows[j, 1])
            when = f"start it by its window's close ({close_j:g} s)" if np.isfinite(close_j) else "reach it"
            out[task.id] = f"no rover can {when} and finish within its shift"
    return out
