"""Tests of marsmarket.market.winner (combinatorial OpTrader clearing)."""

from __future__ import annotations

from itertools import product

from hypothesis import example, given
from hypothesis import strategies as st

from marsmarket.market.clearing import clear_optrader
from marsmarket.market.messages import Bid
from marsmarket.market.winner import clear_combinatorial, winner_determination

TASKS = "abcde"
bundle = st.lists(st.sampled_from(TASKS), min_size=1, max_size=3, unique=True).map(tuple)
candidate = st.tuples(st.sampled_from(["r1", "r2", "r3"]), bundle, st.integers(1, 60).map(float))


def _brute(cands: list, mapa: int) -> tuple[int, float]:  # type: ignore[type-arg]
    by: dict[str, list] = {}  # type: ignore[type-arg]
    for c in cands:
        by.setdefault(c[0], []).append(c)
    best = (0, 0.0)
    for pick in product(*[[None, *v] for v in by.values()]):
        chosen = [c for c in pick if c is not None]
        tasks = [t for c in chosen for t in c[1]]
        if len(tasks) <= mapa and len(set(tasks)) == len(tasks):
            key = (len(tasks), -sum(c[2] for c in chosen))
            best = max(best, key)
    return best[0], -best[1]


@given(st.lists(candidate, max_size=9), st.integers(1, 5))
def test_winner_determination_is_exact(cands: list, mapa: int) -> None:  # type: ignore[type-arg]
    """Most tasks (at most MAPA), then cheapest; one bid per bidder, disjoint tasks (brute force agrees)."""
    won = winner_determination(cands, mapa)
    tasks = [t for _, ts, _ in won for t in ts]
    assert len(tasks) <= mapa and len(set(tasks)) == len(tasks)
    assert len({b for b, _, _ in won}) == len(won)
    assert all(c in cands for c in won)
    count, price = _brute(cands, mapa)
    assert len(tasks) == count and abs(sum(p for _, _, p in won) - price) < 1e-6


@given(
    st.dictionaries(
        st.sampled_from(["r1", "r2", "r3"]), st.dictionaries(st.sampled_from(TASKS), st.integers(1, 60)), min_size=1
    )
)
def test_at_mapa_one_it_awards_the_lowest_bid_like_the_paper(raw: dict) -> None:  # type: ignore[type-arg]
    """At MAPA 1 (no bundles) the combinatorial clearing pays what the paper's rule pays."""
    bids = {b: Bid(1, b, tuple((t, float(p)) for t, p in d.items())) for b, d in raw.items()}
    index = {t: i for i, t in enumerate(TASKS)}
    ours = clear_combinatorial(bids, tuple(TASKS), 1, index)
    paper = clear_optrader(bids, tuple(TASKS), 1, index)
    assert [p for *_, p in ours] == [p for *_, p in paper]


def test_bundles_of_tasks_not_offered_are_ignored() -> None:
    """A bundle naming a task that is not on offer (or a task twice) cannot win."""
    bids = {"r1": Bid(1, "r1", (("a", 5.0),), ((("a", "z"), 1.0), (("a", "a"), 1.0)))}
    assert clear_combinatorial(bids, ("a", "b"), 2, {"a": 0, "b": 1}) == [("r1", ("a",), 5.0)]


many = st.tuples(
    st.sampled_from(["r1", "r2", "r3", "r4", "r5"]),
    st.lists(st.sampled_from("abcdefg"), min_size=1, max_size=3, unique=True).map(tuple),
    st.integers(-5, 60).map(float),
)


@given(st.lists(many, max_size=14), st.integers(1, 6))
def test_branch_and_bound_is_exact_with_many_bidders_and_negative_prices(cands: list, mapa: int) -> None:  # type: ignore[type-arg]
    """With five bidders, MAPA up to 6 and prices below zero (WHISTLING pricing) brute force still agrees."""
    won = winner_determination(cands, mapa)
    tasks = [t for _, ts, _ in won for t in ts]
    assert len(tasks) <= mapa and len(set(tasks)) == len(tasks) and len({b for b, _, _ in won}) == len(won)
    count, price = _brute(cands, mapa)
    assert len(tasks) == count and abs(sum(p for _, _, p in won) - price) < 1e-6


big = st.tuples(
    st.sampled_from(["r1", "r2", "r3"]),
    st.lists(st.sampled_from("abcdefg"), min_size=1, max_size=5, unique=True).map(tuple),
    st.integers(-5, 30).map(float),
)


@given(st.lists(big, max_size=7), st.integers(1, 7))
@example([("r2", ("a", "b", "c", "d"), 9.0)], 5)  # one bid of four tasks: it wins
def test_winner_determination_is_exact_with_bundles_of_more_than_three_tasks(cands: list, mapa: int) -> None:  # type: ignore[type-arg]
    """Bids of up to five tasks at MAPA up to 7 (the function's contract allows any bundle of at most MAPA
    tasks): brute force still agrees."""
    won = winner_determination(cands, mapa)
    tasks = [t for _, ts, _ in won for t in ts]
    count, price = _brute(cands, mapa)
    assert len(tasks) == count and abs(sum(p for _, _, p in won) - price) < 1e-6


def test_a_bid_on_no_task_never_wins() -> None:
    """A bundle of no task (even at a negative price, which would lower the total) is no candidate."""
    bids = {"r1": Bid(1, "r1", (("a", 5.0),), (((), -50.0),)), "r2": Bid(1, "r2", (("b", 1.0),))}
    index = {"a": 0, "b": 1}
    assert clear_combinatorial(bids, ("a", "b"), 2, index) == [("r1", ("a",), 5.0), ("r2", ("b",), 1.0)]
    assert clear_combinatorial(bids, ("a", "b"), 1, index) == [("r2", ("b",), 1.0)]
    assert winner_determination([("r1", (), -50.0)], 2) == []


single = st.tuples(
    st.sampled_from(["r1", "r2", "r3", "r4"]),
    st.sampled_from("abcd").map(lambda t: (t,)),
    st.integers(-30, 30).map(float),
)


@given(st.lists(single, max_size=8), st.integers(1, 3))
@example([("r3", ("b",), -20.0), ("r2", ("d",), -21.0)], 1)  # the lower of two prices below zero wins
def test_single_bids_below_zero_are_cleared_exactly(cands: list, mapa: int) -> None:  # type: ignore[type-arg]
    """Single-task bids, some priced below zero (WHISTLING pricing), at MAPA 1-3: brute force agrees."""
    won = winner_determination(cands, mapa)
    count, price = _brute(cands, mapa)
    assert len(won) == count and abs(sum(p for _, _, p in won) - price) < 1e-6
