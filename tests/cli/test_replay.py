"""Tests of `marsmarket replay` and `run --execute --replay`."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from marsmarket.cli import main


def test_run_execute_writes_trace_and_replay(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """`run --execute --replay` writes the page of the same mission that `replay` makes from its trace."""
    trace, page, again = tmp_path / "t.jsonl", tmp_path / "m.html", tmp_path / "again.html"
    argv = ["run", "--rocks", "8", "--rovers", "3", "--execute", "--kill", "r1@10", "--json"]
    assert main([*argv, "--trace", str(trace), "--replay", str(page)]) == 0
    assert json.loads(capsys.readouterr().out)["written"] == [str(trace), str(page)]
    assert main(["replay", str(trace), "-o", str(again), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["written"] == [str(again)] and out["bytes"] == again.stat().st_size
    assert again.read_bytes() == page.read_bytes()


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ('{"t":0,"seq":0,"event":"death"}\n', "line 1: has no header line"),
        ('{"schema":"marsmarket-trace","version":2}\n', "line 1: the header has no scenario"),
        ('{"schema":"marsmarket-trace","version":2}\n{"t":1,"seq":0}\n', "line 2: event must be a non-empty string"),
    ],
)
def test_bad_trace_exits_2_and_writes_nothing(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, content: str, message: str
) -> None:
    """A trace that is not a version-2 mission trace: one stderr line naming file and line, exit 2, no page."""
    trace = tmp_path / "bad.jsonl"
    trace.write_text(content)
    assert main(["replay", str(trace), "-o", str(tmp_path / "m.html")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{trace}: {message}" in err and not (tmp_path / "m.html").exists()


def test_replay_needs_execute_and_a_distinct_output(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """--replay without --execute, and a page written over its own trace, are refused before any work."""
    assert main(["run", "--rocks", "3", "--replay", str(tmp_path / "m.html")]) == 2
    assert "--replay needs --execute" in capsys.readouterr().err
    trace = tmp_path / "t.jsonl"
    trace.write_text("{}\n")
    assert main(["replay", str(trace), "-o", str(trace)]) == 2
    assert trace.read_text() == "{}\n"


def test_a_trace_cut_at_a_line_boundary_is_replayed_with_a_warning(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """A trace that lost its last lines still replays, but the user is told it was cut short; a whole one is not."""
    trace, page = tmp_path / "t.jsonl", tmp_path / "m.html"
    assert main(["run", "--rocks", "6", "--rovers", "2", "--execute", "--trace", str(trace), "--json"]) == 0
    capsys.readouterr()
    assert main(["replay", str(trace), "-o", str(page), "--json"]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and json.loads(captured.out)["ended"] is True
    lines = trace.read_text().splitlines(keepends=True)
    cut = tmp_path / "cut.jsonl"
    cut.write_text("".join(lines[: len(lines) // 2]))
    assert main(["replay", str(cut), "-o", str(tmp_path / "cut.html"), "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["ended"] is False and (tmp_path / "cut.html").exists()
    assert captured.err.count("\n") == 1 and "no end record: the trace was cut short" in captured.err
