"""The rover scheduler that re-optimises with WHISTLING, and prices with it on request.

The paper's scheduler (Goldberg et al. 2003, Sec. 4): after each change the
schedule is re-optimised with WHISTLING (VBSS); the schedule was a local
optimum before the change, so its local search examines only the edges the
change made.  Its prices are those of :class:`~marsmarket.scheduling.scheduler.Scheduler`
(cheapest insertion, splice removal) unless ``pricing="whistling"``: then
WHISTLING finds them and the scheduler keeps the routes it priced
(:mod:`marsmarket.scheduling.pricing`).
"""

from __future__ import annotations

import itertools
import zlib
from collections.abc import Collection, Sequence

import numpy as np

from marsmarket.errors import InputError
from marsmarket.scheduling.atlas import Atlas
from marsmarket.scheduling.pricing import (
    BUNDLE_POOL,
    FULL_SEARCHES,
    POOL_ANY,
    POOL_EXTRA,
    POOL_PER_WINNER,
    PRICINGS,
    polish_around,
    search,
)
from marsmarket.scheduling.routes import descend
from marsmarket.scheduling.scheduler import _RouteScheduler
from marsmarket.scheduling.timed import timed_whistling
from marsmarket.scheduling.whistling import WhistlingParams, whistling

__all__ = ["WhistlingScheduler"]


