"""A wall-clock event loop implementing :class:`~marsmarket.bus.base.Clock`.

One loop per agent process: the agent's timers and every delivered message
run on the loop's thread, one at a time, so an agent written for the
simulated clock runs unchanged (it is never entered from two threads).  A
transport's own threads (Zenoh's callbacks) only :meth:`WallClock.post`
work to the loop.

Time is mission time: seconds since the market opened (``epoch``, a Unix
time every process of a team agrees on), times ``scale`` (simulated seconds
per wall-clock second; 1 is real time).  Processes on one host, or on hosts
whose clocks are synchronised (NTP), therefore read the same ``now``, which
the market's deadlines need (a bidder compares the auctioneer's deadline
with its own clock).

An idle loop sleeps: it waits on a condition until its earliest timer is
due or another thread posts work (or :meth:`WallClock.stop`), never waking
to poll.  Work that must follow a callback (a transport sending what the
callback queued, in one batch) is deferred (:meth:`WallClock.defer`) to run
right after it.
"""

from __future__ import annotations

import heapq
import itertools
import threading
import time
from collections import deque
from collections.abc import Callable

from marsmarket.validate import number

__all__ = ["WallClock"]


class WallClock:
    """An event loop on the wall clock: timers, and work posted from other threads.

    Parameters
    ----------
    epoch
        Unix time (s) at which mission time is 0 (default: now).
    scale
        Mission seconds per wall-clock second (> 0).

    The ``until`` condition of :meth:`run` is checked after every callback
    (only a callback can change what it reads) and when the loop wakes.

    Examples
    --------
    >>> clock = WallClock(scale=100.0)
    >>> out = []
    >>> clock.call_later(1.0, lambda: out.append("timer"))      # 1 mission second = 10 ms
    >>> clock.post(lambda: out.append("posted"))
    >>> clock.run(until=lambda: len(out) == 2, timeout=5.0)
    True
    >>> out
    ['posted', 'timer']
    >>> clock.post(lambda: (out.append("work"), clock.defer(lambda: out.append("after"))))
    >>> clock.run(until=lambda: len(out) == 4, timeout=5.0), out[2:]
    (True, ['work', 'after'])
    """

    def __init__(self, epoch: float | None = None, scale: float = 1.0) -> None:
        number(scale, "scale", low=0.0, low_open=True, high=1e6)
        self.epoch = time.time() if epoch is None else float(epoch)
        self.scale = float(scale)
        self._heap: list[tuple[float, int, Callable[[], None]]] = []
        self._posted: deque[Callable[[], None]] = deque()
        self._deferred: list[Callable[[], None]] = []
        self._in_callback = False
        self._seq = itertools.count()
        self._cv = threading.Condition()
        self._stop = False
        self.ran = 0
        self.wakeups = 0  # times the loop woke from a wait (a timer due, work posted, a stop, the timeout)

    @property
    def now(self) -> float:
        """Mission time, s."""
        return (time.time() - self.epoch) * self.scale

    def wall(self, t: float) -> float:
        """The Unix time of mission time ``t``."""
        return self.epoch + t / self.scale

    def call_at(self, when: float, callback: Callable[[], None]) -> None:
        """Run ``callback`` on the loop at mission time ``when`` (at once if it is past)."""
        with self._cv:
            heapq.heappush(self._heap, (float(when), next(self._seq), callback))
            self._cv.notify()

    def call_later(self, delay: float, callback: Callable[[], None]) -> None:
        """Run ``callback`` ``delay`` mission seconds from now."""
        self.call_at(self.now + delay, callback)

    def post(self, callback: Callable[[], None]) -> None:
        """Run ``callback`` on the loop as soon as it is free (thread-safe: for a transport's threads)."""
        with self._cv:
            self._posted.append(callback)
            self._cv.notify()

    def defer(self, callback: Callable[[], None]) -> None:
        """Run ``callback`` right after the callback now running on the loop (at once when none is).

        For the loop's own thread: a transport queues what a callback sends and flushes it after it."""
        if self._in_callback:
            self._deferred.append(callback)
        else:
            callback()

    def stop(self) -> None:
        """Make :meth:`run` return after the callback it is running (thread-safe)."""
        with self._cv:
            self._stop = True
            self._cv.notify()

    def pending(self) -> int:
        """Timers and posted callbacks waiting."""
        with self._cv:
            return len(self._heap) + len(self._posted)

    def _next(self, end: float | None) -> Callable[[], None] | None:
        """The next callback due, or None after sleeping until a timer is due, work is posted, a stop or ``end``
        (monotonic) comes, whichever is first."""
        with self._cv:
            now = self.now
            if self._heap and self._heap[0][0] <= now:  # due timers first: a flood of messages cannot starve them
                return heapq.heappop(self._heap)[2]
            if self._posted:
                return self._posted.popleft()
            if self._stop:
                return None
            wait = None if end is None else end - time.monotonic()
            if self._heap:
                due = (self._heap[0][0] - now) / self.scale
                wait = due if wait is None else min(wait, due)
            self._cv.wait(None if wait is None else max(wait, 0.0))
            self.wakeups += 1
            return None

    def _call(self, callback: Callable[[], None]) -> None:
        """Run one callback, then what it deferred."""
        self.ran += 1
        self._in_callback = True
        try:
            callback()
            while self._deferred:
                deferred, self._deferred = self._deferred, []
                for d in deferred:
                    d()
        finally:
            self._in_callback = False
            self._deferred.clear()

    def run(self, until: Callable[[], bool] | None = None, timeout: float | None = None) -> bool:
        """Run timers and posted work until ``until()`` holds, :meth:`stop`, or ``timeout`` wall seconds.

        Returns whether ``until`` held (or the loop was stopped) before the timeout.
        """
        self._stop = False
        end = None if timeout is None else time.monotonic() + timeout
        while True:
            if until is not None and until():
                return True
            if self._stop:
                return True
            if end is not None and time.monotonic() >= end:
                return False
            callback = self._next(end)
            if callback is not None:
                self._call(callback)
