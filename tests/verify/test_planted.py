"""Planted violations: every check of the monitor and of ``verify`` is proven by a broken trader, plan or report.

Each test breaks one rule in the smallest way (one method of a trader, the clearing rule, one field of a
plan or a mission report) and asserts that the check reports it by its own kind, and, where the monitor is
strict, as the first violation (no other check happens to fire first).  :func:`planted` records the kinds a
test plants; :func:`test_every_kind_the_checks_emit_has_a_planted_case` fails for a kind with no planted case
here, so a new check gets its planted case beside these.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, TypeVar

import pytest
from plants import announce_no_reserves

import marsmarket.market.bundles as bundles
import marsmarket.market.contracts as contracts
import marsmarket.market.optrader as optrader
import marsmarket.market.pairs as pairs
import marsmarket.market.swaps as swaps
import marsmarket.verify as verify_package
from marsmarket.formats.trace import parse_trace
from marsmarket.market import MarketConfig, MarketSession, clear_optrader
from marsmarket.market.clearing import clear_random
from marsmarket.market.ledger import Account
from marsmarket.market.messages import Award, Bid, CallForBids
from marsmarket.market.protocol import AuctionRecord, TraderReport
from marsmarket.market.robotrader import RoboTrader
from marsmarket.plan import Plan
from marsmarket.problem import Problem, Rover, Task
from marsmarket.scenarios import mars
from marsmarket.scheduling.scheduler import InsertionScheduler, SchedulerSpec
from marsmarket.scheduling.whistling import WhistlingParams
from marsmarket.scheduling.whistling_scheduler import WhistlingScheduler
from marsmarket.verify import InvariantViolation, MarketInvariants, Violation, certify, check_plan
from marsmarket.verify.missions import check_trace
from marsmarket.verify.report import verify_plan
from marsmarket.verify.violations import PLAN_KINDS

F = TypeVar("F", bound=Callable[..., Any])

FAST = MarketConfig(scheduler=SchedulerSpec("insertion"), max_rounds=60)
WHISTLING = MarketConfig(pricing="whistling", scheduler=SchedulerSpec("whistling", WhistlingParams(iterations=4)))


def planted(*kinds: str) -> Callable[[F], F]:
    """Mark a test as the planted case of these violation kinds."""

    def mark(test: F) -> F:
        test.planted_kinds = kinds  # type: ignore[attr-defined]
        return test

    return mark


def _first(p: Problem, mode: str = "otnorm", mapa: int = 1, config: MarketConfig = FAST, **kw: Any) -> Violation:
    """Run a strict monitor on the market; the first violation it raised (the test fails if none)."""
    with pytest.raises(InvariantViolation) as info:
        MarketSession(p, mode, mapa, config=config, monitor=MarketInvariants(strict=True), **kw).run()
    return info.value.violation


def _far(p: Problem) -> dict[str, list[str]]:
    """Every task starts with the rover farthest from it (so the rovers have something to trade)."""
    far = p.start_dist.argmax(axis=0)
    return {r.id: [t.id for j, t in enumerate(p.tasks) if far[j] == k] for k, r in enumerate(p.rovers)}


def _drill() -> Problem:
    """Two rovers, only r1 with a drill; six rocks, two of which need the drill."""
    p = mars(0, rocks=6, rovers=2)
    rovers = (dataclasses.replace(p.rovers[0], instruments=frozenset({"camera", "drill"})),
              dataclasses.replace(p.rovers[1], instruments=frozenset({"camera"})))  # fmt: skip
    tasks = tuple(dataclasses.replace(t, instrument="drill" if j < 2 else "camera") for j, t in enumerate(p.tasks))
    return Problem(rovers, tasks, width=p.width, height=p.height)


P = mars(0, rocks=6, rovers=2)
P3 = mars(0, rocks=6, rovers=3)


# ------------------------------------------------------------ state: ownership, ledger, capability
@planted("ownership")
def test_planted_optrader_keeping_what_it_sold_is_an_ownership_violation(monkeypatch: pytest.MonkeyPatch) -> None:
    """An OpTrader that still holds each task it awarded owns it twice (it and the award in flight): the
    ownership check, and only it, reports that at the auction's close."""
    honest = optrader.OpTrader.clear

    def keeps(self: optrader.OpTrader, rec: AuctionRecord) -> None:
        honest(self, rec)
        for a in rec.awards:
            self.hold(a.task)

    monkeypatch.setattr(optrader.OpTrader, "clear", keeps)
    v = _first(P, "nrta")
    assert v.kind == "ownership" and "owned 2 times" in v.message and "<optrader>" in v.message


