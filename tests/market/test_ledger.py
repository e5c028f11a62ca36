"""Tests of marsmarket.market.ledger: double entry, balance and its tolerance."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from marsmarket.market import Ledger

OWNERS = ["op", "r1", "r2", "r3"]
payments = st.lists(
    st.tuples(st.sampled_from(OWNERS), st.sampled_from(OWNERS), st.floats(0.0, 1e4, allow_nan=False)), max_size=12
)


def _book(pays: list[tuple[str, str, float]], settle: bool = True) -> Ledger:
    led = Ledger(OWNERS)
    for i, (payer, payee, amount) in enumerate(pays):
        led[payer].debit(f"a{i}", f"t{i}", payee, amount)
        if settle:
            led[payee].credit(f"a{i}", f"t{i}", payer, amount)
    return led


@given(payments)
def test_settled_payments_balance_and_sum_to_zero(pays: list[tuple[str, str, float]]) -> None:
    """Every payment debited once and credited once: out equals in, balances sum to zero, summary agrees."""
    led = _book(pays)
    total = sum(a for _, _, a in pays)
    assert led.balanced()
    assert math.isclose(led.paid(), total, abs_tol=1e-9) and math.isclose(led.received(), total, abs_tol=1e-9)
    summary = led.summary()
    assert sorted(summary) == sorted(OWNERS)
    for owner, row in summary.items():
        acc = led[owner]
        assert row == {"paid": acc.paid, "received": acc.received, "balance": acc.balance}
        assert math.isclose(row["balance"], row["received"] - row["paid"], abs_tol=1e-6)
        assert row["paid"] >= 0.0 and row["received"] >= 0.0
    assert math.isclose(sum(r["balance"] for r in summary.values()), 0.0, abs_tol=1e-6)


@given(payments, st.floats(1e-3, 1e4), st.sampled_from(OWNERS), st.sampled_from(OWNERS))
def test_an_unsettled_award_unbalances_the_books(
    pays: list[tuple[str, str, float]], price: float, payer: str, payee: str
) -> None:
    """A price debited but not yet credited (an award in flight) of more than 1e-3 of the books is seen."""
    led = _book(pays)
    price = max(price, 1e-3 * led.paid())
    led[payer].debit("late", "t", payee, price)
    assert not led.balanced()
    led[payee].credit("late", "t", payer, price)
    assert led.balanced()


@given(st.floats(0.0, 1e6), st.floats(0.0, 1e-9))
def test_rounding_noise_relative_to_the_books_still_balances(paid: float, noise: float) -> None:
    """Payments out and in that differ by float rounding (1e-9 of the books, or 1e-9 s) balance."""
    led = Ledger(["op", "r1"])
    led["op"].debit("a", "t", "r1", paid)
    led["r1"].credit("a", "t", "op", paid + noise * max(1.0, paid))
    assert led.balanced()


@given(st.floats(1e-3, 1.0))
def test_on_books_under_one_second_the_tolerance_is_absolute(paid: float) -> None:
    """Below 1 s of payments the tolerance is ``tol`` seconds, not ``tol`` times the books: a difference of
    1.5 tol is an unsettled payment however small the books, 0.5 tol is rounding."""
    for off, balanced in ((1.5e-6, False), (0.5e-6, True)):
        led = Ledger(["op", "r1"])
        led["op"].debit("a", "t", "r1", paid)
        led["r1"].credit("a", "t", "op", paid - off)
        assert led.balanced() is balanced


def test_a_bundle_award_is_booked_under_every_task_it_moved() -> None:
    """Each side books a bundle award under its tasks joined by '+' (the fleet's reports list these entries)."""
    from marsmarket.market import MarketConfig, MarketSession
    from marsmarket.scenarios import mars

    s = MarketSession(mars(0, rocks=20, rovers=4), "otnorm", 3, 0, config=MarketConfig(contracts="bundle",
                      clearing="combinatorial"))  # fmt: skip
    s.run()
    ids = {t.id for t in s.problem.tasks}
    labels = [e.task for t in s.traders.values() for e in t.account.entries]
    assert any("+" in label for label in labels)
    assert all(isinstance(label, str) and set(label.split("+")) <= ids for label in labels)
