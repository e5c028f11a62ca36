"""Market invariants: a monitor that checks the protocol while it runs.

:class:`MarketInvariants` is a :class:`~marsmarket.market.MarketMonitor`: the
session calls it after every delivered message, at every auction's opening
and clearing, and at the end.  It keeps its own record of every rover's route
so that prices and reserves are recomputed from the Problem, not read back
from the traders.  The rules, each a true statement of the protocol under any
fault:

* ownership: every task is held by exactly one trader or is the task of
  exactly one pending award (:mod:`marsmarket.verify.state`); rovers hold only tasks
  they can do; the ledger differs by exactly the pending prices;
* schedules: under windows, shifts, end points or capacities every rover's
  schedule is feasible (:func:`marsmarket.timing.route_violations`), and
  bids are feasible insertions (:func:`marsmarket.feasible.feasible_insertions`);
* bids: every bid answers a call the bidder received, names only tasks it can
  do, and prices each at its cheapest-insertion cost at that moment plus
  epsilon, every such price below the call's reserve and no other (with
  WHISTLING pricing, ``MarketConfig.pricing = "whistling"``: at most that,
  and at most ``best`` prices); a rover that read a call declines it only
  when no such price is left;
* commitments: a buyer that takes an award (not a mandatory one) adds at
  most the price minus epsilon to its real route cost, and a seller saves
  at least its recorded reserve (the scheduler keeps the route it priced);
* clearing: the OpTrader awards at most MAPA tasks per auction, one per
  bidder, each at the winner's bid (or at price 0 in random mode); a
  RoboTrader sells at most one task, to a bidder at its bid, strictly below
  the reserve (its splice-removal saving, recomputed here; with WHISTLING
  pricing at least that and at most what the sale really saved), and the trade
  lowers the traders' own estimate of total cost (reserve - quoted cost) by
  more than epsilon;
* at the end: with nothing pending the ledger balances, a quiescent run has
  sold every offerable task and its plan is valid (under constraints: every
  task the OpTrader kept fits into no rover's final schedule, and the plan is
  valid but for those tasks).

With overlapping auctions (``sync="async"``) a seller's awards are answered
before its own next auction closes (others' auctions overlap), and the
quiescence bound limits awards only (the probe's hops are not turns).

Every accepted trade lowers the real travel time by more than epsilon, with
or without faults (a buyer whose route changed since it bid re-prices the
award and refuses it when it became too dear).  Rules that only hold
without faults (a lost bid can empty an auction) are checked only on
undisturbed runs (no faults, no drops, no trader down): every award is
acknowledged before the next auction closes, quiescence within
:func:`marsmarket.verify.quiescence.quiescence_bound`, and with NRTA exactly
``ceil(tasks / MAPA)`` auctions when MAPA is at most the number of rovers and
every rover can do every task.
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from typing import TYPE_CHECKING

import numpy as np

from marsmarket.bus.sim import Envelope
from marsmarket.feasible import feasible_insertions
from marsmarket.market.messages import Award, Bid, CallForBids, Decline
from marsmarket.market.protocol import AuctionRecord
from marsmarket.market.result import MarketMonitor, MarketResult
from marsmarket.market.robotrader import RoboTrader
from marsmarket.market.turns import OPTRADER, Sync
from marsmarket.problem import Problem
from marsmarket.verify.award_checks import award_violations
from marsmarket.verify.bundle_checks import bundle_bid_violations, bundle_move_violations
from marsmarket.verify.pair_checks import pair_bid_violations, pair_take_violations
from marsmarket.verify.plans import check_plan
from marsmarket.verify.pricing_checks import commitment_violations, searched, searched_bid_violations
from marsmarket.verify.quiescence import QuiescenceBound, quiescence_bound
from marsmarket.verify.robot_clearing import RobotClearingChecks
from marsmarket.verify.state import (
    capability_violations,
    ledger_violations,
    ownership_violations,
    pending_awards,
    route_of,
    schedule_violations,
)  # fmt: skip
from marsmarket.verify.swap_checks import swap_bid_violations, swap_take_violations
from marsmarket.verify.violations import InvariantViolation, Violation

if TYPE_CHECKING:
    from marsmarket.market.session import MarketSession

__all__ = ["MarketInvariants", "insertion_costs"]

log = logging.getLogger("marsmarket")


def _tol(x: float) -> float:
    return 1e-9 * max(1.0, abs(x))


def insertion_costs(problem: Problem, rover: int, route: tuple[int, ...], tasks: np.ndarray) -> np.ndarray:
    """Cheapest-insertion cost (s) of each task into ``route``; ``inf`` if held or incapable (or, under
    constraints, if it fits nowhere: the cheapest feasible insertion).

    Examples
    --------
    >>> from marsmarket.problem import Rover, Task
    >>> p = Problem((Rover("r", 0, 0),), (Task("a", 2, 0), Task("b", 1, 0, duration=1.0)))
    >>> insertion_costs(p, 0, (0,), np.array([0, 1])).tolist()
    [inf, 1.0]
    """
    tasks = np.asarray(tasks, dtype=np.intp)
    if problem.constrained:
        out = feasible_insertions(problem, rover, route, tasks, "minsum")[0]
        out[np.isin(tasks, route)] = np.inf
        return out
    v = float(problem.speeds[rover])
    s, d = problem.start_dist[rover], problem.dist
    if not route:
        delta = s[tasks]
    else:
        r = np.asarray(route, dtype=np.intp)
        options = [s[tasks] + d[tasks, r[0]] - s[r[0]], d[r[-1], tasks]]
        if len(r) > 1:
            mids = d[r[:-1]][:, tasks] + d[tasks][:, r[1:]].T - d[r[:-1], r[1:]][:, None]
            options.append(mids.min(axis=0))
        delta = np.minimum.reduce(options)
    out = delta / v + problem.durations[tasks]
    out[~problem.capable[rover, tasks]] = np.inf
    out[np.isin(tasks, route)] = np.inf
    return out


class MarketInvariants(RobotClearingChecks, MarketMonitor):
    """Checks the market protocol after every message and at the end.

    Parameters
    ----------
    strict
        Raise :class:`~marsmarket.verify.violations.InvariantViolation` at the first
        violation (else collect them in :attr:`violations`).
    every_message
        Run the state checks after every delivered message (else only at
        auction boundaries and at the end).

    Attributes
    ----------
    violations
        What failed, in order.
    checks
        How many state checks ran.
    stats
        Counters: messages, bids, awards, trades, trades that raised the
        real travel time under faults, ...

    Examples
    --------
    >>> from marsmarket.market import MarketSession
    >>> from marsmarket.scenarios import mars
    >>> mon = MarketInvariants(strict=True)
    >>> res = MarketSession(mars(0, rocks=8, rovers=3), "otnorm", 2, monitor=mon).run()
    >>> mon.violations, mon.checks > 10, res.quiescent
    ([], True, True)
    """

    def __init__(self, strict: bool = False, *, every_message: bool = True) -> None:
        self.strict = strict
        self.every_message = every_message
        self.violations: list[Violation] = []
        self.checks = 0
        self.stats: Counter[str] = Counter()
        self.bound: QuiescenceBound | None = None
        self.disturbed = False
        self._started = False
        self._routes: dict[str, tuple[int, ...]] = {}
        self._quotes: dict[tuple[str, int, str], list[dict[str, float]]] = {}  # (auctioneer, auction, bidder)
        self._near: dict[tuple[str, int, str], list[set[str]]] = {}  # quoted tasks within rounding of the reserve
        self._calls: dict[tuple[str, int, str], tuple[CallForBids, list[tuple[int, ...]]]] = {}  # call, routes
        self._awards: dict[str, Award] = {}
        self._trade: dict[str, list[float]] = {}  # award id -> real travel changes (seller, buyer)
        self._op_start: tuple[str, ...] = ()

    # ------------------------------------------------------------ plumbing
    def note_disturbance(self) -> None:
        """Tell the monitor the run is not fault-free (e.g. a trader was killed)."""
        self.disturbed = True

    def _report(self, kind: str, message: str, task: str | None = None, rover: str | None = None) -> None:
        v = Violation(kind, message, task=task, rover=rover)
        self.violations.append(v)
        log.debug("invariant violated: %s", v)
        if self.strict:
            raise InvariantViolation(v)

    def _extend(self, found: list[Violation]) -> None:
        for v in found:
            self._report(v.kind, v.message, v.task, v.rover)

    def _begin(self, session: MarketSession) -> None:
        if session.bus.faults.any() or not all(t.alive for t in session.traders.values()):
            self.disturbed = True
        if self._started:
            return
        self._started = True
        p = session.problem
        self._routes = {r.name: route_of(session, r) for r in session.robots}
        self._op_start = session.op.holdings()
        travel0 = sum(p.route_travel(p.rover_index[n], list(r)) for n, r in self._routes.items())
        self.bound = quiescence_bound(p, session.mode, session.config.epsilon, list(self._op_start), travel0)

    def _unfittable(self, session: MarketSession, tasks: tuple[str, ...]) -> list[str]:
        """Those of ``tasks`` that fit into no rover's schedule now (feasible insertion, from the Problem)."""
        p = session.problem
        idx = np.array([p.task_index[t] for t in tasks], dtype=np.intp)
        fits = np.zeros(idx.size, dtype=bool)
        for trader in session.robots:
            if trader.alive and idx.size:
                k = p.rover_index[trader.name]
                fits |= feasible_insertions(p, k, route_of(session, trader), idx, "minsum")[0] < math.inf
        return [t for t, f in zip(tasks, fits.tolist(), strict=True) if not f]

    def _travel(self, session: MarketSession, name: str, route: tuple[int, ...]) -> float:
        return session.problem.route_travel(session.problem.rover_index[name], list(route))

    def _state(self, session: MarketSession) -> None:
        self.checks += 1
        self._extend(ownership_violations(session))
        self._extend(ledger_violations(session))
        self._extend(capability_violations(session))
        self._extend(schedule_violations(session))

    def _trade_part(self, session: MarketSession, award: Award, delta: float) -> None:
        """One trader's real travel change for a trade; a swap has three (seller, buyer, seller again)."""
        parts = self._trade.setdefault(award.award, [])
        parts.append(delta)
        if len(parts) != (3 if award.exchange else 2):
            return
        total = parts[0] + parts[1]
        eps = session.config.epsilon
        if total >= -eps + _tol(eps):
            # buyers re-price awards on their current route and refuse what became
            # too dear, so this holds under message faults too
            self.stats["trades_not_lowering_travel"] += 1
            self._report(
                "trade_gain",
                f"trade {award.award} of {award.task!r} changed the real travel time by {total:.9g} s "
                f"(must drop by more than epsilon {eps:g})",
                task=award.task,
                rover=award.buyer,
            )

    # --------------------------------------------------------------- hooks
    def on_message(self, session: MarketSession, env: Envelope) -> None:
        """After every delivered message: record quotes, check bids and awards, check state."""
        self._begin(session)
        self.stats["messages"] += 1
        msg, who = env.message, env.recipient
        trader = session.traders.get(who)
        if isinstance(msg, CallForBids) and isinstance(trader, RoboTrader):
            self._quote(session, trader, msg)
        elif isinstance(msg, Bid):
            self._check_bid(session, msg, env.sender, env.recipient)
        elif isinstance(msg, Decline):
            self._check_decline(session, msg, env.sender, env.recipient)
        elif isinstance(msg, Award) and isinstance(trader, RoboTrader):
            self._check_award_delivery(session, trader, msg)
        if isinstance(trader, RoboTrader):
            self._routes[who] = route_of(session, trader)
        if self.every_message:
            self._state(session)

    def on_drop(self, session: MarketSession, env: Envelope, reason: str) -> None:
        """A lost message, or one to a trader that is down: the run is disturbed."""
        self.disturbed = True
        self.stats[f"dropped_{reason}"] += 1

    def _quote(self, session: MarketSession, trader: RoboTrader, call: CallForBids) -> None:
        if call.auctioneer == trader.name or session.sim.now > call.closes_at:
            return  # the protocol does not bid then
        p = session.problem
        ids = [t for t in call.tasks if t in p.task_index]
        idx = np.fromiter((p.task_index[t] for t in ids), dtype=np.intp, count=len(ids))
        route = self._routes.get(trader.name, route_of(session, trader))
        costs = insertion_costs(p, p.rover_index[trader.name], route, idx)
        quote = {t: float(c) for t, c in zip(ids, costs.tolist(), strict=True) if c < math.inf}
        if 0 < call.best < len(quote) and not searched(session):  # only its lowest (ties by task order)
            eps = session.config.epsilon
            own = trader.atlas.index  # ties by the rover's own task order
            lowest = sorted(quote, key=lambda t: (quote[t] + eps, own.get(t, -1)))[: call.best]
            quote = {t: quote[t] for t in lowest}
        near: set[str] = set()
        if call.reserves and not searched(session):  # only a price below the reserve is sent (it alone can win)
            eps = session.config.epsilon
            reserve = dict(zip(call.tasks, call.reserves, strict=True))
            quote = {t: c for t, c in quote.items() if math.isfinite(reserve[t]) and c + eps < reserve[t] + _tol(c)}
            near = {t for t, c in quote.items() if not c + eps < reserve[t] - _tol(c)}
        self._quotes.setdefault((call.auctioneer, call.auction, trader.name), []).append(quote)
        self._near.setdefault((call.auctioneer, call.auction, trader.name), []).append(near)
        routes = self._calls.setdefault((call.auctioneer, call.auction, trader.name), (call, []))[1]
        if route not in routes:  # a copy of the call, or one on the same route
            routes.append(route)

    def _check_bid(self, session: MarketSession, bid: Bid, sender: str, env_recipient: str) -> None:
        self.stats["bids"] += 1
        p = session.problem
        if bid.bidder != sender or bid.bidder not in p.rover_index:
            self._report("bid", f"bid of {bid.bidder!r} sent by {sender!r}", rover=sender)
            return
        k = p.rover_index[bid.bidder]
        for task, _price in bid.prices:
            j = p.task_index.get(task)
            if j is None or not p.capable[k, j]:
                self._report(
                    "bid_capability", f"rover {bid.bidder!r} bid on task {task!r} it cannot do", task, bid.bidder
                )
        quotes = self._quotes.get((env_recipient, bid.auction, bid.bidder))
        if not quotes:
            self._report("bid", f"rover {bid.bidder!r} bid in auction {bid.auction} without a call", rover=bid.bidder)
            return
        eps = session.config.epsilon
        if bid.bundles:
            call, routes = self._calls[(env_recipient, bid.auction, bid.bidder)]
            self.stats["bundle_bids"] += len(bid.bundles)
            self._extend(bundle_bid_violations(p, call, bid, routes, eps, searched(session)))
        if bid.pairs:
            call, routes = self._calls[(env_recipient, bid.auction, bid.bidder)]
            self.stats["pair_proposals"] += len(bid.pairs)
            self._extend(pair_bid_violations(p, call, bid, routes, eps))
        if bid.swaps:
            call, routes = self._calls[(env_recipient, bid.auction, bid.bidder)]
            self.stats["swap_offers"] += len(bid.swaps)
            self._extend(swap_bid_violations(p, call, bid, routes, eps))
        prices = dict(bid.prices)
        if searched(session):
            called = self._calls.get((env_recipient, bid.auction, bid.bidder))
            self._extend(searched_bid_violations(bid, quotes, called[0].best if called else 0, eps))
            return
        nears = self._near.get((env_recipient, bid.auction, bid.bidder), [set()] * len(quotes))
        if not any(
            q.keys() - near <= prices.keys() <= q.keys()
            and all(abs(prices[t] - (c + eps)) <= _tol(c) for t, c in q.items() if t in prices)
            for q, near in zip(quotes, nears, strict=True)
        ):
            q = quotes[0]
            worst = max(
                q.keys() | prices.keys(), key=lambda t: abs(prices.get(t, math.inf) - q.get(t, -math.inf) - eps)
            )
            self._report(
                "bid_price",
                f"rover {bid.bidder!r} bid {prices.get(worst)} on {worst!r} in auction {bid.auction}; "
                f"cheapest insertion {q.get(worst)} + epsilon {eps:g} expected",
                worst,
                bid.bidder,
            )

    def _check_decline(self, session: MarketSession, decline: Decline, sender: str, recipient: str) -> None:
        """A rover that read a call declines it only if it had no price to send (below the reserves) on a route
        it had when called; with WHISTLING pricing any decline of a call with reserves may be right."""
        self.stats["declines"] += 1
        if decline.bidder != sender:
            self._report("bid", f"decline of {decline.bidder!r} sent by {sender!r}", rover=sender)
            return
        key = (recipient, decline.auction, decline.bidder)
        quotes = self._quotes.get(key)
        if not decline.read or quotes is None or searched(session):
            return  # a rover that may not bid declines unread
        if all(q.keys() - near for q, near in zip(quotes, self._near[key], strict=True)):
            q = quotes[0]
            self._report(
                "decline",
                f"rover {decline.bidder!r} declined auction {decline.auction} of {recipient!r} though it could bid "
                f"on {sorted(q)[:3]}",
                rover=decline.bidder,
            )

    def _check_award_delivery(self, session: MarketSession, buyer: RoboTrader, award: Award) -> None:
        known = self._awards.get(award.award)
        if known is None or known != award:
            self._report("award", f"award {award.award} of {award.task!r} was never made", award.task, buyer.name)
            return
        before = self._routes.get(buyer.name, ())
        after = route_of(session, buyer)
        found, taken = bundle_move_violations(session.problem, award, before, after)  # all of it or none
        self._extend(found)
        if taken:  # the buyer took it now
            self.stats["takes"] += 1
            self._extend(commitment_violations(session.problem, buyer, award, before, after, session.config.epsilon))
            self.stats["bundle_takes"] += bool(award.bundle) and not (award.route or award.answers)
            trade = self._awards.get(award.answers, award)  # a return award is part of its swap
            if award.route or award.exchange:  # a pair or swap: its return award must be out now
                back = next((a for a in buyer.outbox.values() if a.answers == award.award), None)
                if award.route:
                    self._extend(pair_take_violations(session.problem, award, before, after, back))
                    self.stats["pair_takes"] += 1
                else:
                    self._extend(swap_take_violations(session.problem, award, before, after, back))
                    self.stats["swap_takes"] += 1
                if back is not None:
                    self._awards[back.award] = back
            self.stats["swap_returns"] += bool(award.answers)
            if award.seller != OPTRADER:
                delta = self._travel(session, buyer.name, after) - self._travel(session, buyer.name, before)
                self._trade_part(session, trade, delta)

    def on_auction_open(self, session: MarketSession, record: AuctionRecord) -> None:
        """The auctioneer offers only what it holds (and the OpTrader only what some rover can do)."""
        self._begin(session)
        held = set(session.traders[record.auctioneer].holdings())
        bad = set(session.problem.unassignable)
        for t in record.offered:
            if t not in held:
                self._report("offer", f"{record.auctioneer!r} offers task {t!r} it does not hold", t, record.auctioneer)
            if record.auctioneer == OPTRADER and t in bad:
                self._report("offer", f"the OpTrader offers task {t!r} no rover can do", t)

    def on_auction_close(self, session: MarketSession, record: AuctionRecord) -> None:
        """Clearing rules: MAPA, one per bidder, prices at the bids, below the reserves."""
        self._begin(session)
        self.stats["auctions"] += 1
        p, seller = session.problem, record.auctioneer
        for bidder in record.bids:
            if bidder == seller or bidder not in p.rover_index:
                self._report("bid", f"auction {record.auction} of {seller!r} counts a bid of {bidder!r}", rover=bidder)
        for a in record.awards:
            self.stats["awards"] += 1
            if a.award in self._awards:
                self._report("award", f"award id {a.award} used twice", a.task, a.buyer)
            self._awards[a.award] = a
            self._extend(award_violations(p, record, a))
        if seller == OPTRADER:
            self._close_optrader(session, record)
        else:
            self._close_robotrader(session, record)
        if seller in self._routes:
            self._routes[seller] = route_of(session, session.traders[seller])  # type: ignore[arg-type]
        if not self.disturbed:
            self._check_answered(session, record)
        b = self.bound
        turns_bounded = session.sync is Sync.ROUND_ROBIN  # the probe of overlapping auctions has no turn bound
        if b is not None and not self.disturbed and turns_bounded and session.turns + 1 > b.turns:
            self._report("quiescence", f"turn {session.turns + 1} exceeds the fault-free bound {b.turns:g}")
        self._state(session)

    def _check_answered(self, session: MarketSession, record: AuctionRecord) -> None:
        """Fault-free, a seller's awards are answered before its next auction closes (in turns: before
        anybody's next auction closes)."""
        overlapping = session.sync is Sync.ASYNC
        for a in session.in_flight():
            mine = a.seller == record.auctioneer
            if (a.seller, a.auction) != (record.auctioneer, record.auction) and (mine or not overlapping):
                self._report("ack", f"award {a.award} of auction {a.auction} still unacknowledged", a.task, a.buyer)

    def _close_optrader(self, session: MarketSession, rec: AuctionRecord) -> None:
        self.stats["op_awards"] += len(rec.awards)
        moved = sum(len(a.tasks) for a in rec.awards)
        if moved > session.mapa:
            self._report("mapa", f"OpTrader auction {rec.auction} awarded {moved} tasks > MAPA {session.mapa}")
        if any(a.bundle for a in rec.awards) and session.config.clearing != "combinatorial":
            self._report("award", f"OpTrader auction {rec.auction} awarded a bundle under the paper's clearing")
        buyers = [a.buyer for a in rec.awards]
        for b in {x for x in buyers if buyers.count(x) > 1}:
            self._report(
                "one_per_bidder", f"OpTrader auction {rec.auction} awarded {buyers.count(b)} tasks to {b!r}", rover=b
            )
        tasks = [t for a in rec.awards for t in a.tasks]
        if len(set(tasks)) != len(tasks):
            self._report("award", f"OpTrader auction {rec.auction} awarded a task twice")

    def on_end(self, session: MarketSession, result: MarketResult) -> None:
        """Final state: ledger, quiescence, plan; and the fault-free bounds."""
        self._begin(session)
        self._state(session)
        p = session.problem
        in_flight = session.in_flight()
        pending = pending_awards(session)
        if not in_flight and not (session.ledger.balanced() and result.ledger_balanced):
            self._report("ledger", "nothing is in flight but the ledger does not balance")
        offerable = session.op.offerable()
        kept = set(self._unfittable(session, offerable)) if p.constrained else set()
        if result.quiescent and len(kept) < len(offerable):
            left = len(offerable) - len(kept)
            self._report("quiescence", f"quiescent while the OpTrader still holds {left} offerable tasks a rover fits")
        if result.quiescent and not pending:
            for v in check_plan(p, result.plan):
                if v.kind != "unassignable" and not (v.task in kept and v.kind in ("missing_task", "infeasible")):
                    self._report("plan", f"final plan: {v.message}", v.task, v.rover)
        if self.disturbed or self.bound is None:
            return
        b = self.bound
        if result.quiescent and in_flight:
            self._report("ack", f"fault-free run quiescent with {len(in_flight)} unacknowledged awards")
        if (session.sync is Sync.ROUND_ROBIN and session.turns > b.turns) or result.awards > b.awards:
            self._report(
                "quiescence",
                f"{session.turns} turns and {result.awards} awards exceed the fault-free bound "
                f"({b.turns:g} turns, {b.awards:g} awards)",
            )
        everyone = bool(p.capable.all()) and not p.constrained
        if result.quiescent and not session.mode.robots_auction and everyone and session.mapa <= p.n_rovers:
            expect = math.ceil(b.op_awards / session.mapa)
            if session.auctions != expect:
                self._report(
                    "nrta_auctions",
                    f"{session.auctions} auctions for {b.op_awards} tasks at MAPA {session.mapa} (expected {expect})",
                )