@planted("ownership")
def test_planted_buyer_holding_an_award_still_in_flight_is_an_ownership_violation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A buyer that takes an award without recording it as seen holds the task while the award is still
    pending: the task is owned by the buyer and by the award in flight."""
    honest = RoboTrader._take

    def forgets(self: RoboTrader, award: Award, js: list[int]) -> None:
        honest(self, award, js)
        self.seen_awards.discard(award.award)

    monkeypatch.setattr(RoboTrader, "_take", forgets)
    v = _first(P, "nrta")
    assert v.kind == "ownership" and "award <optrader>#1" in v.message


@planted("ledger")
def test_planted_buyer_that_never_pays_is_a_ledger_violation(monkeypatch: pytest.MonkeyPatch) -> None:
    """An account that drops every credit leaves a price paid that nobody received with nothing in flight."""
    monkeypatch.setattr(Account, "credit", lambda self, *a, **k: None)
    v = _first(P, "nrta")
    assert v.kind == "ledger" and "pending awards total 0" in v.message


@planted("capability")
def test_planted_rover_holding_a_task_it_cannot_do_is_a_capability_violation() -> None:
    """A rover placed on a drill task without a drill (a placement that skipped the instrument check; the
    OpTrader gave the task up, so ownership holds) is reported at the first check."""
    p = _drill()
    s = MarketSession(p, "otnorm", 1, config=FAST, monitor=MarketInvariants(strict=True))
    s.robots[1].atlas.learn([p.tasks[0]])
    s.robots[1].scheduler._route.append(0)  # type: ignore[attr-defined]  # (add refuses it)
    s.op.release({p.tasks[0].id})
    with pytest.raises(InvariantViolation) as info:
        s.run()
    v = info.value.violation
    assert (v.kind, v.rover, v.task) == ("capability", "r2", p.tasks[0].id)


@planted("schedule")
def test_planted_buyer_appending_a_task_where_it_misses_its_window_is_a_schedule_violation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A buyer that accepts an award and appends the task to its route instead of where the feasible insertion
    priced it (before b: appended, a starts after its window closes) holds an infeasible schedule: the
    schedule check, first of all, names the window."""
    p = Problem((Rover("r", 0, 0),), (Task("b", 0, 2), Task("a", 3, 0, window=(0, 3.5))))

    def appends(self: contracts.SingleTask, trader: RoboTrader, award: Award, js: list[int]) -> bool:
        s = trader.scheduler
        s._route.append(js[0])  # type: ignore[attr-defined]  # (add inserts where it fits)
        s._held.add(js[0])  # type: ignore[attr-defined]
        s._blocked[js[0]] = True  # type: ignore[attr-defined]
        s._changed()  # type: ignore[attr-defined]
        return True

    monkeypatch.setattr(contracts.SingleTask, "take", appends)
    v = _first(p, "nrta")
    assert (
        (v.kind, v.rover) == ("schedule", "r") and "task 'a' starts at" in v.message and "closes at 3.5 s" in v.message
    )


# ------------------------------------------------------------ bids
@planted("bid")
def test_planted_bid_in_an_auction_it_was_not_called_to_is_a_bid_violation(monkeypatch: pytest.MonkeyPatch) -> None:
    """A bidder that numbers its bid after another auction than the call's bids without a call."""
    honest = RoboTrader.send

    def misnumbers(self: RoboTrader, recipient: str, message: Any) -> None:
        if isinstance(message, Bid):
            message = dataclasses.replace(message, auction=message.auction + 100)
        honest(self, recipient, message)

    monkeypatch.setattr(RoboTrader, "send", misnumbers)
    v = _first(P, "nrta")
    assert v.kind == "bid" and "without a call" in v.message


