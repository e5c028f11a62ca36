"""Tests of marsmarket.market.protocol: what a trader does across a crash and a restart."""

from __future__ import annotations

import pytest

from marsmarket.market import OPTRADER, MarketConfig, MarketMonitor, MarketSession
from marsmarket.scenarios import mars
from marsmarket.scheduling.scheduler import SchedulerSpec


class _CrashFirstSeller(MarketMonitor):
    """Crashes the first RoboTrader whose auction sends an award, revives it ``down`` seconds later."""

    def __init__(self, down: float) -> None:
        self.down = down
        self.crashed: list[tuple[str, int]] = []

    def on_auction_close(self, session, record) -> None:  # type: ignore[no-untyped-def]
        if record.auctioneer == OPTRADER or not record.awards or self.crashed:
            return
        name = record.auctioneer
        session.kill(name)  # the award is on the wire; its acknowledgement will find the seller down
        self.crashed.append((name, len(session.traders[name].outbox)))
        session.sim.call_later(self.down, lambda: session.revive(name))


@pytest.mark.parametrize("sync", ["round-robin", "async"])
@pytest.mark.parametrize("seed", [0, 1])
def test_seller_revived_with_an_unacknowledged_award_resends_it(sync: str, seed: int) -> None:
    """A seller that crashes right after awarding and comes back resends the award: the run ends settled."""
    mon = _CrashFirstSeller(down=30.0)
    cfg = MarketConfig(scheduler=SchedulerSpec("insertion"), sync=sync, max_rounds=300)
    p = mars(seed, rocks=12, rovers=3)
    session = MarketSession(p, "otrand", 1, seed, config=cfg, monitor=mon)
    res = session.run()
    assert mon.crashed and mon.crashed[0][1] > 0  # the scenario happened: a seller went down mid-award
    assert res.quiescent and res.pending == () and session.in_flight() == []
    assert res.ledger_balanced
    assert sorted(t for seq in res.plan.routes.values() for t in seq) == sorted(t.id for t in p.tasks)


def test_timeouts_rise_to_a_round_trip_above_the_ack_timeout() -> None:
    """Every round trip (3 s) is above the ack timeout (1 s), so every first send is resent before its answer
    comes: by Karn's rule no such answer is a sample, yet the timeouts still rise above the round trip (an
    answer after resends keeps the backed-off timeout), and the market ends quiescent."""
    s = MarketSession(mars(1, rocks=6, rovers=3), "otnorm", 1, seed=1, config=MarketConfig(latency=1.5))
    assert s.config.ack_timeout < 2 * 1.5
    assert s.run().quiescent
    timers = [t for trader in s.traders.values() for t in trader.timers.values()]
    assert timers and all(t.estimate > 2 * 1.5 for t in timers)


class _RoverAuctions(MarketMonitor):
    """Keeps every closed auction of a rover (not the OpTrader)."""

    def __init__(self) -> None:
        self.records: list[object] = []

    def on_auction_close(self, session, record) -> None:  # type: ignore[no-untyped-def]
        if record.auctioneer != OPTRADER:
            self.records.append(record)


@pytest.mark.parametrize("mode", ["otnorm", "otrand"])
def test_in_a_rovers_auction_every_bidder_prices_every_task_it_can_do(mode: str) -> None:
    """A rover sells the single most profitable of all bids, so it asks for every price: each bid in its
    auction prices each offered task the bidder can do (the OpTrader asks for only the MAPA lowest)."""
    mon = _RoverAuctions()
    s = MarketSession(mars(0, rocks=10, rovers=3), mode, 2, seed=0, monitor=mon)
    s.run()
    p = s.problem
    multi = [r for r in mon.records if any(len(b.prices) > 1 for b in r.bids.values())]  # type: ignore[attr-defined]
    assert multi, "no rover auction drew a bid on two tasks"
    for rec in mon.records:
        for bidder, bid in rec.bids.items():  # type: ignore[attr-defined]
            able = {t for t in rec.offered if p.capable[p.rover_index[bidder], p.task_index[t]]}  # type: ignore[attr-defined]
            assert {t for t, _ in bid.prices} == able


class _DeclaredDeadByMistake(MarketMonitor):
    """At the OpTrader's first auction, the OpTrader alone counts ``rover`` dead (it has not heard, and bids on)."""

    def __init__(self, rover: str) -> None:
        self.rover = rover
        self.declared = False
        self.bids_after = 0
        self.awarded_after: list[str] = []

    def on_auction_open(self, session, record) -> None:  # type: ignore[no-untyped-def]
        if record.auctioneer == OPTRADER and not self.declared:
            session.traders[OPTRADER].dead.add(self.rover)
            self.declared = True

    def on_message(self, session, env) -> None:  # type: ignore[no-untyped-def]
        bid = env.message
        if self.declared and env.recipient == OPTRADER and getattr(bid, "bidder", None) == self.rover:
            self.bids_after += 1

    def on_auction_close(self, session, record) -> None:  # type: ignore[no-untyped-def]
        if record.auctioneer == OPTRADER and self.declared:
            self.awarded_after += [a.buyer for a in record.awards if a.buyer == self.rover]


@pytest.mark.parametrize("seed", [0, 1])
def test_no_award_goes_to_a_rover_declared_dead_that_still_bids(seed: int) -> None:
    """A rover declared dead by mistake bids on until it hears so; none of those bids is taken (an award to it
    would be taken back with what it held when declared, and the task would be held twice)."""
    mon = _DeclaredDeadByMistake("r2")
    session = MarketSession(mars(seed, rocks=8, rovers=3), "otnorm", 1, seed, monitor=mon)
    session.run()
    assert mon.bids_after > 0  # the scenario happened: the "dead" rover's bids reached the OpTrader
    assert mon.awarded_after == []
