"""Tests of swap contracts in the market (marsmarket.market.swaps, the traders' swap rules)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from marsmarket.bus.sim import Faults
from marsmarket.market import MarketConfig, MarketSession
from marsmarket.market.disclosure import SellerView, seller_view
from marsmarket.market.messages import Award, AwardAck, AwardReject, Bid, CallForBids
from marsmarket.market.swaps import SWAP_OFFERS, best_swap, swap_offers
from marsmarket.problem import Problem
from marsmarket.scenarios import mars
from marsmarket.scheduling import scheduler as sched
from marsmarket.scheduling.scheduler import Scheduler
from marsmarket.verify.invariants import MarketInvariants
from marsmarket.verify.knowledge import told
from marsmarket.verify.state import route_of
from marsmarket.verify.swap_checks import brute_exchange_cost


def _learned(scheduler: Scheduler, problem: Problem, call: CallForBids) -> CallForBids:
    """``call`` with its tasks' data, told to the bidder's scheduler as its trader would on receiving it."""
    call = told(problem, call)
    scheduler.atlas.learn(call.info)
    return call


def _view(scheduler: Scheduler, call: CallForBids) -> SellerView | None:
    """The seller as a bidder sees it from the call's disclosure (what its trader's ``seller_view`` gives)."""
    return None if call.seller is None else seller_view(scheduler.atlas, call.seller)


SWAP = MarketConfig(contracts="swap")
#: A field and placement where only a swap improves the plan (found by search, checked below).
FIELD = mars(2, rocks=4, rovers=2)
PLACED = {"r1": ["rock-01", "rock-02"], "r2": ["rock-03", "rock-04"]}


def test_only_a_swap_improves_the_planted_placement() -> None:
    """The paper's single trades leave the planted placement dearer than a market with swaps makes it."""
    paper = MarketSession(FIELD, "otnorm", 1, initial=PLACED).run()
    mon = MarketInvariants(strict=True)
    swap = MarketSession(FIELD, "otnorm", 1, config=SWAP, initial=PLACED, monitor=mon).run()
    assert swap.quiescent and swap.cost() < paper.cost() - 1.0
    assert mon.stats["swap_takes"] == mon.stats["swap_returns"] == 1 and not mon.violations


def test_swap_offers_are_bounded_and_priced_at_the_bidders_exact_exchange_cost() -> None:
    """Each offer asks the bidder's own exchange cost + epsilon; at most SWAP_OFFERS of them, best first."""
    s = MarketSession(mars(0, rocks=20, rovers=2), "otnorm", 1, config=SWAP)
    s.run()
    a, b = s.robots
    call = told(s.problem, CallForBids(1, a.name, a.holdings(), 1e9, swaps=True, seller=a.disclosure()))
    offers = swap_offers(b.scheduler, _learned(b.scheduler, s.problem, call), _view(b.scheduler, call), 0.5, limit=100)
    few = swap_offers(b.scheduler, _learned(b.scheduler, s.problem, call), _view(b.scheduler, call), 0.5)
    assert len(few) <= SWAP_OFFERS and few == offers[: len(few)]
    p, kb = s.problem, s.problem.rover_index[b.name]
    for task, give, price in offers:
        exact = brute_exchange_cost(p, kb, route_of(s, b), p.task_index[give], p.task_index[task])
        assert price == pytest.approx(exact + 0.5, abs=1e-9)


def test_a_call_without_the_swap_flag_gets_no_offers() -> None:
    """Swaps are offered only when the auctioneer invites them (the paper's calls never do)."""
    s = MarketSession(FIELD, "otnorm", 1, initial=PLACED)
    a, b = s.robots
    assert (
        swap_offers(
            b.scheduler,
            _learned(
                b.scheduler,
                s.problem,
                told(s.problem, CallForBids(1, a.name, a.holdings(), 9.0, seller=a.disclosure())),
            ),
            _view(b.scheduler, told(s.problem, CallForBids(1, a.name, a.holdings(), 9.0, seller=a.disclosure()))),
            0.01,
        )
        == ()
    )


def test_a_responder_that_no_longer_holds_the_task_refuses_the_whole_swap() -> None:
    """A proposal naming a task the responder does not hold is refused: nothing moves, copies refused too."""
    s = MarketSession(FIELD, "otnorm", 1, config=SWAP, initial=PLACED)
    b = s.robots[1]
    sent: list[object] = []
    b.send = lambda to, msg: sent.append(msg)  # type: ignore[method-assign]
    before = b.scheduler.route
    proposal = told(s.problem, Award("r1#9", 1, "r1", b.name, "rock-01", 1e6, exchange=("rock-02",)))  # rock-02 is r1's
    b.on_award(proposal)
    b.on_award(proposal)
    assert b.scheduler.route == before and not b.outbox
    assert [type(m) for m in sent] == [AwardReject, AwardReject]


