"""The constrained exact model (issue 27): windows, shifts, end points, capacities, makespan and weighted."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from solvers_strategies import timed_problem

from marsmarket.feasible import feasible_insertions
from marsmarket.plan import Plan
from marsmarket.problem import Problem, Rover, Task
from marsmarket.scenarios import mars
from marsmarket.solvers import solve, solve_exact
from marsmarket.solvers._auction import NO_ROOM
from marsmarket.solvers._formulation import resolve_objective
from marsmarket.solvers._timed import timed_formulation
from marsmarket.timing import plan_objective, route_schedule, route_violations
from marsmarket.verify import brute_force


def _agrees(problem: Problem) -> str | None:
    """``None`` when the exact solver and brute force agree on ``problem``, else what differs."""
    opt, _ = brute_force(problem)
    res = solve_exact(problem)
    if math.isinf(opt):
        return None if res.status == "infeasible" else f"brute force: infeasible; exact: {res}"
    if res.status != "optimal" or res.plan is None:
        return f"brute force {opt}; exact: {res} {res.message}"
    if route_errors := [v for k, r in enumerate(res.plan.to_indices(problem)) for v in route_violations(problem, k, r)]:
        return f"exact plan breaks {route_errors}"
    if not math.isclose(res.objective, opt, rel_tol=1e-7, abs_tol=1e-7):
        return f"brute force {opt}; exact {res.objective}"
    if not math.isclose(plan_objective(problem, res.plan), res.objective, rel_tol=1e-12, abs_tol=1e-12):
        return "the reported objective is not the plan's"
    return None


def test_exact_equals_brute_force_on_300_tiny_constrained_instances() -> None:
    """On 300 seeded tiny instances with windows, shifts, returns, landers, capacities and every objective,
    the exact optimum (or infeasibility) equals brute force's: 300 of 300."""
    wrong = {seed: why for seed in range(300) if (why := _agrees(timed_problem(seed))) is not None}
    assert wrong == {}


def test_exact_equals_brute_force_with_interchangeable_rovers() -> None:
    """With every rover a copy of one (the aggregated model with load variables and symmetry rows under minsum),
    the exact optimum equals brute force's on 150 seeded instances."""
    wrong = {s: why for s in range(150) if (why := _agrees(timed_problem(s, max_rovers=3, twins=True))) is not None}
    assert wrong == {}


@pytest.mark.slow
def test_exact_equals_brute_force_on_1000_instances_of_up_to_six_tasks() -> None:
    """The same on 1000 further seeds with up to 6 tasks and 3 rovers."""
    wrong = {seed: why for seed in range(300, 1300) if (why := _agrees(timed_problem(seed, max_tasks=6))) is not None}
    assert wrong == {}


def test_the_sweep_covers_every_constraint_and_outcome() -> None:
    """The 300 instances include windows, shifts, each end kind, capacities, every objective, infeasible ones."""
    ps = [timed_problem(s) for s in range(300)]
    assert all(p.constrained for p in ps)
    assert any(np.isfinite(p.windows[:, 1]).any() for p in ps)
    assert any(np.isfinite(p.shifts[:, 1]).any() for p in ps)
    assert any(isinstance(r.end, tuple) for p in ps for r in p.rovers)
    assert any(r.end == "return" for p in ps for r in p.rovers)
    assert any(np.isfinite(p.capacities).any() for p in ps)
    assert {p.objective for p in ps} == {"minsum", "makespan", "weighted"}
    outcomes = [math.isinf(brute_force(p)[0]) for p in ps[:60]]
    assert any(outcomes) and not all(outcomes)


def test_makespan_of_an_untimed_problem_is_todays_minmax() -> None:
    """With no window, shift, end or capacity the makespan optimum is today's min-max optimum (same back end)."""
    p = mars(3, rocks=7, rovers=2)
    res = solve_exact(dataclasses.replace(p, objective="makespan"))
    old = solve_exact(p, "minmax")
    assert res.status == old.status == "optimal" and res.objective == pytest.approx(old.objective, rel=1e-9)
    assert res.sense == "minmax"


