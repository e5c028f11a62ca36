"""A rover process's own body: a pymunk world in which only this rover moves, stepped on its clock.

In one process the mission steps one world with every rover in it; across
processes each rover process steps its own copy of the field (the same
rocks and seeded craters) in which only its rover is driven.  Rovers do not
collide in the shared world either (they give way locally), so nothing is
lost; what a rover learns of the others comes over the bus, as before.  The
executive, behaviour layer and trader are the same classes as in the
in-process mission, built with the same seeds.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from marsmarket.bus.base import Bus
from marsmarket.bus.wall import WallClock
from marsmarket.fleet.control import FleetMission
from marsmarket.problem import Problem
from marsmarket.stack.executive import Executive
from marsmarket.stack.rover import RoverAgent
from marsmarket.stack.skills import RoverBehaviour
from marsmarket.stack.trace import Trace
from marsmarket.stack.world import World, make_craters

__all__ = ["Body"]


class Body:
    """The world, behaviour layer and executive of one rover, attached to its agent.

    Parameters
    ----------
    problem, k
        The field and the index of this rover in it.
    mission
        Obstacles and control rate.
    seed
        The mission's seed (craters and the executive's recovery manoeuvres, as
        :func:`~marsmarket.stack.mission.plan_and_execute` seeds them).
    clock, bus, agent, trace
        The rover's loop, bus, agent and trace.
    """

    def __init__(
        self,
        problem: Problem,
        k: int,
        mission: FleetMission,
        seed: int,
        clock: WallClock,
        bus: Bus,
        agent: RoverAgent,
        trace: Trace,
    ) -> None:
        streams = np.random.SeedSequence(seed).spawn(1 + problem.n_rovers)
        crater_seed = int(streams[0].generate_state(1)[0])
        self.craters = make_craters(problem, mission.obstacles, crater_seed)
        self.world = World(problem, self.craters)
        self.k = k
        self.clock = clock
        self.agent = agent
        self.dt = 1.0 / float(mission.control_rate)
        rover = problem.rovers[k]
        self.behaviour = RoverBehaviour(self.world, k, rover.speed, self.dt, (), 5.0)
        agent.pose = partial(self.world.pose, k)
        names = tuple(r.id for r in problem.rovers)
        agent.executive = Executive(
            rover.id, clock, self.behaviour, agent.pose, rover.speed, agent, bus, None, trace,
            seed=int(streams[1 + k].generate_state(1)[0]), clearance=self.world.clearance, peers=names,
        )  # fmt: skip
        self.path: list[tuple[float, float, float]] = []
        self._ticks = 0
        self._t0 = 0.0

    def place(self, x: float, y: float) -> None:
        """Put the rover at ``(x, y)`` (a restarted process: where its journal last saw it)."""
        self.world.bodies[self.k].position = (x, y)

    def start(self, t0: float) -> None:
        """Step the body from mission time ``t0`` on, at the control rate (late ticks catch up)."""
        self._t0 = t0
        self.clock.call_at(t0, self._tick)

    def _tick(self) -> None:
        now = self.clock.now
        self.world.now = now
        if self.agent.alive:
            if self.behaviour.busy:
                self.behaviour.tick(now)
            self.agent.control_tick(now, self.dt)
        self.world.step(self.dt)
        self._ticks += 1
        if self._ticks % 10 == 0:
            x, y = self.world.pose(self.k)
            if not self.path or self.path[-1][1:] != (x, y):
                self.path.append((round(now, 3), x, y))
        self.clock.call_at(self._t0 + self._ticks * self.dt, self._tick)
