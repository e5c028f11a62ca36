"""Tests of marsmarket.market.protocol: what a trader does across a crash and a restart."""

from __future__ import annotations

import pytest

from marsmarket.market import OPTRADER, MarketConfig, MarketMonitor, MarketSession
from marsmarket.market.messages import Award, AwardAck, CallForBids, YourTurn
from marsmarket.market.protocol import AuctionRecord, Trader
from marsmarket.scenarios import mars
from marsmarket.scheduling.scheduler import SchedulerSpec


def test_an_auction_record_left_at_its_defaults_is_a_plain_single_task_auction() -> None:
    """No bids, awards or reserves yet; cleared by price (not at random); no bundles, swaps or pairs."""
    rec = AuctionRecord(1, "r1", 0.0, 8.0, ("a",))
    assert (rec.bids, rec.awards, rec.reserves, rec.random) == ({}, [], {}, False)
    assert (rec.bundles, rec.bundle_reserves, rec.swaps, rec.pairs) == ((), {}, False, False)


@pytest.mark.parametrize("hook", ["take_back", "holdings", "clear", "after_auction", "on_token", "skip", "start_token"])
def test_a_trader_that_leaves_a_market_rule_unsaid_fails_loudly(hook: str) -> None:
    """The base Trader has no market rules of its own: a subclass that does not give one raises, it never
    silently does nothing."""
    n_args = {"holdings": 0}.get(hook, 1)
    with pytest.raises(NotImplementedError):
        getattr(Trader, hook)(object(), *([None] * n_args))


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


def test_answers_to_single_sends_teach_the_timers_the_round_trip() -> None:
    """With round trips (0.1 s) below the ack timeout, answers to messages sent once are samples: every
    timer's smoothed round trip is the bus's, and its timeout stays at the floor."""
    s = MarketSession(mars(1, rocks=6, rovers=3), "otnorm", 1, seed=1)
    assert s.run().quiescent
    timers = [t for trader in s.traders.values() for t in trader.timers.values()]
    assert timers and all(t.srtt == pytest.approx(2 * s.config.latency) for t in timers)
    assert all(t.estimate == s.config.ack_timeout for t in timers)


class _Passes(MarketMonitor):
    """Every token pass (sender, quiet count) and every award's seller, in order."""

    def __init__(self) -> None:
        self.log: list[tuple[str, str, int]] = []

    def on_message(self, session, env) -> None:  # type: ignore[no-untyped-def]
        if isinstance(env.message, YourTurn):
            self.log.append(("token", env.sender, env.message.quiet))
        elif isinstance(env.message, Award) and env.copy == 0:
            self.log.append(("award", env.sender, 0))


@pytest.mark.parametrize("mode", ["otrand", "otfirst", "otnorm", "otafter"])
@pytest.mark.parametrize("seed", [0, 1])
def test_the_proving_quiet_round_starts_at_the_last_sale_not_at_its_buyer(mode: str, seed: int) -> None:
    """A sale blackens the seller's token, but the buyer's take does not blacken the buyer's: the last token
    passed with its quiet count reset is the last seller's."""
    mon = _Passes()
    cfg = MarketConfig(scheduler=SchedulerSpec("insertion"))
    assert MarketSession(mars(seed, rocks=10, rovers=3), mode, 1, seed, config=cfg, monitor=mon).run().quiescent
    last_seller = [who for kind, who, _ in mon.log if kind == "award"][-1]
    resets = [who for kind, who, quiet in mon.log if kind == "token" and quiet == 0]
    assert resets and resets[-1] == last_seller


class _Log(MarketMonitor):
    """Every message as (time, type, sender)."""

    def __init__(self) -> None:
        self.log: list[tuple[float, str, str]] = []

    def on_message(self, session, env) -> None:  # type: ignore[no-untyped-def]
        self.log.append((session.sim.now, type(env.message).__name__, env.sender))


@pytest.mark.parametrize("mode", ["otnorm", "otafter"])
def test_an_acknowledgement_reaching_a_parked_seller_wakes_the_market_at_once(mode: str) -> None:
    """A buyer goes down with an award in flight, so the market parks blocked; once back it acknowledges,
    and the seller starts the next epoch's token one bus latency later (not at its next retry)."""
    mon = _Log()
    s = MarketSession(mars(4, rocks=12, rovers=3), mode, 1, seed=4, monitor=mon)
    s.start()
    while not s.in_flight() and s.sim.step():
        pass
    award = s.in_flight()[0]
    s.kill(award.buyer)
    assert not s.run().quiescent
    seen = len(mon.log)
    s.revive(award.buyer)
    assert s.run().quiescent
    acked = next(t for t, kind, who in mon.log[seen:] if kind == AwardAck.__name__ and who == award.buyer)
    token = next(t for t, kind, who in mon.log[seen:] if kind == YourTurn.__name__ and t >= acked)
    assert token - acked <= 2 * s.config.latency


class _Sent(MarketMonitor):
    """Every first copy of a call for bids and of an award."""

    def __init__(self) -> None:
        self.calls: list[CallForBids] = []
        self.awards: list[Award] = []

    def on_message(self, session, env) -> None:  # type: ignore[no-untyped-def]
        if env.copy == 0 and isinstance(env.message, CallForBids):
            self.calls.append(env.message)
        elif env.copy == 0 and isinstance(env.message, Award):
            self.awards.append(env.message)


