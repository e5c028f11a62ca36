"""The harness's own messages between agent processes (never seen by an agent), and what they share.

The agents speak the market's and the layers' messages; the processes that
host them speak these, on the bus names ``ctl/<agent>``, signed like every
other message.  A rover process first joins the OpTrader's session
(:class:`~marsmarket.bus.session.Hello` with a fresh nonce, answered by a
:class:`~marsmarket.bus.session.Welcome`).  The OpTrader's process
coordinates: it waits until every rover is present (authenticated) and has
sent its :class:`Join` (its capabilities, checked against the roster: a
mismatch is :class:`Refused`), sends each :class:`Start` (the market's
parameters and the epoch, the Unix time at which mission time is 0) until it
answers :class:`Ready`, hears each rover process's :class:`Status`, and at
the end asks each for its :class:`Report` (:class:`Finish`) and lets it go
(:class:`Bye`).  Every message the coordinator sends a rover process names
that process's nonce (hex), which the process checks: one meant for
another process of the rover is refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from marsmarket.bus.session import Hello, Welcome
from marsmarket.errors import InputError
from marsmarket.market.ledger import Entry
from marsmarket.market.modes import MarketConfig
from marsmarket.scheduling.heuristics import Exponential, NearestNext, Polynomial, Savings
from marsmarket.scheduling.scheduler import SchedulerSpec
from marsmarket.scheduling.stop import FirstOf, MaxSamples, MaxSeconds, NoImprovement
from marsmarket.scheduling.whistling import WhistlingParams

__all__ = [
    "CONTROL_TYPES",
    "Bye",
    "Finish",
    "FleetMission",
    "Join",
    "Ready",
    "Refused",
    "Report",
    "Start",
    "Status",
    "control_name",
    "owner",
    "seeds",
]


@dataclass(frozen=True, slots=True)
class FleetMission:
    """What a networked run does besides trading (the rovers' part of it).

    ``execute``: drive the plan from quiescence on each rover's own body;
    rovers report every ``heartbeat_period`` s and a rover silent for
    ``heartbeat_timeout`` s is dead; ``max_time`` caps execution.
    """

    execute: bool = False
    obstacles: int = 0
    control_rate: float = 10.0
    heartbeat_period: float = 1.0
    heartbeat_timeout: float = 5.0
    max_time: float = 50_000.0


@dataclass(frozen=True, slots=True)
class Join:
    """A rover process declares itself: its capabilities (checked against the OpTrader's roster) and, for the
    coordinator's report only, its start (the plan is judged on it). Sent once in the session, until
    :class:`Start` arrives (again while the OpTrader is out of sight); ``nonce`` is the one of its hello."""

    agent: str
    nonce: str
    x: float
    y: float
    speed: float
    instruments: tuple[str, ...] | None


@dataclass(frozen=True, slots=True)
class Refused:
    """The coordinator refuses ``agent``: its :class:`Join` says ``field`` is not what the roster says."""

    agent: str
    nonce: str
    field: str
    problem: str


@dataclass(frozen=True, slots=True)
class Start:
    """The coordinator opens the run for ``agent``'s process of ``nonce``: resent until :class:`Ready`."""

    agent: str
    nonce: str
    epoch: float
    scale: float
    mode: str
    mapa: int
    seed: int
    config: MarketConfig
    mission: FleetMission


@dataclass(frozen=True, slots=True)
class Ready:
    """``agent`` has built its agent (``restored``: from its journal)."""

    agent: str
    restored: bool = False


@dataclass(frozen=True, slots=True)
class Status:
    """A rover process's state, sent to the coordinator when it changes and every heartbeat period."""

    agent: str
    t: float
    parked: tuple[int, str, int] | None
    blocked: bool
    outbox: int
    holdings: tuple[str, ...]
    current: str | None
    alive: bool


@dataclass(frozen=True, slots=True)
class Finish:
    """The run is over: send your :class:`Report` (resent until it arrives)."""

    agent: str
    nonce: str


@dataclass(frozen=True, slots=True)
class Report:
    """A rover process's final state, as JSON text (:func:`marsmarket.fleet.node.final_state`)."""

    agent: str
    body: str


@dataclass(frozen=True, slots=True)
class Bye:
    """The coordinator has every report it will get: the process may exit."""

    agent: str
    nonce: str


#: The types the harness's codec decodes besides the agents' own.
CONTROL_TYPES: tuple[type, ...] = (
    Hello, Welcome, Join, Refused, Start, Ready, Status, Finish, Report, Bye, FleetMission, MarketConfig,
    SchedulerSpec, WhistlingParams, Entry, NearestNext, Savings, Polynomial, Exponential, MaxSamples, NoImprovement,
    MaxSeconds, FirstOf,
)  # fmt: skip


#: The prefixes of the bus names an agent speaks as besides its id (``exec/r1``, ``ctl/r1``: both ``r1``'s).
BUS_PREFIXES = ("exec/", "ctl/")


def control_name(agent: str) -> str:
    """Bus name of an agent's process harness.

    Examples
    --------
    >>> control_name("r1")
    'ctl/r1'
    """
    return f"ctl/{agent}"


def owner(name: str) -> str:
    """The agent that may speak as bus name ``name`` (a rover ``r1`` speaks as ``r1``, ``exec/r1``, ``ctl/r1``).

    Examples
    --------
    >>> owner("exec/r1"), owner("ctl/<optrader>"), owner("r1")
    ('r1', '<optrader>', 'r1')
    """
    for prefix in BUS_PREFIXES:
        if name.startswith(prefix):
            return name[len(prefix) :]
    return name


def refuse_bus_prefix(agent: str, field: str | None = None, file: str | None = None) -> None:
    """Refuse an agent id that starts like another agent's bus name (``ctl/r1`` is ``r1``'s, see :func:`owner`):
    ``r1``'s key would speak as that agent, and the agent itself not at all.

    Examples
    --------
    >>> refuse_bus_prefix("r1")
    >>> refuse_bus_prefix("exec/r1")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: agent id 'exec/r1' starts with 'exec/', a bus name of agent 'r1' (ids must ...)
    """
    for prefix in BUS_PREFIXES:
        if agent.startswith(prefix):
            problem = (f"agent id {agent!r} starts with {prefix!r}, a bus name of agent {owner(agent)!r} "
                       f"(ids must not start with {' or '.join(BUS_PREFIXES)})")  # fmt: skip
            raise InputError(problem, field=field, file=file)


def seeds(seed: int, n_rovers: int) -> tuple[list[np.random.SeedSequence], list[np.random.SeedSequence]]:
    """The seed streams a market session derives from ``seed`` (OpTrader first, then each rover's
    scheduler), and the rovers' asynchronous opening jitter: the same as
    :class:`~marsmarket.market.session.MarketSession`, so a process builds the agent the session would."""
    streams = np.random.SeedSequence(seed).spawn(1 + n_rovers)
    waits = np.random.SeedSequence([seed, 1]).spawn(n_rovers)
    return streams, waits