@planted("bid_capability")
def test_planted_bid_on_a_task_the_rover_cannot_do_is_a_bid_capability_violation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A rover without a drill that prices the drill tasks too is reported for its bid."""
    honest = RoboTrader._prices

    def overreaches(self: RoboTrader, call: CallForBids) -> dict[str, Any]:
        fields = honest(self, call)
        if self.name == "r2":
            fields["prices"] = (*fields["prices"], (call.tasks[0], 1.0))
        return fields

    monkeypatch.setattr(RoboTrader, "_prices", overreaches)
    p = _drill()
    v = _first(p, "nrta", 2)
    assert (v.kind, v.rover, v.task) == ("bid_capability", "r2", p.tasks[0].id)


@planted("decline")
def test_planted_rover_declining_what_it_could_win_is_a_decline_violation(monkeypatch: pytest.MonkeyPatch) -> None:
    """A rover that answers the OpTrader's calls with a decline though it can do the tasks offered (its prices
    are below the unbounded reserve) is reported at its first such decline."""
    honest = RoboTrader._prices

    def shirks(self: RoboTrader, call: CallForBids) -> dict[str, Any]:
        return {"prices": ()} if self.name == "r2" else honest(self, call)

    monkeypatch.setattr(RoboTrader, "_prices", shirks)
    v = _first(P, "nrta", 1)
    assert (v.kind, v.rover) == ("decline", "r2")


@planted("bid_price")
def test_planted_bidder_forgetting_epsilon_is_a_bid_price_violation() -> None:
    """Bidders that bid their cost without epsilon are reported at their first bid."""
    s = MarketSession(P, "otnorm", 1, config=dataclasses.replace(FAST, epsilon=0.5))
    s.monitor = MarketInvariants(strict=True)
    for r in s.robots:
        r.epsilon = 0.0
    with pytest.raises(InvariantViolation) as info:
        s.run()
    assert info.value.violation.kind == "bid_price"


@planted("commitment")
def test_planted_whistling_bidder_underpricing_breaks_its_commitment(monkeypatch: pytest.MonkeyPatch) -> None:
    """A WHISTLING bidder quoting 5 s less than taking the task then costs it (a price the bid check allows:
    at most the insertion) raises its route by more than the price minus epsilon."""
    honest = WhistlingScheduler.add_costs
    monkeypatch.setattr(WhistlingScheduler, "add_costs", lambda s, t, best=0: honest(s, t, best) - 5.0)
    assert _first(P, "nrta", config=WHISTLING).kind == "commitment"


# ------------------------------------------------------------ the OpTrader's auctions
@planted("offer")
def test_planted_optrader_offering_a_task_no_rover_can_do_is_an_offer_violation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """An OpTrader that auctions everything it holds, a task no rover can do among them, is reported."""
    monkeypatch.setattr(optrader.OpTrader, "sell_now", optrader.OpTrader.holdings)
    rovers = tuple(dataclasses.replace(r, instruments=frozenset({"camera"})) for r in P.rovers)
    p = Problem(rovers, (*P.tasks, Task("deep", 40.0, 60.0, instrument="drill")), width=P.width, height=P.height)
    v = _first(p, "otnorm")
    assert (v.kind, v.task) == ("offer", "deep")


def _charged_random(*args: Any) -> list[tuple[str, str, float]]:
    return [(b, t, 1.0) for b, t, _ in clear_random(*args)]


@planted("award")
def test_planted_random_award_with_a_price_is_an_award_violation(monkeypatch: pytest.MonkeyPatch) -> None:
    """An OTrand OpTrader that charges for its random awards (which take no bids) is reported."""
    monkeypatch.setattr(optrader, "clear_random", _charged_random)
    v = _first(P, "otrand")
    assert v.kind == "award" and "must be 0" in v.message


def _marked_up(bids: Mapping[str, Bid], offered: Sequence[str], mapa: int, index: Mapping[str, int]) -> list[Any]:
    return [(b, t, p + 1.0) for b, t, p in clear_optrader(bids, offered, mapa, index)]


@planted("award_price")
def test_planted_award_above_the_bid_is_an_award_price_violation(monkeypatch: pytest.MonkeyPatch) -> None:
    """An OpTrader that awards at 1 s more than the winner bid is reported."""
    monkeypatch.setattr(optrader, "clear_optrader", _marked_up)
    assert _first(P, "nrta").kind == "award_price"


def _over_mapa(bids: Mapping[str, Bid], offered: Sequence[str], mapa: int, index: Mapping[str, int]) -> list[Any]:
    return clear_optrader(bids, offered, mapa + 1, index)


@planted("mapa")
def test_planted_optrader_awarding_more_than_mapa_is_a_mapa_violation(monkeypatch: pytest.MonkeyPatch) -> None:
    """An OpTrader awarding MAPA + 1 tasks in an auction is reported."""
    monkeypatch.setattr(optrader, "clear_optrader", _over_mapa)
    assert _first(P3, "nrta", 1).kind == "mapa"


def _two_per_bidder(bids: Mapping[str, Bid], offered: Sequence[str], mapa: int, index: Mapping[str, int]) -> list[Any]:
    first = clear_optrader(bids, offered, 1, index)
    if not first:
        return first
    buyer = first[0][0]
    return first + [(buyer, t, p) for t, p in bids[buyer].prices if t != first[0][1]][:1]


@planted("one_per_bidder")
def test_planted_second_award_to_one_bidder_is_a_one_per_bidder_violation(monkeypatch: pytest.MonkeyPatch) -> None:
    """An OpTrader that awards two tasks (within MAPA) to one bidder is reported."""
    monkeypatch.setattr(optrader, "clear_optrader", _two_per_bidder)
    v = _first(P3, "nrta", 3)
    assert v.kind == "one_per_bidder"


def _under_mapa(bids: Mapping[str, Bid], offered: Sequence[str], mapa: int, index: Mapping[str, int]) -> list[Any]:
    return clear_optrader(bids, offered, max(1, mapa - 1), index)


@planted("nrta_auctions")
def test_planted_nrta_with_fewer_awards_than_mapa_holds_too_many_auctions(monkeypatch: pytest.MonkeyPatch) -> None:
    """An NRTA OpTrader awarding MAPA - 1 tasks an auction needs more than ceil(n / MAPA) auctions."""
    monkeypatch.setattr(optrader, "clear_optrader", _under_mapa)
    assert _first(P3, "nrta", 3).kind == "nrta_auctions"


@planted("ack")
def test_planted_buyer_that_never_acknowledges_is_an_ack_violation(monkeypatch: pytest.MonkeyPatch) -> None:
    """A buyer that takes its awards but never answers leaves them unacknowledged at the next close."""
    honest = RoboTrader.on_award

    def silent(self: RoboTrader, award: Award) -> None:
        send, self.send = self.send, lambda *a: None  # type: ignore[method-assign]
        try:
            honest(self, award)
        finally:
            self.send = send  # type: ignore[method-assign]

    monkeypatch.setattr(RoboTrader, "on_award", silent)
    assert _first(P, "nrta").kind == "ack"


@planted("quiescence")
def test_planted_optrader_that_never_sells_exceeds_the_quiescence_bound(monkeypatch: pytest.MonkeyPatch) -> None:
    """An NRTA OpTrader awarding nothing auctions on past the fault-free bound on turns: reported at the first
    auction held after the bound, not only at the end."""
    monkeypatch.setattr(optrader, "clear_optrader", lambda *a: [])
    v = _first(P, "nrta")
    assert v.kind == "quiescence" and v.message.startswith("turn ") and "exceeds the fault-free bound" in v.message


@planted("quiescence")
def test_planted_market_ending_while_the_optrader_holds_tasks_is_a_quiescence_violation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """An OpTrader that believes it has nothing left to sell (it offers nothing, tells the token so and lets the
    market end) ends a quiescent market while it holds offerable tasks: reported at the end."""
    for name, nothing in (("sell_now", ()), ("op_left", False), ("may_end", True)):
        monkeypatch.setattr(optrader.OpTrader, name, lambda self, *tok, v=nothing: v)
    v = _first(P, "otnorm")
    assert v.kind == "quiescence" and "still holds" in v.message


@planted("plan")
def test_planted_session_reporting_a_plan_without_a_held_task_is_a_plan_violation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A rover whose final report drops a task it holds (ownership intact) makes a plan without it: reported at
    the end."""
    honest = RoboTrader.final_report

    def drops(self: RoboTrader) -> TraderReport:
        report = honest(self)
        return replace(report, holdings=report.holdings[1:]) if self.name == "r1" and report.holdings else report

    monkeypatch.setattr(RoboTrader, "final_report", drops)
    v = _first(P, "otnorm")
    assert v.kind == "plan" and "on no route" in v.message