class WhistlingScheduler(_RouteScheduler):
    """Re-optimises the schedule with WHISTLING after every change.

    References
    ----------
    .. [1] V. A. Cicirello and S. F. Smith, "Amplification of Search Performance through Randomization of
           Heuristics", in *Principles and Practice of Constraint Programming - CP 2002*, LNCS 2470, Springer, 2002,
           pp. 124-138. doi:10.1007/3-540-46135-3_9
    .. [2] D. Goldberg, V. Cicirello, M. B. Dias, R. Simmons, S. Smith and A. Stentz, "Market-Based Multi-Robot
           Planning in a Distributed Layered Architecture", in *Multi-Robot Systems: From Swarms to Intelligent
           Automata, Vol. II* (Proceedings of the 2003 International Workshop on Multi-Robot Systems), Kluwer
           Academic Publishers, 2003, pp. 27-38. Sec. 2 calls WHISTLING "our value-biased variant"
           of stochastic sampling, citing [1]; Sec. 4 makes it the scheduler's search.

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> atlas = Atlas(Rover("r", 0, 0), [Task(str(i), float(i), 0.0) for i in (3, 1, 2)])
    >>> s = WhistlingScheduler(atlas, WhistlingParams(iterations=4), np.random.default_rng(0))
    >>> for t in range(3): s.add(t)
    >>> s.route
    (1, 2, 0)
    """

    def __init__(
        self, atlas: Atlas, params: WhistlingParams, rng: np.random.Generator, pricing: str = "insertion"
    ) -> None:
        super().__init__(atlas)
        self.params = params
        self.rng = rng
        if pricing not in PRICINGS:
            raise InputError(f"must be one of {', '.join(PRICINGS)}, got {pricing!r}", field="pricing")
        self.pricing = pricing
        self._whistling = pricing == "whistling"
        # WHISTLING pricing: its own seed (drawn once, so insertion pricing keeps its stream), and
        # the route each price was found on: key ("add" | "rm", tasks) -> route (current version)
        self._price_seed = int(rng.integers(2**63)) if self._whistling else 0
        self._priced: dict[tuple[str, tuple[int, ...]], list[int]] = {}
        self._searched: set[int] = set()  # priced by the whole search
        self._polished: set[int] = set()  # priced by its local search around the insertion
        self._at: dict[int, int] = {}  # where the cheapest insertion puts each priced task
        self._slot_matrix: np.ndarray | None = None
        self._bundle_polished: dict[tuple[int, ...], float] = {}

    def _reoptimise(self, changed: list[int]) -> None:
        if self.timed:  # feasible sequences only (timed.py)
            self._route = timed_whistling(
                self.times(), self._route, self.params, self.rng, self._route, changed=changed
            )
            return
        if len(self._route) <= 2:
            if len(self._route) == 2:
                # two tasks: the better of the two orders, exactly
                a, b = self._route
                start = self.atlas.start
                if start[b] < start[a]:
                    self._route.reverse()
            return
        self._route = whistling(
            self.atlas.start,
            self.atlas.dist,
            self._route,
            self.params,
            self.rng,
            incumbent=self._route,
            changed=changed,
        )

    # ------------------------------------------------------------ WHISTLING pricing (pricing.py)
    def _length(self, route: Sequence[int]) -> float:
        if not route:
            return 0.0
        r = np.asarray(route, dtype=np.intp)
        return float(self.atlas.start[r[0]] + self.atlas.dist[r[:-1], r[1:]].sum())

    def _key(self, task: int) -> int:
        """A task's part of a search seed: from its id, so the seed does not depend on the order the rover
        learned its tasks in."""
        return zlib.crc32(self.atlas.ids[task].encode("utf-8"))

    def _keep(self, key: tuple[str, tuple[int, ...]], route: list[int], cost: float, fallback: float) -> float:
        """Remember the route a price was found on; the price is the better of it and ``fallback``."""
        self._priced[key] = route
        return min(cost, fallback)

    def _changed(self) -> None:
        super()._changed()
        self._priced.clear()
        self._searched.clear()
        self._polished.clear()
        self._at.clear()
        self._slot_matrix = None
        self._bundle_polished.clear()

    def _matrix(self) -> np.ndarray:
        """The local search's matrix of the route, built once per version: the route's tasks are
        0..k-1, k a spare slot for a candidate, k+1 the rover, k+2 the end."""
        m = self._slot_matrix
        if m is None:
            k = len(self._route)
            m = self._slot_matrix = np.zeros((k + 3, k + 3))
            r = np.asarray(self._route, dtype=np.intp)
            m[:k, :k] = self.atlas.dist[np.ix_(r, r)]
            m[k + 1, :k] = self.atlas.start[r]
        return m

    def _polish_insertion(self, t: int, at: int) -> list[int]:
        """The route with ``t`` inserted before position ``at``, after WHISTLING's local search around it."""
        route, k = self._route, len(self._route)
        if k < 2:
            return [*route[:at], t, *route[at:]]
        m = self._matrix()
        m[k, :k] = m[:k, k] = self.atlas.dist[t, np.asarray(route, dtype=np.intp)]
        m[k + 1, k] = self.atlas.start[t]
        q = np.concatenate(([k + 1], np.arange(at), [k], np.arange(at, k), [k + 2]))
        q = descend(m, q, [(int(q[at]), k), (k, int(q[at + 2]))])
        return [t if i == k else route[i] for i in q[1:-1].tolist()]

    def _polish_removal(self, gone: Collection[int]) -> list[int]:
        """The route without ``gone``, after WHISTLING's local search on the edges the splices made."""
        route, k = self._route, len(self._route)
        keep = [i for i, t in enumerate(route) if t not in gone]
        if len(keep) < 3:
            return [route[i] for i in keep]
        path = [-1, *keep, k]  # the rover and the end as -1 and k: an old edge joins i and i + 1
        made = [(a, b) for a, b in itertools.pairwise(path) if b != a + 1]
        ids = {-1: k + 1, k: k + 2}
        q = np.array([k + 1, *keep, k + 2], dtype=np.intp)
        q = descend(self._matrix(), q, [(ids.get(a, a), ids.get(b, b)) for a, b in made])
        return [route[i] for i in q[1:-1].tolist()]

    def add_costs(self, tasks: np.ndarray, best: int = 0) -> np.ndarray:
        if not self._whistling or self._waited or self.timed:  # a waiting partner: insertion prices with the wait
            return super().add_costs(tasks, best)
        tasks = np.asarray(tasks, dtype=np.intp)
        start = self.atlas.start
        base = self._length(self._route)
        fresh = np.array(list(dict.fromkeys(tasks[np.isnan(self._prices[tasks])].tolist())), dtype=np.intp)
        if fresh.size:  # insertion prices first (conservative, and where the searches start)
            ins, pos = self._insertion(self._route, fresh)
            ins[self._blocked[fresh]] = np.inf
            self._prices[fresh] = ins
            self._at.update(zip(fresh.tolist(), pos.tolist(), strict=True))
        price = self._prices[tasks]
        order = np.lexsort((tasks, price)).tolist()
        for i in order[: POOL_PER_WINNER * best + POOL_EXTRA if best > 0 else POOL_ANY]:
            t = int(tasks[i])
            if price[i] == np.inf:
                break
            if t not in self._polished:  # WHISTLING's local search around the insertion
                self._polished.add(t)
                new = self._polish_insertion(t, self._at[t])
                cost = (self._length(new) - base) / self._speed + self.atlas.durations[t]
                self._prices[t] = self._keep(("add", (t,)), new, cost, self._prices[t])
        price = self._prices[tasks]
        for i in np.lexsort((tasks, price))[: min(best, FULL_SEARCHES)].tolist():
            t = int(tasks[i])  # the cheapest: the constructions too
            if price[i] == np.inf or t in self._searched or t not in self._polished:
                continue
            self._searched.add(t)
            old = self._priced[("add", (t,))]
            new = search(start, self.atlas.dist, old, self.params, (self._price_seed, self.version, 0, self._key(t)))
            if new != old:
                cost = (self._length(new) - base) / self._speed + self.atlas.durations[t]
                self._prices[t] = self._keep(("add", (t,)), new, cost, self._prices[t])
        return self._prices[tasks]

    def _whistling_saving(self, tasks: tuple[int, ...], splice: float) -> float:
        key = ("rm", tasks)
        new = self._priced.get(key)
        if new is None:  # WHISTLING's local search on the edge(s) the splice made
            new = self._priced[key] = self._polish_removal(set(tasks))
        saving = (self._length(self._route) - self._length(new)) / self._speed
        return max(saving + float(self.atlas.durations[list(tasks)].sum()), splice)

    def removal_savings(self, tasks: Sequence[int]) -> np.ndarray:
        splice = super().removal_savings(tasks)
        if not self._whistling or self._waited or self.timed:
            return splice
        return np.array([self._whistling_saving((t,), float(s)) for t, s in zip(tasks, splice, strict=True)])

    def bundle_costs(self, bundles: Sequence[tuple[int, ...]]) -> np.ndarray:
        out = super().bundle_costs(bundles)
        if not self._whistling or self.timed:
            return out
        start, dist = self.atlas.start, self.atlas.dist
        base = self._length(self._route)
        finite = np.flatnonzero(out < np.inf)
        pool = set(finite[np.argsort(out[finite], kind="stable")][:BUNDLE_POOL].tolist())  # the cheapest few
        for i in finite.tolist():
            b = tuple(bundles[i])
            known = self._bundle_polished.get(b)
            if known is None and i in pool:
                new = polish_around(start, dist, self._bundle_insertion(b)[1], b)
                cost = (self._length(new) - base) / self._speed + float(self.atlas.durations[list(b)].sum())
                known = self._bundle_polished[b] = self._keep(("add", b), new, cost, float(out[i]))
            if known is not None:
                out[i] = known
        return out

    def bundle_saving(self, tasks: Sequence[int]) -> float:
        splice = super().bundle_saving(tasks)
        return self._whistling_saving(tuple(tasks), splice) if self._whistling and not self.timed else splice

    def _adopt(self, key: tuple[str, tuple[int, ...]]) -> bool:
        """Take the route a price was found on as the schedule (WHISTLING pricing); False if none (a
        task priced by insertion only is inserted there and re-optimised, as with insertion pricing)."""
        new = self._priced.get(key) if self._whistling and not self.timed else None
        if new is None:
            return False
        searched = key[0] == "add" and len(key[1]) == 1 and key[1][0] in self._searched
        self._route = list(new)
        tasks = list(key[1])
        if key[0] == "add":
            self._held.update(tasks)
            self._blocked[tasks] = True
        else:
            self._held.difference_update(tasks)
            self._blocked[tasks] = False
        if not searched:  # only the local search ran: the constructions too, as after any change
            self._reoptimise([])
        self._changed()
        return True

    def add(self, task: int) -> None:
        if not self._adopt(("add", (task,))):
            super().add(task)

    def remove(self, task: int) -> None:
        if not self._adopt(("rm", (task,))):
            super().remove(task)

    def add_bundle(self, tasks: Sequence[int]) -> None:
        if not self._adopt(("add", tuple(tasks))):
            super().add_bundle(tasks)

    def remove_bundle(self, tasks: Sequence[int]) -> None:
        if not self._adopt(("rm", tuple(tasks))):
            super().remove_bundle(tasks)
