"""Contract types as registered plug-ins: what each adds to a call, to a bid, to a sale and to an award.

A RoboTrader's trade (Goldberg et al. 2003, Sec. 4) is one contract an
auction: the paper's is a single task; bundles, swaps and pair contracts
(Sandholm 1998's C-, S- and M-contracts) are more. Each kind is one
:class:`Contract` object, in the module of its pricing
(:mod:`marsmarket.market.bundles`, :mod:`marsmarket.market.swaps`,
:mod:`marsmarket.market.pairs`; the single task here), registered with
:func:`register` the way PyVRP's local search takes operators: the
RoboTrader holds no test of a contract's name, and a new contract is one
module plus its name in :data:`marsmarket.market.modes.CONTRACTS`.

What a contract decides, in the order of an auction:

1. **the call** (:meth:`Contract.invite`): the fields it adds to the
   auctioneer's :class:`~marsmarket.market.messages.CallForBids`, for the
   contracts the market's ``MarketConfig.contracts`` turns on;
2. **the bid** (:meth:`Contract.price`): the fields it adds to a bidder's
   :class:`~marsmarket.market.messages.Bid` answering a call (every
   registered contract answers what a call invites);
3. **the sale** (:meth:`Contract.best`, :meth:`Contract.sell`): its most
   profitable offer in the auction and how the seller commits it; the seller
   sells the one with the largest gain, ties to the lower
   :attr:`Contract.rank` (a single task or a bundle, then a swap, then a
   pair);
4. **the award** (:meth:`Contract.accept`, :meth:`Contract.take`,
   :meth:`Contract.give_back`): whether the buyer takes an award of this
   kind, how it takes it, and how a refused one comes back to its seller.
   Every registered contract is asked, the highest rank first; the first
   that knows the award answers (a single task knows every award).

References
----------
.. [1] T. Sandholm, "Contract types for satisficing task allocation: I
   theoretical results", AAAI Spring Symposium on Satisficing Models, 1998.
.. [2] D. Goldberg, V. Cicirello, M. B. Dias, R. Simmons, S. Smith and
   A. Stentz, "Market-based multi-robot planning in a distributed layered
   architecture", Multi-Robot Systems: From Swarms to Intelligent Automata,
   Vol. II, Kluwer, 2003.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from marsmarket.market.clearing import clear_robotrader
from marsmarket.market.messages import Award, CallForBids

if TYPE_CHECKING:
    from marsmarket.market.protocol import AuctionRecord
    from marsmarket.market.robotrader import RoboTrader

__all__ = [
    "REGISTRY",
    "Contract",
    "Pending",
    "Quote",
    "Sale",
    "SingleTask",
    "by_rank_down",
    "enabled",
    "every",
    "register",
]


#: A contract of ours not answered yet: (buyer, the tasks it gives back, our route once they are here, our
#: route before the contract); the routes are empty for a swap.  Only one with tasks to come back locks us.
Pending = tuple[str, tuple[str, ...], tuple[str, ...], tuple[str, ...]]


@dataclass(frozen=True)
class Quote:
    """A bidder's single-task prices for one call, which the other contracts price from.

    ``idx`` are the offered tasks it would bid on (indices), ``price`` their
    cost + epsilon (``inf``: infeasible), ``order`` the positions of the
    feasible ones in ``idx``, cheapest first (ties by task order),
    ``reserve`` the call's reserve of each (``inf``: unbounded): only a price
    strictly below it can win.
    """

    idx: np.ndarray
    price: np.ndarray
    order: np.ndarray
    reserve: np.ndarray


@dataclass(frozen=True)
class Sale:
    """A contract's best offer in an auction: what it gains the seller, and what its ``sell`` commits."""

    contract: Contract
    gain: float
    terms: tuple[Any, ...]


class Contract:
    """One kind of RoboTrader contract; every method is a no-op here (see the module docstring).

    Examples
    --------
    >>> sorted(REGISTRY)
    ['bundle', 'pair', 'single', 'swap']
    >>> [c.name for c in enabled("swap")]
    ['single', 'swap']
    """

    name: ClassVar[str] = ""
    #: Sales of equal gain go to the lower rank; an award is read as the kind of the highest rank that claims it.
    rank: ClassVar[int] = 0

    def invite(self, trader: RoboTrader, offer: tuple[str, ...]) -> dict[str, Any]:
        """The fields this contract adds to ``trader``'s call for bids on ``offer``."""
        return {}

    def price(self, trader: RoboTrader, call: CallForBids, quote: Quote) -> dict[str, Any]:
        """The fields this contract adds to ``trader``'s bid answering ``call``."""
        return {}

    def best(self, trader: RoboTrader, rec: AuctionRecord) -> Sale | None:
        """This contract's most profitable offer among ``rec``'s bids (None: none to sell)."""
        return None

    def sell(self, trader: RoboTrader, rec: AuctionRecord, sale: Sale) -> Award:
        """Commit ``sale`` at the seller: change its schedule and send the award."""
        raise NotImplementedError(f"{self.name} contracts have no sale")

    def accept(self, trader: RoboTrader, award: Award, js: list[int]) -> bool | None:
        """Whether the buyer takes ``award`` (its tasks ``js``), re-priced on its schedule now (None: not of
        this kind)."""
        return None

    def take(self, trader: RoboTrader, award: Award, js: list[int]) -> bool:
        """The buyer's schedule takes ``award`` (False: not of this kind)."""
        return False

    def give_back(self, trader: RoboTrader, award: Award, js: list[int], pending: Pending | None) -> bool:
        """``award`` of ours was refused (``pending``: what we waited for, if anything): our schedule takes its
        tasks back (False: not of this kind)."""
        return False


