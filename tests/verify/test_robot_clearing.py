"""The RoboTrader clearing checks (marsmarket.verify.robot_clearing): what a sale must be, and what is counted."""

from __future__ import annotations

from collections.abc import Mapping

import pytest
from plants import announce_no_reserves

import marsmarket.market.contracts as contracts
from marsmarket.market import MarketConfig, MarketSession
from marsmarket.market.messages import Bid
from marsmarket.problem import Problem, Rover, Task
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


NEAR = Problem(
    (Rover("a", 0, 0), Rover("b", 9, 0)), (Task("t", 0.25, 0), Task("v", 0.5, 0.1), Task("u", 9.5, 0)), name="near"
)


def _reserve_kinds(reserve_over_saving: float | None, bundle: bool = False) -> list[str]:
    """After an honest run on NEAR, the reserve violations of a made-up sale by a to b at half its splice saving
    of its first task (``bundle``: of all its tasks as one bundle), the auction recording the saving plus
    ``reserve_over_saving`` as the reserve (None: no reserve)."""
    from marsmarket.market.messages import Award
    from marsmarket.market.protocol import AuctionRecord

    mon = MarketInvariants()
    s = MarketSession(NEAR, "otnorm", 1, config=MarketConfig(scheduler=SchedulerSpec("insertion")), monitor=mon)
    s.run()
    assert mon.violations == []
    seller = next(r for r in s.robots if r.name == "a")
    k, route = NEAR.rover_index["a"], list(seller.scheduler.route)
    sold = route if bundle else route[:1]
    tasks = tuple(NEAR.tasks[j].id for j in sold)
    assert len(tasks) == (2 if bundle else 1)
    saving = NEAR.route_cost(k, route) - NEAR.route_cost(k, [j for j in route if j not in sold])
    assert 0 < saving < 1.0
    price = saving / 2
    bids = {"b": Bid(99, "b", ((tasks[0], price),))}
    rec = AuctionRecord(99, "a", s.sim.now, s.sim.now + 8.0, tasks, bids=bids, bundles=(tasks,) if bundle else ())
    if reserve_over_saving is not None:
        (rec.bundle_reserves if bundle else rec.reserves)[tasks if bundle else tasks[0]] = saving + reserve_over_saving
    rec.awards.append(Award("a#99", 99, "a", "b", tasks[0], price, bundle=tasks[1:]))
    mon.on_auction_close(s, rec)
    return [v.message for v in mon.violations if v.kind == "reserve"]


@pytest.mark.parametrize("bundle", [False, True])
def test_a_recorded_reserve_off_the_splice_saving_by_over_a_nanosecond_is_reported_under_one_second(
    bundle: bool,
) -> None:
    """Under 1 s the recorded reserve of a task or a bundle may differ from its splice saving by 1e-9 s of
    rounding, no more: 0.5e-9 s off is no reserve violation, 1.5e-9 s off is one."""
    assert _reserve_kinds(0.5e-9, bundle) == []
    found = _reserve_kinds(1.5e-9, bundle)
    assert len(found) == 1 and "recorded reserve" in found[0]


@pytest.mark.parametrize("bundle", [False, True])
def test_a_sale_with_no_recorded_reserve_is_reported_as_not_under_its_reserve(bundle: bool) -> None:
    """A rover's sale of a task or bundle its auction recorded no reserve for is reported twice: the reserve is
    not the splice saving, and no price is under a reserve that is missing."""
    found = _reserve_kinds(None, bundle)
    assert len(found) == 2 and "recorded reserve -inf" in found[0] and ">= its reserve" in found[1]
