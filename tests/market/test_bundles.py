"""Tests of bundle contracts in the market (marsmarket.market.bundles, the traders' bundle rules)."""

from __future__ import annotations

import numpy as np
import pytest

from marsmarket.bus.sim import Faults
from marsmarket.market import MarketConfig, MarketSession
from marsmarket.market.bundles import PAIR_POOL, TRIPLE_POOL, adjacent_pairs, bundle_prices, own_bundles
from marsmarket.market.messages import Award, AwardReject, Bid
from marsmarket.problem import Problem, Rover, Task
from marsmarket.scenarios import mars
from marsmarket.scheduling import scheduler as sched
from marsmarket.scheduling.atlas import Atlas
from marsmarket.verify.invariants import MarketInvariants
from marsmarket.verify.knowledge import told

BOTH = MarketConfig(clearing="combinatorial", contracts="bundle")


def test_a_bidder_forms_a_bounded_number_of_bundles() -> None:
    """Own bundles come from the few cheapest tasks only, whatever the offer's size."""
    assert len(own_bundles(list(range(50)), 3)) == 15 + 4 == len(own_bundles(list(range(PAIR_POOL)), 3))
    assert max(b for bundle in own_bundles(list(range(50)), 3) for b in bundle) == PAIR_POOL - 1
    assert len(own_bundles(list(range(TRIPLE_POOL)), 2)) == 6 and own_bundles([1, 2], 1) == []


def test_a_bundle_the_rover_cannot_do_is_left_out_of_its_prices() -> None:
    """A bundle with a task needing an instrument the bidder lacks gets no price; the others get their
    insertion cost plus epsilon, named by task id."""
    p = Problem((Rover("r", 0.0, 0.0, instruments=frozenset()),), (Task("a", 3.0, 0.0), Task("b", 4.0, 0.0),
                Task("d", 5.0, 0.0, instrument="drill")))  # fmt: skip
    s = sched.make_scheduler(sched.SchedulerSpec("insertion"), Atlas.of(p, 0), np.random.default_rng(0))
    got = bundle_prices(s, [(0, 1), (1, 2), (0, 2)], 0.5, ["a", "b", "d"])
    assert [ids for ids, _ in got] == [("a", "b")]
    assert got[0][1] == pytest.approx(s.bundle_costs([(0, 1)])[0] + 0.5)
    assert bundle_prices(s, [], 0.5, ["a", "b", "d"]) == ()


def test_adjacent_pairs_include_the_tail_and_skip_unsellable_tasks() -> None:
    """Offered bundles are neighbours on the route, the last pair included."""
    assert adjacent_pairs(("a", "b", "c"), ("a", "b", "c"))[-1] == ("b", "c")
    assert adjacent_pairs(("a", "b", "c"), ("a", "c")) == ()


@pytest.mark.parametrize("mapa", [3, 6])
def test_combinatorial_clearing_awards_bundles_and_every_trade_lowers_cost(mapa: int) -> None:
    """At MAPA > 1 some OpTrader awards are bundles; every invariant holds (strict monitor)."""
    mon = MarketInvariants(strict=True)
    res = MarketSession(mars(0, rocks=20, rovers=4), "otnorm", mapa, config=BOTH, monitor=mon).run()
    assert res.quiescent and mon.stats["bundle_takes"] > 0 and not mon.violations


def test_paper_rules_make_no_bundles() -> None:
    """With the defaults no call invites bundles, no bid carries one, no award moves one."""
    s = MarketSession(mars(0, rocks=20, rovers=4), "otnorm", 6, keep_records=True)
    s.run()
    recs = s.records
    assert recs and all(not r.bundles and not any(b.bundles for b in r.bids.values()) for r in recs)
    assert all(not a.bundle for r in recs for a in r.awards)


@pytest.mark.parametrize("seed", range(4))
def test_bundles_move_whole_under_loss_duplication_and_reordering(seed: int) -> None:
    """30 % loss, 30 % duplication, reordering: every task held once, bundles all or nothing, trades lower cost."""
    mon = MarketInvariants(strict=True)
    faults = Faults(loss=0.3, duplicate=0.3, reorder=True, seed=seed)
    res = MarketSession(
        mars(seed, rocks=12, rovers=3), "otnorm", 3, seed, config=BOTH, faults=faults, monitor=mon
    ).run()
    assert res.quiescent and mon.stats["trades_not_lowering_travel"] == 0 and not mon.violations


