"""CLI fuzzing by class of defect (marsmarket.verify.cli_fuzz): every class ends in a clean exit, never a traceback."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest

from marsmarket.verify.cli_fuzz import CLASSES, cases, judge

DIR = Path(tempfile.mkdtemp(prefix="cli-fuzz-"))
SLOW = {"labels": 2, "options": 4, "tsplib": 6, "region": 4}


@pytest.mark.parametrize("name", sorted(CLASSES))
def test_each_class_of_defect_exits_cleanly(name: str) -> None:
    """Hostile inputs of each class exit 0/1/2 (2 when bad), one prefixed message, no traceback or hang."""
    for argv, must_fail in cases(name, SLOW.get(name, 12), seed=1, directory=DIR):
        assert judge(argv, must_fail) == "ok", argv


def _fake_cli(monkeypatch: pytest.MonkeyPatch, status: int = 0, out: str = "", err: str = "") -> None:
    """Replace the CLI by one that writes ``out``/``err`` and returns ``status`` whatever it is given."""
    import sys

    import marsmarket.cli

    def main(argv: list[str]) -> int:
        sys.stdout.write(out)
        sys.stderr.write(err)
        return status

    monkeypatch.setattr(marsmarket.cli, "main", main)


@pytest.mark.parametrize(
    ("status", "out", "err", "must_fail", "seen"),
    [
        (0, "plan ok\n", "", False, "ok"),
        (2, "", "marsmarket: error: s.toml: rovers: missing\n", True, "ok"),
        (1, "", "Traceback (most recent call last):\n", False, "traceback"),
        (2, "", "marsmarket: error: internal error, please report\n", True, "internal_error"),
        (3, "", "", False, "status"),
        (0, "", "", True, "status"),
        (1, "", "marsmarket: error: s.toml: x\n", True, "status"),
        (0, "", "warning: odd\n", False, "message"),
        (2, "", "marsmarket: s.toml: bad\n", True, "message"),
        (0, "name \x1b[2J\n", "", False, "control_chars"),
    ],
)
def test_the_judge_names_each_defect(monkeypatch: pytest.MonkeyPatch, status, out, err, must_fail, seen) -> None:  # type: ignore[no-untyped-def]
    """A CLI that shows one defect (traceback, internal error, wrong status, unprefixed line, control
    character) is judged to have exactly that one; a clean one is judged ok."""
    _fake_cli(monkeypatch, status, out, err)
    assert judge(["run"], must_fail) == seen


def test_the_judge_stops_a_hang_and_gives_back_the_callers_alarm_handler(monkeypatch: pytest.MonkeyPatch) -> None:
    """A CLI that never returns is judged a hang; after any verdict no alarm is pending and the caller's
    own SIGALRM handler is back."""
    import signal

    import marsmarket.cli

    def forever(argv: list[str]) -> int:
        while True:
            signal.pause()

    def mine(signum: int, frame: object) -> None:
        raise AssertionError("the caller's alarm handler ran")

    original = signal.signal(signal.SIGALRM, mine)  # the caller's own handler, which judge must give back
    try:
        monkeypatch.setattr(marsmarket.cli, "main", forever)
        assert judge(["run"], False, timeout=1) == "hang"
        assert signal.alarm(0) == 0 and signal.getsignal(signal.SIGALRM) is mine
        _fake_cli(monkeypatch)
        assert judge(["run"], False) == "ok"
        assert signal.alarm(0) == 0 and signal.getsignal(signal.SIGALRM) is mine
    finally:
        signal.signal(signal.SIGALRM, original)


#: Classes whose every case is hostile: a CLI that accepts everything fails each of their cases.
ALL_HOSTILE = ["nesting", "non_regular", "outputs", "size", "field"]


@pytest.mark.parametrize("name", [*ALL_HOSTILE, "numbers", "tsplib", "region"])
def test_a_cli_that_refuses_nothing_is_caught_by_each_hostile_class(monkeypatch: pytest.MonkeyPatch, name: str) -> None:
    """Planted defect: a CLI that exits 0 on any input. Every case of the all-hostile classes catches it,
    so does every scenario-file case of the numbers class, and some case of the others."""
    _fake_cli(monkeypatch)
    verdicts = [(argv, judge(argv, must_fail)) for argv, must_fail in cases(name, 12, seed=2, directory=DIR)]
    caught = [argv for argv, v in verdicts if v == "status"]
    if name in ALL_HOSTILE:
        assert len(caught) == len(verdicts)
    elif name == "numbers":
        scenario_files = [argv for argv, _ in verdicts if argv[0] == "run" and "--region" not in argv]
        assert scenario_files and all(argv in caught for argv in scenario_files)
    else:
        assert caught


def test_the_options_class_hands_its_hostile_value_to_the_option_once() -> None:
    """No options case gives an option twice: the small defaults added to keep runs fast never override
    the fuzzed value."""
    for argv, _ in cases("options", 60, seed=3, directory=DIR):
        options = [a for a in argv if a.startswith("--")]
        fuzzed = [o for o in options if options.count(o) > 1]
        assert not fuzzed, argv


def test_a_tsplib_case_must_fail_exactly_when_the_reader_refuses_its_file() -> None:
    """Each TSPLIB case says truly whether its file is bad: the reader refuses every must-fail file (a wrong
    type, dimension or coordinate, a repeated or missing node, binary) and reads every other one."""
    from marsmarket.errors import InputError
    from marsmarket.formats.tsplib import load_tsplib

    seen = set()
    for argv, must_fail in cases("tsplib", 30, seed=1, directory=DIR):  # each case rewrites f.tsp: check it now
        try:
            load_tsplib(argv[1])
            refused = False
        except InputError:
            refused = True
        assert refused == must_fail, argv
        seen.add(must_fail)
    assert seen == {True, False}


def test_the_tsplib_class_plants_a_city_numbered_twice() -> None:
    """Among the TSPLIB class's hostile files are ones numbering a city twice, refused as such by the reader."""
    from marsmarket.errors import InputError
    from marsmarket.formats.tsplib import load_tsplib

    twice = 0
    for argv, _ in cases("tsplib", 30, seed=1, directory=DIR):  # each case rewrites f.tsp: read it now
        try:
            load_tsplib(argv[1])
        except InputError as exc:
            twice += "appears twice" in str(exc)
    assert twice >= 3