# ------------------------------------------------------------ a RoboTrader's sales
@planted("robot_awards")
def test_planted_rover_selling_two_tasks_in_one_auction_is_a_robot_awards_violation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A rover that, after its sale, also sells the winner another task at the winner's bid sold two."""
    honest = contracts.SingleTask.sell

    def sells_more(self: contracts.SingleTask, trader: RoboTrader, rec: AuctionRecord, sale: contracts.Sale) -> Award:
        award = honest(self, trader, rec, sale)
        index = trader.atlas.index
        more = [(t, p) for t, p in rec.bids[award.buyer].prices if index[t] in trader.scheduler.route]
        if more:
            trader.scheduler.remove(index[more[0][0]])
            trader.send_award(rec, award.buyer, more[0][0], more[0][1])
        return award

    monkeypatch.setattr(contracts.SingleTask, "sell", sells_more)
    announce_no_reserves(monkeypatch)  # so that the winner's bid has more than the task it wins
    assert _first(P3, "otnorm", initial=_far(P3)).kind == "robot_awards"


def _below_any_reserve(bids: Mapping[str, Bid], reserves: Mapping[str, float], *rest: object) -> object:
    """A planted RoboTrader clearing: the cheapest bid for any offered task, whatever the reserve."""
    offers = [(p, b, t) for b, bid in bids.items() for t, p in bid.prices if t in reserves]
    return None if not offers else (min(offers)[1], (min(offers)[2],), min(offers)[0])


@planted("reserve")
def test_planted_rover_selling_at_or_above_its_reserve_is_a_reserve_violation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A rover selling to the cheapest bid whatever its reserve is reported at its first sale that does not pay."""
    monkeypatch.setattr(contracts, "clear_robotrader", _below_any_reserve)
    announce_no_reserves(monkeypatch)
    v = _first(P3, "otnorm", initial=_far(P3))
    assert v.kind == "reserve" and ">= its reserve" in v.message


@planted("reserve")
def test_planted_rover_recording_a_reserve_above_its_splice_saving_is_a_reserve_violation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A rover whose reserve is its splice saving + 1 s is reported for the reserve it recorded."""
    honest = InsertionScheduler.removal_savings
    monkeypatch.setattr(InsertionScheduler, "removal_savings", lambda s, t: honest(s, t) + 1.0)
    v = _first(P3, "otnorm", initial=_far(P3))
    assert v.kind == "reserve" and "splice saving is" in v.message


def test_a_sale_at_exactly_the_reserve_is_a_reserve_violation() -> None:
    """A sale must be strictly below the reserve: a price equal to the seller's splice saving is reported (the
    reserve check's two conditions must both hold, not either)."""
    mon = MarketInvariants(strict=True)
    s = MarketSession(P, "otnorm", 1, config=FAST, monitor=mon)
    s.run()
    r1 = s.robots[0]
    k, route = P.rover_index[r1.name], list(r1.scheduler.route)
    j = route[0]
    task = P.tasks[j].id
    saving = P.route_cost(k, route) - P.route_cost(k, route[1:])
    bid = Bid(99, "r2", ((task, saving),))
    rec = AuctionRecord(99, r1.name, s.sim.now, s.sim.now + 8.0, (task,), bids={"r2": bid}, reserves={task: saving})
    rec.awards.append(Award(f"{r1.name}#99", 99, r1.name, "r2", task, saving))
    with pytest.raises(InvariantViolation) as info:
        mon.on_auction_close(s, rec)
    assert info.value.violation.kind == "reserve" and ">= its reserve" in info.value.violation.message


