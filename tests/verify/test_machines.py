"""The stateful protocol test: turns, deliveries, clock, kills, revivals and fault switches."""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import settings
from plants import announce_no_reserves

import marsmarket.market.contracts as contracts
from marsmarket.bus.sim import Faults
from marsmarket.market import MarketConfig, Mode
from marsmarket.market.protocol import Trader
from marsmarket.market.result import MarketResult
from marsmarket.market.robotrader import RoboTrader
from marsmarket.plan import Plan
from marsmarket.scenarios import mars
from marsmarket.scheduling.scheduler import SchedulerSpec
from marsmarket.verify import InvariantViolation
from marsmarket.verify.machines import STATS, MarketMachine

TestMarketProtocol = MarketMachine.TestCase
TestMarketProtocol.settings = settings(settings.default, stateful_step_count=40)
TestMarketProtocol.__doc__ = "Ownership, ledger and clearing invariants hold after every step; the final plan is valid."


def _machine(mode: str = "otrand", sync: str = "round-robin") -> MarketMachine:
    """The machine started as its ``start`` rule would be, on a fixed problem with a slow bus."""
    m = MarketMachine()
    config = MarketConfig(epsilon=0.01, scheduler=SchedulerSpec("insertion"), sync=sync)
    m.start(
        problem=mars(0, rocks=6, rovers=3), mode=Mode(mode), mapa=1, seed=0, bus=Faults(delay=3.0, seed=1),
        config=config,
    )  # fmt: skip
    return m


def _until_a_rover_sells(m: MarketMachine) -> RoboTrader:
    """Take turns until a rover has an award not yet acknowledged; that seller."""
    s = m.session
    assert s is not None
    for _ in range(40):
        m.turn(k=1)
        sellers = [r for r in s.robots if r.alive and r.outbox]
        if sellers:
            return sellers[0]
    raise AssertionError("no rover sold anything in 40 turns")


def test_a_scripted_crash_of_the_token_holder_runs_every_rule_and_counts_what_it_did() -> None:
    """Driven by hand through each rule, the machine crashes the rover holding the token (the others regenerate
    it in a new epoch), revives it, ends valid and quiescent, and its statistics count the rules run, the run,
    its turns, kills, trades, auctions and messages."""
    before = STATS.copy()
    m = _machine()
    s = m.session
    assert s is not None
    holder = _until_a_rover_sells(m)  # in turns, the seller holds the token while its award is out
    turns = STATS["steps"] - before["steps"]
    assert holder.holding is not None
    m.crash_token_holder()
    assert [r.name for r in s.robots if not r.alive] == [holder.name]
    m.crash_seller()  # the only seller is down already: nobody else is crashed
    assert [r.name for r in s.robots if not r.alive] == [holder.name]
    m.deliver_one()
    for dt in (30.0, 100.0, 300.0):
        m.run_clock(dt=dt)
    for _ in range(5):
        m.turn(k=2)
    m.switch_faults(bus=Faults(duplicate=0.5, seed=2))
    m.kill(k=0)
    m.revive(k=0)
    m.revive(k=s.robots.index(holder))
    m.model_agrees()
    m.no_violation()
    m.teardown()
    got = STATS - before
    assert got["steps"] == turns + 15 and 0 < got["turns"] <= turns + 10
    assert (got["runs"], got["finished"], got["token_holders_killed"], got["kills"]) == (1, 1, 1, 1)
    assert got["sellers_killed"] == 0 and got["runs_with_trades"] == 1 and got["runs_with_a_new_epoch"] == 1
    assert (got["auctions"], got["messages"]) == (s.auctions, m.model.stats["messages"]) and s.auctions > 0


def test_the_machine_catches_a_seller_that_forgets_its_award_across_a_crash(monkeypatch: pytest.MonkeyPatch) -> None:
    """Planted defect (the issue's example): a revived seller does not resend its unacknowledged award. The
    machine's end check fails on it; without the defect the same script passes."""
    orig = Trader.restart

    def forgetful(self: Trader) -> None:
        kept = dict(self.outbox)
        self.outbox.clear()
        orig(self)
        self.outbox.update(kept)

    for planted in (False, True):
        if planted:
            monkeypatch.setattr(Trader, "restart", forgetful)
        m = _machine()
        s = m.session
        assert s is not None
        seller = _until_a_rover_sells(m)
        before = STATS["sellers_killed"]
        m.crash_seller()
        assert not seller.alive and STATS["sellers_killed"] == before + 1
        m.run_clock(dt=30.0)  # the award arrives, its acknowledgement finds the seller down
        m.revive(k=s.robots.index(seller))
        if planted:
            with pytest.raises(AssertionError, match=r"quiescent|unacknowledged"):
                m.teardown()
        else:
            m.teardown()


def test_the_machines_monitor_stops_at_the_step_that_breaks_a_rule(monkeypatch: pytest.MonkeyPatch) -> None:
    """Planted defect: rovers sell at any price. The machine's model is strict: the turn that makes such a
    sale raises, so hypothesis reports the very step."""
    orig = contracts.clear_robotrader

    def no_reserve(bids: object, reserves: dict[str, float], *rest: object) -> object:
        return orig(bids, {t: math.inf for t in reserves}, *rest)  # type: ignore[arg-type]

    monkeypatch.setattr(contracts, "clear_robotrader", no_reserve)
    announce_no_reserves(monkeypatch)
    m = _machine()
    with pytest.raises(InvariantViolation, match="reserve"):
        for _ in range(40):
            m.turn(k=1)


