"""Tests of marsmarket.scheduling.routes."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from marsmarket.problem import Problem, Rover, Task
from marsmarket.scheduling import routes
from marsmarket.scheduling.routes import (
    _SIGNS,
    _apply,
    _build_gap_moves,
    _gap_moves,
    _Path,
    all_edges,
    descend,
    edges_at,
    extended_matrix,
    local_search,
    path_length,
    removal_deltas,
)


def _problem(seed: int, n: int) -> Problem:
    rng = np.random.default_rng(seed)
    xy = rng.random((n, 2)) * 100
    return Problem((Rover("r", 50, 50),), tuple(Task(f"t{i}", *map(float, xy[i])) for i in range(n)))


def _start(p: Problem) -> list[float]:
    return list(p.start_dist[0].tolist())


def _d(p: Problem) -> list[list[float]]:
    return list(p.dist.tolist())


@given(st.integers(0, 10_000), st.integers(1, 9))
def test_removal_delta_matches_recomputation(seed: int, k: int) -> None:
    """Removal savings equal the drop in path length."""
    p = _problem(seed, k)
    route = list(range(k))
    base = path_length(_start(p), _d(p), route)
    for i in range(k):
        rest = route[:i] + route[i + 1 :]
        assert np.isclose(removal_deltas(p.start_dist[0], p.dist, route)[i], base - path_length(_start(p), _d(p), rest))


@given(st.integers(0, 10_000), st.integers(0, 14))
def test_local_search_keeps_tasks_and_never_worsens(seed: int, k: int) -> None:
    """2-opt/or-opt return a permutation of the route that is no longer."""
    p = _problem(seed, k)
    route = list(np.random.default_rng(seed).permutation(k).tolist())
    before = path_length(_start(p), _d(p), route)
    improved = list(route)
    local_search(_start(p), _d(p), improved)
    assert sorted(improved) == sorted(route)
    assert path_length(_start(p), _d(p), improved) <= before + 1e-9


def test_local_search_finds_the_line_order() -> None:
    """Tasks on a line from the start are visited in order of distance."""
    p = Problem((Rover("r", 0, 0),), tuple(Task(f"t{i}", float(x), 0.0) for i, x in enumerate([5, 1, 4, 2, 3])))
    route = [0, 1, 2, 3, 4]
    local_search(_start(p), _d(p), route)
    assert route == [1, 3, 4, 2, 0]


def test_local_search_terminates_on_exact_ties() -> None:
    """On a regular grid (many zero-gain moves) local search stops: it only takes strict improvements."""
    pts = [(float(i), float(j)) for i in range(4) for j in range(4)]
    p = Problem((Rover("r", 0, 0),), tuple(Task(f"t{k}", x, y) for k, (x, y) in enumerate(pts)))
    route = list(range(16))
    local_search(_start(p), _d(p), route)
    assert sorted(route) == list(range(16))


def _is_local_optimum(start: list[float], d: list[list[float]], route: list[int]) -> bool:
    """No 2-opt or or-opt move (segments 1-3, both directions) shortens the route, by enumeration."""
    base = path_length(start, d, route)
    k = len(route)
    for i in range(k):
        for j in range(i + 1, k):
            if path_length(start, d, route[:i] + route[i : j + 1][::-1] + route[j + 1 :]) < base - 1e-9:
                return False
    for length in range(1, min(3, k - 1) + 1):
        for i in range(k - length + 1):
            seg, rest = route[i : i + length], route[:i] + route[i + length :]
            for at in range(len(rest) + 1):
                for s in (seg, seg[::-1]):
                    if path_length(start, d, rest[:at] + s + rest[at:]) < base - 1e-9:
                        return False
    return True


@given(st.integers(0, 10_000), st.integers(2, 12))
def test_local_search_reaches_a_local_optimum(seed: int, k: int) -> None:
    """After local_search no single 2-opt or or-opt move improves the route (checked by enumeration)."""
    p = _problem(seed, k)
    route = list(np.random.default_rng(seed).permutation(k).tolist())
    local_search(_start(p), _d(p), route)
    assert _is_local_optimum(_start(p), _d(p), route)


@given(st.integers(0, 10_000), st.integers(3, 14), st.booleans())
def test_search_around_a_change_reaches_a_full_local_optimum(seed: int, k: int, insert: bool) -> None:
    """From a local optimum changed by one insertion or removal, examining only the new edges is enough."""
    p = _problem(seed, k + 1)
    route = list(np.random.default_rng(seed).permutation(k).tolist())
    local_search(_start(p), _d(p), route)
    rng = np.random.default_rng(seed + 1)
    if insert:
        at = int(rng.integers(0, k + 1))
        route.insert(at, k)
        changed = [k]
    else:
        at = int(rng.integers(0, k))
        del route[at]
        changed = route[max(0, at - 1) : at + 1]
    n = len(route)
    m = extended_matrix(p.start_dist[0], p.dist, route)
    q = np.concatenate(([n], np.arange(n), [n + 1]))
    q = descend(m, q, edges_at(q, [route.index(t) for t in changed]))
    result = [route[i] for i in q[1:-1].tolist()]
    assert sorted(result) == sorted(route)
    assert path_length(_start(p), _d(p), result) <= path_length(_start(p), _d(p), route) + 1e-9
    assert _is_local_optimum(_start(p), _d(p), result)
    assert descend(m, q, all_edges(q)).tolist() == q.tolist()
    assert descend(m, q, None).tolist() == q.tolist()


def _moves_at_gap(q: list[int], g: int) -> Counter[tuple[str, tuple[int, ...]]]:
    """Plain enumeration: the paths made by every move that removes or carries gap g of the extended path q.

    Gap h is the edge (q[h], q[h+1]); positions 1..k hold the tasks.  2-opt reverses q[i..j] (1 <= i < j <= k)
    and removes gaps i-1 and j; or-opt moves q[s..s+L-1] (L = 1..min(3, k-1)), forwards or, when L > 1,
    reversed, into a gap h outside s-1..s+L-1: it removes gaps s-1, s+L-1 and h and carries s..s+L-2.
    """
    k = len(q) - 2
    out: Counter[tuple[str, tuple[int, ...]]] = Counter()
    for i in range(1, k + 1):
        for j in range(i + 1, k + 1):
            if g in (i - 1, j):
                out["2-opt", tuple(q[:i] + q[i : j + 1][::-1] + q[j + 1 :])] += 1
    for length in range(1, min(3, k - 1) + 1):
        for s in range(1, k - length + 2):
            seg = q[s : s + length]
            for h in range(k + 1):
                if s - 1 <= h <= s + length - 1 or not (s - 1 <= g <= s + length - 1 or g == h):
                    continue
                for part in (seg, seg[::-1]) if length > 1 else (seg,):
                    # q[h + 1] is the node the segment goes in front of (it is never in the segment)
                    rest = q[:s] + q[s + length :]
                    at = rest.index(q[h + 1])
                    out["or-opt", tuple(rest[:at] + part + rest[at:])] += 1
    return out


def test_gap_moves_are_every_move_at_the_gap_with_its_gain() -> None:
    """The move table of gap g lists every 2-opt and or-opt move that removes or carries that edge, each once
    (checked against a plain enumeration, for routes of 2-9 tasks and every gap), and each move's gain is the
    drop in path length it brings."""
    rng = np.random.default_rng(0)  # any geometry: the tables depend on k and g only
    for k in range(2, 10):
        q = _problem(k, k)
        m = extended_matrix(q.start_dist[0], q.dist, range(k))
        q = np.r_[k, rng.permutation(k), k + 1]
        before = float(m[q[:-1], q[1:]].sum())
        for g in range(k + 1):
            rows, cols, desc = _gap_moves(k, g)
            gains = _SIGNS @ m[q[rows], q[cols]]
            made: Counter[tuple[str, tuple[int, ...]]] = Counter()
            for a in range(desc.shape[1]):
                new, _ = _apply(q, desc[:, a])
                assert np.isclose(gains[a], before - m[new[:-1], new[1:]].sum())
                made["2-opt" if desc[0, a] == 0 else "or-opt", tuple(new.tolist())] += 1
            assert made == _moves_at_gap(q.tolist(), g)


def test_sliced_gap_moves_are_the_tables_moves_in_the_same_order() -> None:
    """A long path's moves (read by slices, :class:`_Path`) are the table's, column by column: the same move and
    the same gain (to rounding), for paths of 2-9 tasks at every gap and of 65-140 tasks at sampled gaps, with a
    zero-distance node and the asymmetric start and end of an extended matrix."""
    rng = np.random.default_rng(5)
    for k in [*range(2, 10), 65, 90, 140]:
        p = _problem(k, k)
        m = extended_matrix(p.start_dist[0], p.dist, range(k))
        if k % 3 == 0:
            m[1, :k] = m[:k, 1] = 0.0  # a free node, as a pair's Z
        q = np.r_[k, rng.permutation(k), k + 1]
        path = _Path(m, q)
        for g in range(k + 1) if k < 10 else rng.integers(0, k + 1, 12).tolist():
            rows, cols, desc = _build_gap_moves(k, g)
            gains, blocks = path.gains(g)
            assert np.allclose(gains, _SIGNS @ m[q[rows], q[cols]], rtol=0.0, atol=1e-9)
            assert [path.move(g, a, blocks) for a in range(gains.size)] == [tuple(c) for c in desc.T.tolist()]


@given(st.integers(0, 10_000), st.integers(65, 110))
def test_a_long_path_descends_as_its_tables_would(seed: int, k: int) -> None:
    """On a path longer than the tabled ones the descent (sliced moves) keeps every task, never lengthens the
    path and ends on the very path the table-driven descent reaches."""
    p = _problem(seed, k)
    m = extended_matrix(p.start_dist[0], p.dist, range(k))
    q = np.r_[k, np.random.default_rng(seed).permutation(k), k + 1]
    out = descend(m, q, None)
    assert sorted(out[1:-1].tolist()) == list(range(k))
    assert m[out[:-1], out[1:]].sum() <= m[q[:-1], q[1:]].sum() + 1e-9
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(routes, "_TABLED", 10**6)
        assert np.array_equal(descend(m, q, None), out)