def _sale_of_first_task(price_below_saving: float, gain_over_epsilon: float | None = None) -> list[Violation]:
    """After an honest run, the violations of a made-up sale of r1's first task to r2 at its splice saving
    minus ``price_below_saving`` (reserve: the saving); with ``gain_over_epsilon``, r2 quoted the task so
    that the sale lowers the estimated cost by epsilon plus that."""
    mon = MarketInvariants()
    s = MarketSession(P, "otnorm", 1, config=FAST, monitor=mon)
    s.run()
    assert mon.violations == []
    r1 = s.robots[0]
    k, route = P.rover_index[r1.name], list(r1.scheduler.route)
    task = P.tasks[route[0]].id
    saving = P.route_cost(k, route) - P.route_cost(k, route[1:])
    price = saving - price_below_saving
    if gain_over_epsilon is not None:  # r2's quote at the call (what the monitor records from a CallForBids)
        quote = saving - s.config.epsilon - gain_over_epsilon
        mon._quotes[(r1.name, 99, "r2")] = [{task: quote}]
        price = quote + s.config.epsilon
    bid = Bid(99, "r2", ((task, price),))
    rec = AuctionRecord(99, r1.name, s.sim.now, s.sim.now + 8.0, (task,), bids={"r2": bid}, reserves={task: saving})
    rec.awards.append(Award(f"{r1.name}#99", 99, r1.name, "r2", task, price))
    mon.on_auction_close(s, rec)
    return mon.violations


def test_a_sale_below_the_reserve_by_less_than_rounding_is_no_reserve_violation() -> None:
    """Only a price at or above the reserve is reported: 0.5e-9 s below the seller's splice saving is a sale
    that pays (the rounding allowance is on the reserve's side, never against the seller)."""
    assert "reserve" not in {v.kind for v in _sale_of_first_task(0.5e-9)}
    assert "reserve" in {v.kind for v in _sale_of_first_task(0.0)}


def test_a_trade_gaining_a_hair_more_than_epsilon_is_no_epsilon_violation() -> None:
    """A sale at a quote + epsilon that lowers the estimated cost by epsilon + 0.5e-9 s keeps the gain rule
    (more than epsilon); one lowering it by 2e-9 s less than epsilon breaks it."""
    assert "epsilon" not in {v.kind for v in _sale_of_first_task(0.0, gain_over_epsilon=0.5e-9)}
    assert "epsilon" in {v.kind for v in _sale_of_first_task(0.0, gain_over_epsilon=-2e-9)}


@planted("trade_gain")
def test_planted_seller_scrambling_its_route_after_a_sale_is_a_trade_gain_violation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A seller that reverses what is left of its route after a sale (its estimate was the splice) can raise the
    real travel time: the trade's real gain is checked, and reported."""
    honest = InsertionScheduler.remove

    def scrambles(self: InsertionScheduler, task: int) -> None:
        honest(self, task)
        self._route.reverse()
        self._changed()

    monkeypatch.setattr(InsertionScheduler, "remove", scrambles)
    assert _first(P3, "otnorm", initial=_far(P3)).kind == "trade_gain"


# ------------------------------------------------------------ bundles, swaps, pairs
@planted("bundle_bid")
def test_planted_bid_on_a_bundle_naming_a_task_twice_is_a_bundle_bid_violation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A bidder that adds a bundle of one offered task taken twice bids on a bundle nobody offered."""
    honest = bundles.BundleContract.price

    def doubles(self: bundles.BundleContract, trader: RoboTrader, call: CallForBids, quote: Any) -> dict[str, Any]:
        fields = honest(self, trader, call, quote)
        return {"bundles": (*fields.get("bundles", ()), ((call.tasks[0], call.tasks[0]), 1.0))}

    monkeypatch.setattr(bundles.BundleContract, "price", doubles)
    v = _first(P, "nrta", 2, config=dataclasses.replace(FAST, contracts="bundle"))
    assert v.kind == "bundle_bid" and v.rover in P.rover_index


@planted("bundle_split")
def test_planted_buyer_taking_part_of_a_bundle_is_a_bundle_split_violation(monkeypatch: pytest.MonkeyPatch) -> None:
    """A buyer that takes only the first task of a bundle award moved part of one contract."""
    monkeypatch.setattr(bundles.BundleContract, "take", lambda self, trader, award, js: bool(award.bundle)
                        and trader.scheduler.add(js[0]) is None)  # fmt: skip
    cfg = dataclasses.replace(FAST, clearing="combinatorial", contracts="bundle")
    assert _first(P3, "nrta", 3, config=cfg).kind == "bundle_split"


@planted("swap_bid")
def test_planted_swap_offer_to_a_call_that_invited_none_is_a_swap_bid_violation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A bidder that offers a swap of a task it holds whatever the call invited is reported."""

    def offers(self: swaps.SwapContract, trader: RoboTrader, call: CallForBids, quote: Any) -> dict[str, Any]:
        held = trader.holdings()
        return {"swaps": ((call.tasks[0], held[0], 1.0),)} if held else {}

    monkeypatch.setattr(swaps.SwapContract, "price", offers)
    v = _first(P, "otnorm", initial=_far(P))
    assert v.kind == "swap_bid" and "invited none" in v.message


SWAP = dataclasses.replace(FAST, contracts="swap")
PS = mars(3, rocks=6, rovers=2)  # a field on which the far placement makes a swap