def test_a_responder_refuses_a_swap_for_a_task_it_gave_back() -> None:
    """A task a rover gave back (it cannot do it after all) is never taken again, not even in a swap that pays."""
    s = MarketSession(FIELD, "otnorm", 1, config=SWAP, initial=PLACED)
    b = s.robots[1]
    sent: list[object] = []
    b.send = lambda to, msg: sent.append(msg)  # type: ignore[method-assign]
    b.refuses.add("rock-01")
    before = b.scheduler.route
    b.on_award(told(s.problem, Award("r1#9", 1, "r1", b.name, "rock-01", 1e6, exchange=("rock-03",))))
    assert b.scheduler.route == before and not b.outbox and [type(m) for m in sent] == [AwardReject]


def test_a_responder_takes_a_swap_in_one_step_and_answers_copies_alike() -> None:
    """Taken: the task given back leaves the route as the other arrives, in one return award; copies are acked."""
    s = MarketSession(FIELD, "otnorm", 1, config=SWAP, initial=PLACED)
    b = s.robots[1]
    sent: list[object] = []
    b.send = lambda to, msg: sent.append(msg)  # type: ignore[method-assign]
    index = s.problem.task_index
    price = float(b.scheduler.exchange_costs(index["rock-03"], np.array([index["rock-01"]]))[0]) + SWAP.epsilon
    proposal = told(s.problem, Award("r1#9", 1, "r1", b.name, "rock-01", price, exchange=("rock-03",)))
    b.on_award(proposal)
    b.on_award(proposal)
    assert sorted(b.holdings()) == ["rock-01", "rock-04"]
    (back,) = b.outbox.values()
    assert (back.buyer, back.task, back.mandatory, back.answers, back.price) == ("r1", "rock-03", True, "r1#9", 0.0)
    assert [type(m) for m in sent] == [Award, AwardAck, AwardAck]


def test_a_trader_locked_on_a_swap_sells_bids_and_takes_nothing_else() -> None:
    """While its swap waits for the task back, a trader offers nothing and refuses other awards; the return
    award is taken and unlocks it."""
    s = MarketSession(FIELD, "otnorm", 1, config=SWAP, initial=PLACED)
    a = s.robots[0]
    sent: list[object] = []
    a.send = lambda to, msg: sent.append(msg)  # type: ignore[method-assign]
    a.scheduler.release(s.problem.task_index["rock-01"])
    a.awaiting["r1#1"] = ("r2", ("rock-03",), (), ())
    assert a.locked() and a.sell_now() == ()
    a.on_award(told(s.problem, Award("r2#5", 1, "r2", a.name, "rock-04", 1e6)))
    assert isinstance(sent[-1], AwardReject) and "rock-04" not in a.holdings()
    a.on_award(told(s.problem, Award("r2#6", 0, "r2", a.name, "rock-03", 0.0, mandatory=True, answers="r1#1")))
    assert isinstance(sent[-1], AwardAck) and "rock-03" in a.holdings() and not a.locked() and a.dirty


@pytest.mark.parametrize(("sync", "seed"), [("round-robin", 0), ("round-robin", 1), ("async", 2), ("async", 3)])
def test_swaps_are_all_or_nothing_under_loss_duplication_and_reordering(sync: str, seed: int) -> None:
    """30 % loss, 30 % duplication, reordering: every task held once, swaps whole, every trade lowers the cost."""
    mon = MarketInvariants(strict=True)
    faults = Faults(loss=0.3, duplicate=0.3, reorder=True, seed=seed)
    cfg = MarketConfig(contracts="all", sync=sync)
    res = MarketSession(mars(seed, rocks=14, rovers=3), "otnorm", 3, seed, config=cfg, faults=faults, monitor=mon).run()
    assert res.quiescent and not res.pending and not mon.violations


def test_swaps_are_taken_at_mapa_3_and_every_invariant_holds() -> None:
    """On a 20 x 4 field at MAPA 3 the market makes swaps; the strict monitor finds nothing."""
    mon = MarketInvariants(strict=True)
    res = MarketSession(mars(1, rocks=20, rovers=4), "otnorm", 3, 1, config=SWAP, monitor=mon).run()
    assert res.quiescent and mon.stats["swap_returns"] > 0 and not mon.violations


