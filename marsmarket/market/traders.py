"""Traders: the RoboTrader of each rover and the OpTrader of the scientists.

Traders never call each other: they exchange the typed messages of
:mod:`marsmarket.market.messages` over a bus.  The session only tells a
trader that its turn has come (open an auction) and that the auction's time
is up (clear it), as the round-robin protocol does (Goldberg et al. 2003,
Sec. 4).

Ownership protocol (robust to loss, duplication, delay and reordering):

1. At clearing, the seller removes the task from its holdings, debits the
   price and sends an :class:`Award`; it keeps the award in its outbox.
2. The buyer takes the task when the award first arrives (bids are binding),
   credits the price and answers :class:`AwardAck`; a repeated award (same
   id) is only acknowledged again.
3. The seller resends the award every ``ack_timeout`` until the ack comes.

Bids are priced on the bidder's route when the call arrives.  Under delay
and reordering another award may reach the bidder first; so at step 2 the
buyer re-prices the task on its current route and, if it would now cost more
than the price minus epsilon, answers :class:`AwardReject` instead (and
again to every copy).  The seller then takes the task back and refunds
itself.  Every accepted trade therefore lowers the real total cost by more
than epsilon, with or without faults, and the market cannot cycle.

A task is thus always held by exactly one trader or, between clearing and
the buyer's answer, in exactly one seller's outbox addressed to a buyer that
does not hold it (after a refusal, until the seller has it back).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from marsmarket.bus.sim import Envelope, SimBus, Simulation
from marsmarket.market.clearing import clear_optrader, clear_random, clear_robotrader
from marsmarket.market.ledger import Account
from marsmarket.market.messages import Award, AwardAck, AwardReject, Bid, CallForBids
from marsmarket.problem import Problem
from marsmarket.scheduling.scheduler import Scheduler

__all__ = ["OPTRADER", "AuctionRecord", "OpTrader", "RoboTrader", "Trader"]

log = logging.getLogger("marsmarket")

#: Name of the OpTrader on the bus.
OPTRADER = "<optrader>"


@dataclass
class AuctionRecord:
    """What happened in one auction (for monitors, invariants and reports).

    ``reserves`` maps task id -> the auctioneer's reserve at clearing (``inf``
    for the OpTrader); ``estimates`` maps task id -> what the seller's own
    cost estimate saves by selling (its removal saving; ``inf`` for the
    OpTrader).
    """

    auction: int
    auctioneer: str
    opened_at: float
    closes_at: float
    offered: tuple[str, ...]
    bids: dict[str, Bid] = field(default_factory=dict)
    awards: list[Award] = field(default_factory=list)
    reserves: dict[str, float] = field(default_factory=dict)
    random: bool = False


class Trader:
    """Shared protocol machinery: bids in, awards out with retransmission."""

    def __init__(self, name: str, sim: Simulation, bus: SimBus, account: Account, ack_timeout: float) -> None:
        self.name = name
        self.sim = sim
        self.bus = bus
        self.account = account
        self.ack_timeout = ack_timeout
        self.peers: list[str] = []
        self.outbox: dict[str, Award] = {}
        self.seen_awards: set[str] = set()
        self.auction: AuctionRecord | None = None
        self.alive = True
        self._award_seq = 0
        self._stopped: set[str] = set()  # awards whose resend chain stopped while down
        bus.register(name, self.receive)

    # ------------------------------------------------------------ messages
    def receive(self, env: Envelope) -> None:
        """Dispatch one delivered message."""
        msg = env.message
        if isinstance(msg, Bid):
            self.on_bid(msg)
        elif isinstance(msg, AwardAck):
            self.outbox.pop(msg.award, None)
        elif isinstance(msg, Award):
            self.on_award(msg)
        elif isinstance(msg, AwardReject):
            self.on_reject(msg)
        elif isinstance(msg, CallForBids):
            self.on_call(msg)
        else:
            log.warning("%s: ignoring unknown message %r", self.name, msg)

    def on_bid(self, bid: Bid) -> None:
        """Record a bid for the open auction (the first copy counts)."""
        a = self.auction
        if a is None or bid.auction != a.auction or self.sim.now > a.closes_at:
            return
        a.bids.setdefault(bid.bidder, bid)

    def on_call(self, call: CallForBids) -> None:
        """A call for bids arrived (only RoboTraders bid)."""

    def on_award(self, award: Award) -> None:
        """An award arrived (only RoboTraders buy)."""

    def on_reject(self, reject: AwardReject) -> None:
        """The buyer refused an award: take the task back and refund the price."""
        award = self.outbox.pop(reject.award, None)
        if award is None:
            return  # a repeated refusal
        self.account.credit(award.award, award.task, award.buyer, award.price)
        self.take_back(award.task)

    def take_back(self, task: str) -> None:
        """Hold ``task`` again after its award was refused."""
        raise NotImplementedError

    # ------------------------------------------------------------ auctions
    def holdings(self) -> tuple[str, ...]:
        """Ids of the tasks this trader holds now."""
        raise NotImplementedError

    def _open(self, auction: int, closes_at: float, offered: tuple[str, ...], *, announce: bool) -> AuctionRecord:
        rec = AuctionRecord(auction, self.name, self.sim.now, closes_at, offered)
        self.auction = rec
        if announce:
            call = CallForBids(auction, self.name, offered, closes_at)
            for peer in self.peers:
                self.bus.send(self.name, peer, call)
        return rec

    def _send_award(self, rec: AuctionRecord, buyer: str, task: str, price: float, mandatory: bool = False) -> Award:
        self._award_seq += 1
        award = Award(f"{self.name}#{self._award_seq}", rec.auction, self.name, buyer, task, float(price), mandatory)
        self.account.debit(award.award, task, buyer, price)
        self.outbox[award.award] = award
        rec.awards.append(award)
        self.bus.send(self.name, buyer, award)
        self.sim.call_later(self.ack_timeout, lambda: self._resend(award.award))
        return award

    def _resend(self, award_id: str) -> None:
        award = self.outbox.get(award_id)
        if award is None:
            return  # acknowledged
        if not self.alive:
            self._stopped.add(award_id)  # resume() restarts this chain
            return
        self.bus.send(self.name, award.buyer, award)
        self.sim.call_later(self.ack_timeout, lambda: self._resend(award_id))

    def resume(self) -> None:
        """After a restart: resend every unacknowledged award."""
        for award_id in sorted(self._stopped):
            self._stopped.discard(award_id)
            self._resend(award_id)


class RoboTrader(Trader):
    """A rover's trader: bids cost + epsilon, re-auctions its own tasks.

    Its scheduler is the oracle of feasibility and cost (the planning layer
    of Goldberg et al. 2003, Sec. 3).
    """

    def __init__(
        self,
        name: str,
        sim: Simulation,
        bus: SimBus,
        account: Account,
        ack_timeout: float,
        problem: Problem,
        scheduler: Scheduler,
        epsilon: float,
    ) -> None:
        super().__init__(name, sim, bus, account, ack_timeout)
        self.problem = problem
        self.scheduler = scheduler
        self.epsilon = float(epsilon)
        self.rejected_awards: set[str] = set()

    def holdings(self) -> tuple[str, ...]:
        tasks = self.problem.tasks
        return tuple(tasks[i].id for i in self.scheduler.route)

    def take_back(self, task: str) -> None:
        self.scheduler.add(self.problem.task_index[task])

    def on_call(self, call: CallForBids) -> None:
        """Bid cost + epsilon on every offered task this rover can do."""
        if call.auctioneer == self.name or self.sim.now > call.closes_at:
            return
        index = self.problem.task_index
        ids = [t for t in call.tasks if t in index]
        if not ids:
            return
        idx = np.fromiter((index[t] for t in ids), dtype=np.intp, count=len(ids))
        costs = self.scheduler.add_costs(idx)
        prices = tuple((t, float(c) + self.epsilon) for t, c in zip(ids, costs.tolist(), strict=True) if c < np.inf)
        if prices:
            self.bus.send(self.name, call.auctioneer, Bid(call.auction, self.name, prices))

    def on_award(self, award: Award) -> None:
        """Take an awarded task (once per award id) and acknowledge it, or refuse it.

        The task is re-priced on the current route: if a late award changed
        the route since the bid and the task now costs more than the price
        minus epsilon, the award is refused (unless it is mandatory).
        """
        if award.buyer != self.name:
            return
        if award.award in self.rejected_awards:
            self.bus.send(self.name, award.seller, AwardReject(award.award, self.name, award.seller, award.task))
            return
        if award.award not in self.seen_awards:
            j = self.problem.task_index[award.task]
            cost = float(self.scheduler.add_costs(np.array([j], dtype=np.intp))[0])
            affordable = cost + self.epsilon <= award.price + 1e-9 * max(1.0, abs(award.price))
            if not (award.mandatory and cost < np.inf) and not affordable:
                self.rejected_awards.add(award.award)
                self.bus.send(self.name, award.seller, AwardReject(award.award, self.name, award.seller, award.task))
                return
            self.seen_awards.add(award.award)
            self.scheduler.add(j)
            self.account.credit(award.award, award.task, award.seller, award.price)
        self.bus.send(self.name, award.seller, AwardAck(award.award, self.name, award.seller, award.task))

    def open_auction(self, auction: int, closes_at: float) -> AuctionRecord | None:
        """Offer every held task; ``None`` when there is nothing to sell."""
        held = self.holdings()
        if not held:
            return None
        return self._open(auction, closes_at, held, announce=True)

    def close_auction(self) -> AuctionRecord | None:
        """Sell at most one task: the most profitable bid below its reserve."""
        rec, self.auction = self.auction, None
        if rec is None:
            return None
        index = self.problem.task_index
        held = set(self.scheduler.route)
        reserves = {t: self.scheduler.removal_saving(index[t]) for t in rec.offered if index[t] in held}
        rec.reserves = reserves
        choice = clear_robotrader(rec.bids, reserves, index)
        if choice is not None:
            buyer, task, price = choice
            self.scheduler.remove(index[task])
            self._send_award(rec, buyer, task, price)
        return rec


class OpTrader(Trader):
    """The scientists' trader: sells the decomposed rock tasks, never buys.

    Its reserve is unbounded (its tasks must be done).  It awards at most
    ``mapa`` tasks per auction and never more than one to one bidder.
    """

    def __init__(
        self,
        sim: Simulation,
        bus: SimBus,
        account: Account,
        ack_timeout: float,
        problem: Problem,
        mapa: int,
        random_awards: bool,
        rng: np.random.Generator,
        rover_names: list[str],
    ) -> None:
        super().__init__(OPTRADER, sim, bus, account, ack_timeout)
        self.problem = problem
        self.mapa = mapa
        self.random_awards = random_awards
        self.rng = rng
        self.rover_names = rover_names
        unassignable = set(problem.unassignable)
        self._held: list[str] = [t.id for t in problem.tasks]
        self.unassignable: tuple[str, ...] = tuple(t for t in self._held if t in unassignable)

    def holdings(self) -> tuple[str, ...]:
        return tuple(self._held)

    def take_back(self, task: str) -> None:
        index = self.problem.task_index
        self._held = sorted([*self._held, task], key=index.__getitem__)

    def release(self, tasks: set[str]) -> None:
        """Forget tasks the rovers already hold at the start of a session."""
        self._held = [t for t in self._held if t not in tasks]

    def offerable(self) -> tuple[str, ...]:
        """Held tasks that some rover can do."""
        bad = set(self.unassignable)
        return tuple(t for t in self._held if t not in bad)

    def open_auction(self, auction: int, closes_at: float) -> AuctionRecord | None:
        """Announce the unallocated tasks (or, in random mode, prepare to assign)."""
        offered = self.offerable()
        if not offered:
            return None
        return self._open(auction, closes_at, offered, announce=not self.random_awards)

    def close_auction(self) -> AuctionRecord | None:
        """Award up to MAPA tasks: the lowest bids (or at random), one per bidder."""
        rec, self.auction = self.auction, None
        if rec is None:
            return None
        rec.random = self.random_awards
        rec.reserves = {t: float("inf") for t in rec.offered}
        if self.random_awards:
            choices = clear_random(self.problem, rec.offered, self.rover_names, self.mapa, self.rng)
        else:
            choices = clear_optrader(rec.bids, rec.offered, self.mapa, self.problem.task_index)
        for buyer, task, price in choices:
            self._held.remove(task)
            self._send_award(rec, buyer, task, price, mandatory=self.random_awards)
        return rec
