"""Tests of verify.MarketInvariants: silent on correct runs, loud on planted protocol bugs."""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from plants import announce_no_reserves

import marsmarket.market.contracts as contracts
import marsmarket.market.optrader as optrader
import marsmarket.market.robotrader as robotrader
import marsmarket.verify.invariants as invariants
from marsmarket.bus.sim import Faults
from marsmarket.market import MarketConfig, MarketSession, Mode, clear_optrader
from marsmarket.market.clearing import clear_random
from marsmarket.market.messages import Bid
from marsmarket.market.protocol import AuctionRecord
from marsmarket.market.result import MarketResult
from marsmarket.market.turns import OPTRADER
from marsmarket.plan import Plan
from marsmarket.problem import Problem, Task
from marsmarket.scenarios import mars
from marsmarket.scheduling.scheduler import SchedulerSpec
from marsmarket.scheduling.whistling import WhistlingParams
from marsmarket.scheduling.whistling_scheduler import WhistlingScheduler
from marsmarket.verify import InvariantViolation, MarketInvariants, brute_force, check_plan, quiescence_bound
from marsmarket.verify.strategies import faults, problems

FAST = MarketConfig(scheduler=SchedulerSpec("insertion"), max_rounds=200)


def _run(p: Problem, mode: str, mapa: int = 2, seed: int = 0, **kw: object) -> tuple[MarketInvariants, object]:
    mon = MarketInvariants(strict=True)  # strict: a broken market stops at its first violation
    res = MarketSession(p, mode, mapa, seed, monitor=mon, **kw).run()  # type: ignore[arg-type]
    return mon, res


@pytest.mark.parametrize("mode", [m.value for m in Mode])
@pytest.mark.parametrize("faulty", [False, True])
def test_no_violation_in_any_mode(mode: str, faulty: bool) -> None:
    """Every mode, with and without heavy faults, runs with zero invariant violations."""
    for seed in range(2):
        f = Faults(loss=0.3, duplicate=0.3, delay=3.0, reorder=True, seed=seed) if faulty else None
        mon, res = _run(mars(seed, rocks=12, rovers=3), mode, 2, seed, faults=f, config=MarketConfig(max_rounds=500))
        assert mon.violations == [] and mon.checks > 10 and res.quiescent  # type: ignore[attr-defined]


@given(problems(max_tasks=7), st.sampled_from(list(Mode)), st.integers(1, 6), faults(), st.integers(0, 99))
def test_market_never_beats_brute_force_and_plan_is_valid(
    p: Problem, mode: Mode, mapa: int, bus: Faults, seed: int
) -> None:
    """On tiny problems under faults the market plan is valid and never below the optimum."""
    mon, res = _run(p, mode, mapa, seed, faults=bus, config=FAST)
    assert mon.violations == []
    assert res.quiescent  # type: ignore[attr-defined]
    assert [v for v in check_plan(p, res.plan) if v.kind != "unassignable"] == []  # type: ignore[attr-defined]
    best, _ = brute_force(p)
    assert res.cost() >= best - 1e-6 * max(1.0, best)  # type: ignore[attr-defined]


@given(problems(max_tasks=7, max_rovers=6, instruments=False), st.integers(1, 6), st.integers(0, 99), st.booleans())
def test_nrta_auction_count_is_ceil_tasks_over_mapa(p: Problem, mapa: int, seed: int, rand: bool) -> None:
    """NRTA (and its random baseline) holds exactly ceil(n / MAPA) auctions when MAPA <= rovers."""
    mapa = min(mapa, p.n_rovers)
    mon, res = _run(p, "nrta-otrand" if rand else "nrta", mapa, seed)
    assert mon.violations == []
    assert res.auctions == math.ceil(p.n_tasks / mapa)  # type: ignore[attr-defined]


@settings(max_examples=20)
@given(problems(max_tasks=7), st.sampled_from(list(Mode)), st.integers(1, 6), st.sampled_from([0.01, 1.0]))
def test_fault_free_runs_stay_within_the_quiescence_bound(p: Problem, mode: Mode, mapa: int, eps: float) -> None:
    """Fault-free runs quiesce within the derived bound on awards and turns."""
    cfg = MarketConfig(epsilon=eps, scheduler=SchedulerSpec("insertion"))
    mon, res = _run(p, mode.value, mapa, 0, config=cfg)
    b = quiescence_bound(p, mode, eps)
    assert mon.violations == [] and not mon.disturbed
    assert res.awards <= b.awards and res.turns <= b.turns  # type: ignore[attr-defined]


