"""Tests of marsmarket.market.optrader: what the OpTrader offers, at what reserve, and when it lets go."""

from __future__ import annotations

import math

import pytest

from marsmarket.market import OPTRADER, MarketConfig, MarketMonitor, MarketSession
from marsmarket.market.messages import CallForBids
from marsmarket.scenarios import mars


class _Auctions(MarketMonitor):
    """Every auction as it closes (auctioneer, record) and every first copy of a call for bids."""

    def __init__(self) -> None:
        self.closed: list[tuple[str, object]] = []
        self.calls: list[CallForBids] = []

    def on_auction_close(self, session, record) -> None:  # type: ignore[no-untyped-def]
        self.closed.append((record.auctioneer, record))

    def on_message(self, session, env) -> None:  # type: ignore[no-untyped-def]
        if env.copy == 0 and isinstance(env.message, CallForBids):
            self.calls.append(env.message)


@pytest.mark.parametrize(("mapa", "size"), [(1, 0), (2, 2), (3, 3), (5, 3)])
def test_combinatorial_calls_invite_bundles_of_up_to_mapa_tasks_and_at_most_three(mapa: int, size: int) -> None:
    """With combinatorial clearing the OpTrader invites bundle bids of min(3, MAPA) tasks (none at MAPA 1);
    with the paper's clearing, none."""
    mon = _Auctions()
    cfg = MarketConfig(clearing="combinatorial")
    MarketSession(mars(0, rocks=8, rovers=3), "otnorm", mapa, 0, config=cfg, monitor=mon).run()
    op_calls = [c for c in mon.calls if c.auctioneer == OPTRADER]
    assert op_calls and {c.bundle_size for c in op_calls} == {size}
    assert MarketSession(mars(0, rocks=8, rovers=3), "otnorm", mapa, 0).op.bundle_size() == 0


def test_the_optrader_sells_at_any_price() -> None:
    """Its auction records carry an infinite reserve for every task it offers (it keeps nothing back)."""
    mon = _Auctions()
    MarketSession(mars(0, rocks=8, rovers=3), "otnorm", 1, 0, monitor=mon).run()
    op_records = [rec for who, rec in mon.closed if who == OPTRADER]
    assert op_records
    for rec in op_records:
        assert set(rec.reserves) == set(rec.offered) and all(math.isinf(v) for v in rec.reserves.values())


@pytest.mark.parametrize("seed", [0, 1])
def test_in_otfirst_every_task_is_sold_before_the_robots_auction_any(seed: int) -> None:
    """OTfirst (round robin): the OpTrader keeps the turn until it has sold all it can; only then do the
    robots hold auctions."""
    mon = _Auctions()
    s = MarketSession(mars(seed, rocks=10, rovers=3), "otfirst", 1, seed, monitor=mon)
    assert s.run().quiescent
    who = [w for w, _ in mon.closed]
    first_robot = next(i for i, w in enumerate(who) if w != OPTRADER)
    sold_before = sum(len(rec.awards) for w, rec in mon.closed[:first_robot] if w == OPTRADER)  # type: ignore[attr-defined]
    assert sold_before == s.problem.n_tasks
