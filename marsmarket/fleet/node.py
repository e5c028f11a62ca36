"""What every agent process has: a Zenoh session, its loop, the signed bus, presence, and its final state.

A *node* hosts one agent (a rover, or the OpTrader) in one operating-system
process.  It builds the agent exactly as the in-process session would (the
same seeds, the same parameters, the same classes) and hands it the
:class:`~marsmarket.bus.zenoh.ZenohBus` and the
:class:`~marsmarket.bus.wall.WallClock` where the session hands it the
simulated ones; it never calls the agent during the run, it only observes
(as the session does) and, for a rover, steps its body.
"""

from __future__ import annotations

import contextlib
import json
import os
import resource
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey

from marsmarket.bus.base import Envelope
from marsmarket.bus.codec import JsonCodec
from marsmarket.bus.keys import Team, public_bytes
from marsmarket.bus.signing import Signer
from marsmarket.bus.sim import BusObserver
from marsmarket.bus.wall import WallClock
from marsmarket.bus.zenoh import ZenohBus, open_session, session_config
from marsmarket.errors import InputError
from marsmarket.fleet.control import CONTROL_TYPES, owner
from marsmarket.market.messages import Award, Probe, Quiescent, YourTurn, token_key
from marsmarket.market.protocol import AuctionRecord, Trader, TraderObserver
from marsmarket.market.turns import OPTRADER
from marsmarket.stack.interfaces import wire_types
from marsmarket.stack.trace import Trace

__all__ = ["Members", "Node", "NodeSpec", "StreamTrace", "Watcher", "codec", "final_state", "read_stream"]


def codec() -> JsonCodec:
    """The wire format of a node: every agent message, what they carry, and the harness's own messages."""
    return JsonCodec((*wire_types(), *CONTROL_TYPES))


@dataclass
class NodeSpec:
    """Who a node is and how it reaches its team."""

    agent: str
    team: Team
    key: Ed25519PrivateKey
    mode: str = "client"
    listen: Sequence[str] = ()
    connect: Sequence[str] = ()
    tls: str | None = None
    namespace: str = "marsmarket"
    connect_timeout: float = 30.0
    key_file: str | None = None  # where the key and the team's public keys were read from (named in errors)
    team_file: str | None = None  # the agent's file (its roster lists the team's keys)

    def check(self) -> None:
        """The agent is in the team file and its key is the one the team file lists.

        Examples
        --------
        >>> from marsmarket.bus.keys import Ed25519PrivateKey
        >>> NodeSpec("r2", {}, Ed25519PrivateKey.generate(), team_file="team/rover-r2.toml").check()
        Traceback (most recent call last):
            ...
        marsmarket.errors.InputError: team/rover-r2.toml: roster: has no member 'r2'
        """
        listed = self.team.get(self.agent)
        if listed is None:
            raise InputError(f"has no member {self.agent!r}", field="roster", file=self.team_file or "--config")
        if public_bytes(listed) != public_bytes(self.key.public_key()):
            raise InputError(f"not the key {self.team_file or 'the agent file'} lists for {self.agent!r}",
                             field="--key", file=self.key_file)  # fmt: skip


class StreamTrace(Trace):
    """A :class:`~marsmarket.stack.trace.Trace` that also appends every event to a file as it happens.

    One ``write`` per event on a file opened for appending, so the events a
    process recorded survive its being killed (SIGKILL): what a rover did
    before it died (a task completed) is still in its trace.

    Examples
    --------
    >>> import tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "r1.events")
    >>> tr = StreamTrace(path); tr.add(1.0, "complete", rover="r1", task="a"); tr.close()
    >>> [e["task"] for e in read_stream(path)]
    ['a']
    """

    def __init__(self, path: str) -> None:
        super().__init__()
        self.path = path
        self._fd: int | None = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)

    def add(self, t: float, event: str, **fields: Any) -> None:
        super().add(t, event, **fields)
        if self._fd is not None:
            os.write(self._fd, (json.dumps(self.events[-1], separators=(",", ":")) + "\n").encode())

    def close(self) -> None:
        """Stop appending."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def read_stream(path: str) -> list[dict[str, Any]]:
    """The events a :class:`StreamTrace` appended to ``path`` (a torn last line is left out)."""
    out = []
    try:
        with open(path, encoding="utf-8") as fh:
            for line in fh:
                try:
                    out.append(json.loads(line))
                except ValueError:  # the process died in the middle of this write
                    continue
    except FileNotFoundError:
        return []
    return out


class Watcher(TraderObserver):
    """Observes a hosted trader as the session's bridge would: refusals, turns, quiescence, auctions."""

    def __init__(self, clock: WallClock, trace: Trace) -> None:
        self.clock = clock
        self.trace = trace
        self.rejected = 0
        self.turns = 0
        self.rounds = 0
        self.first_quiet: dict[str, Any] | None = None
        self.last_parked_at: float | None = None

    def on_auction_close(self, trader: Trader, record: AuctionRecord) -> None:
        self.trace.add_record(record)

    def on_change(self, trader: Trader, kind: str, award: Award) -> None:
        if kind == "back":
            self.rejected += 1

    def on_token(self, trader: Trader, token: YourTurn | Probe) -> None:
        self.turns = max(self.turns, token.turns)
        self.rounds = max(self.rounds, token.rounds)

    def on_parked(self, trader: Trader, announcement: Quiescent) -> None:
        now = self.clock.now
        self.last_parked_at = now
        self.turns = max(self.turns, announcement.turns)
        self.rounds = max(self.rounds, announcement.rounds)
        if self.first_quiet is None and not announcement.blocked:  # the plan execution starts from
            self.first_quiet = {"key": list(token_key(announcement)), "t": now, "holdings": list(trader.holdings()),
                                "detector": announcement.detector}  # fmt: skip


