"""Tests of marsmarket.scheduling.routes."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from marsmarket.problem import Problem, Rover, Task
from marsmarket.scheduling.routes import (
    Geometry,
    cheapest_insertion,
    insertion_deltas,
    local_search,
    path_length,
    removal_delta,
)


def _problem(seed: int, n: int) -> Problem:
    rng = np.random.default_rng(seed)
    xy = rng.random((n, 2)) * 100
    return Problem((Rover("r", 50, 50),), tuple(Task(f"t{i}", *map(float, xy[i])) for i in range(n)))


@given(st.integers(0, 10_000), st.integers(1, 9))
def test_insertion_deltas_match_brute_force(seed: int, k: int) -> None:
    """Vectorised insertion deltas equal trying every position by hand."""
    p = _problem(seed, k + 4)
    g = Geometry(p)
    route = list(range(k))
    cand = np.arange(k, k + 4)
    delta, pos = insertion_deltas(g, 0, route, cand)
    base = path_length(g.start[0], g.d, route)
    for i, t in enumerate(cand.tolist()):
        options = [path_length(g.start[0], g.d, [*route[:j], t, *route[j:]]) - base for j in range(k + 1)]
        assert np.isclose(delta[i], min(options))
        assert np.isclose(options[int(pos[i])], min(options))
        scalar, spos = cheapest_insertion(g, 0, route, t)
        assert np.isclose(scalar, min(options)) and np.isclose(options[spos], min(options))


@given(st.integers(0, 10_000), st.integers(1, 9))
def test_removal_delta_matches_recomputation(seed: int, k: int) -> None:
    """Removal savings equal the drop in path length."""
    p = _problem(seed, k)
    g = Geometry(p)
    route = list(range(k))
    base = path_length(g.start[0], g.d, route)
    for i in range(k):
        rest = route[:i] + route[i + 1 :]
        assert np.isclose(removal_delta(g, 0, route, i), base - path_length(g.start[0], g.d, rest))


@given(st.integers(0, 10_000), st.integers(0, 14))
def test_local_search_keeps_tasks_and_never_worsens(seed: int, k: int) -> None:
    """2-opt/or-opt return a permutation of the route that is no longer."""
    p = _problem(seed, k)
    g = Geometry(p)
    route = list(np.random.default_rng(seed).permutation(k).tolist())
    before = path_length(g.start[0], g.d, route)
    improved = list(route)
    local_search(g.start[0], g.d, improved)
    assert sorted(improved) == sorted(route)
    assert path_length(g.start[0], g.d, improved) <= before + 1e-9


def test_local_search_finds_the_line_order() -> None:
    """Tasks on a line from the start are visited in order of distance."""
    p = Problem((Rover("r", 0, 0),), tuple(Task(f"t{i}", float(x), 0.0) for i, x in enumerate([5, 1, 4, 2, 3])))
    g = Geometry(p)
    route = [0, 1, 2, 3, 4]
    local_search(g.start[0], g.d, route)
    assert route == [1, 3, 4, 2, 0]


def test_local_search_terminates_on_exact_ties() -> None:
    """On a regular grid (many zero-gain moves) local search stops: it only takes strict improvements."""
    pts = [(float(i), float(j)) for i in range(4) for j in range(4)]
    p = Problem((Rover("r", 0, 0),), tuple(Task(f"t{k}", x, y) for k, (x, y) in enumerate(pts)))
    g = Geometry(p)
    route = list(range(16))
    local_search(g.start[0], g.d, route)
    assert sorted(route) == list(range(16))
