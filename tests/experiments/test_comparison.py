"""Tests of marsmarket.experiments.comparison."""

from __future__ import annotations

from marsmarket.experiments.comparison import compare
from marsmarket.scenarios import mars


def test_compare_puts_every_method_beside_the_optimum() -> None:
    """compare has a row per market mode, SSI, routing and exact; no gap is negative against a proven optimum."""
    c = compare(mars(1, rocks=8, rovers=3), routing_seconds=0.5)
    methods = [r.method for r in c.rows]
    assert methods[:5] == ["market-nrta", "market-otrand", "market-otfirst", "market-otnorm", "market-otafter"]
    assert methods[-3:] == ["ssi", "routing", "exact"]
    assert c.reference_kind == "optimum"
    assert all(r.gap is not None and r.gap >= -1e-9 for r in c.rows)
    exact = c.rows[-1]
    assert exact.gap is not None and abs(exact.gap) < 1e-9
    assert set(c.to_json()["rows"][0]) == {"method", "cost", "gap", "time", "status"}


def test_compare_adds_rows_for_new_contracts() -> None:
    """A config with bundle contracts adds market-<mode>+bundle rows where robots trade, after the paper's."""
    from marsmarket.market.modes import MarketConfig

    c = compare(mars(0, rocks=6, rovers=2), routing_seconds=0.2, config=MarketConfig(contracts="bundle"))
    names = [r.method for r in c.rows]
    assert "market-otnorm" in names and "market-otnorm+bundle" in names and "market-nrta+bundle" not in names


def test_compare_adds_rows_for_whistling_pricing() -> None:
    """A config with WHISTLING pricing adds market-<mode>+whistling rows, the paper's rows priced by insertion."""
    from marsmarket.market import run_market
    from marsmarket.market.modes import MarketConfig

    p = mars(0, rocks=6, rovers=2)
    c = compare(p, routing_seconds=0.2, config=MarketConfig(pricing="whistling"))
    rows = {r.method: r for r in c.rows}
    assert "market-otnorm+whistling" in rows and "market-nrta+whistling" in rows
    assert rows["market-otnorm"].cost == run_market(p, "otnorm", 1).cost()
