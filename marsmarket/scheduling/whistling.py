"""WHISTLING: value-biased stochastic sampling (VBSS) of routes.

Cicirello and Smith (CP 2002) randomise a constructive heuristic: at each step
every remaining choice gets a heuristic value h (higher is better); a choice
is drawn with probability proportional to a bias function of its value, by
default the polynomial bias ``bias(h) = h ** 6``.  The draw is their one-pass
"dominance tournament" (Algorithm 2): the first choice is the incumbent W;
each challenger T beats W with probability F_T / (F_T + F_W), and the winner
takes the loser's force (F_W <- F_W + F_T).  A challenger at position j thus
wins against the sum of the forces before it, so the last winner is drawn
exactly as a roulette wheel would draw it, in one pass and without
normalising.  Sampling is repeated until a stopping rule says stop
(:mod:`.stop`: by default a budget of ``iterations`` constructions; WHISTLING
is anytime, any rule may end it), seeded with the deterministic greedy
construction, and the best route is kept.

The heuristic and the bias are parameters (:mod:`.heuristics`); the default
heuristic is nearest-next: h(t) = (d_min + δ) / (d(cur, t) + δ), which is
scale-free (1 for the nearest task, in (0, 1] for all others).

The samples are built side by side in numpy: at each construction step the
forces of every sample are one array, and one call of the generator gives
every challenger of every sample its uniform; the tournament itself is
vectorised (challenger j wins when ``u_j * (F_1 + ... + F_j) < F_j``; the
last winner is the draw), the same comparisons Algorithm 2 makes one by one.

Two scale rules (both measured by ``benchmarks/bench_scale.py`` and the
quality section of ``benchmarks/bench_market.py``):

* Sample count: routes of up to ``scale_length`` tasks get ``iterations``
  samples; longer ones ``iterations * scale_length / k`` (at least one), so
  the sampling work (samples x k^2) grows like k, not k^2.  Beyond a few
  dozen tasks a random construction practically never beats the incumbent
  schedule, which is kept at a local optimum.
* Polishing: 2-opt / or-opt (:mod:`.routes`).  The incumbent (the previous,
  polished schedule with one change) is polished around the change only.
  On short routes the best construction is polished too and the shorter of
  the two is kept (comparing a raw construction with a polished schedule
  would throw good constructions away); on long routes the best
  construction is polished only when it beats the incumbent as it is.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass, field

import numpy as np

from marsmarket.errors import InputError
from marsmarket.scheduling.atlas import Matrix
from marsmarket.scheduling.heuristics import Bias, Heuristic, NearestNext, Polynomial
from marsmarket.scheduling.routes import descend, edges_at, extended_matrix
from marsmarket.scheduling.stop import MaxSamples, Progress, StoppingCriterion

__all__ = [
    "WhistlingParams",
    "dominance_tournament",
    "greedy_route",
    "sample_routes",
    "vbss_route",
    "whistling",
]

#: Constructions drawn side by side when a stopping rule is not a count alone (the rule is asked
#: before each one, in order; the rest of a batch is dropped, so a count rule stays deterministic).
BATCH = 8


@dataclass(frozen=True)
class WhistlingParams:
    """Parameters of WHISTLING.

    Parameters
    ----------
    bias
        The bias function of VBSS (:mod:`.heuristics`); the default ``Polynomial(6.0)`` is
        ``h ** 6`` (Cicirello and Smith found exponents around 4-8 best).
    iterations
        Stochastic constructions per (re)schedule, besides the greedy seed (scaled down on long
        routes, see :meth:`samples`), when ``stop`` is not given.
    polish
        Apply 2-opt and or-opt to the best route found (a local-search
        finish; off gives pure VBSS).
    scale_length
        Routes longer than this get proportionally fewer samples (see
        :meth:`samples`), and their constructions are polished only when
        they beat the incumbent unpolished.
    heuristic
        The constructive heuristic (:mod:`.heuristics`; default nearest-next).
    stop
        A stopping rule (:mod:`.stop`) instead of ``iterations``: the sampling asks it before
        each construction.  ``None`` (the default) is ``MaxSamples(samples(k))``.

    Examples
    --------
    >>> WhistlingParams(iterations=16).iterations
    16
    >>> WhistlingParams(iterations=-1)
    Traceback (most recent call last):
        ...
    marsmarket.errors.InputError: iterations: must be an integer >= 0, got -1
    """

    bias: Bias = field(default_factory=Polynomial)
    iterations: int = 16
    polish: bool = True
    scale_length: int = 32
    heuristic: Heuristic = field(default_factory=NearestNext)
    stop: StoppingCriterion | None = None

    def samples(self, k: int) -> int:
        """VBSS constructions for a route of ``k`` tasks (without a ``stop`` rule).

        Examples
        --------
        >>> [WhistlingParams(iterations=16, scale_length=32).samples(k) for k in (8, 32, 64, 400)]
        [16, 16, 8, 2]
        """
        if k <= self.scale_length or self.iterations == 0:
            return self.iterations
        return max(1, -(-self.iterations * self.scale_length // k))

    def __post_init__(self) -> None:
        if isinstance(self.iterations, bool) or not isinstance(self.iterations, int) or self.iterations < 0:
            raise InputError(f"must be an integer >= 0, got {self.iterations!r}", field="iterations")
        n = self.scale_length
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise InputError(f"must be an integer >= 1, got {n!r}", field="scale_length")
        if not callable(self.bias):
            raise InputError(f"must be a bias function, got {self.bias!r}", field="bias")
        h = self.heuristic
        if not (callable(getattr(h, "values", None)) and callable(getattr(h, "greedy", None))):
            raise InputError(f"must be a heuristic (values and greedy), got {self.heuristic!r}", field="heuristic")
        if self.stop is not None and not (callable(self.stop) and hasattr(self.stop, "budget")):
            raise InputError(f"must be a stopping rule, got {self.stop!r}", field="stop")


def _tournament(forces: np.ndarray, uniforms: np.ndarray) -> np.ndarray:
    """Row-wise dominance tournament: the index each row draws (column 0 is the first incumbent).

    ``uniforms[:, j]`` is challenger j's draw; column 0's is not used.  A row
    without any positive force draws 0, as Algorithm 2 does.
    """
    wins = uniforms * np.cumsum(forces, axis=1) < forces
    wins[:, 0] = forces[:, 0] > 0.0
    last = forces.shape[1] - 1 - np.argmax(wins[:, ::-1], axis=1)
    return np.where(wins.any(axis=1), last, 0)


def dominance_tournament(forces: Sequence[float], uniforms: Sequence[float]) -> int:
    """Index drawn with probability proportional to ``forces`` in one pass.

    ``uniforms`` supplies ``len(forces) - 1`` draws in [0, 1), one per
    challenger (Cicirello and Smith's Algorithm 2).

    References
    ----------
    .. [1] V. A. Cicirello and S. F. Smith, "Amplification of Search Performance through Randomization of
           Heuristics", in *Principles and Practice of Constraint Programming - CP 2002*, LNCS 2470, Springer, 2002,
           pp. 124-138. doi:10.1007/3-540-46135-3_9

    Examples
    --------
    >>> dominance_tournament([1.0, 0.0, 0.0], [0.5, 0.5])
    0
    >>> dominance_tournament([1.0, 3.0], [0.7])  # 0.7 < 3 / (1 + 3): challenger wins
    1
    """
    f = np.asarray(forces, dtype=float)[None, :]
    u = np.concatenate(([0.0], np.asarray(uniforms, dtype=float)[: f.size - 1]))[None, :]
    return int(_tournament(f, u)[0])


class _Moves:
    """The heuristic values and VBSS forces of every move over the k tasks of ``m`` (row = current node).

    Algorithm 2 compares ``u_j * (F_1 + ... + F_j)`` with ``F_j``, which does
    not change when a whole row is scaled, so a heuristic may scale a row by
    its best move overall instead of the best remaining one: each row is
    computed once per schedule, not once per step.  (A row whose remaining
    forces all underflow is redone on the remaining moves, see :func:`_draw`.)
    """

    def __init__(self, m: np.ndarray, k: int, params: WhistlingParams) -> None:
        off = m[: k + 1, :k].copy()  # distances into the tasks; row k is the start
        off[np.arange(k), np.arange(k)] = np.inf  # a task is never its own successor
        self.k, self.off, self.bias = k, off, params.bias
        self.heuristic = params.heuristic
        self._values: np.ndarray | None = None
        self._force: np.ndarray | None = None

    def greedy(self) -> list[int]:
        return self.heuristic.greedy(self.off)

    @property
    def values(self) -> np.ndarray:
        if self._values is None:
            h = self.heuristic.values(self.off)
            h[np.arange(self.k), np.arange(self.k)] = 0.0
            self._values = h
        return self._values

    @property
    def force(self) -> np.ndarray:
        if self._force is None:
            self._force = self.bias(self.values)
            diag = self._force[np.arange(self.k), np.arange(self.k)]
            # forces can only be all zero on the remaining tasks if some underflowed
            self.underflow = np.count_nonzero(self._force == 0.0) > np.count_nonzero(diag == 0.0)
        return self._force


def _draw(moves: _Moves, samples: int, rng: np.random.Generator) -> np.ndarray:
    """``samples`` VBSS routes (local ids), built side by side, one step at a time; each step makes
    one call of the generator for every challenger of every route."""
    k = moves.k
    routes = np.empty((samples, k), dtype=np.intp)
    if samples == 0:
        return routes
    force = moves.force
    alive = np.ones((samples, k))
    rows = np.arange(samples)
    cur = np.full(samples, k)
    f = np.empty((samples, k))
    acc = np.empty((samples, k))
    for step in range(k):
        np.multiply(force[cur], alive, out=f)
        u = rng.random((samples, k))
        np.cumsum(f, axis=1, out=acc)
        acc *= u
        wins = acc < f  # challenger j beats the forces before it
        choice = k - 1 - np.argmax(wins[:, ::-1], axis=1)  # the last winner
        if moves.underflow and not wins.any(axis=1).all():  # redo those rows on the remaining moves
            for r in np.flatnonzero(~wins.any(axis=1)).tolist():
                h = np.where(alive[r] > 0, moves.values[cur[r]], 0.0)
                exact = np.where(alive[r] > 0, moves.bias(h / h.max()), 0.0)
                choice[r] = _tournament(exact[None, :], u[r][None, :])[0]
        routes[:, step] = choice
        alive[rows, choice] = 0.0
        cur = choice
    return routes


def _lengths(m: np.ndarray, k: int, routes: np.ndarray) -> np.ndarray:
    out: np.ndarray = m[k, routes[:, 0]] + m[routes[:, :-1], routes[:, 1:]].sum(axis=1)
    return out


def _construct(m: np.ndarray, k: int, params: WhistlingParams, rng: np.random.Generator) -> np.ndarray:
    """The greedy route (row 0) and the VBSS routes the stopping rule lets through, in local ids.

    Without a rule (or with a count alone) every construction is drawn in one batch; otherwise
    in batches of :data:`BATCH`, the rule asked before each construction in order.
    """
    moves = _Moves(m, k, params)
    greedy = np.array(moves.greedy(), dtype=np.intp)[None, :]
    rule = params.stop
    budget = params.samples(k) if rule is None else rule.budget
    if rule is None or isinstance(rule, MaxSamples):
        return np.concatenate((greedy, _draw(moves, int(budget or 0), rng)))
    kept = draw_until(
        rule, budget, greedy, float(_lengths(m, k, greedy)[0]),
        lambda n: _draw(moves, n, rng), lambda batch: _lengths(m, k, batch),
    )  # fmt: skip
    return np.concatenate(kept)


def draw_until(
    rule: StoppingCriterion,
    budget: int | None,
    first: np.ndarray,
    best: float,
    draw: Callable[[int], np.ndarray],
    lengths: Callable[[np.ndarray], np.ndarray],
) -> list[np.ndarray]:
    """``first`` (of length ``best``) and then constructions from ``draw(n)`` in batches of at most :data:`BATCH`
    (and of what is left of ``budget``), ``rule`` asked before each one in order; ``lengths`` scores a batch.

    Returns the kept constructions, one array per row (``first`` as given).

    Examples
    --------
    >>> from marsmarket.scheduling.stop import MaxSamples
    >>> rows = draw_until(MaxSamples(3), 3, np.zeros((1, 2)), 1.0, lambda n: np.ones((n, 2)), lambda b: b.sum(1))
    >>> len(rows)
    4
    """
    kept = [first]
    progress = Progress(0, best, 0, time.perf_counter())
    while not rule(progress):
        batch = draw(BATCH if budget is None else min(BATCH, budget - progress.samples))
        scores = lengths(batch)
        for i in range(batch.shape[0]):
            if i and rule(progress):
                break
            kept.append(batch[i : i + 1])
            better = scores[i] < progress.best
            best = min(progress.best, float(scores[i]))
            progress = Progress(progress.samples + 1, best, 0 if better else progress.idle + 1, progress.started)
    return kept


def sample_routes(
    start: Sequence[float] | np.ndarray,
    d: Sequence[Sequence[float]] | Matrix,
    tasks: Sequence[int],
    n: int,
    params: WhistlingParams,
    rng: np.random.Generator,
) -> list[list[int]]:
    """``n`` value-biased constructions through ``tasks`` (no greedy seed, no polish): VBSS alone.

    Examples
    --------
    >>> start, d = [1.0, 2.0], [[0.0, 1.0], [1.0, 0.0]]
    >>> len(sample_routes(start, d, [0, 1], 3, WhistlingParams(), np.random.default_rng(0)))
    3
    """
    if len(tasks) <= 1:
        return [list(tasks) for _ in range(n)]
    moves = _Moves(extended_matrix(start, d, tasks), len(tasks), params)
    return [[tasks[i] for i in r] for r in _draw(moves, n, rng).tolist()]


def greedy_route(
    start: Sequence[float] | np.ndarray, d: Sequence[Sequence[float]] | Matrix, tasks: Sequence[int]
) -> list[int]:
    """Deterministic nearest-next route (the heuristic without randomisation).

    Examples
    --------
    >>> greedy_route([3.0, 1.0, 2.0], [[0.0, 2.0, 1.0], [2.0, 0.0, 1.0], [1.0, 1.0, 0.0]], [0, 1, 2])
    [1, 2, 0]
    """
    if len(tasks) <= 1:
        return list(tasks)
    m = extended_matrix(start, d, tasks)
    order = _Moves(m, len(tasks), WhistlingParams()).greedy()
    return [tasks[i] for i in order]


def vbss_route(
    start: Sequence[float] | np.ndarray,
    d: Sequence[Sequence[float]] | Matrix,
    tasks: Sequence[int],
    p: float,
    rng: np.random.Generator,
) -> list[int]:
    """One value-biased stochastic construction of a route through ``tasks`` (nearest-next, ``h ** p``).

    References
    ----------
    .. [1] V. A. Cicirello and S. F. Smith, "Amplification of Search Performance through Randomization of
           Heuristics", in *Principles and Practice of Constraint Programming - CP 2002*, LNCS 2470, Springer, 2002,
           pp. 124-138. doi:10.1007/3-540-46135-3_9
    .. [2] D. Goldberg, V. Cicirello, M. B. Dias, R. Simmons, S. Smith and A. Stentz, "Market-Based Multi-Robot
           Planning in a Distributed Layered Architecture", in *Multi-Robot Systems: From Swarms to Intelligent
           Automata, Vol. II* (Proceedings of the 2003 International Workshop on Multi-Robot Systems), Kluwer
           Academic Publishers, 2003, pp. 27-38. Sec. 2 calls WHISTLING "our value-biased variant"
           of stochastic sampling, citing [1]; Sec. 4 makes it the scheduler's search.
    """
    if len(tasks) <= 1:
        return list(tasks)
    return sample_routes(start, d, tasks, 1, WhistlingParams(bias=Polynomial(p)), rng)[0]


def whistling(
    start: Sequence[float] | np.ndarray,
    d: Sequence[Sequence[float]] | Matrix,
    tasks: Sequence[int],
    params: WhistlingParams,
    rng: np.random.Generator,
    incumbent: Sequence[int] | None = None,
    *,
    changed: Collection[int] | None = None,
    lazy: bool = False,
) -> list[int]:
    """Best open path through ``tasks`` found by WHISTLING.

    The greedy route and ``params.samples(k)`` VBSS constructions (or as many as
    ``params.stop`` lets through) are built;
    the best of them and ``incumbent`` (when given, e.g. the current
    schedule with a task inserted) are polished by local search if asked
    (see the module notes for long routes), and the shorter is returned.

    Parameters
    ----------
    start, d
        Distances from the rover and between tasks (arrays or nested lists).
    tasks
        The tasks to sequence.
    params, rng
        WHISTLING's parameters and the random generator.
    incumbent
        A route through the same tasks to beat (the result is never longer).
    changed
        When the incumbent is a local optimum except next to these tasks
        (e.g. the one just inserted), polishing it examines only their edges.
    lazy
        Polish the best construction only when it beats the incumbent as it
        is, whatever the route's length (the long-route rule; pricing uses
        it, :mod:`marsmarket.scheduling.pricing`).

    References
    ----------
    .. [1] V. A. Cicirello and S. F. Smith, "Amplification of Search Performance through Randomization of
           Heuristics", in *Principles and Practice of Constraint Programming - CP 2002*, LNCS 2470, Springer, 2002,
           pp. 124-138. doi:10.1007/3-540-46135-3_9
    .. [2] D. Goldberg, V. Cicirello, M. B. Dias, R. Simmons, S. Smith and A. Stentz, "Market-Based Multi-Robot
           Planning in a Distributed Layered Architecture", in *Multi-Robot Systems: From Swarms to Intelligent
           Automata, Vol. II* (Proceedings of the 2003 International Workshop on Multi-Robot Systems), Kluwer
           Academic Publishers, 2003, pp. 27-38. Sec. 2 calls WHISTLING "our value-biased variant"
           of stochastic sampling, citing [1]; Sec. 4 makes it the scheduler's search.

    Examples
    --------
    >>> start = [1.0, 2.0, 3.0]
    >>> d = [[0.0, 1.0, 2.0], [1.0, 0.0, 1.0], [2.0, 1.0, 0.0]]
    >>> whistling(start, d, [2, 0, 1], WhistlingParams(iterations=4), np.random.default_rng(0))
    [0, 1, 2]
    """
    k = len(tasks)
    if k <= 1:
        return list(tasks)
    m = extended_matrix(start, d, tasks)
    routes = _construct(m, k, params, rng)
    lengths = _lengths(m, k, routes)
    sampled = routes[int(lengths.argmin())]  # the best construction (the greedy seed on ties)
    local = {t: i for i, t in enumerate(tasks)}
    candidates: list[tuple[np.ndarray, Collection[int] | None]] = []
    if incumbent is not None and sorted(incumbent) == sorted(tasks):
        inc = np.array([local[t] for t in incumbent], dtype=np.intp)
        candidates.append((inc, None if changed is None else [local[t] for t in changed]))
        inc_len = float(m[k, inc[0]] + m[inc[:-1], inc[1:]].sum())
        # a long route: only a construction that beats the incumbent as it is gets polished
        if np.array_equal(inc, sampled) or ((lazy or k > params.scale_length) and lengths.min() >= inc_len):
            sampled = None
    if sampled is not None:
        candidates.append((sampled, None))
    best, best_len = candidates[0][0], np.inf
    for route, around in candidates:
        if params.polish:
            # the incumbent was a local optimum but for the change: search around it only
            q = np.concatenate(([k], route, [k + 1]))
            route = descend(m, q, None if around is None else edges_at(q, around))[1:-1]
        length = float(m[k, route[0]] + m[route[:-1], route[1:]].sum())
        if length < best_len - 1e-12:
            best, best_len = route, length
    return [tasks[i] for i in best.tolist()]
