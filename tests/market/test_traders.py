"""Tests of when traders auction (marsmarket.market.traders)."""

from __future__ import annotations

from itertools import pairwise

from marsmarket.bus.base import Envelope
from marsmarket.market import MarketConfig, MarketSession
from marsmarket.market.messages import Award, Probe, Quiescent
from marsmarket.scenarios import mars
from marsmarket.verify.knowledge import told

ASYNC = MarketConfig(sync="async")


def test_time_before_the_market_opens_is_no_sign_of_a_lost_token() -> None:
    """A session started long after it was built runs one token: no two auctions overlap (in turns), from
    opening to clearing."""
    p = mars(1031, rocks=3, rovers=2)
    s = MarketSession(p, "otnorm", 1, initial={"r1": ["rock-02", "rock-03"], "r2": ["rock-01"]}, keep_records=True)
    s.sim.run_until(500.0)  # the harness lets time pass before the first step
    res = s.run()
    spans = sorted((r.opened_at, r.closed_at) for r in s.records)
    assert res.quiescent and len(spans) > 1
    assert all(b[0] >= a[1] for a, b in pairwise(spans)), spans
    assert s.announced is not None and s.announced.epoch == 0  # never regenerated


def _probe(s: MarketSession, recipient: str, **fields: object) -> Probe:
    return Probe(0, s.op.name, 5, s.op.name, recipient, **fields)  # type: ignore[arg-type]


def _deliver(s: MarketSession, recipient: str, message: object) -> None:
    s.traders[recipient].receive(Envelope(0, s.op.name, recipient, message, s.sim.now, s.sim.now))


def test_a_rover_told_by_the_probe_that_the_market_moved_auctions_its_tasks_again() -> None:
    """Asynchronous: the probe reports one ownership change elsewhere (the market's first); a rover holding
    tasks that had no wish to auction re-offers them (by its own timers, hearing nothing else)."""
    s = MarketSession(mars(0, rocks=6, rovers=3), "otnorm", 1, config=ASYNC, initial={"r1": ["rock-01", "rock-02"]})
    r = s.robots[0]
    s.bus.set_radio(r.name, False)
    r.wants = False
    _deliver(s, r.name, _probe(s, r.name, changes=1))
    s.sim.run_until(s.config.auction_seconds)
    assert r.auction is not None and sorted(r.auction.offered) == ["rock-01", "rock-02"]


def test_a_holder_that_took_an_award_since_the_probe_last_left_passes_it_on_as_not_quiet() -> None:
    """Asynchronous NRTA (rovers never auction): a rover passive since the probe's last visit passes it one
    quieter; one that bought a task since then passes it with the quiet count reset (and its change
    counted), so that no quiescence is declared over a change the round did not see."""
    s = MarketSession(mars(0, rocks=6, rovers=3), "nrta", 1, config=ASYNC)
    r = s.robots[0]
    sent: list[object] = []
    r.send = lambda to, msg: sent.append(msg)  # type: ignore[method-assign]
    _deliver(s, r.name, _probe(s, r.name, quiet=2))
    assert [(m.quiet, m.changes) for m in sent if isinstance(m, Probe)] == [(3, 0)]  # it changed nothing
    r.on_award(told(s.problem, Award("<optrader>#1", 1, s.op.name, r.name, "rock-01", 1e6)))
    s.sim.run_until(s.sim.now + 1e-3)
    sent.clear()
    _deliver(s, r.name, Probe(0, s.op.name, 9, s.op.name, r.name, quiet=2))
    assert "rock-01" in r.holdings() and [(m.quiet, m.changes) for m in sent if isinstance(m, Probe)] == [(0, 1)]


def test_a_probe_back_with_only_the_holders_own_changes_is_no_news_to_it() -> None:
    """Asynchronous: a rover bought a task, passed the probe (counting that change) and auctioned; when the
    probe comes back having seen no change elsewhere, the rover does not auction again."""
    s = MarketSession(mars(0, rocks=6, rovers=3), "otnorm", 1, config=ASYNC, initial={"r1": ["rock-02"]})
    r = s.robots[0]
    s.bus.set_radio(r.name, False)
    r.on_award(told(s.problem, Award("<optrader>#1", 1, s.op.name, r.name, "rock-01", 1e6)))
    _deliver(s, r.name, _probe(s, r.name))
    s.sim.run_until(3 * s.config.auction_seconds)
    assert r.auctions == 1 and r.auction is None and not r.wants
    _deliver(s, r.name, Probe(0, s.op.name, 9, s.op.name, r.name, changes=1))
    s.sim.run_until(6 * s.config.auction_seconds)
    assert r.auctions == 1 and r.auction is None


def test_rounds_count_the_tokens_visits_to_the_head_also_while_a_rover_is_skipped() -> None:
    """Round robin with one rover down (skipped on every pass): ``rounds`` still counts the token's
    arrivals at the ring's first trader (the OpTrader), not the skips."""
    from marsmarket.market import MarketMonitor
    from marsmarket.market.messages import YourTurn

    class Heads(MarketMonitor):
        def __init__(self) -> None:
            self.keys: set[tuple[int, str, int]] = set()

        def on_message(self, session: MarketSession, env: Envelope) -> None:  # type: ignore[override]
            m = env.message
            if isinstance(m, YourTurn) and m.recipient == session.op.name:
                self.keys.add((m.epoch, m.origin, m.seq))

    mon = Heads()
    s = MarketSession(mars(1, rocks=6, rovers=3), "otnorm", 1, seed=1, monitor=mon)
    s.kill("r2")
    s.start()
    s.sim.run_until(1000.0)
    assert len(mon.keys) > 3 and s.rounds == len(mon.keys)


