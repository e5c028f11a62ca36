"""Re-planning two rovers' routes together: one open path with a free edge, improved by iterated local search.

A pair contract (:mod:`marsmarket.market.pairs`) lets two rovers re-split
the union of their tasks.  With equal speeds the best split is a travelling
salesman path: rover A's open path read forwards, a free edge, then rover
B's open path read backwards, from A's position to B's::

    A -> a_1 .. a_i -> Z -> b_j .. b_1 -> B

where Z is a dummy node at distance 0 from every node (either rover may end
up with no task: Z next to A or to B).  The length of that path is the sum
of the two routes' lengths, so every 2-opt or or-opt move on it is a move of
the pair: within a route, between the routes (a segment carried across Z),
or a tail exchange (a reversal through Z).  The path is brought to a local
optimum by the same don't-look-bit descent the schedulers use
(:func:`~marsmarket.scheduling.routes.descend`), then improved by
iterated local search (Lourenco, Martin and Stuetzle 2003): a double-bridge
kick and a descent from the new edges only, kept if shorter (on a short path,
which has few double bridges, a random restart and a full descent instead).

Bounded: at most :data:`KICKS` kicks per split (and :data:`PATIENCE` in a
row that find nothing shorter), whatever the routes' lengths.

Deterministic: the kicks come from a generator seeded by the routes
themselves, so the same two routes give the same split, wherever computed.
So a split is a pure function of its inputs (the pair's distance matrix and
the seed), and the last :data:`MEMO` are remembered, keyed by a digest of
both: a market asks the same pair the same question again and again (every
call of an unchanged route to an unchanged bidder), and the answer comes
back without a search.

:func:`neighbours` is the test a bidder applies before searching: two
routes whose nodes (positions and tasks) never come within the longest edge
of either route are too far apart for a re-split to pay (every split other
than the old one uses at least one edge between the two sets).
"""

from __future__ import annotations

import hashlib
import zlib
from collections import OrderedDict
from collections.abc import Sequence

import numpy as np

from marsmarket.scheduling.atlas import Matrix
from marsmarket.scheduling.routes import descend

__all__ = ["KICKS", "MEMO", "PATIENCE", "neighbours", "pair_split"]

#: The iterated local search stops after this many kicks in a row that found nothing shorter.
PATIENCE = 12
#: ... and after this many kicks in all (the work bound of one split).
KICKS = 40
#: Splits remembered (a digest of the inputs and the answer: a few hundred bytes each).
MEMO = 4096
_memo: OrderedDict[bytes, tuple[int, ...] | None] = OrderedDict()
_TOL = 1e-9
_BRIDGE = 11  # from this many nodes between the rovers a kick is a double bridge, below a restart


def _length(m: np.ndarray, q: np.ndarray) -> float:
    return float(m[q[:-1], q[1:]].sum())


def pair_split(
    start_a: np.ndarray,
    start_b: np.ndarray,
    dist: Matrix,
    route_a: Sequence[int],
    route_b: Sequence[int],
    patience: int | None = None,
    seed: int | None = None,
) -> tuple[list[int], list[int]]:
    """A shorter split of the tasks of two open paths (equal speeds), or the same two routes.

    Parameters
    ----------
    start_a, start_b
        Distances from rover A's and rover B's position to every task.
    dist
        Task-to-task distances (symmetric).
    route_a, route_b
        The two routes (task indices, disjoint).
    patience
        The search stops after this many kicks in a row without a shorter
        split (default :data:`PATIENCE`).
    seed
        Seeds the kicks; default: the two routes' task indices (two rovers
        that index the tasks alike split alike).  Rovers that know the tasks
        under indices of their own pass a seed from the task ids.

    Returns
    -------
    tuple of list of int
        The new routes of A and B; their total length is never above the
        old routes' total.  Capabilities are not looked at: callers check.

    Examples
    --------
    A at 0 holds both tasks; B at 10 is idle and sits on the far task:

    >>> x = np.array([1.0, 9.0])
    >>> d = np.abs(np.subtract.outer(x, x))
    >>> pair_split(np.abs(x - 0.0), np.abs(x - 10.0), d, [0, 1], [])
    ([0], [1])
    """
    a, b = [int(t) for t in route_a], [int(t) for t in route_b]
    tasks = np.asarray(a + b, dtype=np.intp)
    n = tasks.size
    if n == 0:
        return a, b
    s, z, e = n, n + 1, n + 2  # A's position, the free node, B's position
    m = np.zeros((n + 3, n + 3))
    m[:n, :n] = dist[np.ix_(tasks, tasks)]
    m[s, :n] = m[:n, s] = start_a[tasks]
    m[e, :n] = m[:n, e] = start_b[tasks]
    limit = PATIENCE if patience is None else patience
    rng_seed = zlib.crc32(np.asarray([len(a), *a, *b], dtype=np.int64).tobytes()) if seed is None else seed
    head = np.asarray([len(a), limit, rng_seed], dtype=np.int64).tobytes()
    key = hashlib.blake2b(head + m.tobytes(), digest_size=16).digest()
    if key in _memo:
        _memo.move_to_end(key)
        found = _memo[key]
    else:
        found = _search(m, len(a), limit, np.random.default_rng(rng_seed))
        _memo[key] = found
        if len(_memo) > MEMO:
            _memo.popitem(last=False)
    if found is None:
        return a, b
    cut = found.index(z)
    return [int(tasks[x]) for x in found[1:cut]], [int(tasks[x]) for x in found[cut + 1 : -1][::-1]]


