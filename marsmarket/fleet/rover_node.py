"""One rover as one process: ``marsmarket rover --config rover-r1.toml --connect tcp/HOST:PORT --key KEY``.

The process reads its own file (:mod:`marsmarket.fleet.agentfiles`: its
rover, the roster's ids and keys, its simulated world), connects to its
team's router, declares its bus names and its liveliness token, and joins
the OpTrader's session: it sends a signed
:class:`~marsmarket.bus.session.Hello` with a fresh nonce until the
OpTrader's :class:`~marsmarket.bus.session.Welcome` answers it, then, in the
session, its :class:`~marsmarket.fleet.control.Join` (its speed and instruments, which
the OpTrader checks against its roster, and its start, which the
coordinator's report judges the plan on) until the coordinator's
:class:`~marsmarket.fleet.control.Start` comes.  It then builds the rover
agent the in-process session would build (from its own rover, same seeds
and parameters), with, for a mission, its own body
(:class:`~marsmarket.fleet.body.Body`), and runs it on its loop until the
coordinator says :class:`~marsmarket.fleet.control.Bye` (or leaves, or
:class:`~marsmarket.fleet.control.Refused` it: bad input, exit 2).  A control
message that does not name this process's nonce is refused (counted
``wrong-nonce``).

Crashes and restarts: with ``--journal FILE`` the agent's stable state is
written before every message it sends (:mod:`marsmarket.fleet.journal`).  A
process started again with the same id and journal rejoins with that
state, as a trader restarts in the simulation.  A process that was stopped
(SIGSTOP) or starved of CPU, or one started again, may meanwhile have been
declared dead and its tasks sold again: it hears so from the OpTrader
(:class:`~marsmarket.stack.interfaces.RoverDown`, resent on every report of
a rover it counts dead), drops everything it held and rejoins
empty-handed, as a rover whose radio was off does in the simulation; and
since its completions count only once the OpTrader has recorded them
(:mod:`marsmarket.stack.confirm`), nothing it did while written off counts.
"""

from __future__ import annotations

import json
import logging
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from marsmarket.bus.base import Envelope
from marsmarket.bus.files import refuse_unsafe
from marsmarket.bus.session import Hello, Welcome
from marsmarket.errors import InputError
from marsmarket.fleet.agentfiles import RoverFile
from marsmarket.fleet.body import Body
from marsmarket.fleet.control import Bye, Finish, Join, Ready, Refused, Report, Start, Status, control_name, seeds
from marsmarket.fleet.journal import Journal, Record
from marsmarket.fleet.node import Node, NodeSpec, codec, final_state
from marsmarket.market.context import MarketContext
from marsmarket.market.ledger import Account
from marsmarket.market.messages import token_key
from marsmarket.market.modes import Mode
from marsmarket.market.turns import OPTRADER, Team
from marsmarket.output import check_outputs
from marsmarket.scheduling.atlas import Atlas
from marsmarket.scheduling.scheduler import make_scheduler
from marsmarket.stack.confirm import ConfirmingRover

__all__ = ["RoverNode", "RoverOptions", "run_rover"]

log = logging.getLogger("marsmarket")


@dataclass
class RoverOptions:
    """How long to wait, and where the journal is."""

    journal: str | None = None
    events: str | None = None  # append every trace event to this file as it happens (survives a kill)
    start_timeout: float = 120.0
    status_period: float = 0.2  # wall seconds between hellos (and Joins) until the OpTrader answers
    bye_timeout: float = 30.0  # wall seconds to wait for the coordinator's Bye after the report
    rejoin_timeout: float = 10.0  # wall seconds the OpTrader may be out of sight (this rover's own session lapsed
    # while it was stopped, say: Zenoh's lease is 10 s) before the rover takes it for gone


