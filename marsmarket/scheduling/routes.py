"""Open-path route arithmetic for one rover: length, removal, local search.

A route is a list of task indices; the path starts at the rover's position and
ends at its last task.  Everything here works in metres; schedulers turn
metres into seconds (divide by the speed, add durations).  Cheapest insertion
lives in :mod:`marsmarket.insertion` (shared with the solvers).

Local search (2-opt and or-opt) is driven by *dirty edges*, the don't-look
bits of Bentley (1992) put on edges: a move can only improve a route that was
a local optimum if it removes (or, for or-opt, carries) an edge created since,
because a move's gain depends only on the edges it removes.  So after a
change only the new edges are examined, each against every partner at once
in numpy (O(k) moves per edge, instead of O(k^2) per pass and a restart
after every move), and every improving move applied marks its own new edges
dirty.  Started with every edge dirty it is an ordinary full local search.
Only strictly improving moves are taken, so the route never gets longer.
Distances are symmetric (a reversed segment keeps its length).  A gap's
moves come from a cached table on a path of at most 64 tasks and, on a
longer one (a pair contract's joined routes), by slices of the matrix along
the path (:class:`_Path`): the same moves in the same order, without a
table per gap to rebuild.

Under windows, a shift or a capacity the search is given a feasibility test
of a whole path: at each dirty edge the improving moves are tried best
first and the first feasible one is applied, so a feasible route stays
feasible (:mod:`marsmarket.scheduling.timed`).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Collection, Sequence
from functools import lru_cache
from typing import Any

import numpy as np

from marsmarket.scheduling.atlas import Distances, Matrix

__all__ = ["local_search", "path_length", "removal_deltas"]

_TOL = 1e-9  # metres: smallest gain a move must bring
_MAX_SEG = 3  # or-opt moves segments of 1..3 tasks


def path_length(start: Sequence[float], d: Sequence[Sequence[float]], route: Sequence[int]) -> float:
    """Length of the open path from the start (row ``start``) through ``route``.

    Examples
    --------
    >>> path_length([1.0, 5.0], [[0.0, 2.0], [2.0, 0.0]], [0, 1])
    3.0
    """
    if len(route) == 0:
        return 0.0
    total = start[route[0]]
    prev = route[0]
    for t in route[1:]:
        total += d[prev][t]
        prev = t
    return float(total)


def removal_deltas(start: np.ndarray, dist: Any, route: Sequence[int]) -> np.ndarray:
    """Metres saved by removing each task of ``route`` alone and splicing its neighbours (``start``: distances from
    the rover to every task; ``dist``: between tasks, indexed like a matrix): ``d(prev, t) + d(t, next) -
    d(prev, next)``, or ``d(prev, t)`` for the last task.

    Examples
    --------
    >>> from marsmarket.problem import Problem, Rover, Task
    >>> p = Problem((Rover("r", 0, 0),), (Task("a", 0, 3), Task("b", 0, 6)))
    >>> removal_deltas(p.start_dist[0], p.dist, [0, 1]).tolist()
    [0.0, 3.0]
    """
    r = np.asarray(route, dtype=np.intp)
    if not r.size:
        return np.zeros(0)
    into = np.concatenate(([start[r[0]]], dist[r[:-1], r[1:]]))  # prev -> route[i]
    skip = np.concatenate(([start[r[1]]] if r.size > 1 else [], dist[r[:-2], r[2:]]))  # prev -> route[i + 1]
    out = into.copy()
    out[:-1] = into[:-1] + into[1:] - skip
    return np.asarray(out, dtype=float)


# ---------------------------------------------------------------- local search
#
# Inside a search the k tasks get local ids 0..k-1 (their index in the task
# list), the rover's start is node k (S) and a virtual end is node k+1 (E).
# M[u, v] is the distance u -> v; M[S, v] the start distance; M[u, E] = 0, so
# the path S, p_1..p_k, E has the route's length.  q is that extended path;
# gap g is the edge (q[g], q[g+1]), g = 0..k.


def extended_matrix(
    start: Sequence[float] | np.ndarray, d: Sequence[Sequence[float]] | Matrix, tasks: Sequence[int]
) -> np.ndarray:
    """The (k+2) x (k+2) matrix of a search over ``tasks`` (start row k, end column k+1)."""
    t = np.asarray(tasks, dtype=np.intp)
    k = t.size
    m = np.zeros((k + 2, k + 2))
    if isinstance(d, (np.ndarray, Distances)):
        m[:k, :k] = d[np.ix_(t, t)]
    else:
        m[:k, :k] = [[d[a][b] for b in tasks] for a in tasks]
    m[k, :k] = np.asarray(start)[t] if isinstance(start, np.ndarray) else [start[a] for a in tasks]
    return m


#: A move: ``(0, i, j, 0, 0)`` reverses q[i..j] (2-opt); ``(1, i, L, h, reversed)`` moves the segment q[i..i+L-1]
#: into gap h (or-opt).
Move = tuple[int, int, int, int, int]


_SIGNS = np.array([1.0, 1.0, -1.0, -1.0, -1.0, 1.0])


def _table(n: int, *values: int | np.ndarray, dtype: type = np.intp) -> np.ndarray:
    out: np.ndarray = np.empty((len(values), n), dtype=dtype)
    for r, v in enumerate(values):
        out[r] = v
    return out


def _build_gap_moves(k: int, g: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions and descriptors of every move that removes or carries the edge at gap ``g``.

    A move's gain is ``SIGNS @ M[q[rows], q[cols]]`` over six terms: or-opt
    (segment q[i..i+L-1] into gap h, maybe reversed) adds back the three
    edges it removes and subtracts the three it creates; 2-opt (reverse
    q[i..j]) uses four terms and two zero ones (E -> E).  A descriptor is
    ``(0, i, j, 0, 0)`` or ``(1, i, L, h, reversed)``.  O(k) moves.
    """
    e = k + 1
    rows, cols, desc = [], [], []
    small = np.int16 if k + 2 <= np.iinfo(np.int16).max else np.intp  # descriptors are only read, once: keep them small
    # 2-opt removing gap g as its left gap (i = g+1) or as its right gap (j = g)
    j = np.arange(g + 2, k + 1)
    rows.append(_table(j.size, g, j, g, g + 1, e, e))
    cols.append(_table(j.size, g + 1, j + 1, j, j + 1, e, e))
    desc.append(_table(j.size, 0, g + 1, j, 0, 0, dtype=small))
    i = np.arange(1, g)
    rows.append(_table(i.size, i - 1, g, i - 1, i, e, e))
    cols.append(_table(i.size, i, g + 1, g, g + 1, e, e))
    desc.append(_table(i.size, 0, i, g, 0, 0, dtype=small))
    h_all = np.arange(k + 1)
    for length in range(1, min(_MAX_SEG, k - 1) + 1):
        # segments whose boundary or interior is gap g (at most length + 1 of them),
        # into every gap away from them ...
        lo, hi = max(1, g - length + 1), min(g + 1, k - length + 1)
        si = np.repeat(np.arange(lo, hi + 1), k + 1)
        hh = np.tile(h_all, max(0, hi - lo + 1))
        ok = (hh < si - 1) | (hh > si + length - 1)
        # ... and every other segment into gap g
        far = np.r_[1:lo, hi + 1 : k - length + 2] if lo <= hi else np.arange(1, k - length + 2)
        si = np.concatenate((si[ok], far))
        hh = np.concatenate((hh[ok], np.full(far.size, g)))
        s0, s1, b = si, si + length - 1, si + length
        for rev in (0, 1) if length > 1 else (0,):
            head, tail = (s1, s0) if rev else (s0, s1)
            rows.append(_table(si.size, si - 1, s1, si - 1, hh, tail, hh))
            cols.append(_table(si.size, s0, b, b, head, hh + 1, hh + 1))
            desc.append(_table(si.size, 1, si, length, hh, rev, dtype=small))
    return np.concatenate(rows, axis=1), np.concatenate(cols, axis=1), np.concatenate(desc, axis=1)


