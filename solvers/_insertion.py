"""Cheapest insertion into open-path routes (used by SSI and to repair subtours)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from marsmarket.problem import Problem

__all__ = ["cheapest_insertion", "insertion_delta", "repair"]


def insertion_delta(problem: Problem, rover: int, route: Sequence[int], task: int) -> tuple[float, int]:
    """Cheapest marginal cost (s) of putting ``task`` into ``route`` and where.

    Returns ``(delta, position)``: inserting at ``position`` (0 = first)
    raises the route cost by ``delta``; ties go to the earliest position.

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r", 0, 0),), (Task("a", 2, 0), Task("b", 1, 0)))
    >>> insertion_delta(p, 0, [0], 1)
    (0.0, 0)
    """
    speed = float(problem.speeds[rover])
    dur = float(problem.durations[task])
    if len(route) == 0:
        return float(problem.start_dist[rover, task]) / speed + dur, 0
    idx = np.asarray(route, dtype=np.intp)
    prev_d = np.concatenate(([problem.start_dist[rover, task]], problem.dist[idx, task]))  # prev -> task
    prev_old = np.concatenate(([problem.start_dist[rover, idx[0]]], problem.dist[idx[:-1], idx[1:]]))  # prev -> next
    next_d = np.concatenate((problem.dist[task, idx], [0.0]))  # task -> next (0 after the end)
    old = np.concatenate((prev_old, [0.0]))
    deltas = (prev_d + next_d - old) / speed + dur
    pos = int(np.argmin(deltas))
    return float(deltas[pos]), pos


def cheapest_insertion(
    problem: Problem, routes: list[list[int]], tasks: Sequence[int], objective: str = "minsum"
) -> list[list[int]]:
    """Insert ``tasks`` one at a time, each where it raises the objective least.

    Tasks are taken in the order given; each goes to the capable rover and
    position with the smallest increase of the route cost (min-sum) or of
    the resulting route cost (min-max).  Ties go to the lowest rover index.
    """
    out = [list(r) for r in routes]
    costs = [problem.route_cost(k, r) for k, r in enumerate(out)]
    for t in tasks:
        best: tuple[float, int, int] | None = None
        for k in range(problem.n_rovers):
            if not problem.capable[k, t]:
                continue
            d, pos = insertion_delta(problem, k, out[k], t)
            key = costs[k] + d if objective == "minmax" else d
            if best is None or key < best[0] - 1e-12:
                best = (key, k, pos)
        if best is None:
            raise ValueError(f"task index {t} has no capable rover")
        _, k, pos = best
        out[k].insert(pos, int(t))
        costs[k] = problem.route_cost(k, out[k])
    return out


def repair(problem: Problem, routes: list[list[int]], objective: str = "minsum") -> list[list[int]]:
    """Complete partial routes: insert every missing task by cheapest insertion."""
    seen = {t for r in routes for t in r}
    missing = [t for t in range(problem.n_tasks) if t not in seen]
    return cheapest_insertion(problem, routes, missing, objective)
