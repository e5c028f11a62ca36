"""The wall-clock loop: timers in order, work posted from other threads, one callback at a time."""

from __future__ import annotations

import threading

from marsmarket.bus.wall import WallClock


def test_timers_run_in_time_order_and_posts_from_threads_run_on_the_loop() -> None:
    """Timers fire in order of their times; posted callbacks run on the loop's thread."""
    clock = WallClock(scale=1000.0)
    out: list[str] = []
    threads: set[int] = set()
    clock.call_later(3.0, lambda: out.append("c"))
    clock.call_later(1.0, lambda: out.append("a"))
    clock.call_later(2.0, lambda: out.append("b"))

    def poster() -> None:
        for _ in range(50):
            clock.post(lambda: threads.add(threading.get_ident()))

    t = threading.Thread(target=poster)
    t.start()
    t.join()
    assert clock.run(until=lambda: len(out) == 3 and len(threads) == 1, timeout=30.0)
    assert out == ["a", "b", "c"] and threads == {threading.get_ident()}


def test_mission_time_follows_the_epoch_and_scale() -> None:
    """Mission time is (wall - epoch) * scale."""
    clock = WallClock(epoch=100.0, scale=2.0)
    assert clock.wall(10.0) == 105.0
    assert clock.now > 0


def test_stop_from_another_thread_ends_run() -> None:
    """stop() from another thread makes run() return True."""
    clock = WallClock()
    threading.Timer(0.05, clock.stop).start()
    assert clock.run(timeout=30.0)
