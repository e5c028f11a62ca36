"""``marsmarket fleet``'s options checked before any process starts."""

from __future__ import annotations

from pathlib import Path

import pytest

from marsmarket.cli import main

FIELD = ["fleet", "--rocks", "3", "--rovers", "2"]


@pytest.mark.parametrize(
    ("faults", "message"),
    [
        (["--kill", "r1@5", "--kill", "r1@6"], "--kill: r1 is killed again at 6"),
        (["--restart", "r1@5"], "--restart: r1@5: the rover is not killed before it"),
        (["--kill", "r1@5", "--restart", "r1@3"], "--restart: r1@3: the rover is not killed before it"),
        (["--kill", "r1@5", "--restart", "r1@5"], "--restart: r1@5: the rover is killed at that same time"),
        (["--kill", "r1@1", "--restart", "r1@2", "--restart", "r1@3"], "--restart: r1@3"),
        (["--kill", "r1@1", "--restart", "r2@2"], "--restart: r2@2"),
        (["--pause", "r1@1+5", "--pause", "r1@2+5"], "--pause: r1@2: overlaps its pause until 6"),
    ],
)
def test_faults_that_cannot_happen_in_order_exit_2(
    capsys: pytest.CaptureFixture[str], faults: list[str], message: str
) -> None:
    """A second kill, a restart of a live rover, overlapping pauses: one line naming the option, status 2."""
    assert main([*FIELD, *faults]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_a_bad_team_or_tls_directory_exits_2_before_starting(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A missing --team directory, a team of other rovers, a --tls directory without its files: one line, status 2."""
    assert main(["keys", str(tmp_path / "team"), "--rocks", "3", "--rovers", "1", "-q"]) == 0
    cases = [
        (["--team", str(tmp_path / "nosuch")], "--team: not a directory"),
        (["--team", str(tmp_path / "team")], "members: has no member 'r2'"),
        (["--tls", str(tmp_path)], "missing ca.pem"),
    ]
    for argv, message in cases:
        assert main([*FIELD, *argv]) == 2
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
