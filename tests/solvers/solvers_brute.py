"""A tiny brute force of the multi-rover open-path problem (Held-Karp per rover, subset DP across rovers)."""

from __future__ import annotations

import itertools
import math

from marsmarket.problem import Problem


def _path_costs(problem: Problem, k: int) -> list[float]:
    n = problem.n_tasks
    v = float(problem.speeds[k])
    full = 1 << n
    # dp[S][j]: cheapest open path from rover k's start over S ending at j
    dp = [[math.inf] * n for _ in range(full)]
    for j in range(n):
        if problem.capable[k, j]:
            dp[1 << j][j] = problem.start_dist[k, j] / v + problem.durations[j]
    for s in range(full):
        for j in range(n):
            c = dp[s][j]
            if c == math.inf:
                continue
            for t in range(n):
                if not s >> t & 1 and problem.capable[k, t]:
                    w = c + problem.dist[j, t] / v + problem.durations[t]
                    if w < dp[s | 1 << t][t]:
                        dp[s | 1 << t][t] = w
    best = [min(row) for row in dp]
    best[0] = 0.0
    return best


def brute_force(problem: Problem, objective: str = "minsum") -> float:
    """Optimal min-sum or min-max value by exhaustive dynamic programming."""
    n = problem.n_tasks
    full = (1 << n) - 1
    combine = max if objective == "minmax" else (lambda a, b: a + b)
    f = _path_costs(problem, 0)
    for k in range(1, problem.n_rovers):
        c = _path_costs(problem, k)
        g = [math.inf] * (full + 1)
        for s in range(full + 1):
            t = s
            while True:  # every subset t of s goes to rover k
                val = combine(f[s ^ t], c[t])
                if val < g[s]:
                    g[s] = val
                if t == 0:
                    break
                t = (t - 1) & s
        f = g
    return f[full]


def enumerate_minsum(problem: Problem) -> float:
    """Plain enumeration (assignments x permutations) for cross-checking the DP on tiny cases."""
    best = math.inf
    n, m = problem.n_tasks, problem.n_rovers
    for assign in itertools.product(range(m), repeat=n):
        if any(not problem.capable[k, t] for t, k in enumerate(assign)):
            continue
        total = 0.0
        for k in range(m):
            tasks = [t for t in range(n) if assign[t] == k]
            total += min(problem.route_cost(k, list(p)) for p in itertools.permutations(tasks))
        best = min(best, total)
    return best
