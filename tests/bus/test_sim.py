"""Tests of marsmarket.bus.sim: the clock and the in-process bus."""

from __future__ import annotations

import pytest

from marsmarket.bus.sim import BusObserver, Envelope, Faults, SimBus, Simulation
from marsmarket.errors import InputError


def test_clock_runs_callbacks_in_time_order() -> None:
    """Callbacks run in time order, ties in scheduling order, and the clock ends at the horizon."""
    sim = Simulation()
    out: list[str] = []
    sim.call_at(2.0, lambda: out.append("b"))
    sim.call_at(1.0, lambda: out.append("a"))
    sim.call_at(2.0, lambda: out.append("c"))
    sim.call_at(9.0, lambda: out.append("late"))
    sim.run_until(3.0)
    assert out == ["a", "b", "c"] and sim.now == 3.0 and sim.pending() == 1


def _traffic(faults: Faults, n: int = 400) -> tuple[list[tuple[float, int, int]], SimBus]:
    sim = Simulation()
    bus = SimBus(sim, faults, latency=0.1)
    got: list[tuple[float, int, int]] = []
    bus.register("b", lambda env: got.append((sim.now, env.message, env.copy)))
    for i in range(n):
        sim.call_at(i * 0.01, lambda i=i: bus.send("a", "b", i))  # type: ignore[misc]
    sim.run_until(1e6)
    return got, bus


def test_perfect_bus_delivers_everything_in_order() -> None:
    """Without faults every message arrives once, in order, after the latency."""
    got, bus = _traffic(Faults())
    assert [m for _, m, _ in got] == list(range(400))
    assert got[0][0] == pytest.approx(0.1)
    assert bus.stats() == {"sent": 400, "delivered": 400, "lost": 0, "duplicated": 0}


def test_faults_lose_duplicate_and_reorder() -> None:
    """With faults some messages are lost, some arrive twice, and some overtake others."""
    got, bus = _traffic(Faults(loss=0.3, duplicate=0.2, reorder=True, seed=3))
    msgs = [m for _, m, _ in got]
    assert 0 < bus.lost < 400 and bus.duplicated > 0
    assert len(set(msgs)) == 400 - bus.lost
    assert msgs != sorted(msgs)


def test_same_seed_same_deliveries() -> None:
    """The same fault seed gives the same deliveries, bit for bit."""
    f = Faults(loss=0.2, duplicate=0.1, delay=0.5, reorder=True, seed=11)
    assert _traffic(f)[0] == _traffic(f)[0]
    assert _traffic(f)[0] != _traffic(Faults(loss=0.2, duplicate=0.1, delay=0.5, reorder=True, seed=12))[0]


def test_down_parties_receive_nothing() -> None:
    """Messages to a party marked down are dropped and reported to the observer."""
    drops: list[str] = []

    class Obs(BusObserver):
        def on_drop(self, env: Envelope, reason: str) -> None:
            drops.append(reason)

    sim = Simulation()
    bus = SimBus(sim, observer=Obs())
    got: list[object] = []
    bus.register("b", lambda env: got.append(env.message))
    bus.set_down("b")
    bus.send("a", "b", 1)
    sim.run_until(1.0)
    assert got == [] and drops == ["down"]


@pytest.mark.parametrize("kw", [{"loss": 1.0}, {"duplicate": -0.1}, {"delay": -1.0}])
def test_bad_faults_are_input_errors(kw) -> None:  # type: ignore[no-untyped-def]
    """Impossible fault settings raise InputError."""
    with pytest.raises(InputError):
        Faults(**kw)
