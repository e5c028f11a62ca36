"""The planning layer on a rover: the trader's schedule, bridged to the executive.

It holds the schedule the market gave the rover (the RoboTrader's holdings
at quiescence, then whatever re-planning sessions decide), sends it down to
the executive one task at a time (decomposed into a task tree), hears
completion and failure, and hands what it cannot do back to the market: a
failed task goes into its next report and the OpTrader re-auctions it.

Reports are state, not events: every heartbeat carries the rover's position,
current task, remaining schedule, the tasks done, the tasks given back and
the rocks sensed.  A lost heartbeat (blackout) loses nothing; the next one
says it all again, and a silent rover is, after a timeout, a dead rover.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from marsmarket.bus.sim import Envelope, SimBus, Simulation
from marsmarket.problem import Task
from marsmarket.stack.executive import Executive
from marsmarket.stack.skills import Sighting
from marsmarket.stack.tasks import Node, RetryPolicy, characterise_rock, survey_point

__all__ = ["CONTROL", "Heartbeat", "PlanningLayer", "PlanningObserver", "Schedule"]

log = logging.getLogger("marsmarket")

#: Bus name of the OpTrader's mission control during execution.
CONTROL = "<control>"


@dataclass(frozen=True, slots=True)
class Heartbeat:
    """A rover's state report (sent every heartbeat period)."""

    rover: str
    t: float
    x: float
    y: float
    current: str | None
    queue: tuple[str, ...]
    done: tuple[str, ...]
    given_back: tuple[tuple[str, str], ...]
    sensed: tuple[str, ...]
    version: int


@dataclass(frozen=True, slots=True)
class Schedule:
    """Mission control's schedule for a rover: run ``tasks`` in order (newer version wins)."""

    rover: str
    version: int
    tasks: tuple[str, ...]
    done: tuple[str, ...] = ()


class PlanningObserver:
    """Trace hook of the planning layer; every method is a no-op to override."""

    def on_start(self, rover: str, task: str, t: float) -> None:
        """The rover starts a task."""

    def on_complete(self, rover: str, task: str, t: float) -> None:
        """The rover finished a task."""

    def on_give_back(self, rover: str, task: str, reason: str, t: float) -> None:
        """The rover gives a task back to the market."""


class PlanningLayer:
    """A rover's planning layer during execution.

    Parameters
    ----------
    rover
        Rover id.
    sim, bus
        The one clock and the mission bus (heartbeats to :data:`CONTROL`).
    executive
        The rover's executive (set after construction: ``layer.executive = ex``).
    tasks
        Task id -> Task, for every task the rover may be given (grows as
        rocks are discovered; shared with mission control).
    schedule
        The initial schedule (the RoboTrader's holdings at quiescence).
    survey
        Ids of survey waypoints (navigate-only tasks).
    """

    def __init__(
        self,
        rover: str,
        sim: Simulation,
        bus: SimBus,
        tasks: Mapping[str, Task],
        schedule: tuple[str, ...],
        survey: frozenset[str] = frozenset(),
        heartbeat_period: float = 1.0,
        policy: RetryPolicy | None = None,
        observer: PlanningObserver | None = None,
        pose: Callable[[], tuple[float, float]] | None = None,
    ) -> None:
        self.rover = rover
        self.sim = sim
        self.bus = bus
        self.tasks = tasks
        self.queue: list[str] = list(schedule)
        self.survey = survey
        self.period = heartbeat_period
        self.policy = policy or RetryPolicy()
        self.observer = observer or PlanningObserver()
        self._pose = pose or (lambda: (0.0, 0.0))
        self.executive: Executive | None = None
        self.current: str | None = None
        self.done: list[str] = []
        self.known_done: set[str] = set()
        self.given_back: dict[str, str] = {}
        self.sensed: list[str] = []
        self.version = 0
        self.alive = True
        bus.register(rover, self._receive)

    # ------------------------------------------------------------ lifecycle
    def start(self) -> None:
        """Execution starts (quiescence): first task down, heartbeats on."""
        self._next()
        self._heartbeat()

    def die(self) -> None:
        """The rover is dead: no more tasks, no more heartbeats."""
        self.alive = False
        if self.executive is not None:
            self.executive.halt()

    def _heartbeat(self) -> None:
        if not self.alive:
            return
        x, y = self._pose()
        hb = Heartbeat(
            self.rover,
            self.sim.now,
            x,
            y,
            self.current,
            tuple(self.queue),
            tuple(self.done),
            tuple(sorted(self.given_back.items())),
            tuple(self.sensed),
            self.version,
        )
        self.bus.send(self.rover, CONTROL, hb)
        self.sim.call_later(self.period, self._heartbeat)

    # ------------------------------------------------------------ schedule down
    def _next(self) -> None:
        """Send the next task of the schedule down to the executive."""
        if not self.alive or self.current is not None or self.executive is None:
            return
        while self.queue:
            tid = self.queue.pop(0)
            if tid in self.known_done or tid in self.done or tid in self.given_back:
                continue
            task = self.tasks[tid]
            self.current = tid
            self.observer.on_start(self.rover, tid, self.sim.now)
            make = survey_point if tid in self.survey else characterise_rock
            timeout = 3.0 * (self._distance(task) / self.executive.speed + task.duration) + 60.0
            self.executive.submit(make(task, self.policy, timeout))
            return

    def _distance(self, task: Task) -> float:
        x, y = self._pose()
        return float(((task.x - x) ** 2 + (task.y - y) ** 2) ** 0.5)

    # ------------------------------------------------------------ executive up
    def on_complete(self, root: Node) -> None:
        """The executive finished a task."""
        tid = root.task
        self.done.append(tid)
        self.current = None
        self.observer.on_complete(self.rover, tid, self.sim.now)
        self._next()

    def on_failed(self, root: Node, reason: str) -> None:
        """The executive could not do a task: give it back to the market."""
        tid = root.task
        self.current = None
        if self.alive:
            self.given_back[tid] = reason
            self.observer.on_give_back(self.rover, tid, reason, self.sim.now)
            self._next()

    def on_sighting(self, s: Sighting) -> None:
        """The rock sensor saw a rock that is not a task yet (survey)."""
        if self.alive and s.task not in self.sensed:
            self.sensed.append(s.task)

    # ------------------------------------------------------------ market down
    def _receive(self, env: Envelope) -> None:
        msg = env.message
        if not self.alive or not isinstance(msg, Schedule) or msg.rover != self.rover:
            return
        if msg.version <= self.version:
            return
        self.version = msg.version
        self.known_done.update(msg.done)
        skip = set(self.done) | self.known_done | set(self.given_back)
        self.queue = [t for t in msg.tasks if t not in skip and t != self.current]
        self._next()