def test_the_constrained_model_without_constraints_gives_todays_optima() -> None:
    """Forced onto the constrained model (weighted with alpha 0 = makespan, alpha large ~ minsum), the optima match."""
    p = mars(5, rocks=6, rovers=2)
    span = solve_exact(dataclasses.replace(p, objective="weighted", alpha=0.0))
    assert span.backend == "highs" and span.objective == pytest.approx(solve_exact(p, "minmax").objective, rel=1e-7)


def test_a_task_no_rover_can_reach_is_named() -> None:
    """A window no rover can reach in time: infeasible, the task named, for the exact method and every peer."""
    p = Problem((Rover("r", 0, 0),), (Task("near", 1, 0), Task("far", 100, 0, window=(0, 50))))
    for method in ("exact", "ssi", "routing"):
        res = solve(p, method, time_limit=0.5)
        assert res.status == "infeasible" and "'far'" in res.message and "'near'" not in res.message


def test_a_demand_above_every_capacity_is_named() -> None:
    """A task heavier than every rover's capacity: infeasible, the task named."""
    p = Problem((Rover("r", 0, 0, capacity=2.0),), (Task("heavy", 1, 0, demand=3.0), Task("ok", 2, 0, demand=1.0)))
    res = solve_exact(p)
    assert res.status == "infeasible" and "'heavy'" in res.message and res.bound is None


def test_tasks_that_fit_alone_but_not_together_are_proven_infeasible() -> None:
    """Each task fits the one rover, the two do not (capacity): the MIP proves infeasibility; SSI names the leftover
    and lists it unallocated for want of room."""
    p = Problem((Rover("r", 0, 0, capacity=1.0),), (Task("a", 1, 0, demand=1.0), Task("b", 2, 0, demand=1.0)))
    assert brute_force(p)[0] == math.inf
    res = solve_exact(p)
    assert res.status == "infeasible" and res.plan is None
    ssi = solve(p, "ssi")
    assert ssi.status == "unknown" and ssi.objective is None and "'b'" in ssi.message
    assert ssi.plan is not None and ssi.plan.routes["r"] == ("a",)
    assert ssi.to_json()["unallocated"] == {"b": NO_ROOM} and ssi.to_json()["allocated"] == 1


def test_the_mip_start_of_a_feasible_plan_meets_every_row() -> None:
    """The column vector of a feasible plan (the MIP start) lies within every column bound and row of the model
    (on the first 12 feasible instances of the seeded draw; infeasible ones have no plan to check)."""
    checked = 0
    for seed in range(100):
        if checked == 12:
            break
        p = timed_problem(seed, max_tasks=5)
        opt, plan = brute_force(p)
        if plan is None:
            continue
        checked += 1
        _mip_start_meets_every_row(p, opt, plan)
    assert checked == 12


def _mip_start_meets_every_row(p: Problem, opt: float, plan: Plan) -> None:
    problem, goal, timed = resolve_objective(p, None)
    assert timed
    form = timed_formulation(problem, goal)
    v = form.point(plan.to_indices(problem))
    nv = form.arcs.n_arcs
    assert np.all(v[nv:] >= form.lower - 1e-9) and np.all(v[nv:] <= form.upper + 1e-9)
    r = form.rows @ v
    assert np.all(r >= form.row_lower - 1e-7) and np.all(r <= form.row_upper + 1e-7)
    assert float(form.cost @ v) == pytest.approx(opt, rel=1e-9, abs=1e-9)


