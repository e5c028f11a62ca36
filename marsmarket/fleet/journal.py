"""A rover process's journal: its trader's stable state, rewritten atomically before each batch of messages it sends.

Write-ahead: whatever a message tells the team (a task taken, an award
sent, a token passed) is on disk before the message leaves, so a process
killed at any point and started again with the same id carries on from a
state the team may already have heard of, never from one it has not.  A
kill between the journal and the send only loses the send, which the
protocol resends (awards and tokens are resent until acknowledged; a buyer
takes a task once per award id).  The file is replaced by a rename (it is
never half-written) and not flushed to disk: it survives the process, not
the machine.

The state is encoded key by key, and a key whose value equals the one last
written (its values are immutable: tuples, frozen messages) reuses that
encoding, so a rover holding a hundred tasks does not encode them again for
every batch; the file is rewritten only when its bytes change.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from typing import Any

from marsmarket.bus.codec import CodecError, JsonCodec
from marsmarket.io import read_input
from marsmarket.output import write_output

__all__ = ["Journal", "Record"]

_VERSION = 4  # 4: no scenario digest (a run is its epoch); 3: awaiting contracts carry the pairs' routes


@dataclass(frozen=True)
class Record:
    """One journal entry: for which run, the trader's state, the body's pose."""

    agent: str
    epoch: float
    state: dict[str, Any]
    pose: tuple[float, float] | None


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON")


class Journal:
    """The journal file of one rover process.

    Examples
    --------
    >>> import tempfile
    >>> from marsmarket.market.messages import WIRE_TYPES
    >>> j = Journal(os.path.join(tempfile.mkdtemp(), "r1.journal"), JsonCodec(WIRE_TYPES))
    >>> j.load() is None
    True
    >>> j.write(Record("r1", 5.0, {"route": ("rock-01",)}, (1.0, 2.0)))
    True
    >>> j.write(Record("r1", 5.0, {"route": ("rock-01",)}, (1.0, 2.0)))  # unchanged: not rewritten
    False
    >>> j.load().state["route"]
    ('rock-01',)
    """

    def __init__(self, path: str | os.PathLike[str], codec: JsonCodec) -> None:
        self.path = os.fspath(path)
        self.codec = codec
        self._last: bytes | None = None
        self._parts: dict[str, tuple[Any, str]] = {}  # each state key's last value and its JSON
        self.writes = 0

    def _part(self, key: str, value: Any) -> str:
        """The JSON of one state value (its last encoding when the value is unchanged)."""
        last = self._parts.get(key)
        if last is not None and type(last[0]) is type(value) and last[0] == value:
            return last[1]
        text = json.dumps(self.codec.dump(value), separators=(",", ":"), allow_nan=False)
        self._parts[key] = (value, text)
        return text

    def write(self, record: Record) -> bool:
        """Replace the journal with ``record`` (atomically); False when it says what the file says."""
        head = {
            "version": _VERSION,
            "agent": record.agent,
            "epoch": record.epoch,
            "pose": list(record.pose) if record.pose is not None else None,
        }
        state = ",".join(f"{json.dumps(k)}:{self._part(k, v)}" for k, v in record.state.items())
        text = json.dumps(head, separators=(",", ":"), allow_nan=False)[:-1] + ',"state":{' + state + "}}"
        data = text.encode("utf-8")
        if data == self._last:
            return False
        write_output(self.path, data, mode=0o600, durable=False, batch=False)
        self._last = data
        self.writes += 1
        return True

    def load(self) -> Record | None:
        """The journal's record, or None when there is no journal (a corrupt one is bad input)."""
        if not os.path.exists(self.path):
            return None
        data = read_input(self.path)  # a directory or an unreadable file is said as such
        try:
            doc = json.loads(data.decode("utf-8"), parse_constant=_no_constant)  # NaN, Infinity: not JSON
            if isinstance(doc, dict) and doc.get("version") != _VERSION and "state" in doc:
                from marsmarket.errors import InputError

                got = doc.get("version")
                raise InputError(f"version {got!r} is not the version this marsmarket reads ({_VERSION})",
                                 field="version", file=self.path)  # fmt: skip
            if not isinstance(doc, dict) or doc.get("version") != _VERSION or not isinstance(doc.get("state"), dict):
                raise ValueError
            state = {str(k): self.codec.load(v) for k, v in doc["state"].items()}
            pose = doc["pose"]
            if isinstance(doc["epoch"], bool) or not isinstance(doc["epoch"], int | float):
                raise ValueError
            record = Record(
                str(doc["agent"]), float(doc["epoch"]), state,
                (float(pose[0]), float(pose[1])) if pose is not None else None,
            )  # fmt: skip
            if not all(map(math.isfinite, (record.epoch, *(record.pose or ())))):
                raise ValueError
            return record
        except (ValueError, KeyError, TypeError, IndexError, UnicodeDecodeError, CodecError, RecursionError) as exc:
            from marsmarket.errors import InputError

            if isinstance(exc, InputError):
                raise
            raise InputError("not a marsmarket journal (or a corrupt one)", file=self.path) from None