# ------------------------------------------------------------ planted bugs
def _two_per_bidder(bids: Mapping[str, Bid], offered: Sequence[str], mapa: int, index: Mapping[str, int]) -> list:  # type: ignore[type-arg]
    first = clear_optrader(bids, offered, 1, index)
    if not first:
        return first
    buyer = first[0][0]
    more = [(buyer, t, p) for t, p in bids[buyer].prices if t != first[0][1]][:1]
    return first + more


def test_planted_second_award_to_one_bidder_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """An OpTrader that awards two tasks to one bidder violates one-per-bidder."""
    monkeypatch.setattr(optrader, "clear_optrader", _two_per_bidder)
    with pytest.raises(InvariantViolation, match=r"one_per_bidder|mapa"):
        MarketSession(mars(0, rocks=8, rovers=3), "nrta", 3, monitor=MarketInvariants(strict=True)).run()


def test_planted_free_epsilon_is_caught() -> None:
    """Bidders that forget to add epsilon to their cost are caught at their first bid."""
    s = MarketSession(mars(0, rocks=8, rovers=3), "otnorm", 1, config=MarketConfig(epsilon=0.5))
    s.monitor = mon = MarketInvariants()
    for r in s.robots:
        r.epsilon = 0.0
    s.run()
    assert "bid_price" in {v.kind for v in mon.violations}


def test_planted_dropped_ack_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """A buyer that never acknowledges an award is caught before the next auction closes."""
    orig = robotrader.RoboTrader.on_award

    def no_ack(self: robotrader.RoboTrader, award: robotrader.Award) -> None:
        send, self.bus.send = self.bus.send, lambda *a: None  # type: ignore[method-assign]
        try:
            orig(self, award)
        finally:
            self.bus.send = send  # type: ignore[method-assign]

    monkeypatch.setattr(robotrader.RoboTrader, "on_award", no_ack)
    with pytest.raises(InvariantViolation, match="ack"):
        MarketSession(mars(0, rocks=6, rovers=2), "nrta", 1, config=FAST, monitor=MarketInvariants(strict=True)).run()


def test_strict_violation_is_one_line() -> None:
    """A strict monitor raises InvariantViolation whose message is one line with its kind."""
    s = MarketSession(mars(0, rocks=6, rovers=2), "otnorm", 1, config=MarketConfig(epsilon=0.5))
    s.monitor = MarketInvariants(strict=True)
    for r in s.robots:
        r.epsilon = 0.0
    with pytest.raises(InvariantViolation) as info:
        s.run()
    assert "\n" not in str(info.value) and str(info.value).startswith("bid_price: ")


@settings(max_examples=20)
@given(problems(max_tasks=7), st.sampled_from(list(Mode)), st.integers(1, 6), st.data())
def test_replanned_sessions_keep_the_invariants_and_the_bound(p: Problem, mode: Mode, mapa: int, data) -> None:  # type: ignore[no-untyped-def]
    """A session started from rovers' holdings (a re-plan) runs clean, within the bound of what it starts from."""
    initial: dict[str, list[str]] = {}
    for j, t in enumerate(p.tasks):
        able = [r.id for k, r in enumerate(p.rovers) if p.capable[k, j]]
        owner = data.draw(st.sampled_from([None, *able]))
        if owner is not None:
            initial.setdefault(owner, []).append(t.id)
    cfg = MarketConfig(epsilon=0.01, scheduler=SchedulerSpec("insertion"))
    start = MarketSession(p, mode, mapa, 0, config=cfg, initial=initial).plan()  # the routes it starts from
    travel0 = sum(p.route_travel(p.rover_index[r], [p.task_index[t] for t in seq]) for r, seq in start.routes.items())
    op_tasks = [t.id for t in p.tasks if t.id not in {t for ts in initial.values() for t in ts}]
    mon, res = _run(p, mode.value, mapa, 0, config=cfg, initial=initial)
    assert mon.violations == [] and not mon.disturbed and res.quiescent  # type: ignore[attr-defined]
    assert mon.bound == quiescence_bound(p, mode, 0.01, op_tasks, travel0)
    assert res.op_awards <= len(op_tasks) and res.awards <= mon.bound.awards  # type: ignore[attr-defined]