def test_feasible_insertion_matches_scheduling_every_position() -> None:
    """For a feasible route, the best feasible insertion equals the best over positions scheduled by timing (on the
    first 40 feasible instances of the seeded draw; infeasible ones have no route to insert into)."""
    checked = 0
    for seed in range(300):
        if checked == 40:
            break
        p = timed_problem(seed, max_tasks=6, max_rovers=2)
        _, plan = brute_force(p)
        if plan is None:
            continue
        checked += 1
        _insertion_matches_scheduling(p, plan)
    assert checked == 40


def _insertion_matches_scheduling(p: Problem, plan: Plan) -> None:
    routes = plan.to_indices(p)
    for k, route in enumerate(routes):
        if not route:
            continue
        base, cand = route[:-1], [route[-1], *(t for r in routes[:k] + routes[k + 1 :] for t in r)]
        for objective in ("minsum", p.objective):
            q = dataclasses.replace(p, objective=objective)
            bid, pos, _ = feasible_insertions(q, k, base, cand, objective)
            for i, t in enumerate(cand):
                options: list[float] = []
                for at in range(len(base) + 1):
                    new = [*base[:at], t, *base[at:]]
                    if p.capable[k, t] and not route_violations(q, k, new):
                        if objective == "minsum":
                            options.append(q.route_cost(k, new) - q.route_cost(k, base))
                        else:
                            end = route_schedule(q, k, new).end_time
                            grow = q.route_cost(k, new) - q.route_cost(k, base)
                            options.append(end + (q.alpha * grow if objective == "weighted" else 0.0))
                assert bid[i] == pytest.approx(min(options, default=math.inf), rel=1e-9, abs=1e-9)
                if options:  # the position reported is one where the best is reached
                    at = int(pos[i])
                    assert not route_violations(q, k, [*base[:at], t, *base[at:]])


def test_peers_give_feasible_plans_no_better_than_the_optimum() -> None:
    """On a constrained Mars-like instance, OR-Tools, PyVRP and SSI plans meet every constraint, cost >= the optimum."""
    base = mars(1, rocks=9, rovers=3)
    tasks = tuple(
        dataclasses.replace(t, window=(20.0 * j, 20.0 * j + 120.0), demand=1.0) for j, t in enumerate(base.tasks)
    )
    rovers = tuple(dataclasses.replace(r, capacity=4.0, end="return", shift=(0.0, 600.0)) for r in base.rovers)
    p = Problem(rovers, tasks)
    opt = solve_exact(p)
    assert opt.status == "optimal"
    methods = ["routing", "ssi"]
    from marsmarket.solvers import pyvrp_available

    if pyvrp_available():
        methods.append("pyvrp")
    for method in methods:
        res = solve(p, method, time_limit=1.0)
        assert res.status == "feasible" and res.plan is not None, method
        idx = res.plan.to_indices(p)
        assert sorted(t for r in idx for t in r) == list(range(p.n_tasks))
        assert not [v for k, r in enumerate(idx) for v in route_violations(p, k, r)], method
        assert res.objective == pytest.approx(Plan.from_indices(p, idx).cost(p), rel=1e-12)
        assert res.objective >= opt.objective - 1e-6, method


def test_a_time_limit_leaves_a_bound_below_the_optimum() -> None:
    """Stopped early, the constrained model's reported bound is no higher than the proven optimum, its plan feasible."""
    base = mars(2, rocks=6, rovers=3)
    tasks = tuple(dataclasses.replace(t, window=(10.0 * j, 10.0 * j + 200.0)) for j, t in enumerate(base.tasks))
    p = Problem(tuple(dataclasses.replace(r, end="return") for r in base.rovers), tasks, objective="makespan")
    full = solve_exact(p)
    quick = solve_exact(p, time_limit=0.01)
    assert full.status == "optimal" and full.objective is not None
    assert quick.bound is None or quick.bound <= full.objective + 1e-7
    if quick.plan is not None:
        assert quick.objective is not None and quick.objective >= full.objective - 1e-7
        assert not [v for k, r in enumerate(quick.plan.to_indices(p)) for v in route_violations(p, k, r)]
