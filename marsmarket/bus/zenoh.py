"""The networked bus: the same :class:`~marsmarket.bus.base.Bus` over Eclipse Zenoh, signed.

Each agent process opens one Zenoh session.  One session of a team runs in
``router`` mode (the OpTrader's, or a ``marsmarket router``) and listens;
the others are ``client`` sessions that connect to it (since Zenoh 1.9 peers
do not relay for one another, so a hub of peers would not carry rover to
rover traffic).  Multicast scouting is always off: every endpoint is
explicit.

A bus name ``n`` is the key expression ``<namespace>/to/<n, percent-escaped>``;
:meth:`ZenohBus.register` declares a subscriber on it.  :meth:`ZenohBus.send`
queues a message; what one callback of the agent's loop sent leaves together
right after it (:meth:`~marsmarket.bus.wall.WallClock.defer`,
:meth:`ZenohBus.flush`): the ``before_flush`` hook runs once (a rover's
journal is written then, once per batch rather than once per message), each
message object is encoded once however many peers it goes to (a call for
bids), and each message is put as a signed envelope
(:mod:`marsmarket.bus.signing`) in this process's session
(:mod:`marsmarket.bus.session`), reliably and with
``CongestionControl.BLOCK`` (the default, DROP, would lose auction traffic
under load).  Zenoh's callbacks run on Zenoh's
threads and only :meth:`~marsmarket.bus.wall.WallClock.post` the bytes to
the agent's loop, where the envelope is verified, checked against the
session, decoded and handed to the agent: an agent is never entered from two
threads.  What fails to verify, is of another session or number, or does not
decode is dropped and counted (:meth:`ZenohBus.stats`), never delivered.

Each agent also declares a liveliness token, ``<namespace>/alive/<id>``: it
vanishes when its session closes or its process dies.  Anyone on the router
can declare one, so a token proves nothing: a node counts a member present
only once it has authenticated it (its hello and welcome), and a vanished
token only hastens the death of a member it already counts present.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import random
import threading
import time
import urllib.parse
import zlib
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import zenoh

from marsmarket.bus.base import Envelope, Handler
from marsmarket.bus.codec import CodecError
from marsmarket.bus.keys import Team
from marsmarket.bus.session import DROP_REASONS, SESSION_REASONS, Sessions
from marsmarket.bus.signing import GATE_REASONS, Gate, Signer
from marsmarket.bus.sim import BusObserver, Codec
from marsmarket.bus.wall import WallClock
from marsmarket.errors import InputError

__all__ = ["TLS_FILES", "LatencySample", "ZenohBus", "chunk", "open_session", "session_config"]

log = logging.getLogger("marsmarket")

#: Files of a ``--tls CERT_DIR``: the team's CA certificate, this host's certificate and its key (PEM).
TLS_FILES = ("ca.pem", "cert.pem", "key.pem")


def chunk(name: str) -> str:
    """A bus name or agent id as one key-expression chunk (percent-escaped; no ``/``, ``*``, ``$``, ``?``, ``#``).

    Examples
    --------
    >>> chunk("<optrader>"), chunk("exec/r1")
    ('%3Coptrader%3E', 'exec%2Fr1')
    """
    return urllib.parse.quote(name, safe="")


def _endpoints(items: Sequence[str], tls: bool, what: str) -> list[str]:
    out = []
    for e in items:
        proto, sep, addr = str(e).partition("/")
        if not sep or proto not in ("tcp", "tls") or not addr:
            raise InputError(f"must be tcp/HOST:PORT (or tls/HOST:PORT), got {e!r}", field=what)
        host, colon, port = addr.rpartition(":")
        if not colon or not host or not port.isdigit() or not 1 <= int(port) <= 65535:
            raise InputError(f"must be tcp/HOST:PORT with a port in 1..65535, got {e!r}", field=what)
        out.append(f"{'tls' if tls else proto}/{addr}")
    return out


def session_config(
    mode: str, listen: Sequence[str] = (), connect: Sequence[str] = (), tls: str | os.PathLike[str] | None = None
) -> zenoh.Config:
    """A Zenoh configuration: ``router`` or ``client``, explicit endpoints, no multicast scouting.

    With ``tls`` (a directory holding :data:`TLS_FILES`), every link is TLS
    with mutual authentication against the team's CA.

    Examples
    --------
    >>> cfg = session_config("client", connect=["tcp/127.0.0.1:7447"])
    >>> "127.0.0.1:7447" in str(cfg)
    True
    """
    if mode not in ("router", "client", "peer"):
        raise InputError(f"must be router, client or peer, got {mode!r}", field="mode")
    use_tls = tls is not None
    cfg = zenoh.Config()
    cfg.insert_json5("mode", json.dumps(mode))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    if listen:
        cfg.insert_json5("listen/endpoints", json.dumps(_endpoints(listen, use_tls, "--listen")))
    if connect:
        cfg.insert_json5("connect/endpoints", json.dumps(_endpoints(connect, use_tls, "--connect")))
    if tls is not None:
        root = Path(tls)
        paths = [root / f for f in TLS_FILES]
        for p in paths:
            if not p.is_file():
                raise InputError(f"missing {p.name} (a --tls directory holds {', '.join(TLS_FILES)})", file=str(root))
        ca, cert, key = (str(p) for p in paths)
        tls_cfg = {
            "root_ca_certificate": ca,
            "listen_certificate": cert,
            "listen_private_key": key,
            "connect_certificate": cert,
            "connect_private_key": key,
            "enable_mtls": True,
        }
        cfg.insert_json5("transport/link/tls", json.dumps(tls_cfg))
    return cfg


def open_session(config: zenoh.Config, timeout: float = 10.0) -> zenoh.Session:
    """Open a Zenoh session, retrying while the router it connects to is not up yet (up to ``timeout`` s).

    A session that only listens is not retried: a port in use is said at once."""
    end = time.monotonic() + timeout
    delay = 0.05
    connects = bool(json.loads(config.get_json("connect/endpoints") or "[]"))
    while True:
        try:
            return zenoh.open(config)
        except zenoh.ZError as exc:
            in_use = _listening_in_use(config, str(exc))
            if in_use is not None:
                raise ConnectionError(
                    f"--listen {in_use}: address already in use (another router, OpTrader or fleet still there?)"
                ) from None
            if not connects or time.monotonic() + delay > end:
                why = " ".join(str(exc).split()).split(" at /")[0]  # without the Rust source location
                where = ", ".join(
                    config.get_json("connect/endpoints") and json.loads(config.get_json("connect/endpoints"))
                )
                raise ConnectionError(f"cannot open a Zenoh session{' to ' + where if where else ''}: {why}") from None
            time.sleep(delay)
            delay = min(2 * delay, 0.5)


def _listening_in_use(config: zenoh.Config, error: str) -> str | None:
    """The listen endpoint Zenoh's ``error`` says is taken by another process, if that is what it says.

    Zenoh names it as ``... bound to tcp/HOST:PORT: [...`` (matched with its colon, so that port 4712 is
    not taken for 47123).

    Examples
    --------
    >>> cfg = session_config("router", listen=["tcp/127.0.0.1:4712", "tcp/127.0.0.1:47123"])
    >>> _listening_in_use(cfg, "bound to tcp/127.0.0.1:47123: [127.0.0.1:47123: Address already in use")
    'tcp/127.0.0.1:47123'
    >>> _listening_in_use(cfg, "Connection refused") is None
    True
    """
    if "Address already in use" not in error:
        return None
    listen = json.loads(config.get_json("listen/endpoints") or "[]")
    return next((ep for ep in listen if f"{ep}:" in error), ", ".join(listen) or "?")


class LatencySample:
    """A bounded uniform sample of one-way latencies (reservoir sampling, seeded).

    Examples
    --------
    >>> s = LatencySample(size=3)
    >>> for x in range(100): s.add(float(x))
    >>> s.count, len(s.values)
    (100, 3)
    """

    def __init__(self, size: int = 4000, seed: int = 0) -> None:
        self.size = size
        self.count = 0
        self.values: list[float] = []
        self._rng = random.Random(seed)

    def add(self, x: float) -> None:
        """Offer one latency, s."""
        self.count += 1
        if len(self.values) < self.size:
            self.values.append(x)
        else:
            j = self._rng.randrange(self.count)
            if j < self.size:
                self.values[j] = x


class ZenohBus:
    """A :class:`~marsmarket.bus.base.Bus` over a Zenoh session, every message signed.

    Parameters
    ----------
    session
        An open Zenoh session.
    clock
        The agent's loop: deliveries run on it.
    codec
        The wire format of the messages.
    signer
        This process's identity, key and sequence numbers.
    coordinator
        The agent whose welcome binds this process to a session (the OpTrader).
    team
        Every agent's public key (the team file).
    owner
        Maps a bus name to the agent id that may speak as it (default: itself).
    namespace
        Key-expression prefix of the team.
    observer
        Hears every send (when it is queued) and delivery.
    before_flush
        Called with the queued messages before a batch leaves (a journal is written then).
    """

    def __init__(
        self,
        session: zenoh.Session,
        clock: WallClock,
        codec: Codec,
        signer: Signer,
        team: Team,
        coordinator: str,
        owner: Callable[[str], str] = lambda name: name,
        namespace: str = "marsmarket",
        observer: BusObserver | None = None,
        before_flush: Callable[[list[Envelope]], None] | None = None,
    ) -> None:
        self.session = session
        self.clock = clock
        self.codec = codec
        self.signer = signer
        self.gate = Gate(team)
        self.sessions = Sessions(signer, coordinator)
        self.owner = owner
        self.namespace = namespace
        self.observer = observer or BusObserver()
        self.before_flush = before_flush
        self._queue: list[Envelope] = []
        self.latency = LatencySample(seed=zlib.crc32(signer.identity.encode()))
        self._subs: dict[str, Any] = {}
        self._pubs: dict[str, Any] = {}
        self._handlers: dict[str, Handler] = {}
        self._seq = 0
        self._lock = threading.Lock()
        self.closed = False
        self.counts: dict[str, int] = {"sent": 0, "delivered": 0, "misaddressed": 0, "undecodable": 0}
        self.bytes_sent = self.bytes_received = 0

    def key(self, name: str) -> str:
        """The key expression of bus name ``name``."""
        return f"{self.namespace}/to/{chunk(name)}"

    # ------------------------------------------------------------ Bus
    def register(self, name: str, handler: Handler) -> None:
        """Deliver messages addressed to ``name`` to ``handler`` (on the clock's loop)."""
        self._handlers[name] = handler
        if name in self._subs:
            return
        post = self.clock.post

        def arrive(sample: zenoh.Sample) -> None:  # Zenoh's thread: copy the bytes, hand them over
            post(partial(self._arrive, name, sample.payload.to_bytes(), time.time()))

        # run on Zenoh's own thread (not a Python thread it would hand each sample to): one thread switch less
        on_zenoh_thread = zenoh.handlers.Callback(arrive, indirect=False)
        self._subs[name] = self.session.declare_subscriber(self.key(name), on_zenoh_thread)

    def send(self, sender: str, recipient: str, message: Any) -> None:
        """Queue ``message``: it leaves with the others of this callback of the loop (:meth:`flush`)."""
        if self.closed:
            return
        self._seq += 1
        now = self.clock.now
        env = Envelope(self._seq, sender, recipient, message, now, now)
        self.observer.on_send(env)
        self._queue.append(env)
        if len(self._queue) == 1:
            self.clock.defer(self.flush)

    def flush(self) -> None:
        """Encode (once per message object), sign and put every queued message, in order (reliable, blocking
        under congestion); ``before_flush`` first."""
        batch, self._queue = self._queue, []
        if not batch or self.closed:
            return
        if self.before_flush is not None:
            self.before_flush(batch)
        encoded: dict[int, bytes] = {}  # the batch holds every message: an id is not reused meanwhile
        wall = time.time()
        for env in batch:
            payload = encoded.get(id(env.message))
            if payload is None:
                payload = encoded[id(env.message)] = self.codec.encode(env.message)
            data = self.signer.seal(env.sender, env.recipient, payload, wall)
            pub = self._pubs.get(env.recipient)
            if pub is None:
                pub = self._pubs[env.recipient] = self.session.declare_publisher(
                    self.key(env.recipient),
                    congestion_control=zenoh.CongestionControl.BLOCK,
                    reliability=zenoh.Reliability.RELIABLE,
                )
            pub.put(data)
            self.bytes_sent += len(data)
        self.counts["sent"] += len(batch)

    # ------------------------------------------------------------ delivery (on the loop)
    def _arrive(self, name: str, data: bytes, received: float) -> None:
        self.bytes_received += len(data)
        env = self.gate.open(data, self.owner)
        if env is None:
            return
        if env.recipient != name:  # signed for another recipient: a captured message put on our key
            self.counts["misaddressed"] += 1
            return
        if self.sessions.check(env) is not None:  # another session, number or generation: before decoding
            return
        try:
            message = self.codec.decode(env.payload)
        except CodecError:  # the window has not moved
            self.counts["undecodable"] += 1
            return
        handler = self._handlers.get(name)
        if handler is None or self.closed or not self.sessions.admit(env, message):
            return
        self.latency.add(max(0.0, received - env.sent_at))
        now = self.clock.now
        sent_at = (env.sent_at - self.clock.epoch) * self.clock.scale
        delivered = Envelope(env.seq, env.sender, env.recipient, message, sent_at, now)
        self.counts["delivered"] += 1
        handler(delivered)
        self.observer.on_deliver(delivered)

    # ------------------------------------------------------------ presence and reports
    def declare_alive(self, agent: str) -> Any:
        """Declare this agent's liveliness token (after its subscribers): its vanishing tells it died."""
        return self.session.liveliness().declare_token(f"{self.namespace}/alive/{chunk(agent)}")

    def watch_alive(self, callback: Callable[[str, bool], None]) -> Any:
        """Call ``callback(agent, present)`` on the loop when an agent's token appears or vanishes (a hint only:
        anyone on the router may declare or withdraw one)."""
        prefix = f"{self.namespace}/alive/"

        def seen(sample: zenoh.Sample) -> None:
            agent = urllib.parse.unquote(str(sample.key_expr).removeprefix(prefix))
            present = sample.kind == zenoh.SampleKind.PUT
            self.clock.post(partial(callback, agent, present))

        return self.session.liveliness().declare_subscriber(f"{prefix}*", seen, history=True)

    def stats(self) -> dict[str, int]:
        """Messages sent and delivered, and dropped by reason."""
        out = dict(self.counts)
        for reason in GATE_REASONS:
            out[reason] = self.gate.counts[reason]
        for reason in (*SESSION_REASONS, "hellos"):
            out[reason] = self.sessions.counts[reason]
        out["bytes_sent"], out["bytes_received"] = self.bytes_sent, self.bytes_received
        return out

    def rejected(self) -> int:
        """Messages that reached this process and were not delivered (every drop reason)."""
        s = self.stats()
        return sum(s[r] for r in DROP_REASONS) + s["misaddressed"] + s["undecodable"]

    def close(self) -> None:
        """Send what is queued, then stop sending and receiving (the session is closed by its owner)."""
        self.flush()
        self.closed = True
        for sub in self._subs.values():
            with contextlib.suppress(zenoh.ZError):  # already gone with the session
                sub.undeclare()
        self._subs.clear()
