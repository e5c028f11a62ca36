"""Pure checks of a market session's state: ownership, ledger, capability, feasible schedules.

Each function takes a :class:`~marsmarket.market.MarketSession` and returns
the violations of one rule; they hold at every instant of the protocol (after
any delivered message, under any fault), so monitors and state machines call
them as often as they like.

Ownership (the protocol of :mod:`marsmarket.market.traders`): an award is
*pending* while it sits in its seller's outbox and its id is not yet in the
buyer's ``seen_awards``.  Every task is held by exactly one trader or is the
task of exactly one pending award, never both.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from marsmarket.market.messages import Award
from marsmarket.market.robotrader import RoboTrader
from marsmarket.market.turns import OPTRADER
from marsmarket.timing import route_violations
from marsmarket.verify.violations import Violation

if TYPE_CHECKING:
    from marsmarket.market.session import MarketSession

__all__ = [
    "capability_violations", "ledger_violations", "ownership", "ownership_violations", "pending_awards", "route_of",
    "schedule_violations",
]  # fmt: skip


def route_of(session: MarketSession, trader: RoboTrader) -> tuple[int, ...]:
    """A rover's schedule as indices of the session's problem (a rover indexes tasks in the order it learned
    them; the monitor judges in the problem's).

    Examples
    --------
    >>> from marsmarket.market import MarketSession
    >>> from marsmarket.scenarios import mars
    >>> s = MarketSession(mars(0, rocks=4, rovers=2), "otnorm", initial={"r1": ["rock-04", "rock-02"]})
    >>> sorted(route_of(s, s.robots[0]))
    [1, 3]
    """
    index, ids = session.problem.task_index, trader.atlas.ids
    return tuple(index[ids[j]] for j in trader.scheduler.route)


def pending_awards(session: MarketSession) -> list[Award]:
    """Awards sent whose buyer has not taken them yet (ownership in flight)."""
    out = []
    for trader in session.traders.values():
        for award in trader.outbox.values():
            buyer = session.traders.get(award.buyer)
            if buyer is None or award.award not in buyer.seen_awards:
                out.append(award)
    return out


def ownership(session: MarketSession) -> dict[str, list[str]]:
    """Task id -> every party owning it now (a trader name, or ``"award <id>"``)."""
    owners: dict[str, list[str]] = {t.id: [] for t in session.problem.tasks}
    for name, tasks in session.holdings().items():
        for t in tasks:
            owners.setdefault(t, []).append(name)
    for award in pending_awards(session):
        for t in award.tasks:  # a bundle award holds all of its tasks
            owners.setdefault(t, []).append(f"award {award.award}")
    return owners


def ownership_violations(session: MarketSession) -> list[Violation]:
    """Tasks owned by nobody, by several parties, or unknown to the problem.

    Examples
    --------
    >>> from marsmarket.market import MarketSession
    >>> from marsmarket.scenarios import mars
    >>> s = MarketSession(mars(0, rocks=4, rovers=2), "otnorm")
    >>> ownership_violations(s), s.step(), ownership_violations(s)
    ([], True, [])
    """
    out = []
    known = session.problem.task_index
    for task, who in ownership(session).items():
        if task not in known:
            out.append(Violation("ownership", f"unknown task {task!r} held by {', '.join(who)}", task=task))
        elif not who:
            out.append(Violation("ownership", f"task {task!r} is owned by nobody (lost)", task=task))
        elif len(who) > 1:
            out.append(Violation("ownership", f"task {task!r} is owned {len(who)} times: {', '.join(who)}", task=task))
    return out


def ledger_violations(session: MarketSession, tol: float = 1e-6) -> list[Violation]:
    """Payments out minus payments in must equal the prices of pending awards.

    Every award is debited once by its seller when sent and credited once by
    its buyer when first taken, so the books differ by exactly what is in
    flight; once nothing is pending they balance.
    """
    paid, received = session.ledger.paid(), session.ledger.received()
    pending = sum(a.price for a in pending_awards(session))
    diff = paid - received
    if abs(diff - pending) > tol * max(1.0, paid):
        return [
            Violation(
                "ledger",
                f"paid {paid:.9g} - received {received:.9g} = {diff:.9g}, but pending awards total {pending:.9g}",
            )
        ]
    return []


def capability_violations(session: MarketSession) -> list[Violation]:
    """A rover holding a task it lacks the instrument for; the OpTrader buying."""
    out = []
    p = session.problem
    for name, trader in session.traders.items():
        if not isinstance(trader, RoboTrader):
            continue
        k = p.rover_index[name]
        for t in trader.holdings():
            if not p.capable[k, p.task_index[t]]:
                out.append(Violation("capability", f"rover {name!r} holds task {t!r} it cannot do", task=t, rover=name))
    if session.traders[OPTRADER].seen_awards:
        out.append(Violation("capability", "the OpTrader took an award (it never buys)", rover=OPTRADER))
    return out


def schedule_violations(session: MarketSession) -> list[Violation]:
    """A rover's schedule that misses a window, overruns its shift or exceeds its capacity
    (:func:`marsmarket.timing.route_violations`, judged on the session's problem).

    Examples
    --------
    >>> from marsmarket.market import MarketSession
    >>> from marsmarket.problem import Problem, Rover, Task
    >>> p = Problem((Rover("r", 0, 0),), (Task("a", 3, 4, 5.0, window=(0, 6)),))
    >>> s = MarketSession(p, "otnorm", initial={"r": ["a"]})
    >>> schedule_violations(s)
    []
    >>> s.robots[0].scheduler._route.append(0)  # planted: a twice, the second start after the close
    >>> schedule_violations(s)[0].message
    "task 'a' starts at 10 s, after its window closes at 6 s"
    """
    p = session.problem
    if not p.constrained:
        return []
    out = []
    for trader in session.robots:
        k = p.rover_index[trader.name]
        for why in route_violations(p, k, route_of(session, trader)):
            out.append(Violation("schedule", why, rover=trader.name))
    return out