@planted("swap")
def test_planted_swap_seller_keeping_the_task_it_sold_is_a_swap_violation(monkeypatch: pytest.MonkeyPatch) -> None:
    """A seller that sells a swap without taking the task out of its route is reported at its sale."""
    honest = swaps.SwapContract.sell

    def keeps(self: swaps.SwapContract, trader: RoboTrader, rec: AuctionRecord, sale: contracts.Sale) -> Award:
        release, trader.scheduler.release = trader.scheduler.release, lambda task: None  # type: ignore[method-assign]
        try:
            return honest(self, trader, rec, sale)
        finally:
            trader.scheduler.release = release  # type: ignore[method-assign]

    monkeypatch.setattr(swaps.SwapContract, "sell", keeps)
    v = _first(PS, "otnorm", initial=_far(PS), config=SWAP)
    assert v.kind == "swap" and "less the task sold" in v.message


@planted("swap_split")
def test_planted_swap_buyer_charging_for_what_it_gives_back_is_a_swap_split_violation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A buyer that takes a swap proposal but asks a price for the task it gives back (its return award must
    be a mandatory one at price 0) is reported at the take."""
    honest = RoboTrader.send_award

    def charges(self: RoboTrader, rec: Any, buyer: str, task: str, price: float, *rest: Any, **kw: Any) -> Award:
        return honest(self, rec, buyer, task, 1.0 if kw.get("answers") else price, *rest, **kw)

    monkeypatch.setattr(RoboTrader, "send_award", charges)
    v = _first(PS, "otnorm", initial=_far(PS), config=SWAP)
    assert v.kind == "swap_split" and "return award" in v.message


@planted("pair_bid")
def test_planted_pair_proposal_to_a_call_that_invited_none_is_a_pair_bid_violation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A bidder that proposes a pair contract whatever the call invited is reported."""
    monkeypatch.setattr(pairs.PairContract, "price", lambda self, trader, call, quote: {
        "pairs": ((tuple(call.tasks), trader.holdings(), trader.epsilon),)})  # fmt: skip
    v = _first(P, "otnorm", initial=_far(P))
    assert v.kind == "pair_bid" and "invited none" in v.message


@planted("epsilon")
def test_planted_pair_proposal_that_changes_nothing_is_an_epsilon_violation(monkeypatch: pytest.MonkeyPatch) -> None:
    """A bidder proposing the split that leaves both routes as they are, priced right (its cost change 0 +
    epsilon), proposes a contract that does not lower the cost by more than epsilon."""
    honest = pairs.PairContract.price

    def idle(self: pairs.PairContract, trader: RoboTrader, call: CallForBids, quote: Any) -> dict[str, Any]:
        if not call.pairs:
            return honest(self, trader, call, quote)
        return {"pairs": ((tuple(call.tasks), trader.holdings(), trader.epsilon),)}

    monkeypatch.setattr(pairs.PairContract, "price", idle)
    v = _first(P, "otnorm", initial=_far(P), config=dataclasses.replace(FAST, contracts="pair"))
    assert v.kind == "epsilon" and "pair proposal" in v.message


PAIR = dataclasses.replace(FAST, contracts="pair")


@planted("pair")
def test_planted_pair_sale_short_of_a_task_is_a_pair_violation(monkeypatch: pytest.MonkeyPatch) -> None:
    """A seller that sells a pair proposal but asks back one task less than it moves is reported at its sale."""
    honest = RoboTrader.send_award

    def short(self: RoboTrader, rec: Any, buyer: str, task: str, price: float, bundle: tuple[str, ...] = (),
              **kw: Any) -> Award:  # fmt: skip
        if kw.get("route") and kw.get("exchange"):
            kw["exchange"] = kw["exchange"][1:]
        return honest(self, rec, buyer, task, price, bundle, **kw)

    monkeypatch.setattr(RoboTrader, "send_award", short)
    v = _first(P3, "otnorm", initial=_far(P3), config=PAIR)
    assert v.kind == "pair" and "is not a proposal" in v.message


@planted("pair_split")
def test_planted_pair_buyer_without_its_return_award_is_a_pair_split_violation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A buyer that adopts a pair proposal's route but never sends back what it gives up is reported."""
    honest = RoboTrader.send_award

    def forgets(self: RoboTrader, rec: Any, buyer: str, task: str, price: float, *rest: Any, **kw: Any) -> Any:
        return None if kw.get("answers") else honest(self, rec, buyer, task, price, *rest, **kw)

    monkeypatch.setattr(RoboTrader, "send_award", forgets)
    v = _first(P3, "otnorm", initial=_far(P3), config=PAIR)
    assert v.kind == "pair_split" and "return award None" in v.message


# ------------------------------------------------------------ plans (verify.check_plan, verify_plan)
Q = Problem((Rover("r1", 0, 0, instruments=frozenset({"drill"})), Rover("r2", 5, 0, instruments=frozenset())),
            (Task("a", 3, 4), Task("b", 6, 0), Task("d", 1, 1, instrument="drill")), name="q")  # fmt: skip
GOOD = {"r1": ["d", "a"], "r2": ["b"]}


