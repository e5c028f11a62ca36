"""The machinery every trader shares: contracts with retransmission, the token, its timers.

A trader is an agent: it acts on the messages the bus delivers to it and on
its own timers, and on nothing else (Goldberg et al. 2003, Sec. 3: "each
robot can act autonomously at all times").  This module holds what the
RoboTrader and the OpTrader have in common; :mod:`marsmarket.market.traders`
holds when they auction, :mod:`marsmarket.market.robotrader` and
:mod:`marsmarket.market.optrader` what they decide.

Ownership protocol (robust to loss, duplication, delay and reordering):

1. At clearing, the seller removes the task from its holdings, debits the
   price and sends an :class:`Award`; it keeps the award in its outbox.
2. The buyer takes the task when the award first arrives (bids are binding),
   credits the price and answers :class:`AwardAck`; a repeated award (same
   id) is only acknowledged again.  If a late award changed the buyer's
   route since it bid and the task became dearer than the price, it answers
   :class:`AwardReject` instead (and again to every copy); the seller takes
   the task back and refunds itself.
3. The seller resends the award until the answer comes, after the buyer's
   retransmission timeout (:mod:`marsmarket.market.rto`: estimated from the
   round trips measured, doubled at each timeout).

A task is thus always held by exactly one trader or, between clearing and
the buyer's answer, in exactly one seller's outbox.

Token protocol (:mod:`marsmarket.market.ring`): the turn passes by message,
resent until acknowledged; a silent recipient is skipped; a lost token is
regenerated.  Quiescence (:mod:`marsmarket.market.announce`): its detector
announces it to everyone, and every trader parks.

Crashes: :meth:`Trader.crash` stops a trader (it receives nothing, its timers
die); :meth:`Trader.restart` brings it back with its holdings, outbox and
ledger (stable storage), aborts an auction it had open, resends what is
unanswered and, if it held the token, takes its turn again.  Only the
environment (a simulation harness, or the operating system) calls them.

Auction timing: an auctioneer knows whom it called.  It clears as soon as
every live callee has answered, by a :class:`Bid` or a :class:`Decline`
(nothing to offer that beats the call's reserves, or it may not bid now);
the call's deadline ``closes_at`` is only the timeout for the silent ones (a
lost call or answer, a callee that died or restarted).  An auction nobody was
called to (OTrand's, or every peer down) clears at once.  A late answer, after
the clearing, is ignored as a late bid always was.

Task data (:mod:`marsmarket.market.told`): a call carries the data of the
offered tasks its recipient has not yet shown it knows; a bidder named a
task it does not know asks (:class:`TaskQuery`) and the auctioneer answers
(:class:`TaskData`).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

from marsmarket.bus.base import Bus, Clock, Envelope
from marsmarket.market.announce import QuiescenceAnnouncer
from marsmarket.market.context import MarketContext
from marsmarket.market.ledger import Account
from marsmarket.market.messages import (
    Award,
    AwardAck,
    AwardReject,
    Bid,
    CallForBids,
    Decline,
    Disclosure,
    Key,
    Probe,
    Quiescent,
    QuiescentAck,
    TaskData,
    TaskQuery,
    TokenAck,
    YourTurn,
)
from marsmarket.market.modes import MarketConfig
from marsmarket.market.ring import Token, TokenRing
from marsmarket.market.rto import RetransmitTimer
from marsmarket.market.storage import StableStorage
from marsmarket.market.told import Told
from marsmarket.market.turns import Team
from marsmarket.problem import Task

__all__ = ["AuctionRecord", "Token", "Trader", "TraderObserver", "TraderReport", "TraderStatus"]

log = logging.getLogger("marsmarket")


@dataclass
class AuctionRecord:
    """What happened in one auction (for monitors, invariants and reports).

    ``reserves`` maps task id -> the auctioneer's reserve at clearing (``inf``
    for the OpTrader); ``bundles`` are the bundles it offered whole and
    ``bundle_reserves`` their reserves (what removing all of one saves); ``swaps`` whether it
    invited swap offers (:mod:`marsmarket.market.swaps`), ``pairs`` pair proposals
    (:mod:`marsmarket.market.pairs`).  ``called`` are the peers its call went to, ``declined`` those that
    answered with a :class:`Decline`, ``waiting`` the callees not heard yet (it clears when none is left
    alive, or at ``closes_at``), ``closed_at`` when it cleared.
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
    bundles: tuple[tuple[str, ...], ...] = ()
    bundle_reserves: dict[tuple[str, ...], float] = field(default_factory=dict)
    swaps: bool = False
    pairs: bool = False
    called: tuple[str, ...] = ()
    declined: set[str] = field(default_factory=set)
    waiting: set[str] = field(default_factory=set)
    closed_at: float | None = None


