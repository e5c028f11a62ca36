"""The RoboTrader's rules for contracts answered by a return award: swaps and pair contracts.

A mixin of :class:`~marsmarket.market.robotrader.RoboTrader` (what it
decides for swaps, :mod:`marsmarket.market.swaps`, and pair contracts,
:mod:`marsmarket.market.pairs`): when it invites them, whether a proposal it
receives is one it can take, which one it sells, and how it commits, waits
(*locked*) for what comes back, takes it, or puts its old route back.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from marsmarket.market.messages import Award
from marsmarket.market.pairs import PairSale, best_pair
from marsmarket.market.protocol import AuctionRecord
from marsmarket.market.swaps import best_swap
from marsmarket.market.turns import Sync

if TYPE_CHECKING:
    from marsmarket.market.modes import MarketConfig
    from marsmarket.market.ring import Token
    from marsmarket.problem import Problem
    from marsmarket.scheduling.scheduler import Scheduler

__all__ = ["ExchangeContracts", "Pending"]

#: A contract of ours not answered yet: (buyer, the tasks it gives back, our route once they are here, our
#: route before the contract); the routes are empty for a swap.  Only one with tasks to come back locks us.
Pending = tuple[str, tuple[str, ...], tuple[str, ...], tuple[str, ...]]


class ExchangeContracts:
    """Mixin: swaps and pair contracts (see the module docstring).

    Examples
    --------
    >>> from marsmarket.market.robotrader import RoboTrader
    >>> issubclass(RoboTrader, ExchangeContracts)
    True
    """

    if TYPE_CHECKING:  # the trader's fields and methods these rules use
        problem: Problem
        scheduler: Scheduler
        config: MarketConfig
        sync: Sync
        holding: Token | None
        dead: set[str]
        refuses: set[str]
        awaiting: dict[str, Pending]

        def _affordable(self, cost: float, price: float) -> bool: ...
        def holdings(self) -> tuple[str, ...]: ...

        send_award: Callable[..., Award]  # Trader.send_award

    def locked(self) -> bool:
        """Whether a swap of this trader waits for the task it gets back (it then sells, bids and takes
        nothing else: :mod:`marsmarket.market.swaps`)."""
        return any(pending[1] and pending[0] not in self.dead for pending in self.awaiting.values())

    def swap_calls(self) -> bool:
        """Swap offers are invited with swap contracts on."""
        return self.config.contracts in ("swap", "all")

    def pair_calls(self) -> bool:
        """Pair proposals are invited once the OpTrader has nothing left to sell (round robin: the token
        says so; asynchronous: always), so the allocation's churn is not re-planned pair by pair."""
        if self.config.contracts not in ("pair", "all"):
            return False
        ids = [t.id for t in self.problem.tasks]
        if self.holdings() != tuple(ids[t] for t in self.scheduler.route):
            return False  # a task in hand (a rover measuring) is in the offer but out of the schedule
        tok = self.holding
        return self.sync is Sync.ASYNC or (tok is not None and not getattr(tok, "op_left", True))

    def _pair_ok(self, award: Award, js: list[int]) -> bool:
        """Whether this trader still holds what a pair proposal wants back, would then hold exactly the
        route's tasks, and that route costs it at most the price minus epsilon more than its own."""
        index = self.problem.task_index
        gives = {index.get(t, -1) for t in award.exchange}
        route = [index.get(t, -1) for t in award.route]
        held = set(self.scheduler.route)
        if not gives <= held or set(route) != (held - gives) | set(js) or any(t in self.refuses for t in award.tasks):
            return False
        return self._affordable(self.scheduler.order_cost(route) - self.scheduler.cost(), award.price)

    def _exchange_ok(self, award: Award, js: list[int]) -> bool:
        """Whether this trader still holds the task a swap proposal wants back and gains by the price."""
        give = self.problem.task_index.get(award.exchange[0])
        if give is None or give not in self.scheduler.route or award.task in self.refuses:
            return False
        return self._affordable(float(self.scheduler.exchange_costs(give, np.array(js))[0]), award.price)

    def _restore(self, award: Award, js: list[int]) -> bool:
        """A refused pair contract of ours: hold the route we had before it again, if we hold what we held then
        but the tasks sold (False: not a pair, or our tasks changed since, as they may when nothing was to
        come back and we were not locked: the caller inserts the tasks)."""
        pending = self.awaiting.pop(award.award, None)  # a refused swap or pair: nothing comes back
        if pending is None or not pending[3]:
            return False
        index = self.problem.task_index
        if set(self.scheduler.route) | set(js) != {index[t] for t in pending[3]}:
            return False
        self.scheduler.adopt([index[t] for t in pending[3]])
        return True

    def _take_exchange(self, award: Award, js: list[int]) -> bool:
        """Take a pair proposal, the other half of a pair of ours, or a swap proposal (False: none of them)."""
        index = self.problem.task_index
        pending = self.awaiting.get(award.answers) if award.answers else None
        if award.route:
            self.scheduler.adopt([index[t] for t in award.route])
        elif pending is not None and pending[2]:  # the other half of our pair contract: our new route
            after = [index[t] for t in pending[2]]
            if set(after) == set(self.scheduler.route) | set(js):
                self.scheduler.adopt(after)
            else:  # pragma: no cover - locked, its route cannot have changed meanwhile
                for j in js:
                    self.scheduler.add(j)
        elif award.exchange:
            self.scheduler.exchange(index[award.exchange[0]], js[0])
        else:
            return False
        return True

    def _best_pair(self, rec: AuctionRecord) -> PairSale | None:
        """The most profitable pair proposal in ``rec``, its own side priced exactly now."""
        index, ids = self.problem.task_index, [t.id for t in self.problem.tasks]
        held = tuple(ids[t] for t in self.scheduler.route)
        base = self.scheduler.cost()
        side: dict[tuple[str, ...], float] = {}
        if set(rec.offered) != set(held):
            return None  # the offer was not our schedule (or it changed since): no split of it fits
        for bid in rec.bids.values():
            for new_a, _, _ in bid.pairs:
                if new_a not in side and all(t in index for t in new_a):
                    side[new_a] = self.scheduler.order_cost([index[t] for t in new_a]) - base
        return best_pair(rec.bids, held, side)

    def _sell_pair(self, rec: AuctionRecord, pair: PairSale) -> Award:
        """Commit a pair sale (:mod:`marsmarket.market.pairs`): splice what is sold out and wait for what
        comes back, or, if nothing does, take the new route at once."""
        buyer, sold, back, mine, theirs, price, _ = pair
        index, ids = self.problem.task_index, [t.id for t in self.problem.tasks]
        before = tuple(ids[t] for t in self.scheduler.route)
        if back:
            for t in sold:
                self.scheduler.release(index[t])  # not re-optimised until the rest of the contract is here
        else:
            self.scheduler.adopt([index[t] for t in mine])
        award = self.send_award(rec, buyer, sold[0], price, sold[1:], exchange=back, route=theirs)
        self.awaiting[award.award] = (buyer, back, mine, before)  # locked only if something comes back
        return award

    def award_taken(self, award: Award) -> None:
        """A pair award of ours with nothing to come back was taken: the contract is complete."""
        pending = self.awaiting.get(award.award)
        if pending is not None and not pending[1]:
            del self.awaiting[award.award]

    def forget_awaiting(self, peer: str | None = None) -> None:
        """Stop waiting for what ``peer`` (every peer: ``None``) was to give back: it was declared dead, and
        the OpTrader takes back what it held, its return awards' tasks among them."""
        for award_id, pending in list(self.awaiting.items()):
            if peer is None or pending[0] == peer:
                del self.awaiting[award_id]

    def _best_swap(self, rec: AuctionRecord) -> tuple[str, str, str, float, float] | None:
        """The most profitable swap offered in ``rec``, its own side priced exactly now."""
        index = self.problem.task_index
        held = {t for t in rec.offered if index[t] in set(self.scheduler.route)}
        side: dict[tuple[str, str], float] = {}
        for bid in rec.bids.values():
            for task, give, _ in bid.swaps:
                if task in held and give in index and (task, give) not in side:
                    cost = self.scheduler.exchange_costs(index[task], np.array([index[give]]))
                    side[task, give] = float(cost[0])
        return best_swap(rec.bids, held, side)