@pytest.mark.parametrize(
    ("kind", "routes", "extra"),
    [
        ("missing_task", {"r1": ["d"], "r2": ["b"]}, None),
        ("duplicate_task", {"r1": ["d", "a"], "r2": ["b", "a"]}, None),
        ("unknown_task", {"r1": ["d", "a", "zz"], "r2": ["b"]}, None),
        ("unknown_rover", {**GOOD, "r9": []}, None),
        ("instrument", {"r1": ["a"], "r2": ["b", "d"]}, None),
        ("claimed_cost", GOOD, {"claimed_cost": 1.0}),
    ],
)
@planted("missing_task", "duplicate_task", "unknown_task", "unknown_rover", "instrument", "claimed_cost")
def test_planted_broken_plan_is_reported_by_its_kind_alone(kind: str, routes: dict[str, list[str]], extra: Any) -> None:
    """A valid plan broken in one way (a task left out, done twice, unknown; an unknown rover; a task given to a
    rover without its instrument; a false claimed cost) is reported by exactly that kind."""
    assert check_plan(Q, Plan(GOOD), {"claimed_cost": Plan(GOOD).cost(Q)}) == []
    assert [v.kind for v in check_plan(Q, Plan(routes), extra)] == [kind]


@planted("unassignable")
def test_planted_task_no_rover_can_do_is_reported_as_unassignable() -> None:
    """A problem with a task no rover can do: a plan of everything else reports only that task, as unassignable."""
    p = Problem(Q.rovers, (*Q.tasks, Task("x", 2, 2, instrument="laser")))
    assert [(v.kind, v.task) for v in check_plan(p, Plan(GOOD))] == [("unassignable", "x")]


QC = Problem(
    (
        Rover("r1", 0, 0, instruments=frozenset({"drill"}), shift=(0, 30), end="return", capacity=2),
        Rover("r2", 5, 0, shift=(0, 10), end="return", capacity=2),
    ),
    (Task("a", 3, 4, window=(0, 20), demand=1), Task("b", 6, 0, demand=1),
     Task("d", 1, 1, instrument="drill", window=(0, 5), demand=1)),
    name="qc",
)  # fmt: skip
GOOD_C = {"r1": ["d", "a"], "r2": ["b"]}


@pytest.mark.parametrize(
    ("kind", "routes", "extra"),
    [
        ("window", {"r1": ["a", "d"], "r2": ["b"]}, None),
        ("shift", {"r1": ["d"], "r2": ["a", "b"]}, None),
        ("capacity", {"r1": ["d", "a", "b"], "r2": []}, None),
        ("wrong_end", GOOD_C, {"ends": {"r1": "open", "r2": "return"}}),
    ],
)
@planted("window", "shift", "capacity", "wrong_end")
def test_planted_constrained_plan_broken_is_reported_by_its_kind_alone(
    kind: str, routes: dict[str, list[str]], extra: Any
) -> None:
    """A valid constrained plan broken in one way (a window missed, a shift overrun, a capacity exceeded, a
    wrong end point claimed) is reported by exactly that kind."""
    assert check_plan(QC, Plan(GOOD_C), {"ends": {"r1": "return"}, "claimed_cost": Plan(GOOD_C).cost(QC)}) == []
    assert [v.kind for v in check_plan(QC, Plan(routes), extra)] == [kind]


@planted("infeasible")
def test_planted_task_over_every_capacity_is_reported_as_infeasible() -> None:
    """A task whose demand exceeds every capacity, or whose window no rover can reach, is infeasible, named."""
    heavy = Problem(QC.rovers, (*QC.tasks, Task("e", 2, 2, demand=3)))
    assert [(v.kind, v.task) for v in check_plan(heavy, Plan(GOOD_C))] == [("infeasible", "e")]
    early = Problem(QC.rovers, (*QC.tasks, Task("f", 40, 0, window=(0, 10))))
    v = check_plan(early, Plan(GOOD_C))
    assert [(x.kind, x.task) for x in v] == [("infeasible", "f")] and "window's close (10 s)" in v[0].message


@planted("scenario")
def test_planted_plan_of_another_scenario_is_a_scenario_violation_under_strict() -> None:
    """A plan whose scenario key names another scenario is a violation under strict, a warning otherwise."""
    extra = {"scenario": "mars-0"}
    assert [v.kind for v in verify_plan(Q, Plan(GOOD), extra, strict=True).violations] == ["scenario"]
    lax = verify_plan(Q, Plan(GOOD), extra)
    assert lax.valid and lax.warnings


# ------------------------------------------------------------ certificates
@planted("certificate")
def test_planted_invalid_plan_cheaper_than_the_bound_is_not_certified() -> None:
    """A plan that leaves a task out costs less than the optimum: its certificate says it is invalid, not
    optimal, and gets no gap (issue 23: it is no plan of the problem; its cost is shown undercutting the bound)."""
    full = certify(Q, Plan(GOOD), exact=False)
    short = certify(Q, Plan({"r1": ["d"], "r2": ["b"]}), exact=False)
    assert full.valid and short.cost is not None and short.bound == full.bound
    assert not short.valid and not short.proven_optimal and short.cost < short.bound
    assert short.gap is None


def test_the_certificate_budget_defaults_to_ten_seconds() -> None:
    """certify's documented default wall budget is 10 s (the budget the CLI's --certify uses unless told)."""
    assert inspect.signature(certify).parameters["time_limit"].default == 10.0


