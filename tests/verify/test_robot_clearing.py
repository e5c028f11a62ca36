"""The RoboTrader clearing checks (marsmarket.verify.robot_clearing): what a sale must be, and what is counted."""

from __future__ import annotations

from collections.abc import Mapping

import pytest
from plants import announce_no_reserves

import marsmarket.market.contracts as contracts
from marsmarket.market import MarketConfig, MarketSession
from marsmarket.market.messages import Bid
from marsmarket.scenarios import mars
from marsmarket.scheduling.scheduler import SchedulerSpec
from marsmarket.verify import MarketInvariants


def _below_any_reserve(
    bids: Mapping[str, Bid], reserves: Mapping[str, float], index: Mapping[str, int], bundles: object = None
) -> object:
    """A planted RoboTrader clearing: the cheapest bid for any offered task, whatever the reserve."""
    offers = [(p, b, t) for b, bid in bids.items() for t, p in bid.prices if t in reserves]
    if not offers:
        return None
    p, b, t = min(offers)
    return b, (t,), p


def test_planted_skipped_reserve_check_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """A RoboTrader selling at or above its reserve is caught."""
    monkeypatch.setattr(contracts, "clear_robotrader", _below_any_reserve)
    announce_no_reserves(monkeypatch)
    mon = MarketInvariants()
    cfg = MarketConfig(scheduler=SchedulerSpec("insertion"), max_rounds=200)  # such sales never end by themselves
    MarketSession(mars(0, rocks=8, rovers=3), "otnorm", 1, config=cfg, monitor=mon).run()
    assert "reserve" in {v.kind for v in mon.violations}


@pytest.mark.parametrize(("pricing", "kind"), [("insertion", "epsilon"), ("whistling", "trade_gain")])
def test_a_sale_that_does_not_pay_is_caught_by_its_estimate_and_its_real_travel(
    monkeypatch: pytest.MonkeyPatch, pricing: str, kind: str
) -> None:
    """Rovers selling to the cheapest bid whatever their reserve: with insertion prices a sale that lowers
    the estimated cost by no more than epsilon is caught as such; with WHISTLING prices (reserves not
    recomputed by the monitor) the real travel of each trade is still checked and the losing ones caught."""
    monkeypatch.setattr(contracts, "clear_robotrader", _below_any_reserve)
    announce_no_reserves(monkeypatch)
    mon = MarketInvariants()
    cfg = MarketConfig(pricing=pricing, max_rounds=3)
    MarketSession(mars(0, rocks=8, rovers=3), "otnorm", 1, config=cfg, monitor=mon).run()
    assert kind in {v.kind for v in mon.violations}


def test_the_monitor_counts_each_swap_sale_once() -> None:
    """On a market that makes swaps, the monitor's swap_trades is the number of swap awards sold."""
    p = mars(1, rocks=20, rovers=4)
    mon = MarketInvariants(strict=True)
    s = MarketSession(p, "otnorm", 3, 1, config=MarketConfig(contracts="swap"), monitor=mon, keep_records=True)
    assert s.run().quiescent
    swaps = sum(1 for r in s.records for a in r.awards if a.exchange and r.auctioneer != s.op.name)
    assert swaps > 0 and mon.stats["swap_trades"] == swaps


def test_a_rover_selling_a_task_it_does_not_hold_is_caught() -> None:
    """A rover's auction record whose award sells a task the rover does not hold is an award violation."""
    from marsmarket.market.messages import Award
    from marsmarket.market.protocol import AuctionRecord

    mon = MarketInvariants()
    s = MarketSession(mars(0, rocks=8, rovers=3), "otnorm", 1, monitor=mon)
    s.run()
    r1 = s.robots[0]
    task = next(t for t in s.problem.task_index if t not in r1.holdings())
    rec = AuctionRecord(99, r1.name, s.sim.now, s.sim.now + 8.0, (task,), bids={"r2": Bid(99, "r2", ((task, 1.0),))})
    rec.awards.append(Award(f"{r1.name}#99", 99, r1.name, "r2", task, 1.0))
    assert not mon.violations
    mon.on_auction_close(s, rec)
    assert [v.kind for v in mon.violations] == ["award"]