def test_a_bundle_award_that_became_too_dear_is_refused_whole() -> None:
    """A buyer re-prices a bundle award on arrival; too dear, it takes none of it and answers a refusal."""
    s = MarketSession(mars(0, rocks=6, rovers=2), "nrta", 1, config=BOTH)
    buyer = s.robots[0]
    sent: list[object] = []
    buyer.send = lambda to, msg: sent.append(msg)  # type: ignore[method-assign]
    ids = [t.id for t in s.problem.tasks]
    buyer.on_award(told(s.problem, Award("op#99", 1, "op", buyer.name, ids[0], 0.001, bundle=(ids[1],))))
    assert buyer.scheduler.route == () and isinstance(sent[-1], AwardReject)
    buyer.on_award(told(s.problem, Award("op#99", 1, "op", buyer.name, ids[0], 0.001, bundle=(ids[1],))))  # a copy
    assert buyer.scheduler.route == () and isinstance(sent[-1], AwardReject)
    price = buyer.scheduler.bundle_cost([0, 1]) + BOTH.epsilon
    buyer.on_award(told(s.problem, Award("op#100", 1, "op", buyer.name, ids[0], price, bundle=(ids[1],))))
    assert sorted(buyer.scheduler.route) == [0, 1]


def test_a_buyer_taking_half_a_bundle_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """A planted scheduler that inserts only the first task of a bundle violates all-or-nothing."""

    def half(self, tasks):  # type: ignore[no-untyped-def]
        self.add(tasks[0])

    monkeypatch.setattr(sched._RouteScheduler, "add_bundle", half)
    mon = MarketInvariants()
    MarketSession(mars(0, rocks=20, rovers=4), "otnorm", 3, config=BOTH, monitor=mon).run()
    assert "bundle_split" in {v.kind for v in mon.violations}


def test_a_bundle_bid_without_epsilon_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """Bidders pricing bundles below one insertion + epsilon are caught at their bid."""
    real = sched._RouteScheduler.bundle_costs

    def cheap(self, bundles):  # type: ignore[no-untyped-def]
        return np.asarray(real(self, bundles)) - 1.0

    monkeypatch.setattr(sched._RouteScheduler, "bundle_costs", cheap)
    mon = MarketInvariants()
    MarketSession(mars(0, rocks=12, rovers=3), "nrta", 3, config=BOTH, monitor=mon).run()
    assert "bid_price" in {v.kind for v in mon.violations}


def test_bids_keep_their_bundles_apart_from_single_prices() -> None:
    """A bid's bundles are a separate field: the paper's single prices are unchanged by them."""
    b = Bid(1, "r1", (("a", 1.0),), ((("a", "b"), 2.0),))
    assert dict(b.prices) == {"a": 1.0} and dict(b.bundles) == {("a", "b"): 2.0}


def test_bundle_contracts_run_the_same_over_a_wire_format() -> None:
    """Over a bus that sends only bytes, bundle contracts give the same plan as in process."""
    from marsmarket.bus.codec import JsonCodec
    from marsmarket.market.messages import WIRE_TYPES

    p = mars(1, rocks=15, rovers=3)
    plain = MarketSession(p, "otnorm", 3, config=BOTH).run()
    wired = MarketSession(p, "otnorm", 3, config=BOTH, codec=JsonCodec(WIRE_TYPES)).run()
    assert wired.plan == plain.plan and wired.quiescent


def test_a_refused_bundle_of_three_comes_back_at_its_exact_joint_insertion() -> None:
    """A seller whose bundle of three tasks is refused puts all three back at once where together they cost
    least (the bundle's exact insertion cost), not one by one, which here costs more."""
    tasks = (Task("x", 7, 18), Task("y", 3, 10), Task("a", 0, 0), Task("b", 0, 20), Task("c", 17, 0))
    p = Problem((Rover("r1", 0, 0), Rover("r2", 50, 50)), tasks)
    config = MarketConfig(contracts="bundle", scheduler=sched.SchedulerSpec("insertion"))
    seller, twin = (MarketSession(p, "otnorm", 1, config=config).robots[0] for _ in range(2))
    for r in (seller, twin):
        r.learn(p.tasks, None)
        r.scheduler.add(0)
        r.scheduler.add(1)
    before = p.route_cost(0, list(seller.scheduler.route))
    joint = seller.scheduler.bundle_cost([2, 3, 4])
    seller.take_back(Award("r1#1", 1, "r1", "r2", "a", 30.0, bundle=("b", "c")))
    for j in (2, 3, 4):
        twin.scheduler.add(j)
    after = p.route_cost(0, list(seller.scheduler.route))
    assert sorted(seller.scheduler.route) == [0, 1, 2, 3, 4] and after - before == pytest.approx(joint)
    assert p.route_cost(0, list(twin.scheduler.route)) > after + 1.0
