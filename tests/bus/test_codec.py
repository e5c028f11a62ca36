"""Tests of the wire format: every message survives the round trip; bad payloads are refused."""

from __future__ import annotations

import contextlib
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from marsmarket.bus.codec import SCHEMA, CodecError, JsonCodec
from marsmarket.market.messages import Award, Bid, CallForBids, Decline, Quiescent, YourTurn
from marsmarket.problem import Task
from marsmarket.stack.interfaces import ANY_ROVER, ExecEvent, ExecSpawn, Heartbeat, wire_types
from marsmarket.stack.ports import PortValue
from marsmarket.stack.skills import Pose
from marsmarket.stack.tasks import NodeState, Ref, characterise_rock

CODEC = JsonCodec(wire_types())

ids = st.text(st.characters(min_codepoint=33, max_codepoint=0x2FF), min_size=1, max_size=12)
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@given(ids, ids, st.integers(0, 10**9), st.lists(st.tuples(ids, finite), max_size=5))
def test_market_messages_round_trip(a: str, b: str, n: int, prices: list[tuple[str, float]]) -> None:
    """Calls, bids, awards and tokens decode to equal messages."""
    for msg in (
        CallForBids(n, a, tuple(p[0] for p in prices), 8.5),
        Bid(n, b, tuple(prices)),
        Award(f"{a}#{n}", n, a, b, b, 3.25, mandatory=True),
        CallForBids(n, a, (a, b), 8.5, best=2, bundles=((a, b),), bundle_size=3),
        Bid(n, b, tuple(prices), tuple(((p[0], a), p[1]) for p in prices)),
        Award(f"{a}#{n}", n, a, b, a, 7.5, bundle=(b,)),
        YourTurn(n, a, n + 1, a, b, quiet=3, op_left=False, stalled=True, turns=9, rounds=2),
        Quiescent(n, a, n, b, blocked=True, turns=4, rounds=1),
    ):
        assert CODEC.decode(CODEC.encode(msg)) == msg


def test_a_decline_and_a_call_with_reserves_round_trip_and_ill_sized_reserves_are_refused() -> None:
    """A decline and a call whose reserves include a task not for sale (``-inf``) decode to equal messages; a
    call whose reserves do not match its tasks (or are not numbers) is refused as undecodable."""
    call = CallForBids(4, "r1", ("a", "b"), 8.5, bundles=(("a", "b"),), reserves=(3.5, -math.inf),
                       bundle_reserves=(6.25,))  # fmt: skip
    for msg in (call, Decline(4, "r2"), Decline(4, "r2", read=False)):
        assert CODEC.decode(CODEC.encode(msg)) == msg
    good = CODEC.encode(CallForBids(4, "r1", ("a", "b"), 8.5, reserves=(1.0, 2.0)))
    for bad in (b'"reserves":[1.0]', b'"reserves":[1.0,"x"]', b'"reserves":[1.0,true]'):
        with pytest.raises(CodecError):
            CODEC.decode(good.replace(b'"reserves":[1.0,2.0]', bad))


def test_layer_messages_round_trip_with_trees_enums_and_infinities() -> None:
    """A heartbeat, an executive event, a spawned task tree and a port value keep their types."""
    hb = Heartbeat("r1", 1.5, 2.0, 3.0, "rock-01", ("rock-01", "rock-02"), ("rock-00",), (), ("r3",), (2, "r1", 7))
    assert CODEC.decode(CODEC.encode(hb)) == hb
    ev = ExecEvent("r2", "rock-07/approach", NodeState.DONE)
    assert CODEC.decode(CODEC.encode(ev)) == ev
    tree = characterise_rock(Task("rock-07", 1.0, 2.0, 5.0), timeout=math.inf)
    tree.children[-1].wait_for.append(Ref(ANY_ROVER, "rock-07b/approach"))
    back = CODEC.decode(CODEC.encode(ExecSpawn("r1#1", "r1", tree)))
    assert [c.kind for c in back.root.children] == ["navigate", "approach", "measure"]
    assert back.root.children[-1].wait_for == [Ref(ANY_ROVER, "rock-07b/approach")]
    assert back.root.timeout == math.inf and isinstance(back.root.children, list)
    pv = PortValue("a->b", Pose(1.0, 2.0, 3.0))
    out = CODEC.decode(CODEC.encode(pv))
    assert out == pv and isinstance(out.value, Pose)


@pytest.mark.parametrize(
    "data",
    [
        b"",
        b"\xff\xfe",
        b"[]",
        b'{"v": 99, "type": "Bid", "body": {}}',
        f'{{"v": {SCHEMA}, "type": "Nope", "body": {{}}}}'.encode(),
        f'{{"v": {SCHEMA}, "type": "Bid", "body": {{"auction": 1}}}}'.encode(),
        f'{{"v": {SCHEMA}, "type": "Bid", "body": {{"auction": 1, "bidder": "r", "prices": [], "x": 1}}}}'.encode(),
        f'{{"v": {SCHEMA}, "type": "ExecEvent", "body": {{"rover": "r", "node": "n", '
        f'"state": {{"__enum__": "NodeState", "value": "flying"}}}}}}'.encode(),
        b"[" * 100_000,
    ],
)
def test_malformed_payloads_are_codec_errors(data: bytes) -> None:
    """Garbage, another schema, an unknown type or field, a bad enum value: CodecError, never anything else."""
    with pytest.raises(CodecError):
        CODEC.decode(data)


@given(st.binary(max_size=200))
def test_any_bytes_decode_or_raise_codec_error(data: bytes) -> None:
    """Random bytes never raise anything but CodecError."""
    with contextlib.suppress(CodecError):
        CODEC.decode(data)