def test_paper_rules_make_no_swaps() -> None:
    """With the defaults no call invites swaps, no bid offers one, no award names one."""
    s = MarketSession(mars(0, rocks=20, rovers=4), "otnorm", 3, keep_records=True)
    s.run()
    assert s.records and not any(r.swaps or any(b.swaps for b in r.bids.values()) for r in s.records)
    assert all(not a.exchange and not a.answers for r in s.records for a in r.awards)


def test_a_responder_taking_only_half_a_swap_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """A planted scheduler whose exchange only inserts (keeping the task it should give) is caught."""

    def half(self, out, task):  # type: ignore[no-untyped-def]
        self.add(task)

    monkeypatch.setattr(sched._RouteScheduler, "exchange", half)
    mon = MarketInvariants()
    MarketSession(FIELD, "otnorm", 1, config=SWAP, initial=PLACED, monitor=mon).run()
    assert "swap_split" in {v.kind for v in mon.violations}


def test_swap_offers_without_epsilon_are_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """Bidders asking less than their exchange cost + epsilon are caught at their bid."""
    real = sched._RouteScheduler.exchange_table

    def cheap(self, tasks):  # type: ignore[no-untyped-def]
        return np.asarray(real(self, tasks)) - 1.0

    monkeypatch.setattr(sched._RouteScheduler, "exchange_table", cheap)
    mon = MarketInvariants()
    MarketSession(FIELD, "otnorm", 1, config=SWAP, initial=PLACED, monitor=mon).run()
    assert "bid_price" in {v.kind for v in mon.violations}


def test_swap_contracts_run_the_same_over_a_wire_format() -> None:
    """Over a bus that sends only bytes, swap contracts give the same plan as in process."""
    from marsmarket.bus.codec import JsonCodec
    from marsmarket.market.messages import WIRE_TYPES

    p = mars(0, rocks=20, rovers=4)
    cfg = MarketConfig(contracts="all")
    plain = MarketSession(p, "otnorm", 3, config=cfg).run()
    wired = MarketSession(p, "otnorm", 3, config=cfg, codec=JsonCodec(WIRE_TYPES)).run()
    assert wired.plan == plain.plan and wired.quiescent


def test_a_lock_survives_a_journal_round_trip() -> None:
    """What a proposer waits for is stable storage: a trader recovered from its journal is still locked."""
    s = MarketSession(FIELD, "otnorm", 1, config=SWAP, initial=PLACED)
    a = s.robots[0]
    a.scheduler.release(s.problem.task_index["rock-01"])
    a.awaiting["r1#1"] = ("r2", ("rock-03",), (), ())
    fresh = MarketSession(FIELD, "otnorm", 1, config=SWAP).robots[0]
    fresh.recover(a.stable())
    assert fresh.awaiting == {"r1#1": ("r2", ("rock-03",), (), ())} and fresh.locked()
    assert sorted(fresh.holdings()) == ["rock-02"]


def test_a_refused_swap_gives_the_proposer_its_task_back_and_unlocks_it() -> None:
    """A proposal the responder refuses: the proposer holds its task again, refunded, and is no longer locked
    (it sells and takes awards again)."""
    from marsmarket.bus.base import Envelope

    s = MarketSession(FIELD, "otnorm", 1, config=SWAP, initial=PLACED)
    a = s.robots[0]
    a.scheduler.release(s.problem.task_index["rock-01"])
    proposal = a.send_award(None, "r2", "rock-01", 5.0, exchange=("rock-03",))
    a.awaiting[proposal.award] = ("r2", ("rock-03",), (), ())
    assert a.locked() and a.sell_now() == ()
    a.receive(Envelope(0, "r2", a.name, AwardReject(proposal.award, "r2", a.name, "rock-01"), 0.0, 0.0))
    assert sorted(a.holdings()) == ["rock-01", "rock-02"] and not a.outbox and s.ledger.balanced()
    assert not a.locked() and sorted(a.sell_now()) == ["rock-01", "rock-02"]


def _interleaved() -> MarketSession:
    """Two rovers holding every other rock of a 12-rock field (many exchanges gain, some by little)."""
    p = mars(0, rocks=12, rovers=2)
    ids = [t.id for t in p.tasks]
    return MarketSession(p, "otnorm", 1, config=SWAP, initial={"r1": ids[::2], "r2": ids[1::2]})


