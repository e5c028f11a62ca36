"""Tests of marsmarket.market.modes: the modes' meaning and MarketConfig's validation."""

from __future__ import annotations

import pytest

from marsmarket.errors import InputError
from marsmarket.market import OPTRADER, MarketConfig, MarketSession, Mode, Sync, run_market
from marsmarket.scenarios import mars
from marsmarket.scheduling.scheduler import SchedulerSpec


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"epsilon": -0.01}, "epsilon"),
        ({"auction_seconds": 0.0}, "auction_seconds"),
        ({"auction_seconds": 2e9}, "auction_seconds"),  # past the range only the field's own check sees
        ({"auction_seconds": float("nan")}, "auction_seconds"),
        ({"latency": -1.0}, "latency"),
        ({"ack_timeout": 0.0}, "ack_timeout"),
        ({"max_ack_timeout": 0.5}, "max_ack_timeout"),
        ({"max_rounds": 0}, "max_rounds"),
        ({"max_rounds": 2.5}, "max_rounds"),
        ({"token_tries": 0}, "token_tries"),
        ({"token_tries": 101}, "token_tries"),
        ({"sync": "turns"}, "sync"),
        ({"max_ack_timeout": 2e9}, "max_ack_timeout"),
        ({"epsilon": 1e9 + 0.5}, "epsilon"),
        ({"latency": 4.0}, "auction_seconds"),
        ({"latency": 1.0, "auction_seconds": 2.0}, "auction_seconds"),
        ({"pricing": "optimal"}, "pricing"),
        ({"pricing": "whistling", "scheduler": SchedulerSpec("insertion")}, "pricing"),
    ],
)
def test_impossible_settings_name_their_field(kw: dict[str, object], field: str) -> None:
    """Each impossible setting is an InputError naming the field at fault."""
    with pytest.raises(InputError) as info:
        MarketConfig(**kw)  # type: ignore[arg-type]
    assert info.value.field == field


@pytest.mark.parametrize(
    "kw",
    [
        {"epsilon": 0.0, "latency": 0.0},
        {"max_ack_timeout": 1.0},
        {"max_rounds": 1, "token_tries": 1},
        {"token_tries": 100, "sync": "async"},
        {"latency": 1.0, "auction_seconds": 2.001},
    ],
)
def test_the_ends_of_the_ranges_are_valid(kw: dict[str, object]) -> None:
    """Zero epsilon and latency, equal timeouts, one round, 1 or 100 token tries, an auction just over two latencies."""
    cfg = MarketConfig(**kw)  # type: ignore[arg-type]
    assert all(getattr(cfg, k) == v for k, v in kw.items())


def test_mode_names_parse_in_any_case_and_unknown_ones_are_input_errors() -> None:
    """Mode and synchronisation names parse case-insensitively; an unknown one is an InputError listing them."""
    assert [Sync.parse(s.value.upper()) for s in Sync] == list(Sync) and Sync.parse(Sync.ASYNC) is Sync.ASYNC
    with pytest.raises(InputError, match="round-robin") as bad:
        Sync.parse("turns")
    assert bad.value.field == "sync"
    assert [Mode.parse(m.value.upper()) for m in Mode] == list(Mode)
    assert Mode.parse(Mode.OTAFTER) is Mode.OTAFTER
    with pytest.raises(InputError, match="otnorm") as info:
        Mode.parse("normal")
    assert info.value.field == "mode"


@pytest.mark.parametrize("mode", list(Mode))
def test_each_mode_does_what_it_says(mode: Mode) -> None:
    """RoboTraders trade only where the mode lets them auction; the OpTrader awards for free only at random."""
    cfg = MarketConfig(scheduler=SchedulerSpec("insertion"))
    session = MarketSession(mars(3, rocks=12, rovers=3), mode, 1, 3, config=cfg, keep_records=True)
    res = session.run()
    robots = [r for r in session.records if r.auctioneer != OPTRADER]
    ops = [r for r in session.records if r.auctioneer == OPTRADER]
    assert res.quiescent and ops
    assert bool(robots) == mode.robots_auction
    assert all(r.random == mode.random_awards for r in ops)
    assert all((a.price == 0.0) == mode.random_awards for r in ops for a in r.awards)


def test_nrta_makes_no_trades_and_otrand_does() -> None:
    """Without RoboTrader auctions nothing is traded; after random awards the rovers trade."""
    p = mars(0, rocks=12, rovers=3)
    cfg = MarketConfig(scheduler=SchedulerSpec("insertion"))
    assert run_market(p, "nrta", 1, 0, config=cfg).trades == 0
    assert run_market(p, "otrand", 1, 0, config=cfg).trades > 0


def test_whistling_pricing_is_an_extra_row_wherever_rovers_price() -> None:
    """WHISTLING pricing is labelled and differs from Table 1's rules in every mode with bids or robot auctions."""
    cfg = MarketConfig(pricing="whistling")
    assert cfg.contract_label == "whistling" and not cfg.paper_rules
    assert MarketConfig(clearing="combinatorial", pricing="whistling").contract_label == "combinatorial+whistling"
    assert [m for m in Mode if not cfg.differs_in(m)] == [Mode.BASELINE]


def test_only_table_1s_clearing_contracts_and_pricing_are_the_paper_rules() -> None:
    """paper_rules holds for paper clearing, single contracts and insertion pricing, and for no other choice."""
    from itertools import product

    from marsmarket.market.modes import CLEARINGS, CONTRACTS, PRICINGS

    combos = product(CLEARINGS, CONTRACTS, PRICINGS)
    paper = [(c, k, p) for c, k, p in combos if MarketConfig(clearing=c, contracts=k, pricing=p).paper_rules]
    assert paper == [("paper", "single", "insertion")]


@pytest.mark.parametrize("field", ["clearing", "contracts", "pricing"])
def test_an_unknown_market_rule_is_refused_naming_its_field(field: str) -> None:
    """A clearing, contract kind or pricing the market does not know is an InputError naming that field."""
    with pytest.raises(InputError, match="must be one of") as info:
        MarketConfig(**{field: "nope"})  # type: ignore[arg-type]
    assert info.value.field == field


@pytest.mark.parametrize("mode", list(Mode))
def test_only_options_set_away_from_the_paper_are_called_unused(mode: Mode) -> None:
    """unused_in names an option only when it is set away from the paper's and changes nothing: the paper's
    own settings are never called unused, and other contracts only in the modes without robot auctions."""
    assert MarketConfig().unused_in(mode, 1) == MarketConfig().unused_in(mode, 3) == ()
    swap = MarketConfig(contracts="swap").unused_in(mode, 3)
    assert ("contracts" in swap) == (mode in (Mode.NRTA, Mode.BASELINE))
