"""Feasible insertion and removal in a timed route: windows, shift, end point and capacity kept.

One implementation for the rover's scheduler (on what its atlas knows) and
the solvers (on a whole :class:`~marsmarket.problem.Problem`): both describe
one rover as a :class:`RoverTimes` (distances from its start, between tasks
and to its end point, the tasks' durations, windows and demands, its speed,
shift and capacity).  It sits beside :mod:`marsmarket.problem` because the
core (scheduling) and ``solvers`` both use it, and ``solvers`` may not import
``scheduling`` (DESIGN.md's dependency rule).

For a route whose earliest-start schedule is feasible (:func:`timed_schedule`,
the arithmetic of :func:`marsmarket.timing.route_schedule`), inserting task
``j`` at position ``p`` (before ``route[p]``; ``p = len(route)`` appends) is
checked in O(1) per position, vectorised over every position and candidate:

* ``j`` starts at ``max(finish_prev + leg / v, open_j) <= close_j``;
* the next task is reached by its *latest start* ``ls`` (computed backwards:
  the last task must finish, and reach the end point if the rover returns,
  by the shift end; each earlier one early enough for the next), or, when
  appended, ``j`` itself finishes (and returns) by the shift end;
* the load plus ``demand_j`` stays within the capacity.

The new end time follows from the push-forward of Savelsbergh (1992): the
next task starts ``push = max(0, new_arrival - start)`` later, and each
later wait absorbs part of it, so the route ends
``max(0, push - waits after it)`` later.  Removing a task keeps a route
feasible when distances obey the triangle inequality (every later task is
reached no later), so a removal needs no check.

Limits (window closes, the shift end, the capacity) are widened by
:data:`marsmarket.timing.TIME_RTOL` exactly as :mod:`marsmarket.timing`
widens them.

References
----------
.. [1] M. W. P. Savelsbergh, "The Vehicle Routing Problem with Time Windows: Minimizing Route Duration",
       *ORSA Journal on Computing* 4(2):146-154, 1992.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from marsmarket.problem import Problem
from marsmarket.timing import TIME_RTOL, route_violations

__all__ = [
    "RoverTimes",
    "Timed",
    "feasible_insertions",
    "feasible_repair",
    "routes_feasible",
    "timed_feasible",
    "timed_insertions",
    "timed_removals",
    "timed_schedule",
]


def _slack(x: np.ndarray | float) -> np.ndarray:
    """A bound widened as :func:`marsmarket.timing.exceeds` widens it (infinite stays infinite)."""
    x = np.asarray(x, dtype=float)
    return x + TIME_RTOL * np.maximum(1.0, np.abs(np.where(np.isfinite(x), x, 0.0)))


@dataclass(frozen=True)
class RoverTimes:
    """What the timed arithmetic needs of one rover, in its task indices.

    Attributes
    ----------
    start, end : ndarray
        Distances (m) from the rover's start to every task, and from every task to its end point (0 if open).
    dist
        Task-to-task distances (symmetric), indexed like a numpy matrix.
    durations, demands : ndarray
        Every task's duration (s) and demand.
    windows : ndarray, shape (n, 2)
        Every task's ``(open, close)`` (no window: ``(0, inf)``).
    capable : ndarray of bool
        Whether the rover can do each task.
    speed, shift_start, shift_end, capacity
        The rover's speed (m/s), shift (s; no shift: ``0, inf``) and capacity (``inf``: none).
    returns
        Whether the route ends at the end point.
    """

    start: np.ndarray
    dist: Any
    end: np.ndarray
    durations: np.ndarray
    windows: np.ndarray
    demands: np.ndarray
    capable: np.ndarray
    speed: float
    shift_start: float
    shift_end: float
    capacity: float
    returns: bool

    @classmethod
    def of(cls, problem: Problem, rover: int) -> RoverTimes:
        """Rover ``rover`` of ``problem``.

        Examples
        --------
        >>> from marsmarket.scenarios import mars
        >>> RoverTimes.of(mars(0, rocks=3, rovers=1), 0).shift_end
        inf
        """
        k = rover
        return cls(
            start=problem.start_dist[k],
            dist=problem.dist,
            end=problem.end_dist[k],
            durations=problem.durations,
            windows=problem.windows,
            demands=problem.demands,
            capable=problem.capable[k],
            speed=float(problem.speeds[k]),
            shift_start=float(problem.shifts[k, 0]),
            shift_end=float(problem.shifts[k, 1]),
            capacity=float(problem.capacities[k]),
            returns=bool(problem.returns[k]),
        )


@dataclass(frozen=True)
class Timed:
    """The earliest-start schedule of a route (arrays in route order): as :class:`marsmarket.timing.RouteSchedule`."""

    start: np.ndarray
    finish: np.ndarray
    wait: np.ndarray
    end_time: float
    load: float
    cost: float


def timed_schedule(rt: RoverTimes, route: Sequence[int]) -> Timed:
    """When the rover starts and finishes each task of ``route`` (waiting for windows to open), its end and cost.

    The arithmetic of :func:`marsmarket.timing.route_schedule`; ``cost`` is the minsum cost (travel, the leg to
    the end point included, plus durations).

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r", 0, 0, shift=(10, 100), end="return"),), (Task("a", 3, 4, 2.0, window=(20, 30)),))
    >>> s = timed_schedule(RoverTimes.of(p, 0), [0])
    >>> s.start.tolist(), s.end_time, s.cost
    ([20.0], 27.0, 12.0)
    """
    idx = [int(j) for j in route]
    k = len(idx)
    start, finish, wait = np.empty(k), np.empty(k), np.empty(k)
    v = rt.speed
    t = rt.shift_start
    prev = -1
    travel = 0.0
    dur = 0.0
    for i, j in enumerate(idx):
        leg = float(rt.start[j] if prev < 0 else rt.dist[prev, j])
        travel += leg
        arrival = t + leg / v
        start[i] = max(arrival, float(rt.windows[j, 0]))
        wait[i] = start[i] - arrival
        d = float(rt.durations[j])
        dur += d
        finish[i] = start[i] + d
        t, prev = float(finish[i]), j
    if k and rt.returns:
        back = float(rt.end[prev])
        travel += back
        t += back / v
    load = float(rt.demands[idx].sum()) if k else 0.0
    return Timed(start, finish, wait, t, load, travel / v + dur if k else 0.0)


def timed_feasible(rt: RoverTimes, route: Sequence[int], sched: Timed | None = None) -> bool:
    """Whether ``route`` meets every window, the shift end and the capacity (and the rover can do each task).

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r", 0, 0),), (Task("a", 3, 4, window=(0, 5)), Task("b", 0, 1)))
    >>> timed_feasible(RoverTimes.of(p, 0), [0, 1]), timed_feasible(RoverTimes.of(p, 0), [1, 0])
    (True, False)
    """
    if not len(route):
        return True
    s = timed_schedule(rt, route) if sched is None else sched
    r = np.asarray(route, dtype=np.intp)
    return bool(
        rt.capable[r].all()
        and (s.start <= _slack(rt.windows[r, 1])).all()
        and s.end_time <= _slack(rt.shift_end)
        and s.load <= _slack(rt.capacity)
    )


def timed_insertions(
    rt: RoverTimes, route: Sequence[int], tasks: Sequence[int] | np.ndarray, objective: str = "minsum"
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The best feasible insertion of each task into the feasible ``route``: bid, position and min-sum increase.

    The bid is the min-sum increase (``"minsum"``), the route's end time after
    the insertion (``"minmax"``/``"makespan"``), or that end time plus
    ``alpha`` times the increase (``"weighted"``, with ``alpha = 1``; see
    :func:`feasible_insertions` for a problem's).  ``inf`` where the task fits
    nowhere (or the rover cannot do it); ties go to the earliest position.

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r", 0, 0, capacity=1.0),), (Task("a", 2, 0, demand=1.0), Task("b", 1, 0, window=(0, 1))))
    >>> bid, pos, _ = timed_insertions(RoverTimes.of(p, 0), [1], [0])  # before b, b would start at 3 > 1
    >>> bid.tolist(), pos.tolist()
    ([1.0], [1])
    """
    return _insertions(rt, route, tasks, objective, 1.0)


