"""The mission trace: a header line, then one JSON event per line, with the sim time.

The file format (header, ``pose`` and ``route`` lines, the version) is
:mod:`marsmarket.formats.trace`.  Events (key ``event``): the market's
``auction``, ``bid``, ``award`` (as each auction closes, before and during
execution), ``refuse`` (a buyer sent an award back) and ``quiescent``; the
rovers' ``start``, ``arrive``, ``characterise``, ``complete``, ``fail``,
``give-back``, ``terminate`` (an executing task sold or rescheduled), their
``route`` (schedule changes) and ``pose`` (positions and headings at a
fixed rate); the OpTrader's ``done`` (it learned of a completion),
``heartbeat-lost``, ``re-auction``, ``discover``, ``rejoin`` (a rover
declared dead was only silent), ``mission-over`` (it ended the mission, with
its ``reason``, and every live rover heard it); the environment's
``death`` (with where the rover stopped), ``stuck``, ``blackout-start``,
``blackout-end``, ``radio-off``, ``radio-on``.  Every event has ``t`` (sim seconds since the first
auction) and ``seq`` (order of recording); lines are sorted by ``(t, seq)``.
The same seed gives the same file, byte for byte.

The file is written by :func:`marsmarket.output.write_output` (atomic, the
same rules and file mode as every other output).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from marsmarket.bus.base import Envelope
from marsmarket.formats.trace import encode, end_record, header
from marsmarket.io import problem_to_dict
from marsmarket.market.messages import AwardReject
from marsmarket.market.protocol import AuctionRecord
from marsmarket.market.result import MarketMonitor
from marsmarket.market.turns import OPTRADER
from marsmarket.output import write_output
from marsmarket.problem import Problem
from marsmarket.stack.interfaces import ExecutiveObserver
from marsmarket.stack.observers import OpTraderObserver, RoverObserver
from marsmarket.stack.options import MissionOptions
from marsmarket.stack.rover import RoverAgent
from marsmarket.stack.tasks import Node, NodeState
from marsmarket.stack.world import Crater

if TYPE_CHECKING:
    from marsmarket.market.session import MarketSession

__all__ = ["Trace", "TraceMonitor", "mission_header", "write_trace"]


def _r(t: float) -> float:
    return round(float(t), 6)


def _mm(x: float) -> float:
    return round(float(x), 3)


class Trace(ExecutiveObserver, RoverObserver, OpTraderObserver):
    """Collects the events of every layer (it is each layer's observer).

    Examples
    --------
    >>> tr = Trace(); tr.add(1.0, "start", rover="r1", task="rock-01"); tr.events[0]["event"]
    'start'
    """

    def __init__(self, head: Mapping[str, Any] | None = None) -> None:
        self.header: dict[str, Any] = dict(head) if head is not None else header()
        self.events: list[dict[str, Any]] = []

    def add(self, t: float, event: str, **fields: Any) -> None:
        """Record one event at sim time ``t``."""
        self.events.append({"t": _r(t), "seq": len(self.events), "event": event, **fields})

    def sorted_events(self) -> list[dict[str, Any]]:
        """The events in ``(t, seq)`` order."""
        return sorted(self.events, key=lambda e: (e["t"], e["seq"]))

    def count(self, event: str) -> int:
        """Number of events of one kind."""
        return sum(1 for e in self.events if e["event"] == event)

    # ------------------------------------------------------------ market
    def add_record(self, rec: AuctionRecord) -> None:
        """Auction, bid and award events of one cleared auction."""
        self.add(rec.opened_at, "auction", auction=rec.auction, auctioneer=rec.auctioneer, offered=len(rec.offered))
        cleared = rec.closes_at if rec.closed_at is None else rec.closed_at  # it clears once the answers are in
        for bidder in sorted(rec.bids):
            bid = rec.bids[bidder]
            self.add(cleared, "bid", auction=rec.auction, auctioneer=rec.auctioneer, bidder=bidder,
                     tasks=len(bid.prices))  # fmt: skip
        for a in rec.awards:
            self.add(cleared, "award", auction=rec.auction, seller=a.seller, buyer=a.buyer, task=a.task,
                     price=_r(a.price))  # fmt: skip

    def add_refusal(self, t: float, seller: str, buyer: str, task: str, award: str) -> None:
        """A buyer sent an award back (its route changed since it bid)."""
        self.add(t, "refuse", seller=seller, buyer=buyer, task=task, award=award)

    # ------------------------------------------------------------ rovers' state
    def add_poses(self, t: float, poses: Mapping[str, tuple[float, float, float]]) -> None:
        """One ``pose`` line: ``[x, y, heading]`` of each rover in ``poses`` (mm and 0.1 degree precision).

        Examples
        --------
        >>> tr = Trace(); tr.add_poses(2.0, {"r1": (1.23456, 2.0, 90.04)}); tr.events[0]["rovers"]
        {'r1': [1.235, 2.0, 90.0]}
        """
        self.add(t, "pose", rovers={r: [_mm(x), _mm(y), round(float(h), 1)] for r, (x, y, h) in poses.items()})

    def add_route(self, t: float, rover: str, tasks: Sequence[str], cost: float) -> None:
        """One ``route`` line: the tasks ``rover`` holds now, in order, and its scheduler's cost of them.

        Examples
        --------
        >>> tr = Trace(); tr.add_route(8.0, "r1", ("a",), 5.5); tr.events[0]["tasks"], tr.events[0]["cost"]
        (['a'], 5.5)
        """
        self.add(t, "route", rover=rover, tasks=list(tasks), cost=_r(cost))

    # ------------------------------------------------------------ layers
    def on_state(self, rover: str, node: Node, t: float) -> None:
        if node.kind == "approach" and node.state is NodeState.DONE:
            self.add(t, "arrive", rover=rover, task=node.parent.task if node.parent else "")
        elif node.kind == "measure" and node.state is NodeState.RUNNING:
            self.add(t, "characterise", rover=rover, task=node.parent.task if node.parent else "")

    def on_exception(self, rover: str, node: Node, reason: str, handled: bool, t: float) -> None:
        root = node
        while root.parent is not None:
            root = root.parent
        self.add(t, "fail", rover=rover, task=root.task, node=node.id, reason=reason, handled=handled)

    def on_start(self, rover: str, task: str, t: float) -> None:
        self.add(t, "start", rover=rover, task=task)

    def on_complete(self, rover: str, task: str, t: float) -> None:
        self.add(t, "complete", rover=rover, task=task)

    def on_give_back(self, rover: str, task: str, reason: str, t: float) -> None:
        self.add(t, "give-back", rover=rover, task=task, reason=reason)

    def on_terminate(self, rover: str, task: str, reason: str, t: float) -> None:
        self.add(t, "terminate", rover=rover, task=task, reason=reason)

    def on_done(self, task: str, rover: str, t: float) -> None:
        self.add(t, "done", task=task, rover=rover)

    def on_silence(self, rover: str, t: float, last_heard: float) -> None:
        self.add(t, "heartbeat-lost", rover=rover, last_heard=_r(last_heard))

    def on_orphan(self, task: str, source: str | None, reason: str, t: float) -> None:
        self.add(t, "re-auction", task=task, **{"from": source}, reason=reason)

    def on_discover(self, task: str, rover: str, t: float) -> None:
        self.add(t, "discover", task=task, rover=rover)

    def on_rejoin(self, rover: str, t: float) -> None:
        self.add(t, "rejoin", rover=rover)

    def on_mission_over(self, reason: str, t: float) -> None:
        self.add(t, "mission-over", reason=reason)

    # ------------------------------------------------------------ output
    def lines(self) -> list[str]:
        """The header line, then the events' JSON lines, sorted, then the end record."""
        events = self.sorted_events()
        return [encode(self.header), *(encode(e) for e in events), encode(end_record(events))]


class TraceMonitor(MarketMonitor):
    """Writes every cleared auction, refusal and schedule change of a mission into ``trace`` (it only observes).

    ``agents`` (the rover agents) are set once the session has built them;
    :meth:`note_routes` runs after every message, every cleared auction and
    every control tick of the mission.
    """

    def __init__(self, trace: Trace) -> None:
        self.trace = trace
        self.agents: list[RoverAgent] = []
        self.held: dict[str, tuple[str | None, tuple[int, ...]]] = {}

    def note_routes(self, now: float) -> None:
        """A ``route`` event for every live rover whose holdings changed since the last look."""
        for a in self.agents:
            key = (a.committed, a.scheduler.route)  # cheaper to compare than the holdings' ids
            if a.alive and key != self.held.get(a.name, (None, ())):
                self.held[a.name] = key
                self.trace.add_route(now, a.name, a.holdings(), a.scheduler.cost())

    def on_message(self, session: MarketSession, env: Envelope) -> None:
        msg = env.message
        if isinstance(msg, AwardReject):
            self.trace.add_refusal(session.sim.now, msg.seller, msg.buyer, msg.task, msg.award)
        self.note_routes(session.sim.now)

    def on_auction_close(self, session: MarketSession, record: AuctionRecord) -> None:
        self.trace.add_record(record)
        self.note_routes(session.sim.now)


def mission_header(
    problem: Problem, options: MissionOptions, session: MarketSession, craters: Sequence[Crater]
) -> dict[str, Any]:
    """The header's ``scenario`` and ``mission`` of a mission (:mod:`marsmarket.formats.trace`).

    Examples
    --------
    >>> from marsmarket.market.session import MarketSession
    >>> from marsmarket.scenarios import mars
    >>> p = mars(0, rocks=2, rovers=1)
    >>> h = mission_header(p, MissionOptions(), MarketSession(p, "otnorm", 1), ())
    >>> h["mission"]["mode"], h["mission"]["pose_rate"], len(h["scenario"]["tasks"])
    ('otnorm', 2.0, 2)
    """
    o, s = options, session
    out: dict[str, Any] = {
        "mode": s.mode.value,
        "mapa": s.mapa,
        "optrader": OPTRADER,
        "seed": s.seed,
        "sync": s.config.sync,
        "clearing": s.config.clearing,
        "contracts": s.config.contracts,
        "pricing": s.config.pricing,
        "control_rate": o.control_rate,
        "pose_rate": o.pose_rate,
        "craters": [[c.x, c.y, c.radius] for c in craters],
    }
    if o.region:
        out["region"] = [[x, y] for x, y in o.region]
    if o.survey:
        out["survey"] = [t.id for t in problem.tasks if t.id in o.survey]
    if o.hidden:
        out["hidden"] = problem_to_dict(replace(problem, tasks=o.hidden))["tasks"]
    out["faults"] = {
        "kill": [[r, t] for r, t in o.kill],
        "blackout": [[a, b] for a, b in o.blackout],
        "stuck": [[r, t, d] for r, t, d in o.stuck],
    }
    return {"scenario": problem_to_dict(problem), "mission": out}


def write_trace(trace: Trace, path: str | os.PathLike[str]) -> None:
    """Write ``trace`` as JSON lines to ``path`` (through :func:`marsmarket.output.write_output`).

    Raises
    ------
    InputError
        When the file cannot be written.

    Examples
    --------
    >>> import os, tempfile
    >>> tr = Trace(); tr.add(0.5, "death", rover="r2")
    >>> p = os.path.join(tempfile.mkdtemp(), "t.jsonl"); write_trace(tr, p)
    >>> for line in open(p): print(line, end="")
    {"schema":"marsmarket-trace","version":2}
    {"t":0.5,"seq":0,"event":"death","rover":"r2"}
    {"t":0.5,"seq":1,"event":"end","events":1}
    """
    write_output(path, "".join(line + "\n" for line in trace.lines()))
