"""Typed ports and skills: the data-flow wiring of the behavioural layer.

A :class:`Skill` owns input and output ports.  Writing a value to an output
port pushes it to every connected input port, and a new value on an input
port runs the skill (Goldberg et al. 2003, Sec. 2: skills are connected by
typed ports and run when data arrive).  Connections are type-checked when
they are made.

A connection may cross rovers: :class:`BusLink` carries the values of an
output port over the message bus to an input port on another rover, with
the bus's latency and faults, so one rover's sensor skill can drive another
rover's effector skill (a distributed control loop).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, Protocol, TypeVar

from marsmarket.bus.sim import Envelope, SimBus

__all__ = ["BusLink", "InPort", "OutPort", "PortListener", "PortValue", "Skill", "connect"]

T = TypeVar("T")


class PortListener(Protocol):
    """Anything that runs when one of its input ports receives a value."""

    def on_input(self, port: InPort[Any]) -> None:
        """A new value arrived on ``port``."""
        ...


class InPort(Generic[T]):
    """An input port of a skill; a new value runs the skill.

    Examples
    --------
    >>> class Echo(Skill):
    ...     def __init__(self):
    ...         super().__init__("echo"); self.x = self.input("x", float); self.got = []
    ...     def run(self, port): self.got.append(port.value)
    >>> e = Echo(); e.x.push(2.0); e.got
    [2.0]
    """

    __slots__ = ("name", "owner", "type", "value")

    def __init__(self, owner: PortListener, name: str, type_: type[T]) -> None:
        self.owner = owner
        self.name = name
        self.type = type_
        self.value: T | None = None

    def push(self, value: T) -> None:
        """Deliver ``value`` and run the owner."""
        self.value = value
        self.owner.on_input(self)


class OutPort(Generic[T]):
    """An output port: fans each written value out to its subscribers."""

    __slots__ = ("links", "name", "owner", "type", "value")

    def __init__(self, owner: object, name: str, type_: type[T]) -> None:
        self.owner = owner
        self.name = name
        self.type = type_
        self.value: T | None = None
        self.links: list[Callable[[T], None]] = []

    def write(self, value: T) -> None:
        """Publish ``value`` to every connected input."""
        self.value = value
        for link in self.links:
            link(value)

    def subscribe(self, callback: Callable[[T], None]) -> None:
        """Call ``callback`` with every written value (for layers above)."""
        self.links.append(callback)


def connect(out: OutPort[T], inp: InPort[T]) -> None:
    """Wire ``out`` to ``inp`` (same rover); the types must agree.

    Raises
    ------
    TypeError
        When the port types differ.

    Examples
    --------
    >>> class Sink(Skill):
    ...     def __init__(self):
    ...         super().__init__("sink"); self.x = self.input("x", int)
    >>> class Src(Skill):
    ...     def __init__(self):
    ...         super().__init__("src"); self.y = self.output("y", int)
    >>> a, b = Src(), Sink(); connect(a.y, b.x); a.y.write(3); b.x.value
    3
    """
    _check_types(out, inp)
    out.links.append(inp.push)


def _check_types(out: OutPort[Any], inp: InPort[Any]) -> None:
    if not issubclass(out.type, inp.type):
        raise TypeError(f"cannot connect {out.name} ({out.type.__name__}) to {inp.name} ({inp.type.__name__})")


class Skill:
    """A behaviour skill: ports in, ports out, an action run on new input.

    Subclasses create ports with :meth:`input` and :meth:`output` and
    override :meth:`run`.
    """

    def __init__(self, name: str) -> None:
        self.name = name
        self.inputs: dict[str, InPort[Any]] = {}
        self.outputs: dict[str, OutPort[Any]] = {}

    def input(self, name: str, type_: type[T]) -> InPort[T]:
        """Create an input port."""
        port: InPort[T] = InPort(self, f"{self.name}.{name}", type_)
        self.inputs[name] = port
        return port

    def output(self, name: str, type_: type[T]) -> OutPort[T]:
        """Create an output port."""
        port: OutPort[T] = OutPort(self, f"{self.name}.{name}", type_)
        self.outputs[name] = port
        return port

    def on_input(self, port: InPort[Any]) -> None:
        """Data-flow trigger: a new value on ``port`` runs the action."""
        self.run(port)

    def run(self, port: InPort[Any]) -> None:
        """The skill's action; the default only latches the value."""


@dataclass(frozen=True, slots=True)
class PortValue:
    """A port value in transit between rovers."""

    link: str
    value: Any


class BusLink(Generic[T]):
    """A cross-rover connection: ``out`` on one rover feeds ``inp`` on another over the bus.

    Parameters
    ----------
    bus
        The bus (its latency and faults apply).
    out, inp
        The ports; their types must agree.
    sender, recipient
        Bus names of the two ends; ``recipient`` is registered on the bus,
        so it must not be a name another party uses.

    Examples
    --------
    >>> from marsmarket.bus.sim import Simulation
    >>> class Src(Skill):
    ...     def __init__(self):
    ...         super().__init__("src"); self.y = self.output("y", float)
    >>> class Sink(Skill):
    ...     def __init__(self):
    ...         super().__init__("sink"); self.x = self.input("x", float)
    >>> sim = Simulation(); bus = SimBus(sim, latency=0.1); a, b = Src(), Sink()
    >>> _ = BusLink(bus, a.y, b.x, "r1/src", "r2/sink"); a.y.write(1.5); b.x.value is None
    True
    >>> sim.run_until(1.0); b.x.value
    1.5
    """

    def __init__(self, bus: SimBus, out: OutPort[T], inp: InPort[T], sender: str, recipient: str) -> None:
        _check_types(out, inp)
        self.bus = bus
        self.inp = inp
        self.sender = sender
        self.recipient = recipient
        self.key = f"{out.name}->{inp.name}"
        self.sent = 0
        out.links.append(self._send)
        bus.register(recipient, self._receive)

    def _send(self, value: T) -> None:
        self.sent += 1
        self.bus.send(self.sender, self.recipient, PortValue(self.key, value))

    def _receive(self, env: Envelope) -> None:
        msg = env.message
        if isinstance(msg, PortValue) and msg.link == self.key:
            self.inp.push(msg.value)