#: Paths of at most this many tasks read their moves from cached tables (a lookup, one gather and a product:
#: cheaper than :class:`_Path`'s slices on a short path); longer ones from :class:`_Path` (no table, nothing
#: cached: a table of a long path is large and its gaps rarely recur).
_TABLED = 64
_gap_moves = lru_cache(maxsize=2048)(_build_gap_moves)


#: A test of a whole extended path (the rover, the route, the end): whether its schedule is feasible.
Feasible = Callable[[np.ndarray], bool]


def _first(q: np.ndarray, gains: np.ndarray, move: Callable[[int], Move], feasible: Feasible | None) -> Move | None:
    """The best improving move of ``gains`` (``move``: column -> move) or, given ``feasible``, the best of those
    whose path it accepts; ``None`` if there is none."""
    if feasible is None:
        a = int(gains.argmax())
        return move(a) if gains[a] > _TOL else None
    better = np.flatnonzero(gains > _TOL)
    for a in better[np.argsort(-gains[better], kind="stable")].tolist():
        candidate = move(a)
        if feasible(_apply(q, candidate)[0]):
            return candidate
    return None


def _best(m: np.ndarray, q: np.ndarray, g: int, feasible: Feasible | None = None) -> Move | None:
    """The best improving (and, given ``feasible``, feasible) move at gap ``g`` of a short path (its cached
    table), or ``None``."""
    rows, cols, desc = _gap_moves(q.size - 2, g)
    if rows.shape[1] == 0:
        return None
    gains = _SIGNS @ m.ravel().take(q.take(rows) * m.shape[1] + q.take(cols))  # m[q[rows], q[cols]], 2x faster

    def move(a: int) -> Move:
        kind, i, j, h, rev = (int(x) for x in desc[:, a])
        return (kind, i, j, h, rev)

    return _first(q, gains, move, feasible)


