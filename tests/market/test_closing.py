"""Tests of when an auction clears and whom its call asks (issues 29 and 26).

An auctioneer clears as soon as every live peer it called has bid or declined (the deadline only times the
silent ones out); a rover's call announces its reserves, and a bidder whose prices cannot beat them declines
without building a bid.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from marsmarket.bus.base import Envelope
from marsmarket.bus.sim import Faults
from marsmarket.market import OPTRADER, MarketConfig, MarketMonitor, MarketSession
from marsmarket.market.contracts import REGISTRY
from marsmarket.market.messages import Award, Bid, CallForBids, Decline
from marsmarket.market.protocol import AuctionRecord
from marsmarket.problem import Problem, Rover, Task
from marsmarket.scenarios import mars
from marsmarket.verify import MarketInvariants
from marsmarket.verify.knowledge import told


def _sent(trader: object) -> list[object]:
    """Capture what ``trader`` sends instead of putting it on the bus."""
    out: list[object] = []
    trader.send = lambda to, msg: out.append(msg)  # type: ignore[attr-defined]
    return out


def _env(sender: str, recipient: str, message: object, now: float) -> Envelope:
    return Envelope(0, sender, recipient, message, now, now)


class _Calls(MarketMonitor):
    """The calls for bids delivered, by (auctioneer, auction); kills ``victim`` when the first OpTrader auction
    opens (after its calls left)."""

    def __init__(self, victim: str | None = None) -> None:
        self.calls: dict[tuple[str, int], CallForBids] = {}
        self.victim = victim
        self.first: AuctionRecord | None = None

    def on_message(self, session: Any, env: Envelope) -> None:
        if isinstance(env.message, CallForBids):
            self.calls[env.message.auctioneer, env.message.auction] = env.message

    def on_auction_open(self, session: Any, record: AuctionRecord) -> None:
        if self.victim is not None and self.first is None and record.auctioneer == OPTRADER:
            self.first = record
            session.kill(self.victim)


def test_an_auction_every_callee_answers_clears_one_round_trip_after_its_call() -> None:
    """Fault-free in turns, every rover called answers (a bid or a decline) and each auction clears one round
    trip after it opened, long before its deadline; the OpTrader is told but not waited for (it never buys)."""
    s = MarketSession(mars(0, rocks=12, rovers=3), "otnorm", 1, seed=0, keep_records=True)
    assert s.run().quiescent
    lat = s.config.latency
    assert any(r.declined for r in s.records) and any(r.bids for r in s.records)
    for r in s.records:
        assert set(r.called) == set(s.team.robots) - {r.auctioneer}
        assert set(r.bids) | r.declined == set(r.called) and not set(r.bids) & r.declined and not r.waiting
        assert r.closed_at == pytest.approx(r.opened_at + 2 * lat) and r.closed_at < r.closes_at


def test_a_silent_callee_makes_the_auction_wait_for_its_deadline() -> None:
    """A rover that dies after the call left never answers: the auction clears at its deadline, with the
    others' bids."""
    mon = _Calls(victim="r3")
    s = MarketSession(mars(0, rocks=12, rovers=3), "otnorm", 1, seed=0, monitor=mon)
    while mon.first is None or mon.first.closed_at is None:
        assert s.step()
    rec = mon.first
    assert rec.waiting == {"r3"} and set(rec.bids) == {"r1", "r2"}
    assert rec.closed_at == rec.closes_at and len(rec.awards) == 1


def test_a_callee_declared_dead_is_not_waited_for() -> None:
    """A callee the auctioneer has declared dead cannot answer (its answers are ignored): once every other
    callee has answered, the auction clears."""
    s = MarketSession(mars(0, rocks=6, rovers=3), "otnorm", 1, seed=0)
    op = s.op
    op.dead.add("r3")
    rec = op.open_auction(op.holdings(), s.sim.now + 8.0)
    s.sim.run_until(1.0)
    assert rec.closed_at == pytest.approx(rec.opened_at + 2 * s.config.latency)
    assert set(rec.bids) == {"r1", "r2"} and rec.waiting == {"r3"}


