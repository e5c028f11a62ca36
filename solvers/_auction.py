"""The loop of every sequential single-item auction with feasibility: SSI's and TeSSI's.

Each round every rover bids on every open task it can fit into its route;
the single lowest bid wins, ties going to the lowest task index, then the
lowest rover index, and the winner inserts the task where it bid.  Only the
winner's route changed, so only its bids are recomputed.  The auction ends
when every task is awarded or no rover can fit any open task: those stay
unallocated (Lagoudakis et al. 2005; Nunes and Gini 2015, Algorithm 1).

The bidding rule is the argument: ``bids(rover, route, tasks) -> (bid,
position)``, ``inf`` where a task fits nowhere.

References
----------
.. [1] M. G. Lagoudakis, E. Markakis, D. Kempe, P. Keskinocak, A. Kleywegt, S. Koenig, C. Tovey, A. Meyerson and
       S. Jain, "Auction-Based Multi-Robot Routing", in *Robotics: Science and Systems I*, 2005.
.. [2] E. Nunes and M. Gini, "Multi-Robot Auctions for Allocation of Tasks with Temporal Constraints", in
       *Proceedings of the 29th AAAI Conference on Artificial Intelligence*, pp. 2110-2116, 2015.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from marsmarket.problem import Problem
from marsmarket.timing import unreachable_tasks

__all__ = ["NO_ROOM", "Bids", "sequential_auction", "unallocated_reasons"]

#: A bidding rule: ``(rover, its route, candidate task indices) -> (bids, insertion positions)``.
Bids = Callable[[int, list[int], np.ndarray], tuple[np.ndarray, np.ndarray]]

#: Why a task every rover could do alone was left: the routes it would join had no room for it.
NO_ROOM = "fits no rover's route (window, shift, capacity) beside the tasks awarded before it"


def sequential_auction(problem: Problem, bids: Bids) -> tuple[list[list[int]], list[int]]:
    """Per-rover task index routes of the auction with bidding rule ``bids``, and the task indices left unallocated.

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> from marsmarket.feasible import feasible_insertions
    >>> p = Problem((Rover("r", 0, 0, capacity=1.0),), (Task("a", 1, 0, demand=1.0), Task("b", 2, 0, demand=1.0)))
    >>> sequential_auction(p, lambda k, route, ts: feasible_insertions(p, k, route, ts, "minsum")[:2])
    ([[0]], [1])
    """
    n, m = problem.n_tasks, problem.n_rovers
    routes: list[list[int]] = [[] for _ in range(m)]
    bid_of = np.full((m, n), np.inf)
    where = np.zeros((m, n), dtype=np.intp)
    open_mask = np.ones(n, dtype=bool)

    def rebid(k: int) -> None:
        ts = np.flatnonzero(open_mask & problem.capable[k])
        bid_of[k] = np.inf
        bid_of[k, ts], where[k, ts] = bids(k, routes[k], ts)

    for k in range(m):
        rebid(k)
    for _ in range(n):
        masked = np.where(open_mask[None, :], bid_of, np.inf)
        best = masked.min(initial=np.inf)
        if not np.isfinite(best):
            break  # no rover can fit any open task
        # lowest bid wins; ties: lowest task index, then lowest rover index
        ks, ts = np.nonzero(masked <= best + 1e-12 * max(1.0, abs(best)))
        order = np.lexsort((ks, ts))
        k, t = int(ks[order[0]]), int(ts[order[0]])
        routes[k].insert(int(where[k, t]), t)
        open_mask[t] = False
        rebid(k)
    return routes, np.flatnonzero(open_mask).tolist()


def unallocated_reasons(problem: Problem, left: Sequence[int]) -> dict[str, str]:
    """``{task id: why}`` of the task indices ``left`` by an auction, in task order.

    A task no rover can do even alone gets the reason of
    :func:`marsmarket.timing.unreachable_tasks`; any other task fitted no
    route once the tasks before it were awarded (:data:`NO_ROOM`).

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r", 0, 0, capacity=1.0),), (Task("a", 1, 0, demand=1.0), Task("b", 2, 0, demand=2.0)))
    >>> unallocated_reasons(p, [1])
    {'b': "its demand 2 exceeds every capable rover's capacity"}
    """
    if not left:
        return {}
    alone = unreachable_tasks(problem)
    out: dict[str, str] = {}
    for t in sorted(int(t) for t in left):
        tid = problem.tasks[t].id
        out[tid] = alone.get(tid, NO_ROOM)
    return out