class _Path:
    """An extended path ``q`` over ``m`` with what every gap's moves read: each edge's length and, per segment
    length L, what removing the segment starting at each position saves (``(d(p, s0) + d(s1, n)) - d(p, n)``).

    A move's gain is the length of the three edges it removes minus the three it creates (or-opt: segment
    q[i..i+L-1] into gap h, maybe reversed), or of two and two (2-opt: reverse q[i..j]), summed as
    ``((removed + removed) - created - created) + (kept - created)``.  Every term is read straight from ``m``
    by path position (slices and O(k) gathers; no per-gap tables, nothing cached), so a gap costs O(k) at any
    length.  The moves of a gap, in order: 2-opt with the gap as its left gap (j ascending) and as its right
    gap (i ascending), then per L = 1..3 and direction the segments touching the gap into every gap away from
    them (segment-major), then every other segment into the gap; the first best wins.
    """

    def __init__(self, m: np.ndarray, q: np.ndarray) -> None:
        self.m = m
        self.set(q)

    def set(self, q: np.ndarray) -> None:
        """Take ``q`` as the path."""
        m, k = self.m, q.size - 2
        self.q, self.k = q, k
        self.edge = m[q[:-1], q[1:]]  # edge[x] = m[q[x], q[x + 1]], x = 0..k
        # removing the segment q[i..i+L-1], i = 1..k-L+1, at _layout's offset of L plus i - 1
        lengths = range(1, min(_MAX_SEG, k - 1) + 1)
        self.rem = np.concatenate(
            [(self.edge[: k - n + 1] + self.edge[n:]) - m[q[: k - n + 1], q[n + 1 :]] for n in lengths]
        )

    def gains(self, g: int) -> tuple[np.ndarray, tuple[_Block, ...]]:
        """The gains of every move at gap ``g``, and the blocks they come in."""
        m, q, k, edge, rem = self.m, self.q, self.k, self.edge, self.rem
        lay = _layout(k, g)
        here = edge[g]
        row_g, col_h = m[q[g], q], m[q, q[g + 1]]  # m[q[g], q[x]] and m[q[x], q[g + 1]] by position x
        into = m[q[: k + 1, None], q[lay.heads][None, :]].T  # touching segment r into gap h: m[q[h], head]
        out = m[q[lay.tails][:, None], q[None, 1:]]  # ... and m[tail, q[h + 1]]
        touching = (rem[lay.rems][:, None] - into) + (edge[None, :] - out)
        every = (rem[lay.far_rems] - row_g[lay.far_heads]) + (here - col_h[lay.far_tails])  # others into g
        parts = [
            ((here + edge[g + 2 : k + 1]) - row_g[g + 2 : k + 1]) - m[q[g + 1], q[g + 3 : k + 2]],  # 2-opt, i = g+1
            ((edge[: max(0, g - 1)] + here) - m[q[: max(0, g - 1)], q[g]]) - col_h[1:g],  # 2-opt, j = g
        ]
        for r, cut, resume, f0, f1 in lay.slices:
            if r >= 0:
                parts += [touching[r, :cut], touching[r, resume:]]
            else:
                parts.append(every[f0:f1])
        return np.concatenate(parts), lay.blocks

    def best(self, g: int, feasible: Feasible | None = None) -> Move | None:
        """The best improving (and, given ``feasible``, feasible) move at gap ``g``, or ``None``."""
        gains, blocks = self.gains(g)
        if gains.size == 0:
            return None
        return _first(self.q, gains, lambda a: self.move(g, a, blocks), feasible)

    @staticmethod
    def move(g: int, a: int, blocks: tuple[_Block, ...]) -> Move:
        """The move at column ``a`` of gap ``g``'s gains."""
        for size, kind, i, length, h, rev, far in blocks:
            if a >= size:
                a -= size
            elif kind == 0:  # 2-opt: i fixed (j = h + a) or j fixed (i = i + a)
                return (0, g + 1, g + 2 + a, 0, 0) if i < 0 else (0, 1 + a, g, 0, 0)
            elif far is None:  # the touching segment at i into gap h + a
                return (1, i, length, h + a, rev)
            else:  # another segment into g
                return (1, int(far[a]), length, g, rev)
        raise IndexError(a)