def test_an_answer_after_the_clearing_or_from_another_sender_is_ignored() -> None:
    """A bid for an auction that has cleared is not recorded; a decline that names another bidder than its
    sender does not count for it."""
    s = MarketSession(mars(0, rocks=6, rovers=3), "otnorm", 1, seed=0)
    op = s.op
    rec = op.open_auction(op.holdings(), s.sim.now + 8.0)
    s.sim.run_until(1.0)
    assert rec.closed_at is not None and rec.closed_at < rec.closes_at
    before = dict(rec.bids)
    op.receive(_env("r1", op.name, Bid(rec.auction, "r1", ((op.holdings()[0], 0.0),)), s.sim.now))
    assert rec.bids == before and op.auction is None
    nxt = op.open_auction(op.holdings(), s.sim.now + 8.0)
    op.receive(_env("r1", op.name, Decline(nxt.auction, "r2"), s.sim.now))
    assert "r2" in nxt.waiting and not nxt.declined


def test_an_auction_that_calls_nobody_clears_at_once() -> None:
    """OTrand's OpTrader awards at random without a call: its auctions clear the moment they open."""
    s = MarketSession(mars(0, rocks=12, rovers=3), "otrand", 3, seed=0, keep_records=True)
    assert s.run().quiescent
    op_auctions = [r for r in s.records if r.auctioneer == OPTRADER]
    assert op_auctions and all(r.called == () and r.closed_at == r.opened_at for r in op_auctions)


def test_asynchronous_auctions_keep_their_deadline_and_get_no_declines() -> None:
    """Asynchronous: a bidder is bound to the auction it bids in until its deadline, so every auction clears
    at its deadline, and nobody sends a decline the auctioneer would not act on."""
    mon = MarketInvariants(strict=True)
    s = MarketSession(mars(1, rocks=12, rovers=3), "otnorm", 1, seed=1, config=MarketConfig(sync="async"),
                      monitor=mon, keep_records=True)  # fmt: skip
    assert s.run().quiescent
    assert s.records and all(r.closed_at == r.closes_at for r in s.records)
    assert mon.stats["declines"] == 0 and not any(r.declined for r in s.records)


def test_a_rovers_call_announces_the_reserves_its_clearing_uses() -> None:
    """Each rover's call carries, in its offer's order, what removing each task saves it; fault-free its
    schedule does not change during its own auction, so its clearing uses exactly those reserves."""
    mon = _Calls()
    s = MarketSession(mars(0, rocks=20, rovers=4), "otnorm", 2, seed=0, monitor=mon, keep_records=True)
    assert s.run().quiescent
    rover_records = [r for r in s.records if r.auctioneer != OPTRADER]
    assert rover_records
    for rec in rover_records:
        call = mon.calls[rec.auctioneer, rec.auction]
        assert dict(zip(call.tasks, call.reserves, strict=True)) == rec.reserves
    assert all(c.reserves == () for (who, _), c in mon.calls.items() if who == OPTRADER)  # unbounded


def _field() -> Problem:
    """r1 at the origin; task ``a`` ten metres east, ``b`` one metre beyond it; r2 far north."""
    rovers = (Rover("r1", 0.0, 0.0), Rover("r2", 0.0, 80.0))
    tasks = (Task("a", 10.0, 0.0), Task("b", 11.0, 0.0), Task("c", 12.0, 0.0))
    return Problem(rovers, tasks)