def _over_mapa(bids: Mapping[str, Bid], offered: Sequence[str], mapa: int, index: Mapping[str, int]) -> list:  # type: ignore[type-arg]
    return clear_optrader(bids, offered, mapa + 1, index)


def _marked_up(bids: Mapping[str, Bid], offered: Sequence[str], mapa: int, index: Mapping[str, int]) -> list:  # type: ignore[type-arg]
    return [(b, t, p + 1.0) for b, t, p in clear_optrader(bids, offered, mapa, index)]


def _charged_random(*args: object) -> list:  # type: ignore[type-arg]
    return [(b, t, 1.0) for b, t, _ in clear_random(*args)]  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("target", "planted", "kind", "mode"),
    [
        ("clear_optrader", _over_mapa, "mapa", "nrta"),
        ("clear_optrader", _marked_up, "award_price", "nrta"),
        ("clear_random", _charged_random, "award", "otrand"),
    ],
)
def test_planted_optrader_clearing_bugs_are_caught(monkeypatch, target, planted, kind, mode) -> None:  # type: ignore[no-untyped-def]
    """An OpTrader awarding more than MAPA tasks, at a price nobody bid, or charging for a random award, is
    caught by kind."""
    monkeypatch.setattr(optrader, target, planted)
    mon = MarketInvariants()
    MarketSession(mars(0, rocks=8, rovers=3), mode, 2, config=FAST, monitor=mon).run()
    assert kind in {v.kind for v in mon.violations}


def test_planted_trade_at_no_quoted_price_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """A RoboTrader selling at a price that is no buyer's quote plus epsilon is caught."""
    orig = contracts.clear_robotrader

    def cheaper(*args: object) -> object:
        got = orig(*args)  # type: ignore[arg-type]
        return None if got is None else (got[0], got[1], got[2] - 1e-3)

    monkeypatch.setattr(contracts, "clear_robotrader", cheaper)
    mon = MarketInvariants()
    MarketSession(mars(0, rocks=8, rovers=3), "otrand", 1, config=FAST, monitor=mon).run()
    assert "epsilon" in {v.kind for v in mon.violations}


def test_a_trader_down_at_the_start_disturbs_the_run() -> None:
    """A run with a trader down (even on a perfect bus) is disturbed: the fault-free bounds are not applied."""
    mon = MarketInvariants(strict=True)
    s = MarketSession(mars(0, rocks=6, rovers=3), "otnorm", 1, config=FAST, monitor=mon)
    s.kill("r2")
    res = s.run()
    assert mon.disturbed and mon.violations == [] and not res.quiescent


WHISTLING = MarketConfig(pricing="whistling", scheduler=SchedulerSpec("whistling", WhistlingParams(iterations=4)))


@pytest.mark.parametrize("mode", ["nrta", "otnorm", "otafter", "otrand"])
@pytest.mark.parametrize("faulty", [False, True])
@pytest.mark.parametrize("clearing", ["paper", "combinatorial"])
def test_whistling_pricing_keeps_every_invariant(mode: str, faulty: bool, clearing: str) -> None:
    """WHISTLING-priced markets (bundles too), with and without heavy faults, keep every invariant."""
    cfg = replace(WHISTLING, clearing=clearing, contracts="bundle" if clearing == "combinatorial" else "single")
    f = Faults(loss=0.3, duplicate=0.3, delay=3.0, reorder=True, seed=1) if faulty else None
    mon, res = _run(mars(1, rocks=12, rovers=3), mode, 3, 1, faults=f, config=cfg)
    assert mon.violations == [] and res.quiescent  # type: ignore[attr-defined]


def test_planted_underpricing_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """A WHISTLING bidder that quotes less than taking the task then costs it breaks its commitment."""
    honest = WhistlingScheduler.add_costs
    monkeypatch.setattr(WhistlingScheduler, "add_costs", lambda s, t, best=0: honest(s, t, best) - 5.0)
    with pytest.raises(InvariantViolation, match="commitment"):
        _run(mars(0, rocks=8, rovers=3), "nrta", 1, config=WHISTLING)


