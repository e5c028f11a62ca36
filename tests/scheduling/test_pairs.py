"""Tests of re-planning two routes together (marsmarket.scheduling.pairs) and the scheduler's order_cost / adopt."""

from __future__ import annotations

from itertools import permutations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from marsmarket.problem import Problem, Rover, Task
from marsmarket.scheduling import pairs
from marsmarket.scheduling.atlas import Atlas
from marsmarket.scheduling.pairs import neighbours, pair_split
from marsmarket.scheduling.scheduler import InsertionScheduler, SchedulerSpec, make_scheduler


def _field(points: list[tuple[float, float]], a: tuple[float, float], b: tuple[float, float]) -> Problem:
    return Problem((Rover("a", *a), Rover("b", *b)), tuple(Task(f"t{i}", x, y) for i, (x, y) in enumerate(points)))


def _length(p: Problem, k: int, route: list[int]) -> float:
    return p.route_distance(k, route)


def _brute(p: Problem) -> float:
    """The shortest split of every task between the two rovers (every order, every cut)."""
    n, best = p.n_tasks, float("inf")
    for order in permutations(range(n)):
        for cut in range(n + 1):
            best = min(best, _length(p, 0, list(order[:cut])) + _length(p, 1, list(order[cut:])))
    return best


coords = st.tuples(st.integers(0, 20), st.integers(0, 20)).map(lambda c: (float(c[0]), float(c[1])))


@given(st.lists(coords, min_size=1, max_size=12), coords, coords, st.integers(0, 12))
def test_a_split_keeps_every_task_once_and_is_never_longer(
    points: list[tuple[float, float]], a: tuple[float, float], b: tuple[float, float], cut: int
) -> None:
    """The two new routes hold exactly the old tasks, once each, and their total length never grows."""
    p = _field(points, a, b)
    old_a, old_b = list(range(min(cut, p.n_tasks))), list(range(min(cut, p.n_tasks), p.n_tasks))
    new_a, new_b = pair_split(p.start_dist[0], p.start_dist[1], p.dist, old_a, old_b)
    assert sorted(new_a + new_b) == list(range(p.n_tasks))
    old = _length(p, 0, old_a) + _length(p, 1, old_b)
    assert _length(p, 0, new_a) + _length(p, 1, new_b) <= old + 1e-9


@pytest.mark.parametrize("seed", range(6))
def test_on_small_fields_the_split_is_the_brute_force_optimum(seed: int) -> None:
    """On six tasks the search finds the shortest split of all (every order and cut tried by brute force)."""
    rng = np.random.default_rng(seed)
    pts = [(float(x), float(y)) for x, y in rng.uniform(0, 50, (6, 2))]
    p = _field(pts, (0.0, 0.0), (50.0, 50.0))
    new_a, new_b = pair_split(p.start_dist[0], p.start_dist[1], p.dist, list(range(6)), [])
    assert _length(p, 0, new_a) + _length(p, 1, new_b) == pytest.approx(_brute(p), abs=1e-9)


def test_an_idle_rover_takes_the_far_cluster() -> None:
    """A rover holding two far-apart clusters gives the one next to an idle rover to it."""
    near_a = [(1.0, 0.0), (2.0, 0.0), (3.0, 0.0)]
    near_b = [(100.0, 0.0), (101.0, 0.0), (102.0, 0.0)]
    p = _field(near_a + near_b, (0.0, 0.0), (103.0, 0.0))
    new_a, new_b = pair_split(p.start_dist[0], p.start_dist[1], p.dist, list(range(6)), [])
    assert sorted(new_a) == [0, 1, 2] and sorted(new_b) == [3, 4, 5]


def test_the_split_is_deterministic_and_the_same_routes_give_the_same_answer() -> None:
    """Seeded by the routes: computed twice (anywhere), the same split."""
    rng = np.random.default_rng(7)
    pts = [(float(x), float(y)) for x, y in rng.uniform(0, 100, (30, 2))]
    p = _field(pts, (10.0, 10.0), (90.0, 90.0))
    args = (p.start_dist[0], p.start_dist[1], p.dist, list(range(17)), list(range(17, 30)))
    assert pair_split(*args) == pair_split(*args)


def test_nothing_to_split_returns_the_routes_unchanged() -> None:
    """No task, or a split that is already optimal, comes back as it was."""
    p = _field([(1.0, 0.0), (9.0, 0.0)], (0.0, 0.0), (10.0, 0.0))
    assert pair_split(p.start_dist[0], p.start_dist[1], p.dist, [], []) == ([], [])
    assert pair_split(p.start_dist[0], p.start_dist[1], p.dist, [0], [1]) == ([0], [1])


