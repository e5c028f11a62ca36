"""TeSSI and TeSSIduo (marsmarket.solvers.tessi): makespan bids over a consistent schedule, unallocated tasks named."""

from __future__ import annotations

import dataclasses
import math

import networkx as nx
import numpy as np
import pytest
from hypothesis import given
from solvers_strategies import timed_problem, timed_problems

from marsmarket.feasible import feasible_insertions
from marsmarket.problem import Problem, Rover, Task
from marsmarket.scenarios import mars
from marsmarket.solvers import solve, solve_ssi, solve_tessi
from marsmarket.solvers._auction import NO_ROOM
from marsmarket.solvers.tessi import tessi_bids, tessi_routes
from marsmarket.timing import TIME_RTOL, exceeds, route_schedule, route_violations, unreachable_tasks
from marsmarket.verify import check_plan
from marsmarket.verify.plans import plan_value


def _day(seed: int = 0, rocks: int = 12, rovers: int = 3, shift_end: float = 1200.0) -> Problem:
    """A Mars field with staggered windows, a shift, a return to the start and sample tubes."""
    base = mars(seed, rocks=rocks, rovers=rovers)
    tasks = tuple(
        dataclasses.replace(t, window=(40.0 * j, 40.0 * j + 200.0), demand=1.0) for j, t in enumerate(base.tasks)
    )
    fleet = tuple(dataclasses.replace(r, capacity=5.0, end="return", shift=(0.0, shift_end)) for r in base.rovers)
    return Problem(fleet, tasks)


def test_a_task_only_one_rover_can_reach_in_its_window_goes_to_it() -> None:
    """A task the cheaper bidder cannot start by its close (its shift starts too late) goes to the rover that can."""
    rovers = (Rover("late", 0, 0, shift=(50.0, 1000.0)), Rover("early", 25, 0))
    p = Problem(rovers, (Task("a", 10, 0, window=(0.0, 20.0)),))
    # without the window "late" bids less (10 s more makespan against 15 s)
    free = Problem(rovers, (Task("a", 10, 0),))
    assert dict(solve_tessi(free).plan.routes) == {"late": ("a",), "early": ()}
    for rule in ("tessi", "tessiduo"):
        res = solve_tessi(p, rule=rule)
        assert res.status == "feasible" and dict(res.plan.routes) == {"late": (), "early": ("a",)}


def test_an_impossible_window_stays_unallocated_and_named() -> None:
    """A task no rover can reach before its window closes is left, status infeasible, reason from timing."""
    p = Problem((Rover("r", 0, 0),), (Task("near", 5, 0), Task("far", 100, 0, window=(0.0, 50.0))))
    res = solve_tessi(p)
    assert res.status == "infeasible" and res.objective is None
    assert dict(res.plan.routes) == {"r": ("near",)}
    assert dict(res.unallocated) == {"far": unreachable_tasks(p)["far"]}
    assert "'far'" in res.message and "'near'" not in res.message


def test_tasks_that_fit_alone_but_not_together_leave_one_with_no_room() -> None:
    """Two tasks each reachable alone, not both (capacity 1): one is left, status unknown, reason no room."""
    p = Problem((Rover("r", 0, 0, capacity=1.0),), (Task("a", 3, 0, demand=1.0), Task("b", 1, 0, demand=1.0)))
    res = solve_tessi(p)
    assert res.status == "unknown" and dict(res.plan.routes) == {"r": ("b",)}
    assert res.unallocated == (("a", NO_ROOM),)
    assert res.to_json()["allocated"] == 1 and res.to_json()["unallocated"] == {"a": NO_ROOM}


def test_the_smallest_makespan_increase_is_awarded_first() -> None:
    """With room for one task, TeSSI awards the one that ends the rover's day soonest, not the nearest one (SSI)."""
    tasks = (Task("near", 5, 0, window=(100.0, 200.0), demand=1.0), Task("far", 20, 0, demand=1.0))
    p = Problem((Rover("r", 0, 0, capacity=1.0),), tasks)
    tessi = solve_tessi(p)
    assert dict(tessi.plan.routes) == {"r": ("far",)} and tessi.unallocated == (("near", NO_ROOM),)
    ssi = solve_ssi(p)  # min-sum bids: 5 against 20
    assert dict(ssi.plan.routes) == {"r": ("near",)}