class Node(BusObserver):
    """One agent process's plumbing (subclasses host the agent)."""

    def __init__(self, spec: NodeSpec, events: str | None = None) -> None:
        ru = resource.getrusage(resource.RUSAGE_SELF)
        self.startup_cpu = ru.ru_utime + ru.ru_stime  # the interpreter and the imports, before any of its work
        spec.check()
        self.spec = spec
        self.clock = WallClock()
        self.codec = codec()
        self.signer = Signer(spec.agent, spec.key)
        cfg = session_config(spec.mode, spec.listen, spec.connect, spec.tls)
        self.session = open_session(cfg, spec.connect_timeout)
        self.bus = ZenohBus(self.session, self.clock, self.codec, self.signer, spec.team, OPTRADER, owner=owner,
                            namespace=spec.namespace, observer=self, before_flush=self.before_flush)  # fmt: skip
        self.trace: Trace = StreamTrace(events) if events else Trace()
        self.watcher = Watcher(self.clock, self.trace)
        self._tokens: list[Any] = []
        self.agent_sent = self.agent_delivered = 0  # the agents' own messages (not the harness's)

    def announce(self) -> None:
        """Declare this agent's liveliness token (its subscribers exist; its vanishing tells the others it died)."""
        self._tokens.append(self.bus.declare_alive(self.spec.agent))

    def on_send(self, env: Envelope) -> None:
        """Every outgoing message, as it is queued."""
        if not env.sender.startswith("ctl/"):
            self.agent_sent += 1

    def before_flush(self, batch: list[Envelope]) -> None:
        """The messages one callback sent are about to leave (subclasses journal then)."""

    def on_deliver(self, env: Envelope) -> None:
        if not env.recipient.startswith("ctl/"):
            self.agent_delivered += 1

    def close(self) -> None:
        """Leave: withdraw the presence token, stop the bus, close the session."""
        for tok in self._tokens:
            with contextlib.suppress(Exception):  # the session may be gone already
                tok.undeclare()
        self.bus.close()
        if isinstance(self.trace, StreamTrace):
            self.trace.close()
        with contextlib.suppress(Exception):
            self.session.close()


def _usage() -> dict[str, float]:
    ru = resource.getrusage(resource.RUSAGE_SELF)
    return {"cpu_user": ru.ru_utime, "cpu_system": ru.ru_stime, "max_rss_kb": float(ru.ru_maxrss)}


