"""The OpTrader as one process, and the team's coordinator: ``marsmarket optrader --config optrader.toml ...``.

Its Zenoh session is the team's router.  It opens a fresh session
(:mod:`marsmarket.bus.session`), welcomes each rover process's hello, and
waits until every rover of its roster is present (authenticated: a
liveliness token is no proof) and has joined
(:class:`~marsmarket.fleet.control.Join`: a speed or instruments other than
the roster's is bad input: the rover is
:class:`~marsmarket.fleet.control.Refused`, the others let go, exit 2),
fixes the epoch (mission time 0, a moment ahead), builds the OpTrader agent
the in-process session would build (from its file's tasks and roster) and
sends every rover process a :class:`~marsmarket.fleet.control.Start` until
it is ready (again to a rover process that comes back).  It then only
watches: the market's end is the traders' own quiescence (every live rover
parked on the OpTrader's announcement, nothing in flight); a mission's end
is the OpTrader agent's ``finished`` (every known task done or lost), as in
the in-process mission.  Then it collects every rover's final state and
builds the same result as ``marsmarket run`` (:mod:`marsmarket.fleet.report`),
judged on the problem of its tasks, its roster and the starts the rovers
declared when they joined (:meth:`OpNode.judged`): no agent, and no
process, needs the scenario file.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import time
from dataclasses import dataclass, field
from typing import IO, Any

import numpy as np

from marsmarket.bus.base import Envelope
from marsmarket.bus.session import Hello, Welcome
from marsmarket.errors import InputError
from marsmarket.fleet.agentfiles import OpTraderFile
from marsmarket.fleet.control import Bye, Finish, FleetMission, Join, Ready, Refused, Report, Start, Status
from marsmarket.fleet.control import control_name as control_name
from marsmarket.fleet.control import seeds as seed_streams
from marsmarket.fleet.node import Members, Node, NodeSpec, final_state
from marsmarket.fleet.report import FleetRun, fleet_result
from marsmarket.market.context import MarketContext
from marsmarket.market.ledger import Account
from marsmarket.market.messages import token_key
from marsmarket.market.modes import MarketConfig, Mode
from marsmarket.market.turns import OPTRADER, Team
from marsmarket.problem import Problem, Rover
from marsmarket.stack.optrader import OpTraderAgent

__all__ = ["OpNode", "OpOptions", "run_optrader"]

log = logging.getLogger("marsmarket")


@dataclass
class OpOptions:
    """The run the coordinator opens, and how long it waits."""

    mode: str = "otnorm"
    mapa: int = 1
    seed: int = 0
    config: MarketConfig = field(default_factory=MarketConfig)
    mission: FleetMission = field(default_factory=FleetMission)
    scale: float = 1.0
    lead: float = 0.5  # wall seconds between Start and mission time 0
    join_timeout: float = 120.0  # wall seconds to wait for every rover
    timeout: float = 3600.0  # wall seconds the whole run may take
    finish_timeout: float = 5.0  # wall seconds to collect the rovers' reports
    events: IO[str] | None = None  # JSON lines for a driver: start, quiescent, end
    hold: str | None = None  # a driver's file: while it exists, the run does not end (a security check runs)
    returning: str | None = None  # a driver's file: while it exists, a rover is due back (a restart, a pause's end)
    rejoin_timeout: float = 10.0  # wall seconds a team with no rover present waits without a driver's file


class OpNode(Node):
    """The OpTrader's process, coordinating the team."""

    def __init__(self, spec: NodeSpec, file: OpTraderFile, options: OpOptions) -> None:
        super().__init__(spec)
        self.file = file
        self.options = options
        self.robots = file.roster.ids
        self.joined: dict[str, Join] = {}  # each rover's first Join (its start: what the plan is judged on)
        self.refusal: InputError | None = None
        self.presence = Members(self.robots)
        self.ready: set[str] = set()
        self.status: dict[str, Status] = {}
        self.planned: dict[str, tuple[str, ...]] = {}  # each rover's holdings as it first reported them parked
        self.reports: dict[str, dict[str, Any]] = {}
        self.op: OpTraderAgent | None = None
        self.start_msg: Start | None = None  # the run's Start (each rover's names its agent and nonce)
        self.phase = "join"
        self.stopped = "done"
        self.quiet_at: float | None = None
        self._empty_since: float | None = None
        self._starting = False  # the timer resending Start to the rovers not ready yet is armed
        self._checking = False  # a check of the run's end is deferred to the end of this callback
        self._finishing = False  # the reports are being collected
        self.session_id = self.bus.sessions.create()
        self.bus.sessions.on_peer = self._heard
        self.bus.register(control_name(OPTRADER), self._control)
        self.bus.watch_alive(self._alive)
        self.announce()

    def _event(self, event: str, **fields: Any) -> None:
        out = self.options.events
        if out is not None:
            out.write(json.dumps({"event": event, **fields}) + "\n")
            out.flush()

    # ------------------------------------------------------------ control
    def _t(self) -> float | None:
        return self.clock.now if self.op is not None else None

    def _alive(self, agent: str, here: bool) -> None:
        """A liveliness token appeared (no proof by itself) or vanished (a present rover is gone)."""
        self.presence.token(agent, here, self._t() or 0.0)
        self._arrivals()

    def _arrivals(self) -> None:
        """Say who arrived (by authentication: start it, again) and who left."""
        for agent, here in self.presence.changes():
            if here:
                self.ready.discard(agent)
                self._starts_due()
            self._event("here" if here else "gone", agent=agent, t=self._t())

    def _heard(self, agent: str, generation: int) -> None:
        """A message of ``agent``'s process of ``generation`` was accepted (it speaks in our session)."""
        if agent in self.file.roster.by_id:
            self.presence.heard(agent, generation, time.monotonic())
            self._arrivals()

    def _control(self, env: Envelope) -> None:
        msg, who = env.message, env.sender.removeprefix("ctl/")
        if getattr(msg, "agent", None) != who or who not in self.file.roster.by_id:
            return
        if isinstance(msg, Hello):
            generation = self.presence.hello(who, msg.nonce)
            if generation is None:  # that process is bound: a late or replayed hello changes nothing
                self.bus.sessions.count("replay")
                return
            self.bus.sessions.count("hellos")
            welcome = Welcome(who, msg.nonce, self.session_id.hex(), generation)
            self.bus.send(control_name(OPTRADER), control_name(who), welcome)
            if self.refusal is not None:  # the run is refused: let this process go at once
                self.bus.send(control_name(OPTRADER), control_name(who), Bye(who, msg.nonce))
            return
        if who not in self.presence.nonce and not isinstance(msg, Join):
            return  # bound by no Join yet
        if isinstance(msg, Join):
            self.presence.joined(who, self.bus.sessions.generation(who), msg.nonce, time.monotonic())
            self._arrivals()
            self.ready.discard(who)  # a rover that asks again (it lost sight of us) is started again
            self._starts_due()
            self._join(msg)
        elif isinstance(msg, Ready):
            self.ready.add(who)
        elif isinstance(msg, Status) and msg.agent == who:
            self.status[who] = msg
            self._check_soon()
            fq = self.watcher.first_quiet
            if fq is not None and msg.parked is not None and list(msg.parked) == fq["key"]:
                self.planned.setdefault(who, msg.holdings)
        elif isinstance(msg, Report) and msg.agent == who:
            self.reports[who] = json.loads(msg.body)

    def _join(self, msg: Join) -> None:
        """Check a rover's declared capabilities against the roster (every Join, a new process's too)."""
        if self.refusal is not None:
            return
        member = self.file.roster.by_id[msg.agent]
        where = self.file.roster_field(msg.agent)
        for name, theirs, ours in (("speed", msg.speed, member.speed), ("instruments", msg.instruments,
                                                                        member.instruments)):  # fmt: skip
            if theirs != ours:
                said, listed = (f"{v:g}" if isinstance(v, float) else _shown(v) for v in (theirs, ours))
                problem = f"rover {msg.agent!r} joined with {name} {said}, the roster says {listed}"
                refused = Refused(msg.agent, msg.nonce, name, problem)
                self.bus.send(control_name(OPTRADER), control_name(msg.agent), refused)
                self.refusal = InputError(problem, field=f"{where}.{name}", file=self.file.path)
                self.clock.stop()
                return
        self.joined.setdefault(msg.agent, msg)

    def judged(self) -> Problem:
        """The problem the run's report judges the plan on: the OpTrader's tasks and field, each rover of the
        roster with its capabilities and the start it declared when it joined."""
        rovers = []
        for m in self.file.roster.members:
            j = self.joined[m.id]
            rovers.append(Rover(m.id, j.x, j.y, m.speed, None if m.instruments is None else frozenset(m.instruments)))
        f = self.file
        return Problem(tuple(rovers), f.tasks, name=f.team, width=f.width, height=f.height)

    def _starts_due(self) -> None:
        """A present rover may need a Start: (re)arm the timer that sends it until the rover is ready."""
        if not self._starting and self.phase in ("market", "mission"):
            self._starting = True
            self.clock.call_later(0.0, self._send_starts)

    def _send_starts(self) -> None:
        """Send Start to every present rover not ready yet, again every 0.2 s while there is one (only then)."""
        self._starting = False
        if self.phase not in ("market", "mission"):
            return
        assert self.start_msg is not None
        waiting = [r for r in self.robots if r not in self.ready and r in self.presence.present]
        for r in waiting:
            start = dataclasses.replace(self.start_msg, agent=r, nonce=self.presence.nonce[r])
            self.bus.send(control_name(OPTRADER), control_name(r), start)
        if waiting:
            self._starting = True
            self.clock.call_later(0.2 * self.clock.scale, self._send_starts)

    def _let_go(self) -> None:
        """Say :class:`Bye` to every rover process that joined or was welcomed (and has not joined yet)."""
        for r in self.robots:
            for nonce in self.presence.processes(r):
                self.bus.send(control_name(OPTRADER), control_name(r), Bye(r, nonce))

    # ------------------------------------------------------------ the run
    def _open(self) -> None:
        o, f = self.options, self.file
        self.clock.epoch, self.clock.scale = time.time() + o.lead, o.scale
        streams, _ = seed_streams(o.seed, len(self.robots))
        m = o.mission
        ctx = MarketContext(self.clock, self.bus, o.config, Team(self.robots), Mode.parse(o.mode), o.mapa)
        op = OpTraderAgent(
            ctx, Account(OPTRADER), np.random.default_rng(streams[0]), f.tasks, f.roster,
            heartbeat_period=m.heartbeat_period,
            heartbeat_timeout=m.heartbeat_timeout, observer=self.trace, watch_while_trading=True, acknowledge=True,
            may_return=self._may_return,
        )  # fmt: skip
        op.observer = self.watcher
        self.op = op
        self.start_msg = Start("", "", self.clock.epoch, o.scale, Mode.parse(o.mode).value, o.mapa, o.seed,
                               o.config, m)  # fmt: skip
        self.clock.call_at(0.0, op.start)
        self.phase = "mission" if m.execute else "market"
        self._event("start", epoch=self.clock.epoch, scale=o.scale)
        self._send_starts()
        self._tick()

    def _live(self) -> list[str]:
        assert self.op is not None
        return [r for r in self.robots if r not in self.op.dead]

    def _may_return(self) -> bool:
        """Whether a rover declared dead still runs (present: its token has not vanished): stopped or starved, or a
        new process of it, it will rejoin, so the tasks only it can do are not lost yet."""
        assert self.op is not None
        return any(r in self.presence.present for r in self.op.dead)

    def _market_settled(self) -> bool:
        """Every live trader parked on the OpTrader's (non-blocked) announcement, nothing in flight."""
        op = self.op
        assert op is not None
        q = op.parked
        if q is None or q.blocked or op.outbox or op.census or any(op.notify.values()) or op.offerable():
            return False
        if self._may_return():  # a rover declared dead by mistake rejoins first
            return False
        key = token_key(q)
        for r in self._live():
            st = self.status.get(r)
            if st is None or st.parked != key or st.outbox:
                return False
        return True

    def before_flush(self, batch: list[Envelope]) -> None:
        """The OpTrader (or this node) sent something: its state changed, the run may have ended."""
        self._check_soon()

    def _check_soon(self) -> None:
        """Check the run's end right after this callback (once however many events asked)."""
        if not self._checking and self.op is not None:
            self._checking = True
            self.clock.defer(self._check)

    def _tick(self) -> None:
        """The checks that time alone decides (a silent rover, a deserted team, the mission's time cap), every
        heartbeat period; every 0.1 s only while a driver holds a decided run (its file is polled)."""
        self._check()
        if self.phase == "done" or self._finishing:
            return
        held = self.phase == "finish" and self.options.hold is not None
        period = 0.1 * self.clock.scale if held else self.options.mission.heartbeat_period
        self.clock.call_later(period, self._tick)

    def _check(self) -> None:
        self._checking = False
        if self._finishing:
            return
        op = self.op
        assert op is not None
        now = self.clock.now
        if self.quiet_at is None and self.watcher.first_quiet is not None:
            self.quiet_at = self.watcher.first_quiet["t"]
            self._event("quiescent", t=self.quiet_at)
        self.presence.lapse(time.monotonic(), self.options.rejoin_timeout, now)  # silent as long as a lease
        self._arrivals()
        if self.phase in ("market", "mission") and self._deserted(now):
            self.stopped, self.phase = "no-rovers", "finish"  # no rover left: nothing can happen
        elif self.phase == "market" and self._market_settled():
            self.phase = "finish"
        elif self.phase == "mission" and self.quiet_at is not None:
            if op.ended is not None:  # the OpTrader ended the mission and every live rover heard it
                self.stopped, self.phase = op.ended, "finish"
            elif now - self.quiet_at > self.options.mission.max_time:
                self.stopped, self.phase = "time-cap", "finish"
        if self.phase == "finish" and self.options.hold is not None and os.path.exists(self.options.hold):
            return  # decided; ends once the driver lets go (the tick polls its file)
        if self.phase == "finish":
            self._finishing = True
            self._event("end", t=now, stopped=self.stopped)
            self._finish_round(time.monotonic() + self.options.finish_timeout)

    def _deserted(self, now: float) -> bool:
        """No rover is left to act: none is present (its liveliness token) and none is due back, since every
        rover was declared dead or for a while (the OpTrader declares no one dead while it hears no one, as if its
        own radio were off). Due back: a driver's ``returning`` file exists; a while: the heartbeat timeout with
        such a file, else at least ``rejoin_timeout`` wall seconds too (a rover whose session lapsed reconnects)."""
        o = self.options
        returning = o.returning is not None and os.path.exists(o.returning)
        if returning or any(r in self.presence.present for r in self.robots):
            self._empty_since = None
            return False
        if not self._live():
            return True
        if self._empty_since is None:
            self._empty_since = now
        wait = o.mission.heartbeat_timeout
        if o.returning is None:
            wait = max(wait, o.rejoin_timeout * self.clock.scale)
        return now - self._empty_since > wait

    def _finish_round(self, until: float) -> None:
        waiting = [r for r in self.robots if r not in self.reports and r in self.presence.present]
        if not waiting or time.monotonic() > until:
            self.phase = "done"
            self._let_go()
            self.clock.stop()
            return
        for r in waiting:
            self.bus.send(control_name(OPTRADER), control_name(r), Finish(r, self.presence.nonce[r]))
        self.clock.call_later(0.25 * self.clock.scale, lambda: self._finish_round(until))

    def _all_joined(self) -> bool:
        return self.refusal is not None or set(self.robots) <= self.presence.present & set(self.joined)

    def _refused(self) -> None:
        """A rover's Join contradicts the roster: let every rover go and say so (bad input)."""
        assert self.refusal is not None
        self._let_go()
        # a rover that had not said hello yet is welcomed and let go for a while (up to 2 s)
        self.clock.run(until=lambda: all(self.presence.processes(r) for r in self.robots), timeout=2.0)
        time.sleep(0.05)  # let the Refused and Bye messages leave before the session closes
        raise self.refusal

    def run(self) -> tuple[dict[str, Any], Problem]:
        """Run the team to its end; the run's result (``marsmarket run``'s JSON and the transport's) and the
        problem it was judged on (:meth:`judged`)."""
        wall = time.perf_counter()
        try:
            joined = self.clock.run(until=self._all_joined, timeout=self.options.join_timeout)
            if self.refusal is not None:
                self._refused()
            if not joined:
                missing = sorted(set(self.robots) - (self.presence.present & set(self.joined)))
                raise ConnectionError(f"rovers not joined after {self.options.join_timeout:g} s: {missing}")
            self._open()
            opened = time.perf_counter()
            ended = self.clock.run(until=lambda: self.phase == "done" or self.refusal is not None,
                                   timeout=self.options.timeout)  # fmt: skip
            if self.refusal is not None:
                self._refused()
            if not ended:
                self.stopped = "timeout"
                self._event("end", t=self.clock.now, stopped=self.stopped)
                self._let_go()  # unreported, as at the end of a run
            op = self.op
            assert op is not None
            mine = final_state(self, op, {"pid": os.getpid()})
            time.sleep(0.05)  # let the Bye messages leave before the session closes
        finally:
            self.close()
        problem = self.judged()
        result = fleet_result(self._record(problem), mine, wall_time=time.perf_counter() - wall,
                              market_wall=time.perf_counter() - opened)  # fmt: skip
        return result, problem

    def _record(self, problem: Problem) -> FleetRun:
        """What the run's result is built from (:mod:`marsmarket.fleet.report` reads no node)."""
        assert self.op is not None
        o = self.options
        holdings = {r: st.holdings for r, st in self.status.items()}
        return FleetRun(problem, self.robots, self.op, o.config, o.mission, o.seed, o.scale, self.reports,
                        self.planned, holdings, self.stopped, self.clock.now, tuple(self.presence.gone))  # fmt: skip


def _shown(value: object) -> str:
    """Instruments as an error says them: ``any`` (``None``), ``none`` or the sorted list.

    Examples
    --------
    >>> _shown(None), _shown(()), _shown(("camera", "drill"))
    ('any', 'none', 'camera, drill')
    """
    if value is None:
        return "any"
    items = list(value) if isinstance(value, (tuple, list)) else [value]
    return ", ".join(str(v) for v in items) or "none"


def run_optrader(spec: NodeSpec, file: OpTraderFile, options: OpOptions) -> tuple[dict[str, Any], Problem]:
    """Host the OpTrader of ``file`` and coordinate the team to the end; the result and the judged problem."""
    return OpNode(spec, file, options).run()
