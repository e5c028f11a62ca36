"""Combinatorial clearing of an OpTrader auction: exact winner determination over bundle bids.

The paper's OpTrader awards at most one task to each bidder per auction and
names that as the cause of the loss at MAPA 3 and 6 (Goldberg et al. 2003,
Sec. 5.2: "a better allocation might have had two of the tasks going to the
same bidder"); its future work is "a combinatorial exchange mechanism and
bids of bundled tasks" (Sec. 6).  With ``--clearing combinatorial`` bidders
also bid on small bundles of the offered tasks (priced as one insertion of
the whole bundle), and the OpTrader chooses

* at most one bid (a single task or a bundle) per bidder,
* disjoint tasks, at most MAPA tasks in all,

**maximising the number of tasks awarded, then minimising the total
price**.  Why this order: the OpTrader's reserve is unbounded (every task
must be done), and the paper's rule awards MAPA tasks whenever there are
enough bidders; minimising price alone would award nothing, and a price per
task would favour a cheap bundle with an expensive partner over two cheap
singles elsewhere.  With as many tasks as the paper's rule, the cheapest
total is what the market pays for them: the sum of the winners' marginal
costs, each on its own route.  At MAPA 1 this is the paper's rule exactly.

Candidates no optimum needs are dropped first (:func:`prune`, exact); the
rest is tiny (a bid per rover, at most MAPA + 19 prices in each) and solved
exactly by a depth-first branch and bound over the bidders: each bidder's
bids largest first, then cheapest; a branch is cut when no completion can
award more tasks, nor as many for less, by a bound that takes, for every
later bidder, its cheapest bid of each size disjoint from the tasks already
awarded (not checked against each other).  Prices enter it in micro-seconds
(integers), so bids closer than that tie; among equally good choices the
first found wins (deterministic).  It replaced OR-Tools CP-SAT, whose fixed
cost per solve (about 9 ms) made this clearing 4-5 x slower than the
paper's; on 2,340 auctions recorded from 50 x 6 markets both chose the same
winners, and all 180 plans came out the same (``CHANGELOG.md``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from marsmarket.market.messages import Bid

__all__ = ["BundleChoice", "clear_combinatorial", "prune", "winner_determination"]

BundleChoice = tuple[str, tuple[str, ...], float]  # (buyer, tasks, price)

SCALE = 1e6  # prices in micro-seconds for the integer program


def prune(candidates: Sequence[BundleChoice], mapa: int) -> list[BundleChoice]:
    """Drop candidates no optimum needs: per bidder and bundle size ``s``, the cheapest ones up to the
    first ``mapa - s + 1`` pairwise disjoint ones (found greedily in price order).

    Why exact: in an optimum, the other winners use at most ``mapa - s``
    tasks, each of which meets at most one of ``mapa - s + 1`` pairwise
    disjoint candidates, so one kept candidate is free, no dearer than any
    dropped one; swapping it in keeps the count and does not raise the price.

    Examples
    --------
    >>> c = [("r1", ("a",), 1.0), ("r1", ("b",), 2.0), ("r1", ("c",), 3.0)]
    >>> prune(c, 2)
    [('r1', ('a',), 1.0), ('r1', ('b',), 2.0)]
    """
    groups: dict[tuple[str, int], list[int]] = {}
    for i, (bidder, tasks, _) in enumerate(candidates):
        groups.setdefault((bidder, len(tasks)), []).append(i)
    keep: set[int] = set()
    for (_, size), members in groups.items():
        need = mapa - size + 1
        used: set[str] = set()
        found = 0
        for i in sorted(members, key=lambda i: (candidates[i][2], i)):
            keep.add(i)
            tasks = candidates[i][1]
            if used.isdisjoint(tasks):
                used.update(tasks)
                found += 1
                if found >= need:
                    break
    return [c for i, c in enumerate(candidates) if i in keep]


def winner_determination(candidates: Sequence[BundleChoice], mapa: int) -> list[BundleChoice]:
    """At most one candidate per bidder, disjoint tasks, at most ``mapa`` tasks; most tasks, then cheapest.

    Exact, by depth-first branch and bound over the bidders (see the module notes); among
    equally good choices the first in search order wins (deterministic).

    Examples
    --------
    >>> c = [("r1", ("a",), 2.0), ("r1", ("a", "b"), 3.5), ("r2", ("b",), 2.0), ("r2", ("c",), 1.0)]
    >>> winner_determination(c, 2)
    [('r1', ('a',), 2.0), ('r2', ('c',), 1.0)]
    >>> winner_determination(c, 3)
    [('r1', ('a', 'b'), 3.5), ('r2', ('c',), 1.0)]
    """
    cands = prune([c for c in candidates if np.isfinite(c[2]) and 0 < len(c[1]) <= mapa], mapa)
    if not cands or mapa <= 0:
        return []
    by_bidder: dict[str, list[int]] = {}
    for i, (bidder, _, _) in enumerate(cands):
        by_bidder.setdefault(bidder, []).append(i)
    sizes = [len(c[1]) for c in cands]
    prices = [round(c[2] * SCALE) for c in cands]  # integers, as before: bids closer than 1 us tie
    tasks = [frozenset(c[1]) for c in cands]
    # each bidder's options, largest bundles first, then cheapest (good solutions early)
    levels = [sorted(g, key=lambda i: (-sizes[i], prices[i], i)) for g in by_bidder.values()]
    n = len(levels)
    inf = float("inf")
    # each bidder's options of each size, cheapest first (for the bounds; every size up to the largest bid)
    by_size = [
        [sorted((i for i in g if sizes[i] == z), key=lambda i: (prices[i], i)) for z in range(1, max(sizes) + 1)]
        for g in levels
    ]
    static = _least(by_size, mapa, lambda i: True, prices, 0, n)
    best: list[tuple[int, ...]] = [()]
    best_key = [(0, 0)]  # (tasks awarded, -price): larger is better

    def hopeless(least: list[float], count: int, price: int) -> bool:
        """No completion beats the best: none has more tasks, and as many cost at least as much."""
        top_count, top_neg = best_key[0]
        if any(x < inf for x in least[top_count - count + 1 :]):
            return False
        need = top_count - count
        return need < 0 or least[need] == inf or price + least[need] >= -top_neg

    def visit(lv: int, used: frozenset[str], price: int, chosen: tuple[int, ...]) -> None:
        count = len(used)
        if (count, -price) > best_key[0]:
            best_key[0], best[0] = (count, -price), chosen
        if lv == n or count == mapa:
            return
        room = mapa - count
        if hopeless(static[lv][: room + 1], count, price):
            return
        if used and hopeless(_least(by_size, room, used.isdisjoint, prices, lv, n, tasks)[0], count, price):
            return
        for i in levels[lv]:
            if sizes[i] <= room and used.isdisjoint(tasks[i]):
                visit(lv + 1, used | tasks[i], price + prices[i], (*chosen, i))
        visit(lv + 1, used, price, chosen)

    visit(0, frozenset(), 0, ())
    return [cands[i] for i in sorted(best[0])]


def _least(
    by_size: list[list[list[int]]],
    room: int,
    fits: Callable[[Any], bool],
    prices: list[int],
    start: int,
    stop: int,
    tasks: list[frozenset[str]] | None = None,
) -> list[list[float]]:
    """``out[l - start][j]``: the least price of exactly j more tasks (j <= room) from bidders l..stop-1,
    each bid passing ``fits`` (disjoint from the tasks taken) but not checked against each other."""
    inf = float("inf")
    row = [0.0] + [inf] * room
    out = [row]
    for lv in range(stop - 1, start - 1, -1):
        cheapest = []
        for z, group in enumerate(by_size[lv], start=1):
            if z <= room:
                first = next((i for i in group if fits(tasks[i] if tasks is not None else i)), None)
                if first is not None:
                    cheapest.append((z, prices[first]))
        if cheapest:
            row = [min([row[j], *(row[j - z] + p for z, p in cheapest if z <= j)]) for j in range(room + 1)]
        out.append(row)
    out.reverse()
    return out


def clear_combinatorial(
    bids: Mapping[str, Bid], offered: Sequence[str], mapa: int, task_index: Mapping[str, int]
) -> list[BundleChoice]:
    """Clear an OpTrader auction over single and bundle bids (see the module docstring).

    The winners come sorted by their first task's index.

    Examples
    --------
    >>> b = {"r1": Bid(1, "r1", (("a", 2.0), ("b", 2.5)), ((("a", "b"), 3.0),)), "r2": Bid(1, "r2", (("a", 4.0),))}
    >>> clear_combinatorial(b, ("a", "b"), 2, {"a": 0, "b": 1})
    [('r1', ('a', 'b'), 3.0)]
    """
    offer = set(offered)
    cands: list[BundleChoice] = []
    for bidder in sorted(bids):
        bid = bids[bidder]
        cands += [(bidder, (t,), float(p)) for t, p in bid.prices if t in offer]
        cands += [
            (bidder, tuple(ts), float(p)) for ts, p in bid.bundles if set(ts) <= offer and len(set(ts)) == len(ts)
        ]
    won = winner_determination(cands, mapa)
    return sorted(won, key=lambda c: task_index[c[1][0]])
