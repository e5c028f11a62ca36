"""The round-robin market session: turns, auctions, quiescence.

Goldberg et al. (2003, Sec. 4-5): traders take turns holding auctions; each
auction takes a fixed time (8 s) during which bids come in over the bus; at
its close the auctioneer clears it.  The OpTrader's place in the turn order
is the auction mode.  The market is quiescent when the OpTrader holds no
task a rover can do and a full round of turns passes with no award (and no
award still in flight).  Execution starts then.

The session owns the clock and the seeds; traders only react to messages
and to the two calls of the turn protocol (open, clear).
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Mapping, Sequence

import numpy as np

from marsmarket.bus.sim import BusObserver, Envelope, Faults, SimBus, Simulation
from marsmarket.errors import InputError
from marsmarket.market.ledger import Ledger
from marsmarket.market.messages import Award, AwardReject
from marsmarket.market.modes import MarketConfig, Mode
from marsmarket.market.result import MarketMonitor, MarketResult
from marsmarket.market.traders import OPTRADER, AuctionRecord, OpTrader, RoboTrader, Trader
from marsmarket.plan import Plan
from marsmarket.problem import Problem
from marsmarket.scheduling.routes import Geometry
from marsmarket.scheduling.scheduler import make_scheduler

__all__ = ["MarketSession", "run_market"]


class _Bridge(BusObserver):
    """Forwards bus events to the session (for quiescence) and its monitor."""

    def __init__(self, session: MarketSession) -> None:
        self.session = session
        self._taken: set[tuple[str, str]] = set()

    def on_deliver(self, env: Envelope) -> None:
        msg = env.message
        # ownership changes when a buyer first answers an award (whichever copy
        # arrives first), and when a seller first hears of a refusal
        if isinstance(msg, (Award, AwardReject)) and (type(msg).__name__, msg.award) not in self._taken:
            self._taken.add((type(msg).__name__, msg.award))
            self.session.note_ownership_change()
            if isinstance(msg, AwardReject):
                self.session.rejected += 1
        self.session.monitor.on_message(self.session, env)

    def on_drop(self, env: Envelope, reason: str) -> None:
        self.session.monitor.on_drop(self.session, env, reason)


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
        Epsilon, auction time, scheduler, ...
    faults
        Message faults of the bus (seeded on their own).
    monitor
        Observer of the run (invariant checks, traces).
    initial
        Tasks the rovers already hold at the start (rover id -> task ids);
        the OpTrader holds the rest.  Used to re-plan after a failure.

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
    ) -> None:
        if isinstance(mapa, bool) or not isinstance(mapa, (int, np.integer)) or not 1 <= mapa <= 10_000:
            raise InputError(f"must be an integer in [1, 10000], got {mapa!r}", field="mapa")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InputError(f"must be an integer >= 0, got {seed!r}", field="seed")
        names = [r.id for r in problem.rovers]
        if OPTRADER in names:
            raise InputError(f"rover id {OPTRADER!r} is reserved for the OpTrader", field="rovers")
        self.problem = problem
        self.mode = Mode.parse(mode)
        self.mapa = int(mapa)
        self.seed = int(seed)
        self.config = config or MarketConfig()
        self.faults = faults or Faults()
        self.monitor = monitor or MarketMonitor()
        self.sim = Simulation()
        self.bus = SimBus(self.sim, self.faults, self.config.latency, _Bridge(self))
        self.ledger = Ledger([OPTRADER, *names])
        streams = np.random.SeedSequence(self.seed).spawn(1 + len(names))
        geo = Geometry(problem)
        cfg = self.config
        self.robots: list[RoboTrader] = [
            RoboTrader(
                name,
                self.sim,
                self.bus,
                self.ledger[name],
                cfg.ack_timeout,
                problem,
                make_scheduler(cfg.scheduler, geo, k, np.random.default_rng(streams[1 + k])),
                cfg.epsilon,
            )
            for k, name in enumerate(names)
        ]
        self.op = OpTrader(
            self.sim,
            self.bus,
            self.ledger[OPTRADER],
            cfg.ack_timeout,
            problem,
            self.mapa,
            self.mode.random_awards,
            np.random.default_rng(streams[0]),
            names,
        )
        self.op.peers = list(names)
        for r in self.robots:
            r.peers = [n for n in names if n != r.name]
        self.traders: dict[str, Trader] = {OPTRADER: self.op, **{r.name: r for r in self.robots}}
        if initial:
            self._place(initial)
        self.records: list[AuctionRecord] = []
        self.turns_since_change = 0
        self.rounds = 0
        self.turns = 0
        self.auctions = 0
        self.quiescent = False
        self.blocked = False
        self.rejected = 0
        self.started_at = self.sim.now
        self._turn_iter = self._turns()

    def _place(self, initial: Mapping[str, Sequence[str]]) -> None:
        """Start from given holdings (e.g. the schedules left after a failure)."""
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
                trader.scheduler.add(index[t])
        self.op.release(seen)

    # ------------------------------------------------------------ helpers
    def note_ownership_change(self) -> None:
        """An award was sent or taken: the quiescence count starts again."""
        self.turns_since_change = 0

    def in_flight(self) -> list[Award]:
        """Awards sent but not yet acknowledged."""
        return [a for t in self.traders.values() for a in t.outbox.values()]

    def holdings(self) -> dict[str, tuple[str, ...]]:
        """Task ids held by each trader now."""
        return {name: t.holdings() for name, t in self.traders.items()}

    def plan(self) -> Plan:
        """The rovers' current schedules as a plan."""
        return Plan({r.name: r.holdings() for r in self.robots})

    def _round_length(self) -> int:
        m = len(self.robots)
        if not self.mode.robots_auction:
            return 1
        if self.mode in (Mode.OTNORM, Mode.OTRAND):
            return m + 1
        return m

    def _turns(self) -> Iterator[Trader]:
        """The round-robin turn order of the mode (Sec. 5 of the paper)."""
        op, robots = self.op, self.robots
        mode = self.mode
        if not mode.robots_auction:
            while True:
                self.rounds += 1
                yield op
        if mode is Mode.OTFIRST:
            while op.offerable():
                self.rounds += 1
                yield op
        while True:
            self.rounds += 1
            if mode in (Mode.OTNORM, Mode.OTRAND):
                yield op
            for r in robots:
                yield r
                if mode is Mode.OTAFTER and self.turns_since_change >= len(robots) and op.offerable():
                    yield op
                while mode is Mode.OTFIRST and op.offerable():  # a refused award came back
                    yield op

    def _quiescent(self) -> bool:
        return not self.op.offerable() and self.turns_since_change >= self._round_length()

    def _auction(self, trader: Trader, auction_id: int) -> bool:
        """Hold one auction if ``trader`` has something to sell; True if held."""
        closes_at = self.sim.now + self.config.auction_seconds
        rec = trader.open_auction(auction_id, closes_at)  # type: ignore[attr-defined]
        if rec is None:
            return False
        self.monitor.on_auction_open(self, rec)
        self.sim.run_until(closes_at)
        trader.close_auction()  # type: ignore[attr-defined]
        self.records.append(rec)
        if rec.awards:
            self.note_ownership_change()
        self.monitor.on_auction_close(self, rec)
        return True

    def _settle(self) -> None:
        """Run the clock until every award between live traders is acknowledged.

        Awards to or from a trader that is down stay in flight (they resume
        when it is revived); a cap of 1000 ack timeouts bounds the wait.
        """
        horizon = self.sim.now + 1000.0 * self.config.ack_timeout

        def waiting() -> bool:
            return any(self.traders[a.seller].alive and self.traders[a.buyer].alive for a in self.in_flight())

        while waiting() and self.sim.next_time() <= horizon and self.sim.step():
            pass

    # ---------------------------------------------------------------- run
    def step(self) -> bool:
        """Take one turn of the round robin; return False once quiescent.

        A turn whose trader is down or has nothing to sell holds no auction
        and takes no time.  Quiescence is checked before the turn.
        """
        if self.quiescent or self.blocked:
            return False
        if self._quiescent():
            self._settle()
            if self._quiescent():
                if self.in_flight():
                    # only awards to or from a trader that is down are left: nothing can
                    # move until it is revived, and the run is not quiescent
                    self.blocked = True
                    return False
                self.quiescent = True
                return False
        trader = next(self._turn_iter)
        if trader.alive and self._auction(trader, self.auctions + 1):
            self.auctions += 1
        self.turns_since_change += 1
        self.turns += 1
        return True

    def kill(self, name: str) -> None:
        """Take a trader down: it receives nothing, sends nothing, skips its turns.

        Its state (holdings, outbox) survives, as after a crash with stable
        storage; :meth:`revive` brings it back.
        """
        trader = self.traders[name]
        trader.alive = False
        self.bus.set_down(name, True)

    def revive(self, name: str) -> None:
        """Bring a killed trader back; it resumes resending its outbox."""
        trader = self.traders[name]
        if trader.alive:
            return
        self.blocked = False
        trader.alive = True
        self.bus.set_down(name, False)
        trader.resume()

    def run(self) -> MarketResult:
        """Run auctions until quiescence (or the round cap) and report."""
        wall = time.perf_counter()
        max_turns = self.config.max_rounds * (len(self.robots) + 1)
        while self.turns < max_turns and self.step():
            pass
        return self.result(time.perf_counter() - wall)

    def result(self, wall_time: float = 0.0) -> MarketResult:
        """The current state as a :class:`MarketResult` (settles awards in flight)."""
        self._settle()
        op_awards = sum(len(r.awards) for r in self.records if r.auctioneer == OPTRADER)
        awards = sum(len(r.awards) for r in self.records)
        result = MarketResult(
            problem=self.problem,
            plan=self.plan(),
            mode=self.mode.value,
            mapa=self.mapa,
            seed=self.seed,
            epsilon=self.config.epsilon,
            scheduler=self.config.scheduler.kind,
            auctions=self.auctions,
            awards=awards,
            op_awards=op_awards,
            trades=awards - op_awards,
            rejected=self.rejected,
            rounds=self.rounds,
            quiescent=self.quiescent,
            auction_time=float(self.sim.now - self.started_at),
            unassigned=self.op.unassignable,
            unallocated=self.op.offerable(),
            pending=tuple(a.task for a in self.in_flight()),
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

    Examples
    --------
    >>> from marsmarket.scenarios import mars
    >>> r = run_market(mars(1, rocks=10, rovers=3), "otnorm", mapa=1, seed=1)
    >>> r.quiescent and r.ledger_balanced and r.cost() > 0
    True
    """
    return MarketSession(problem, mode, mapa, seed, config, faults, monitor).run()
