"""Double-entry accounts: every payment is one debit and one credit.

The seller (the auctioneer) debits the price when it sends an award; the
buyer credits it when it takes the award.  While awards are in flight the
books differ by exactly the in-flight prices; once every award is
acknowledged, payments out equal payments in.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["Account", "Entry", "Ledger"]


@dataclass(frozen=True, slots=True)
class Entry:
    """One line of an account: + received, - paid."""

    award: str
    task: str
    counterparty: str
    amount: float


@dataclass
class Account:
    """One trader's account.

    Examples
    --------
    >>> a = Account("r1"); a.credit("a1", "rock-01", "optrader", 12.5); a.balance
    12.5
    """

    owner: str
    entries: list[Entry] = field(default_factory=list)

    def credit(self, award: str, task: str, payer: str, amount: float) -> None:
        """Record ``amount`` received from ``payer``."""
        self.entries.append(Entry(award, task, payer, float(amount)))

    def debit(self, award: str, task: str, payee: str, amount: float) -> None:
        """Record ``amount`` paid to ``payee``."""
        self.entries.append(Entry(award, task, payee, -float(amount)))

    @property
    def balance(self) -> float:
        """Received minus paid."""
        return float(sum(e.amount for e in self.entries))

    @property
    def paid(self) -> float:
        """Total paid out."""
        return float(-sum(e.amount for e in self.entries if e.amount < 0))

    @property
    def received(self) -> float:
        """Total received."""
        return float(sum(e.amount for e in self.entries if e.amount > 0))


class Ledger:
    """All accounts of a market run.

    Examples
    --------
    >>> led = Ledger(["op", "r1"])
    >>> led["op"].debit("a1", "t", "r1", 3.0); led["r1"].credit("a1", "t", "op", 3.0)
    >>> led.balanced()
    True
    """

    def __init__(self, owners: list[str]) -> None:
        self.accounts = {o: Account(o) for o in owners}

    def __getitem__(self, owner: str) -> Account:
        return self.accounts[owner]

    def paid(self) -> float:
        """Sum of all payments out."""
        return sum(a.paid for a in self.accounts.values())

    def received(self) -> float:
        """Sum of all payments in."""
        return sum(a.received for a in self.accounts.values())

    def balanced(self, tol: float = 1e-6) -> bool:
        """Whether payments out equal payments in (every award settled)."""
        return abs(self.paid() - self.received()) <= tol * max(1.0, self.paid())

    def summary(self) -> dict[str, dict[str, float]]:
        """Paid, received and balance per owner."""
        return {o: {"paid": a.paid, "received": a.received, "balance": a.balance} for o, a in self.accounts.items()}
