"""Interfaces between the layers, and the messages executives exchange across rovers.

The layers talk through small protocols: the executive commands a
:class:`Behaviour` (the skill graph) and reports to an
:class:`ExecutiveListener` (the planning layer); observers (the trace)
subclass :class:`ExecutiveObserver`.  Executives of different rovers
exchange :class:`ExecEvent`, :class:`ExecSubscribe`, :class:`ExecSpawn` and
:class:`ExecTerminate` over the bus.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from marsmarket.stack.ports import OutPort
from marsmarket.stack.skills import Goal, Status

if TYPE_CHECKING:
    from marsmarket.stack.tasks import Node, NodeState

__all__ = [
    "Behaviour",
    "ExecEvent",
    "ExecSpawn",
    "ExecSubscribe",
    "ExecTerminate",
    "ExecutiveListener",
    "ExecutiveObserver",
    "exec_address",
]


def exec_address(rover: str) -> str:
    """Bus name of a rover's executive.

    Examples
    --------
    >>> exec_address("r1")
    'exec/r1'
    """
    return f"exec/{rover}"


class Behaviour(Protocol):
    """What the executive commands in the behavioural layer."""

    status: OutPort[Status]

    def go_to(self, goal: Goal) -> None:
        """Drive to a goal."""
        ...

    def keep_still(self, until: float, tag: str = "") -> None:
        """Hold position until a time."""
        ...

    def stop(self) -> None:
        """Drop every goal."""
        ...


class ExecutiveListener(Protocol):
    """The layer above (planning): hears how root tasks end."""

    def on_complete(self, root: Node) -> None:
        """A root task is done."""
        ...

    def on_failed(self, root: Node, reason: str) -> None:
        """A root task failed and no handler could recover it."""
        ...


class ExecutiveObserver:
    """Trace hook of an executive; every method is a no-op to override."""

    def on_state(self, rover: str, node: Node, t: float) -> None:
        """A node changed state (``node.state``)."""

    def on_exception(self, rover: str, node: Node, reason: str, handled: bool, t: float) -> None:
        """A node raised ``reason``; ``handled`` when a policy will retry."""


@dataclass(frozen=True, slots=True)
class ExecEvent:
    """Node ``node`` of ``rover`` is now in ``state``."""

    rover: str
    node: str
    state: NodeState


@dataclass(frozen=True, slots=True)
class ExecSubscribe:
    """``subscriber`` wants the state changes of node ``node``."""

    node: str
    subscriber: str


@dataclass(frozen=True, slots=True)
class ExecSpawn:
    """Run ``root`` on the recipient's executive."""

    root: Node


@dataclass(frozen=True, slots=True)
class ExecTerminate:
    """Cancel node ``node`` on the recipient's executive."""

    node: str
