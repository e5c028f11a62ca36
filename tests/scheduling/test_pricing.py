"""Tests of marsmarket.scheduling.pricing: WHISTLING's local search and whole search as pricing steps."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from marsmarket.scenarios import mars
from marsmarket.scheduling.pricing import polish_around, search
from marsmarket.scheduling.routes import local_search, path_length
from marsmarket.scheduling.whistling import WhistlingParams


def _case(seed: int, k: int) -> tuple[np.ndarray, np.ndarray, list[int]]:
    p = mars(seed, rocks=14, rovers=1)
    route = np.random.default_rng(seed).permutation(14)[:k].tolist()
    return p.start_dist[0], p.dist, route


@given(st.integers(0, 500), st.integers(0, 14), st.integers(0, 13))
def test_polishing_around_a_change_never_lengthens_and_keeps_the_tasks(seed: int, k: int, at: int) -> None:
    """The local search around the changed tasks returns the same tasks on a path no longer than before."""
    start, dist, route = _case(seed, k)
    changed = route[at : at + 1]
    new = polish_around(start, dist, route, changed)
    assert sorted(new) == sorted(route)
    assert path_length(start, dist, new) <= path_length(start, dist, route) + 1e-9


@given(st.integers(0, 500), st.integers(0, 14))
def test_around_every_task_it_ends_at_a_local_optimum(seed: int, k: int) -> None:
    """Polished around every task, the route is a 2-opt / or-opt local optimum (the full search changes nothing)."""
    start, dist, route = _case(seed, k)
    new = polish_around(start, dist, route, route)
    again = list(new)
    local_search(start, dist, again)
    assert again == new or k < 3


@given(st.integers(0, 500), st.integers(0, 14))
def test_the_whole_search_never_lengthens_and_is_seeded(seed: int, k: int) -> None:
    """The whole search is no longer than where it started, and the same seed gives the same route."""
    start, dist, route = _case(seed, k)
    params = WhistlingParams(iterations=4)
    new = search(start, dist, route, params, (seed, 1))
    assert sorted(new) == sorted(route)
    assert path_length(start, dist, new) <= path_length(start, dist, route) + 1e-9
    assert search(start, dist, route, params, (seed, 1)) == new
