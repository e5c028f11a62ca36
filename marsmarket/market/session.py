"""A market run: the traders on a simulated bus, from the first auction to quiescence.

The session is the *harness*, not a participant (Goldberg et al. 2003,
Sec. 5; SimPy-style): it builds one OpTrader and one RoboTrader per rover on
an in-process bus, owns the simulation clock and the seeds, starts the
traders and runs the clock until every live trader has heard the
quiescence announcement.  It never calls a trader during the run: turns,
deadlines and quiescence are the traders' own messages and timers
(:mod:`marsmarket.market.traders`).  It can crash and restart a trader (an
environment fault, like a process kill) and it observes, for monitors and
reports.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import TypeVar

import numpy as np

from marsmarket.bus.base import Envelope
from marsmarket.bus.sim import BusObserver, Codec, Faults, SimBus, Simulation
from marsmarket.errors import InputError
from marsmarket.market.constrained import constrained_refusal
from marsmarket.market.context import MarketContext
from marsmarket.market.ledger import Account, Ledger
from marsmarket.market.messages import Award, Probe, Quiescent, YourTurn
from marsmarket.market.modes import MarketConfig, Mode
from marsmarket.market.optrader import OpTrader
from marsmarket.market.protocol import AuctionRecord, Trader, TraderObserver, TraderStatus
from marsmarket.market.result import MarketMonitor, MarketResult
from marsmarket.market.robotrader import RoboTrader
from marsmarket.market.roster import Member, Roster
from marsmarket.market.turns import OPTRADER, Sync, Team
from marsmarket.plan import Plan
from marsmarket.problem import Problem, Task
from marsmarket.scheduling.atlas import Atlas
from marsmarket.scheduling.scheduler import Scheduler, make_scheduler

__all__ = ["AgentFactory", "MarketSession", "run_market"]

_C = TypeVar("_C")


class AgentFactory:
    """Builds the traders of a session; a mission subclasses it to build whole rover agents."""

    def robot(
        self, ctx: MarketContext, name: str, account: Account, scheduler: Scheduler, jitter: np.random.Generator
    ) -> RoboTrader:
        """The trader of rover ``name``."""
        return RoboTrader(ctx, name, account, scheduler, jitter)

    def optrader(
        self, ctx: MarketContext, account: Account, rng: np.random.Generator, tasks: Sequence[Task], roster: Roster
    ) -> OpTrader:
        """The OpTrader of the scientists' ``tasks``, with the team's ``roster``."""
        return OpTrader(ctx, account, rng, tasks, roster)


class _Bridge(BusObserver, TraderObserver):
    """Forwards bus and trader events to the session and its monitor."""

    def __init__(self, session: MarketSession) -> None:
        self.session = session

    def on_deliver(self, env: Envelope) -> None:
        self.session.monitor.on_message(self.session, env)

    def on_drop(self, env: Envelope, reason: str) -> None:
        self.session.monitor.on_drop(self.session, env, reason)

    def on_status(self, trader: Trader, status: TraderStatus) -> None:
        self.session.statuses[status.trader] = status

    def on_auction_open(self, trader: Trader, record: AuctionRecord) -> None:
        self.session.monitor.on_auction_open(self.session, record)

    def on_auction_close(self, trader: Trader, record: AuctionRecord) -> None:
        s = self.session
        s.closed += 1
        if s.keep_records:
            s.records.append(record)
        s.monitor.on_auction_close(s, record)

    def on_change(self, trader: Trader, kind: str, award: Award) -> None:
        if kind == "back":
            self.session.rejected += 1
        if kind in ("back", "ack"):
            self.session.check_done()

    def on_token(self, trader: Trader, token: YourTurn | Probe) -> None:
        s = self.session
        s.done = False
        s.turns = max(s.turns, token.turns)
        s.rounds = max(s.rounds, token.rounds)

    def on_parked(self, trader: Trader, announcement: Quiescent) -> None:
        s = self.session
        if announcement.detector == trader.name:
            s.announced = announcement
            s.turns = max(s.turns, announcement.turns)
            s.rounds = max(s.rounds, announcement.rounds)
            s.quiescent_at = s.sim.now
        s.check_done()


class MarketSession:
    """One market run over an in-process bus.

    Parameters
    ----------
    problem
        The rovers and tasks.
    mode
        One of :class:`~marsmarket.market.modes.Mode` (or its name).
    mapa
        Most awards per OpTrader auction (>= 1).
    seed
        Seeds the schedulers and the OpTrader's random awards.
    config
        Epsilon, auction time, scheduler, synchronisation, ...
    faults
        Message faults of the bus (seeded on their own).
    monitor
        Observer of the run (invariant checks, traces).
    initial
        Tasks the rovers already hold at the start (rover id -> task ids);
        the OpTrader holds the rest.
    keep_records
        Keep every auction's record (bids included) in :attr:`records`; off
        by default (monitors see each record as it closes).
    agents
        Builds the traders (default: plain RoboTraders and an OpTrader).
    codec
        Send every message as bytes through this wire format (the traders
        then share nothing but bytes).
    request
        The tasks the OpTrader is asked to sell (default: every task of
        ``problem``); a survey mission's problem also holds the rocks its
        rovers may discover, which nobody knows before a sensor sees them.

    Examples
    --------
    >>> from marsmarket.scenarios import mars
    >>> res = MarketSession(mars(0, rocks=12, rovers=3), "nrta", mapa=3).run()
    >>> res.auctions, res.quiescent, sorted(sum(res.plan.routes.values(), ())) == [t.id for t in mars(0, 12, 3).tasks]
    (4, True, True)
    """

    def __init__(
        self,
        problem: Problem,
        mode: str | Mode = Mode.OTNORM,
        mapa: int = 1,
        seed: int = 0,
        config: MarketConfig | None = None,
        faults: Faults | None = None,
        monitor: MarketMonitor | None = None,
        initial: Mapping[str, Sequence[str]] | None = None,
        keep_records: bool = False,
        agents: AgentFactory | None = None,
        codec: Codec | None = None,
        request: Sequence[Task] | None = None,
    ) -> None:
        if isinstance(mapa, bool) or not isinstance(mapa, (int, np.integer)) or not 1 <= mapa <= 10_000:
            raise InputError(f"must be an integer in [1, 10000], got {mapa!r}", field="mapa")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InputError(f"must be an integer >= 0, got {seed!r}", field="seed")
        names = [r.id for r in problem.rovers]
        if OPTRADER in names:
            raise InputError(f"rover id {OPTRADER!r} is reserved for the OpTrader", field="rovers")
        refusal = constrained_refusal(problem, mode, config, faults)
        if refusal is not None:
            raise refusal
        self.problem = problem
        self.mode = Mode.parse(mode)
        self.mapa = int(mapa)
        self.seed = int(seed)
        self.config = config or MarketConfig()
        self.sync = Sync.parse(self.config.sync)
        self.faults = faults or Faults()
        self.monitor = monitor or MarketMonitor()
        self.keep_records = keep_records
        self.sim = Simulation()
        bridge = _Bridge(self)
        self.bus = SimBus(self.sim, self.faults, self.config.latency, bridge, codec)
        self.ledger = Ledger([OPTRADER, *names])
        self.team = Team(tuple(names))
        streams = np.random.SeedSequence(self.seed).spawn(1 + len(names))
        waits = np.random.SeedSequence([self.seed, 1]).spawn(len(names))  # asynchronous opening jitter
        cfg = self.config
        agents = agents or AgentFactory()
        ctx = MarketContext(self.sim, self.bus, cfg, self.team, self.mode, self.mapa, problem.constrained)
        # each rover knows only itself; the OpTrader the tasks and the roster (docs/architecture.md); with a
        # codec each agent is built from the bytes of its own configuration, sharing no object with another
        own = self._own
        self.robots: list[RoboTrader] = [
            agents.robot(
                ctx,
                rover.id,
                self.ledger[rover.id],
                make_scheduler(cfg.scheduler, Atlas(own(rover)), np.random.default_rng(streams[1 + k]), cfg.pricing),
                np.random.default_rng(waits[k]),
            )
            for k, rover in enumerate(problem.rovers)
        ]
        roster = Roster(own(Member.of(r)) for r in problem.rovers)
        tasks = tuple(own(t) for t in (problem.tasks if request is None else request))
        self.op = agents.optrader(ctx, self.ledger[OPTRADER], np.random.default_rng(streams[0]), tasks, roster)
        self.traders: dict[str, Trader] = {OPTRADER: self.op, **{r.name: r for r in self.robots}}
        # what the harness knows of the run: the traders' own status reports, and whom it crashed
        self.statuses: dict[str, TraderStatus] = {n: TraderStatus(n, None, ()) for n in self.traders}
        self.crashed: set[str] = set()
        for t in self.traders.values():
            t.observer = bridge
        if initial:
            self._place(initial)
        self.records: list[AuctionRecord] = []
        self.closed = 0
        self.turns = 0
        self.rounds = 0
        self.rejected = 0
        self.announced: Quiescent | None = None
        self.quiescent_at = 0.0
        self.done = False
        self.started = False
        self.started_at = self.sim.now

    def _own(self, config: _C) -> _C:
        """A part of an agent's configuration as that agent gets it: through the codec's bytes when there is one
        (so the agent shares no object with the harness or another agent), else the object itself."""
        codec = self.bus.codec
        return config if codec is None else codec.decode(codec.encode(config))

    def _place(self, initial: Mapping[str, Sequence[str]]) -> None:
        """Start from given holdings (set up before the market opens)."""
        index = self.problem.task_index
        seen: set[str] = set()
        for rover, tasks in initial.items():
            trader = self.traders.get(rover)
            if not isinstance(trader, RoboTrader):
                raise InputError(f"unknown rover id {rover!r}", field="initial")
            for t in tasks:
                if t not in index or t in seen:
                    raise InputError(f"unknown or repeated task id {t!r}", field=f"initial.{rover}")
                if not self.problem.capable[self.problem.rover_index[rover], index[t]]:
                    raise InputError(f"rover {rover!r} cannot do task {t!r}", field=f"initial.{rover}")
                seen.add(t)
                trader.atlas.learn([self._own(self.problem.tasks[index[t]])])  # its configuration's holdings
                try:
                    trader.scheduler.add(trader.atlas.index[t])
                except ValueError:  # under windows, a shift or a capacity
                    raise InputError(
                        f"task {t!r} fits nowhere into rover {rover!r}'s schedule", field=f"initial.{rover}"
                    ) from None
        self.op.release(seen)

    # ------------------------------------------------------------ observation
    @property
    def auctions(self) -> int:
        """Auctions held so far (every trader counts its own)."""
        return sum(t.auctions for t in self.traders.values())

    def in_flight(self) -> list[Award]:
        """Awards sent but not yet answered."""
        return [a for t in self.traders.values() for a in t.outbox.values()]

    def holdings(self) -> dict[str, tuple[str, ...]]:
        """Task ids held by each trader now."""
        return {name: t.holdings() for name, t in self.traders.items()}

    def plan(self) -> Plan:
        """The rovers' current schedules as a plan."""
        return Plan({r.name: r.holdings() for r in self.robots})

    def _live(self) -> set[str]:
        return {n for n in self.traders if n not in self.crashed}

    def _awaiting(self, live: set[str]) -> bool:
        """Whether a live trader reports an unanswered award to a live buyer."""
        return any(b in live for n in live for b in self.statuses[n].awaiting)

    def check_done(self) -> None:
        """The run is over once every live trader reports itself parked on the same announcement
        and none reports an award to a live trader unanswered (it could wake the market).

        Decided from the traders' own status reports (:class:`TraderStatus`) and the harness's own
        record of whom it crashed, never from a trader's internal state.
        """
        live = self._live()
        keys = {self.statuses[n].parked for n in live}
        settled = not self._awaiting(live)
        q = next(iter(keys)) if len(keys) == 1 else None
        # a blocked market with everyone up was only unlucky (loss): its detector tries again
        final = q is not None and (not q.blocked or len(live) < len(self.traders))
        self.done = final and settled

    @property
    def quiescent(self) -> bool:
        """Whether the market ended quiescent (not blocked by a trader that is down)."""
        return self.done and self.announced is not None and not self.announced.blocked

    @property
    def blocked(self) -> bool:
        """Whether the market ended with an award out to a trader that is down."""
        return self.done and self.announced is not None and self.announced.blocked

    # ---------------------------------------------------------------- run
    def start(self) -> None:
        """Open the market: every trader starts (the first holder takes the token)."""
        if self.started:
            return
        self.started = True
        for t in self.traders.values():
            if t.name not in self.crashed:
                t.start()  # type: ignore[attr-defined]

    def _max_turns(self) -> int:
        return self.config.max_rounds * (len(self.robots) + 1)

    def step(self) -> bool:
        """Run the clock until the next auction closes (or the token has gone round ten times, or
        a regeneration window has passed with none); False once the run is over."""
        self.start()
        target = self.closed + 1
        turns = self.turns + 10 * (len(self.robots) + 1)
        cfg = self.config
        horizon = self.sim.now + 4 * (len(self.robots) + 1) * (
            cfg.auction_seconds + 2 * cfg.token_tries * cfg.ack_timeout
        )
        while not self.done and self.closed < target and self.turns < turns and self.sim.now <= horizon:
            if not self.sim.step():
                break
        return not self.done and self.sim.pending() > 0

    def kill(self, name: str) -> None:
        """Crash a trader: it receives nothing, sends nothing, its timers die.

        Its state (holdings, outbox, ledger) survives, as after a crash with
        stable storage; :meth:`revive` brings it back.
        """
        self.traders[name].crash()
        self.crashed.add(name)
        self.bus.set_down(name, True)
        self.check_done()

    def revive(self, name: str) -> None:
        """Restart a crashed trader; it resends what is unanswered and takes up its turn."""
        if name not in self.crashed:
            return
        self.crashed.discard(name)
        self.bus.set_down(name, False)
        self.traders[name].restart()
        self.check_done()

    def run(self) -> MarketResult:
        """Run to quiescence (or the round cap) and report."""
        wall = time.perf_counter()
        self.start()
        cap = self._max_turns()
        sim = self.sim
        while not self.done and self.turns < cap and sim.step():
            pass
        return self.result(time.perf_counter() - wall)

    def _settle(self) -> None:
        """Run the clock until every award between live traders is answered (bounded)."""
        horizon = self.sim.now + 1000.0 * self.config.ack_timeout

        def waiting() -> bool:
            return self._awaiting(self._live())

        while waiting() and self.sim.next_time() <= horizon and self.sim.step():
            pass

    def result(self, wall_time: float = 0.0) -> MarketResult:
        """The current state as a :class:`MarketResult` (settles awards in flight)."""
        self._settle()
        reports = {n: t.final_report() for n, t in self.traders.items()}  # each trader's own account
        op_awards = reports[OPTRADER].awards_made
        awards = sum(r.awards_made for r in reports.values())
        end = self.quiescent_at if self.done else self.sim.now
        result = MarketResult(
            problem=self.problem,
            plan=Plan({r.name: reports[r.name].holdings for r in self.robots}),
            mode=self.mode.value,
            mapa=self.mapa,
            seed=self.seed,
            epsilon=self.config.epsilon,
            scheduler=self.config.scheduler.kind,
            sync=self.sync.value,
            clearing=self.config.clearing,
            contracts=self.config.contracts,
            pricing=self.config.pricing,
            auctions=sum(r.auctions for r in reports.values()),
            awards=awards,
            op_awards=op_awards,
            trades=awards - op_awards,
            rejected=self.rejected,
            rounds=self.rounds,
            turns=self.turns,
            quiescent=self.quiescent,
            auction_time=float(end - self.started_at),
            unassigned=reports[OPTRADER].unassignable,
            unallocated=reports[OPTRADER].unallocated,
            pending=tuple(t for name in self.traders for t in reports[name].unanswered),
            messages=self.bus.stats(),
            ledger_balanced=self.ledger.balanced(),
            wall_time=wall_time,
            faults={
                "loss": self.faults.loss,
                "duplicate": self.faults.duplicate,
                "delay": self.faults.delay,
                "reorder": self.faults.reorder,
                "seed": self.faults.seed,
            },
        )
        self.monitor.on_end(self, result)
        return result