@dataclass(frozen=True, slots=True)
class TraderStatus:
    """What a trader reports of itself whenever it changes (:meth:`TraderObserver.on_status`): the
    announcement it is parked on (``None``: trading) and the buyers of its unanswered awards, one per award.

    A harness decides that a run is over from these reports alone, as a fleet's
    coordinator does from its rovers' status messages.
    """

    trader: str
    parked: Quiescent | None
    awaiting: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class TraderReport:
    """A trader's final report: what it holds, the tasks of its awards still unanswered, what it did (auctions
    held, awards made); the OpTrader adds the tasks no rover can do and those it still holds for sale."""

    trader: str
    holdings: tuple[str, ...]
    unanswered: tuple[str, ...]
    auctions: int
    awards_made: int
    unassignable: tuple[str, ...] = ()
    unallocated: tuple[str, ...] = ()


class _Outbox(dict[str, "Award"]):
    """A trader's unanswered awards by id; every change is reported (the trader's status changed)."""

    def __init__(self, changed: Callable[[], None], items: dict[str, Award] | None = None) -> None:
        super().__init__(items or {})
        self._changed = changed

    def __setitem__(self, key: str, value: Award) -> None:
        super().__setitem__(key, value)
        self._changed()

    def __delitem__(self, key: str) -> None:
        super().__delitem__(key)
        self._changed()

    def pop(self, key: str, *default: Any) -> Any:
        had = key in self
        value = super().pop(key, *default)
        if had:
            self._changed()
        return value

    def clear(self) -> None:
        super().clear()
        self._changed()


class TraderObserver:
    """Hooks a harness may attach to a trader (tracing, monitors); every method is a no-op."""

    def on_status(self, trader: Trader, status: TraderStatus) -> None:
        """``trader`` reports its status: it parked or woke, or its unanswered awards changed."""

    def on_auction_open(self, trader: Trader, record: AuctionRecord) -> None:
        """``trader`` opened an auction."""

    def on_auction_close(self, trader: Trader, record: AuctionRecord) -> None:
        """``trader`` cleared an auction (its awards are sent)."""

    def on_change(self, trader: Trader, kind: str, award: Award) -> None:
        """Ownership changed at ``trader``: ``kind`` is ``take``, ``refuse``, ``back`` or ``ack``."""

    def on_parked(self, trader: Trader, announcement: Quiescent) -> None:
        """``trader`` heard (or made) a quiescence announcement."""

    def on_token(self, trader: Trader, token: YourTurn | Probe) -> None:
        """``trader`` accepted a token."""