def test_the_model_follows_a_refused_award_back_to_its_seller() -> None:
    """A buyer that refuses an award (it believes the seller dead) sends the task back: the reference model
    follows it and agrees with the traders after every step, and the run still ends valid."""
    m = _machine()
    s = m.session
    assert s is not None
    seller = _until_a_rover_sells(m)
    (award,) = seller.outbox.values()
    buyer = s.traders[award.buyer]
    buyer.dead.add(seller.name)
    for _ in range(20):
        m.deliver_one()
        m.model_agrees()
    assert s.rejected >= 1 and award.task in seller.holdings()
    buyer.dead.discard(seller.name)
    m.teardown()


def test_the_end_check_refuses_an_invalid_final_plan(monkeypatch: pytest.MonkeyPatch) -> None:
    """Planted defect: the session reports a plan missing a task. The machine's end check catches it."""
    m = _machine()
    s = m.session
    assert s is not None
    orig = s.result

    def lossy(*a: object) -> MarketResult:
        res = orig(*a)  # type: ignore[arg-type]
        routes = {r: seq[1:] if seq else seq for r, seq in res.plan.routes.items()}
        return dataclasses.replace(res, plan=Plan(routes))

    monkeypatch.setattr(s, "result", lossy)
    with pytest.raises(AssertionError, match="missing_task"):
        m.teardown()


def test_switching_to_a_fault_free_bus_leaves_the_run_undisturbed_and_to_a_faulty_one_disturbs_it() -> None:
    """The fault-switch rule marks the run disturbed (fault-free bounds off) only when the new bus has faults."""
    m = MarketMachine()
    config = MarketConfig(epsilon=0.01, scheduler=SchedulerSpec("insertion"))
    m.start(problem=mars(0, rocks=4, rovers=2), mode=Mode("otnorm"), mapa=1, seed=0, bus=Faults(), config=config)
    m.turn(k=1)
    m.switch_faults(bus=Faults())
    assert not m.model.disturbed
    m.switch_faults(bus=Faults(loss=0.5, seed=1))
    assert m.model.disturbed


def test_an_undisturbed_run_ending_in_its_first_epoch_counts_no_new_epoch() -> None:
    """A run left alone ends quiescent in epoch 0: its statistics count one finished run and no run with a
    new epoch (the token never regenerated, the market never woke)."""
    before = STATS.copy()
    m = _machine()
    s = m.session
    assert s is not None
    m.teardown()
    got = STATS - before
    assert s.announced is not None and s.announced.epoch == 0
    assert (got["finished"], got["runs_with_a_new_epoch"]) == (1, 0)


def _fault_free() -> MarketMachine:
    m = MarketMachine()
    config = MarketConfig(epsilon=0.01, scheduler=SchedulerSpec("insertion"))
    m.start(problem=mars(0, rocks=6, rovers=3), mode=Mode("otrand"), mapa=1, seed=0, bus=Faults(), config=config)
    return m


@pytest.mark.parametrize("crash", ["kill", "crash_token_holder", "crash_seller"])
def test_each_crash_rule_disturbs_the_run_as_it_crashes(crash: str) -> None:
    """Crashing a rover, the one holding the token or one with an award out marks the run disturbed at once
    (the monitor's fault-free bounds are off), before any later message could show the monitor a trader down."""
    m = _fault_free()
    s = m.session
    assert s is not None
    assert _until_a_rover_sells(m).holding is not None  # in turns, the seller holds the token
    assert not m.model.disturbed
    m.kill(k=0) if crash == "kill" else getattr(m, crash)()
    assert any(not r.alive for r in s.robots) and m.model.disturbed


def test_the_healed_end_runs_finish_turns_turns(monkeypatch: pytest.MonkeyPatch) -> None:
    """The end check runs up to FINISH_TURNS steps: a run that needs exactly that many ends quiescent under it."""
    import marsmarket.verify.machines as machines

    twin = _fault_free().session
    assert twin is not None
    needed = 1  # the step that ends the run returns False
    while twin.step():
        needed += 1
    assert needed > 2
    monkeypatch.setattr(machines, "FINISH_TURNS", needed)
    _fault_free().teardown()


def test_the_end_check_runs_the_market_on_a_healed_bus() -> None:
    """The end check heals the bus before it runs the market out: a run begun on a lossy bus loses no message
    after that point, and ends quiescent."""
    m = MarketMachine()
    config = MarketConfig(epsilon=0.01, scheduler=SchedulerSpec("insertion"))
    m.start(problem=mars(0, rocks=6, rovers=3), mode=Mode("otnorm"), mapa=1, seed=0, bus=Faults(loss=0.6, seed=3),
            config=config)  # fmt: skip
    m.turn(k=2)

    def lost() -> int:
        return sum(n for key, n in m.model.stats.items() if key.startswith("dropped_"))

    before = lost()
    assert before > 0
    m.teardown()
    assert lost() == before
