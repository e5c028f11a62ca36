"""Tests of the pair-contract checks (verify.pair_checks): each planted defect is reported."""

from __future__ import annotations

from marsmarket.market.messages import Award, Bid, CallForBids
from marsmarket.problem import Problem, Rover, Task
from verify.pair_checks import pair_bid_violations, pair_sale_violations, pair_take_violations

P = Problem((Rover("a", 0.0, 0.0), Rover("b", 10.0, 0.0)), (Task("near", 1.0, 0.0), Task("far", 9.0, 0.0)))
CALL = CallForBids(1, "a", ("near", "far"), 8.0, pairs=True)
GOOD = (("near",), ("far",), 1.01)  # b takes far: its cost rises by 1, a's drops by 8


def _kinds(found: list) -> list[str]:  # type: ignore[type-arg]
    return [v.kind for v in found]


def test_a_sound_proposal_passes_and_each_bad_one_is_named() -> None:
    """Uninvited, too many, other tasks, a wrong price or no gain: each is a violation of its own kind."""
    bid = Bid(1, "b", (), pairs=(GOOD,))
    assert pair_bid_violations(P, CALL, bid, [()], 0.01) == []
    assert _kinds(pair_bid_violations(P, CallForBids(1, "a", ("near", "far"), 8.0), bid, [()], 0.01)) == ["pair_bid"]
    assert _kinds(pair_bid_violations(P, CALL, Bid(1, "b", (), pairs=(GOOD, GOOD)), [()], 0.01)) == ["pair_bid"]
    other = Bid(1, "b", (), pairs=((("near",), (), 0.01),))  # far vanished
    assert _kinds(pair_bid_violations(P, CALL, other, [()], 0.01)) == ["pair_bid"]
    assert _kinds(pair_bid_violations(P, CALL, Bid(1, "b", (), pairs=((("near",), ("far",), 3.0),)), [()], 0.01)) == [
        "bid_price"
    ]
    # b taking near and a far: b's side costs 9, a's saves nothing: the total rises
    worse = Bid(1, "b", (), pairs=((("far",), ("near",), 9.01),))
    assert _kinds(pair_bid_violations(P, CALL, worse, [()], 0.01)) == ["epsilon"]


def test_a_sale_must_be_the_proposal_splice_or_adopt_and_lower_the_cost() -> None:
    """The award is the buyer's proposal; with nothing coming back the seller holds its new route."""
    bid = Bid(1, "b", (), pairs=(GOOD,))
    award = Award("a#1", 1, "a", "b", "far", 1.01, route=("far",))
    assert pair_sale_violations(P, award, bid, (0, 1), (0,), 0.01) == []
    assert _kinds(pair_sale_violations(P, award, None, (0, 1), (0,), 0.01)) == ["pair"]
    assert _kinds(pair_sale_violations(P, award, bid, (0, 1), (0, 1), 0.01)) == ["pair"]  # kept what it sold
    wrong = Award("a#1", 1, "a", "b", "near", 1.01, route=("far",))
    assert _kinds(pair_sale_violations(P, wrong, bid, (0, 1), (1,), 0.01)) == ["pair"]


def test_a_take_is_exactly_the_route_with_its_return_award() -> None:
    """The buyer's tasks become the route in one step; what goes back is in one mandatory 0-price award."""
    award = Award("a#1", 1, "a", "b", "far", 1.01, exchange=("near",), route=("far",))
    back = Award("b#1", 0, "b", "a", "near", 0.0, mandatory=True, answers="a#1")
    assert pair_take_violations(P, award, (0,), (1,), back) == []
    assert _kinds(pair_take_violations(P, award, (0,), (0, 1), back)) == ["pair_split"]  # kept near
    assert _kinds(pair_take_violations(P, award, (0,), (1,), None)) == ["pair_split"]
    priced = Award("b#1", 0, "b", "a", "near", 5.0, mandatory=True, answers="a#1")
    assert _kinds(pair_take_violations(P, award, (0,), (1,), priced)) == ["pair_split"]
    alone = Award("a#2", 1, "a", "b", "far", 1.01, route=("far",))
    assert pair_take_violations(P, alone, (), (1,), None) == []
    assert _kinds(pair_take_violations(P, alone, (), (1,), back)) == ["pair_split"]
