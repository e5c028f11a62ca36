"""A team's Zenoh router on its own: ``marsmarket router --listen tcp/HOST:PORT``.

Since Zenoh 1.9 a peer does not relay for other peers, so one session of a
team must be a router and the others its clients.  By default the
OpTrader's session is that router (``marsmarket optrader --listen``); a
standalone router lets the OpTrader be a client like the rovers
(``marsmarket optrader --connect``), for instance on a host that stays up
while the OpTrader's process is restarted, or between two networks.  The
router sees only signed envelopes it cannot forge (it holds no key); it
forwards them, and liveliness tokens, between its clients.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Sequence
from typing import Any

from marsmarket.bus.zenoh import open_session, session_config

__all__ = ["run_router"]

log = logging.getLogger("marsmarket")


def run_router(
    listen: Sequence[str],
    tls: str | None = None,
    timeout: float | None = None,
    stop: threading.Event | None = None,
) -> dict[str, Any]:
    """Route for a team on ``listen`` until ``stop`` is set or ``timeout`` s have passed (or a signal); asleep
    meanwhile (Zenoh's threads route).

    Returns what it did: the endpoints, how long it routed and why it stopped.

    Examples
    --------
    >>> from marsmarket.fleet.driver import free_port
    >>> done = threading.Event(); done.set()
    >>> out = run_router([f"tcp/127.0.0.1:{free_port()}"], stop=done)
    >>> out["stopped"]
    'stop'
    """
    session = open_session(session_config("router", listen=listen, tls=tls))
    t0 = time.monotonic()
    why = "timeout"
    log.info("routing on %s", ", ".join(listen))
    try:
        if (stop or threading.Event()).wait(timeout):
            why = "stop"
    finally:
        session.close()
    return {"listen": list(listen), "seconds": time.monotonic() - t0, "stopped": why}
