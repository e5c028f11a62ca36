"""WHISTLING under windows, a shift, an end point and a capacity: it samples and keeps feasible routes only.

The rover's scheduler uses this when its rover or a task it knows is
constrained (:attr:`~marsmarket.scheduling.atlas.Atlas.constrained`); an
unconstrained rover plans with :func:`~marsmarket.scheduling.whistling.whistling`
exactly as before.

* **Construction.** Each VBSS step draws only among the tasks the rover can
  still start by their window's close and finish (and drive to its end
  point) by its shift end; a construction left with no such task is
  dropped.  The heuristic is nearest-next *in time*: ``h = (g_min + δ) /
  (g + δ)`` with ``g`` the time from now to the task's start (travel and
  the wait for its window), so a task whose window opens later is less
  attractive.  The bias is ``params.bias``; ``params.heuristic`` is for
  untimed routes only.
* **Local search.** 2-opt and or-opt of :func:`~marsmarket.scheduling.routes.descend`
  with the leg to the end point in the matrix and a feasibility test per
  move (:func:`marsmarket.feasible.timed_feasible`'s arithmetic on the
  local ids), so it never leaves the feasible set.
* **Incumbent.** The route before the change, with the change made where it
  was priced, is feasible (:mod:`marsmarket.feasible`'s insertion); the
  result is never costlier than it.

The cost compared is the min-sum cost in metres (the leg to the end point
included): durations do not depend on the order.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence

import numpy as np

from marsmarket.feasible import RoverTimes
from marsmarket.scheduling.heuristics import DELTA
from marsmarket.scheduling.routes import descend, edges_at, extended_matrix
from marsmarket.scheduling.stop import MaxSamples
from marsmarket.scheduling.whistling import WhistlingParams, draw_until
from marsmarket.timing import TIME_RTOL

__all__ = ["timed_whistling"]


def _widened(x: np.ndarray) -> np.ndarray:
    return x + TIME_RTOL * np.maximum(1.0, np.abs(np.where(np.isfinite(x), x, 0.0)))


class _Local:
    """The route's tasks as local ids 0..k-1: the search matrix (start row k, end column k+1) and the limits."""

    def __init__(self, rt: RoverTimes, tasks: Sequence[int]) -> None:
        t = np.asarray(tasks, dtype=np.intp)
        self.k = k = t.size
        self.m = m = extended_matrix(rt.start, rt.dist, tasks)
        if rt.returns:
            m[:k, k + 1] = rt.end[t]
        self.v = rt.speed
        self.legs = m[: k + 1, :k] / rt.speed  # travel time into each task (row k: from the start)
        self.opens = rt.windows[t, 0].astype(float)
        self.closes = _widened(rt.windows[t, 1].astype(float))
        self.durs = rt.durations[t].astype(float)
        self.back = m[:k, k + 1] / rt.speed
        self.s0 = float(rt.shift_start)
        self.s1 = float(_widened(np.array(rt.shift_end)))
        # the latest start of each task that keeps its window and (done there, driving home) the shift end
        self.latest = np.minimum(self.closes, self.s1 - self.durs - self.back)
        self._lists = (self.legs.tolist(), self.opens.tolist(), self.closes.tolist(), self.durs.tolist())
        self._back = self.back.tolist()

    def feasible(self, q: np.ndarray) -> bool:
        """Whether the extended path ``q`` (start, route, end) meets every window and the shift end."""
        legs, opens, closes, durs = self._lists
        t, cur = self.s0, self.k
        for j in q[1:-1].tolist():
            s = t + legs[cur][j]
            if s < opens[j]:
                s = opens[j]
            if s > closes[j]:
                return False
            t, cur = s + durs[j], j
        return cur == self.k or t + self._back[cur] <= self.s1

    def length(self, routes: np.ndarray) -> np.ndarray:
        """Length (m) of each route (rows, local ids), the leg to the end point included."""
        m, k = self.m, self.k
        out: np.ndarray = m[k, routes[:, 0]] + m[routes[:, :-1], routes[:, 1:]].sum(axis=1) + m[routes[:, -1], k + 1]
        return out

    def draw(
        self, samples: int, params: WhistlingParams, rng: np.random.Generator | None, greedy: bool = False
    ) -> np.ndarray:
        """``samples`` feasible constructions side by side (``rng`` None: greedy ones), after the greedy one
        if ``greedy`` (row 0: one batch instead of two); rows of -1 failed."""
        k = self.k
        samples += int(greedy)
        routes = np.full((samples, k), -1, dtype=np.intp)
        if samples == 0:
            return routes
        rows = np.arange(samples)
        t = np.full(samples, self.s0)
        cur = np.full(samples, k)
        alive = np.ones((samples, k), dtype=bool)
        live = np.ones(samples, dtype=bool)
        for step in range(k):
            start = np.maximum(t[:, None] + self.legs[cur], self.opens)
            ok = alive & (start <= self.latest)
            gap = np.where(ok, start - t[:, None], np.inf)
            nearest = gap.argmin(axis=1)  # the greedy choice (the first on ties)
            live &= ok.any(axis=1)
            if rng is None:
                choice = nearest
            else:
                gmin = gap[rows, nearest]
                with np.errstate(invalid="ignore"):
                    h = np.where(ok, (gmin[:, None] + DELTA) / (gap + DELTA), 0.0)
                force = np.where(ok, params.bias(h), 0.0)
                u = rng.random((samples, k))
                wins = u * np.cumsum(force, axis=1) < force  # Algorithm 2's comparisons, side by side
                wins[:, 0] = force[:, 0] > 0.0
                drawn = k - 1 - np.argmax(wins[:, ::-1], axis=1)
                choice = np.where(wins.any(axis=1), drawn, nearest)  # all forces underflowed: the nearest
                if greedy:
                    choice[0] = nearest[0]
            routes[:, step] = choice
            alive[rows, choice] = False
            t = start[rows, choice] + self.durs[choice]
            cur = choice
        routes[~live] = -1
        return routes


