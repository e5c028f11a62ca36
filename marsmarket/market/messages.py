"""The typed messages traders exchange over a bus (and nothing else)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Award", "AwardAck", "Bid", "CallForBids", "Message"]


@dataclass(frozen=True, slots=True)
class CallForBids:
    """An auctioneer offers ``tasks``; bids are taken until ``closes_at``."""

    auction: int
    auctioneer: str
    tasks: tuple[str, ...]
    closes_at: float


@dataclass(frozen=True, slots=True)
class Bid:
    """A bidder's binding prices (cost + epsilon) for tasks of one auction."""

    auction: int
    bidder: str
    prices: tuple[tuple[str, float], ...]


@dataclass(frozen=True, slots=True)
class Award:
    """The seller hands ``task`` to ``buyer`` for ``price``.

    Ownership moves when the buyer takes it; the seller keeps it in its
    outbox and resends it until the buyer's :class:`AwardAck` (or
    :class:`AwardReject`) arrives.  A ``mandatory`` award (OTrand's random
    assignment) cannot be refused.
    """

    award: str
    auction: int
    seller: str
    buyer: str
    task: str
    price: float
    mandatory: bool = False


@dataclass(frozen=True, slots=True)
class AwardAck:
    """The buyer has taken ``task`` under award ``award`` (idempotent)."""

    award: str
    buyer: str
    seller: str
    task: str


@dataclass(frozen=True, slots=True)
class AwardReject:
    """The buyer refuses award ``award``: its route changed since it bid (a late
    award reached it first) and the task would now cost it more than the
    price.  The task goes back to the seller, who refunds itself."""

    award: str
    buyer: str
    seller: str
    task: str


Message = CallForBids | Bid | Award | AwardAck | AwardReject
