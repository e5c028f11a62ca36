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

Bounded: a split stops after :data:`PATIENCE` kicks in a row that find
nothing shorter, or after ``WORK // n`` kicks for n tasks (within
:data:`KICKS`), so a long pair is kicked less often and the work of one
split does not grow with the routes beyond the descents' O(n) a move.  Every
other kick cuts the path at Z (a segment handed to the other rover).
The first descent starts from the edges where the routes meet
(:func:`_boundary`), not from every edge: each route comes from its own
rover's scheduler, so what a pair adds lies where the two meet.

Deterministic: the kicks come from a generator seeded by the routes
themselves, so the same two routes give the same split, wherever computed.

:func:`neighbours` is the test a bidder applies before searching: two
routes whose nodes (positions and tasks) never come within the longest edge
of either route are too far apart for a re-split to pay (every split other
than the old one uses at least one edge between the two sets).
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence

import numpy as np

from marsmarket.scheduling.atlas import Matrix
from marsmarket.scheduling.routes import descend

__all__ = ["KICKS", "PATIENCE", "WORK", "neighbours", "pair_split"]

#: The iterated local search stops after this many kicks in a row that found nothing shorter ...
PATIENCE = 24
#: ... and after ``WORK // n`` kicks in all for n tasks, at least :data:`KICKS`\ [0] and at most
#: :data:`KICKS`\ [1]: a kick's descent costs O(n) a dirty edge, so a split's work is bounded alike at any size.
WORK = 1000
KICKS = (8, 80)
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
    found = _search(m, len(a), limit, np.random.default_rng(rng_seed))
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
    for kick in range(min(max(WORK // n, KICKS[0]), KICKS[1])):
        if idle >= limit:
            break
        idle += 1
        if inner >= _BRIDGE:  # double bridge: A B C D -> A C B D (every other one cut at Z: a handover)
            cuts = np.arange(2, inner + 1)
            if kick % 2:
                at = min(max(int(np.flatnonzero(best == z)[0]) + int(rng.integers(2)), 2), inner)
                cuts = np.r_[at, rng.choice(cuts[cuts != at], size=2, replace=False)]
            else:
                cuts = rng.choice(cuts, size=3, replace=False)
            i, j, k = (int(x) for x in np.sort(cuts))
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