def _search(m: np.ndarray, na: int, limit: int, rng: np.random.Generator) -> tuple[int, ...] | None:
    """The iterated local search over the joined path of ``m`` (A's ``na`` tasks first): the best path found, or
    ``None`` if none is shorter than the old one."""
    n = m.shape[0] - 3
    s, z, e = n, n + 1, n + 2
    q = np.array([s, *range(na), z, *range(n - 1, na - 1, -1), e], dtype=np.intp)
    old = _length(m, q)
    q = descend(m, q, _boundary(m, q, na))
    best, best_len = q, _length(m, q)
    inner = q.size - 2  # the tasks and Z
    idle = 0
    for _ in range(KICKS):
        if idle >= limit:
            break
        idle += 1
        if inner >= _BRIDGE:  # double bridge: A B C D -> A C B D
            i, j, k = (int(x) for x in np.sort(rng.choice(np.arange(2, inner + 1), size=3, replace=False)))
            new = np.concatenate((best[:i], best[j:k], best[i:j], best[k:]))
            new = descend(m, new, [(int(new[x - 1]), int(new[x])) for x in (i, i + k - j, k)])
        elif inner >= 3:  # few tasks (few double bridges): a random restart
            new = np.concatenate(([s], rng.permutation(best[1:-1]), [e]))
            new = descend(m, new, None)
        else:
            break  # one task: the descent has tried both rovers
        length = _length(m, new)
        if length < best_len - _TOL:
            best, best_len, idle = new, length, 0
    return None if best_len >= old - _TOL else tuple(int(x) for x in best)


def _boundary(m: np.ndarray, q: np.ndarray, na: int) -> list[tuple[int, int]]:
    """The edges of the joined path ``q`` at a node within reach (the longest edge of either route) of the
    other rover's nodes, and Z's two: where the routes meet, so where a move between them can begin (in
    path order, reversed: the descent pops from the end)."""
    n = m.shape[0] - 3
    side_a, side_b = np.r_[n, 0:na], np.r_[n + 2, na:n]
    edges = m[q[:-1], q[1:]]
    z = int(np.flatnonzero(q == n + 1)[0])
    reach = max(np.delete(edges, [z - 1, z]).max(initial=0.0), 0.0)
    cross = m[np.ix_(side_a, side_b)]
    near = np.zeros(n + 3, dtype=bool)
    near[side_a[cross.min(axis=1) <= reach]] = True
    near[side_b[cross.min(axis=0) <= reach]] = True
    near[n + 1] = True
    hot = near[q[:-1]] | near[q[1:]]
    return [(int(q[p]), int(q[p + 1])) for p in np.flatnonzero(hot)[::-1]]


def neighbours(
    start_a: np.ndarray, start_b: np.ndarray, dist: Matrix, route_a: Sequence[int], route_b: Sequence[int]
) -> bool:
    """Whether two routes come near enough for a re-split to be worth a search: some node of one (its rover's
    position or a task) lies within the longest edge of either route of some node of the other.

    Any split other than the old one joins the two sets by at least one edge (a task of one rover next to
    the other's position or task), so two routes farther apart than every edge of both would have to trade
    edges for a longer one; the search is skipped there (a heuristic bound, like a granular neighbourhood's:
    not a proof that no split gains).

    Examples
    --------
    >>> x = np.array([1.0, 2.0, 50.0])
    >>> d = np.abs(np.subtract.outer(x, x))
    >>> neighbours(np.abs(x - 0.0), np.abs(x - 3.0), d, [0], [1])
    True
    >>> neighbours(np.abs(x - 0.0), np.abs(x - 60.0), d, [0], [2])
    False
    """
    a, b = np.asarray(route_a, dtype=np.intp), np.asarray(route_b, dtype=np.intp)
    if a.size == 0 or b.size == 0:  # one rover idle: near if the other's route passes within its reach
        busy, start, idle_start = (a, start_a, start_b) if a.size else (b, start_b, start_a)
        if busy.size == 0:
            return False
        reach = max(float(start[busy[0]]), float(dist[busy[:-1], busy[1:]].max(initial=0.0)))
        return bool(idle_start[busy].min() <= reach)
    reach = max(
        float(start_a[a[0]]),
        float(start_b[b[0]]),
        float(dist[a[:-1], a[1:]].max(initial=0.0)),
        float(dist[b[:-1], b[1:]].max(initial=0.0)),
    )
    gap = min(float(dist[np.ix_(a, b)].min()), float(start_a[b].min()), float(start_b[a].min()))
    return gap <= reach
