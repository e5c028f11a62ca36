"""Messages to bytes and back: the wire format of every message agents exchange.

A message is a frozen dataclass of plain values (strings, numbers, booleans,
tuples, enums and nested dataclasses such as an executive's task tree).  On
the wire it is one JSON object ``{"v": SCHEMA, "type": NAME, "body": {...}}``
(UTF-8); nested dataclasses and enums carry their type name.  Only the types
registered here can be decoded, so a malformed or foreign payload raises
:class:`CodecError`, which a transport counts and drops: it never reaches an
agent.

The codec knows the types it may build (each layer lists its own: the
market's :data:`~marsmarket.market.messages.WIRE_TYPES`, the stack's
:data:`~marsmarket.stack.interfaces.WIRE_TYPES`).  The in-process bus can run
every message through it (``SimBus(codec=JsonCodec(types))``), which is how
a test shows that agents share nothing but bytes.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
from collections.abc import Iterable
from typing import Any

__all__ = ["SCHEMA", "CodecError", "JsonCodec"]

#: Version of the wire format; a payload of another version is refused (2: the swap contracts'
#: fields of ``CallForBids``, ``Bid`` and ``Award``; 3: the pair contracts', ``Award.exchange`` a tuple;
#: 4: ``CallForBids.seller``, what a swap or pair seller discloses of itself; 5: ``YourTurn`` without
#: ``resume``, which OTafter's token no longer carries; 6: ``CallForBids.reserves`` and ``bundle_reserves``, the
#: seller's reserves, and ``Decline``, the answer of a callee with no bid).
SCHEMA = 6

#: Fields of a task node that are run-time state, not part of a task tree sent to another rover.
_RUNTIME = {"Node": {"id", "parent", "state", "started_at", "ended_at", "deadline", "retries", "reason"},
            "Navigate": {"goal"}, "Backoff": {"goal"}}  # fmt: skip


class CodecError(ValueError):
    """A payload that is not a well-formed message of a known type and schema."""


_PLAIN = (str, int, float, bool, type(None))
#: Per dataclass type: the names of the fields that go on the wire (None: not a dataclass); filled on first use.
_WIRE_FIELDS: dict[type, tuple[str, ...] | None] = {}


def _wire_fields(cls: type) -> tuple[str, ...] | None:
    names = _WIRE_FIELDS.get(cls, ())
    if names == ():
        if dataclasses.is_dataclass(cls):
            skip = _RUNTIME.get(cls.__name__, set())
            names = tuple(f.name for f in dataclasses.fields(cls) if f.name not in skip)
        else:
            names = None
        _WIRE_FIELDS[cls] = names
    return names


def _encode(value: Any) -> Any:
    cls = type(value)
    if cls in _PLAIN:
        if cls is float and not math.isfinite(value):
            return {"__float__": repr(value)}
        return value
    if cls is tuple or cls is list:
        return [_encode(v) for v in value]
    if isinstance(value, enum.Enum):
        return {"__enum__": cls.__name__, "value": value.value}
    names = _wire_fields(cls)
    if names is not None:
        return {"__type__": cls.__name__, "fields": {n: _encode(getattr(value, n)) for n in names}}
    if isinstance(value, tuple) and hasattr(value, "_fields"):  # a NamedTuple (a pose on a port link)
        return {"__named__": cls.__name__, "items": [_encode(v) for v in value]}
    if isinstance(value, (tuple, list)):
        return [_encode(v) for v in value]
    if isinstance(value, frozenset):  # a rover's instruments: sorted, one spelling for one set
        return sorted(_encode(v) for v in value)
    if isinstance(value, float) and not math.isfinite(value):
        return {"__float__": repr(value)}
    if isinstance(value, (str, int, float, bool)):
        return value
    raise CodecError(f"cannot encode a {cls.__name__}")


class JsonCodec:
    """JSON wire format with an explicit schema version.

    Parameters
    ----------
    types
        The message types (and the dataclasses and enums they carry) it may decode.

    Examples
    --------
    >>> from marsmarket.market.messages import WIRE_TYPES, Bid
    >>> c = JsonCodec(WIRE_TYPES); b = Bid(3, "r1", (("rock-01", 12.5),))
    >>> c.decode(c.encode(b)) == b
    True
    >>> c.decode(b"not json")
    Traceback (most recent call last):
        ...
    marsmarket.bus.codec.CodecError: not JSON
    """

    def __init__(self, types: Iterable[type]) -> None:
        self.types = {t.__name__: t for t in types}

    def encode(self, message: Any) -> bytes:
        """The bytes of ``message``."""
        enc = _encode(message)
        if not isinstance(enc, dict) or "__type__" not in enc:
            raise CodecError(f"not a message: {type(message).__name__}")
        payload = {"v": SCHEMA, "type": enc["__type__"], "body": enc["fields"]}
        return json.dumps(payload, separators=(",", ":"), allow_nan=False).encode("utf-8")

    def decode(self, data: bytes) -> Any:
        """The message in ``data``; :class:`CodecError` if it is not one."""
        try:
            payload = json.loads(data.decode("utf-8"))
        except (UnicodeDecodeError, ValueError, RecursionError):
            raise CodecError("not JSON") from None
        if not isinstance(payload, dict) or payload.get("v") != SCHEMA:
            raise CodecError(f"not a message of schema {SCHEMA}")
        return self._build(payload.get("type"), payload.get("body"), depth=0)

    def dump(self, value: Any) -> Any:
        """A JSON value for ``value``: a message, a dataclass, a tuple or list of them, or a plain value.

        Examples
        --------
        >>> from marsmarket.market.messages import WIRE_TYPES, Bid
        >>> c = JsonCodec(WIRE_TYPES); v = (Bid(1, "r1", ()), None, 2.5)
        >>> c.load(json.loads(json.dumps(c.dump(v)))) == v
        True
        """
        return _encode(value)

    def load(self, obj: Any) -> Any:
        """The value of a JSON value made by :meth:`dump` (:class:`CodecError` if it is not one)."""
        return self._value(obj, 0)

    def _build(self, name: object, body: object, depth: int) -> Any:
        cls = self.types.get(name) if isinstance(name, str) else None
        if cls is None or not dataclasses.is_dataclass(cls) or not isinstance(body, dict):
            raise CodecError(f"unknown message type {name!r}")
        names = _init_fields(cls)
        if not names.issuperset(body):
            raise CodecError(f"{name}: unknown fields {sorted(set(body) - names)}")
        kwargs = {k: self._value(v, depth + 1) for k, v in body.items()}
        try:
            return cls(**kwargs)
        except (TypeError, ValueError) as exc:
            raise CodecError(f"{name}: {exc}") from None

    def _value(self, v: Any, depth: int) -> Any:
        if depth > 64:
            raise CodecError("nested too deeply")
        if isinstance(v, list):
            return tuple(self._value(x, depth + 1) for x in v)
        if isinstance(v, dict):
            if "__type__" in v:
                obj = self._build(v["__type__"], v.get("fields"), depth)
                return _listify(obj)
            if "__enum__" in v:
                cls = self.types.get(v["__enum__"])
                if cls is None or not issubclass(cls, enum.Enum):
                    raise CodecError(f"unknown enum {v['__enum__']!r}")
                try:
                    return cls(v.get("value"))
                except ValueError:
                    raise CodecError(f"bad {v['__enum__']} value") from None
            if "__named__" in v:
                cls = self.types.get(v["__named__"])
                items = v.get("items")
                if cls is None or not hasattr(cls, "_fields") or not isinstance(items, list):
                    raise CodecError(f"unknown tuple type {v['__named__']!r}")
                try:
                    return cls(*(self._value(x, depth + 1) for x in items))
                except TypeError:
                    raise CodecError(f"bad {v['__named__']}") from None
            if "__float__" in v and v["__float__"] in ("inf", "-inf", "nan"):
                return float(v["__float__"])
            raise CodecError("unknown object")
        return v


_INIT_FIELDS: dict[type, frozenset[str]] = {}


def _init_fields(cls: type) -> frozenset[str]:
    """The names a dataclass's constructor takes (cached per type)."""
    names = _INIT_FIELDS.get(cls)
    if names is None:
        names = _INIT_FIELDS[cls] = frozenset(f.name for f in dataclasses.fields(cls) if f.init)
    return names


def _listify(obj: Any) -> Any:
    """Mutable task trees keep lists where their dataclass has list fields (children, constraints)."""
    params = getattr(type(obj), "__dataclass_params__", None)
    if params is None or params.frozen:
        return obj
    for f in dataclasses.fields(obj):
        val = getattr(obj, f.name)
        if isinstance(val, tuple) and "list" in str(f.type):
            setattr(obj, f.name, list(val))
    return obj