def test_a_rover_that_cannot_beat_the_reserves_declines_without_building_a_bid(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Called with reserves below every price it could offer, a rover declines and none of its contracts is
    asked to price; called with reserves above them, it bids (and the contracts price)."""
    priced: list[str] = []
    for contract in REGISTRY.values():
        original = type(contract).price

        def counted(self: Any, trader: Any, call: Any, quote: Any, _original: Any = original) -> Any:
            priced.append(self.name)
            return _original(self, trader, call, quote)

        monkeypatch.setattr(type(contract), "price", counted)
    p = _field()
    s = MarketSession(p, "otnorm", 1, seed=0)
    r1 = s.robots[0]
    sent = _sent(r1)
    low = told(p, CallForBids(1, "r2", ("a", "b"), 8.0, reserves=(1.0, 1.0)))
    r1.on_call(low)
    assert sent == [Decline(1, "r1")] and priced == []
    high = told(p, CallForBids(2, "r2", ("a", "b"), 8.0, reserves=(1e6, 1e6)))
    r1.on_call(high)
    assert isinstance(sent[-1], Bid) and {t for t, _ in sent[-1].prices} == {"a", "b"} and priced


def test_a_bid_leaves_out_the_prices_that_cannot_beat_their_reserve() -> None:
    """Only a price strictly below its task's reserve is sent: at a reserve just above ``a``'s price it bids on
    ``a`` alone, at exactly its price on nothing."""
    p = _field()
    s = MarketSession(p, "otnorm", 1, seed=0)
    r1 = s.robots[0]
    sent = _sent(r1)
    eps = s.config.epsilon
    price_a = 10.0 + eps  # ten metres at 1 m/s, no work time
    r1.on_call(told(p, CallForBids(1, "r2", ("a", "b"), 8.0, reserves=(price_a + 1e-6, 1.0))))
    assert isinstance(sent[-1], Bid) and sent[-1].prices == (("a", pytest.approx(price_a)),)
    r1.on_call(told(p, CallForBids(2, "r2", ("a", "b"), 8.0, reserves=(price_a, 1.0))))
    assert sent[-1] == Decline(2, "r1")


def test_prices_are_kept_across_calls_until_the_schedule_changes() -> None:
    """A rover prices a task once per schedule: a second auctioneer's call on the same tasks costs no new
    insertion; once an award changes its schedule, the same call is priced afresh (here: it now beats the
    reserve it could not beat before)."""
    p = _field()
    s = MarketSession(p, "otnorm", 1, seed=0)
    r1 = s.robots[0]
    sent = _sent(r1)
    insertions: list[int] = []
    original = r1.scheduler._insertions  # type: ignore[attr-defined]

    def counted(tasks: np.ndarray) -> Any:
        insertions.append(len(tasks))
        return original(tasks)

    r1.scheduler._insertions = counted  # type: ignore[attr-defined]
    call = told(p, CallForBids(1, "r2", ("b", "c"), 8.0, reserves=(5.0, 5.0)))
    r1.on_call(call)
    assert sent == [Decline(1, "r1")] and insertions == [2]
    r1.on_call(told(p, CallForBids(3, OPTRADER, ("b", "c"), 8.0, best=1)))
    assert isinstance(sent[-1], Bid) and insertions == [2]  # the same schedule: the same prices
    award = Award(f"{OPTRADER}#1", 1, OPTRADER, "r1", "a", 100.0, info=told(p, CallForBids(1, "x", ("a",), 1.0)).info)
    r1.on_award(award)
    assert r1.holdings() == ("a",)
    n = len(insertions)
    r1.on_call(call)
    assert isinstance(sent[-1], Bid) and {t for t, _ in sent[-1].prices} == {"b", "c"} and insertions[n:] == [2]


@pytest.mark.parametrize(
    ("contracts", "mapa", "faults"),
    [("single", 1, None), ("bundle", 3, None), ("all", 3, None), ("single", 3, Faults(loss=0.1, seed=3))],
)
def test_every_invariant_holds_with_declines_and_reserves(contracts: str, mapa: int, faults: Faults | None) -> None:
    """The protocol's invariants hold (each bid exactly the prices below the reserves, a decline only with none,
    ownership, clearing) with every contract kind and under loss; rovers do decline."""
    mon = MarketInvariants(strict=True)
    cfg = MarketConfig(contracts=contracts)
    res = MarketSession(mars(2, rocks=16, rovers=4), "otnorm", mapa, seed=2, config=cfg, faults=faults,
                        monitor=mon).run()  # fmt: skip
    assert res.quiescent and not mon.violations and mon.stats["declines"] > 0 and mon.stats["bids"] > 0