class SingleTask(Contract):
    """The paper's contract: one task, sold to the lowest bid below the seller's reserve.

    The sale is cleared with the bundles (:func:`~marsmarket.market.clearing.clear_robotrader`):
    one rule sells the single most profitable task or offered bundle.
    """

    name = "single"
    rank = 0

    def price(self, trader: RoboTrader, call: CallForBids, quote: Quote) -> dict[str, Any]:
        beat = quote.price < quote.reserve  # a price not below its reserve cannot win
        keep = np.flatnonzero(beat)
        if 0 < call.best < len(keep):  # only the lowest can win (ties by task order, as the clearing sorts)
            keep = quote.order[beat[quote.order]][: call.best]
        ids = trader.atlas.ids
        prices = zip(quote.idx[keep].tolist(), quote.price[keep].tolist(), strict=True)
        return {"prices": tuple((ids[j], p) for j, p in prices)}

    def best(self, trader: RoboTrader, rec: AuctionRecord) -> Sale | None:
        choice = clear_robotrader(rec.bids, rec.reserves, trader.atlas.index, rec.bundle_reserves)
        if choice is None:
            return None
        _, tasks, price = choice
        reserve = rec.reserves[tasks[0]] if len(tasks) == 1 else rec.bundle_reserves[tasks]
        return Sale(self, reserve - price, choice)

    def sell(self, trader: RoboTrader, rec: AuctionRecord, sale: Sale) -> Award:
        buyer, tasks, price = sale.terms
        index = trader.atlas.index
        if len(tasks) > 1:
            trader.scheduler.remove_bundle([index[t] for t in tasks])
        else:
            trader.scheduler.remove(index[tasks[0]])
        return trader.send_award(rec, buyer, tasks[0], price, tasks[1:])

    def accept(self, trader: RoboTrader, award: Award, js: list[int]) -> bool | None:
        cost = float(trader.scheduler.add_costs(np.array(js, dtype=np.intp))[0])
        return trader._affordable(cost, award.price) or (award.mandatory and cost < np.inf)

    def take(self, trader: RoboTrader, award: Award, js: list[int]) -> bool:
        trader.scheduler.add(js[0])
        return True

    def give_back(self, trader: RoboTrader, award: Award, js: list[int], pending: Pending | None) -> bool:
        for j in js:
            trader.scheduler.add(j)
        return True


#: Every contract kind by name.
REGISTRY: dict[str, Contract] = {}


def register(contract: Contract) -> Contract:
    """Add a contract kind to :data:`REGISTRY` (its name and rank must be new); returns it.

    Examples
    --------
    >>> register(SingleTask())
    Traceback (most recent call last):
    ...
    ValueError: a contract named 'single' is registered already
    """
    if not contract.name or contract.name in REGISTRY:
        raise ValueError(f"a contract named {contract.name!r} is registered already")
    if any(c.rank == contract.rank for c in REGISTRY.values()):
        raise ValueError(f"a contract of rank {contract.rank} is registered already")
    REGISTRY[contract.name] = contract
    return contract


def enabled(contracts: str) -> tuple[Contract, ...]:
    """The contracts a RoboTrader sells under ``MarketConfig.contracts``: the single task and the one named,
    or every registered kind for ``"all"``, by rank.

    Examples
    --------
    >>> [c.name for c in enabled("all")]
    ['single', 'bundle', 'swap', 'pair']
    """
    kinds = sorted(REGISTRY.values(), key=lambda c: c.rank)
    return tuple(c for c in kinds if contracts == "all" or c.name in ("single", contracts))


def every() -> tuple[Contract, ...]:
    """Every registered contract by rank: what a bidder answers and what a buyer takes.

    Examples
    --------
    >>> [c.rank for c in every()] == sorted(c.rank for c in REGISTRY.values())
    True
    """
    return enabled("all")


def by_rank_down() -> tuple[Contract, ...]:
    """Every registered contract, the highest rank first: the order in which an award's kind is looked for.

    Examples
    --------
    >>> [c.name for c in by_rank_down()]
    ['pair', 'swap', 'bundle', 'single']
    """
    return every()[::-1]


register(SingleTask())
