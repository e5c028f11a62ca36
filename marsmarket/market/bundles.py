"""Bundle contracts: which bundles are offered, which are bid on, which sale is best.

Two ways a bundle (2-3 tasks moved as *one* contract) enters the market
(issue 10; Goldberg et al. 2003, Sec. 6 names "bids of bundled tasks" as
future work):

* **Combinatorial OpTrader clearing** (``MarketConfig.clearing =
  "combinatorial"``): the OpTrader's call invites bundles of up to
  ``bundle_size`` offered tasks; each bidder bids its ``best`` cheapest
  singles and the bundles formed from its :data:`PAIR_POOL` cheapest tasks
  (pairs) and :data:`TRIPLE_POOL` cheapest (triples), so a bid has at most
  ``best + 15 + 4`` prices whatever the offer; the OpTrader clears by
  winner determination (:mod:`marsmarket.market.winner`).
* **Bundle auctions by RoboTraders** (``MarketConfig.contracts =
  "bundle"``): a RoboTrader also offers every pair of its tasks adjacent on
  its route (so its route's tail too); bidders price each as one insertion;
  the seller sells the single most profitable contract, single or bundle,
  whose price is below what removing it saves.

A bundle's price is the exact cheapest insertion of all its tasks at once
(:func:`marsmarket.scheduling.bundles.best_bundle_insertion`) plus epsilon;
its reserve is the exact saving of splicing all of them out.  An award of a
bundle is one :class:`~marsmarket.market.messages.Award` (``bundle`` holds
the other tasks) that the buyer re-prices on arrival and takes or refuses
whole, so nothing is ever half-moved.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import combinations, pairwise
from typing import TYPE_CHECKING, Any

import numpy as np

from marsmarket.market.contracts import Contract, Pending, Quote, register
from marsmarket.market.messages import Award, CallForBids
from marsmarket.scheduling.scheduler import Scheduler

if TYPE_CHECKING:
    from marsmarket.market.robotrader import RoboTrader

__all__ = ["BUNDLE", "PAIR_POOL", "TRIPLE_POOL", "BundleContract", "adjacent_pairs", "bundle_prices", "own_bundles"]

PAIR_POOL = 6  # a bidder forms pairs from its 6 cheapest offered tasks (15 pairs)
TRIPLE_POOL = 4  # and triples from its 4 cheapest (4 triples)


def own_bundles(cheapest: Sequence[int], size: int) -> list[tuple[int, ...]]:
    """The bundles a bidder forms from its tasks ``cheapest`` (in price order), up to ``size`` tasks.

    Examples
    --------
    >>> len(own_bundles(list(range(10)), 2)), len(own_bundles(list(range(10)), 3))
    (15, 19)
    >>> own_bundles([4, 2, 7], 2)
    [(4, 2), (4, 7), (2, 7)]
    """
    out: list[tuple[int, ...]] = []
    if size >= 2:
        out += list(combinations(cheapest[:PAIR_POOL], 2))
    if size >= 3:
        out += list(combinations(cheapest[:TRIPLE_POOL], 3))
    return out


def bundle_prices(
    scheduler: Scheduler, bundles: Sequence[tuple[int, ...]], epsilon: float, ids: Sequence[str]
) -> tuple[tuple[tuple[str, ...], float], ...]:
    """Price + epsilon of each bundle (one insertion of all of it); infeasible bundles are left out.

    References
    ----------
    .. [1] T. Sandholm, "Contract Types for Satisficing Task Allocation: I Theoretical Results", in *AAAI Spring
           Symposium: Satisficing Models*, AAAI Technical Report SS-98-05, 1998.
    """
    if not bundles:
        return ()
    costs = scheduler.bundle_costs(bundles)
    return tuple(
        (tuple(ids[j] for j in b), float(c + epsilon))
        for b, c in zip(bundles, costs.tolist(), strict=True)
        if c < np.inf
    )


def adjacent_pairs(route: Sequence[str], sellable: Sequence[str]) -> tuple[tuple[str, ...], ...]:
    """Pairs of sellable tasks next to each other on ``route`` (route order), the tail pair included.

    Examples
    --------
    >>> adjacent_pairs(("a", "b", "c", "d"), ("a", "b", "c", "d"))
    (('a', 'b'), ('b', 'c'), ('c', 'd'))
    >>> adjacent_pairs(("a", "b", "c"), ("b", "c"))
    (('b', 'c'),)
    """
    ok = set(sellable)
    return tuple((a, b) for a, b in pairwise(route) if a in ok and b in ok)


class BundleContract(Contract):
    """Bundles of tasks moved as one contract (see the module docstring); rank 1.

    As a seller, a RoboTrader with bundle contracts on also offers the pairs
    of its tasks adjacent on its route; its sale is cleared with the single
    tasks (:class:`~marsmarket.market.contracts.SingleTask`).  As a bidder,
    every RoboTrader prices the bundles a call offers or invites
    (``CallForBids.bundles``, ``bundle_size``), and takes or refuses a
    bundle award whole.

    Examples
    --------
    >>> BUNDLE.name, BUNDLE.rank
    ('bundle', 1)
    """

    name = "bundle"
    rank = 1

    def invite(self, trader: RoboTrader, offer: tuple[str, ...]) -> dict[str, Any]:
        return {"bundles": adjacent_pairs(trader.holdings(), offer)}

    def price(self, trader: RoboTrader, call: CallForBids, quote: Quote) -> dict[str, Any]:
        if not call.bundles and call.bundle_size <= 1:
            return {}  # the call invites no bundle
        index = trader.atlas.index
        cheapest = quote.idx[quote.order].tolist()
        able = set(cheapest)
        offered = [tuple(index[t] for t in b) for b in call.bundles if all(index.get(t, -1) in able for t in b)]
        if call.bundle_size > 1:
            offered += own_bundles(cheapest, call.bundle_size)
        ids = trader.atlas.ids
        priced = bundle_prices(trader.scheduler, offered, trader.epsilon, ids)
        if call.bundle_reserves:  # a price not below the offered bundle's reserve cannot win
            reserve = dict(zip(call.bundles, call.bundle_reserves, strict=True))
            priced = tuple((b, p) for b, p in priced if p < reserve.get(b, np.inf))
        return {"bundles": priced}

    def accept(self, trader: RoboTrader, award: Award, js: list[int]) -> bool | None:
        if not award.bundle:
            return None
        cost = trader.scheduler.bundle_cost(js)  # one contract: re-priced, taken or refused whole
        return trader._affordable(cost, award.price) or (award.mandatory and cost < np.inf)

    def take(self, trader: RoboTrader, award: Award, js: list[int]) -> bool:
        if not award.bundle:
            return False
        trader.scheduler.add_bundle(js)
        return True

    def give_back(self, trader: RoboTrader, award: Award, js: list[int], pending: Pending | None) -> bool:
        if not award.bundle or len(award.tasks) > 3:
            return False
        trader.scheduler.add_bundle(js)  # the exact insertion of the chain
        return True


#: The registered bundle contract.
BUNDLE = register(BundleContract())
