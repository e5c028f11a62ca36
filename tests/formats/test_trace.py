"""Tests of marsmarket.formats.trace: the trace file's header, its events and the one reader."""

from __future__ import annotations

from pathlib import Path

import pytest

from marsmarket.errors import InputError
from marsmarket.formats.trace import VERSION, encode, header, parse_trace, read_trace

HEAD = encode(header({"rovers": [{"id": "r1", "x": 0, "y": 0}]}, {"pose_rate": 2.0}))


def test_header_carries_schema_version_scenario_and_mission() -> None:
    """The header line names the schema and version, then the scenario and the mission."""
    tf = parse_trace([HEAD, '{"t":0.5,"seq":0,"event":"pose","rovers":{"r1":[1,2,90]}}'])
    assert tf.header["schema"] == "marsmarket-trace" and tf.version == VERSION == 2
    assert tf.header["scenario"]["rovers"][0]["id"] == "r1" and tf.header["mission"]["pose_rate"] == 2.0
    assert tf.kinds() == {"pose": 1} and tf.of("pose")[0]["rovers"]["r1"] == [1, 2, 90]


@pytest.mark.parametrize(
    ("lines", "message"),
    [
        ([], "line 1: is empty (no header line)"),
        (['{"t":0,"seq":0,"event":"death"}'], "line 1: has no header line"),
        (['{"schema":"other","version":2}'], "line 1: schema must be 'marsmarket-trace'"),
        (['{"schema":"marsmarket-trace","version":3}'], "line 1: version 3 is not the version this marsmarket reads"),
        (['{"schema":"marsmarket-trace","version":true}'], "line 1: version must be a positive integer"),
        ([HEAD, "[1, 2]"], "line 2: an event must be a JSON object"),
        ([HEAD, "{oops"], "line 2: not a JSON object"),
        ([HEAD, '{"t":NaN,"seq":0,"event":"x"}'], "line 2: not a JSON object: NaN is not allowed"),
        ([HEAD, '{"t":-1,"seq":0,"event":"x"}'], "line 2: t must be a number >= 0"),
        ([HEAD, '{"t":2,"seq":1,"event":"x"}', '{"t":1,"seq":2,"event":"x"}'], "line 3: events are out of (t, seq)"),
        ([HEAD, '{"t":1,"seq":0,"event":"pose","rovers":{"r1":[1,2]}}'], "line 2: a pose's rovers must map"),
        ([HEAD, '{"t":1,"seq":0,"event":"route","rover":"r1","tasks":[1],"cost":0}'], "line 2: a route's tasks"),
    ],
)
def test_bad_traces_are_refused_naming_the_line(lines: list[str], message: str) -> None:
    """Each malformed trace is one InputError naming the file, the line and what is wrong."""
    with pytest.raises(InputError) as err:
        parse_trace(lines, "t.jsonl")
    assert str(err.value).startswith("t.jsonl: ") and message in str(err.value)


def test_reader_refuses_what_is_not_a_text_file(tmp_path: Path) -> None:
    """The reader goes through the one input reader: missing and binary files are refused."""
    with pytest.raises(InputError, match="file not found"):
        read_trace(tmp_path / "missing.jsonl")
    (tmp_path / "b.jsonl").write_bytes(b"\xff\xfe")
    with pytest.raises(InputError, match="not UTF-8"):
        read_trace(tmp_path / "b.jsonl")


def test_a_written_trace_ends_with_its_end_record_and_any_cut_loses_it() -> None:
    """The writer's last line is the end record; every prefix of the file reads as not ended, the whole as ended."""
    from marsmarket.stack.trace import Trace

    tr = Trace(header({"rovers": []}))
    tr.add(2.0, "death", rover="r2")
    tr.add(1.0, "start", rover="r1", task="a")
    lines = tr.lines()
    whole = parse_trace(lines)
    assert whole.ended and [e["event"] for e in whole.events] == ["start", "death"]
    assert all(not parse_trace(lines[:k]).ended for k in range(1, len(lines)))


@pytest.mark.parametrize(
    ("tail", "message"),
    [
        (['{"t":1,"seq":1,"event":"end","events":0}'], "line 3: the end record counts 0 events, the file has 1"),
        (['{"t":1,"seq":1,"event":"end","events":true}'], "the end record counts True events"),
        (['{"t":1,"seq":1,"event":"end","events":1}', '{"t":2,"seq":2,"event":"x"}'], "line 4: an event after the end"),
    ],
)
def test_a_wrong_or_misplaced_end_record_is_refused(tail: list[str], message: str) -> None:
    """An end record must count the events before it and be the last line."""
    with pytest.raises(InputError, match=message.replace("(", r"\(")):
        parse_trace([HEAD, '{"t":1,"seq":0,"event":"x"}', *tail], "t.jsonl")