def test_traders_restarted_before_the_token_is_lost_still_regenerate_it() -> None:
    """Round robin: every trader but the token's holder crashes and restarts; then the holder crashes for
    good. The restarted traders' watchdogs regenerate the token in a new epoch and the market ends (blocked:
    the lost holder keeps its tasks)."""
    s = MarketSession(mars(4, rocks=12, rovers=3), "otnorm", 1, seed=4)
    holder = None
    while holder is None and s.step():
        holder = next((r for r in s.robots if r.holding is not None and r.holdings()), None)
    assert holder is not None
    others = [n for n in s.traders if n != holder.name]
    for name in others:
        s.kill(name)
    for name in others:
        s.revive(name)
    s.kill(holder.name)
    res = s.run()
    assert s.done and s.announced is not None and s.announced.epoch >= 1 and s.announced.blocked
    assert not res.quiescent


# ------------------------------------------------ issue 25: every branch of the protocol reached


def test_a_rover_restarted_in_async_mode_auctions_at_once_without_the_probe() -> None:
    """Asynchronous: a rover that crashed with tasks to sell and comes back takes up its business by itself
    (on_restart's async step): its auction opens before any probe reaches it."""
    s = MarketSession(mars(0, rocks=6, rovers=3), "otnorm", 1, config=ASYNC, initial={"r1": ["rock-01", "rock-02"]})
    r = s.robots[0]
    s.bus.set_radio(r.name, False)  # no probe can reach it: only its own timers act
    r.wants = True
    s.kill(r.name)
    s.revive(r.name)
    s.sim.run_until(s.config.auction_seconds)
    assert r.holding is None and r.auction is not None and sorted(r.auction.offered) == ["rock-01", "rock-02"]


def test_a_probe_holder_with_tasks_to_sell_is_not_passive_and_never_declares() -> None:
    """Asynchronous: a probe that went round quietly reaches a clean rover that wants to sell: the rover is
    not passive (it has something to sell), so it passes the probe on as not quiet and auctions instead."""
    s = MarketSession(mars(0, rocks=6, rovers=3), "otnorm", 1, config=ASYNC, initial={"r1": ["rock-01", "rock-02"]})
    r = s.robots[0]
    sent: list[object] = []
    r.send = lambda to, msg: sent.append(msg)  # type: ignore[method-assign]
    r.wants = True
    assert r.clean and not r.passive()
    _deliver(s, r.name, _probe(s, r.name, quiet=len(r.team.members)))
    s.sim.run_until(s.config.auction_seconds)
    assert r.parked is None and not any(isinstance(m, Quiescent) for m in sent)
    assert {m.quiet for m in sent if isinstance(m, Probe)} == {0} and r.auction is not None


def test_an_open_auction_is_never_joined_by_a_second_one_of_the_same_rover() -> None:
    """Asynchronous: while a rover's auction is open, another async step (a change, a timer) opens none."""
    s = MarketSession(mars(0, rocks=6, rovers=3), "otnorm", 1, config=ASYNC, initial={"r1": ["rock-01", "rock-02"]})
    r = s.robots[0]
    s.bus.set_radio(r.name, False)
    r.wants = True
    _deliver(s, r.name, _probe(s, r.name))
    s.sim.run_until(0.5 * s.config.auction_seconds + 1e-6)  # it opens after a random wait of at most that
    first = r.auction
    assert first is not None
    r.wants = True
    r.async_step()
    s.sim.run_until(first.closes_at - 1e-6)
    assert r.auction is first


def test_a_skipped_probe_counts_the_skipped_turn_as_one_quiet_turn() -> None:
    """Asynchronous: the probe skipping a silent member goes to the next one a single quiet turn later (a
    turn counted twice would let quiescence be declared before every member was seen) and stalled."""
    s = MarketSession(mars(0, rocks=6, rovers=3), "otnorm", 1, config=ASYNC)
    r = s.robots[0]
    tok = _probe(s, "r2", quiet=1)
    nxt = r.skip(tok)
    assert isinstance(nxt, Probe) and (nxt.recipient, nxt.quiet, nxt.stalled) == ("r3", 2, True)
    assert nxt.seq > tok.seq


def test_a_rover_restarted_outside_the_round_robin_ring_never_regenerates_the_token() -> None:
    """Round-robin NRTA (the ring is the OpTrader alone): a rover restarted mid-market arms no watchdog, as
    at the market's start, so however long it hears nothing it never starts a token of its own."""
    s = MarketSession(mars(0, rocks=6, rovers=3), "nrta", 1)
    r = s.robots[0]
    s.start()
    s.kill(r.name)
    s.revive(r.name)
    s.bus.set_radio(r.name, False)  # no token or announcement reaches it: only its own timers act
    s.sim.run_until(s.sim.now + 3 * r.regenerate_after())
    assert r.seen is None and r.last_token is None and r.holding is None


def test_a_rover_outside_the_round_robin_ring_arms_no_watchdog_at_the_market_s_start() -> None:
    """Round-robin NRTA (the ring is the OpTrader alone): a rover that hears nothing from the market's start on
    never starts a token of its own; in the asynchronous market, where every trader watches, it does."""
    for sync, regenerates in (("round-robin", False), ("async", True)):
        s = MarketSession(mars(0, rocks=6, rovers=3), "nrta", 1, config=MarketConfig(sync=sync))
        r = s.robots[0]
        s.bus.set_radio(r.name, False)  # no token or announcement reaches it: only its own timers act
        s.start()
        s.sim.run_until(s.sim.now + 3 * r.regenerate_after())
        assert (r.last_token is not None) == regenerates, sync