def _insertions(
    rt: RoverTimes, route: Sequence[int], tasks: Sequence[int] | np.ndarray, objective: str, alpha: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    cand = np.asarray(tasks, dtype=np.intp)
    r = np.asarray(route, dtype=np.intp)
    v = rt.speed
    s0, s1 = rt.shift_start, float(_slack(rt.shift_end))
    opens, closes = rt.windows[cand, 0], _slack(rt.windows[cand, 1])
    dur = rt.durations
    ret = rt.end / v if rt.returns else np.zeros(rt.end.shape)
    sched = timed_schedule(rt, route)
    size = r.size
    # previous node of each position: the start (p = 0) or route[p - 1]
    prev_finish = np.r_[s0, sched.finish] if size else np.array([s0])
    to_cand = rt.dist[np.ix_(r, cand)] if size else np.zeros((0, cand.size))
    from_prev = np.vstack([rt.start[cand][None, :], to_cand]) / v  # (size + 1, c)
    arrive = prev_finish[:, None] + from_prev
    start = np.maximum(arrive, opens[None, :])
    ok = start <= closes[None, :]
    finish = start + dur[cand][None, :]
    # the end: appended tasks finish (and return) by the shift end
    ok[size] &= finish[size] + ret[cand] <= s1
    old_leg = np.zeros(size + 1)
    new_leg = np.zeros((size + 1, cand.size))
    new_leg[size] = from_prev[size] + ret[cand]
    old_leg[size] = ret[r[-1]] if size else 0.0
    push_end = np.zeros((size + 1, cand.size))
    push_end[size] = np.maximum(0.0, finish[size] + ret[cand] - sched.end_time)
    if size:
        # latest start of each route task that keeps the rest of the route feasible
        close_of = _slack(rt.windows[r, 1])
        legs = (rt.dist[r[:-1], r[1:]] / v).tolist()
        durs = dur[r].tolist()
        latest = np.empty(size)
        latest[-1] = min(float(close_of[-1]), s1 - durs[-1] - float(ret[r[-1]]))
        for q in range(size - 2, -1, -1):
            latest[q] = min(float(close_of[q]), latest[q + 1] - durs[q] - legs[q])
        to_next = to_cand / v  # (size, c): route[p] <-> candidate
        arrive_next = finish[:size] + to_next
        ok[:size] &= arrive_next <= latest[:, None]
        push = np.maximum(0.0, arrive_next - sched.start[:, None])
        waits_after = np.r_[np.cumsum(sched.wait[::-1])[::-1][1:], 0.0]  # waits at positions q + 1 ..
        push_end[:size] = np.maximum(0.0, push - waits_after[:, None])
        old_leg[:size] = np.r_[rt.start[r[0]], rt.dist[r[:-1], r[1:]]] / v
        new_leg[:size] = from_prev[:size] + to_next
    ok &= (rt.capable[cand] & (sched.load + rt.demands[cand] <= _slack(rt.capacity)))[None, :]
    delta = new_leg - old_leg[:, None] + dur[cand][None, :]
    end_after = sched.end_time + push_end
    if objective == "minsum":
        bid = delta
    elif objective in ("minmax", "makespan"):
        bid = end_after
    elif objective == "weighted":
        bid = end_after + alpha * delta
    else:
        raise ValueError(f"objective: unknown {objective!r}")
    bid = np.where(ok, bid, np.inf)
    pos = bid.argmin(axis=0)
    cols = np.arange(cand.size)
    return bid[pos, cols], pos.astype(np.intp), delta[pos, cols]


def timed_removals(rt: RoverTimes, route: Sequence[int]) -> np.ndarray:
    """Min-sum cost (s) saved by splicing each task of ``route`` out alone (the leg to the end point included).

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r", 0, 0, end="return"),), (Task("a", 0, 3), Task("b", 0, 6)))
    >>> timed_removals(RoverTimes.of(p, 0), [0, 1]).tolist()
    [0.0, 6.0]
    """
    r = np.asarray(route, dtype=np.intp)
    if not r.size:
        return np.zeros(0)
    back = rt.end[r] if rt.returns else np.zeros(r.size)
    into = np.concatenate(([rt.start[r[0]]], rt.dist[r[:-1], r[1:]]))  # prev -> route[i]
    out_of = np.concatenate((into[1:], [back[-1]]))  # route[i] -> next (or the end point)
    # prev -> next, skipping route[i]: the start for i = 0, the end point (or nothing) for the last
    skip = np.empty(r.size)
    skip[1:-1] = rt.dist[r[:-2], r[2:]]
    if r.size > 1:
        skip[0] = rt.start[r[1]]
        skip[-1] = back[-2]
    else:
        skip[0] = 0.0
    return np.asarray((into + out_of - skip) / rt.speed + rt.durations[r], dtype=float)


def feasible_insertions(
    problem: Problem, rover: int, route: Sequence[int], tasks: Sequence[int] | np.ndarray, objective: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`timed_insertions` for rover ``rover`` of ``problem`` (``"weighted"`` with the problem's ``alpha``).

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r", 0, 0, capacity=1.0),), (Task("a", 2, 0, demand=1.0), Task("b", 1, 0, window=(0, 1))))
    >>> bid, pos, _ = feasible_insertions(p, 0, [], [0, 1], "minsum")
    >>> bid.tolist(), pos.tolist()
    ([2.0, 1.0], [0, 0])
    """
    return _insertions(RoverTimes.of(problem, rover), route, tasks, objective, float(problem.alpha))


def routes_feasible(problem: Problem, routes: Sequence[Sequence[int]]) -> bool:
    """Whether every route meets its windows, shift, capacity (by :func:`marsmarket.timing.route_violations`).

    Examples
    --------
    >>> from marsmarket.scenarios import mars
    >>> routes_feasible(mars(0, rocks=3, rovers=1), [[0, 1, 2]])
    True
    """
    return all(not route_violations(problem, k, list(r)) for k, r in enumerate(routes))


def feasible_repair(problem: Problem, routes: Sequence[Sequence[int]], objective: str) -> list[list[int]] | None:
    """Insert every task missing from ``routes`` at its best feasible place (index order); ``None`` if one fits nowhere.

    Examples
    --------
    >>> from marsmarket.scenarios import mars
    >>> sorted(t for r in feasible_repair(mars(0, rocks=4, rovers=2), [[0], []], "minsum") for t in r)
    [0, 1, 2, 3]
    """
    out = [list(r) for r in routes]
    seen = {t for r in out for t in r}
    for t in (t for t in range(problem.n_tasks) if t not in seen):
        best: tuple[float, int, int] | None = None
        for k in range(problem.n_rovers):
            bid, pos, _ = feasible_insertions(problem, k, out[k], [t], objective)
            if np.isfinite(bid[0]) and (best is None or bid[0] < best[0] - 1e-12):
                best = (float(bid[0]), k, int(pos[0]))
        if best is None:
            return None
        _, k, at = best
        out[k].insert(at, t)
    return out
