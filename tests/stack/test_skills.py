"""Tests of the behavioural layer: typed ports, data-flow skills, a distributed loop."""

from __future__ import annotations

import math

import pytest

from marsmarket.bus.sim import SimBus, Simulation
from marsmarket.problem import Problem, Rover, Task
from marsmarket.stack.ports import BusLink, InPort, Skill, connect
from marsmarket.stack.skills import Goal, Pose, RoverBehaviour, StationKeeping, Velocity
from marsmarket.stack.world import Crater, World


class _Count(Skill):
    def __init__(self) -> None:
        super().__init__("count")
        self.x = self.input("x", float)
        self.y = self.output("y", float)
        self.runs = 0

    def run(self, port: InPort[float]) -> None:
        self.runs += 1
        self.y.write(2.0 * float(port.value or 0.0))


def test_new_value_on_a_port_runs_the_skill_and_flows_downstream() -> None:
    """Writing an output runs every connected skill once, in a chain."""
    a, b = _Count(), _Count()
    connect(a.y, b.x)
    a.x.push(1.5)
    assert (a.runs, b.runs, b.y.value) == (1, 1, 6.0)


def test_connecting_ports_of_different_types_is_refused() -> None:
    """A Velocity output cannot feed a Pose input."""
    b = RoverBehaviour(World(Problem((Rover("r", 0, 0),), ())), 0, 1.0, 0.1)
    with pytest.raises(TypeError, match="cannot connect"):
        connect(b.goto.desired, b.goto.pose_in)  # type: ignore[arg-type]


def _drive(world: World, b: RoverBehaviour, seconds: float, dt: float = 0.1) -> None:
    for k in range(round(seconds / dt)):
        world.now = k * dt
        b.tick(k * dt)
        world.step(dt)


def test_go_to_with_avoidance_passes_a_crater_and_arrives() -> None:
    """A crater on the straight line is bypassed; the rover arrives, longer than the straight line."""
    p = Problem((Rover("r", 0.0, 50.0),), ())
    world = World(p, [Crater(20.0, 50.0, 5.0)])
    b = RoverBehaviour(world, 0, 1.0, 0.1)
    seen: list[float] = []
    b.status.subscribe(lambda s: seen.append(s.t))
    b.go_to(Goal(40.0, 50.0, 0.1))
    _drive(world, b, 80.0)
    assert len(seen) == 1 and seen[0] > 40.0
    assert math.hypot(world.pose(0)[0] - 40.0, world.pose(0)[1] - 50.0) <= 0.15


def test_hold_keeps_still_for_the_duration() -> None:
    """Characterise-rock's hold skill stands still and reports measured at the requested time."""
    world = World(Problem((Rover("r", 5.0, 5.0),), (Task("a", 5.5, 5.0),)))
    b = RoverBehaviour(world, 0, 1.0, 0.1)
    events = []
    b.status.subscribe(events.append)
    b.keep_still(2.0, "m")
    _drive(world, b, 3.0)
    assert [(e.kind, round(e.t, 6)) for e in events] == [("measured", 2.0)]
    assert world.pose(0) == (5.0, 5.0)


def test_follower_keeps_station_on_a_leader_across_the_bus() -> None:
    """One rover's pose sensor drives another rover's motors over the bus (a distributed loop)."""
    sim = Simulation()
    bus = SimBus(sim, latency=0.05)
    p = Problem((Rover("lead", 10.0, 10.0), Rover("follow", 5.0, 10.0, speed=1.5)), ())
    world = World(p)
    lead = RoverBehaviour(world, 0, 1.0, 0.1)
    follow = RoverBehaviour(world, 1, 1.5, 0.1)
    keeper = StationKeeping(offset=(-3.0, 0.0))
    BusLink(bus, lead.sensor.pose, keeper.leader, "lead/pose", "follow/station")
    connect(keeper.goal, follow.goto.goal_in)
    connect(keeper.goal, follow.avoid.goal_in)
    lead.go_to(Goal(40.0, 10.0, 0.1))
    dt = 0.1
    for k in range(350):
        t = k * dt
        sim.run_until(t)
        world.now = t
        lead.tick(t)
        follow.tick(t)
        world.step(dt)
    (lx, ly), (fx, fy) = world.pose(0), world.pose(1)
    assert lx == pytest.approx(40.0, abs=0.15)
    assert math.hypot(fx - (lx - 3.0), fy - ly) < 0.5
    assert isinstance(keeper.leader.value, Pose) and isinstance(Velocity(0, 0), tuple)
