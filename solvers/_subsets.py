"""Subset dynamic programmes over bitmasks: route-cost families and cover checks.

Task sets are bitmasks (bit ``j`` = task ``j``).  :func:`family` runs
Held-Karp restricted to open paths no dearer than a threshold and returns
every task set a rover can serve within it with its optimal open-path cost.
Because distances obey the triangle inequality and durations are
non-negative, dropping a task never makes a route dearer, so these families
are closed under taking subsets; :func:`downclose` enforces that exactly on
dense boolean tables (2**n entries) and :func:`maximal` lists the maximal
sets, which are all a cover needs.
"""

from __future__ import annotations

import numpy as np

from marsmarket.problem import Problem
from solvers._common import Deadline

__all__ = ["BudgetExceededError", "best_order", "downclose", "family", "maximal"]


class BudgetExceededError(Exception):
    """The enumeration would exceed its state budget (or ran out of time)."""


def _legs(problem: Problem, k: int) -> tuple[np.ndarray, np.ndarray]:
    v = float(problem.speeds[k])
    return problem.dist / v + problem.durations[None, :], problem.start_dist[k] / v + problem.durations


def family(
    problem: Problem, k: int, threshold: float, deadline: Deadline | None = None, max_states: int = 4_000_000
) -> tuple[np.ndarray, np.ndarray]:
    """Every task set rover ``k`` can serve at cost ``<= threshold``, with its cost.

    Returns ``(masks, costs)``: int64 bitmasks (the empty set first) and the
    optimal open-path cost of each.  Raises :class:`BudgetExceededError` past
    ``max_states`` (mask, last task) states or the deadline.

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r", 0, 0),), (Task("a", 1, 0), Task("b", 3, 0)))
    >>> masks, costs = family(p, 0, 2.5)
    >>> masks.tolist(), costs.tolist()
    ([0, 1], [0.0, 1.0])
    """
    n = problem.n_tasks
    legs, first = _legs(problem, k)
    cap = problem.capable[k]
    ok = np.flatnonzero((first <= threshold) & cap)
    bits = np.left_shift(np.int64(1), np.arange(n, dtype=np.int64))
    masks = bits[ok]
    cost = np.full((ok.size, n), np.inf)
    cost[np.arange(ok.size), ok] = first[ok]
    out_m, out_c = [np.zeros(1, np.int64)], [np.zeros(1)]
    states = 0
    while masks.size:
        out_m.append(masks)
        out_c.append(cost.min(axis=1))
        states += masks.size * n
        if states > max_states or (deadline is not None and deadline.expired()):
            raise BudgetExceededError(f"rover {k}: more than {max_states} states or out of time")
        ext = np.full((masks.size, n), np.inf)
        for last in range(n):
            col = cost[:, last]
            sel = np.flatnonzero(np.isfinite(col))
            if sel.size:
                ext[sel] = np.minimum(ext[sel], col[sel, None] + legs[last][None, :])
        ext[(masks[:, None] & bits[None, :]) != 0] = np.inf
        ext[:, ~cap] = np.inf
        r, t = np.nonzero(ext <= threshold)
        new, inv = np.unique(masks[r] | bits[t], return_inverse=True)
        cost = np.full((new.size, n), np.inf)
        np.minimum.at(cost, (inv, t), ext[r, t])
        masks = new
    return np.concatenate(out_m), np.concatenate(out_c)


def downclose(table: np.ndarray, n: int) -> np.ndarray:
    """Close a dense boolean table over ``2**n`` masks under taking subsets (in place)."""
    for b in range(n):
        view = table.reshape(-1, 2, 1 << b)
        view[:, 0, :] |= view[:, 1, :]
    return table


def maximal(masks: np.ndarray, table: np.ndarray, n: int) -> np.ndarray:
    """The masks among ``masks`` with no one-task superset in the dense ``table``."""
    keep = np.ones(masks.size, dtype=bool)
    for b in range(n):
        bit = np.int64(1) << np.int64(b)
        free = (masks & bit) == 0
        keep[free] &= ~table[masks[free] | bit]
    return masks[keep]


def best_order(problem: Problem, k: int, tasks: list[int]) -> list[int]:
    """Cheapest open-path order of ``tasks`` for rover ``k`` (Held-Karp with parents).

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r", 0, 0),), (Task("a", 3, 0), Task("b", 1, 0), Task("c", 2, 0)))
    >>> best_order(p, 0, [0, 1, 2])
    [1, 2, 0]
    """
    q = len(tasks)
    if q <= 1:
        return list(tasks)
    legs, first = _legs(problem, k)
    idx = np.asarray(tasks, dtype=np.intp)
    c = legs[np.ix_(idx, idx)]
    full = 1 << q
    dp = np.full((full, q), np.inf)
    parent = np.full((full, q), -1, dtype=np.intp)
    for j in range(q):
        dp[1 << j, j] = first[idx[j]]
    for s in range(1, full):
        cand = dp[s][:, None] + c  # (last, next)
        nxt = np.argmin(cand, axis=0)
        w = cand[nxt, np.arange(q)]
        for t in range(q):
            if not s >> t & 1 and w[t] < dp[s | 1 << t, t]:
                dp[s | 1 << t, t] = w[t]
                parent[s | 1 << t, t] = nxt[t]
    s, j = full - 1, int(np.argmin(dp[full - 1]))
    order: list[int] = []
    while j >= 0:
        order.append(int(idx[j]))
        s, j = s & ~(1 << j), int(parent[s, j])
    return order[::-1]
