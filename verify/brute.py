"""Exact min-sum optimum of tiny problems by dynamic programming (a test oracle).

Held-Karp per rover (cheapest open path from the rover's start over each
subset of tasks), then a subset DP across rovers.  Exponential: meant for
at most about 10 tasks, as the reference the market and the certificates are
checked against.
"""

from __future__ import annotations

import math

from marsmarket.plan import Plan
from marsmarket.problem import Problem

__all__ = ["MAX_BRUTE_TASKS", "brute_force"]

#: Largest problem :func:`brute_force` accepts.
MAX_BRUTE_TASKS = 12


def _paths(problem: Problem, k: int) -> tuple[list[float], list[list[int]]]:
    """Best open-path cost of rover ``k`` over every subset, and its order."""
    n = problem.n_tasks
    v = float(problem.speeds[k])
    cap = [bool(problem.capable[k, j]) for j in range(n)]
    start = [float(problem.start_dist[k, j]) / v for j in range(n)]
    d = [[float(problem.dist[i, j]) / v for j in range(n)] for i in range(n)]
    dur = [float(x) for x in problem.durations]
    full = 1 << n
    dp = [[math.inf] * n for _ in range(full)]
    parent = [[-1] * n for _ in range(full)]
    for j in range(n):
        if cap[j]:
            dp[1 << j][j] = start[j] + dur[j]
    for s in range(full):
        row = dp[s]
        for j in range(n):
            c = row[j]
            if c == math.inf:
                continue
            for t in range(n):
                if cap[t] and not s >> t & 1:
                    w = c + d[j][t] + dur[t]
                    s2 = s | 1 << t
                    if w < dp[s2][t]:
                        dp[s2][t] = w
                        parent[s2][t] = j
    best = [0.0] + [math.inf] * (full - 1)
    order: list[list[int]] = [[] for _ in range(full)]
    for s in range(1, full):
        j = min(range(n), key=lambda i: dp[s][i])
        best[s] = dp[s][j]
        if best[s] < math.inf:
            seq, cur, last = [], s, j
            while last >= 0:
                seq.append(last)
                last, cur = parent[cur][last], cur & ~(1 << last)
            order[s] = seq[::-1]
    return best, order


def brute_force(problem: Problem) -> tuple[float, Plan | None]:
    """The optimal min-sum cost and an optimal plan (``inf, None`` if infeasible).

    Raises
    ------
    ValueError
        When the problem has more than :data:`MAX_BRUTE_TASKS` tasks.

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r1", 0, 0), Rover("r2", 10, 0)), (Task("a", 1, 0), Task("b", 9, 0), Task("c", 2, 0)))
    >>> cost, plan = brute_force(p)
    >>> cost, dict(plan.routes)
    (3.0, {'r1': ('a', 'c'), 'r2': ('b',)})
    """
    n = problem.n_tasks
    if n > MAX_BRUTE_TASKS:
        raise ValueError(f"problem: brute force takes at most {MAX_BRUTE_TASKS} tasks, got {n}")
    full = (1 << n) - 1
    tables = [_paths(problem, k) for k in range(problem.n_rovers)]
    f = list(tables[0][0])
    choice: list[list[int]] = [[s for s in range(full + 1)]]  # subset given to rover 0
    for k in range(1, problem.n_rovers):
        c = tables[k][0]
        g = [math.inf] * (full + 1)
        pick = [0] * (full + 1)
        for s in range(full + 1):
            t = s
            while True:
                val = f[s ^ t] + c[t]
                if val < g[s]:
                    g[s], pick[s] = val, t
                if t == 0:
                    break
                t = (t - 1) & s
        f = g
        choice.append(pick)
    value = f[full]
    if value == math.inf:
        return math.inf, None
    routes: list[list[int]] = [[] for _ in range(problem.n_rovers)]
    s = full
    for k in range(problem.n_rovers - 1, -1, -1):
        t = choice[k][s] if k > 0 else s
        routes[k] = tables[k][1][t]
        s ^= t
    return float(value), Plan.from_indices(problem, routes)