def test_waiting_costs_a_makespan_bid_nothing() -> None:
    """A detour taken while the rover waits for a window does not raise its makespan: TeSSI bids 0 on it there,
    TeSSIduo alpha times the detour there, SSI the shorter leg after the window's task (20.6 s against 31.2 s)."""
    p = Problem((Rover("r", 0, 0),), (Task("a", 10, 0, window=(100.0, 200.0)), Task("b", 5, 20)), alpha=0.5)
    extra = math.dist((0, 0), (5, 20)) + math.dist((5, 20), (10, 0)) - 10.0
    tessi, at = tessi_bids(p, 0, [0], np.array([1]))
    assert tessi.tolist() == [0.0] and at.tolist() == [0]
    assert tessi_bids(p, 0, [0], np.array([1]), "tessiduo")[0][0] == pytest.approx(0.5 * extra)
    assert tessi_bids(p, 0, [0], np.array([1]), "tessiduo")[1].tolist() == [0]
    ssi_bid, ssi_at, _ = feasible_insertions(p, 0, [0], [1], "minsum")
    assert ssi_bid[0] == pytest.approx(math.dist((10, 0), (5, 20))) and ssi_at.tolist() == [1] and ssi_bid[0] < extra


@pytest.mark.parametrize("rule", ["tessi", "tessiduo"])
def test_the_same_problem_gives_the_same_plan(rule: str) -> None:
    """Determinism: two runs on one problem (and on an equal copy) give the same plan and objective, bit for bit."""
    p = _day(3, rocks=20, rovers=4)
    a, b = solve_tessi(p, rule=rule), solve_tessi(dataclasses.replace(p), rule=rule)
    assert a.plan == b.plan and a.objective == b.objective and a.unallocated == b.unallocated


@pytest.mark.parametrize("rule", ["tessi", "tessiduo"])
@pytest.mark.parametrize("objective", ["minsum", "makespan", "weighted"])
def test_the_plan_verifies(rule: str, objective: str) -> None:
    """On a constrained Mars day every task is allocated and verify finds the plan valid at the reported cost."""
    p = _day(1)
    res = solve(p, rule, objective)
    assert res.status == "feasible" and res.sense == objective and res.to_json()["unallocated"] == {}
    scored = dataclasses.replace(p, objective=objective)
    assert check_plan(scored, res.plan, {"claimed_cost": res.objective}) == []


def test_verify_names_exactly_the_unallocated_tasks() -> None:
    """On a day too short for every rock, verify's only complaints about TeSSI's plan are the tasks it left."""
    p = _day(2, shift_end=300.0)
    res = solve_tessi(p)
    left = {tid for tid, _ in res.unallocated}
    assert res.plan is not None and 0 < len(left) < p.n_tasks
    kinds = {(v.kind, v.task) for v in check_plan(p, res.plan)}
    assert {task for _, task in kinds} == left and {kind for kind, _ in kinds} <= {"missing_task", "infeasible"}


def test_tessi_through_solve_skips_the_infeasibility_refusal() -> None:
    """`solve` refuses every other method on a task no rover can reach; TeSSI allocates the rest and names it."""
    p = Problem((Rover("r", 0, 0),), (Task("ok", 1, 0), Task("far", 99, 0, window=(0.0, 5.0))))
    assert solve(p, "ssi").status == "infeasible" and solve(p, "ssi").plan is None
    res = solve(p, "tessi")
    assert res.status == "infeasible" and dict(res.plan.routes) == {"r": ("ok",)} and res.method == "tessi"


def test_an_untimed_problem_is_allocated_whole() -> None:
    """Without constraints every task is allocated, and `makespan` is scored as today's min-max."""
    p = mars(0, rocks=15, rovers=3)
    res = solve(p, "tessi", "makespan")
    assert res.status == "feasible" and res.sense == "minmax"
    assert sorted(t for seq in res.plan.to_indices(p) for t in seq) == list(range(15))
    assert res.objective == max(p.route_cost(k, seq) for k, seq in enumerate(res.plan.to_indices(p)))


def _stn_earliest_end(p: Problem, k: int, route: list[int]) -> float | None:
    """The rover's earliest end from the route's simple temporal network solved by Floyd-Warshall; None if the
    network is inconsistent (Nunes and Gini's check; windows and shift end widened as marsmarket.timing does)."""
    g = nx.DiGraph()
    v = float(p.speeds[k])

    def widen(x: float) -> float:
        return x + TIME_RTOL * max(1.0, abs(x))

    def at_most(u: str, w: str, bound: float) -> None:  # w - u <= bound: edge u -> w, the tightest kept
        g.add_edge(u, w, weight=min(bound, g.edges[u, w]["weight"] if g.has_edge(u, w) else math.inf))

    def at_least(later: str, earlier: str, gap: float) -> None:  # later - earlier >= gap
        at_most(later, earlier, -gap)

    g.add_node("z")
    prev, leg = "z", float(p.shifts[k, 0])
    for i, j in enumerate(route):
        leg += float(p.start_dist[k, j] if i == 0 else p.dist[route[i - 1], j]) / v
        s, f = f"s{i}", f"f{i}"
        at_least(s, prev, leg)
        at_least(s, "z", float(p.windows[j, 0]))
        if math.isfinite(p.windows[j, 1]):
            at_most("z", s, widen(float(p.windows[j, 1])))
        at_most(s, f, float(p.durations[j]))
        at_least(f, s, float(p.durations[j]))
        prev, leg = f, 0.0
    at_least("e", prev, float(p.end_dist[k, route[-1]]) / v if route and p.returns[k] else 0.0)
    if not route:
        at_least("e", "z", float(p.shifts[k, 0]))
    if math.isfinite(p.shifts[k, 1]):
        at_most("z", "e", widen(float(p.shifts[k, 1])))
    d = nx.floyd_warshall(g)
    if any(d[u][u] < 0 for u in g):
        return None
    return -float(d["e"]["z"])


