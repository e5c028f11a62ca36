"""Tests of the planning bridge and mission control: schedules down, reports up, re-auctions."""

from __future__ import annotations

from marsmarket.bus.sim import Envelope, SimBus, Simulation
from marsmarket.problem import Problem, Rover, Task
from marsmarket.stack.control import MissionControl
from marsmarket.stack.planning import CONTROL, Heartbeat, PlanningLayer, Schedule
from marsmarket.stack.tasks import Node


class FakeExecutive:
    speed = 1.0

    def __init__(self) -> None:
        self.submitted: list[Node] = []

    def submit(self, root: Node) -> None:
        self.submitted.append(root)


def _layer(sim: Simulation, bus: SimBus, schedule: tuple[str, ...]) -> tuple[PlanningLayer, FakeExecutive]:
    tasks = {t: Task(t, float(i), 0.0, duration=1.0) for i, t in enumerate(["a", "b", "c", "d"])}
    layer = PlanningLayer("r1", sim, bus, tasks, schedule)
    ex = FakeExecutive()
    layer.executive = ex  # type: ignore[assignment]
    return layer, ex


def test_schedule_goes_down_one_task_at_a_time_in_order() -> None:
    """The executive gets the next task only when the previous one completed."""
    sim = Simulation()
    bus = SimBus(sim)
    layer, ex = _layer(sim, bus, ("b", "a"))
    layer.start()
    assert [n.task for n in ex.submitted] == ["b"]
    layer.on_complete(ex.submitted[-1])
    assert [n.task for n in ex.submitted] == ["b", "a"] and layer.done == ["b"]


def test_failure_is_given_back_and_reported_in_every_heartbeat() -> None:
    """A failed task is skipped, and the heartbeats carry it back to mission control."""
    sim = Simulation()
    bus = SimBus(sim)
    got: list[Heartbeat] = []
    bus.register(CONTROL, lambda env: got.append(env.message))
    layer, ex = _layer(sim, bus, ("a", "b"))
    layer.start()
    layer.on_failed(ex.submitted[-1], "stuck")
    sim.run_until(2.5)
    assert [n.task for n in ex.submitted] == ["a", "b"]
    assert got[-1].given_back == (("a", "stuck"),) and got[-1].current == "b"


def test_newer_schedule_replaces_the_queue_without_redoing_work() -> None:
    """A newer schedule version replaces the queue minus what is done or running; older ones are ignored."""
    sim = Simulation()
    bus = SimBus(sim)
    layer, _ = _layer(sim, bus, ("a", "b"))
    layer.start()
    bus.send(CONTROL, "r1", Schedule("r1", 2, ("a", "c", "d"), done=("d",)))
    bus.send(CONTROL, "r1", Schedule("r1", 1, ("b",)))
    sim.run_until(1.0)
    assert layer.queue == ["c"] and layer.version == 2


def _control(sim: Simulation, bus: SimBus) -> MissionControl:
    tasks3 = tuple(Task(t, x, 0.0, 1.0) for t, x in (("a", 1), ("b", 9), ("c", 5)))
    p = Problem((Rover("r1", 0, 0), Rover("r2", 10, 0)), tasks3)
    tasks = {t.id: t for t in p.tasks}
    return MissionControl(p, sim, bus, tasks, {"r1": ("a", "c"), "r2": ("b",)}, heartbeat_timeout=3.0)


def test_silent_rover_is_declared_dead_and_its_tasks_go_to_the_survivor() -> None:
    """Missing heartbeats: r1 is dead, its unfinished tasks are re-auctioned to r2."""
    sim = Simulation()
    bus = SimBus(sim)
    sent: list[Schedule] = []
    bus.register("r2", lambda env: sent.append(env.message))
    ctl = _control(sim, bus)
    ctl.start()

    def beat() -> None:
        bus.send("r2", CONTROL, Heartbeat("r2", sim.now, 10, 0, "b", (), (), (), (), ctl.version["r2"]))
        sim.call_later(1.0, beat)

    beat()
    sim.run_until(200.0)
    assert ctl.dead == {"r1"}
    assert sorted((e["task"], e["from"], e["to"]) for e in ctl.reauctioned) == [("a", "r1", "r2"), ("c", "r1", "r2")]
    assert set(sent[-1].tasks) == {"a", "c"} and ctl.lost == []


def test_given_back_task_is_barred_from_its_rover() -> None:
    """A task r2 gave back is re-auctioned and lands with r1, never with r2 again."""
    sim = Simulation()
    bus = SimBus(sim)
    ctl = _control(sim, bus)
    for r in ("r1", "r2"):
        bus.register(r, lambda env: None)

    def beat() -> None:
        bus.send("r1", CONTROL, Heartbeat("r1", sim.now, 1, 0, "a", ("c",), (), (), (), ctl.version["r1"]))
        bus.send("r2", CONTROL, Heartbeat("r2", sim.now, 9, 0, None, (), (), (("b", "stuck"),), (), ctl.version["r2"]))
        sim.call_later(1.0, beat)

    ctl.start()
    beat()
    sim.run_until(200.0)
    assert [(e["task"], e["from"], e["to"], e["reason"]) for e in ctl.reauctioned] == [("b", "r2", "r1", "stuck")]
    assert "b" in ctl.assigned["r1"] and "b" not in ctl.assigned["r2"]
    assert isinstance(Envelope, type)