def test_planted_inflated_reserve_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """A WHISTLING seller whose reserve is more than the sale really saves it is caught."""
    honest = WhistlingScheduler.removal_savings
    monkeypatch.setattr(WhistlingScheduler, "removal_savings", lambda s, t: honest(s, t) + 50.0)
    mon = MarketInvariants()
    cfg = replace(WHISTLING, max_rounds=20)  # tasks sold on fake savings go round and round
    MarketSession(mars(0, rocks=8, rovers=3), "otnorm", 1, config=cfg, monitor=mon).run()
    assert "reserve" in {v.kind for v in mon.violations}


def test_planted_reserve_without_epsilon_is_caught_as_too_little_gain(monkeypatch: pytest.MonkeyPatch) -> None:
    """A seller that compares bids with its saving plus epsilon makes trades that lower the real travel by less
    than epsilon (some by nothing at all): the trade-gain check reports them, whoever the seller is."""
    orig = contracts.clear_robotrader

    def lax(bids: Mapping[str, Bid], reserves: Mapping[str, float], *rest: object) -> object:
        return orig(bids, {t: r + EPS for t, r in reserves.items()}, *rest)  # type: ignore[arg-type]

    monkeypatch.setattr(contracts, "clear_robotrader", lax)
    announce_no_reserves(monkeypatch)
    mon = MarketInvariants()
    config = MarketConfig(epsilon=EPS, scheduler=SchedulerSpec("insertion"), max_rounds=200)
    MarketSession(mars(0, rocks=12, rovers=3), "otrand", 1, config=config, monitor=mon).run()
    assert "trade_gain" in {v.kind for v in mon.violations}


EPS = 5.0


def test_planted_markup_on_one_price_of_a_bid_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """A bidder whose bid is right on every task but one is caught: each price of a bid is checked."""
    orig = robotrader.RoboTrader._prices

    def one_off(self: robotrader.RoboTrader, call: object) -> object:
        fields = orig(self, call)  # type: ignore[arg-type]
        singles = fields["prices"]
        if len(singles) > 1:
            singles = (*singles[:-1], (singles[-1][0], singles[-1][1] + 1.0))
        return {**fields, "prices": singles}

    monkeypatch.setattr(robotrader.RoboTrader, "_prices", one_off)
    mon = MarketInvariants()
    MarketSession(mars(0, rocks=8, rovers=3), "nrta", 3, config=FAST, monitor=mon).run()
    assert "bid_price" in {v.kind for v in mon.violations}


def test_the_monitor_counts_every_bid_message_and_trade_it_checks() -> None:
    """The monitor's statistics count each delivered message and bid, and each rover-to-rover trade (bundle
    trades apart), once."""
    seen: Counter[str] = Counter()

    class Counting(MarketInvariants):
        def on_message(self, session: MarketSession, env: object) -> None:  # type: ignore[override]
            seen["messages"] += 1
            seen["bids"] += isinstance(env.message, Bid)  # type: ignore[attr-defined]
            super().on_message(session, env)  # type: ignore[arg-type]

        def on_auction_close(self, session: MarketSession, record: object) -> None:  # type: ignore[override]
            if record.auctioneer != OPTRADER:  # type: ignore[attr-defined]
                seen["trades"] += len(record.awards)  # type: ignore[attr-defined]
                seen["bundle_trades"] += sum(bool(a.bundle) for a in record.awards)  # type: ignore[attr-defined]
            super().on_auction_close(session, record)  # type: ignore[arg-type]

    mon = Counting(strict=True)
    config = MarketConfig(scheduler=SchedulerSpec("insertion"), max_rounds=200, contracts="bundle")
    MarketSession(mars(1, rocks=10, rovers=3), "otrand", 2, config=config, monitor=mon).run()
    assert seen["bids"] > 0 and seen["bundle_trades"] > 0
    assert {k: mon.stats[k] for k in seen} == dict(seen)


def test_planted_task_awarded_twice_is_caught() -> None:
    """An OpTrader auction whose record awards one task to two buyers, or an award naming a task twice, is
    caught."""

    class SeesDoubleAwards(MarketInvariants):
        def on_auction_close(self, session: MarketSession, record: AuctionRecord) -> None:
            if record.awards:
                a = record.awards[0]
                if record.auctioneer == OPTRADER:
                    other = next(r for r in session.problem.rover_index if r != a.buyer)
                    record.awards.append(dataclasses.replace(a, award=a.award + "-again", buyer=other))
                record.awards[0] = dataclasses.replace(a, bundle=(a.task,))
            super().on_auction_close(session, record)

    mon = SeesDoubleAwards()
    MarketSession(mars(0, rocks=6, rovers=3), "nrta", 2, config=FAST, monitor=mon).run()
    assert any(v.kind == "award" and "awarded a task twice" in v.message for v in mon.violations)
    assert any(v.kind == "award" and "names a task twice" in v.message for v in mon.violations)