@pytest.mark.parametrize("epsilon", [0.01, 1.0, 5.0, 40.0])
def test_every_swap_offer_is_estimated_to_gain_more_than_epsilon(epsilon: float) -> None:
    """Each offer's exchange, both sides priced on the routes as the call announced them, lowers the two
    routes' cost by more than epsilon: ``d_A + d_B + epsilon < 0``."""
    s = _interleaved()
    a, b = s.robots
    p = s.problem
    ka, kb, index = p.rover_index[a.name], p.rover_index[b.name], p.task_index
    route_a = [index[t] for t in a.holdings()]
    offers = swap_offers(
        b.scheduler,
        _learned(
            b.scheduler,
            p,
            told(s.problem, CallForBids(1, a.name, a.holdings(), 1e9, swaps=True, seller=a.disclosure())),
        ),
        _view(
            b.scheduler, told(s.problem, CallForBids(1, a.name, a.holdings(), 1e9, swaps=True, seller=a.disclosure()))
        ),
        epsilon,
        limit=1000,
    )
    assert offers
    for task, give, _ in offers:
        d_a = brute_exchange_cost(p, ka, route_a, index[task], index[give])
        d_b = brute_exchange_cost(p, kb, route_of(s, b), index[give], index[task])
        assert d_a + d_b + epsilon < 1e-9


def test_a_call_that_lists_a_task_twice_gets_no_swap_offers() -> None:
    """A call whose announced route names a task twice is no route: no exchange is priced on it."""
    s = _interleaved()
    a, b = s.robots
    route = a.holdings()
    assert swap_offers(
        b.scheduler,
        _learned(
            b.scheduler,
            s.problem,
            told(s.problem, CallForBids(1, a.name, route, 1e9, swaps=True, seller=a.disclosure())),
        ),
        _view(b.scheduler, told(s.problem, CallForBids(1, a.name, route, 1e9, swaps=True, seller=a.disclosure()))),
        50.0,
    )
    twice = (*route, route[0])
    assert (
        swap_offers(
            b.scheduler,
            _learned(
                b.scheduler,
                s.problem,
                told(s.problem, CallForBids(1, a.name, twice, 1e9, swaps=True, seller=a.disclosure())),
            ),
            _view(b.scheduler, told(s.problem, CallForBids(1, a.name, twice, 1e9, swaps=True, seller=a.disclosure()))),
            50.0,
        )
        == ()
    )


half = st.integers(-8, 8).map(lambda v: v / 2)  # small prices: profits of 0.5 and 1 are common
swap_entry = st.tuples(st.sampled_from("abc"), st.sampled_from("xyz"), half)


@given(
    st.dictionaries(st.sampled_from(["r1", "r2", "r3"]), st.lists(swap_entry, max_size=4)),
    st.dictionaries(st.tuples(st.sampled_from("abc"), st.sampled_from("xyz")), half),
    st.sets(st.sampled_from("abc")),
)
@example({"r1": [("a", "x", 1.0)]}, {("a", "x"): -1.5}, {"a"})  # a profit of half a second still sells
def test_best_swap_is_the_most_profitable_offer_on_a_held_task(raw: dict, side: dict, held: set) -> None:  # type: ignore[type-arg]
    """best_swap picks the largest profit -(price + d_A) > 0 over offers on held tasks with a known side
    (ties: task, give, bidder); none when no offer gains (brute force agrees)."""
    bids = {b: Bid(1, b, (), swaps=tuple(v)) for b, v in raw.items()}
    best = best_swap(bids, held, side)
    gains = [
        (-(price + side[task, give]), task, give, b, price)
        for b, v in raw.items() for task, give, price in v if task in held and (task, give) in side
    ]  # fmt: skip
    gains = [g for g in gains if g[0] > 0]
    if not gains:
        assert best is None
        return
    top = min(gains, key=lambda g: (-g[0], g[1], g[2], g[3]))
    assert best == (top[3], top[1], top[2], top[4], top[0])


def test_a_swap_offer_naming_a_task_the_seller_never_heard_of_is_ignored() -> None:
    """A seller weighing the swap offers of an auction passes over one that would give it a task it knows
    nothing of (it cannot price its side), and still sells the sound offer beside it."""
    from marsmarket.market.protocol import AuctionRecord
    from marsmarket.market.swaps import SWAP

    p = mars(3, rocks=6, rovers=2)
    s = MarketSession(p, "otnorm", 1, config=MarketConfig(contracts="swap"))
    seller = s.robots[0]
    seller.learn(p.tasks, None)
    seller.scheduler.add(0)
    task, give = p.tasks[0].id, p.tasks[1].id
    bid = Bid(1, "r2", (), swaps=((task, "no-such-rock", -1e6), (task, give, -1e6)))
    rec = AuctionRecord(1, seller.name, 0.0, 8.0, (task,), bids={"r2": bid}, swaps=True)
    sale = SWAP.best(seller, rec)
    assert sale is not None and sale.terms[:3] == ("r2", task, give)