class Trader(TokenRing, QuiescenceAnnouncer, StableStorage):
    """Shared protocol machinery; see the module docstring.

    Parameters
    ----------
    ctx
        What every trader of the market shares: the clock and the bus
        (protocols, not a concrete bus), the market's parameters (epsilon,
        auction time, timeouts, synchronisation) and the team.
    name
        Bus name.
    account
        Its side of the ledger.
    """

    def __init__(self, ctx: MarketContext, name: str, account: Account) -> None:
        self.ctx = ctx
        self.name = name
        self.clock: Clock = ctx.clock
        self.bus: Bus = ctx.bus
        self.account = account
        self.config: MarketConfig = ctx.config
        self.team: Team = ctx.team
        self.observer = TraderObserver()
        self.alive = True
        self._parked: Quiescent | None = None
        self._outbox = _Outbox(self._status_changed)
        self.seen_awards: set[str] = set()
        self.auction: AuctionRecord | None = None
        self.auctions = 0
        self.awards_made = 0
        self.dirty = False  # ownership changed here since this trader last passed the token
        self.down: set[str] = set()  # peers that did not take the token (skipped until they answer)
        self.dead: set[str] = set()  # peers declared dead: no bids to them, no awards from them
        # token state
        self.seen: Key | None = None
        self.holding: Token | None = None
        self.last_token: Token | None = None
        self.outgoing: Token | None = None
        self.last_sign = self.clock.now
        self._gen = 0
        self._award_seq = 0
        self._auction_seq = 0
        self._tries: dict[str, int] = {}
        self._sent_at: dict[str, float] = {}
        self._out_tries = 0
        self._out_sent_at = 0.0
        self.timers: dict[str, RetransmitTimer] = {}
        self._announce: dict[str, int] = {}
        self._settled: Callable[[], None] | None = None
        self.told = Told(self.team.peers(name))  # which peers know which of the tasks its calls named
        self._bidders = frozenset(self.team.bidders(name))  # whom its calls wait for
        self.bus.register(name, self.receive)

    # ------------------------------------------------------------ status
    @property
    def parked(self) -> Quiescent | None:
        """The quiescence announcement this trader is parked on (``None``: trading)."""
        return self._parked

    @parked.setter
    def parked(self, announcement: Quiescent | None) -> None:
        self._parked = announcement
        self._status_changed()

    @property
    def outbox(self) -> dict[str, Award]:
        """Its awards not answered yet, by id (resent until answered)."""
        return self._outbox

    @outbox.setter
    def outbox(self, awards: dict[str, Award]) -> None:
        self._outbox = _Outbox(self._status_changed, awards)
        self._status_changed()

    def _status_changed(self) -> None:
        status = TraderStatus(self.name, self._parked, tuple(a.buyer for a in self._outbox.values()))
        self.observer.on_status(self, status)

    def final_report(self) -> TraderReport:
        """What this trader reports at the end of a run: its holdings, auctions held, awards made."""
        unanswered = tuple(t for a in self.outbox.values() for t in a.tasks)
        return TraderReport(self.name, self.holdings(), unanswered, self.auctions, self.awards_made)

    # ------------------------------------------------------------ timers
    def after(self, delay: float, action: Callable[[], None]) -> None:
        """Run ``action`` in ``delay`` s unless this trader crashed in between."""
        gen = self._gen

        def fire() -> None:
            if self.alive and self._gen == gen:
                action()

        self.clock.call_later(delay, fire)

    def timer(self, peer: str) -> RetransmitTimer:
        """The retransmission timer towards ``peer``."""
        t = self.timers.get(peer)
        if t is None:
            t = self.timers[peer] = RetransmitTimer(self.config.ack_timeout, self.config.max_ack_timeout)
        return t

    def _answered(self, peer: str, resends: int, sent_at: float) -> None:
        """``peer`` answered a message first sent at ``sent_at`` and resent ``resends`` times."""
        if resends == 0:  # Karn's rule: only an answer to a single send measures the round trip
            self.timer(peer).sample(self.clock.now - sent_at)
        else:
            self.timer(peer).answered_after(resends)

    def patience(self) -> float:
        """The longest estimated timeout towards any peer, times ``token_tries`` (s): how long
        one pass of the token to a live peer may take."""
        longest = max((t.estimate for t in self.timers.values()), default=self.config.ack_timeout)
        return self.config.token_tries * max(longest, self.config.ack_timeout)

    def send(self, recipient: str, message: Any) -> None:
        """Send one message (nothing while down)."""
        if self.alive:
            self.bus.send(self.name, recipient, message)

    # ------------------------------------------------------------ messages
    def receive(self, env: Envelope) -> None:
        """Dispatch one delivered message."""
        if not self.alive:
            return
        self.down.discard(env.sender)  # it is evidently up
        msg = env.message
        if isinstance(msg, Bid):
            if msg.bidder == env.sender:  # a bid counts only from its own bidder
                self.on_bid(msg)
        elif isinstance(msg, Decline):
            if msg.bidder == env.sender:
                self.on_decline(msg)
        elif isinstance(msg, AwardAck):
            self._on_answer(msg.award, "ack")
        elif isinstance(msg, Award):
            self.on_award(msg)
        elif isinstance(msg, AwardReject):
            self._on_answer(msg.award, "refused")
        elif isinstance(msg, CallForBids):
            self.last_sign = self.clock.now
            self.on_call(msg)
        elif isinstance(msg, (YourTurn, Probe)):
            self._on_token(msg)
        elif isinstance(msg, TokenAck):
            self._on_token_ack(msg)
        elif isinstance(msg, Quiescent):
            self._on_quiescent(msg)
        elif isinstance(msg, QuiescentAck):
            if (msg.epoch, msg.origin, msg.seq) == self._announce_key():
                self._announce.pop(msg.sender, None)
        elif isinstance(msg, TaskQuery):
            self.on_query(msg)
        elif isinstance(msg, TaskData):
            self.on_task_data(msg)
        else:
            self.on_other(env)

    def on_other(self, env: Envelope) -> None:
        """A message of another family (a subclass may handle it)."""
        log.warning("%s: ignoring unknown message %r", self.name, env.message)

    def on_bid(self, bid: Bid) -> None:
        """Record a bid for the open auction (the first copy counts; none from a trader declared dead).

        A rover declared dead by mistake may still bid until it hears so; an
        award to it would be taken back with the tasks it held when it was
        declared, and it would hold the task a second time.
        """
        self.told.bid(bid.bidder, bid.auction)  # it knows what the call named (even if the bid is late)
        a = self.auction
        if a is None or bid.auction != a.auction or self.clock.now > a.closes_at or bid.bidder in self.dead:
            return
        a.bids.setdefault(bid.bidder, bid)
        self._heard(a, bid.bidder)

    def on_decline(self, decline: Decline) -> None:
        """A callee has no bid for the open auction: one fewer to wait for (a late one is ignored)."""
        if decline.read:
            self.told.bid(decline.bidder, decline.auction)  # it read the call, and learned what it carried
        a = self.auction
        if a is None or decline.auction != a.auction or self.clock.now > a.closes_at or decline.bidder in self.dead:
            return
        a.declined.add(decline.bidder)
        self._heard(a, decline.bidder)

    def _heard(self, rec: AuctionRecord, callee: str) -> None:
        """``callee`` answered ``rec``'s call: if every live callee has (and this trader may clear early), clear
        as soon as the delivery of this answer is over."""
        waiting = rec.waiting
        waiting.discard(callee)
        if waiting and (len(waiting) > len(self.dead) or not waiting <= self.dead):
            return
        if self.may_close_early(rec):  # once this delivery is over (an observer sees the answer before the clearing)
            self.after(0.0, lambda: self._close(rec))

    def may_close_early(self, rec: AuctionRecord) -> bool:
        """Whether ``rec`` may clear before its deadline once every live callee answered (subclasses decide by
        their synchronisation)."""
        return True

    def task_data(self, ids: tuple[str, ...]) -> tuple[Task, ...]:
        """The data of tasks this trader knows, for a message that names them (its receiver may not know them)."""
        raise NotImplementedError

    def on_query(self, query: TaskQuery) -> None:
        """A peer asks for the data of tasks: tell it those this trader named in a call."""
        named = tuple(t for t in query.tasks if self.told.named(t))
        if named:
            self.send(query.sender, TaskData(self.name, self.task_data(named)))

    def on_task_data(self, data: TaskData) -> None:
        """The answer to a :class:`TaskQuery` (a trader that never asks ignores it)."""
        log.warning("%s: ignoring task data it did not ask for from %s", self.name, data.sender)

    def on_call(self, call: CallForBids) -> None:
        """A call for bids arrived (only RoboTraders bid)."""

    def on_award(self, award: Award) -> None:
        """An award arrived (only RoboTraders buy)."""

    def take_back(self, award: Award) -> None:
        """Hold the task of ``award`` again after it was refused."""
        raise NotImplementedError

    def award_taken(self, award: Award) -> None:
        """The buyer took ``award`` (its acknowledgement arrived)."""

    def holdings(self) -> tuple[str, ...]:
        """Ids of the tasks this trader holds now."""
        raise NotImplementedError

    def change(self, kind: str, award: Award) -> None:
        """Ownership changed here: note it for the token, tell the observer, wake a parked market.

        A buyer taking an award (``take``) does not blacken its token: the
        seller, which passes the token only once its awards are answered (or
        keeps it black while they are not), accounts for the change.
        """
        if kind != "take":
            self.dirty = True
        self.observer.on_change(self, kind, award)
        if self.parked is not None and kind in ("back", "ack", "gift"):
            self.wake()

    def _on_answer(self, award_id: str, kind: str) -> None:
        award = self.outbox.pop(award_id, None)
        if award is None:
            return  # a repeated answer
        resends = self._tries.pop(award_id, 0)
        sent_at = self._sent_at.pop(award_id, None)
        if sent_at is not None:  # not known for an award recovered from a journal: no sample
            self._answered(award.buyer, resends, sent_at)
        if kind == "refused":
            self.account.credit(award.award, award.label, award.buyer, award.price)
            self.take_back(award)
            self.change("back", award)
        else:
            self.award_taken(award)
            if self.parked is not None:
                self.change("ack", award)  # taken while the market was parked: it must trade again
        if not self.outbox and self._settled is not None:
            done, self._settled = self._settled, None
            done()

    # ------------------------------------------------------------ auctions
    def open_auction(
        self,
        offered: tuple[str, ...],
        closes_at: float,
        *,
        announce: bool = True,
        bundles: tuple[tuple[str, ...], ...] = (),
        swaps: bool = False,
        pairs: bool = False,
        seller: Disclosure | None = None,
        reserves: tuple[float, ...] = (),
        bundle_reserves: tuple[float, ...] = (),
    ) -> AuctionRecord:
        """Offer ``offered`` until ``closes_at`` and arm the closing timer; ``bundles`` of them are also sold
        whole, ``swaps`` and ``pairs`` invite swap offers and pair proposals, ``seller`` is what the auctioneer
        discloses of itself for them, ``reserves`` and ``bundle_reserves`` are its reserves (``CallForBids``'s
        fields).  It clears when every live peer it called has answered, or at ``closes_at``."""
        self._auction_seq += 1
        rec = AuctionRecord(
            self._auction_seq, self.name, self.clock.now, closes_at, offered, bundles=bundles, swaps=swaps, pairs=pairs
        )
        self.auction = rec
        called: list[str] = []
        if announce:
            call = CallForBids(
                rec.auction, self.name, offered, closes_at, self.bid_limit(), bundles, self.bundle_size(), swaps,
                pairs, seller, reserves, bundle_reserves,
            )  # fmt: skip
            told = self.told
            told.call(rec.auction, offered)
            made: dict[tuple[str, ...], CallForBids] = {(): call}  # one message per set of data to bring (most: none)
            for peer in self.team.peers(self.name):
                if peer not in self.down:
                    untold = told.untold(peer, offered)  # the data goes with the call that first brings a task
                    msg = made.get(untold)
                    if msg is None:
                        msg = made[untold] = replace(call, info=self.task_data(untold))
                    self.send(peer, msg)
                    if peer in self._bidders:  # the OpTrader never buys: it is told, not waited for
                        called.append(peer)
        rec.called = tuple(called)
        rec.waiting = set(called)
        self.observer.on_auction_open(self, rec)
        self.after(closes_at - self.clock.now, lambda: self._close(rec))
        if not called:  # nobody to wait for (no call, or every peer down)
            self._heard(rec, "")
        return rec

    def bid_limit(self) -> int:
        """How many of its lowest prices a bidder sends (``CallForBids.best``; 0: all)."""
        return 0

    def bundle_size(self) -> int:
        """The largest bundle of offered tasks a bidder may bid on (``CallForBids.bundle_size``; 0: none)."""
        return 0

    def _close(self, rec: AuctionRecord) -> None:
        if self.auction is not rec:
            return  # cleared already, or aborted by a restart
        self.auction = None
        rec.closed_at = self.clock.now
        self.auctions += 1
        self.clear(rec)
        if rec.awards:
            self.dirty = True
        self.observer.on_auction_close(self, rec)
        self.after_auction(rec)

    def clear(self, rec: AuctionRecord) -> None:
        """Decide the awards of ``rec`` and send them (subclasses)."""
        raise NotImplementedError

    def after_auction(self, rec: AuctionRecord) -> None:
        """The auction is cleared: what next (subclasses)."""
        raise NotImplementedError

    def send_award(
        self,
        rec: AuctionRecord | None,
        buyer: str,
        task: str,
        price: float,
        bundle: tuple[str, ...] = (),
        *,
        mandatory: bool = False,
        give_back: bool = False,
        exchange: tuple[str, ...] = (),
        answers: str = "",
        route: tuple[str, ...] = (),
    ) -> Award:
        """Debit ``price``, keep the award in the outbox and send it (resent until answered).

        ``rec`` is the auction it clears (``None`` for a give-back or a swap's return award, which
        no auction makes); ``bundle`` the other tasks of a bundle award (one contract with
        ``task``); the other fields are the :class:`~marsmarket.market.messages.Award`'s.
        """
        self._award_seq += 1
        auction = rec.auction if rec is not None else 0
        award = Award(
            f"{self.name}#{self._award_seq}", auction, self.name, buyer, task, float(price), mandatory, give_back,
            bundle, exchange, answers, route, self.task_data((task, *bundle)),
        )  # fmt: skip
        self.account.debit(award.award, award.label, buyer, price)
        self.outbox[award.award] = award
        self._tries[award.award] = 0
        self._sent_at[award.award] = self.clock.now
        if rec is not None:
            rec.awards.append(award)
            self.awards_made += 1
        self.send(buyer, award)
        self.after(self.timer(buyer).wait(0), lambda: self._resend(award.award))
        return award

    def _resend(self, award_id: str) -> None:
        award = self.outbox.get(award_id)
        if award is None:
            return  # answered
        resends = self._tries[award_id] = self._tries.get(award_id, 0) + 1
        self.send(award.buyer, award)
        self.after(self.timer(award.buyer).wait(resends), lambda: self._resend(award_id))

    def stalled(self) -> bool:
        """Whether an award of this trader is still unanswered after many resends (buyer down)."""
        limit = self.config.token_tries + 2
        return bool(self.outbox) and all(self._tries.get(a, 0) >= limit for a in self.outbox)

    def when_settled(self, action: Callable[[], None]) -> None:
        """Run ``action`` once every award is answered, or after the settling timeout."""
        if not self.outbox:
            action()
            return
        self._settled = action

        def timeout() -> None:
            if self._settled is action:
                self._settled = None
                action()

        self.after(self.patience(), timeout)

    # ------------------------------------------------------------ crashes
    def crash(self) -> None:
        """Stop: receive nothing, send nothing, every timer dies (state survives)."""
        self.alive = False
        self._gen += 1

    def restart(self) -> None:
        """Come back after :meth:`crash`: abort an open auction, resend what is unanswered."""
        if self.alive:
            return
        self.alive = True
        self._gen += 1
        self.auction = None
        self._settled = None
        self.last_sign = self.clock.now
        for award_id in sorted(self.outbox):
            self._resend(award_id)
        if self.outgoing is not None:
            tok, self.outgoing = self.outgoing, None
            self.pass_token(tok)
        q = self.parked
        if q is not None and q.detector == self.name and self._announce:
            self._announce_round(q)
        if q is not None and q.blocked:
            self.after(self.retry_after(), lambda: self._retry(q))
        self.on_restart()

    def on_restart(self) -> None:
        """Resume after a restart (subclasses: take the held turn again, re-arm timers)."""