# ------------------------------------------------ issue 11: survivors of the mutation run
def _with_unassignable() -> Problem:
    """mars(0, 6 rocks, 3 rovers) with camera-only rovers and one more rock that needs a drill."""
    p = mars(0, rocks=6, rovers=3)
    rovers = tuple(replace(r, instruments=frozenset({"camera"})) for r in p.rovers)
    return Problem(rovers, (*p.tasks, Task("deep", 40.0, 60.0, instrument="drill")), width=p.width, height=p.height)


@pytest.mark.parametrize("mode", ["nrta", "otnorm"])
def test_a_task_no_rover_can_do_is_not_a_plan_violation(mode: str) -> None:
    """A quiescent run that leaves out only a task no rover can do keeps every invariant."""
    p = _with_unassignable()
    mon, res = _run(p, mode, 2, config=FAST)
    assert p.unassignable == ("deep",)
    assert mon.violations == [] and res.quiescent  # type: ignore[attr-defined]
    assert "deep" not in {t for seq in res.plan.routes.values() for t in seq}  # type: ignore[attr-defined]


def test_planted_offer_of_a_task_no_rover_can_do_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """An OpTrader that auctions a task no rover can do is reported for that task (rovers' offers are fine)."""
    monkeypatch.setattr(optrader.OpTrader, "sell_now", optrader.OpTrader.holdings)
    mon = MarketInvariants()
    MarketSession(_with_unassignable(), "otnorm", 2, config=FAST, monitor=mon).run()
    assert {(v.kind, v.task) for v in mon.violations} == {("offer", "deep")}


def test_planted_final_plan_that_misses_a_task_is_caught() -> None:
    """A quiescent run whose final plan leaves out a task some rover can do is reported as a plan violation."""

    class LosesATask(MarketInvariants):
        def on_end(self, session: MarketSession, result: MarketResult) -> None:
            rover, route = next((r, seq) for r, seq in result.plan.routes.items() if seq)
            lost = Plan({**result.plan.routes, rover: route[1:]})
            self.lost = route[0]
            super().on_end(session, replace(result, plan=lost))

    mon = LosesATask()
    res = MarketSession(mars(0, rocks=6, rovers=3), "otnorm", 2, config=FAST, monitor=mon).run()
    assert res.quiescent and [(v.kind, v.task) for v in mon.violations] == [("plan", mon.lost)]


def test_planted_bid_missing_a_quoted_task_is_reported_for_that_task(monkeypatch: pytest.MonkeyPatch) -> None:
    """A bid that leaves out a task the bidder was called for and can do is reported naming that task."""
    orig = robotrader.RoboTrader._prices
    dropped: set[str] = set()

    def forgets_one(self: robotrader.RoboTrader, call: object) -> object:
        fields = orig(self, call)  # type: ignore[arg-type]
        singles = fields["prices"]
        if len(singles) > 1:
            dropped.add(singles[0][0])
            singles = singles[1:]
        return {**fields, "prices": singles}

    monkeypatch.setattr(robotrader.RoboTrader, "_prices", forgets_one)
    mon = MarketInvariants()
    MarketSession(mars(0, rocks=8, rovers=3), "nrta", 3, config=FAST, monitor=mon).run()
    named = {v.task for v in mon.violations if v.kind == "bid_price"}
    assert named and named <= dropped


def test_planted_auction_counting_a_bid_of_no_bidder_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """An auction whose record counts a bid of the auctioneer itself, or of a party that is no rover, is caught."""

    class SeesBadBidders(MarketInvariants):
        def on_auction_close(self, session: MarketSession, record: AuctionRecord) -> None:
            if record.bids:
                wrong = record.auctioneer if record.auctioneer != OPTRADER else "ghost"
                bids = {**record.bids, wrong: next(iter(record.bids.values()))}
                record = replace(record, bids=bids)
            super().on_auction_close(session, record)

    p = mars(0, rocks=6, rovers=3)
    announce_no_reserves(monkeypatch)  # so that rovers' auctions draw bids too
    mon = SeesBadBidders()
    MarketSession(p, "otnorm", 1, config=FAST, monitor=mon).run()
    wrong = {v.rover for v in mon.violations if v.kind == "bid"}
    assert "ghost" in wrong and wrong - {"ghost"} and wrong <= {"ghost", *p.rover_index}


