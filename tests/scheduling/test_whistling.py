"""Tests of marsmarket.scheduling.whistling (VBSS, dominance tournament)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from marsmarket.errors import InputError
from marsmarket.scheduling.routes import path_length
from marsmarket.scheduling.whistling import (
    WhistlingParams,
    dominance_tournament,
    greedy_route,
    vbss_route,
    whistling,
)


def test_tournament_draws_like_a_roulette_wheel() -> None:
    """The one-pass tournament picks each index with probability F_i / sum(F)."""
    forces = [1.0, 2.0, 3.0, 4.0]
    rng = np.random.default_rng(0)
    n = 40_000
    counts = np.zeros(4)
    for _ in range(n):
        counts[dominance_tournament(forces, rng.random(3).tolist())] += 1
    expected = np.array(forces) / sum(forces) * n
    # chi-square with 3 degrees of freedom: 16.3 is the 0.1% critical value
    assert float(((counts - expected) ** 2 / expected).sum()) < 16.3


def test_zero_force_never_wins() -> None:
    """A choice with zero force is never drawn."""
    rng = np.random.default_rng(1)
    for _ in range(500):
        assert dominance_tournament([0.0, 1.0, 0.0], rng.random(2).tolist()) == 1


def _instance(n: int, seed: int) -> tuple[list[float], list[list[float]]]:
    rng = np.random.default_rng(seed)
    xy = rng.random((n, 2)) * 100
    start = np.hypot(*(xy - 50).T).tolist()
    d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1]).tolist()
    return start, d


def test_high_bias_is_greedy() -> None:
    """With a huge bias exponent VBSS reproduces the greedy route."""
    start, d = _instance(9, 3)
    tasks = list(range(9))
    assert vbss_route(start, d, tasks, 60.0, np.random.default_rng(0)) == greedy_route(start, d, tasks)


def test_whistling_never_worse_than_greedy_and_is_seeded() -> None:
    """WHISTLING's route is no longer than the greedy seed; the same rng seed gives the same route."""
    start, d = _instance(10, 4)
    tasks = list(range(10))
    params = WhistlingParams(iterations=32, polish=False)
    a = whistling(start, d, tasks, params, np.random.default_rng(5))
    b = whistling(start, d, tasks, params, np.random.default_rng(5))
    assert a == b and sorted(a) == tasks
    assert path_length(start, d, a) <= path_length(start, d, greedy_route(start, d, tasks)) + 1e-9


def test_whistling_with_polish_is_near_optimal_on_small_instances() -> None:
    """On 7 tasks WHISTLING (200 samples + polish) finds the brute-force optimum."""
    for seed in range(5):
        start, d = _instance(7, seed)
        best = min(path_length(start, d, list(p)) for p in itertools.permutations(range(7)))
        got = whistling(start, d, list(range(7)), WhistlingParams(iterations=200), np.random.default_rng(seed))
        assert path_length(start, d, got) <= best + 1e-9


def test_params_are_validated() -> None:
    """Bad WHISTLING parameters raise InputError naming the field."""
    with pytest.raises(InputError, match="bias_exponent"):
        WhistlingParams(bias_exponent=-1.0)
    with pytest.raises(InputError, match="iterations"):
        WhistlingParams(iterations=1.5)  # type: ignore[arg-type]