#: A block of a gap's gains: (size, kind 0 = 2-opt / 1 = or-opt, segment start (2-opt: -1 with i = g+1, else
#: j = g), L, first gap, reversed, the segments' starts if they go into the gap).
_Block = tuple[int, int, int, int, int, int, "np.ndarray | None"]


class _Layout:
    """Which positions a gap's moves read (see :class:`_Path`), for paths of k tasks: per touching segment its
    head, tail and removal index, per other segment the same, how the gains are cut into the moves' order,
    and the blocks the moves come in."""

    def __init__(self, k: int, g: int) -> None:
        lengths = range(1, min(_MAX_SEG, k - 1) + 1)
        offsets = dict(zip(lengths, np.cumsum([0, *(k - n + 1 for n in lengths)]).tolist(), strict=False))
        heads: list[int] = []
        tails: list[int] = []
        rems: list[int] = []
        far_heads: list[np.ndarray] = []
        far_tails: list[np.ndarray] = []
        far_rems: list[np.ndarray] = []
        self.slices: list[tuple[int, int, int, int, int]] = []
        blocks: list[_Block] = [(max(0, k - g - 1), 0, -1, 0, 0, 0, None), (max(0, g - 1), 0, 1, 0, 0, 0, None)]
        done = 0
        for n in lengths:
            lo, hi = max(1, g - n + 1), min(g + 1, k - n + 1)
            near = list(range(lo, hi + 1))
            far = (
                np.concatenate((np.arange(1, lo), np.arange(hi + 1, k - n + 2)))
                if lo <= hi
                else np.arange(1, k - n + 2)
            )
            for rev in (0, 1) if n > 1 else (0,):
                for si in near:
                    self.slices.append((len(heads), si - 1, si + n, 0, 0))
                    heads.append(si + n - 1 if rev else si)
                    tails.append(si if rev else si + n - 1)
                    rems.append(offsets[n] + si - 1)
                    blocks += [(si - 1, 1, si, n, 0, rev, None), (k + 1 - si - n, 1, si, n, si + n, rev, None)]
                self.slices.append((-1, 0, 0, done, done + far.size))
                done += far.size
                far_heads.append(far + n - 1 if rev else far)
                far_tails.append(far if rev else far + n - 1)
                far_rems.append(offsets[n] + far - 1)
                blocks.append((far.size, 1, 0, n, g, rev, far))
        self.heads, self.tails, self.rems = (np.asarray(x, dtype=np.intp) for x in (heads, tails, rems))
        self.far_heads, self.far_tails, self.far_rems = (
            np.concatenate(x) if x else np.zeros(0, dtype=np.intp) for x in (far_heads, far_tails, far_rems)
        )
        self.blocks = tuple(blocks)