@pytest.mark.parametrize("field", ["seller", "auction", "offered"])
def test_planted_award_not_of_its_auction_is_caught(field: str) -> None:
    """An award that names another seller, another auction, or a task the auction did not offer is caught."""

    class SeesStrayAwards(MarketInvariants):
        def on_auction_close(self, session: MarketSession, record: AuctionRecord) -> None:
            if record.awards and record.auctioneer == OPTRADER:
                a = record.awards[0]
                if field == "seller":
                    record = replace(record, awards=[replace(a, seller="r9"), *record.awards[1:]])
                elif field == "auction":
                    record = replace(record, awards=[replace(a, auction=a.auction + 1), *record.awards[1:]])
                else:
                    record = replace(record, offered=tuple(t for t in record.offered if t != a.task))
            super().on_auction_close(session, record)

    mon = SeesStrayAwards()
    MarketSession(mars(0, rocks=6, rovers=3), "nrta", 2, config=FAST, monitor=mon).run()
    assert any(v.kind == "award" and "does not match" in v.message for v in mon.violations)


def _under_mapa(bids: Mapping[str, Bid], offered: Sequence[str], mapa: int, index: Mapping[str, int]) -> list:  # type: ignore[type-arg]
    return clear_optrader(bids, offered, max(1, mapa - 1), index)


def test_planted_nrta_run_with_too_many_auctions_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """An NRTA OpTrader that awards fewer than MAPA tasks per auction holds more than ceil(n / MAPA) auctions:
    caught at the end of the run."""
    monkeypatch.setattr(optrader, "clear_optrader", _under_mapa)
    mon = MarketInvariants()
    res = MarketSession(mars(0, rocks=8, rovers=3), "nrta", 3, config=FAST, monitor=mon).run()
    assert res.quiescent and res.auctions > math.ceil(8 / 3)
    assert "nrta_auctions" in {v.kind for v in mon.violations}


@pytest.mark.parametrize("mode", ["nrta", "otnorm"])
def test_the_turn_bound_is_checked_at_every_auction_and_at_the_end(monkeypatch: pytest.MonkeyPatch, mode: str) -> None:
    """Against a turn bound B, a fault-free run is reported once for each auction held in a turn after B
    (turns counted from 1) and once at the end if it took more than B turns; never within B."""
    closing: list[int] = []  # the session's turn count at each auction's close

    class Recording(MarketInvariants):
        def on_auction_close(self, session: MarketSession, record: AuctionRecord) -> None:
            closing.append(session.turns)
            super().on_auction_close(session, record)

    p = mars(0, rocks=6, rovers=3)
    res = MarketSession(p, mode, 1, config=FAST, monitor=Recording(strict=True)).run()
    last = closing[-1] + 1  # the turn of the last auction
    assert res.quiescent and last <= res.turns
    derived = invariants.quiescence_bound
    for bound in sorted({res.turns, res.turns - 1, last, last - 1}):
        monkeypatch.setattr(invariants, "quiescence_bound", lambda *a, b=bound: replace(derived(*a), turns=b))
        mon = MarketInvariants()
        MarketSession(p, mode, 1, config=FAST, monitor=mon).run()
        expect = sum(k + 1 > bound for k in closing) + (res.turns > bound)
        assert [v.kind for v in mon.violations] == ["quiescence"] * expect


# ------------------------------------------------ issue 25: survivors of fresh mutation samples
def _far(p: Problem) -> dict[str, list[str]]:
    """Every task starts with the rover farthest from it (so the rovers re-split their routes)."""
    far = p.start_dist.argmax(axis=0)
    return {r.id: [t.id for j, t in enumerate(p.tasks) if far[j] == k] for k, r in enumerate(p.rovers)}


