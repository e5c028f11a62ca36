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


def test_next_time_is_the_earliest_callback_or_infinity() -> None:
    """The time of the next callback, whichever order they were scheduled in; inf once none is left."""
    sim = Simulation()
    assert sim.next_time() == float("inf")
    sim.call_at(4.0, lambda: None)
    sim.call_at(2.5, lambda: None)
    assert sim.next_time() == 2.5
    assert sim.step() and sim.next_time() == 4.0
    assert sim.step() and sim.next_time() == float("inf") and not sim.step()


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


def test_a_party_registering_again_is_up() -> None:
    """A party marked down that registers a handler again (an agent restarted) hears its messages."""
    sim = Simulation()
    bus = SimBus(sim)
    got: list[object] = []
    bus.register("b", lambda env: got.append(env.message))
    bus.set_down("b")
    bus.register("b", lambda env: got.append(env.message))
    bus.send("a", "b", 2)
    sim.run_until(1.0)
    assert got == [2]


@pytest.mark.parametrize("kw", [{"loss": 1.0}, {"duplicate": -0.1}, {"delay": -1.0}])
def test_bad_faults_are_input_errors(kw) -> None:  # type: ignore[no-untyped-def]
    """Impossible fault settings raise InputError."""
    with pytest.raises(InputError):
        Faults(**kw)


@pytest.mark.parametrize(
    "kw",
    [{"delay": True}, {"duplicate": 1.5}, {"loss": 0.96}, {"loss": "0.1"}, {"delay": 2e6}, {"duplicate": float("nan")}],
)
def test_faults_refuse_flags_strings_and_out_of_range_numbers(kw) -> None:  # type: ignore[no-untyped-def]
    """A bool, a string, NaN or a number out of range for loss, duplicate or delay is an InputError."""
    with pytest.raises(InputError):
        Faults(**kw)


def test_faults_accept_the_ends_of_their_ranges() -> None:
    """loss 0.95, duplicate 1 and delay 0 are valid; only a switched-on fault makes any() true."""
    assert Faults(loss=0.95, duplicate=1.0, delay=0.0).any()
    assert not Faults(seed=7).any()
    assert all(f.any() for f in (Faults(loss=0.01), Faults(duplicate=0.01), Faults(delay=0.01), Faults(reorder=True)))


def _delays(faults: Faults, latency: float, n: int = 300) -> tuple[list[float], list[float]]:
    """Transit times of first copies and of duplicates, for ``n`` messages sent at distinct times."""
    sim = Simulation()
    bus = SimBus(sim, faults, latency=latency)
    sent: dict[int, float] = {}
    first: list[float] = []
    dups: list[float] = []
    bus.register("b", lambda env: (dups if env.copy else first).append(sim.now - sent[env.message]))
    for i in range(n):
        sim.call_at(i * 1.0, lambda i=i: (sent.__setitem__(i, sim.now), bus.send("a", "b", i)))  # type: ignore[misc]
    sim.run_until(1e6)
    return first, dups


@pytest.mark.parametrize("latency", [0.2, 0.001])
def test_reorder_jitter_spans_up_to_ten_latencies(latency: float) -> None:
    """Reordering adds a uniform jitter of up to ten latencies (at least 10 ms) to every delivery."""
    first, _ = _delays(Faults(reorder=True, seed=1), latency)
    span = 10.0 * max(latency, 0.01)
    assert all(latency <= t <= latency + span + 1e-9 for t in first)
    assert max(first) > latency + 0.9 * span and min(first) < latency + 0.1 * span


def test_delay_adds_up_to_its_bound() -> None:
    """A delay fault adds a uniform extra delay in [0, delay] to each delivery."""
    first, _ = _delays(Faults(delay=2.0, seed=2), 0.1)
    assert all(0.1 <= t <= 2.1 + 1e-9 for t in first)
    assert max(first) > 1.9 and min(first) < 0.3


def test_a_duplicate_arrives_one_latency_after_a_copy_could() -> None:
    """Without other faults, every message arrives after one latency and its duplicate after two."""
    first, dups = _delays(Faults(duplicate=1.0, seed=3), 0.25)
    assert len(first) == len(dups) == 300
    assert all(t == pytest.approx(0.25) for t in first) and all(t == pytest.approx(0.5) for t in dups)


def test_blackout_radio_and_down_sender_lose_messages() -> None:
    """A blackout, a radio switched off (either end) and a sender marked down deliver nothing."""
    sim = Simulation()
    drops: list[str] = []

    class Obs(BusObserver):
        def on_drop(self, env: Envelope, reason: str) -> None:
            drops.append(reason)

    bus = SimBus(sim, observer=Obs())
    got: list[object] = []
    bus.register("b", lambda env: got.append(env.message))
    bus.register("c", lambda env: got.append(env.message))
    bus.set_link(False)
    bus.send("a", "b", 1)
    bus.set_link(True)
    bus.set_radio("b", False)
    bus.send("a", "b", 2)
    bus.send("b", "c", 3)
    bus.set_radio("b", True)
    bus.set_down("a")
    bus.send("a", "b", 4)
    bus.set_down("a", False)
    bus.send("a", "b", 5)
    sim.run_until(1.0)
    assert got == [5] and drops == ["blackout", "radio", "radio", "down"]
    assert bus.stats() == {"sent": 5, "delivered": 1, "lost": 3, "duplicated": 0}
