"""The rover's scheduler under windows, shifts, end points and capacities (feasible prices and routes)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from marsmarket.feasible import RoverTimes, timed_feasible, timed_insertions, timed_removals
from marsmarket.problem import Problem, Rover, Task
from marsmarket.scenarios import constrain, mars
from marsmarket.scheduling import Atlas, InsertionScheduler, WhistlingParams, WhistlingScheduler
from marsmarket.scheduling.timed import timed_whistling
from marsmarket.timing import route_violations
from marsmarket.verify.strategies import constrained_problems


def _field(seed: int = 0) -> Problem:
    return constrain(mars(seed, rocks=12, rovers=1), seed, windows=60.0, shift=300.0, returns=True, capacity=8)


def test_an_unconstrained_atlas_stays_untimed_and_a_window_makes_it_timed() -> None:
    """Only a constrained rover or task switches the scheduler to the timed arithmetic."""
    a = Atlas(Rover("r", 0, 0), [Task("a", 1, 0)])
    assert not a.constrained
    a.learn([Task("b", 2, 0, window=(0, 9))])
    assert a.constrained and a.windows.tolist() == [[0.0, np.inf], [0.0, 9.0]]


def test_a_task_that_fits_nowhere_is_priced_inf_and_one_that_fits_at_its_feasible_place() -> None:
    """A window missed from every position prices inf (no bid); a fitting one at its feasible insertion."""
    p = Problem((Rover("r", 0, 0),), (Task("a", 3, 4, window=(0, 4)), Task("b", 1, 0, window=(0, 1))))
    s = InsertionScheduler(Atlas.of(p, 0))
    assert s.add_costs(np.array([0, 1])).tolist() == [np.inf, 1.0]
    s.add(1)
    with pytest.raises(ValueError, match="cannot fit"):
        s.add(0)


def test_scheduler_cost_counts_the_leg_home_as_problem_route_cost() -> None:
    """The scheduler's cost is the problem's route cost (the leg to the end point included)."""
    p = _field()
    s = WhistlingScheduler(Atlas.of(p, 0), WhistlingParams(iterations=8), np.random.default_rng(0))
    for t in range(p.n_tasks):
        if s.add_costs(np.array([t]))[0] < np.inf:
            s.add(t)
    assert s.cost() == pytest.approx(p.route_cost(0, list(s.route)), rel=1e-12)
    assert route_violations(p, 0, list(s.route)) == []


@given(constrained_problems(max_tasks=7, max_rovers=1), st.integers(0, 2**16))
@settings(max_examples=40)
def test_prices_are_exact_and_every_route_the_scheduler_keeps_is_feasible(problem: Problem, seed: int) -> None:
    """Adding every task that prices finite (in order) keeps the route feasible, each price is the real
    min-sum increase of the insertion, and removal savings are the real decreases."""
    s = WhistlingScheduler(Atlas.of(problem, 0), WhistlingParams(iterations=4), np.random.default_rng(seed))
    for t in range(problem.n_tasks):
        price = float(s.add_costs(np.array([t]))[0])
        if price == np.inf:
            continue
        before = problem.route_cost(0, list(s.route))
        s.add(t)
        route = list(s.route)
        assert route_violations(problem, 0, route) == []
        assert problem.route_cost(0, route) <= before + price + 1e-9 * max(1.0, before + price)
    route = list(s.route)
    saving = s.removal_savings(route)
    for i, t in enumerate(route):
        rest = [x for x in route if x != t]
        assert saving[i] == pytest.approx(problem.route_cost(0, route) - problem.route_cost(0, rest), abs=1e-9)
        assert route_violations(problem, 0, rest) == []  # a removal always fits


@given(constrained_problems(max_tasks=7, max_rovers=1), st.integers(0, 2**16))
@settings(max_examples=40)
def test_timed_whistling_returns_a_feasible_route_never_costlier_than_its_incumbent(
    problem: Problem, seed: int
) -> None:
    """From any feasible incumbent (built by feasible insertion), WHISTLING's result is feasible and no longer."""
    rt = RoverTimes.of(problem, 0)
    route: list[int] = []
    for t in range(problem.n_tasks):
        bid, pos, _ = timed_insertions(rt, route, [t])
        if bid[0] < np.inf:
            route.insert(int(pos[0]), t)
    assert timed_feasible(rt, route)
    out = timed_whistling(rt, route, WhistlingParams(iterations=8), np.random.default_rng(seed), route)
    assert sorted(out) == sorted(route) and timed_feasible(rt, out)
    assert problem.route_cost(0, out) <= problem.route_cost(0, route) + 1e-9


def test_removal_savings_of_a_returning_rover_include_the_way_home() -> None:
    """Removing the last task of a returning rover saves its leg there and back, less the new way home."""
    p = Problem((Rover("r", 0, 0, end="return"),), (Task("a", 0, 3), Task("b", 0, 6)))
    assert timed_removals(RoverTimes.of(p, 0), [0, 1]).tolist() == [0.0, 6.0]
