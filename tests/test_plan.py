"""Tests of marsmarket.plan."""

from __future__ import annotations

import pytest

from marsmarket.errors import PlanError
from marsmarket.plan import Plan
from marsmarket.problem import Problem, Rover, Task


def _p() -> Problem:
    return Problem((Rover("r1", 0, 0), Rover("r2", 10, 0)), (Task("a", 3, 4, 2.0), Task("b", 10, 1), Task("c", 0, 1)))


def test_cost_is_recomputed_from_the_problem() -> None:
    """Plan costs come from the Problem: total, travel, makespan, per route."""
    c = Plan({"r1": ["c", "a"], "r2": ["b"]}).evaluate(_p())
    assert c.routes["r1"] == pytest.approx(1 + (9 + 9) ** 0.5 + 2.0)
    assert c.routes["r2"] == pytest.approx(1.0)
    assert c.total == pytest.approx(c.routes["r1"] + c.routes["r2"])
    assert c.travel == pytest.approx(c.total - 2.0)
    assert c.makespan == pytest.approx(c.routes["r1"])


def test_missing_rover_has_empty_route() -> None:
    """A rover the plan does not name has an empty route costing 0."""
    assert Plan({"r1": ["a"]}).evaluate(_p()).routes["r2"] == 0.0


def test_unknown_ids_raise_plan_error() -> None:
    """Unknown rover or task ids raise PlanError naming the field."""
    with pytest.raises(PlanError, match="unknown rover"):
        Plan({"zz": []}).cost(_p())
    with pytest.raises(PlanError) as info:
        Plan({"r1": ["a", "nope"]}).cost(_p())
    assert info.value.field == "routes.r1[1]"


def test_index_round_trip() -> None:
    """from_indices and to_indices are inverse."""
    p = _p()
    plan = Plan.from_indices(p, [[2, 0], [1]])
    assert plan.to_indices(p) == [[2, 0], [1]]
    assert plan.to_json() == {"routes": {"r1": ["c", "a"], "r2": ["b"]}}


def test_routes_are_immutable() -> None:
    """A plan's routes mapping cannot be changed after construction."""
    plan = Plan({"r1": ["a"]})
    with pytest.raises(TypeError):
        plan.routes["r1"] = ()  # type: ignore[index]


def test_makespan_under_windows_is_the_latest_end_time_waiting_and_return_counted() -> None:
    """With windows and a return, a plan's makespan is the latest end time (waiting and the drive home count),
    not the largest route cost; without constraints the two agree."""
    from marsmarket.timing import route_schedule

    rovers = (Rover("r", 0, 0, end="return"), Rover("s", 10, 0))
    tasks = (Task("a", 3, 4, duration=1.0, window=(50.0, 60.0)), Task("b", 10, 1))
    p = Problem(rovers, tasks)
    plan = Plan({"r": ["a"], "s": ["b"]})
    ends = [route_schedule(p, 0, [0]).end_time, route_schedule(p, 1, [1]).end_time]
    assert plan.makespan(p) == max(ends) == 56.0  # waits until 50, serves 1 s, drives 5 s home
    assert max(plan.evaluate(p).routes.values()) < plan.makespan(p)
    free = Problem((Rover("r", 0, 0), Rover("s", 10, 0)), (Task("a", 3, 4, duration=1.0), Task("b", 10, 1)))
    assert plan.makespan(free) == max(plan.evaluate(free).routes.values()) == 6.0