def final_state(node: Node, agent: Any, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """A hosted trader's final state as JSON values (what the coordinator builds the run's result from)."""
    w = node.watcher
    state: dict[str, Any] = {
        "agent": node.spec.agent,
        "alive": bool(agent.alive),
        "holdings": list(agent.holdings()) if agent.alive else [],
        "outbox": [[a.award, a.buyer, a.task] for a in agent.outbox.values()],
        "entries": [[e.award, e.task, e.counterparty, e.amount] for e in agent.account.entries],
        "auctions": agent.auctions,
        "awards_made": agent.awards_made,
        "rejected": w.rejected,
        "turns": w.turns,
        "rounds": w.rounds,
        "first_quiet": w.first_quiet,
        "parked": list(token_key(agent.parked)) if agent.parked is not None else None,
        "events": node.trace.events,
        "messages": {**node.bus.stats(), "agent_sent": node.agent_sent, "agent_delivered": node.agent_delivered},
        "latency": node.bus.latency.values,
        "latency_count": node.bus.latency.count,
        "startup_cpu": node.startup_cpu,
        "wakeups": node.clock.wakeups,
        **_usage(),
    }
    if extra:
        state.update(extra)
    json.dumps(state, allow_nan=False)  # fail here, not on the wire
    return state


class Members:
    """Who of a roster is present: a member that authenticated (a hello answered, then its ``Join`` in the
    session with the binding the welcome made), whose liveliness token is declared, and that has spoken in
    its binding since the token last vanished and within a while. A token alone creates nothing; a vanished
    one, or silence, ends a presence (a message that was on its way from a process that died is no proof of
    life).

    Examples
    --------
    >>> m = Members(("r1", "r2"))
    >>> m.hello("r1", "aa"), m.hello("r1", "bb")  # every process not bound yet: the next generation
    (1, 1)
    >>> m.token("r1", True, 0.0); m.token("r2", True, 0.0); sorted(m.present)  # tokens prove nothing
    []
    >>> m.joined("r1", 1, "bb", wall=0.0), sorted(m.present), m.changes()
    (True, ['r1'], [('r1', True)])
    >>> m.hello("r1", "bb") is None, m.hello("r1", "aa")  # bound already; another process: the next one
    (True, 2)
    >>> m.token("r1", False, 3.0); m.heard("r1", 1, wall=1.0); sorted(m.present)  # vanished; a late message
    []
    >>> m.token("r1", True, 4.0); m.heard("r1", 1, wall=2.0); sorted(m.present)  # back, and heard again
    ['r1']
    >>> m.lapse(wall=20.0, timeout=10.0, t=9.0); sorted(m.present), m.gone  # silent too long
    ([], [('r1', 3.0), ('r1', 9.0)])
    """

    _PENDING = 8  # welcomed processes remembered per member until one joins

    def __init__(self, ids: tuple[str, ...]) -> None:
        self.ids = ids
        self.present: set[str] = set()
        self.gone: list[tuple[str, float]] = []
        self.generation: dict[str, int] = {}  # each member's current binding (its process that joined last)
        self.nonce: dict[str, str] = {}  # that binding's nonce (what every control message to it names)
        self.welcomed: dict[str, list[str]] = {a: [] for a in ids}  # nonces welcomed since (the last few)
        self._tokens: set[str] = set()
        self._heard: dict[str, float] = {}  # wall time of the binding's last message since its token vanished
        self._changes: list[tuple[str, bool]] = []

    def hello(self, agent: str, nonce: str) -> int | None:
        """The generation to welcome ``agent``'s hello of ``nonce`` with, or None when that nonce's process is
        bound already (a replayed or late hello: not answered).

        Every process not bound yet gets the one after the current binding's: generations grow by one per
        process that joins, however many hellos (a replayed one from an earlier run too) were answered."""
        if self.nonce.get(agent) == nonce:
            return None
        welcomed = self.welcomed[agent]
        if nonce not in welcomed:
            welcomed.append(nonce)
            del welcomed[: -self._PENDING]
        return self.generation.get(agent, 0) + 1

    def processes(self, agent: str) -> list[str]:
        """The nonces of ``agent``'s processes that may be listening: its binding's and those welcomed since."""
        bound = self.nonce.get(agent)
        return ([bound] if bound else []) + [n for n in self.welcomed.get(agent, []) if n != bound]

    def joined(self, agent: str, generation: int, nonce: str, wall: float) -> bool:
        """``agent``'s process of ``generation`` (in the session) said its nonce: whether it is a new binding
        (then it counts as arriving, present before or not). The gate refuses an older generation before this."""
        if generation < self.generation.get(agent, 0):
            return False
        new = generation > self.generation.get(agent, 0)
        self.generation[agent], self.nonce[agent] = generation, nonce
        self.welcomed[agent] = []
        self._heard[agent] = wall
        self._update(agent, 0.0, arrived=new)
        return new

    def heard(self, agent: str, generation: int, wall: float) -> None:
        """A message of ``agent``'s ``generation`` was accepted at ``wall`` (monotonic seconds)."""
        if self.generation.get(agent) == generation:
            self._heard[agent] = wall
            self._update(agent, 0.0)

    def token(self, agent: str, here: bool, t: float) -> None:
        """``agent``'s liveliness token appeared or vanished (at mission time ``t``)."""
        if here:
            self._tokens.add(agent)
        else:
            self._tokens.discard(agent)
            self._heard.pop(agent, None)
        self._update(agent, t)

    def lapse(self, wall: float, timeout: float, t: float) -> None:
        """End the presence of every member not heard from for ``timeout`` wall seconds."""
        for agent in sorted(self.present):
            if wall - self._heard.get(agent, wall) > timeout:
                del self._heard[agent]
                self._update(agent, t)

    def changes(self) -> list[tuple[str, bool]]:
        """The arrivals (True) and departures (False) since the last call, in order."""
        out, self._changes = self._changes, []
        return out

    def _update(self, agent: str, t: float, arrived: bool = False) -> None:
        was = agent in self.present
        now = agent in self.generation and agent in self._tokens and agent in self._heard
        if now:
            self.present.add(agent)
        else:
            self.present.discard(agent)
        if now and (arrived or not was):
            self._changes.append((agent, True))
        elif was and not now:
            self.gone.append((agent, t))
            self._changes.append((agent, False))
