"""The RoboTrader: a rover's trader, which bids cost + epsilon and re-auctions its own tasks.

When it auctions is :class:`~marsmarket.market.traders.MarketTrader`'s; what it decides is here.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from operator import itemgetter
from typing import Any, ClassVar

import numpy as np

from marsmarket.errors import InputError
from marsmarket.market import bundles, pairs, swaps  # noqa: F401  (the built-in contracts register on import)
from marsmarket.market.context import MarketContext
from marsmarket.market.contracts import Quote, Sale, by_rank_down, enabled, every
from marsmarket.market.disclosure import SellerView, seller_view
from marsmarket.market.exchanges import ExchangeContracts, Pending
from marsmarket.market.ledger import Account
from marsmarket.market.messages import (
    Award,
    AwardAck,
    AwardReject,
    Bid,
    CallForBids,
    Decline,
    Disclosure,
    TaskData,
    TaskQuery,
)
from marsmarket.market.protocol import AuctionRecord
from marsmarket.market.stored import Check, each, row, stored, text
from marsmarket.market.traders import MarketTrader
from marsmarket.market.turns import Sync
from marsmarket.problem import Task
from marsmarket.scheduling.atlas import Atlas, TaskConflictError
from marsmarket.scheduling.scheduler import Scheduler

__all__ = ["Prices", "RoboTrader"]

log = logging.getLogger("marsmarket")

#: A bid's fields by name (``prices``, ``bundles``, ``swaps``, ``pairs``), as its contracts priced them.
Prices = dict[str, Any]


class RoboTrader(ExchangeContracts, MarketTrader):
    """A rover's trader: bids cost + epsilon, re-auctions its own tasks.

    Its scheduler is the oracle of feasibility and cost (the planning layer
    of Goldberg et al. 2003, Sec. 3); its scheduler's :class:`Atlas` is all it
    knows of the field: its own rover, and the tasks the market's messages
    told it about (a message whose task data contradicts what it was told
    before is dropped).
    """

    #: The fields :meth:`stable` adds, checked when a journal is read.
    STORED: ClassVar[Mapping[str, Check]] = {
        "route": each(text), "known": each(lambda v: isinstance(v, Task)), "rejected_awards": each(text),
        "refuses": each(text), "awaiting": each(row(text, text, each(text), each(text), each(text))),
    }  # fmt: skip

    def __init__(
        self,
        ctx: MarketContext,
        name: str,
        account: Account,
        scheduler: Scheduler,
        jitter: np.random.Generator | None = None,
    ) -> None:
        super().__init__(ctx, name, account)
        config = ctx.config
        if scheduler.pricing != config.pricing:  # e.g. an agent built without passing the option on
            raise ValueError(f"{name}: its scheduler prices by {scheduler.pricing}, the market by {config.pricing}")
        if scheduler.name != name:
            raise ValueError(f"{name}: its scheduler is rover {scheduler.name!r}'s")
        self.scheduler = scheduler
        self.atlas: Atlas = scheduler.atlas
        self.contracts = enabled(config.contracts)  # what this trader sells (it answers every kind)
        self.epsilon = float(config.epsilon)
        self.rejected_awards: set[str] = set()
        self.refuses: set[str] = set()  # tasks this rover will not bid on (it gave them back)
        # auctioneer -> its last offer: (offered ids, indices of the known ones, their places in the offer, ids it
        # does not know, tasks known)
        self._offer_cache: dict[str, tuple[tuple[str, ...], np.ndarray, np.ndarray, tuple[str, ...], int]] = {}
        self._views: dict[tuple[Disclosure, int], SellerView] = {}
        self._last_bid: dict[str, tuple[tuple[object, ...], Prices, tuple[str, ...], int]] = {}
        self.bidding_in: CallForBids | None = None  # asynchronous: the external auction it bids in
        self.wants = False  # asynchronous: the market moved since its last auction
        self.jitter = jitter or np.random.default_rng(0)
        self._retry_at = -1.0
        self._open_at: float | None = None
        self.awaiting: dict[str, Pending] = {}  # swap / pair award id -> what comes back
        # its last call's reserves: (scheduler version, offer, task id -> reserve), reused at clearing if unchanged
        self._announced: tuple[int, tuple[str, ...], dict[str, float]] | None = None

    def holdings(self) -> tuple[str, ...]:
        ids = self.atlas.ids
        return tuple(ids[i] for i in self.scheduler.route)

    def task_data(self, ids: tuple[str, ...]) -> tuple[Task, ...]:
        return self.atlas.data(ids)

    def learn(self, tasks: tuple[Task, ...], source: object) -> bool:
        """Learn the task data a message brought; False (and a warning) if it contradicts what this rover was
        told before (the message is then dropped)."""
        try:
            self.atlas.learn(tasks)
        except TaskConflictError as err:
            log.warning("%s: dropping %s: %s", self.name, type(source).__name__, err)
            return False
        return True

    def on_task_data(self, data: TaskData) -> None:
        """The answer to a query: learn the data (it is bid on with the next call that offers it)."""
        self.learn(data.info, data)

    def sell_now(self) -> tuple[str, ...]:
        if not self.mode.robots_auction:
            return ()
        if (self.sync is Sync.ASYNC and not self.wants) or self.locked():
            return ()
        return self.holdings()

    def take_back(self, award: Award) -> None:
        index = self.atlas.index
        js = [index[t] for t in award.tasks]
        pending = self.awaiting.pop(award.award, None)  # a refused swap or pair: nothing comes back
        next(c for c in by_rank_down() if c.give_back(self, award, js, pending))
        self.route_changed()

    def disclosure(self) -> Disclosure:
        """What this trader tells bidders of itself with a swap or pair call: where its schedule starts now,
        its speed and its instruments (its own rover's data; its route is the call's tasks)."""
        x, y = self.scheduler.position()
        rover = self.atlas.rover
        instruments = None if rover.instruments is None else tuple(sorted(rover.instruments))
        return Disclosure(x, y, rover.speed, instruments)

    def seller_view(self, seller: Disclosure | None) -> SellerView | None:
        """A disclosed seller as pricing needs it (the last few are remembered: a seller calls again and again
        from the same place)."""
        if seller is None:
            return None
        cache = self._views
        key = (seller, self.atlas.n)  # a view covers the tasks known when it was made
        view = cache.get(key)
        if view is None:
            view = cache[key] = seller_view(self.atlas, seller)
            if len(cache) > 8:
                del cache[next(iter(cache))]
        return view

    def invitations(self, offer: tuple[str, ...]) -> dict[str, Any]:
        """What this trader's contracts add to its call for bids on ``offer``, and its reserves: what removing
        each offered task (``-inf``: one not in its schedule, not for sale) and each offered bundle saves it now
        (a bid not below them cannot win its clearing, so a bidder leaves it out)."""
        fields: dict[str, Any] = {}
        for contract in self.contracts:
            fields.update(contract.invite(self, offer))
        index, scheduler = self.atlas.index, self.scheduler
        held = set(scheduler.route)
        mine = [index[t] for t in offer if index.get(t, -1) in held]
        saving = dict(zip(mine, scheduler.removal_savings(mine).tolist(), strict=True))
        fields["reserves"] = tuple(saving.get(index.get(t, -1), -np.inf) for t in offer)
        ids = self.atlas.ids
        self._announced = (scheduler.version, offer, {ids[j]: v for j, v in saving.items()})
        if offered_bundles := fields.get("bundles", ()):
            fields["bundle_reserves"] = tuple(
                scheduler.bundle_saving([index[t] for t in b]) if all(index.get(t, -1) in held for t in b) else -np.inf
                for b in offered_bundles
            )
        return fields

    def refresh(self) -> None:
        """Before pricing: bring the scheduler up to date (a rover executing prices from where it is)."""

    def route_changed(self) -> None:
        """The schedule changed (a rover executing sends the new one down)."""

    def change(self, kind: str, award: Award) -> None:
        if self.sync is Sync.ASYNC:
            self.wants = True
        super().change(kind, award)

    def market_moved(self) -> None:
        if self.scheduler.route:
            self.wants = True

    def stable(self) -> dict[str, Any]:
        state = super().stable()
        route = self.holdings()
        named = dict.fromkeys([*route, *(t for _, *pending in self.awaiting.values() for part in pending
                                         for t in part)])  # fmt: skip
        state.update(
            route=route,
            known=self.atlas.data(t for t in named if self.atlas.knows(t)),  # what a new process must be told again
            rejected_awards=tuple(sorted(self.rejected_awards)),
            refuses=tuple(sorted(self.refuses)),
            awaiting=tuple((a, *pending) for a, pending in sorted(self.awaiting.items())),
        )
        return state

    def recover(self, state: dict[str, Any]) -> None:
        """Also hold the journaled route again (re-scheduled from here, so its order may differ)."""
        stored(state, RoboTrader.STORED)
        super().recover(state)
        self.atlas.learn(state.get("known", ()))
        unknown = [t for t in state["route"] if not self.atlas.knows(t)]
        if unknown:
            raise InputError(f"names task {unknown[0]!r}, which the rover was never told", field="state.route")
        index = self.atlas.index
        for task in state["route"]:
            if index[task] not in self.scheduler.route:
                self.scheduler.add(index[task])
        self.rejected_awards = set(state["rejected_awards"])
        self.refuses = set(state["refuses"])
        self.awaiting = {a: (peer, tuple(gives), tuple(after), tuple(before))
                         for a, peer, gives, after, before in state.get("awaiting", ())}  # fmt: skip

    def auction_started(self) -> None:
        self.wants = False

    # ------------------------------------------------------------ bidding
    def on_call(self, call: CallForBids) -> None:
        """Bid cost + epsilon on every offered task this rover can do."""
        now = self.clock.now
        if call.auctioneer == self.name or now > call.closes_at or call.auctioneer in self.dead:
            return
        if (self.sync is Sync.ASYNC and not self._may_bid(call)) or self.locked():
            self.decline(call, read=False)  # it may not bid now
            return
        if not self.learn(call.info, call):
            return
        self.refresh()
        # an auctioneer offers the same tasks turn after turn: while this rover's schedule stays the
        # same (and what it refuses, and what it knew of the offer), so does its bid
        state = (
            call.tasks, call.best, call.bundles, call.bundle_size, call.swaps, call.pairs, call.seller,
            call.reserves, call.bundle_reserves, self.scheduler.version, len(self.refuses),
        )  # fmt: skip
        last = self._last_bid.get(call.auctioneer)
        if last is not None and last[0] == state and (not last[2] or last[3] == self.atlas.n):
            prices, unknown = last[1], last[2]
        else:
            prices = self._prices(call)
            unknown = self._offer(call)[3]
            self._last_bid[call.auctioneer] = (state, prices, unknown, self.atlas.n)
        if any(prices.values()):
            self.send(call.auctioneer, Bid(call.auction, self.name, **prices))
        else:  # nothing it offers could win
            self.decline(call)
        if unknown:  # named tasks whose data never reached it (e.g. it restarted from its journal): ask
            self.send(call.auctioneer, TaskQuery(self.name, unknown))

    def decline(self, call: CallForBids, *, read: bool = True) -> None:
        """Answer ``call`` with no bid, so that its auction need not wait for its deadline (round robin; an
        asynchronous auction keeps its deadline, so nothing is sent there)."""
        if self.sync is Sync.ROUND_ROBIN:
            self.send(call.auctioneer, Decline(call.auction, self.name, read=read))

    def _prices(self, call: CallForBids) -> Prices:
        """Each registered contract's part of the bid: cost + epsilon of each offered task this rover can
        do below its reserve (only the lowest ``call.best``), of the bundles, swaps and pair proposals the call
        invites; nothing (a decline) at once when no price beats the call's reserves and it invites nothing
        else."""
        idx, pos = self._indices(call)
        reserve = np.asarray(call.reserves, dtype=float)[pos] if call.reserves else np.full(len(idx), np.inf)
        if len(idx):
            price = self.scheduler.add_costs(idx, call.best) + self.epsilon
            if not (price < reserve).any() and not (call.bundles or call.bundle_size > 1 or call.swaps or call.pairs):
                return {"prices": ()}  # none can win: decline without building a bid
            keep = np.flatnonzero(price < np.inf)
            order = keep[np.lexsort((idx[keep], price[keep]))]  # cheapest first, ties by task order
        else:
            price, order = np.zeros(0), np.zeros(0, dtype=np.intp)
        quote = Quote(idx, price, order, reserve)
        fields: Prices = {}
        for contract in every():
            fields.update(contract.price(self, call, quote))
        # the auctioneer learns the tasks of ours that a swap or pair would give it from the bid itself
        gives = {g for _, g, _ in fields.get("swaps", ())}
        if proposals := fields.get("pairs", ()):
            offered = set(call.tasks)
            gives.update(t for new_a, _, _ in proposals for t in new_a if t not in offered)
        if gives:
            fields["info"] = self.atlas.data(t for t in self.holdings() if t in gives)
        return fields

    def _offer(self, call: CallForBids) -> tuple[tuple[str, ...], np.ndarray, np.ndarray, tuple[str, ...], int]:
        """The call's offered ids, the indices of those this rover knows, their places in the offer and the ids
        it does not know (an auctioneer offers the same tasks again and again: its last offer is remembered until
        it changes or the rover learns what it lacked)."""
        offered = call.tasks
        entry = self._offer_cache.get(call.auctioneer)
        if entry is None or entry[0] != offered or (entry[3] and entry[4] != self.atlas.n):
            index = self.atlas.index
            try:  # the common case at C speed: it knows every offered task
                idx = np.array(itemgetter(*offered)(index) if offered else (), dtype=np.intp).reshape(-1)
                pos = np.arange(len(offered), dtype=np.intp)
                unknown: tuple[str, ...] = ()
            except KeyError:
                pos = np.array([i for i, t in enumerate(offered) if t in index], dtype=np.intp)
                idx = np.array([index[offered[i]] for i in pos.tolist()], dtype=np.intp)
                unknown = tuple(t for t in offered if t not in index)
            entry = self._offer_cache[call.auctioneer] = (offered, idx, pos, unknown, self.atlas.n)
        return entry

    def _indices(self, call: CallForBids) -> tuple[np.ndarray, np.ndarray]:
        """Indices of the offered tasks this rover would bid on, and their places in the offer."""
        _, idx, pos, _, _ = self._offer(call)
        if self.refuses:
            index = self.atlas.index
            keep = ~np.isin(idx, [index[t] for t in self.refuses if t in index])
            idx, pos = idx[keep], pos[keep]
        return idx, pos

    def _grace(self) -> float:
        return 4.0 * self.config.latency

    def _may_bid(self, call: CallForBids) -> bool:
        """At most one external auction at a time; own auctions close after the one it bids in."""
        cur = self.bidding_in
        if cur is not None and (cur.auctioneer, cur.auction) == (call.auctioneer, call.auction):
            return True  # a copy of the same call
        busy = cur is not None and self.clock.now <= cur.closes_at + self._grace()
        if busy and cur is not None and cur.auctioneer != call.auctioneer:
            return False  # already bidding elsewhere (a newer call of the same auctioneer ends the last one)
        own = self.auction
        if own is not None and call.closes_at + self._grace() > own.closes_at:
            return False  # its own auction would close before this one
        self.bidding_in = call
        return True

    def may_open(self) -> bool:
        cur = self.bidding_in
        if cur is None or self.clock.now > cur.closes_at + self._grace():
            return True
        retry = cur.closes_at + self._grace() + 1e-6
        if self._retry_at != retry:  # look again once that auction is over
            self._retry_at = retry
            self.after(retry - self.clock.now, self.async_step)
        return False

    def ready_to_open(self) -> bool:
        """Rovers that want to auction at the same moment would only block each other (each
        bidding in none of the others' auctions): wait a random part of an auction first."""
        now = self.clock.now
        if self._open_at is None:
            wait = float(self.jitter.uniform(0.0, 0.5 * self.config.auction_seconds))
            self._open_at = now + wait
            self.after(wait, self.async_step)
            return False
        if now + 1e-9 < self._open_at:
            return False
        self._open_at = None
        return True

    def deadline(self) -> float:
        end = self.clock.now + self.config.auction_seconds
        cur = self.bidding_in
        if cur is not None and self.clock.now <= cur.closes_at + self._grace():
            end = max(end, cur.closes_at + self._grace())
        return end

    def on_award(self, award: Award) -> None:
        """Take an awarded task (once per award id) and acknowledge it, or refuse it.

        The task is re-priced on the current route: if a late award changed
        the route since the bid and the task now costs more than the price
        minus epsilon, the award is refused (unless it is mandatory).  A swap
        proposal is taken by exchanging the task it names for the awarded
        one, a swap's return award is always taken, and a trader locked on a
        swap refuses everything else (:mod:`marsmarket.market.swaps`).
        """
        if award.buyer != self.name:
            return
        reject = AwardReject(award.award, self.name, award.seller, award.task)
        if award.award in self.rejected_awards:
            self.send(award.seller, reject)
            return
        if award.award not in self.seen_awards:
            if not self.learn(award.info, award):
                return
            self.refresh()
            index = self.atlas.index
            js = [index[t] for t in award.tasks]
            if award.answers:  # the other half of a swap or pair of ours: never refused
                ok = bool((self.scheduler.add_costs(np.array(js, dtype=np.intp)) < np.inf).all())
            elif self.locked():
                ok = False
            else:  # the award's kind decides, re-priced on the schedule now (a pair, a swap, a bundle, a task)
                ok = next(v for c in by_rank_down() if (v := c.accept(self, award, js)) is not None)
            if not ok or award.seller in self.dead:  # a dead seller's tasks, return awards too, are re-sold
                self.rejected_awards.add(award.award)
                self.send(award.seller, reject)
                return
            self._take(award, js)
        self.send(award.seller, AwardAck(award.award, self.name, award.seller, award.task))

    def _affordable(self, cost: float, price: float) -> bool:
        return cost + self.epsilon <= price + 1e-9 * max(1.0, abs(price))

    def _take(self, award: Award, js: list[int]) -> None:
        """Take ``award`` (its tasks ``js``); a swap proposal gives its ``exchange`` back at once."""
        self.seen_awards.add(award.award)
        next(c for c in by_rank_down() if c.take(self, award, js))
        self.account.credit(award.award, award.label, award.seller, award.price)
        if award.answers:  # ownership changed here outside our turn: our next turn is not quiet
            self.awaiting.pop(award.answers, None)
            self.dirty = True
        self.change("take", award)
        if award.exchange:  # the return award, kept in our outbox until the proposer has it
            back = award.exchange
            self.send_award(None, award.seller, back[0], 0.0, back[1:], mandatory=True, answers=award.award)
        self.route_changed()

    # ------------------------------------------------------------ selling
    def clear(self, rec: AuctionRecord) -> None:
        """Sell at most one contract: the most profitable single, bundle, swap or pair bid below its reserve
        (ties: the lower rank, i.e. a sale, then a swap, then a pair)."""
        self.refresh()
        for bidder, bid in list(rec.bids.items()):
            if bid.info and not self.learn(bid.info, bid):
                del rec.bids[bidder]
        index = self.atlas.index
        held = set(self.scheduler.route)
        announced = self._announced
        if announced is not None and announced[0] == self.scheduler.version and announced[1] == rec.offered:
            rec.reserves = dict(announced[2])  # its schedule did not change since the call: the same reserves
        else:
            mine = [t for t in rec.offered if index.get(t, -1) in held]
            saving = self.scheduler.removal_savings([index[t] for t in mine]).tolist()
            rec.reserves = dict(zip(mine, saving, strict=True))
        rec.bundle_reserves = {
            b: self.scheduler.bundle_saving([index[t] for t in b])
            for b in rec.bundles
            if all(index.get(t, -1) in held for t in b)
        }
        best: Sale | None = None
        for contract in self.contracts:
            sale = contract.best(self, rec)
            if sale is not None and (best is None or sale.gain > best.gain):
                best = sale
        if best is None:
            return
        award = best.contract.sell(self, rec, best)
        self.route_changed()
        if self.sync is Sync.ASYNC:
            self.wants = True
            self.clean = False
            self.local_changes += 1
        self.observer.on_change(self, "sold", award)