_layout = lru_cache(maxsize=512)(_Layout)


def _apply(q: np.ndarray, move: Move) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """Apply a move; return the new path and the edges it created."""
    kind, i, a, h, rev = move
    if kind == 0:
        j = a
        q = q.copy()
        q[i : j + 1] = q[i : j + 1][::-1]
        return q, [(int(q[i - 1]), int(q[i])), (int(q[j]), int(q[j + 1]))]
    length = a
    seg = q[i : i + length]
    if rev:
        seg = seg[::-1]
    new = [(int(q[i - 1]), int(q[i + length])), (int(q[h]), int(seg[0])), (int(seg[-1]), int(q[h + 1]))]
    rest = np.concatenate((q[:i], q[i + length :]))
    at = h + 1 if h < i else h + 1 - length
    return np.concatenate((rest[:at], seg, rest[at:])), new


def descend(
    m: np.ndarray, q: np.ndarray, dirty: list[tuple[int, int]] | None, feasible: Feasible | None = None
) -> np.ndarray:
    """Apply improving moves until no dirty edge has one; return the new extended path.

    ``dirty`` lists edges (node pairs, either order) whose moves must be
    examined -- the path must have been a local optimum apart from them;
    ``None`` means every edge (a full search).  A pair that is no longer an
    edge is skipped; each applied move's new edges join the list.  Given
    ``feasible``, only moves to paths it accepts are taken (a feasible path
    stays feasible).
    """
    if q.size < 4:
        return q
    if dirty is None:
        dirty = all_edges(q)[::-1]  # popped from the end: start at the rover
    pos = np.empty(int(q.max()) + 1, dtype=np.intp)  # node ids need not be 0..k+1 (a subset of a matrix)
    pos[q] = np.arange(q.size)
    path = _Path(m, q) if q.size - 2 > _TABLED else None
    while dirty:
        u, v = dirty.pop()
        pu, pv = pos[u], pos[v]
        if abs(pu - pv) != 1:
            continue
        g = int(min(pu, pv))
        move = path.best(g, feasible) if path is not None else _best(m, q, g, feasible)
        if move is None:
            continue
        q, created = _apply(q, move)
        if path is not None:
            path.set(q)
        pos[q] = np.arange(q.size)
        dirty.append((u, v))  # it may survive the move (carried in a segment): look again
        dirty.extend(created)
    return q


def all_edges(q: np.ndarray) -> list[tuple[int, int]]:
    """Every edge of an extended path (a full search)."""
    return list(itertools.pairwise(q.tolist()))


def edges_at(q: np.ndarray, nodes: Collection[int]) -> list[tuple[int, int]]:
    """The edges of the extended path incident to ``nodes`` (local ids)."""
    pos = np.empty(q.size, dtype=np.intp)
    pos[q] = np.arange(q.size)
    out = []
    for node in nodes:
        p = int(pos[node])
        out.append((int(q[p - 1]), int(node)))
        out.append((int(node), int(q[p + 1])))
    return out


def local_search(start: Sequence[float] | np.ndarray, d: Sequence[Sequence[float]] | Matrix, route: list[int]) -> None:
    """2-opt and or-opt (segments of 1-3 tasks, either direction), in place, to a local optimum.

    Examples
    --------
    >>> start, d = [1.0, 3.0, 2.0], [[0.0, 2.0, 1.0], [2.0, 0.0, 1.0], [1.0, 1.0, 0.0]]
    >>> route = [1, 0, 2]
    >>> local_search(start, d, route); route
    [0, 2, 1]
    """
    k = len(route)
    if k < 2:
        return
    m = extended_matrix(start, d, route)
    q = np.concatenate(([k], np.arange(k), [k + 1]))  # S, the route, E
    q = descend(m, q, None)
    route[:] = [route[i] for i in q[1:-1].tolist()]
