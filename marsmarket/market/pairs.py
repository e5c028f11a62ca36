"""Pair contracts: two rovers re-split all their tasks between them, all or nothing, by messages alone.

Not the paper's rules (Goldberg et al. 2003 trade single tasks); a pair
contract is Sandholm's (1998) *OCSM-contract* (one atomic contract combining
his O-, C-, S- and M-contract types) between two agents, with any number of
tasks moving each way.  Off by default
(``MarketConfig.contracts`` ``"pair"`` or ``"all"``).  Why: at MAPA 1 the
market's remaining gap to the optimum is in *which rover gets which rocks*
(e.g. three busy rovers where the optimum uses four), and no single move,
swap or 3-cycle of moves lowers the cost there; a re-split of two routes,
found by a search over both at once, does.

**Finding one.**  A RoboTrader's call lists its route in order and, once the
OpTrader has nothing left to sell (the token says so), sets
``CallForBids.pairs``.  Each bidder B whose speed equals the auctioneer A's
re-plans both routes together (:func:`~marsmarket.scheduling.pairs.pair_split`,
A's side from the route the call announced and A's start) and, if that
lowers the two routes' estimated cost by more than epsilon, sends one
proposal ``(A's new route, B's new route, price)``, ``price`` being the exact
change of B's own cost + epsilon.  The auctioneer prices its own side
exactly on its current schedule (:meth:`~marsmarket.scheduling.scheduler.Scheduler.order_cost`)
and sells the single most profitable contract of the auction: single,
bundle, swap or pair, a pair only if ``price + d_A < 0``.

**Committing one** is the swap's protocol (:mod:`marsmarket.market.swaps`)
with sets: the award carries the tasks X that go to B (``task`` and
``bundle``), the tasks Y that A takes back (``exchange``) and B's new route
(``route``).  A splices X out at clearing and, if Y is not empty, is locked
until the return award of Y arrives, when it adopts its new route; if Y is
empty it adopts its new route at once (what it keeps is all its own, as
after a bundle sale).  B takes the proposal only if it still holds Y, its
tasks would then be exactly those of the route, and that route costs it at
most the price minus epsilon more than its current one; in one step it
adopts the route, credits the price and puts the return award of Y
(mandatory, price 0, ``answers`` = the proposal's id) in its outbox.  A
refusal puts A's old route back.  So either every task of the contract
moves or none, and the real total drops by more than epsilon (each side
then re-optimises, which never raises the cost).
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from marsmarket.market.contracts import Contract, Pending, Quote, Sale, register
from marsmarket.market.disclosure import SellerView
from marsmarket.market.messages import Award, Bid, CallForBids
from marsmarket.market.turns import Sync
from marsmarket.scheduling.pairs import neighbours, pair_split
from marsmarket.scheduling.scheduler import Scheduler

if TYPE_CHECKING:
    from marsmarket.market.protocol import AuctionRecord
    from marsmarket.market.robotrader import RoboTrader

__all__ = ["PAIR", "PairContract", "PairProposal", "PairSale", "best_pair", "pair_offer", "pair_parts"]

#: A pair proposal: (the auctioneer's new route, the bidder's new route, price).
PairProposal = tuple[tuple[str, ...], tuple[str, ...], float]

#: A pair sale: (buyer, tasks sold in the seller's route order, tasks taken back, the seller's new
#: route, the buyer's new route, price, profit).
PairSale = tuple[str, tuple[str, ...], tuple[str, ...], tuple[str, ...], tuple[str, ...], float, float]


def pair_offer(
    scheduler: Scheduler,
    call: CallForBids,
    seller: SellerView | None,
    epsilon: float,
    refuses: frozenset[str] = frozenset(),
) -> tuple[PairProposal, ...]:
    """A bidder's pair proposal for ``call`` (none, or one), the auctioneer's side estimated from what it
    disclosed of itself (``seller``; none disclosed, or a speed other than the bidder's: no proposal).

    References
    ----------
    .. [1] T. Sandholm, "Contract Types for Satisficing Task Allocation: I Theoretical Results", in *AAAI Spring
           Symposium: Satisficing Models*, AAAI Technical Report SS-98-05, 1998.

    Examples
    --------
    Rover b, idle at 10, takes the far task of a's route:

    >>> from marsmarket.market.disclosure import seller_view
    >>> from marsmarket.market.messages import Disclosure
    >>> from marsmarket.problem import Rover, Task
    >>> from marsmarket.scheduling.atlas import Atlas
    >>> from marsmarket.scheduling.scheduler import InsertionScheduler
    >>> s = InsertionScheduler(Atlas(Rover("b", 10, 0), [Task("near", 1, 0), Task("far", 9, 0)]))
    >>> a = Disclosure(0.0, 0.0, 1.0)
    >>> pair_offer(s, CallForBids(1, "a", ("near", "far"), 8.0, pairs=True, seller=a), seller_view(s.atlas, a), 0.01)
    ((('near',), ('far',), 1.01),)
    """
    atlas = scheduler.atlas
    index, ids = atlas.index, atlas.ids
    if not call.pairs or seller is None or seller.speed != atlas.speed:
        return ()
    route_a = [index[t] for t in call.tasks if t in index]
    own = list(scheduler.route)
    if len(set(route_a)) != len(route_a) or len(route_a) != len(call.tasks) or set(route_a) & set(own):
        return ()
    if not neighbours(seller.start, scheduler.starts(), atlas.dist, route_a, own):
        return ()  # too far apart for a re-split to pay: no search
    seed = zlib.crc32("\n".join([*call.tasks, "", *(ids[t] for t in own)]).encode("utf-8"))
    new_a, new_b = pair_split(seller.start, scheduler.starts(), atlas.dist, route_a, own, seed=seed)
    taken = [t for t in new_b if t not in set(own)]
    if not taken or any(ids[t] in refuses for t in taken) or not seller.capable[new_a].all():
        return ()
    mine = scheduler.order_cost(new_b) - scheduler.cost()
    dist, durations = atlas.dist, atlas.durations
    theirs = seller.route_cost(dist, durations, new_a) - seller.route_cost(dist, durations, route_a)  # estimated
    if not np.isfinite(mine) or not mine + theirs + epsilon < 0:
        return ()
    return ((tuple(ids[t] for t in new_a), tuple(ids[t] for t in new_b), float(mine + epsilon)),)


def pair_parts(held: Sequence[str], proposal: PairProposal) -> tuple[tuple[str, ...], tuple[str, ...]] | None:
    """What a proposal moves, seen from the auctioneer holding ``held``: (tasks it sells, in its route's
    order; tasks it takes back, in its new route's order), or ``None`` if the proposal is not one of its
    route (a task named twice, or a task of the seller's missing from both new routes).

    Examples
    --------
    >>> pair_parts(("a", "b", "c"), (("c", "x"), ("a", "b", "y"), 1.0))
    (('a', 'b'), ('x',))
    >>> pair_parts(("a", "b"), (("a",), ("x",), 1.0)) is None
    True
    """
    new_a, new_b, _ = proposal
    mine = set(held)
    both = [*new_a, *new_b]
    if len(set(both)) != len(both) or not mine <= set(both):
        return None
    sold = tuple(t for t in held if t in set(new_b))
    back = tuple(t for t in new_a if t not in mine)
    return (sold, back) if sold else None


def best_pair(
    bids: Mapping[str, Bid], held: Sequence[str], side_cost: Mapping[tuple[str, ...], float]
) -> PairSale | None:
    """The most profitable pair proposal: ``profit = -(price + d_A) > 0``.

    ``held`` is the auctioneer's route; ``side_cost`` maps a new route of
    its own to the exact change of its cost (missing: not feasible).  Ties:
    the bidder's name.

    References
    ----------
    .. [1] T. Sandholm, "Contract Types for Satisficing Task Allocation: I Theoretical Results", in *AAAI Spring
           Symposium: Satisficing Models*, AAAI Technical Report SS-98-05, 1998.

    Examples
    --------
    >>> b = {"r2": Bid(1, "r2", (), pairs=((("a",), ("b",), 2.0),))}
    >>> best_pair(b, ("a", "b"), {("a",): -5.0})
    ('r2', ('b',), (), ('a',), ('b',), 2.0, 3.0)
    """
    best: PairSale | None = None
    for bidder in sorted(bids):
        for proposal in bids[bidder].pairs:
            parts = pair_parts(held, proposal)
            cost = side_cost.get(proposal[0])
            price = proposal[2]
            if parts is None or cost is None or not np.isfinite(cost) or not np.isfinite(price):
                continue
            profit = -(price + cost)
            if profit > 0 and (best is None or profit > best[6]):
                best = (bidder, parts[0], parts[1], proposal[0], proposal[1], float(price), profit)
    return best


class PairContract(Contract):
    """Pair contracts (see the module docstring): two routes re-split, all or nothing; rank 3.

    Examples
    --------
    >>> PAIR.name, PAIR.rank
    ('pair', 3)
    """

    name = "pair"
    rank = 3

    def invite(self, trader: RoboTrader, offer: tuple[str, ...]) -> dict[str, Any]:
        """Pair proposals are invited once the OpTrader has nothing left to sell (round robin: the token
        says so; asynchronous: always), so the allocation's churn is not re-planned pair by pair."""
        ids = trader.atlas.ids
        if trader.holdings() != tuple(ids[t] for t in trader.scheduler.route):
            return {"pairs": False}  # a task in hand (a rover measuring) is in the offer but out of the schedule
        tok = trader.holding
        if not (trader.sync is Sync.ASYNC or (tok is not None and not getattr(tok, "op_left", True))):
            return {"pairs": False}
        return {"pairs": True, "seller": trader.disclosure()}

    def price(self, trader: RoboTrader, call: CallForBids, quote: Quote) -> dict[str, Any]:
        if not call.pairs:
            return {}
        view = trader.seller_view(call.seller)
        return {"pairs": pair_offer(trader.scheduler, call, view, trader.epsilon, frozenset(trader.refuses))}

    def best(self, trader: RoboTrader, rec: AuctionRecord) -> Sale | None:
        """The most profitable pair proposal in ``rec``, the seller's own side priced exactly now."""
        if not rec.pairs:
            return None
        index, ids, scheduler = trader.atlas.index, trader.atlas.ids, trader.scheduler
        held = tuple(ids[t] for t in scheduler.route)
        base = scheduler.cost()
        side: dict[tuple[str, ...], float] = {}
        if set(rec.offered) != set(held):
            return None  # the offer was not our schedule (or it changed since): no split of it fits
        for bid in rec.bids.values():
            for new_a, _, _ in bid.pairs:
                if new_a not in side and all(t in index for t in new_a):
                    side[new_a] = scheduler.order_cost([index[t] for t in new_a]) - base
        pair = best_pair(rec.bids, held, side)
        return None if pair is None else Sale(self, pair[6], pair)

    def sell(self, trader: RoboTrader, rec: AuctionRecord, sale: Sale) -> Award:
        """Splice what is sold out and wait for what comes back, or, if nothing does, take the new route."""
        buyer, sold, back, mine, theirs, price, _ = sale.terms
        index, ids, scheduler = trader.atlas.index, trader.atlas.ids, trader.scheduler
        before = tuple(ids[t] for t in scheduler.route)
        if back:
            for t in sold:
                scheduler.release(index[t])  # not re-optimised until the rest of the contract is here
        else:
            scheduler.adopt([index[t] for t in mine])
        award = trader.send_award(rec, buyer, sold[0], price, sold[1:], exchange=back, route=theirs)
        trader.awaiting[award.award] = (buyer, back, mine, before)  # locked only if something comes back
        return award

    def accept(self, trader: RoboTrader, award: Award, js: list[int]) -> bool | None:
        """Whether the buyer still holds what the proposal wants back, would then hold exactly the route's
        tasks, and that route costs it at most the price minus epsilon more than its own."""
        if not award.route:
            return None
        index, scheduler = trader.atlas.index, trader.scheduler
        gives = {index.get(t, -1) for t in award.exchange}
        route = [index.get(t, -1) for t in award.route]
        held = set(scheduler.route)
        if not gives <= held or set(route) != (held - gives) | set(js) or any(t in trader.refuses for t in award.tasks):
            return False
        return trader._affordable(scheduler.order_cost(route) - scheduler.cost(), award.price)

    def take(self, trader: RoboTrader, award: Award, js: list[int]) -> bool:
        """A pair proposal (adopt its route), or the other half of a pair of ours (adopt our new route)."""
        index, scheduler = trader.atlas.index, trader.scheduler
        pending = trader.awaiting.get(award.answers) if award.answers else None
        if award.route:
            scheduler.adopt([index[t] for t in award.route])
        elif pending is not None and pending[2]:
            after = [index[t] for t in pending[2]]
            if set(after) == set(scheduler.route) | set(js):
                scheduler.adopt(after)
            else:  # pragma: no cover - locked, its route cannot have changed meanwhile
                for j in js:
                    scheduler.add(j)
        else:
            return False
        return True

    def give_back(self, trader: RoboTrader, award: Award, js: list[int], pending: Pending | None) -> bool:
        """A refused pair of ours: hold the route we had before it again, if we hold what we held then but
        the tasks sold (False otherwise: our tasks changed since, as they may when nothing was to come back
        and we were not locked, and the tasks are inserted)."""
        if pending is None or not pending[3]:
            return False
        index = trader.atlas.index
        if set(trader.scheduler.route) | set(js) != {index[t] for t in pending[3]}:
            return False
        trader.scheduler.adopt([index[t] for t in pending[3]])
        return True


#: The registered pair contract.
PAIR = register(PairContract())