def run_market(
    problem: Problem,
    mode: str | Mode = Mode.OTNORM,
    mapa: int = 1,
    seed: int = 0,
    config: MarketConfig | None = None,
    faults: Faults | None = None,
    monitor: MarketMonitor | None = None,
) -> MarketResult:
    """Run the market on ``problem`` to quiescence; see :class:`MarketSession`.

    References
    ----------
    .. [1] D. Goldberg, V. Cicirello, M. B. Dias, R. Simmons, S. Smith and A. Stentz, "Market-Based Multi-Robot
           Planning in a Distributed Layered Architecture", in *Multi-Robot Systems: From Swarms to Intelligent
           Automata, Vol. II* (Proceedings of the 2003 International Workshop on Multi-Robot Systems), Kluwer
           Academic Publishers, 2003, pp. 27-38.
    .. [2] M. B. Dias and A. Stentz, "A Market Approach to Multirobot Coordination", Technical Report
           CMU-RI-TR-01-26, Robotics Institute, Carnegie Mellon University, 2001 (TraderBots; single tasks exchanged
           between pairs of robots).
    .. [3] R. G. Smith, "The Contract Net Protocol: High-Level Communication and Control in a Distributed Problem
           Solver", *IEEE Transactions on Computers* C-29(12):1104-1113, 1980.

    Examples
    --------
    >>> from marsmarket.scenarios import mars
    >>> r = run_market(mars(1, rocks=10, rovers=3), "otnorm", mapa=1, seed=1)
    >>> r.quiescent and r.ledger_balanced and r.cost() > 0
    True
    """
    return MarketSession(problem, mode, mapa, seed, config, faults, monitor).run()
