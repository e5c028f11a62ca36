"""One process the fleet driver started: reaped with ``wait4``, its standard error relayed and its last lines kept.

A child's standard error goes on to the driver's own (file descriptor 2,
as if inherited) through a pipe, so that when it dies unexpectedly the
driver can say why in one line (:meth:`Child.last_words`).  Each child asks
the kernel to kill it should the driver itself die (``PR_SET_PDEATHSIG``).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import select
import signal
import subprocess
import threading
import time
from collections import deque
from collections.abc import Sequence
from typing import Any

from marsmarket.errors import MarsmarketError, one_line

__all__ = ["Child", "FleetError", "exit_text"]


class FleetError(MarsmarketError):
    """The fleet could not run to its end (a process it started died, or it overran ``--timeout``).

    ``status`` is the command's exit status: 2 when the process that died
    said its input was bad (it exited 2), 1 otherwise (a failed run).

    Examples
    --------
    >>> str(FleetError("rover r2 exited with status 2 at start-up: bad journal", status=2))
    'fleet: rover r2 exited with status 2 at start-up: bad journal'
    """

    def __init__(self, problem: str, *, status: int = 1) -> None:
        self.problem = problem
        self.status = status
        super().__init__(str(self))

    def __str__(self) -> str:
        return f"fleet: {' '.join(one_line(self.problem).split())}"


def exit_text(status: int) -> str:
    """A ``wait`` status in words.

    Examples
    --------
    >>> exit_text(2 << 8), exit_text(9)
    ('exited with status 2', 'was killed by SIGKILL')
    """
    code = os.waitstatus_to_exitcode(status)
    return f"exited with status {code}" if code >= 0 else f"was killed by {signal.Signals(-code).name}"


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    with contextlib.suppress(Exception):
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


#: A child's lines that are its last words, not relayed: the driver's one line about its end quotes them.
_LAST_WORDS = (b"marsmarket: error: ", b"marsmarket: internal error: ", b"marsmarket: usage: ")


def _relay(stream: Any, tail: deque[bytes], muted: threading.Event) -> None:
    """Copy a child's standard error to ours (until it is muted), keeping its last lines.

    Its error lines are kept, not copied: a child that ends on an error is
    reported by the driver in one line that quotes them
    (:meth:`Child.last_words`), and one stopped on purpose has nothing to tell.
    """
    for line in iter(stream.readline, b""):
        tail.append(line)
        if not muted.is_set() and not line.startswith(_LAST_WORDS):
            with contextlib.suppress(OSError):
                os.write(2, line)
    stream.close()


class Child:
    """One process the driver started, reaped with ``wait4`` (its CPU time and peak memory)."""

    def __init__(self, agent: str, argv: Sequence[str], **popen: Any) -> None:
        self.agent = agent
        self.popen = subprocess.Popen(list(argv), preexec_fn=_die_with_parent, start_new_session=True,
                                      stderr=subprocess.PIPE, **popen)  # fmt: skip
        self.pid = self.popen.pid
        self.pidfd: int | None = os.pidfd_open(self.pid)  # readable once it exits (a wait that sleeps)
        self.status: int | None = None
        self.rusage: Any = None
        self.paused = False
        self.signalled: list[str] = []
        self._tail: deque[bytes] = deque(maxlen=20)
        self._muted = threading.Event()  # stopped on purpose: its last words ("terminated") are not news
        self._relay = threading.Thread(target=_relay, args=(self.popen.stderr, self._tail, self._muted), daemon=True)
        self._relay.start()

    def poll(self) -> bool:
        """Whether it has exited (reaping it if so)."""
        if self.status is not None:
            return True
        try:
            pid, status, ru = os.wait4(self.pid, os.WNOHANG)
        except ChildProcessError:
            self.status = -1
            return True
        if pid == 0:
            return False
        self.status, self.rusage = status, ru
        self.popen.returncode = os.waitstatus_to_exitcode(status)
        if self.pidfd is not None:
            os.close(self.pidfd)
            self.pidfd = None
        return True

    def failed(self) -> bool:
        """Whether it has exited by itself with a non-zero status or died of a signal the driver did not send."""
        if not self.poll() or self.status is None or self.status < 0:
            return False
        code = os.waitstatus_to_exitcode(self.status)
        return code > 0 or (code < 0 and signal.Signals(-code).name not in self.signalled)

    def last_words(self, timeout: float = 2.0) -> str:
        """Its last non-blank line on standard error (without the ``marsmarket: error:`` prefix), or ''."""
        self._relay.join(timeout)
        for raw in reversed(self._tail):
            line = raw.decode("utf-8", "replace").strip()
            if line:
                for prefix in ("marsmarket: ", "error: "):
                    line = line.removeprefix(prefix)
                return line
        return ""

    def mute(self) -> None:
        """Relay no more of its standard error (it is being stopped on purpose)."""
        self._muted.set()

    def signal(self, sig: int) -> None:
        """Send ``sig`` to this process (if it still runs)."""
        if not self.poll():
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, sig)
                self.signalled.append(signal.Signals(sig).name)

    def wait(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s for it to exit (asleep on its pidfd meanwhile)."""
        end = time.monotonic() + timeout
        while not self.poll():
            left = end - time.monotonic()
            if left <= 0 or self.pidfd is None:
                return False
            select.select([self.pidfd], [], [], left)
        return True

    def stop(self, grace: float = 2.0) -> None:
        """Make sure it is gone: SIGCONT (if paused), SIGTERM, then SIGKILL; reap it."""
        if self.poll():
            return
        self.mute()
        if self.paused:
            self.signal(signal.SIGCONT)
        self.signal(signal.SIGTERM)
        if not self.wait(grace):
            self.signal(signal.SIGKILL)
            self.wait(10.0)

    def describe(self) -> dict[str, Any]:
        """Its id, exit and resource use."""
        out: dict[str, Any] = {"agent": self.agent, "pid": self.pid, "signals": self.signalled}
        if self.status is not None and self.status >= 0:
            code = os.waitstatus_to_exitcode(self.status)
            out["exit"] = code if code >= 0 else signal.Signals(-code).name
        if self.rusage is not None:
            ru = self.rusage
            out.update(cpu_user=ru.ru_utime, cpu_system=ru.ru_stime, max_rss_kb=float(ru.ru_maxrss))
        return out
