"""A task's data travels in the call that first brings it to a peer; a peer named a task it does not know asks."""

from __future__ import annotations

from collections import Counter
from typing import Any

from marsmarket.bus.codec import JsonCodec
from marsmarket.bus.sim import Faults
from marsmarket.market import MarketMonitor, MarketSession
from marsmarket.market.messages import WIRE_TYPES, Bid, CallForBids, Decline, TaskData, TaskQuery
from marsmarket.market.turns import OPTRADER
from marsmarket.scenarios import mars


class _Data(MarketMonitor):
    """Counts, per (recipient, task), the OpTrader's calls delivered with that task's data, and every delivery."""

    def __init__(self) -> None:
        self.op_data: Counter[tuple[str, str]] = Counter()
        self.delivered: list[Any] = []

    def on_message(self, session: MarketSession, env: Any) -> None:
        msg = env.message
        self.delivered.append(msg)
        if isinstance(msg, CallForBids) and msg.auctioneer == OPTRADER:
            self.op_data.update((env.recipient, t.id) for t in msg.info)


def test_without_faults_each_rover_gets_each_tasks_data_from_the_optrader_once() -> None:
    """On a fault-free bus every rover bids in the OpTrader's first call, so later calls carry no data to it:
    each rover is told each task exactly once by the OpTrader, and the plan is the one the bytes give."""
    p = mars(5, rocks=30, rovers=4)
    seen = _Data()
    res = MarketSession(p, "otnorm", 1, seed=5, monitor=seen).run()
    assert res.quiescent
    assert set(seen.op_data) == {(r.id, t.id) for r in p.rovers for t in p.tasks}
    assert set(seen.op_data.values()) == {1}
    wire = MarketSession(p, "otnorm", 1, seed=5, codec=JsonCodec(WIRE_TYPES)).run()
    assert (wire.plan, wire.auctions) == (res.plan, res.auctions)


def test_under_loss_a_rover_is_told_again_until_it_has_bid() -> None:
    """A lost call or a lost bid only means the data goes again with the next call: under 30 % loss every run
    ends with every task held, some rover is told a task twice, and no rover is ever named a task untold."""
    retold = 0
    for seed in range(4):
        p = mars(seed, rocks=20, rovers=3)
        seen = _Data()
        res = MarketSession(p, "otnorm", 1, seed=seed, monitor=seen, faults=Faults(loss=0.3, seed=seed)).run()
        assert sorted(t for r in res.plan.routes.values() for t in r) == sorted(t.id for t in p.tasks)
        assert not any(isinstance(m, TaskQuery) for m in seen.delivered)
        retold += sum(n > 1 for n in seen.op_data.values())
    assert retold > 0


def test_a_rover_named_tasks_it_does_not_know_asks_and_learns_them() -> None:
    """A call naming tasks without their data (as after a rover restarted from a journal that keeps only what
    it holds) makes the rover ask; the OpTrader answers with the data of the tasks it named, and the rover bids
    on them in the next call."""
    s = MarketSession(mars(0, rocks=6, rovers=2), "otnorm", 1, seed=0, monitor=(seen := _Data()))
    op, rover = s.op, s.robots[0]
    ids = op.holdings()
    op.told.call(1, ids)  # the OpTrader has named them in its call 1
    call = CallForBids(1, op.name, ids, 1e9, best=1)  # ...but this copy brings no data
    s.bus.send(op.name, rover.name, call)
    while s.sim.step():
        pass
    assert [type(m) for m in seen.delivered] == [CallForBids, Decline, TaskQuery, TaskData]  # it knows none: no bid
    assert rover.atlas.ids == list(ids)
    s.bus.send(op.name, rover.name, call)
    while s.sim.step():
        pass
    bid = seen.delivered[-1]
    assert isinstance(bid, Bid) and bid.bidder == rover.name and len(bid.prices) == 1


def test_an_auctioneer_tells_only_tasks_it_named_in_a_call() -> None:
    """A query for a task the auctioneer never offered gets no answer: asking is no way to learn the field."""
    s = MarketSession(mars(0, rocks=6, rovers=2), "otnorm", 1, seed=0, monitor=(seen := _Data()))
    rover = s.robots[0]
    s.bus.send(rover.name, OPTRADER, TaskQuery(rover.name, s.op.holdings()))
    while s.sim.step():
        pass
    assert [type(m) for m in seen.delivered] == [TaskQuery] and rover.atlas.n == 0