def _constructions(local: _Local, params: WhistlingParams, rng: np.random.Generator) -> np.ndarray:
    """The greedy construction and the VBSS ones the stopping rule lets through (feasible rows only)."""
    k = local.k
    rule = params.stop
    budget = params.samples(k) if rule is None else rule.budget
    if rule is None or isinstance(rule, MaxSamples):
        kept = [local.draw(int(budget or 0), params, rng, greedy=True)]
    else:
        greedy = local.draw(1, params, None)
        best = float(local.length(greedy)[0]) if greedy[0, 0] >= 0 else np.inf
        kept = draw_until(
            rule, budget, greedy, best, lambda n: local.draw(n, params, rng),
            lambda batch: np.where(batch[:, 0] >= 0, local.length(np.maximum(batch, 0)), np.inf),
        )  # fmt: skip
    out = np.concatenate(kept)
    return out[out[:, 0] >= 0] if k else out


def timed_whistling(
    rt: RoverTimes,
    tasks: Sequence[int],
    params: WhistlingParams,
    rng: np.random.Generator,
    incumbent: Sequence[int],
    *,
    changed: Collection[int] | None = None,
) -> list[int]:
    """Best feasible route through ``tasks`` found by WHISTLING; never costlier than the feasible ``incumbent``.

    Parameters
    ----------
    rt
        The rover and its tasks (:class:`marsmarket.feasible.RoverTimes`).
    tasks
        The tasks to sequence.
    params, rng
        WHISTLING's parameters (``heuristic`` aside: the timed one is used) and the random generator.
    incumbent
        A feasible route through the same tasks.
    changed
        Tasks next to which the incumbent may not be a local optimum (``None``: anywhere).

    Examples
    --------
    >>> from marsmarket.problem import Problem, Rover, Task
    >>> p = Problem((Rover("r", 0, 0),), (Task("a", 1, 0), Task("b", 2, 0, window=(0, 2.5)), Task("c", 3, 0)))
    >>> rt = RoverTimes.of(p, 0)
    >>> timed_whistling(rt, [0, 1, 2], WhistlingParams(iterations=8), np.random.default_rng(0), [1, 0, 2])
    [0, 1, 2]
    >>> p = Problem((Rover("r", 0, 0),), (Task("a", 1, 0, window=(5, 5)), Task("b", 2, 0, window=(0, 2))))
    >>> timed_whistling(RoverTimes.of(p, 0), [0, 1], WhistlingParams(), np.random.default_rng(0), [1, 0])
    [1, 0]
    >>> # (a first is shorter, 2 m against 3, but then b starts at 6, after its window closes at 2)
    """
    k = len(tasks)
    if k <= 1:
        return list(incumbent)
    local = _Local(rt, tasks)
    index = {t: i for i, t in enumerate(tasks)}
    inc = np.array([index[t] for t in incumbent], dtype=np.intp)
    routes = _constructions(local, params, rng)
    candidates: list[tuple[np.ndarray, Collection[int] | None]] = [
        (inc, None if changed is None else [index[t] for t in changed if t in index])
    ]
    inc_len = float(local.length(inc[None, :])[0])
    if routes.shape[0]:
        lengths = local.length(routes)
        sampled = routes[int(lengths.argmin())]
        # a long route: only a construction that beats the incumbent as it is gets polished
        if not (np.array_equal(inc, sampled) or (k > params.scale_length and lengths.min() >= inc_len)):
            candidates.append((sampled, None))
    best, best_len = inc, inc_len
    for route, around in candidates:
        if params.polish:
            q = np.concatenate(([k], route, [k + 1]))
            route = descend(local.m, q, None if around is None else edges_at(q, around), local.feasible)[1:-1]
        length = float(local.length(route[None, :])[0])
        if length < best_len - 1e-9:
            best, best_len = route, length
    return [tasks[i] for i in best.tolist()]
