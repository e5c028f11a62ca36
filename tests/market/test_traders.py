"""Tests of when traders auction (marsmarket.market.traders)."""

from __future__ import annotations

from itertools import pairwise

from marsmarket.market import MarketSession
from marsmarket.scenarios import mars


def test_time_before_the_market_opens_is_no_sign_of_a_lost_token() -> None:
    """A session started long after it was built runs one token: no two auctions overlap (in turns)."""
    p = mars(1031, rocks=3, rovers=2)
    s = MarketSession(p, "otnorm", 1, initial={"r1": ["rock-02", "rock-03"], "r2": ["rock-01"]}, keep_records=True)
    s.sim.run_until(500.0)  # the harness lets time pass before the first step
    res = s.run()
    spans = sorted((r.opened_at, r.closes_at) for r in s.records)
    assert res.quiescent and len(spans) > 1
    assert all(b[0] >= a[1] for a, b in pairwise(spans)), spans
    assert s.announced is not None and s.announced.epoch == 0  # never regenerated