def test_the_options_class_never_claims_a_valid_value_must_fail() -> None:
    """Some fuzzed option values are valid (no loss, duplication or delay: 0): their cases are not marked
    must-fail, and the CLI indeed accepts one (judged as a must-fail case it is a wrong status)."""
    faults = ("--loss", "--duplicate", "--delay")
    valid = [(argv, must_fail) for argv, must_fail in cases("options", 80, seed=3, directory=DIR)
             if argv[0] == "run" and argv[1] in faults and argv[2] in ("0", "-0")]  # fmt: skip
    assert valid and not any(must_fail for _, must_fail in valid)
    assert judge(valid[0][0], must_fail=True) == "status"


def test_a_numbers_case_must_fail_exactly_when_its_scenario_or_plan_is_refused() -> None:
    """Each huge-numbers case says truly whether its input is bad: the loader refuses the scenario, or the
    plan's claim, exactly when the case is must-fail (a finite 1e308 claim is only a wrong claim)."""
    from marsmarket.errors import InputError
    from marsmarket.io import load_scenario
    from marsmarket.verify import verify_files

    seen = set()
    for argv, must_fail in cases("numbers", 40, seed=4, directory=DIR):  # each case rewrites its files
        if "--region" in argv:
            continue  # a region is read by the run's execution, not by a loader
        try:
            if argv[0] == "verify":
                verify_files(argv[1], argv[3])
            else:
                load_scenario(argv[1])
            refused = False
        except InputError:
            refused = True
        assert refused == must_fail, argv
        seen.add((argv[0], must_fail))
    assert ("verify", True) in seen and ("run", True) in seen


def test_the_non_regular_class_offers_a_real_fifo() -> None:
    """A non-regular case's FIFO is a real named pipe (a reader that waits on it hangs), not a missing file."""
    import stat

    d = Path(tempfile.mkdtemp(prefix="cli-fuzz-fifo-"))
    argvs = [argv for argv, _ in cases("non_regular", 30, seed=1, directory=d)]
    assert any(str(d / "fifo") in argv for argv in argvs)
    assert stat.S_ISFIFO((d / "fifo").stat().st_mode)


def test_the_options_class_keeps_every_other_size_option_of_its_command_small() -> None:
    """Each options case gives its command every run-size option it takes (rocks, rovers, routing seconds,
    table1's workers and trials) at its small value, except the option it fuzzes."""
    from marsmarket.verify.cli_fuzz import _SMALL

    seen = set()
    for argv, _ in cases("options", 80, seed=3, directory=DIR):
        command, option = argv[0], argv[1]  # (verify takes no size option)
        given = {a for a in argv if a.startswith("--")}
        assert _SMALL[command] - {option} <= given, argv
        seen.add(command)
    assert "table1" in seen


def test_the_judge_gives_a_case_thirty_seconds_unless_told(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without a timeout a case is judged a hang after 30 s (the alarm judge arms), with one after that."""
    import signal

    armed: list[int] = []

    def alarm(seconds: int) -> int:
        armed.append(seconds)
        return 0

    monkeypatch.setattr(signal, "alarm", alarm)
    _fake_cli(monkeypatch)
    judge(["run"], False)
    judge(["run"], False, timeout=4)
    assert [s for s in armed if s] == [30, 4]


def test_the_size_class_oversizes_each_limit_as_an_option_of_every_command() -> None:
    """The size class gives every command's --rocks and --rovers one past its limit or far past (not only a
    file too big for run, solve and compare), each case must-fail."""
    found = {(argv[0], a) for argv, must in cases("size", 80, seed=2, directory=DIR) if must
             for a in argv if a in ("--rocks", "--rovers")}  # fmt: skip
    assert found == {(c, o) for c in ("run", "solve", "compare", "scenario") for o in ("--rocks", "--rovers")}


def test_a_region_case_the_region_reader_refuses_is_must_fail() -> None:
    """Each region file the reader refuses (a repeated key, a malformed polygon, an unknown key, a range out of
    bounds) is a must-fail case; the class also offers regions that are read and are not must-fail."""
    from marsmarket.errors import InputError
    from marsmarket.stack.region import load_region

    seen = set()
    for argv, must_fail in cases("region", 30, seed=1, directory=DIR):  # each case rewrites its file: read it now
        try:
            load_region(argv[argv.index("--region") + 1])
            refused = False
        except InputError:
            refused = True
        assert must_fail or not refused, argv
        seen.add((refused, must_fail))
    assert {(True, True), (False, False)} <= seen