def test_the_schedule_checks_agree_with_a_floyd_warshall_stn() -> None:
    """For random routes of random constrained problems, the STN is consistent exactly when timing finds no window or
    shift missed, and its earliest end is the schedule's end time (why the solver needs no Floyd-Warshall)."""
    rng = np.random.default_rng(28)
    consistent = inconsistent = 0
    for seed in range(200):
        p = timed_problem(seed, max_tasks=6, max_rovers=2)
        k = int(rng.integers(p.n_rovers))
        route = [int(t) for t in rng.permutation(p.n_tasks)[: int(rng.integers(0, p.n_tasks + 1))]]
        sched = route_schedule(p, k, route)
        on_time = not any(exceeds(float(s), float(p.windows[j, 1])) for s, j in zip(sched.start, route, strict=True))
        on_time &= not exceeds(sched.end_time, float(p.shifts[k, 1]))
        end = _stn_earliest_end(p, k, route)
        assert (end is not None) == on_time, (seed, route)
        if end is not None:
            assert end == pytest.approx(sched.end_time, rel=1e-12, abs=1e-9)
            consistent += 1
        else:
            inconsistent += 1
    assert consistent > 50 and inconsistent > 20


def test_bids_are_the_best_consistent_insertion_over_every_position() -> None:
    """Each bid is the smallest makespan (TeSSI) or weighted (TeSSIduo) increase over the positions the STN accepts,
    found by trying every position through the Floyd-Warshall STN and the capacity."""
    checked = 0
    for seed in range(120):
        p = timed_problem(seed, max_tasks=6, max_rovers=2)
        routes, left = tessi_routes(p)
        for k, route in enumerate(routes):
            if not route:
                continue
            base, cand = route[:-1], [route[-1], *(t for r in routes if r is not route for t in r), *left]
            for rule in ("tessi", "tessiduo"):
                bid, pos = tessi_bids(p, k, base, np.array(cand, dtype=np.intp), rule)
                before = route_schedule(p, k, base).end_time
                for i, t in enumerate(cand):
                    options = []
                    for at in range(len(base) + 1):
                        new = [*base[:at], t, *base[at:]]
                        end = _stn_earliest_end(p, k, new)
                        load = float(p.demands[new].sum())
                        if end is None or not p.capable[k, t] or exceeds(load, float(p.capacities[k])):
                            continue
                        grow = p.route_cost(k, new) - p.route_cost(k, base)
                        options.append(end - before + (p.alpha * grow if rule == "tessiduo" else 0.0))
                    assert bid[i] == pytest.approx(min(options, default=math.inf), rel=1e-9, abs=1e-9)
                    if options:
                        assert not route_violations(p, k, [*base[: int(pos[i])], t, *base[int(pos[i]) :]])
                    checked += 1
    assert checked > 200


@given(timed_problems())
def test_every_route_tessi_returns_is_feasible(p: Problem) -> None:
    """Every route of TeSSI and TeSSIduo meets its windows, shift and capacity (marsmarket.timing); every task is
    allocated once or reported, and a task left fits no final route."""
    for rule in ("tessi", "tessiduo"):
        res = solve_tessi(p, rule=rule)
        assert res.plan is not None
        routes = res.plan.to_indices(p)
        for k, route in enumerate(routes):
            assert route_violations(p, k, route) == []
            assert all(p.capable[k, t] for t in route)
        served = [t for r in routes for t in r]
        left = [p.task_index[tid] for tid, _ in res.unallocated]
        assert len(served) == len(set(served)) and sorted(served + left) == list(range(p.n_tasks))
        for k, route in enumerate(routes):
            if left:
                assert np.isinf(feasible_insertions(p, k, route, left, "minsum")[0]).all()
        assert (res.status == "feasible") == (not left)
        if not left:
            assert res.objective == pytest.approx(plan_value(p, res.plan), rel=1e-12, abs=1e-12)
            assert check_plan(p, res.plan) == []