def test_pair_contracts_and_their_return_awards_are_no_bundle_takes() -> None:
    """A pair market moves several tasks per award (the pair's tasks, its return award), yet takes no bundle:
    the monitor counts pair takes and swap returns, and no bundle take."""
    p = mars(0, rocks=6, rovers=3)
    mon = MarketInvariants(strict=True)
    s = MarketSession(p, "otnorm", 1, config=replace(FAST, contracts="pair"), initial=_far(p), monitor=mon,
                      keep_records=True)  # fmt: skip
    assert s.run().quiescent
    assert any(a.route and a.bundle for r in s.records for a in r.awards)  # a pair award of several tasks
    assert mon.stats["pair_takes"] > 0 and mon.stats["swap_returns"] > 0 and mon.stats["bundle_takes"] == 0


def test_fault_free_overlapping_auctions_keep_every_invariant() -> None:
    """With overlapping auctions and no fault, other sellers' awards may be out when an auction closes (only
    the auctioneer's own must be answered): a strict monitor reports nothing."""
    p = mars(0, rocks=6, rovers=3)
    mon, res = _run(p, "otnorm", 1, config=replace(FAST, sync="async"))
    assert mon.violations == [] and not mon.disturbed and res.quiescent  # type: ignore[attr-defined]


def test_in_turns_an_award_unanswered_at_anybodys_next_close_is_reported(monkeypatch: pytest.MonkeyPatch) -> None:
    """In turns every award is answered before any next auction closes: a buyer that never answers the
    OpTrader is reported at the next auction to close, a rover's."""
    orig = robotrader.RoboTrader.on_award

    def silent(self: robotrader.RoboTrader, award: robotrader.Award) -> None:
        send, self.send = self.send, lambda *a: None  # type: ignore[method-assign]
        try:
            orig(self, award)
        finally:
            self.send = send  # type: ignore[method-assign]

    closing: list[str] = []

    class Recording(MarketInvariants):
        def on_auction_close(self, session: MarketSession, record: AuctionRecord) -> None:
            closing.append(record.auctioneer)
            super().on_auction_close(session, record)

    monkeypatch.setattr(robotrader.RoboTrader, "on_award", silent)
    with pytest.raises(InvariantViolation, match=r"^ack: "):
        MarketSession(mars(0, rocks=6, rovers=2), "otnorm", 1, config=FAST, monitor=Recording(strict=True)).run()
    assert closing[0] == OPTRADER and closing[-1] != OPTRADER


def test_the_end_of_a_run_with_a_trader_down_is_judged_disturbed() -> None:
    """The monitor judges the final state too: a rover crashed after the last message makes the run's end
    disturbed (no fault-free bound is held against it), though no message showed the monitor the crash."""
    mon = MarketInvariants()
    s = MarketSession(mars(0, rocks=6, rovers=2), "otnorm", 1, config=MarketConfig(max_rounds=60), monitor=mon)
    s.run()
    assert not mon.disturbed and mon.violations == []
    s.kill(s.robots[0].name)
    s.result()  # the end, reported to the monitor again
    assert mon.disturbed


def test_a_bid_on_a_call_received_at_its_closing_instant_is_no_violation(monkeypatch: pytest.MonkeyPatch) -> None:
    """A rover bids on a call that reaches it at the instant the call closes (only a later one is too late):
    the monitor records that call's quote, so the rover's honest bid on it is no violation."""
    from marsmarket.bus.base import Envelope
    from marsmarket.market.messages import CallForBids
    from marsmarket.verify.knowledge import told

    p = mars(0, rocks=6, rovers=2)
    mon = MarketInvariants()
    s = MarketSession(p, "otnorm", 1, config=FAST, monitor=mon)
    s.run()
    assert mon.violations == []
    seller, bidder = s.robots
    task = p.tasks[seller.scheduler.route[0]].id
    call = told(p, CallForBids(99, seller.name, (task,), s.sim.now))
    sent: list[object] = []
    monkeypatch.setattr(bidder, "send", lambda to, message: sent.append(message))
    bidder.on_call(call)
    [bid] = [m for m in sent if isinstance(m, Bid)]
    now = s.sim.now
    bids = mon.stats["bids"]
    mon.on_message(s, Envelope(0, seller.name, bidder.name, call, now, now))
    mon.on_message(s, Envelope(1, bidder.name, seller.name, bid, now, now))
    assert mon.stats["bids"] == bids + 1 and mon.violations == []