class RoverNode(Node):
    """The process of one rover."""

    def __init__(self, spec: NodeSpec, file: RoverFile, options: RoverOptions) -> None:
        if spec.agent != file.rover.id:
            raise InputError(f"is the file of rover {file.rover.id!r}, not of {spec.agent!r}", file=file.path)
        if options.journal:
            refuse_unsafe(options.journal, field="--journal", what="journal")  # its state would be ours
        journal = Journal(options.journal, codec()) if options.journal else None
        try:
            record = journal.load() if journal is not None else None  # a corrupt one is refused before joining
        except InputError as exc:
            raise InputError(exc.problem, field=exc.field or "--journal", file=exc.file) from None
        if record is not None and record.agent != spec.agent:
            raise InputError(f"is the journal of {record.agent!r}, not of {spec.agent!r}", field="--journal",
                             file=options.journal)  # fmt: skip
        if record is not None:
            try:
                ConfirmingRover.check_stored(record.state)  # a journal that decodes but holds an ill-typed value
            except InputError as exc:
                raise InputError(exc.problem, field=exc.field, file=options.journal) from None
        check_outputs([("--journal", options.journal), ("--events", options.events)])
        super().__init__(spec, options.events)
        self.file = file
        self.options = options
        self.journal = journal
        self.agent: ConfirmingRover | None = None
        self.body: Body | None = None
        self.start: Start | None = None
        self.restored = False
        self.reported = False
        self.done = False
        self.status = 0
        self._said: tuple[Any, ...] | None = None  # the last Status sent, without its time
        self.refused: Refused | None = None
        self.nonce = self.bus.sessions.nonce.hex()
        self.welcome: Welcome | None = None
        self.op_present = False  # the OpTrader spoke (it welcomed us) since its liveliness token last vanished
        self._op_token = False
        self._asking = False  # out of sight of the OpTrader: Join until it starts us again
        self.bus.sessions.on_peer = self._heard
        self.bus.register(control_name(spec.agent), self._control)
        self.bus.watch_alive(self._alive)
        self.announce()
        self._send_hello()

    # ------------------------------------------------------------ control
    def _send_hello(self) -> None:
        """Ask to join the OpTrader's session until its welcome answers our nonce (it may not be there yet)."""
        if self.welcome is not None or self.done:
            return
        me = control_name(self.spec.agent)
        self.bus.send(me, control_name(OPTRADER), Hello(self.spec.agent, self.nonce))
        self.clock.call_later(self.options.status_period * self.clock.scale, self._send_hello)

    def _send_join(self) -> None:
        """Declare this rover in the session until the coordinator starts us (again, when it was out of sight)."""
        if (self.start is not None and not self._asking) or self.done:
            return
        r = self.file.rover
        inst = None if r.instruments is None else tuple(sorted(r.instruments))
        join = Join(r.id, self.nonce, r.x, r.y, r.speed, inst)
        self.bus.send(control_name(self.spec.agent), control_name(OPTRADER), join)
        self.clock.call_later(self.options.status_period * self.clock.scale, self._send_join)

    def _heard(self, agent: str, generation: int) -> None:
        if agent == OPTRADER:
            self.op_present = True

    def _control(self, env: Envelope) -> None:
        msg = env.message
        if env.sender != control_name(OPTRADER) or getattr(msg, "agent", None) != self.spec.agent:
            return
        if isinstance(msg, Welcome):
            if self.welcome is None and msg.nonce == self.nonce:  # the session admitted it: we are bound
                self.welcome = msg
                self._send_join()
            return
        if getattr(msg, "nonce", None) != self.nonce:  # meant for another process of this rover
            self.bus.sessions.count("wrong-nonce")
            return
        if isinstance(msg, Start):
            self._asking = False
            if self.start is None:
                self._begin(msg)
            self.bus.send(control_name(self.spec.agent), control_name(OPTRADER),
                          Ready(self.spec.agent, self.restored))  # fmt: skip
        elif isinstance(msg, Refused):
            self.refused = msg
            self._quit()
        elif isinstance(msg, Finish) and self.agent is not None:
            self.reported = True
            body = json.dumps(self._final(), allow_nan=False, separators=(",", ":"))
            self.bus.send(control_name(self.spec.agent), control_name(OPTRADER), Report(self.spec.agent, body))
            self.clock.call_later(self.options.bye_timeout * self.clock.scale, self._quit)
        elif isinstance(msg, Bye):
            self._quit()

    def _alive(self, agent: str, here: bool) -> None:
        """The OpTrader's token vanished (a token appearing proves nothing by itself): it is gone unless its
        token is back and it spoke again within a while; we ask it to start us again meanwhile."""
        if agent != OPTRADER:
            return
        self._op_token = here
        if here or not self.op_present:
            return
        self.op_present = False
        if self.start is not None and not self._asking:
            self._asking = True
            self._send_join()
        self.clock.call_later(self.options.rejoin_timeout * self.clock.scale, self._optrader_gone)

    def _optrader_gone(self) -> None:
        if (self.op_present and self._op_token) or self.done:
            return
        # nobody will collect us
        log.error("%s: the OpTrader left (out of sight for %g s); stopping", self.spec.agent,
                  self.options.rejoin_timeout)  # fmt: skip
        self.status = self.status or (0 if self.reported else 1)
        self._quit()

    def _quit(self) -> None:
        self.done = True
        self.clock.stop()

    # ------------------------------------------------------------ the agent
    def _begin(self, start: Start) -> None:
        f = self.file
        self.start = start
        self.clock.epoch, self.clock.scale = start.epoch, start.scale
        name = self.spec.agent
        k = f.index
        streams, waits = seeds(start.seed, len(f.roster))
        cfg, m = start.config, start.mission
        scheduler = make_scheduler(cfg.scheduler, Atlas(f.rover), np.random.default_rng(streams[1 + k]), cfg.pricing)
        team = Team(f.roster)
        ctx = MarketContext(self.clock, self.bus, cfg, team, Mode.parse(start.mode), start.mapa)
        agent = ConfirmingRover(
            ctx, name, Account(name), scheduler, np.random.default_rng(waits[k]), heartbeat_period=m.heartbeat_period,
            observer=self.trace,
            report_while_trading=True,
        )  # fmt: skip
        agent.observer = self.watcher
        self.agent = agent
        if m.execute:
            self.body = Body(f.rover, k, f.roster, f.simulation, m, start.seed, self.clock, self.bus, agent, self.trace)
        record = self.journal.load() if self.journal is not None else None
        if record is not None and (record.epoch, record.agent) != (start.epoch, name):
            record = None  # another run's journal
        now = self.clock.now
        if record is not None:
            agent.recover(record.state)  # its types were checked before joining
            if self.body is not None and record.pose is not None:
                self.body.place(*record.pose)
            self.restored = True
            agent.restart()
            log.info("%s: rejoined from its journal (%d tasks)", name, len(agent.holdings()))
        else:
            self.clock.call_at(0.0, agent.start)
        if self.body is not None:
            self.body.start(max(0.0, now))
        self._keep_status()

    def before_flush(self, batch: list[Envelope]) -> None:
        """Write-ahead: journal the trader's state (once per batch) before any of its messages leaves; and tell
        the coordinator the state if the batch changed it."""
        agent = self.agent
        if agent is None or not agent.alive or self.start is None or all(e.sender.startswith("ctl/") for e in batch):
            return
        if self.journal is not None:
            pose = agent.pose() if self.body is not None else None
            self.journal.write(Record(self.spec.agent, self.start.epoch, agent.stable(), pose))
        self._send_status(changed_only=True)

    def _send_status(self, changed_only: bool = False) -> None:
        """Send this rover's :class:`Status` (with ``changed_only``: only if it says something new)."""
        agent = self.agent
        if agent is None or self.done:
            return
        q = agent.parked
        said = (token_key(q) if q is not None else None, bool(q and q.blocked), len(agent.outbox),
                agent.holdings() if agent.alive else (), agent.current, agent.alive)  # fmt: skip
        if changed_only and said == self._said:
            return
        self._said = said
        self.bus.send(control_name(self.spec.agent), control_name(OPTRADER), Status(self.spec.agent, self.clock.now,
                                                                                    *said))  # fmt: skip

    def _keep_status(self) -> None:
        """Send the status every heartbeat period too (what the coordinator decides the end on is never stale)."""
        if self.agent is None or self.done:
            return
        self._send_status()
        assert self.start is not None
        self.clock.call_later(self.start.mission.heartbeat_period, self._keep_status)

    def _final(self) -> dict[str, Any]:
        agent = self.agent
        assert agent is not None
        extra: dict[str, Any] = {
            "restored": self.restored,
            "executed": agent.executed(),
            "done": list(agent.done),
            "started_at": agent.started_at,
            "last_completion": agent.last_completion,
            "journal_writes": self.journal.writes if self.journal is not None else 0,
            "path": self.body.path if self.body is not None else [],
            "pid": os.getpid(),
        }
        return final_state(self, agent, extra)

    def run(self) -> int:
        """Serve until the coordinator lets this rover go; the exit status."""
        try:
            started = self.clock.run(until=lambda: self.start is not None or self.done,
                                     timeout=self.options.start_timeout)  # fmt: skip
            if not started:
                raise ConnectionError(f"no Start from the OpTrader within {self.options.start_timeout:g} s")
            self.clock.run(until=lambda: self.done)
        finally:
            self.close()
        if self.refused is not None:
            no = self.refused
            raise InputError(f"refused by the OpTrader: {no.problem}", field=f"rover.{no.field}", file=self.file.path)
        return self.status


def run_rover(spec: NodeSpec, file: RoverFile, options: RoverOptions) -> int:
    """Host the rover of ``file`` until its team is done; returns the process's exit status."""
    return RoverNode(spec, file, options).run()