# ------------------------------------------------------------ mission reports against traces
HEAD = ('{"schema":"marsmarket-trace","version":2,"mission":{"pose_rate":1.0},'
        '"scenario":{"rovers":[{"id":"r1"},{"id":"r2"}],"tasks":[{"id":"a"},{"id":"b"}]}}')  # fmt: skip
BOTH = {"r1": [0.0, 0.0, 0.0], "r2": [5.0, 0.0, 0.0]}  # pose lines: x, y, heading of each live rover
EVENTS: list[dict[str, Any]] = [
    {"t": 0.0, "event": "route", "rover": "r1", "tasks": ["a"], "cost": 2.0},
    {"t": 0.0, "event": "route", "rover": "r2", "tasks": ["b"], "cost": 3.0},
    {"t": 0.0, "event": "quiescent", "auctions": 2, "cost": 5.0},
    {"t": 0.0, "event": "pose", "rovers": BOTH},
    {"t": 1.0, "event": "complete", "rover": "r1", "task": "a"},
    {"t": 1.0, "event": "pose", "rovers": BOTH},
    {"t": 1.5, "event": "done", "rover": "r1", "task": "a"},
    {"t": 2.0, "event": "complete", "rover": "r2", "task": "b"},
    {"t": 2.0, "event": "pose", "rovers": BOTH},
    {"t": 2.5, "event": "done", "rover": "r2", "task": "b"},
]
REPORT: dict[str, Any] = {"completed": {"r1": ["a"], "r2": ["b"]}, "lost_tasks": [], "unfinished": [], "deaths": []}


def _check(report: Mapping[str, Any], events: Sequence[Mapping[str, Any]]) -> list[str]:
    import json

    lines = [HEAD, *(json.dumps({**e, "seq": i}) for i, e in enumerate(events))]
    return [v.kind for v in check_trace(report, parse_trace(lines))]


def _without(i: int) -> list[dict[str, Any]]:
    return EVENTS[:i] + EVENTS[i + 1 :]


@pytest.mark.parametrize(
    ("kind", "report", "events"),
    [
        ("double_credit", {**REPORT, "completed": {"r1": ["a", "a"], "r2": ["b"]}}, EVENTS),
        ("task_state", {**REPORT, "unfinished": ["b"]}, EVENTS),
        ("no_trace", REPORT, _without(7)),  # b's completion is not in the trace
        ("trace_rover", REPORT, [*EVENTS[:6], {**EVENTS[6], "rover": "r2"}, *EVENTS[7:]]),
        ("trace_complete", {**REPORT, "completed": {"r1": ["a"]}, "lost_tasks": ["b"]}, EVENTS),
        ("deaths", {**REPORT, "deaths": ["r2"]}, EVENTS),
        ("pose_rate", REPORT, [*EVENTS[:5], {**EVENTS[5], "t": 1.25}, *EVENTS[6:]]),
        ("pose_rovers", REPORT, [*EVENTS[:5], {**EVENTS[5], "rovers": {"r1": [0.0, 0.0, 0.0]}}, *EVENTS[6:]]),
        ("route_cost", REPORT, [{**EVENTS[0], "cost": 2.5}, *EVENTS[1:]]),
    ],
)
@planted("double_credit", "task_state", "no_trace", "trace_rover", "trace_complete", "deaths", "pose_rate",
         "pose_rovers", "route_cost")  # fmt: skip
def test_planted_mission_report_or_trace_broken_is_reported_by_its_kind_alone(
    kind: str, report: dict[str, Any], events: list[dict[str, Any]]
) -> None:
    """An agreeing report and trace broken in one way (a task credited twice, in two states, credited with no
    completion, learned of another rover, completed but not counted; a death not in the trace; a pose line off
    the grid or not of the live rovers; routes not adding up to the plan) is reported by exactly that kind."""
    assert _check(REPORT, EVENTS) == []
    assert _check(report, events) == [kind]


# ------------------------------------------------------------ every kind has its planted case
def _emitted_kinds() -> set[str]:
    """Every violation kind a check of the verify package can report, read from its source: the first argument
    of each ``Violation(...)`` and monitor ``_report(...)``, and the plan kinds."""
    kinds = set(PLAN_KINDS)
    for path in sorted(Path(verify_package.__file__).parent.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.Call):
                continue
            name = getattr(node.func, "id", getattr(node.func, "attr", None))
            if name not in ("Violation", "_report"):
                continue
            first = node.args[0] if node.args else next((k.value for k in node.keywords if k.arg == "kind"), None)
            if isinstance(first, ast.Constant) and isinstance(first.value, str):
                kinds.add(first.value)
            else:  # only the monitor's own plumbing passes a kind through
                assert path.name == "invariants.py", f"{path.name}:{node.lineno}: a kind that is not a literal"
    return kinds


def test_every_kind_the_checks_emit_has_a_planted_case() -> None:
    """Each violation kind the monitor, the plan check and the mission check can report has a planted test in
    this module, and no planted test names a kind nothing reports."""
    marked = {k for f in globals().values() if callable(f) for k in getattr(f, "planted_kinds", ())}
    emitted = _emitted_kinds()
    assert len(emitted) > 40
    assert sorted(emitted - marked) == [], "kinds without a planted case"
    assert sorted(marked - emitted - {"certificate"}) == [], "planted cases of kinds no check reports"
