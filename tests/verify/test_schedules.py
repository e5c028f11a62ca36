"""The timing and load checks of a plan (marsmarket.verify.schedules): end points claimed, shift overruns."""

from __future__ import annotations

import pytest

from marsmarket.errors import InputError
from marsmarket.plan import Plan
from marsmarket.problem import Problem, Rover, Task
from marsmarket.verify.schedules import check_schedules

P = Problem(
    (Rover("r1", 0, 0, shift=(0, 30), end="return"), Rover("r2", 5, 0, shift=(0, 30))),
    (Task("a", 3, 4), Task("b", 6, 0)),
    name="ends",
)
GOOD = Plan({"r1": ["a"], "r2": ["b"]})


def test_a_malformed_claimed_end_is_refused_naming_the_rover_s_entry() -> None:
    """An ``ends`` entry that is no end point is bad input whose field names the rover it was given for."""
    with pytest.raises(InputError) as info:
        check_schedules(P, GOOD, {"ends": {"r2": "home"}})
    assert info.value.field == "ends.r2.end" and "home" in str(info.value)


def test_the_end_of_a_rover_the_scenario_lacks_is_a_wrong_end_naming_it() -> None:
    """An ``ends`` entry for an unknown rover is one wrong_end violation naming it; the known entries are checked."""
    found = check_schedules(P, GOOD, {"ends": {"zz": "open", "r1": "return", "r2": "return"}})
    assert [(v.kind, v.rover) for v in found] == [("wrong_end", "zz"), ("wrong_end", "r2")]
    assert "unknown rover 'zz'" in found[0].message


def test_a_shift_overrun_says_whether_the_rover_had_to_be_back_or_only_done() -> None:
    """A rover that must return overruns its shift by not being back at its end point; an open one by not being
    done."""
    short = Problem(
        (Rover("r1", 0, 0, shift=(0, 6), end="return"), Rover("r2", 0, 0, shift=(0, 4))),
        (Task("a", 3, 4), Task("b", 6, 0)),
    )
    found = {v.rover: v.message for v in check_schedules(short, GOOD) if v.kind == "shift"}
    assert set(found) == {"r1", "r2"}
    assert "is back at its end point at 10 s" in found["r1"] and "is done at 6 s" in found["r2"]