def test_order_cost_prices_any_order_and_adopt_never_ends_dearer() -> None:
    """order_cost is the route cost from the rover; adopt takes the order (re-optimised, never dearer)."""
    p = Problem((Rover("r", 0, 0, speed=2.0),), tuple(Task(str(i), float(x), 0.0, duration=1.0) for i, x in
                enumerate([3, 1, 2])))  # fmt: skip
    for spec in (SchedulerSpec("insertion"), SchedulerSpec()):
        s = make_scheduler(spec, Atlas.of(p, 0), np.random.default_rng(0))
        assert s.order_cost([0, 1, 2]) == pytest.approx(p.route_cost(0, [0, 1, 2]))
        assert s.order_cost([]) == 0.0
        s.adopt([0, 1, 2])
        assert sorted(s.route) == [0, 1, 2] and s.cost() <= p.route_cost(0, [0, 1, 2]) + 1e-12
        assert s.add_costs(np.array([0]))[0] == np.inf  # held now


def test_order_cost_of_a_task_the_rover_cannot_do_is_infinite_and_adopt_refuses_it() -> None:
    """A route with a task beyond the rover's instruments costs inf and cannot be adopted."""
    p = Problem((Rover("r", 0, 0, instruments=("camera",)),), (Task("a", 1, 0, instrument="drill"),))
    s = InsertionScheduler(Atlas.of(p, 0))
    assert s.order_cost([0]) == np.inf
    with pytest.raises(ValueError, match="cannot take"):
        s.adopt([0])


def test_a_lone_task_goes_to_the_rover_it_is_nearer() -> None:
    """One task held by the far rover moves to the near one (the descent tries both sides of the free node)."""
    p = _field([(9.0, 0.0)], (0.0, 0.0), (10.0, 0.0))
    assert pair_split(p.start_dist[0], p.start_dist[1], p.dist, [0], []) == ([], [0])


def test_routes_far_apart_are_not_neighbours_and_near_ones_are() -> None:
    """Two routes whose nodes stay farther apart than every edge of both are not neighbours; bring one task of
    the other within reach (or an idle rover next to the route) and they are."""
    left = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]
    right = [(100.0, 0.0), (101.0, 0.0), (102.0, 0.0)]
    p = _field(left + right, (-1.0, 0.0), (103.0, 0.0))
    assert not neighbours(p.start_dist[0], p.start_dist[1], p.dist, [0, 1, 2], [5, 4, 3])
    near = _field([*left, (3.0, 0.0), (101.0, 0.0), (102.0, 0.0)], (-1.0, 0.0), (103.0, 0.0))
    assert neighbours(near.start_dist[0], near.start_dist[1], near.dist, [0, 1, 2], [5, 4, 3])
    assert neighbours(p.start_dist[0], p.start_dist[1], p.dist, [0, 1, 2, 3, 4, 5], [])  # idle at the far end
    idle_far = _field(left, (-1.0, 0.0), (500.0, 0.0))
    assert not neighbours(idle_far.start_dist[0], idle_far.start_dist[1], idle_far.dist, [0, 1, 2], [])
    assert not neighbours(p.start_dist[0], p.start_dist[1], p.dist, [], [])


def test_a_split_kicks_at_most_its_work_budget(monkeypatch: pytest.MonkeyPatch) -> None:
    """However long the routes and however patient the search, a split runs at most WORK // n kicks (within
    KICKS) after its first descent: one descent each."""
    rng = np.random.default_rng(3)
    real, calls = pairs.descend, list[int]()

    def counting(m: np.ndarray, q: np.ndarray, dirty: list[tuple[int, int]] | None) -> np.ndarray:
        calls.append(1)
        return real(m, q, dirty)

    monkeypatch.setattr(pairs, "descend", counting)
    for n, patience in ((30, 10_000), (120, 10_000), (12, 3)):
        pts = [(float(x), float(y)) for x, y in rng.uniform(0, 100, (n, 2))]
        p = _field(pts, (0.0, 0.0), (100.0, 100.0))
        calls.clear()
        pair_split(p.start_dist[0], p.start_dist[1], p.dist, list(range(n // 2)), list(range(n // 2, n)), patience)
        cap = min(max(pairs.WORK // n, pairs.KICKS[0]), pairs.KICKS[1], patience if patience < 10_000 else n**3)
        assert 1 <= len(calls) <= 1 + cap


def test_the_first_descent_finds_a_handover_where_the_routes_meet() -> None:
    """Two long routes that meet at one end: a task of one sitting between two of the other's moves across
    (found from the boundary's edges, with no kick)."""
    a_pts = [(float(x), 0.0) for x in range(1, 40)]
    b_pts = [(float(x), 5.0) for x in range(60, 100)] + [(40.5, 5.0)]
    p = _field(a_pts + b_pts, (0.0, 0.0), (100.0, 5.0))
    na = len(a_pts)
    route_b = [*range(na + len(b_pts) - 2, na - 1, -1), na + len(b_pts) - 1]  # B at 100 goes left, then 40.5
    new_a, new_b = pair_split(p.start_dist[0], p.start_dist[1], p.dist, list(range(na)), route_b, patience=0)
    assert na + len(b_pts) - 1 in new_a  # the lone far task of B joins A's end
    old = _length(p, 0, list(range(na))) + _length(p, 1, route_b)
    assert _length(p, 0, new_a) + _length(p, 1, new_b) < old - 1.0
