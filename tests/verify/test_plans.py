"""Tests of marsmarket.verify.check_plan: every violation kind on a planted plan; valid plans pass."""

from __future__ import annotations

from collections import Counter

import pytest
from hypothesis import given
from hypothesis import strategies as st

from marsmarket.errors import InputError
from marsmarket.market import MarketConfig, run_market
from marsmarket.plan import Plan
from marsmarket.problem import Problem, Rover, Task
from marsmarket.scenarios import mars
from marsmarket.verify import PLAN_KINDS, check_plan
from marsmarket.verify.plans import route_costs
from marsmarket.verify.strategies import plans, problems, valid_plans

P = Problem(
    (Rover("r1", 0, 0, instruments=frozenset({"cam"})), Rover("r2", 10, 0)),
    (Task("a", 3, 4, duration=1.0, instrument="cam"), Task("b", 10, 5), Task("c", 10, 10, instrument="drill")),
)
GOOD = Plan({"r1": ["a"], "r2": ["b", "c"]})

#: A round cap, so that a broken market cannot hang the suite.
BOUNDED = MarketConfig(max_rounds=300)


def _kinds(plan: Plan, extra: dict[str, object] | None = None, problem: Problem = P) -> list[str]:
    return [v.kind for v in check_plan(problem, plan, extra)]


def test_valid_plan_has_no_violation() -> None:
    """A complete, capable plan with an honest claimed cost has no violation."""
    cost = GOOD.evaluate(P)
    assert check_plan(P, GOOD, {"claimed_cost": cost.total}) == []
    assert check_plan(P, GOOD, {"claimed_cost": dict(cost.routes)}) == []


@pytest.mark.parametrize(
    ("plan", "kind", "task", "rover"),
    [
        (Plan({"r1": ["a"], "r2": ["b"]}), "missing_task", "c", None),
        (Plan({"r1": ["a"], "r2": ["b", "c", "b"]}), "duplicate_task", "b", "r2"),
        (Plan({"r1": ["a", "zz"], "r2": ["b", "c"]}), "unknown_task", "zz", "r1"),
        (Plan({"r1": ["a"], "r2": ["b", "c"], "r9": []}), "unknown_rover", None, "r9"),
        (Plan({"r1": ["a", "c"], "r2": ["b"]}), "instrument", "c", "r1"),
    ],
)
def test_each_plan_violation_kind_is_caught(plan: Plan, kind: str, task: str | None, rover: str | None) -> None:
    """Each planted defect is reported once with its kind, task and rover."""
    found = check_plan(P, plan)
    assert [(v.kind, v.task, v.rover) for v in found] == [(kind, task, rover)]
    assert "\n" not in found[0].message and found[0].message


def test_claimed_cost_total_and_per_route() -> None:
    """A claimed total or per-route cost off by more than 1e-6 relative is reported; within it is not."""
    total = GOOD.cost(P)
    assert _kinds(GOOD, {"claimed_cost": total * (1 + 1e-8)}) == []
    assert _kinds(GOOD, {"claimed_cost": total * (1 + 1e-5)}) == ["claimed_cost"]
    found = check_plan(P, GOOD, {"claimed_cost": {"r1": 1.0, "r2": GOOD.evaluate(P).routes["r2"]}})
    assert [(v.kind, v.rover) for v in found] == [("claimed_cost", "r1")]
    assert _kinds(GOOD, {"claimed_cost": {"r7": 0.0}}) == ["claimed_cost"]


@pytest.mark.parametrize("bad", ["12", True, None, [1.0], float("nan"), {"r1": "x"}])
def test_malformed_claimed_cost_is_input_error(bad: object) -> None:
    """A claimed_cost that is not a finite number (or an object of them) is bad input naming the field."""
    with pytest.raises(InputError, match="claimed_cost"):
        check_plan(P, GOOD, {"claimed_cost": bad})


def test_unassignable_task_is_reported_as_such() -> None:
    """A task no rover can do is an 'unassignable' violation, not a crash or a 'missing' task."""
    p = Problem((Rover("r", 0, 0, instruments=frozenset()),), (Task("x", 1, 1, instrument="laser"), Task("y", 2, 2)))
    assert [(v.kind, v.task) for v in check_plan(p, Plan({"r": ["y"]}))] == [("unassignable", "x")]
    assert _kinds(Plan({"r": ["y", "x"]}), problem=p) == ["instrument"]


def test_market_and_exact_solver_plans_pass() -> None:
    """Plans from the market (every mode) and from the exact solver are valid."""
    from marsmarket import solvers

    p = mars(3, rocks=12, rovers=3)
    for mode in ("nrta", "otrand", "otfirst", "otnorm", "otafter"):
        assert check_plan(p, run_market(p, mode, 2, seed=3, config=BOUNDED).plan) == []
    res = solvers.solve_exact(p)
    assert res.plan is not None and check_plan(p, res.plan) == []


@given(st.data())
def test_random_valid_plans_pass(data: st.DataObject) -> None:
    """Every plan that puts each assignable task once on a capable rover is valid."""
    p = data.draw(problems(allow_unassignable=True))
    found = check_plan(p, data.draw(valid_plans(p)))
    assert {v.kind for v in found} <= {"unassignable"}
    assert sorted(v.task for v in found) == sorted(p.unassignable)


@given(st.data())
def test_check_plan_agrees_with_a_direct_definition(data: st.DataObject) -> None:
    """A plan has no violation iff each task appears once, on a known rover able to do it."""
    p = data.draw(problems())
    plan = data.draw(plans(p))
    found = check_plan(p, plan)
    assert {v.kind for v in found} <= set(PLAN_KINDS)
    counts = Counter(plan.assigned())
    ok = (
        set(plan.routes) <= set(p.rover_index)
        and counts == Counter(t.id for t in p.tasks)
        and all(p.capable[p.rover_index[r], p.task_index[t]] for r, seq in plan.routes.items() for t in seq)
    )
    assert (found == []) == ok


def test_route_costs_leave_out_a_route_naming_any_unknown_task() -> None:
    """A route with one unknown task among known ones has no cost (it is not costed over its known tasks)."""
    known = GOOD.routes["r1"]
    assert known and route_costs(P, Plan({"r1": [*known, "zz"]})) == {}
    assert route_costs(P, Plan({"r1": list(known)})) == {"r1": P.route_cost(0, [P.task_index[t] for t in known])}


def test_a_vrplib_cost_claim_is_checked_against_the_recomputed_travel_without_service() -> None:
    """A plan's VRPLIB Cost must be its total travel (service time not counted): the travel itself passes, the
    cost with service is a claimed_cost violation, and a plan with an unknown route is not compared."""
    p = Problem((Rover("r1", 0, 0, speed=2.0),), (Task("a", 3, 4, duration=1.0),))
    plan = Plan({"r1": ["a"]})
    assert check_plan(p, plan, {"vrplib_cost": 2.5}) == []
    found = check_plan(p, plan, {"vrplib_cost": 3.5})
    assert [v.kind for v in found] == ["claimed_cost"] and "recomputed travel 2.5 s" in found[0].message
    unknown = check_plan(p, Plan({"r1": ["a"], "zz": []}), {"vrplib_cost": 3.5})
    assert "claimed_cost" not in {v.kind for v in unknown}