def test_only_rovers_invite_exchanges_and_only_auctions_number_their_awards() -> None:
    """With every contract on, rovers' calls invite swaps and pairs but the OpTrader's (it has no route to
    exchange) never do; an award an auction made names it, a swap's return award (no auction) names 0."""
    mon = _Sent()
    s = MarketSession(mars(0, rocks=20, rovers=4), "otnorm", 1, 0, config=MarketConfig(contracts="all"), monitor=mon)
    assert s.run().quiescent
    op_calls = [c for c in mon.calls if c.auctioneer == OPTRADER]
    rover_calls = [c for c in mon.calls if c.auctioneer != OPTRADER]
    assert op_calls and not any(c.swaps or c.pairs for c in op_calls)
    assert any(c.swaps for c in rover_calls) and any(c.pairs for c in rover_calls)
    returns = [a for a in mon.awards if a.answers]
    assert returns and all(a.auction == 0 for a in returns)
    opened = {(c.auctioneer, c.auction) for c in mon.calls}
    assert all((a.seller, a.auction) in opened for a in mon.awards if not a.answers)


class _RoverAuctions(MarketMonitor):
    """Keeps every closed auction of a rover (not the OpTrader) and the calls for bids delivered."""

    def __init__(self) -> None:
        self.records: list[object] = []
        self.calls: dict[tuple[str, int], CallForBids] = {}

    def on_message(self, session, env) -> None:  # type: ignore[no-untyped-def]
        if isinstance(env.message, CallForBids):
            self.calls[env.message.auctioneer, env.message.auction] = env.message

    def on_auction_close(self, session, record) -> None:  # type: ignore[no-untyped-def]
        if record.auctioneer != OPTRADER:
            self.records.append(record)


@pytest.mark.parametrize("mode", ["otnorm", "otrand"])
def test_in_a_rovers_auction_every_bidder_prices_every_task_it_can_do_below_the_reserve(mode: str) -> None:
    """A rover sells the single most profitable bid below its reserve, which its call announces: each bid in
    its auction prices, of the offered tasks the bidder can do, exactly those whose price is below the announced
    reserve (recomputed here from the rover's own schedule), and a rover with none declines."""
    mon = _RoverAuctions()
    s = MarketSession(mars(0, rocks=20, rovers=4), mode, 2, seed=0, monitor=mon)
    s.run()
    p = s.problem
    assert any(r.bids for r in mon.records) and any(r.declined for r in mon.records)  # type: ignore[attr-defined]
    for rec in mon.records:
        call = mon.calls[rec.auctioneer, rec.auction]  # type: ignore[attr-defined]
        reserve = dict(zip(call.tasks, call.reserves, strict=True))
        assert set(reserve) == set(rec.offered) and all(v > 0 for v in reserve.values())  # type: ignore[attr-defined]
        for bidder, bid in rec.bids.items():  # type: ignore[attr-defined]
            able = {t for t in rec.offered if p.capable[p.rover_index[bidder], p.task_index[t]]}  # type: ignore[attr-defined]
            assert {t for t, _ in bid.prices} <= able
            assert all(price < reserve[t] for t, price in bid.prices)
        assert not set(rec.bids) & rec.declined  # type: ignore[attr-defined]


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


def test_every_change_of_an_outbox_and_only_a_change_is_reported_as_the_traders_status() -> None:
    """An award added, deleted or popped, and a whole outbox put in place (a trader recovered from storage),
    each report the trader's status with the buyers still awaited; popping an award not there reports nothing."""
    s = MarketSession(mars(0, rocks=4, rovers=2), "otnorm", 1, config=MarketConfig())
    t = s.robots[0]
    seen: list[tuple[str, ...]] = []

    class Recorder:
        def on_status(self, trader: Trader, status: object) -> None:
            seen.append(status.awaiting)  # type: ignore[attr-defined]

    t.observer = Recorder()  # type: ignore[assignment]
    a, b = (Award(f"{t.name}#{i}", 1, t.name, buyer, "rock-01", 1.0) for i, buyer in ((8, "r2"), (9, OPTRADER)))
    t.outbox = {a.award: a}
    t.outbox[b.award] = b
    del t.outbox[a.award]
    t.outbox.pop("nobody's award", None)
    t.outbox.pop(b.award)
    assert seen == [("r2",), ("r2", OPTRADER), (OPTRADER,), ()]


def test_a_timer_armed_before_a_crash_never_fires_after_the_restart() -> None:
    """A crash kills a trader's timers for good: one armed before it does not fire once the trader is back,
    while a timer armed after the restart does."""
    s = MarketSession(mars(0, rocks=4, rovers=2), "otnorm", 1)
    s.start()
    r = s.robots[0]
    fired: list[str] = []
    r.after(5.0, lambda: fired.append("before"))
    s.kill(r.name)
    s.revive(r.name)
    r.after(5.0, lambda: fired.append("after"))
    s.sim.run_until(s.sim.now + 10.0)
    assert fired == ["after"]
